//! Runs and component moments: what the labeller produces and what the
//! features and the goal's extent are computed from. A leaf of the
//! perception folder, so that [`super::segment`], [`super::extent`] and
//! [`super::features`] depend on it and not on each other.

/// A horizontal run of pixels of one class: columns `[x0, x1)` of row `y`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Run {
    pub(super) y: u32,
    pub(super) x0: u32,
    pub(super) x1: u32,
    pub(super) class: u8,
    /// Union-find root after labelling; [`DROPPED`] once outline refinement
    /// has replaced the run.
    pub(super) label: u32,
}

/// Label of a run that outline refinement replaced.
pub(super) const DROPPED: u32 = u32::MAX;

/// Moments of one component.
#[derive(Debug, Clone, Copy)]
pub(super) struct Stats {
    pub(super) area: u64,
    /// Σ 2·(i + 0.5) over the pixels, so that it stays an integer.
    pub(super) sum2u: u64,
    /// Σ 2·(j + 0.5) over the pixels.
    pub(super) sum2v: u64,
    pub(super) u_min: u32,
    pub(super) v_min: u32,
    pub(super) u_max: u32,
    pub(super) v_max: u32,
}

impl Stats {
    pub(super) const EMPTY: Self =
        Self { area: 0, sum2u: 0, sum2v: 0, u_min: u32::MAX, v_min: u32::MAX, u_max: 0, v_max: 0 };

    pub(super) fn add(&mut self, r: &Run) {
        let n = u64::from(r.x1 - r.x0);
        self.area += n;
        // Σ_{i=x0}^{x1-1} (2i + 1) = n·(x0 + x1).
        self.sum2u += n * (u64::from(r.x0) + u64::from(r.x1));
        self.sum2v += n * (2 * u64::from(r.y) + 1);
        self.u_min = self.u_min.min(r.x0);
        self.u_max = self.u_max.max(r.x1 - 1);
        self.v_min = self.v_min.min(r.y);
        self.v_max = self.v_max.max(r.y);
    }
}
