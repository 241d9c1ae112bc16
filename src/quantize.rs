//! State quantizer (docs/design.md §8): image features → one discrete state index.
//!
//! Input is [`ImageFeatures`], a plain record that both the colour segmenter
//! (via the perception module) and the analytic [`crate::oracle`] fill; this
//! module knows nothing of the renderer.
//!
//! # Substates
//!
//! Angles are image angles θ (rad), counter-clockwise from image-up (= the robot's
//! heading, docs/design.md §3), in (−π, π].
//!
//! | substate | values | rule (defaults) |
//! |---|---|---|
//! | ball direction | `S` sectors (8) | sector `k` covers θ ∈ [k·w − w/2, k·w + w/2), `w = 360°/S`, counting CCW: sector 0 is ahead (±22.5°), 2 left, 4 behind, 6 right |
//! | ball direction change | none / CCW / CW | Δθ from the previous frame, wrapped to (−π, π]: CCW if > band, CW if < −band |
//! | ball distance | near / medium / far | image radius `r` < near px / in between / > far px |
//! | ball distance change | none / nearer / farther | Δr from the previous frame: farther if > band, nearer if < −band |
//! | goal direction | `S` sectors | as the ball |
//! | goal distance | near / far | goal `r` ≤ threshold / > threshold |
//!
//! Below the horizon a point's image radius grows with its ground distance
//! (docs/design.md §3 table), so a larger radius means farther. The change substates
//! compare with the previous frame; with no previous frame, or the ball not seen
//! in it, the change is "none".
//!
//! # Index layout and counts
//!
//! Let `B` = the number of ball substate combinations (`S·3·3·3` = 216 without
//! attention, `S·3` = 24 with it: the two ball-distance substates are dropped)
//! and `G = S·2` = 16 goal combinations. The index is dense:
//!
//! - `[0, B·G)`: both seen, `ball_code · G + goal_code` (the paper's states);
//! - `[B·G, B·G + B)`: ball seen, goal not seen, `B·G + ball_code`;
//! - `[B·G + B, B·G + B + G)`: goal seen, ball not seen;
//! - `B·G + B + G`: neither seen.
//!
//! Totals (`S` = 8): without attention 3456 + 216 + 16 + 1 = **3689**; with
//! attention 384 + 24 + 16 + 1 = **425**. (The paper prints 320 for the attention
//! case; the product of its own listed substates is 384, which docs/design.md §8 follows.)
//!
//! `ball_code = ((sector·3 + turn)·3 + distance)·3 + distance_change` without
//! attention, `sector·3 + turn` with it; `goal_code = sector·2 + distance`; each
//! enum's value is its declaration order below.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::geometry::wrap_pi;
use crate::scene::SceneError;
pub use crate::scene::StateConfig;

/// What can go wrong in the quantizer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum QuantizeError {
    /// A quantizer threshold is impossible.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A saved episode-loop state is for another number of environments.
    #[error("saved episode state has {found} environments, expected {expected}")]
    SavedShape { expected: usize, found: usize },
}

/// The paper's state count without attention control (both seen, 8 sectors).
pub const PAPER_STATES: usize = 3456;
/// The paper's substate product with attention control (both seen, 8 sectors).
pub const PAPER_STATES_ATTENTION: usize = 384;

/// An image position in polar form about the image centre.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Polar {
    /// Distance from the image centre (px).
    pub r_px: f64,
    /// Image angle (rad), CCW from image-up, in (−π, π].
    pub theta_rad: f64,
}

/// Where the goal is seen.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GoalPolar {
    /// The goal's image radius measure (px): the smallest image radius of its
    /// blue pixels, from the segmenter and from both oracles
    /// ([`crate::oracle`]). Grows with distance.
    pub r_px: f64,
    /// Image angle of the goal (rad), CCW from image-up, in (−π, π].
    pub theta_rad: f64,
}

/// The image features the state is read from, one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ImageFeatures {
    /// The ball (red blob), `None` when not seen.
    pub ball: Option<Polar>,
    /// The goal (blue blob), `None` when not seen.
    pub goal: Option<GoalPolar>,
}

/// Change of the ball direction since the previous frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Turn {
    /// Within the no-change band, or no previous sighting.
    None,
    /// Counter-clockwise in the image (θ grew).
    Ccw,
    /// Clockwise in the image (θ shrank).
    Cw,
}

/// Ball distance class by image radius.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BallDistance {
    /// `r < ball_near_below_px`.
    Near,
    /// In between, both thresholds inclusive.
    Medium,
    /// `r > ball_far_above_px`.
    Far,
}

/// Change of the ball image radius since the previous frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RadialChange {
    /// Within the no-change band, or no previous sighting.
    None,
    /// Radius shrank: the ball came nearer.
    Nearer,
    /// Radius grew: the ball went farther.
    Farther,
}

/// Goal distance class by image radius.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GoalDistance {
    /// `r ≤ goal_far_above_px`.
    Near,
    /// `r > goal_far_above_px`.
    Far,
}

/// Ball substates; `distance` is `None` in attention mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BallState {
    /// Direction sector, `0..sectors`.
    pub sector: u32,
    /// Direction change since the previous frame.
    pub turn: Turn,
    /// Distance and its change, without attention control only.
    pub distance: Option<(BallDistance, RadialChange)>,
}

/// Goal substates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct GoalState {
    /// Direction sector, `0..sectors`.
    pub sector: u32,
    /// Distance class.
    pub distance: GoalDistance,
}

/// A decoded state: `None` for an object not seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct State {
    /// Ball substates, `None` when the ball is not seen.
    pub ball: Option<BallState>,
    /// Goal substates, `None` when the goal is not seen.
    pub goal: Option<GoalState>,
}

impl StateConfig {
    /// Number of states (see the module doc): 3689 without attention, 425 with
    /// it, at 8 sectors.
    pub fn num_states(&self, attention: bool) -> usize {
        let (b, g) = self.counts(attention);
        b * g + b + g + 1
    }

    /// Ball and goal substate combinations `(B, G)`.
    pub(crate) fn counts(&self, attention: bool) -> (usize, usize) {
        let s = self.sectors as usize;
        let b = if attention { s * 3 } else { s * 27 };
        (b, s * 2)
    }
}

/// The quantizer: thresholds plus the attention flag.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantizer {
    config: StateConfig,
    attention: bool,
}

impl Quantizer {
    /// A quantizer for the given thresholds; `attention` drops the ball-distance
    /// substates.
    pub fn new(config: &StateConfig, attention: bool) -> Result<Self, QuantizeError> {
        config.validate()?;
        Ok(Self { config: config.clone(), attention })
    }

    /// Whether this quantizer is for attention control.
    pub fn attention(&self) -> bool {
        self.attention
    }

    /// Number of states; every index of [`Quantizer::quantize`] is below it.
    pub fn num_states(&self) -> usize {
        self.config.num_states(self.attention)
    }

    /// Direction sector of an image angle θ (rad): sector `k` covers
    /// [k·w − w/2, k·w + w/2), `w = 2π/sectors`, counted CCW from image-up.
    pub fn sector(&self, theta_rad: f64) -> u32 {
        let s = self.config.sectors;
        let w = 2.0 * PI / s as f64;
        let k = ((theta_rad + w / 2.0).rem_euclid(2.0 * PI) / w).floor() as u32;
        k.min(s - 1) // rem_euclid can round up to exactly 2π
    }

    /// The substates of the current frame, given the previous frame's features
    /// (`None` on the first frame of a trial).
    pub fn classify(&self, cur: &ImageFeatures, prev: Option<&ImageFeatures>) -> State {
        let c = &self.config;
        let prev_ball = prev.and_then(|p| p.ball);
        let ball = cur.ball.map(|b| {
            let turn = match prev_ball {
                Some(p) => {
                    // The arc the centroid moved through (px), at its radius now.
                    let d = wrap_pi(b.theta_rad - p.theta_rad) * b.r_px;
                    let band = c.ball_turn_band_px;
                    if d > band {
                        Turn::Ccw
                    } else if d < -band {
                        Turn::Cw
                    } else {
                        Turn::None
                    }
                }
                None => Turn::None,
            };
            let distance = (!self.attention).then(|| {
                let dist = if b.r_px < c.ball_near_below_px {
                    BallDistance::Near
                } else if b.r_px > c.ball_far_above_px {
                    BallDistance::Far
                } else {
                    BallDistance::Medium
                };
                let change = match prev_ball {
                    Some(p) if b.r_px - p.r_px > c.ball_radial_band_px => RadialChange::Farther,
                    Some(p) if b.r_px - p.r_px < -c.ball_radial_band_px => RadialChange::Nearer,
                    _ => RadialChange::None,
                };
                (dist, change)
            });
            BallState { sector: self.sector(b.theta_rad), turn, distance }
        });
        let goal = cur.goal.map(|g| GoalState {
            sector: self.sector(g.theta_rad),
            distance: if g.r_px > c.goal_far_above_px { GoalDistance::Far } else { GoalDistance::Near },
        });
        State { ball, goal }
    }

    /// The dense state index of the current frame (see the module doc).
    pub fn quantize(&self, cur: &ImageFeatures, prev: Option<&ImageFeatures>) -> usize {
        self.encode(&self.classify(cur, prev)).expect("classify yields substates in range")
    }

    /// Index of a state; `None` if a sector is out of range or the ball-distance
    /// substates do not match the attention mode.
    pub fn encode(&self, st: &State) -> Option<usize> {
        let s = self.config.sectors;
        let (b_n, g_n) = self.config.counts(self.attention);
        let ball = match st.ball {
            None => None,
            Some(b) => {
                if b.sector >= s {
                    return None;
                }
                let turn = b.turn as usize;
                let base = b.sector as usize * 3 + turn;
                match (self.attention, b.distance) {
                    (true, None) => Some(base),
                    (false, Some((d, ch))) => Some((base * 3 + d as usize) * 3 + ch as usize),
                    _ => return None,
                }
            }
        };
        let goal = match st.goal {
            None => None,
            Some(g) if g.sector < s => Some(g.sector as usize * 2 + g.distance as usize),
            Some(_) => return None,
        };
        Some(match (ball, goal) {
            (Some(b), Some(g)) => b * g_n + g,
            (Some(b), None) => b_n * g_n + b,
            (None, Some(g)) => b_n * g_n + b_n + g,
            (None, None) => b_n * g_n + b_n + g_n,
        })
    }

    /// The state of an index, for debugging; `None` if out of range.
    pub fn decode(&self, index: usize) -> Option<State> {
        let (b_n, g_n) = self.config.counts(self.attention);
        let both = b_n * g_n;
        let (ball, goal) = if index < both {
            (Some(index / g_n), Some(index % g_n))
        } else if index < both + b_n {
            (Some(index - both), None)
        } else if index < both + b_n + g_n {
            (None, Some(index - both - b_n))
        } else if index == both + b_n + g_n {
            (None, None)
        } else {
            return None;
        };
        const TURNS: [Turn; 3] = [Turn::None, Turn::Ccw, Turn::Cw];
        const DISTS: [BallDistance; 3] = [BallDistance::Near, BallDistance::Medium, BallDistance::Far];
        const CHANGES: [RadialChange; 3] = [RadialChange::None, RadialChange::Nearer, RadialChange::Farther];
        let ball = ball.map(|code| {
            let (base, distance) =
                if self.attention { (code, None) } else { (code / 9, Some((DISTS[code / 3 % 3], CHANGES[code % 3]))) };
            BallState { sector: (base / 3) as u32, turn: TURNS[base % 3], distance }
        });
        let goal = goal.map(|code| GoalState {
            sector: (code / 2) as u32,
            distance: if code % 2 == 1 { GoalDistance::Far } else { GoalDistance::Near },
        });
        Some(State { ball, goal })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(attention: bool) -> Quantizer {
        Quantizer::new(&StateConfig::default(), attention).unwrap()
    }

    fn feat(ball: Option<(f64, f64)>, goal: Option<(f64, f64)>) -> ImageFeatures {
        ImageFeatures {
            ball: ball.map(|(r_px, t)| Polar { r_px, theta_rad: t.to_radians() }),
            goal: goal.map(|(r_px, t)| GoalPolar { r_px, theta_rad: t.to_radians() }),
        }
    }

    #[test]
    fn state_counts() {
        let c = StateConfig::default();
        let (b, g) = c.counts(false);
        assert_eq!(b * g, PAPER_STATES);
        assert_eq!(c.num_states(false), 3456 + 216 + 16 + 1);
        assert_eq!(c.num_states(false), 3689);
        let (b, g) = c.counts(true);
        assert_eq!(b * g, PAPER_STATES_ATTENTION);
        assert_eq!(c.num_states(true), 384 + 24 + 16 + 1);
        assert_eq!(q(true).num_states(), 425);
    }

    #[test]
    fn sector_boundaries() {
        let q = q(false);
        let e = 1e-9;
        let h = 22.5f64.to_radians();
        assert_eq!(q.sector(0.0), 0);
        assert_eq!(q.sector(h - e), 0);
        assert_eq!(q.sector(h + e), 1);
        assert_eq!(q.sector(-h + e), 0);
        assert_eq!(q.sector(-h - e), 7);
        assert_eq!(q.sector(PI / 2.0), 2); // left
        assert_eq!(q.sector(-PI / 2.0), 6); // right
        // Wrap at ±180°: both sides are sector 4 (behind, 157.5°..202.5°).
        assert_eq!(q.sector(PI), 4);
        assert_eq!(q.sector(-PI + e), 4);
        assert_eq!(q.sector(PI - e), 4);
        assert_eq!(q.sector((157.5f64).to_radians() - e), 3);
        assert_eq!(q.sector((157.5f64).to_radians() + e), 4);
        assert_eq!(q.sector((-157.5f64).to_radians() + e), 5);
        // Out-of-range inputs wrap.
        assert_eq!(q.sector(2.0 * PI + 0.1), 0);
    }

    #[test]
    fn every_substate_changes_the_index() {
        let q = q(false);
        let prev = feat(Some((105.0, 10.0)), Some((90.0, 170.0)));
        let base = feat(Some((105.0, 10.0)), Some((90.0, 170.0)));
        let i0 = q.quantize(&base, Some(&prev));
        let variants = [
            feat(Some((105.0, 50.0)), Some((90.0, 170.0))),  // ball sector (and turn)
            feat(Some((105.0, 12.0)), Some((90.0, 170.0))),  // ball turn CCW only
            feat(Some((105.0, 8.0)), Some((90.0, 170.0))),   // ball turn CW only
            feat(Some((95.0, 10.0)), Some((90.0, 170.0))),   // near (and nearer)
            feat(Some((105.3, 10.0)), Some((90.0, 170.0))),  // no change: same index
            feat(Some((106.0, 10.0)), Some((90.0, 170.0))),  // farther only
            feat(Some((105.0, 10.0)), Some((90.0, -100.0))), // goal sector
            feat(Some((105.0, 10.0)), Some((110.0, 170.0))), // goal far
            feat(None, Some((90.0, 170.0))),
            feat(Some((105.0, 10.0)), None),
            feat(None, None),
        ];
        for (k, v) in variants.iter().enumerate() {
            let i = q.quantize(v, Some(&prev));
            if k == 4 {
                assert_eq!(i, i0, "within the bands");
            } else {
                assert_ne!(i, i0, "variant {k}");
            }
        }
        // Medium vs far, with no previous frame.
        let a = q.quantize(&feat(Some((105.0, 0.0)), None), None);
        let b = q.quantize(&feat(Some((115.0, 0.0)), None), None);
        assert_ne!(a, b);
        // Attention ignores the ball radius.
        let qa = super::tests::q(true);
        assert_eq!(qa.quantize(&base, Some(&prev)), qa.quantize(&variants[3], Some(&prev)));
    }

    #[test]
    fn turn_wraps_across_180_degrees() {
        let q = q(false);
        let prev = feat(Some((105.0, 179.0)), None);
        let cur = feat(Some((105.0, -179.0)), None); // +2° CCW across the seam
        let st = q.classify(&cur, Some(&prev));
        assert_eq!(st.ball.unwrap().turn, Turn::Ccw);
        let st = q.classify(&prev, Some(&cur));
        assert_eq!(st.ball.unwrap().turn, Turn::Cw);
    }

    /// The direction band is an arc in pixels: the same 0.3° turn moves a
    /// ball at r = 105 px by 0.55 px (beyond the 0.48 px band) and one at
    /// r = 60 px by 0.31 px (within it).
    #[test]
    fn the_turn_band_is_an_arc_in_pixels() {
        let q = q(false);
        assert_eq!(StateConfig::default().ball_turn_band_px, 0.48);
        let turn = |r: f64| {
            let (prev, cur) = (feat(Some((r, 10.0)), None), feat(Some((r, 10.3)), None));
            q.classify(&cur, Some(&prev)).ball.unwrap().turn
        };
        assert_eq!(turn(105.0), Turn::Ccw);
        assert_eq!(turn(60.0), Turn::None);
    }

    fn all_states(q: &Quantizer, attention: bool) -> Vec<State> {
        let s = StateConfig::default().sectors;
        let mut balls = vec![None];
        for sector in 0..s {
            for turn in [Turn::None, Turn::Ccw, Turn::Cw] {
                if attention {
                    balls.push(Some(BallState { sector, turn, distance: None }));
                } else {
                    for d in [BallDistance::Near, BallDistance::Medium, BallDistance::Far] {
                        for ch in [RadialChange::None, RadialChange::Nearer, RadialChange::Farther] {
                            balls.push(Some(BallState { sector, turn, distance: Some((d, ch)) }));
                        }
                    }
                }
            }
        }
        let mut goals = vec![None];
        for sector in 0..s {
            for distance in [GoalDistance::Near, GoalDistance::Far] {
                goals.push(Some(GoalState { sector, distance }));
            }
        }
        let _ = q;
        let mut out = Vec::new();
        for b in &balls {
            for g in &goals {
                out.push(State { ball: *b, goal: *g });
            }
        }
        out
    }

    #[test]
    fn encoding_is_a_bijection() {
        for attention in [false, true] {
            let q = q(attention);
            let states = all_states(&q, attention);
            assert_eq!(states.len(), q.num_states());
            let mut seen = vec![false; q.num_states()];
            for st in &states {
                let i = q.encode(st).unwrap();
                assert!(i < q.num_states());
                assert!(!seen[i], "duplicate index {i} for {st:?}");
                seen[i] = true;
                assert_eq!(q.decode(i), Some(*st));
            }
            assert!(seen.iter().all(|&b| b));
            assert!(q.decode(q.num_states()).is_none());
            // The paper's states come first.
            let both = q.encode(&states[states.len() - 1]).unwrap();
            let paper = if attention { PAPER_STATES_ATTENTION } else { PAPER_STATES };
            assert_eq!(both, paper - 1);
        }
        // Mismatched attention is rejected.
        let st = State { ball: Some(BallState { sector: 0, turn: Turn::None, distance: None }), goal: None };
        assert!(q(false).encode(&st).is_none());
    }

    #[test]
    fn bad_thresholds_are_named() {
        let c = StateConfig { ball_near_below_px: 120.0, ..StateConfig::default() };
        let e = Quantizer::new(&c, false).unwrap_err().to_string();
        assert!(e.contains("state.ball_near_below_px"), "{e}");
    }
}
