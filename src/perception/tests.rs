use std::f64::consts::TAU;

use image::{DynamicImage, RgbImage};

use super::*;
use crate::geometry::image_polar;
use rand::{Rng, SeedableRng, rngs::StdRng};

// Renderer colours (docs/design.md §4, assets/scenes/default.toml).
const BALL_C: [u8; 3] = [210, 30, 25];
const GOAL_C: [u8; 3] = [30, 60, 200];
const CARPET: [u8; 3] = [40, 140, 50];
const NEGATIVES: [[u8; 3]; 7] = [
    CARPET,
    [235, 235, 235], // lines
    [120, 120, 120], // floor
    [150, 150, 150], // sky
    [45, 45, 50],    // robot
    [0, 0, 0],       // mirror holder
    [220, 220, 220], // goal outside
];

fn shade(c: [u8; 3], s: f64) -> [u8; 3] {
    c.map(|x| (f64::from(x) * s).round().clamp(0.0, 255.0) as u8)
}

fn mix(a: [u8; 3], b: [u8; 3], t: f64) -> [u8; 3] {
    std::array::from_fn(|i| (f64::from(a[i]) * t + f64::from(b[i]) * (1.0 - t)).round() as u8)
}

fn gauss(rng: &mut StdRng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
}

/// Gaussian sensor noise of `sigma` 8-bit levels, rounded and clamped.
fn add_noise(img: &mut RgbImage, sigma: f64, seed: u64) {
    let mut rng = StdRng::seed_from_u64(seed);
    for b in img.iter_mut() {
        *b = (f64::from(*b) + sigma * gauss(&mut rng)).round().clamp(0.0, 255.0) as u8;
    }
}

fn canvas(w: u32, h: u32, bg: [u8; 3]) -> RgbImage {
    RgbImage::from_pixel(w, h, image::Rgb(bg))
}

/// Paints every pixel whose centre satisfies `inside`; returns the count.
fn paint(img: &mut RgbImage, inside: impl Fn(f64, f64) -> bool, colour: impl Fn(f64, f64) -> [u8; 3]) -> u32 {
    let mut n = 0;
    for v in 0..img.height() {
        for u in 0..img.width() {
            let (x, y) = (f64::from(u) + 0.5, f64::from(v) + 0.5);
            if inside(x, y) {
                img.put_pixel(u, v, image::Rgb(colour(x, y)));
                n += 1;
            }
        }
    }
    n
}

fn disc(img: &mut RgbImage, cx: f64, cy: f64, r: f64, c: [u8; 3]) -> u32 {
    paint(img, |x, y| (x - cx).hypot(y - cy) <= r, |_, _| c)
}

fn with_min_area(min_area_px: u32) -> Segmenter {
    Segmenter::new(&PerceptionConfig { min_area_px, ..PerceptionConfig::default() }).unwrap()
}

fn perceive(img: &RgbImage) -> Features {
    with_min_area(4).segment(img.into(), None).unwrap()
}

/// Number of pixels the mask marks as ball and as goal (any component).
fn classified(seg: &Segmenter) -> (usize, usize) {
    let mask = seg.render_mask().unwrap();
    let ball = mask.pixels().filter(|p| p.0[0] > 0).count();
    let goal = mask.pixels().filter(|p| p.0[2] > 0).count();
    (ball, goal)
}

/// Class of one pixel: (is ball, is goal).
fn class_of(seg: &mut Segmenter, c: [u8; 3]) -> (bool, bool) {
    let f = seg.segment(ImageView::new(&c, 1, 1, 3).unwrap(), None).unwrap();
    (f.ball.visible, f.goal.blob.visible)
}

/// Angle difference a − b folded into (−180, 180] (deg).
fn ang_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

#[test]
fn shadowed_disc_centroid_and_area() {
    let (cx, cy, r) = (101.3, 77.6, 25.0);
    let mut img = canvas(240, 180, CARPET);
    // Left half in shadow at 35 % brightness, right half lit.
    let n =
        paint(&mut img, |x, y| (x - cx).hypot(y - cy) <= r, |x, _| if x < cx { shade(BALL_C, 0.35) } else { BALL_C });
    let f = perceive(&img);
    assert!(f.ball.visible);
    assert!(!f.goal.blob.visible);
    // Every drawn pixel counts, shaded or not.
    assert_eq!(f.ball.area_px, n);
    // Bounds: 2 % in area, 0.1 px in position; the pixel-sampled disc's digitisation error
    // for r = 25 px is a few hundredths of a pixel and under 1 % in area.
    let area = std::f64::consts::PI * r * r;
    assert!((f64::from(f.ball.area_px) - area).abs() < 0.02 * area);
    assert!((f.ball.u_px - cx).abs() < 0.1, "u {}", f.ball.u_px);
    assert!((f.ball.v_px - cy).abs() < 0.1, "v {}", f.ball.v_px);
    // Columns/rows whose centre lies within r: u 76.5 ≥ 76.3 … 125.5 ≤ 126.3,
    // v 53.5 ≥ 52.6 … 102.5 ≤ 102.6.
    assert_eq!(f.ball.bbox, BBox { u_min: 76, v_min: 53, u_max: 125, v_max: 102 });
}

/// Paints a disc anti-aliased with 8 × 8 samples per pixel (finer than
/// the renderer's 2 × 2), each sample `fg(x, y)` inside and `bg(x, y)`
/// outside, averaged like the renderer does. Returns its exact area (px).
fn aa_disc(
    img: &mut RgbImage,
    (cx, cy, r): (f64, f64, f64),
    fg: impl Fn(f64, f64) -> [u8; 3],
    bg: impl Fn(f64, f64) -> [u8; 3],
) -> f64 {
    const S: u32 = 8;
    for v in 0..img.height() {
        for u in 0..img.width() {
            let mut acc = [0.0f64; 3];
            for k in 0..S * S {
                let x = f64::from(u) + (f64::from(k % S) + 0.5) / f64::from(S);
                let y = f64::from(v) + (f64::from(k / S) + 0.5) / f64::from(S);
                let c = if (x - cx).hypot(y - cy) <= r { fg(x, y) } else { bg(x, y) };
                acc.iter_mut().zip(c).for_each(|(a, c)| *a += f64::from(c));
            }
            let px = acc.map(|a| (a / f64::from(S * S)).round() as u8);
            img.put_pixel(u, v, image::Rgb(px));
        }
    }
    std::f64::consts::PI * r * r
}

/// Discs not made by our renderer: anti-aliased at 8 × 8, shaded from
/// lit to 35 % across a random light direction, on carpet, on the grey
/// floor, on the robot's black, and across a white line, without and
/// with σ = 10 noise. With outline refinement the pixel count is
/// unbiased and the sub-pixel area is within 10 % of πr² on every disc;
/// the colour rule alone counts low (the shaded rim fails it).
#[test]
fn anti_aliased_discs_have_unbiased_area() {
    let mut rng = StdRng::seed_from_u64(3);
    let mut raw_seg = Segmenter::new(&PerceptionConfig { refine_edges: false, ..Default::default() }).unwrap();
    let mut seg = Segmenter::new(&PerceptionConfig::default()).unwrap();
    let (mut raw_err, mut count_err, mut worst_cov, mut worst_centre) = (vec![], vec![], 0.0f64, [0.0f64; 2]);
    for k in 0..80 {
        let (cx, cy, r) = (rng.random_range(14.0..18.0), rng.random_range(14.0..18.0), rng.random_range(3.0..9.0));
        let light: f64 = rng.random_range(0.0..TAU);
        let fg = |x: f64, y: f64| {
            let t = ((x - cx) * light.cos() + (y - cy) * light.sin()) / r; // −1 … 1
            shade(BALL_C, 0.35 + 0.65 * (0.5 + 0.5 * t))
        };
        let backgrounds: [&dyn Fn(f64, f64) -> [u8; 3]; 4] =
            [&|_, _| CARPET, &|_, _| [111, 111, 111], &|_, _| [45, 45, 50], &|x, _| {
                if (x - cx + 1.3).abs() < 1.5 { [235, 235, 235] } else { CARPET }
            }];
        let mut img = canvas(32, 32, CARPET);
        let area = aa_disc(&mut img, (cx, cy, r), fg, backgrounds[k % 4]);
        if k % 2 == 1 {
            add_noise(&mut img, 10.0, k as u64);
        }
        let raw = raw_seg.segment((&img).into(), None).unwrap().ball;
        let got = seg.segment((&img).into(), None).unwrap().ball;
        raw_err.push((f64::from(raw.area_px) - area) / area);
        count_err.push((f64::from(got.area_px) - area) / area);
        let cov = (got.coverage_px - area) / area;
        worst_cov = worst_cov.max(cov.abs());
        // The disc's centroid is its centre; shading pulls the rule's
        // blob to the lit side. Measured worst: 0.33 px by the rule
        // alone, 0.24 px refined (σ = 10 included).
        let off = |b: &Blob| (b.u_px - cx).hypot(b.v_px - cy);
        worst_centre = [worst_centre[0].max(off(&raw)), worst_centre[1].max(off(&got))];
        assert!(off(&got) <= 0.35, "disc {k} (r {r:.2} px): centroid {:.2} px off", off(&got));
        assert!(cov.abs() <= 0.10, "disc {k} (r {r:.2} px): sub-pixel area {:.1} vs {area:.1}", got.coverage_px);
    }
    let mean = |e: &[f64]| e.iter().sum::<f64>() / e.len() as f64;
    // Per background: the rule alone measured −5 % on carpet, +5 % on
    // the robot's black, −5 % across the line; refined within ±1.6 %.
    for (b, name) in ["carpet", "floor", "robot", "line"].iter().enumerate() {
        let pick = |e: &[f64]| e.iter().skip(b).step_by(4).copied().collect::<Vec<_>>();
        let (rule, refined) = (mean(&pick(&raw_err)), mean(&pick(&count_err)));
        eprintln!("{name}: mean area error, rule alone {:+.1} %, refined {:+.1} %", 100.0 * rule, 100.0 * refined);
        assert!(refined.abs() < 0.025, "{name}: refined count biased by {:+.3}", refined);
        if *name != "floor" {
            assert!(rule.abs() > 0.03, "{name}: these discs should bias the rule alone, got {rule:+.3}");
        }
    }
    eprintln!(
        "worst sub-pixel area error {:.1} %; worst centroid, rule alone {:.2} px, refined {:.2} px",
        100.0 * worst_cov,
        worst_centre[0],
        worst_centre[1]
    );
}

/// A column of half-ball, half-goal blends between a red and a blue
/// block: each blend pixel joins one blob at most.
#[test]
fn a_ball_goal_blend_joins_one_blob_at_most() {
    let mut img = canvas(20, 14, CARPET);
    for v in 2..12 {
        for u in 2..13 {
            let c = match u {
                2..=6 => BALL_C,
                7 => [120, 45, 112],
                _ => GOAL_C,
            };
            img.put_pixel(u, v, image::Rgb(c));
        }
    }
    let mut seg = Segmenter::new(&PerceptionConfig::default()).unwrap();
    let f = seg.segment((&img).into(), None).unwrap();
    let ball = seg.colour_mask(Colour::Ball, 1).unwrap();
    let goal = seg.colour_mask(Colour::Goal, 1).unwrap();
    assert!(ball.iter().zip(&goal).all(|(b, g)| !(b & g)), "a pixel in both blobs");
    let blend_taken = (2..12).filter(|&v| ball[v * 20 + 7] || goal[v * 20 + 7]).count();
    assert_eq!(f.ball.area_px + f.goal.blob.area_px, 2 * 50 + blend_taken as u32);
}

#[test]
fn largest_red_blob_is_kept() {
    let mut img = canvas(200, 150, CARPET);
    let small = disc(&mut img, 150.5, 100.5, 7.0, BALL_C);
    let big = disc(&mut img, 50.5, 50.5, 12.0, BALL_C);
    assert!(small < big);
    let f = perceive(&img);
    assert_eq!(f.ball.area_px, big);
    assert!((f.ball.u_px - 50.5).abs() < 1e-9 && (f.ball.v_px - 50.5).abs() < 1e-9);
}

#[test]
fn diagonal_neighbours_join_8_connectivity() {
    // Two 3×3 squares that touch only at a corner: one component of 18.
    let mut img = canvas(40, 40, CARPET);
    paint(&mut img, |x, y| (10.0..13.0).contains(&x) && (10.0..13.0).contains(&y), |_, _| BALL_C);
    paint(&mut img, |x, y| (13.0..16.0).contains(&x) && (13.0..16.0).contains(&y), |_, _| BALL_C);
    let f = with_min_area(10).segment((&img).into(), None).unwrap();
    assert!(f.ball.visible);
    assert_eq!(f.ball.area_px, 18);

    // The same touching anti-diagonally (the other corner).
    let mut img = canvas(40, 40, CARPET);
    paint(&mut img, |x, y| (13.0..16.0).contains(&x) && (10.0..13.0).contains(&y), |_, _| GOAL_C);
    paint(&mut img, |x, y| (10.0..13.0).contains(&x) && (13.0..16.0).contains(&y), |_, _| GOAL_C);
    let f = with_min_area(10).segment((&img).into(), None).unwrap();
    assert_eq!(f.goal.blob.area_px, 18);

    // A staircase line of single pixels is one component.
    let mut img = canvas(40, 40, CARPET);
    for k in 0..12 {
        img.put_pixel(30 - k, 5 + k, image::Rgb(BALL_C));
    }
    let f = with_min_area(12).segment((&img).into(), None).unwrap();
    assert_eq!(f.ball.area_px, 12);

    // One background column between the squares separates them.
    let mut img = canvas(40, 40, CARPET);
    paint(&mut img, |x, y| (10.0..13.0).contains(&x) && (10.0..13.0).contains(&y), |_, _| BALL_C);
    paint(&mut img, |x, y| (14.0..17.0).contains(&x) && (13.0..16.0).contains(&y), |_, _| BALL_C);
    assert!(!with_min_area(10).segment((&img).into(), None).unwrap().ball.visible);
    assert_eq!(with_min_area(9).segment((&img).into(), None).unwrap().ball.area_px, 9);

    // A red run touching a blue run does not join it.
    let mut img = canvas(40, 40, CARPET);
    paint(&mut img, |x, y| (10.0..20.0).contains(&x) && (10.0..11.0).contains(&y), |_, _| BALL_C);
    paint(&mut img, |x, y| (10.0..20.0).contains(&x) && (11.0..12.0).contains(&y), |_, _| GOAL_C);
    let f = perceive(&img);
    assert_eq!((f.ball.area_px, f.goal.blob.area_px), (10, 10));
}

#[test]
fn blob_below_min_area_is_not_visible() {
    let mut img = canvas(20, 20, CARPET);
    for u in 5..8 {
        img.put_pixel(u, 5, image::Rgb(BALL_C));
    }
    let f = perceive(&img);
    assert!(!f.ball.visible);
    assert_eq!(f.ball, Blob::default());
    img.put_pixel(8, 6, image::Rgb(BALL_C));
    assert_eq!(perceive(&img).ball.area_px, 4);
}

#[test]
fn renderer_colours_at_every_shade() {
    let mut seg = with_min_area(1);
    for k in 0..=14 {
        let s = 0.30 + 0.05 * f64::from(k);
        assert_eq!(class_of(&mut seg, shade(BALL_C, s)), (true, false), "ball at {s}");
        assert_eq!(class_of(&mut seg, shade(GOAL_C, s)), (false, true), "goal at {s}");
        for (i, &a) in NEGATIVES.iter().enumerate() {
            assert_eq!(class_of(&mut seg, shade(a, s)), (false, false), "{a:?} at {s}");
            // Anti-aliased edges between background colours.
            for &b in &NEGATIVES[i + 1..] {
                for t in [0.25, 0.5, 0.75] {
                    let c = shade(mix(a, b, t), s);
                    assert_eq!(class_of(&mut seg, c), (false, false), "{c:?}");
                }
            }
        }
    }
}

#[test]
fn noisy_background_has_no_ball_or_goal() {
    // 7 background colours × 4 shades in 80×60 tiles, σ = 10 noise.
    let shades = [0.35, 0.45, 0.7, 1.0];
    let mut img = canvas(560, 240, [0, 0, 0]);
    for (i, &c) in NEGATIVES.iter().enumerate() {
        for (j, &s) in shades.iter().enumerate() {
            let (u0, v0) = (80.0 * i as f64, 60.0 * j as f64);
            paint(&mut img, |x, y| (u0..u0 + 80.0).contains(&x) && (v0..v0 + 60.0).contains(&y), |_, _| shade(c, s));
        }
    }
    add_noise(&mut img, 10.0, 7);
    let mut seg = with_min_area(4);
    let f = seg.segment((&img).into(), None).unwrap();
    assert!(!f.ball.visible, "{:?}", f.ball);
    assert!(!f.goal.blob.visible, "{:?}", f.goal);
    // Single flickering pixels are allowed, but rare: the worst tile
    // (robot, for blue) measures under 1 %, so under 0.3 % overall.
    let (ball, goal) = classified(&seg);
    let n = (560 * 240) as f64;
    assert!((ball as f64) < 0.003 * n && (goal as f64) < 0.003 * n, "{ball} {goal}");
}

#[test]
fn noisy_shaded_ball_and_goal_still_count() {
    // Bounds from the rule margins: ≥ 96 % of 35 %-shade ball pixels and
    // ≥ 98 % of 45 %-shade goal pixels pass under σ = 10 (measured).
    let mut img = canvas(200, 100, CARPET);
    let nb = paint(&mut img, |x, _| x < 100.0, |_, _| shade(BALL_C, 0.35));
    let ng = paint(&mut img, |x, _| x >= 100.0, |_, _| shade(GOAL_C, 0.45));
    add_noise(&mut img, 10.0, 11);
    let mut seg = with_min_area(4);
    let f = seg.segment((&img).into(), None).unwrap();
    let (ball, goal) = classified(&seg);
    assert!(ball as f64 > 0.94 * f64::from(nb), "ball {ball}/{nb}");
    assert!(goal as f64 > 0.96 * f64::from(ng), "goal {goal}/{ng}");
    assert!(f64::from(f.ball.area_px) > 0.9 * f64::from(nb));
    assert!(f64::from(f.goal.blob.area_px) > 0.9 * f64::from(ng));
}

#[test]
fn theta_convention() {
    // 101×101: default centre (50.5, 50.5) is the centre of pixel (50, 50).
    let cases = [
        ((50.5, 20.5), 0.0),
        ((20.5, 50.5), 90.0),
        ((80.5, 50.5), -90.0),
        ((50.5, 80.5), 180.0),
        ((30.5, 30.5), 45.0),
        ((70.5, 70.5), -135.0),
    ];
    for ((u, v), want) in cases {
        let mut img = canvas(101, 101, CARPET);
        disc(&mut img, u, v, 2.0, BALL_C);
        let f = perceive(&img);
        assert_eq!(f.centre_px, [50.5, 50.5]);
        assert!((f.ball.u_px - u).abs() < 1e-9 && (f.ball.v_px - v).abs() < 1e-9);
        // Exact values: the centroid is an exact pixel centre.
        assert!((f.ball.theta_deg - want).abs() < 1e-9, "({u}, {v}): {}", f.ball.theta_deg);
        assert!((f.ball.theta_rad - want.to_radians()).abs() < 1e-12);
        let r = (u - 50.5f64).hypot(v - 50.5);
        assert!((f.ball.r_px - r).abs() < 1e-9);
        assert_eq!(f.ball.polar(), Some((f.ball.r_px, f.ball.theta_rad)));
    }
}

/// Blue annular sector `r ∈ [r0, r1]`, `θ ∈ [lo, lo + span]` (deg) about
/// the centre of a 300×300 image; returns the perceived goal.
fn sector(r0: f64, r1: f64, lo: f64, span: f64) -> GoalBlob {
    let c = 150.0;
    let mut img = canvas(300, 300, CARPET);
    paint(
        &mut img,
        |x, y| {
            let (dx, dy) = (x - c, y - c);
            let r = dx.hypot(dy);
            let t = image_polar(dx, dy).1.to_degrees();
            (r0..=r1).contains(&r) && (t - lo).rem_euclid(360.0) <= span
        },
        |_, _| GOAL_C,
    );
    perceive(&img).goal
}

#[test]
fn goal_min_radius_and_angular_width() {
    // Bounds: pixel centres sample the sector, so the nearest one is
    // within half a pixel diagonal (0.71 px) outside r0, and the outermost
    // directions within one pixel pitch at r1 (< 0.5° at 120 px) inside.
    for (lo, span, dir) in [
        (20.0, 60.0, 50.0),
        (150.0, 60.0, 180.0),  // straddles ±180°
        (-100.0, 250.0, 25.0), // wider than 180°
        (-30.0, 30.0, -15.0),
    ] {
        let g = sector(60.0, 120.0, lo, span);
        assert!(g.blob.visible);
        assert!((60.0..60.71).contains(&g.min_r_px), "{lo}+{span}: r {}", g.min_r_px);
        assert!(g.width_deg <= span && g.width_deg > span - 1.0, "{lo}+{span}: width {}", g.width_deg);
        assert!((g.width_rad.to_degrees() - g.width_deg).abs() < 1e-9);
        assert!(ang_diff(g.blob.theta_deg, dir).abs() < 0.5, "{lo}+{span}: dir {}", g.blob.theta_deg);
    }
    // A full ring is 360° wide.
    let g = sector(60.0, 80.0, -180.0, 360.0);
    assert!(g.width_deg > 359.0, "{}", g.width_deg);
}

#[test]
fn custom_centre() {
    let mut img = canvas(300, 200, CARPET);
    disc(&mut img, 100.5, 40.5, 3.0, BALL_C);
    let mut seg = with_min_area(4);
    let f = seg.segment((&img).into(), Some((100.5, 90.5))).unwrap();
    assert_eq!(f.centre_px, [100.5, 90.5]);
    assert!((f.ball.r_px - 50.0).abs() < 1e-9);
    assert!(f.ball.theta_deg.abs() < 1e-9);
    // About the default centre (150, 100) it is up and to the left.
    let f = seg.segment((&img).into(), None).unwrap();
    assert_eq!(f.centre_px, [150.0, 100.0]);
    assert!((f.ball.theta_deg - (49.5f64).atan2(59.5).to_degrees()).abs() < 1e-9);
    assert!(matches!(seg.segment((&img).into(), Some((f64::NAN, 1.0))), Err(PerceptionError::Centre { .. })));
}

#[test]
fn bad_buffers_are_typed_errors() {
    let e = ImageView::new(&[0; 10], 2, 2, 3).unwrap_err();
    assert!(matches!(e, PerceptionError::BufferSize { expected: 12, actual: 10, .. }));
    let msg = e.to_string();
    assert!(msg.contains("10") && msg.contains("12") && msg.contains("2×2"), "{msg}");
    let e = ImageView::new(&[0; 8], 2, 2, 2).unwrap_err();
    assert!(matches!(e, PerceptionError::Channels { channels: 2 }));
    assert!(e.to_string().contains('2'));
    assert!(matches!(ImageView::new(&[], 0, 5, 3), Err(PerceptionError::EmptyImage { width: 0, height: 5 })));
    assert!(ImageView::new(&[0; 16], 2, 2, 4).is_ok());
}

#[test]
fn bad_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = canvas(64, 48, CARPET);
    disc(&mut img, 20.0, 20.0, 8.0, BALL_C);
    let good = dir.path().join("good.png");
    img.save(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cfg = PerceptionConfig::default();
    assert!(perceive_file(&good, &cfg, None, None).unwrap().ball.visible);

    for cut in [bytes.len() / 2, 40, 8, 3] {
        let bad = dir.path().join(format!("cut{cut}.png"));
        std::fs::write(&bad, &bytes[..cut]).unwrap();
        let e = load_image(&bad).unwrap_err();
        assert!(matches!(e, PerceptionError::Decode { .. }), "{cut}: {e}");
        assert!(e.to_string().contains(&format!("cut{cut}.png")));
        assert!(perceive_file(&bad, &cfg, None, None).is_err());
    }
    let text = dir.path().join("notes.png");
    std::fs::write(&text, "not an image at all").unwrap();
    assert!(matches!(load_image(&text), Err(PerceptionError::Decode { .. })));
    let missing = dir.path().join("missing.png");
    let e = perceive_file(&missing, &cfg, None, None).unwrap_err();
    assert!(matches!(e, PerceptionError::Read { .. }));
    assert!(e.to_string().contains("missing.png"));
}

/// Photographs and camera tools write more than PNG: the same frame saved
/// losslessly as BMP, TIFF, WebP, GIF (its palette holds the frame's few
/// colours exactly) or RGBA and 16-bit PNG loads to the same pixels, so the
/// segmenter reports the same features. A file's extension does not matter.
#[test]
fn every_lossless_format_gives_the_same_features() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = canvas(64, 48, CARPET);
    disc(&mut img, 20.0, 20.0, 8.0, BALL_C);
    let cfg = PerceptionConfig::default();
    let png = dir.path().join("frame.png");
    img.save(&png).unwrap();
    let want = perceive_file(&png, &cfg, None, None).unwrap();
    assert!(want.ball.visible);
    let rgba = image::DynamicImage::ImageRgb8(img.clone()).into_rgba8();
    let deep = image::DynamicImage::ImageRgb8(img.clone()).into_rgb16();
    for (name, format) in [
        ("frame.bmp", image::ImageFormat::Bmp),
        ("frame.tiff", image::ImageFormat::Tiff),
        ("frame.webp", image::ImageFormat::WebP),
        ("frame.gif", image::ImageFormat::Gif),
        ("frame_tiff.png", image::ImageFormat::Tiff),
    ] {
        let path = dir.path().join(name);
        img.save_with_format(&path, format).unwrap();
        assert_eq!(load_image(&path).unwrap(), img, "{name}");
        assert_eq!(perceive_file(&path, &cfg, None, None).unwrap(), want, "{name}");
    }
    for (name, other) in [("rgba.png", image::DynamicImage::ImageRgba8(rgba)), ("deep.png", deep.into())] {
        let path = dir.path().join(name);
        other.save(&path).unwrap();
        assert_eq!(load_image(&path).unwrap(), img, "{name}");
    }
}

#[test]
fn mask_png_is_colour_coded_and_atomic() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = canvas(80, 60, CARPET);
    disc(&mut img, 20.5, 20.5, 6.0, BALL_C);
    disc(&mut img, 60.5, 20.5, 3.0, BALL_C);
    disc(&mut img, 40.5, 45.5, 5.0, GOAL_C);
    let mut seg = with_min_area(4);
    let out = dir.path().join("mask.png");
    assert!(matches!(seg.write_mask(&out), Err(PerceptionError::NoFrame)));
    seg.segment((&img).into(), None).unwrap();
    seg.write_mask(&out).unwrap();
    seg.write_mask(&out).unwrap(); // overwrites
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["mask.png"], "temporary file left behind");
    let mask = load_image(&out).unwrap();
    assert_eq!(mask.dimensions(), (80, 60));
    assert_eq!(mask.get_pixel(20, 20).0, [255, 0, 0]);
    assert_eq!(mask.get_pixel(60, 20).0, [96, 0, 0]);
    assert_eq!(mask.get_pixel(40, 45).0, [0, 0, 255]);
    assert_eq!(mask.get_pixel(2, 2).0, [0, 0, 0]);
    let lit = mask.pixels().filter(|p| p.0 != [0, 0, 0]).count();
    let want = img.pixels().filter(|p| p.0 != CARPET).count();
    assert_eq!(lit, want);
    let e = seg.write_mask(&dir.path().join("no/such/dir/m.png")).unwrap_err();
    assert!(matches!(e, PerceptionError::Write(_)));
}

#[test]
fn rgba_dynamic_and_reuse_agree() {
    let mut img = canvas(120, 90, CARPET);
    disc(&mut img, 30.0, 40.0, 9.0, shade(BALL_C, 0.6));
    paint(&mut img, |x, y| x > 70.0 && y < 20.0, |_, _| GOAL_C);
    add_noise(&mut img, 10.0, 3);
    let fresh = perceive(&img);
    assert!(fresh.ball.visible && fresh.goal.blob.visible);

    let mut seg = with_min_area(4);
    // A different frame first, to dirty the buffers.
    let mut other = canvas(333, 17, GOAL_C);
    disc(&mut other, 5.0, 5.0, 4.0, BALL_C);
    seg.segment((&other).into(), None).unwrap();
    assert_eq!(seg.segment((&img).into(), None).unwrap(), fresh);

    let rgba = DynamicImage::ImageRgb8(img.clone()).into_rgba8();
    assert_eq!(seg.segment((&rgba).into(), None).unwrap(), fresh);
    let dynamic = DynamicImage::ImageRgb8(img.clone());
    assert_eq!(seg.segment_image(&dynamic, None).unwrap(), fresh);
    let wide = DynamicImage::ImageRgb16(DynamicImage::ImageRgb8(img).into_rgb16());
    assert_eq!(seg.segment_image(&wide, None).unwrap(), fresh);
}

#[test]
fn config_is_validated() {
    let mut cfg = PerceptionConfig::default();
    assert!(cfg.validate().is_ok());
    cfg.goal.min_ratio = 1.5;
    let e = Segmenter::new(&cfg).unwrap_err();
    assert!(e.to_string().contains("perception.goal.min_ratio") && e.to_string().contains("1.5"));
    let mut cfg = PerceptionConfig::default();
    cfg.ball.min_margin = 0;
    assert!(matches!(cfg.validate(), Err(crate::scene::SceneError::Invalid { key: "perception.ball.min_margin", .. })));
    let cfg = PerceptionConfig { min_area_px: 0, ..PerceptionConfig::default() };
    assert!(cfg.validate().is_err());
}

#[test]
fn features_serialise_to_json() {
    let mut img = canvas(40, 40, CARPET);
    disc(&mut img, 10.0, 20.0, 3.0, GOAL_C);
    let v = serde_json::to_value(perceive(&img)).unwrap();
    assert_eq!(v["ball"]["visible"], false);
    assert_eq!(v["goal"]["visible"], true);
    assert_eq!(v["goal"]["theta_deg"], 90.0);
    assert!(v["goal"]["min_r_px"].as_f64().unwrap() > 6.0);
    assert_eq!(v["centre_px"], serde_json::json!([20.0, 20.0]));
}
