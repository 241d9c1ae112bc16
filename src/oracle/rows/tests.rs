//! Unit tests of the row machinery: the plane and ball tests' halves against
//! the per-pixel tests, the integer rounding, the interval sets, the goal
//! floor's one-interval shortcut and the run ends in doubt.

use super::spans::MAX_SPANS;
use super::*;
use rand::{Rng, SeedableRng, rngs::StdRng};

/// Whether `h` holds at `du` (px), and the distance (px) to its nearest end.
fn holds(h: Half, du: f64) -> (bool, f64) {
    match h {
        Half::Inside(a, b, _) => (du > a && du < b, (du - a).abs().min((du - b).abs())),
        Half::Outside(a, b, _) => (du < a || du > b, (du - a).abs().min((du - b).abs())),
        Half::All => (true, f64::INFINITY),
        Half::Nothing => (false, f64::INFINITY),
    }
}

/// `Half` against the sign of `n · d` evaluated directly on a fine grid
/// of the row, for random planes and rows (both curvatures, one and two
/// roots, none).
#[test]
fn row_plane_halves_match_the_sign_of_the_plane_test() {
    let (ka, kb, f, pitch) = (-10.74, -10.69, 10.0, 0.04);
    let mut rng = StdRng::seed_from_u64(3);
    let mut kinds = [0usize; 4];
    for _ in 0..2000 {
        let n = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let ys = rng.random_range(-3.0..3.0);
        let h = RowPlane::new(&n, f, ka, kb, pitch).half(ys, ys * ys + f * f);
        kinds[match h {
            Half::Inside(..) => 0,
            Half::Outside(..) => 1,
            Half::All => 2,
            Half::Nothing => 3,
        }] += 1;
        for k in -2000..=2000 {
            let du = k as f64 * 0.0371;
            let xs = du * pitch;
            let rt = ka * f - kb * (xs * xs + ys * ys + f * f).sqrt();
            let v = n.x * ys - n.y * xs + n.z * rt;
            let (inside, edge) = holds(h, du);
            if edge > 1e-6 {
                assert_eq!(inside, v > 0.0, "n {n:?} ys {ys} du {du}: {h:?}, n·d = {v:e}");
            }
        }
    }
    assert!(kinds.iter().all(|&k| k > 20), "every kind of row met: {kinds:?}");
}

/// The ball's `Half` against the per-pixel ball test (`C · d > 0` and
/// `(C · d)² ≥ k |d|²` with `|d|² = r² + (r tan α)²`) on a fine grid of
/// the row, for random balls around the robot and rows across them; the
/// mirror constants of a real mirror (`k_a² − k_b² = 1`, which the
/// rewritten test relies on).
#[test]
fn ball_halves_match_the_ball_test() {
    let (b, c) = (17.0f64, 25.0f64);
    let den = b * b - c * c;
    let (ka, kb, pitch) = ((b * b + c * c) / den, 2.0 * b * c / den, 0.04);
    let mut rng = StdRng::seed_from_u64(5);
    let mut inside = 0;
    for _ in 0..2000 {
        let f = rng.random_range(8.0..40.0);
        let rho = 100.0;
        let (dist, psi) = (rng.random_range(150.0..6000.0f64), rng.random_range(-3.2..3.2f64));
        let cv = Vector3::new(dist * psi.cos(), dist * psi.sin(), rho - rng.random_range(200.0..600.0));
        let k = cv.norm_squared() - rho * rho;
        let ball = RowPlane::ball(&cv, k, f, ka, kb, pitch);
        // A row through the ball's image, or near it.
        let ys = rng.random_range(-1.0..1.0) * f * 0.3;
        let h = ball.half(ys, ys * ys + f * f);
        for kk in -3000..=3000 {
            let du = kk as f64 * 0.0371;
            let xs = du * pitch;
            let r2 = xs * xs + ys * ys;
            let rt = ka * f - kb * (r2 + f * f).sqrt();
            let cd = cv.x * ys - cv.y * xs + cv.z * rt;
            let hit = cd > 0.0 && cd * cd >= k * (r2 + rt * rt);
            let (got, edge) = holds(h, du);
            if edge > 1e-6 {
                assert_eq!(got, hit, "ball {cv:?} f {f} ys {ys} du {du}: {h:?}");
            }
            inside += hit as usize;
        }
    }
    assert!(inside > 10_000, "the rows met the balls: {inside} pixels inside");
}

/// The integer rounding the scans rely on, at the ends too: infinite
/// bounds (a box without a sweep) clamp instead of overflowing.
#[test]
fn floor_i_rounds_down_and_saturates() {
    assert_eq!([floor_i(2.5), floor_i(-2.5), floor_i(3.0), floor_i(-0.0)], [2, -3, 3, 0]);
    assert_eq!((floor_i(f64::INFINITY), floor_i(f64::NEG_INFINITY)), (i64::MAX, i64::MIN));
    // Pixel centres 2.5, 3.5 and 4.5 lie in [2.5, 4.5].
    assert_eq!(centres_within(2.5, 4.5, 7), (2, 5));
    assert_eq!(centres_within(f64::NEG_INFINITY, f64::INFINITY, 7), (0, 7));
    assert_eq!(centres_within(f64::INFINITY, f64::NEG_INFINITY, 7), (7, 0));
}

#[test]
fn spans_keep_and_cut_like_sets() {
    let mut s = Spans::new(0.0, 10.0, 0.0, 0.0);
    s.cut(2.0, 3.0, 0.0);
    s.cut(5.0, 6.0, 0.0);
    s.keep(1.0, 9.0, 0.0);
    let ends: Vec<_> = s.spans().iter().map(|s| (s.a, s.b)).collect();
    assert_eq!(ends, [(1.0, 2.0), (3.0, 5.0), (6.0, 9.0)]);
    s.cut(-1.0, 4.0, 0.0);
    assert_eq!(s.spans().iter().map(|s| (s.a, s.b)).collect::<Vec<_>>(), [(4.0, 5.0), (6.0, 9.0)]);
    assert!(!s.overflow);
    // More pieces than it holds: it keeps a superset and says so.
    let mut s = Spans::new(0.0, 100.0, 0.0, 0.0);
    for k in 0..MAX_SPANS {
        s.cut(10.0 * k as f64 + 1.0, 10.0 * k as f64 + 2.0, 0.0);
    }
    assert!(s.overflow && s.n == MAX_SPANS);
}

/// A span's ends and doubts, bit for bit.
fn bits(s: &Span) -> [u64; 4] {
    [s.a, s.b, s.da, s.db].map(f64::to_bits)
}

/// `floor_run` (one interval while every half is one) against the interval
/// set it shortcuts: the three halves applied to `Spans` in turn. The same
/// set, ends and doubts, for random planes and rows, with every outcome met.
#[test]
fn floor_run_is_the_halves_applied_in_turn() {
    let (ka, kb, f, pitch) = (-10.74, -10.69, 10.0, 0.04);
    let mut rng = StdRng::seed_from_u64(11);
    let mut seen = [0usize; 3];
    let v = |rng: &mut StdRng| rng.random_range(-1.0..1.0);
    for _ in 0..20_000 {
        let planes = [0; 3].map(|_| {
            let n = Vector3::new(v(&mut rng), v(&mut rng), v(&mut rng));
            RowPlane::new(&n, f, ka, kb, pitch)
        });
        let ys = rng.random_range(-3.0..3.0);
        let q = ys * ys + f * f;
        let a = rng.random_range(-80.0..40.0);
        let b = a + rng.random_range(0.0..120.0);
        let mut want = Spans::new(a, b, 0.0, 0.0);
        for p in &planes {
            want.apply(p.half(ys, q));
            if want.n == 0 {
                break;
            }
        }
        let want_bits: Vec<_> = want.spans().iter().map(bits).collect();
        let mut got = Spans::new(0.0, 0.0, 0.0, 0.0);
        match floor_run(&planes, ys, q, a, b, &mut got) {
            FloorRun::Empty => {
                assert!(want_bits.is_empty(), "empty, the set has {want_bits:?}");
                seen[0] += 1;
            }
            FloorRun::One(s) => {
                assert_eq!(vec![bits(&s)], want_bits);
                seen[1] += 1;
            }
            FloorRun::Many => {
                assert_eq!(got.spans().iter().map(bits).collect::<Vec<_>>(), want_bits);
                assert_eq!(got.overflow, want.overflow);
                seen[2] += 1;
            }
        }
    }
    assert!(seen.iter().all(|&k| k > 500), "every outcome met: {seen:?}");
}

/// A run's ends in doubt: a pixel centre within an end's doubt is decided
/// by `exact`, every other centre by the end itself. Against a column-by-
/// column reference, for ends placed on, near and away from centres.
#[test]
fn run_ends_in_doubt_are_decided_by_the_exact_test() {
    let (cx, w, d) = (80.0, 160i64, 1e-7);
    let mut rng = StdRng::seed_from_u64(13);
    let mut decided = 0;
    for _ in 0..5000 {
        // An end on a centre, a hair off it, or anywhere.
        let end = |rng: &mut StdRng| {
            let c = rng.random_range(0..w) as f64 + 0.5 - cx;
            match rng.random_range(0..3) {
                0 => c,
                1 => c + rng.random_range(-0.9..0.9) * d,
                _ => c + rng.random_range(-0.5..0.5),
            }
        };
        let (a, b) = (end(&mut rng), end(&mut rng));
        if b - a < 3.0 {
            continue;
        }
        let parity = rng.random_range(0..2i64);
        let exact = |i: i64| i % 2 == parity;
        let mut acc = Acc::default();
        acc.run(&Span { a, b, da: d, db: d }, cx, w, 7, 0.0, None, &exact, |_| false);
        let (mut n, mut si2) = (0u64, 0i64);
        for i in 0..w {
            let du = i as f64 + 0.5 - cx;
            let inside = if (du - a).abs() < d || (du - b).abs() < d {
                decided += 1;
                exact(i)
            } else {
                du > a && du < b
            };
            if inside {
                n += 1;
                si2 += 2 * i;
            }
        }
        assert_eq!((acc.n, acc.si2), (n, si2), "span ({a}, {b}), exact on parity {parity}");
    }
    assert!(decided > 2000, "ends in doubt met: {decided}");
}
