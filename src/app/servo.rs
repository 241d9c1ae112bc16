//! `omnikeeper servo`: the zoom servo (attention control) closed on rendered
//! frames, with its log (`servo.csv`) and plot (`servo.png`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::app::replay::{frame_index, remove_stale_frames};
use crate::app::{AppError, CameraArgs, parse_ball, parse_robot, scene_with_camera};
use crate::camera::{AttentionCamera, ObservedFrame};
use crate::geometry::Pose;
use crate::gpu::{AdapterSummary, GpuContext};
use crate::plot::{Corner, Panel, Series, stacked_chart};
use crate::render::Renderer;
use crate::scene::Scene;
use crate::servo::Attention;

/// Options of `omnikeeper servo`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServoArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Robot pose X,Y,HEADING_DEG: mm, mm, degrees counter-clockwise from world +x.
    #[arg(long, value_parser = parse_robot, allow_hyphen_values = true)]
    pub robot: (f64, f64, f64),
    /// Ball centre X,Y on the floor at the first frame (mm).
    #[arg(long, value_parser = parse_ball, allow_hyphen_values = true)]
    pub ball: [f64; 2],
    /// Ball velocity VX,VY (mm/s); it moves by v·dt per frame (dt =
    /// `sim.dt_s`) and stops where it would touch the robot or leave the field.
    #[arg(long, value_parser = parse_ball, default_value = "0,0", allow_hyphen_values = true)]
    pub ball_velocity: [f64; 2],
    /// Number of frames.
    #[arg(long, default_value_t = 90)]
    pub frames: u32,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Seed of the sensor noise of the first frame (frame k uses seed + k).
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// Start focal length (mm); the scene's `camera.focal_mm` when omitted.
    #[arg(long)]
    pub focal: Option<f64>,
    /// Attention control: on (the servo moves the zoom) or off (the focal
    /// length stays fixed).
    #[arg(long, value_parser = crate::app::args::named(&Attention::ALL, Attention::name), default_value_t = Attention::On)]
    pub attention: Attention,
    /// Do not write the frames, only `servo.csv` and `servo.png`.
    #[arg(long)]
    pub no_frames: bool,
    /// Output folder (created if missing): frame_NNNN.png, servo.csv, servo.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
}

/// One frame of the servo loop (a row of `servo.csv`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ServoRow {
    /// Frame index, from 0.
    pub frame: u32,
    /// Time of the frame (s): `frame · sim.dt_s`.
    pub t_s: f64,
    /// Focal length the frame was rendered with (mm).
    pub focal_mm: f64,
    /// Measured ball image radius: the blob centroid's distance from the
    /// image centre (px); `None` when the ball was not seen.
    pub r_px: Option<f64>,
    /// The servo's target radius (px, at the image's resolution).
    pub r_target_px: f64,
    /// Ground distance robot centre → ball centre (mm).
    pub ball_distance_mm: f64,
    /// The segmenter saw the ball.
    pub visible: bool,
}

/// What `servo` produced.
pub struct ServoOutcome {
    pub adapter: AdapterSummary,
    pub rows: Vec<ServoRow>,
    /// The log and the plot.
    pub csv: PathBuf,
    pub plot: PathBuf,
}

impl ServoArgs {
    /// The scene with this command's overrides applied, validated, and the
    /// attention camera (which checks the servo's gain). Needs no GPU, so a
    /// bad setting is reported before an adapter is looked for.
    pub fn setup(&self) -> Result<(Scene, AttentionCamera), AppError> {
        // No input inside --out; an earlier servo run there is the user's:
        // kept unless --force.
        crate::io::check_inputs_outside(self.scene.as_deref().map(|s| ("--scene", s)), &self.out)?;
        let ours = |n: &str| n == "servo.csv" || n == "servo.png" || frame_index(n).is_some();
        crate::io::check_folder_outputs(&self.out, ours, self.force)?;
        let scene = scene_with_camera(self.scene.as_deref(), &self.camera, self.focal)?;
        if !(1..=MAX_FRAMES).contains(&self.frames) {
            return Err(AppError::BadArgument(format!("--frames {} outside 1..={MAX_FRAMES}", self.frames)));
        }
        if self.ball_velocity.iter().any(|v| !v.is_finite()) {
            return Err(AppError::BadArgument("--ball-velocity must be finite".into()));
        }
        let pose = self.pose();
        scene.check_robot(&pose)?;
        scene.check_ball(&pose, self.ball)?;
        let camera = AttentionCamera::new(&scene, self.attention)?;
        Ok((scene, camera))
    }

    /// The robot pose (mm, rad).
    pub fn pose(&self) -> Pose {
        Pose::new(self.robot.0, self.robot.1, self.robot.2)
    }
}

/// Most frames of one servo run (`--frames`): about an hour at 30 frames/s;
/// the log holds every frame.
pub const MAX_FRAMES: u32 = 100_000;

/// Ball positions (mm) of `frames` frames: from `start`, moving by
/// `velocity · dt` (mm/s · s) per frame; the ball stops (and stays) where
/// its next position would overlap the robot or leave the field.
pub fn ball_path(scene: &Scene, pose: &Pose, start: [f64; 2], velocity: [f64; 2], frames: u32) -> Vec<[f64; 2]> {
    let dt = scene.sim.dt_s;
    let mut b = start;
    let mut moving = true;
    (0..frames)
        .map(|k| {
            if k > 0 && moving {
                let next = [b[0] + velocity[0] * dt, b[1] + velocity[1] * dt];
                if scene.check_ball(pose, next).is_ok() {
                    b = next;
                } else {
                    moving = false;
                }
            }
            b
        })
        .collect()
}

/// Runs the attention camera over the ball positions `path` (one per frame),
/// robot fixed at `pose`; frame `k` has noise seed `seed + k` and time
/// `k · sim.dt_s`. `on_frame` sees each observation (e.g. to save it).
pub fn servo_loop(
    renderer: &mut Renderer,
    camera: &mut AttentionCamera,
    pose: &Pose,
    path: &[[f64; 2]],
    seed: u32,
    mut on_frame: impl FnMut(u32, &ObservedFrame) -> Result<(), AppError>,
) -> Result<Vec<ServoRow>, AppError> {
    let dt = renderer.scene().sim.dt_s;
    let target = camera.servo().map_or(renderer.scene().servo.target_radius_px, |s| s.config().target_radius_px);
    let mut rows = Vec::with_capacity(path.len());
    for (k, &ball) in path.iter().enumerate() {
        let k = k as u32;
        let obs = camera.observe(renderer, pose, ball, seed.wrapping_add(k))?;
        on_frame(k, &obs)?;
        let seen = obs.features.ball.visible;
        rows.push(ServoRow {
            frame: k,
            t_s: f64::from(k) * dt,
            focal_mm: obs.focal_mm,
            r_px: seen.then_some(obs.features.ball.r_px),
            r_target_px: target,
            ball_distance_mm: pose.ground_distance(nalgebra::Vector2::new(ball[0], ball[1])),
            visible: seen,
        });
    }
    Ok(rows)
}

/// The rows as `servo.csv` text: header
/// `frame,t_s,focal_mm,r_px,r_target_px,ball_distance_mm,visible`; `r_px`
/// is empty where the ball was not seen.
pub fn servo_csv(rows: &[ServoRow]) -> String {
    let mut s = String::from("frame,t_s,focal_mm,r_px,r_target_px,ball_distance_mm,visible\n");
    for r in rows {
        let rp = r.r_px.map_or(String::new(), |v| format!("{v:.3}"));
        let _ = writeln!(
            s,
            "{},{:.4},{:.4},{rp},{:.3},{:.1},{}",
            r.frame, r.t_s, r.focal_mm, r.r_target_px, r.ball_distance_mm, r.visible
        );
    }
    s
}

/// The servo plot: focal length above, measured and target image radius
/// below, against time.
pub fn servo_plot(path: &Path, title: &str, rows: &[ServoRow]) -> Result<(), crate::plot::PlotError> {
    let f = rows.iter().map(|r| (r.t_s, r.focal_mm)).collect();
    let r = rows.iter().map(|r| (r.t_s, r.r_px.unwrap_or(f64::NAN))).collect();
    let rd = rows.iter().map(|r| (r.t_s, r.r_target_px)).collect();
    let panels = [
        Panel {
            y_label: "focal length (mm)".into(),
            series: vec![Series::new("focal length f", f)],
            legend: Corner::UpperLeft,
        },
        Panel {
            y_label: "ball image radius (px)".into(),
            series: vec![Series::new("measured r", r), Series::new("target r_d", rd)],
            legend: Corner::LowerLeft,
        },
    ];
    stacked_chart(path, title, "time (s)", &panels)
}

/// Runs the servo loop, writes the frames (unless `--no-frames`),
/// `servo.csv` and `servo.png` into `--out`, all atomically.
pub fn servo(ctx: &GpuContext, args: &ServoArgs) -> Result<ServoOutcome, AppError> {
    let (scene, mut camera) = args.setup()?;
    let pose = args.pose();
    let path = ball_path(&scene, &pose, args.ball, args.ball_velocity, args.frames);
    let _lock = crate::io::create_locked_folder(&args.out)?;
    // With --force, the frames of a longer earlier run go: the folder holds
    // one run.
    remove_stale_frames(&args.out, if args.no_frames { 0 } else { args.frames as usize })
        .map_err(|source| crate::io::IoError::Write { path: args.out.display().to_string(), source })?;
    let mut renderer = Renderer::new(ctx, &scene)?;
    let rows = servo_loop(&mut renderer, &mut camera, &pose, &path, args.seed, |k, obs| {
        if !args.no_frames {
            crate::io::save_png(&args.out.join(format!("frame_{k:04}.png")), &obs.frame.rgb)?;
        }
        Ok(())
    })?;
    let csv = args.out.join("servo.csv");
    crate::io::write_atomic(&csv, servo_csv(&rows).as_bytes())?;
    let plot = args.out.join("servo.png");
    let v = args.ball_velocity;
    let title = format!(
        "Zoom servo: robot ({:.0}, {:.0}) mm, ball from {:.0} mm at {:.0} mm/s",
        pose.x,
        pose.y,
        rows[0].ball_distance_mm,
        v[0].hypot(v[1])
    );
    servo_plot(&plot, &title, &rows)?;
    Ok(ServoOutcome { adapter: ctx.summary(), rows, csv, plot })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ball_path_moves_by_v_dt_and_stops_at_the_robot() {
        let scene = Scene::default();
        let pose = Pose::new(0.0, 500.0, 90f64.to_radians());
        let p = ball_path(&scene, &pose, [0.0, 3500.0], [0.0, -600.0], 200);
        // 600 mm/s × 1/30 s = 20 mm per frame.
        assert_eq!(p[0], [0.0, 3500.0]);
        assert!((p[1][1] - 3480.0).abs() < 1e-9);
        // Contact at 300 mm ground distance: 2700 mm of rolling, 135 frames.
        let last = p.last().unwrap();
        assert!((last[1] - 800.0).abs() < 1e-6, "{last:?}");
        assert!((p[135][1] - 800.0).abs() < 1e-6);
        assert!(p[134][1] > 800.0 + 19.0);
    }

    #[test]
    fn csv_has_the_documented_columns() {
        let rows = [row_0(), ServoRow { frame: 1, t_s: 1.0 / 30.0, r_px: None, visible: false, ..row_0() }];
        let text = servo_csv(&rows);
        let lines: Vec<_> = text.lines().collect();
        assert_eq!(lines[0], "frame,t_s,focal_mm,r_px,r_target_px,ball_distance_mm,visible");
        assert_eq!(lines[1], "0,0.0000,10.0000,103.500,120.000,1000.0,true");
        assert_eq!(lines[2], "1,0.0333,10.0000,,120.000,1000.0,false");
    }

    fn row_0() -> ServoRow {
        ServoRow {
            frame: 0,
            t_s: 0.0,
            focal_mm: 10.0,
            r_px: Some(103.5),
            r_target_px: 120.0,
            ball_distance_mm: 1000.0,
            visible: true,
        }
    }
}
