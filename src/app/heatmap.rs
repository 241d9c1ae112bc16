//! `eval --heatmap`: where a keeper fails, as its success rate over the start
//! positions: ball start angle on the docs/design.md §7 half circle (x) × the robot's
//! start distance from the ball's path (y).
//!
//! Each start is rebuilt from its seed exactly as the evaluation built it
//! ([`Field::reset`] on `StdRng::seed_from_u64(seed)`), so the picture needs
//! no world state from the keeper.

use std::path::Path;

use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::app::AppError;
use crate::plot::{HeatMap, heat_maps};
use crate::sim::{Field, Outcome, World};

/// Ball start angle bins (20° each over 0–180°).
pub const ANGLE_BINS: usize = 9;
/// Robot–path distance bins.
pub const DISTANCE_BINS: usize = 8;
/// Upper end of the distance axis (mm); farther starts go in the last bin.
const DISTANCE_AXIS_MM: f64 = 2400.0;

/// The two start parameters of a world at its start: the ball's angle on the
/// half circle (deg, 0 at +x, 180 at −x) and the robot's distance from the
/// ball's path (mm: from the ball's centre along its velocity, to the goal
/// line).
pub fn start_parameters(world: &World) -> (f64, f64) {
    let (b, v) = (world.ball, world.ball_velocity);
    let angle = b.y.atan2(b.x).to_degrees();
    let p = nalgebra::Vector2::new(world.robot.x, world.robot.y);
    let dir = if v.norm() > 0.0 { v / v.norm() } else { -b / b.norm().max(1e-9) };
    let along = (p - b).dot(&dir).max(0.0);
    let dist = (p - (b + dir * along)).norm();
    (angle, dist)
}

/// Success rates over the start grid, row 0 the nearest distance bin.
pub fn success_grid(field: &Field, starts: &[u64], outcomes: &[Outcome]) -> Result<Vec<Vec<Option<f64>>>, AppError> {
    let mut n = vec![[0u32; ANGLE_BINS]; DISTANCE_BINS];
    let mut k = vec![[0u32; ANGLE_BINS]; DISTANCE_BINS];
    for (&seed, &o) in starts.iter().zip(outcomes) {
        let w = field.reset(&mut StdRng::seed_from_u64(seed)).map_err(crate::env::EnvError::from)?;
        let (a, d) = start_parameters(&w);
        let col = ((a / 180.0 * ANGLE_BINS as f64) as usize).min(ANGLE_BINS - 1);
        let row = ((d / DISTANCE_AXIS_MM * DISTANCE_BINS as f64) as usize).min(DISTANCE_BINS - 1);
        n[row][col] += 1;
        k[row][col] += (o == Outcome::Blocked) as u32;
    }
    Ok(n.iter()
        .zip(&k)
        .map(|(n, k)| n.iter().zip(k).map(|(&n, &k)| (n > 0).then(|| k as f64 / n as f64)).collect())
        .collect())
}

/// Writes the heat map of one keeper's `outcomes` on `starts` to `path`.
pub fn write_heatmap(
    path: &Path,
    title: &str,
    field: &Field,
    starts: &[u64],
    outcomes: &[Outcome],
) -> Result<(), AppError> {
    let rates = success_grid(field, starts, outcomes)?;
    let blocked = outcomes.iter().filter(|&&o| o == Outcome::Blocked).count();
    let map = HeatMap { title: format!("{title}: {blocked} of {} blocked", outcomes.len()), rates };
    heat_maps(
        path,
        "Success over the start positions",
        ("ball start angle (deg, 0 = right of the goal)", (0.0, 180.0)),
        ("robot start distance from the ball's path (mm)", (0.0, DISTANCE_AXIS_MM)),
        &[map],
    )?;
    Ok(())
}
