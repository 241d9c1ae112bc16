//! Labelling: rows cut into runs of one class, touching runs joined into
//! components, the largest of each colour kept and its outline refined.

use super::colour::{BALL, NONE, Rule, classify_row};
use super::edges::{EdgeRefiner, Window};
use super::extent::goal_extent;
use super::features::{Blob, Features, GoalBlob};
use super::runs::{DROPPED, Run, Stats};
use super::{ImageView, PerceptionConfig, PerceptionError};

/// What is kept of the last frame, for the mask.
#[derive(Debug, Clone, Copy)]
pub(super) struct LastFrame {
    pub(super) width: u32,
    pub(super) height: u32,
    /// Root label of the kept ball and goal components.
    pub(super) kept: [Option<u32>; 2],
}

/// The colour-blob segmenter. Owns its scratch buffers; reuse one across
/// frames (of any size) so that steady-state segmentation allocates nothing.
#[derive(Debug, Clone)]
pub struct Segmenter {
    cfg: PerceptionConfig,
    ball: Rule,
    goal: Rule,
    /// Class of each pixel of the current row.
    row_class: Vec<u8>,
    /// All runs of the frame, in raster order.
    pub(super) runs: Vec<Run>,
    /// Union-find parent of each run label.
    parent: Vec<u32>,
    /// Moments indexed by root label.
    pub(super) stats: Vec<Stats>,
    /// Angular intervals `[start, end]` (rad) of the kept goal runs.
    arcs: Vec<(f64, f64)>,
    /// Outline refinement and the runs it emits.
    edges: EdgeRefiner,
    refined: Vec<Run>,
    /// Sub-pixel area of each refined kept component (px).
    coverage: [Option<f64>; 2],
    /// The refined ball's runs (row order), which the goal may not take.
    claimed: Vec<Run>,
    pub(super) last: Option<LastFrame>,
}

impl Segmenter {
    /// A segmenter for `cfg`, after [`PerceptionConfig::validate`].
    pub fn new(cfg: &PerceptionConfig) -> Result<Self, PerceptionError> {
        cfg.validate()?;
        Ok(Self {
            cfg: cfg.clone(),
            ball: Rule::new(&cfg.ball),
            goal: Rule::new(&cfg.goal),
            row_class: Vec::new(),
            runs: Vec::new(),
            parent: Vec::new(),
            stats: Vec::new(),
            arcs: Vec::new(),
            edges: EdgeRefiner::default(),
            refined: Vec::new(),
            coverage: [None; 2],
            claimed: Vec::new(),
            last: None,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &PerceptionConfig {
        &self.cfg
    }

    /// Segments one frame. `centre` is the image centre for the polar
    /// coordinates (px); `None` means `(W/2, H/2)`.
    ///
    /// ```
    /// use omni_keeper::perception::{ImageView, PerceptionConfig, Segmenter};
    ///
    /// // A 64×48 grey frame with a 4×4 red square whose centre is 10 px
    /// // to the left of the image centre (32, 24).
    /// let (w, h) = (64u32, 48u32);
    /// let mut rgb = vec![120u8; (w * h * 3) as usize];
    /// for v in 22..26 {
    ///     for u in 20..24 {
    ///         let i = ((v * w + u) * 3) as usize;
    ///         rgb[i..i + 3].copy_from_slice(&[210, 30, 25]);
    ///     }
    /// }
    /// let mut seg = Segmenter::new(&PerceptionConfig::default()).unwrap();
    /// let f = seg.segment(ImageView::new(&rgb, w, h, 3).unwrap(), None).unwrap();
    /// assert!(f.ball.visible && !f.goal.blob.visible);
    /// assert_eq!(f.ball.area_px, 16);
    /// assert_eq!((f.ball.u_px, f.ball.v_px), (22.0, 24.0));
    /// assert_eq!((f.ball.r_px, f.ball.theta_deg), (10.0, 90.0)); // image-left is +90°
    /// ```
    pub fn segment(&mut self, img: ImageView<'_>, centre: Option<(f64, f64)>) -> Result<Features, PerceptionError> {
        let centre = centre.unwrap_or((f64::from(img.width) / 2.0, f64::from(img.height) / 2.0));
        if !(centre.0.is_finite() && centre.1.is_finite()) {
            return Err(PerceptionError::Centre { cx: centre.0, cy: centre.1 });
        }
        self.last = None;
        self.label(&img);
        self.coverage = [None; 2];
        self.claimed.clear();
        let mut kept = self.measure();
        if self.cfg.refine_edges {
            kept = self.refine(&img, kept);
        }

        let cov = self.coverage;
        let ball = kept[0].map_or(Blob::default(), |root| Blob::from_stats(&self.stats[root as usize], centre, cov[0]));
        let goal = kept[1].map_or(GoalBlob::default(), |root| {
            let blob = Blob::from_stats(&self.stats[root as usize], centre, cov[1]);
            let (min_r, width) = goal_extent(self.runs.iter().filter(|r| r.label == root), centre, &mut self.arcs);
            GoalBlob { blob, min_r_px: min_r, width_rad: width, width_deg: width.to_degrees() }
        });
        self.last = Some(LastFrame { width: img.width, height: img.height, kept });
        Ok(Features { width_px: img.width, height_px: img.height, centre_px: [centre.0, centre.1], ball, goal })
    }

    /// Pass 1: classify, cut rows into runs, join touching runs.
    fn label(&mut self, img: &ImageView<'_>) {
        let Self { ball, goal, row_class, runs, parent, .. } = self;
        let w = img.width as usize;
        let stride = w * img.channels;
        runs.clear();
        parent.clear();
        row_class.clear();
        row_class.resize(w, NONE);

        // Runs of the previous row: runs[prev.0..prev.1].
        let mut prev = (0usize, 0usize);
        for (y, row) in img.data.chunks_exact(stride).enumerate() {
            let any = if img.channels == 3 {
                classify_row::<3>(row, row_class, ball, goal)
            } else {
                classify_row::<4>(row, row_class, ball, goal)
            };
            let cur_start = runs.len();
            if any != NONE {
                let mut j = prev.0;
                let mut x = 0usize;
                while x < w {
                    let k = row_class[x];
                    if k == NONE {
                        x += 1;
                        continue;
                    }
                    let x0 = x;
                    x += 1;
                    while x < w && row_class[x] == k {
                        x += 1;
                    }
                    let (x0, x1) = (x0 as u32, x as u32);
                    let id = runs.len() as u32;
                    runs.push(Run { y: y as u32, x0, x1, class: k, label: id });
                    parent.push(id);
                    // A run of the row above touches [x0, x1) (8-connected)
                    // iff it covers a column in [x0 − 1, x1], i.e.
                    // a.x1 ≥ x0 and a.x0 ≤ x1. Runs are sorted by x.
                    while j < prev.1 && runs[j].x1 < x0 {
                        j += 1;
                    }
                    let mut t = j;
                    while t < prev.1 && runs[t].x0 <= x1 {
                        if runs[t].class == k {
                            union(parent, id, t as u32);
                        }
                        t += 1;
                    }
                }
            }
            prev = (cur_start, runs.len());
        }
    }

    /// Resolves labels, sums the moments per component and picks the largest
    /// component of each class with at least `min_area_px` pixels.
    fn measure(&mut self) -> [Option<u32>; 2] {
        let n = self.runs.len();
        self.stats.clear();
        self.stats.resize(n, Stats::EMPTY);
        for i in 0..n {
            let root = find(&mut self.parent, i as u32);
            let run = &mut self.runs[i];
            run.label = root;
            self.stats[root as usize].add(run);
        }
        let min_area = u64::from(self.cfg.min_area_px);
        let mut best: [Option<(u64, u32)>; 2] = [None, None];
        for (i, run) in self.runs.iter().enumerate() {
            if run.label != i as u32 {
                continue; // not a root
            }
            let area = self.stats[i].area;
            let slot = &mut best[usize::from(run.class - 1)];
            // Strictly larger: ties keep the first component in raster order.
            if area >= min_area && slot.is_none_or(|(a, _)| area > a) {
                *slot = Some((area, i as u32));
            }
        }
        best.map(|b| b.map(|(_, root)| root))
    }

    /// Outline refinement of each kept component ([`edges`]): its runs are
    /// replaced by the refined ones and its moments summed anew. A component
    /// left with fewer than `min_area_px` pixels is no longer kept.
    fn refine(&mut self, img: &ImageView<'_>, kept: [Option<u32>; 2]) -> [Option<u32>; 2] {
        let mut out = kept;
        for (slot, root) in kept.into_iter().enumerate() {
            let Some(root) = root else { continue };
            let class = slot as u8 + 1;
            let s = self.stats[root as usize];
            let win = Window::around(s.u_min, s.v_min, s.u_max, s.v_max, img.width, img.height);
            let Self { ball, goal, runs, edges, refined, claimed, .. } = self;
            let (ball, goal) = (*ball, *goal);
            // The other colour's pixels never join (the row loop gives the
            // ball precedence where both rules hold), nor do pixels the
            // refined ball took: a ball/goal blend joins one blob at most.
            let claimed: &[Run] = claimed;
            let other = move |x: u32, y: u32, px: [u8; 3]| {
                let is_ball = ball.hit_rgb(px);
                if class == BALL { !is_ball && goal.hit_rgb(px) } else { is_ball || in_runs(claimed, x, y) }
            };
            refined.clear();
            let own = runs.iter().filter(|r| r.label == root).map(|r| (r.y, r.x0, r.x1));
            let Some(area) = edges.refine(img, win, own, other, |y, x0, x1| {
                refined.push(Run { y, x0, x1, class, label: root });
            }) else {
                continue;
            };
            self.coverage[slot] = Some(area);
            let mut stats = Stats::EMPTY;
            for run in runs.iter_mut().filter(|r| r.label == root) {
                run.label = DROPPED;
            }
            for run in refined.iter() {
                stats.add(run);
            }
            runs.extend_from_slice(refined);
            if class == BALL {
                self.claimed.clear();
                self.claimed.extend_from_slice(&self.refined);
            }
            self.stats[root as usize] = stats;
            if stats.area < u64::from(self.cfg.min_area_px) {
                out[slot] = None;
            }
        }
        out
    }
}

/// Whether pixel `(x, y)` lies in one of `runs` (sorted by row).
fn in_runs(runs: &[Run], x: u32, y: u32) -> bool {
    let first = runs.partition_point(|r| r.y < y);
    runs[first..].iter().take_while(|r| r.y == y).any(|r| (r.x0..r.x1).contains(&x))
}

/// Union-find root with path halving.
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let gp = parent[parent[i as usize] as usize];
        parent[i as usize] = gp;
        i = gp;
    }
    i
}

/// Joins the sets of `a` and `b`; the smaller label becomes the root.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}
