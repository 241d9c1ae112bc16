//! The interval sets of [`super`]'s rows: where on a pixel row an object's
//! tests hold, as disjoint intervals of column offsets (px), each end with
//! the doubt within which a pixel centre is decided by the per-pixel test.

/// Most intervals a row's set can hold: the rim's run, split by the body's
/// disc, by a convex plane and by the goal floor's cone.
pub(super) const MAX_SPANS: usize = 6;

/// A set of column offsets `du` (px) on one row: disjoint open intervals in
/// increasing order, each end with its doubt (a pixel centre within the
/// doubt of an end is decided by the per-pixel test).
#[derive(Debug, Clone, Copy)]
pub(super) struct Spans {
    pub(super) n: usize,
    iv: [Span; MAX_SPANS],
    /// A cut found no room: the set is a superset, so the row is decided
    /// pixel by pixel.
    pub(super) overflow: bool,
}

/// One interval `(a, b)` (px) and the doubts of its ends (px).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Span {
    pub(super) a: f64,
    pub(super) b: f64,
    pub(super) da: f64,
    pub(super) db: f64,
}

impl Span {
    /// Intersect with `(a, b)`, an end taken from it getting the doubt `d`;
    /// whether anything is left (a NaN end is never taken).
    #[inline(always)]
    pub(super) fn keep(&mut self, a: f64, b: f64, d: f64) -> bool {
        if a > self.a {
            (self.a, self.da) = (a, d);
        }
        if b < self.b {
            (self.b, self.db) = (b, d);
        }
        self.a < self.b
    }
}

/// Where a sign test holds on a row: inside `(a, b)`, outside it, everywhere
/// or nowhere; `doubt` is the doubt of both ends (px).
#[derive(Debug, Clone, Copy)]
pub(super) enum Half {
    Inside(f64, f64, f64),
    Outside(f64, f64, f64),
    All,
    Nothing,
}

impl Spans {
    pub(super) fn new(a: f64, b: f64, da: f64, db: f64) -> Self {
        let mut s = Self { n: 0, iv: [Span::default(); MAX_SPANS], overflow: false };
        s.reset(a, b, da, db);
        s
    }

    /// Start over as `(a, b)`, in place (the rows reuse one set: a new one
    /// costs its whole array).
    #[inline(always)]
    pub(super) fn reset(&mut self, a: f64, b: f64, da: f64, db: f64) {
        self.overflow = false;
        self.n = 0;
        if a < b {
            self.iv[0] = Span { a, b, da, db };
            self.n = 1;
        }
    }

    pub(super) fn spans(&self) -> &[Span] {
        &self.iv[..self.n]
    }

    /// Intersect with `(a, b)`.
    #[inline(always)]
    pub(super) fn keep(&mut self, a: f64, b: f64, d: f64) {
        let mut n = 0;
        for k in 0..self.n {
            let mut s = self.iv[k];
            if s.keep(a, b, d) {
                self.iv[n] = s;
                n += 1;
            }
        }
        self.n = n;
    }

    /// Remove `[a, b]`.
    #[inline(always)]
    pub(super) fn cut(&mut self, a: f64, b: f64, d: f64) {
        // Nothing to remove (NaN ends included).
        if a.is_nan() || b.is_nan() || a >= b {
            return;
        }
        let mut k = 0;
        while k < self.n {
            let s = self.iv[k];
            if b <= s.a || a >= s.b {
                k += 1;
                continue;
            }
            let (left, right) = (Span { b: a, db: d, ..s }, Span { a: b, da: d, ..s });
            match (left.a < left.b, right.a < right.b) {
                (true, true) if self.n < MAX_SPANS => {
                    // (Most cuts are in the last span: no call to move nothing.)
                    if k + 1 < self.n {
                        self.iv.copy_within(k + 1..self.n, k + 2);
                    }
                    self.iv[k] = left;
                    self.iv[k + 1] = right;
                    self.n += 1;
                    k += 2;
                }
                // No room: keep the span whole and say so.
                (true, true) => {
                    self.overflow = true;
                    k += 1;
                }
                (true, false) => {
                    self.iv[k] = left;
                    k += 1;
                }
                (false, true) => {
                    self.iv[k] = right;
                    k += 1;
                }
                (false, false) => {
                    if k + 1 < self.n {
                        self.iv.copy_within(k + 1..self.n, k);
                    }
                    self.n -= 1;
                }
            }
        }
    }

    #[inline(always)]
    pub(super) fn apply(&mut self, h: Half) {
        match h {
            Half::Inside(a, b, d) => self.keep(a, b, d),
            Half::Outside(a, b, d) => self.cut(a, b, d),
            Half::All => {}
            Half::Nothing => self.n = 0,
        }
    }

    /// Remove where the test holds.
    #[inline(always)]
    pub(super) fn remove(&mut self, h: Half) {
        match h {
            Half::Inside(a, b, d) => self.cut(a, b, d),
            Half::Outside(a, b, d) => self.keep(a, b, d),
            Half::All => self.n = 0,
            Half::Nothing => {}
        }
    }
}
