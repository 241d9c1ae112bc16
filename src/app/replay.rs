//! `omnikeeper replay`: one trial run greedily on a Q-table, written out as
//! side-by-side frames (the omni image the policy saw | a top-down view of the
//! half field), an animated GIF of them and the trajectory as CSV.
//!
//! The trial starts from `StdRng::seed_from_u64(seed)` passed to
//! [`VecEnv::reset`], the same start distribution as training (SPEC §7). Each
//! frame the environment observes (renders at the observation size, or
//! projects in oracle mode), the state is quantized and the greedy action
//! applied, exactly as in [`crate::train::evaluate`]. The omni panel is
//! rendered again, from the same world and focal length, at the replay size
//! with 2 × 2 supersampling, so it can be looked at.
//!
//! Output folder: `frame_NNNN.png` (one per decision), `replay.gif`,
//! `trajectory.csv`. Every file is encoded in memory and written with
//! [`crate::io::write_atomic`]; frame files of an earlier, longer replay in the
//! same folder are removed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use plotters::prelude::*;
use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::app::train::{OnOff, RUN_JSON, RunInfo};
use crate::app::{AppError, load_scene, parse_size};
use crate::env::{ObsMode, VecEnv};
use crate::geometry::Pose;
use crate::gpu::{AdapterSummary, GpuContext};
use crate::learn::{N_ACTIONS, QMeta, QTable, load_q};
use crate::render::{FrameSpec, Renderer};
use crate::scene::Scene;
use crate::sim::{Action, Field, Outcome, Wheel};
use crate::state::Quantizer;

/// Observation size (px) when no `run.json` sits beside the Q-table: the
/// training default of `omnikeeper train --size`.
pub const DEFAULT_OBS_SIZE: (u32, u32) = (160, 120);
/// Supersamples per axis of the omni panel.
pub const VIEW_SPP: u32 = 2;
/// Replays longer than this many frames put every 2nd frame into the GIF.
pub const GIF_MAX_FULL_FRAMES: usize = 150;
/// Smallest height of the top-down panel (px).
pub const MIN_TOPDOWN_HEIGHT: u32 = 240;
/// Height of the caption strip under the panels (px), present when a font loads.
pub const CAPTION_HEIGHT: u32 = 22;
/// Gap between the two panels (px).
pub const PANEL_GAP: u32 = 4;
/// File names in the output folder.
pub const GIF_FILE: &str = "replay.gif";
pub const CSV_FILE: &str = "trajectory.csv";

/// What can go wrong in a replay beyond the module errors.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// The Q-table's state count does not fit the state space of the chosen
    /// attention setting.
    #[error(
        "Q-table {path} has {found} states × {actions} actions, but attention {attention} needs {expected} states \
         × {N_ACTIONS} actions{hint}"
    )]
    StateCount { path: String, found: usize, actions: usize, expected: usize, attention: &'static str, hint: String },
    /// Drawing a panel failed.
    #[error("cannot draw the {what}: {message}")]
    Draw { what: &'static str, message: String },
    /// The GIF could not be encoded.
    #[error("cannot encode {path}: {source}")]
    Gif { path: String, source: image::ImageError },
    /// The output folder could not be created or cleaned.
    #[error("output folder {path}: {source}")]
    Folder { path: String, source: std::io::Error },
}

/// Options of `omnikeeper replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// Q-table to run greedily (`qtable.bin` of a training run).
    #[arg(long)]
    pub qtable: PathBuf,
    /// Seed of the trial's start (`StdRng::seed_from_u64(seed)`, as in training).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created if missing): frame_NNNN.png, replay.gif, trajectory.csv.
    #[arg(long)]
    pub out: PathBuf,
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Size WxH of the omni panel (px), rendered with 2×2 supersampling.
    #[arg(long, value_parser = parse_size, default_value = "320x240")]
    pub size: (u32, u32),
    /// Attention control; defaults to what the Q-table was trained with.
    #[arg(long, value_enum)]
    pub attention: Option<OnOff>,
    /// Where the policy's features come from; defaults to the run's mode
    /// (`run.json` beside the Q-table), else `image`.
    #[arg(long, value_enum)]
    pub obs: Option<ObsMode>,
    /// Image size WxH the policy observes at (px); defaults to the run's
    /// (`run.json` beside the Q-table), else 160x120.
    #[arg(long, value_parser = parse_size)]
    pub obs_size: Option<(u32, u32)>,
}

/// The validated settings of a replay (needs no GPU).
#[derive(Debug, Clone)]
pub struct ReplaySetup {
    /// Scene at the observation size, 1 sample per pixel (as training).
    pub obs_scene: Scene,
    /// Scene at the replay size, [`VIEW_SPP`] samples per axis.
    pub view_scene: Scene,
    pub table: QTable,
    pub meta: QMeta,
    pub attention: bool,
    pub obs: ObsMode,
}

impl ReplayArgs {
    /// Loads the scene and the Q-table and checks that they fit together.
    pub fn setup(&self) -> Result<ReplaySetup, AppError> {
        let (table, meta) = load_q(&self.qtable)?;
        let run = self
            .qtable
            .parent()
            .map(|d| d.join(RUN_JSON))
            .and_then(|p| std::fs::read_to_string(p).ok())
            .and_then(|t| serde_json::from_str::<RunInfo>(&t).ok());
        let attention = self.attention.map_or(meta.attention, OnOff::is_on);
        let obs = self.obs.or(run.as_ref().map(|r| r.obs)).unwrap_or(ObsMode::Image);
        let obs_size = self.obs_size.or(run.as_ref().map(|r| r.size)).unwrap_or(DEFAULT_OBS_SIZE);
        let base = load_scene(self.scene.as_deref())?;
        let mut obs_scene = base.resized(obs_size.0, obs_size.1)?;
        obs_scene.camera.supersampling = 1;
        obs_scene.validate()?;
        let mut view_scene = base.resized(self.size.0, self.size.1)?;
        view_scene.camera.supersampling = VIEW_SPP;
        view_scene.validate()?;
        let expected = obs_scene.state.num_states(attention);
        if table.n_states != expected || table.n_actions != N_ACTIONS {
            let other = obs_scene.state.num_states(!attention);
            let hint = if table.n_states == other {
                format!(
                    " (it fits attention {}: pass --attention {0} or a table trained with attention {})",
                    on_off(!attention),
                    on_off(attention)
                )
            } else {
                String::new()
            };
            return Err(ReplayError::StateCount {
                path: self.qtable.display().to_string(),
                found: table.n_states,
                actions: table.n_actions,
                expected,
                attention: on_off(attention),
                hint,
            }
            .into());
        }
        Ok(ReplaySetup { obs_scene, view_scene, table, meta, attention, obs })
    }
}

fn on_off(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}

/// One decision of the replay (a row of `trajectory.csv`): the world the
/// frame was taken in, what the policy did, and how the trial stood after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayRow {
    /// Frame index, from 0.
    pub frame: u32,
    /// Time of the frame (s).
    pub t_s: f64,
    /// Robot pose at the frame (mm, mm, rad).
    pub robot: Pose,
    /// Ball centre at the frame (mm).
    pub ball: [f64; 2],
    /// Focal length the frame was seen with (mm).
    pub focal_mm: f64,
    /// Quantized state.
    pub state: usize,
    /// Greedy action index (0..9, [`Action::from_index`]).
    pub action: usize,
    /// How the trial stood after the action's step.
    pub outcome: Outcome,
}

/// What `replay` produced.
#[derive(Debug, Clone)]
pub struct ReplayOutcome {
    pub adapter: AdapterSummary,
    pub rows: Vec<ReplayRow>,
    /// The trial's end.
    pub outcome: Outcome,
    /// Simulated time from the start to the end of the trial (s).
    pub duration_s: f64,
    /// Frames in the GIF (all, or every 2nd of a long replay).
    pub gif_frames: usize,
    /// Files written: the frames, the GIF and the CSV.
    pub files: usize,
    pub gif: PathBuf,
    pub csv: PathBuf,
}

/// `blocked`, `goal`, `out`, `timeout` (or `running`).
pub fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Running => "running",
        Outcome::Blocked => "blocked",
        Outcome::Goal => "goal",
        Outcome::Out => "out",
        Outcome::Timeout => "timeout",
    }
}

/// A short description of an action, e.g. `L fwd, R back`.
pub fn action_name(a: usize) -> String {
    let w = |w: Wheel| match w {
        Wheel::Forward => "fwd",
        Wheel::Stop => "stop",
        Wheel::Backward => "back",
    };
    match Action::from_index(a) {
        Some(a) => format!("L {}, R {}", w(a.left), w(a.right)),
        None => format!("invalid action {a}"),
    }
}

/// File name of frame `k`.
pub fn frame_file(k: usize) -> String {
    format!("frame_{k:04}.png")
}

/// The frame index of a `frame_NNNN.png` name.
fn frame_index(name: &str) -> Option<usize> {
    let digits = name.strip_prefix("frame_")?.strip_suffix(".png")?;
    (digits.len() == 4 && digits.bytes().all(|b| b.is_ascii_digit())).then(|| digits.parse().ok())?
}

/// Runs the trial and writes the frames, `replay.gif` and `trajectory.csv`
/// into `args.out`.
pub fn replay(ctx: &GpuContext, args: &ReplayArgs) -> Result<ReplayOutcome, AppError> {
    let setup = args.setup()?;
    let folder_err = |source| ReplayError::Folder { path: args.out.display().to_string(), source };
    std::fs::create_dir_all(&args.out).map_err(folder_err)?;
    let field = Field::new(&setup.view_scene).map_err(crate::env::EnvError::from)?;
    let mut env = VecEnv::new(Some(ctx), &setup.obs_scene, setup.obs, setup.attention, 1)?;
    env.reset(0, &mut StdRng::seed_from_u64(args.seed))?;
    let quantizer = Quantizer::new(&setup.obs_scene.state, setup.attention)?;
    let mut renderer = Renderer::new(ctx, &setup.view_scene)?;
    let topdown = TopDown::new(&setup.view_scene, args.size.1.max(MIN_TOPDOWN_HEIGHT));
    let text = fonts_available();

    let mut rows = Vec::new();
    let mut robot_path = Vec::new();
    let mut ball_path = Vec::new();
    // The GIF's stride is known once the trial has ended; it reads the frames back.
    let mut frames_png = Vec::new();
    let mut prev = None;
    loop {
        let world = env.world(0).clone();
        let o = env.observe()?[0];
        let state = quantizer.quantize(&o.features, prev.as_ref());
        prev = Some(o.features);
        let action = setup.table.greedy(state);
        let step = env.step(0, Action::from_index(action).expect("a table of 9 actions"))?;
        let k = rows.len();
        let row = ReplayRow {
            frame: k as u32,
            t_s: world.time_s(field.dt),
            robot: world.robot,
            ball: [world.ball.x, world.ball.y],
            focal_mm: o.focal_mm,
            state,
            action,
            outcome: step.outcome,
        };
        robot_path.push(world.robot);
        ball_path.push(row.ball);
        let omni = renderer.render_one(&FrameSpec {
            pose: world.robot,
            ball: row.ball,
            focal_mm: o.focal_mm,
            noise_seed: k as u32,
        })?;
        let map = topdown.draw(&robot_path, &ball_path, text)?;
        let caption = text.then(|| caption(&row, setup.obs));
        let img = compose(&omni.rgb, &map, caption.as_deref())?;
        let path = args.out.join(frame_file(k));
        crate::io::write_atomic(&path, &encode_png(&path, &img)?)?;
        frames_png.push(path);
        rows.push(row);
        if step.outcome.is_terminal() {
            break;
        }
    }
    let n = rows.len();
    let stride = if n > GIF_MAX_FULL_FRAMES { 2 } else { 1 };
    let gif_path = args.out.join(GIF_FILE);
    let gif_frames = write_gif(&gif_path, &frames_png, stride, field.dt)?;
    let csv = args.out.join(CSV_FILE);
    crate::io::write_atomic(&csv, trajectory_csv(&rows).as_bytes())?;
    remove_stale_frames(&args.out, n).map_err(folder_err)?;
    Ok(ReplayOutcome {
        adapter: ctx.summary(),
        outcome: rows.last().map_or(Outcome::Running, |r| r.outcome),
        duration_s: n as f64 * field.dt,
        rows,
        gif_frames,
        files: n + 2,
        gif: gif_path,
        csv,
    })
}

/// The caption line of a frame.
fn caption(r: &ReplayRow, obs: ObsMode) -> String {
    let mut s = format!(
        "frame {}  t = {:.2} s  f = {:.1} mm  ({obs} obs)  state {}  action {}: {}",
        r.frame,
        r.t_s,
        r.focal_mm,
        r.state,
        r.action,
        action_name(r.action)
    );
    if r.outcome.is_terminal() {
        let _ = write!(s, "  -> {}", outcome_name(r.outcome));
    }
    s
}

/// `trajectory.csv`: one row per frame.
pub fn trajectory_csv(rows: &[ReplayRow]) -> String {
    let mut s = String::from(
        "frame,t_s,robot_x_mm,robot_y_mm,heading_deg,ball_x_mm,ball_y_mm,focal_mm,action,outcome,state,action_name\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.4},{:.1},{:.1},{:.2},{:.1},{:.1},{:.3},{},{},{},{}",
            r.frame,
            r.t_s,
            r.robot.x,
            r.robot.y,
            r.robot.heading.to_degrees(),
            r.ball[0],
            r.ball[1],
            r.focal_mm,
            r.action,
            outcome_name(r.outcome),
            r.state,
            action_name(r.action).replace(", ", " / ")
        );
    }
    s
}

fn encode_png(path: &Path, img: &RgbImage) -> Result<Vec<u8>, AppError> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|source| crate::io::IoError::Encode { path: path.display().to_string(), source })?;
    Ok(bytes)
}

/// Encodes every `stride`-th frame PNG into an animated GIF in memory (delay
/// `stride · dt`, looping) and writes it atomically; returns the frame count.
fn write_gif(path: &Path, frames: &[PathBuf], stride: usize, dt: f64) -> Result<usize, AppError> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let gif_err = |source| ReplayError::Gif { path: path.display().to_string(), source };
    let delay = image::Delay::from_saturating_duration(std::time::Duration::from_secs_f64(dt * stride as f64));
    let (mut bytes, mut count) = (Vec::new(), 0);
    {
        // Speed 10 of 1..=30: NeuQuant colour quantisation, fast enough for a
        // few hundred frames on a CPU and without visible banding on flat colour.
        let mut enc = GifEncoder::new_with_speed(&mut bytes, 10);
        enc.set_repeat(Repeat::Infinite).map_err(gif_err)?;
        for p in frames.iter().step_by(stride.max(1)) {
            let rgba = image::open(p).map_err(gif_err)?.to_rgba8();
            enc.encode_frame(image::Frame::from_parts(rgba, 0, 0, delay)).map_err(gif_err)?;
            count += 1;
        }
    }
    crate::io::write_atomic(path, &bytes)?;
    Ok(count)
}

/// Removes `frame_NNNN.png` files with `NNNN ≥ n` (left by a longer replay).
fn remove_stale_frames(dir: &Path, n: usize) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        if let Some(k) = e.file_name().to_str().and_then(frame_index) {
            if k >= n && e.file_type()?.is_file() {
                std::fs::remove_file(e.path())?;
            }
        }
    }
    Ok(())
}

/// Whether plotters can load the `sans-serif` font (fontconfig); without one
/// the pictures are drawn without text.
pub fn fonts_available() -> bool {
    static OK: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *OK.get_or_init(|| ("sans-serif", 14).into_font().box_size("Ag").is_ok())
}

fn draw_err(what: &'static str) -> impl Fn(&dyn std::fmt::Display) -> ReplayError {
    move |e| ReplayError::Draw { what, message: e.to_string() }
}

/// Puts the omni frame and the top-down map side by side, with the caption
/// (if any) in a strip below.
pub fn compose(omni: &RgbImage, map: &RgbImage, caption: Option<&str>) -> Result<RgbImage, ReplayError> {
    let strip = if caption.is_some() { CAPTION_HEIGHT } else { 0 };
    let (w, h) = (omni.width() + PANEL_GAP + map.width(), omni.height().max(map.height()) + strip);
    let mut img = RgbImage::from_pixel(w, h, Rgb([24, 24, 28]));
    image::imageops::replace(&mut img, omni, 0, ((h - strip - omni.height()) / 2) as i64);
    image::imageops::replace(&mut img, map, (omni.width() + PANEL_GAP) as i64, 0);
    if let Some(text) = caption {
        let err = draw_err("caption");
        let root = BitMapBackend::with_buffer(img.as_mut(), (w, h)).into_drawing_area();
        let style = ("sans-serif", 13).into_font().color(&RGBColor(235, 235, 235));
        root.draw(&Text::new(text, (6, (h - strip + 4) as i32), style)).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(img)
}

/// The top-down view of the half field: world `x` to the right, `y` up (the
/// goal at the bottom), uniform scale, with a strip at the top for a 1 m
/// scale bar.
#[derive(Debug, Clone, PartialEq)]
pub struct TopDown {
    /// Image size (px).
    pub width_px: u32,
    pub height_px: u32,
    /// Pixels per millimetre.
    pub scale: f64,
    /// Pixel position (continuous, pixel `i` covers `[i, i+1)`) of the world
    /// point `(−half width, field length)`: the far left field corner.
    pub origin_px: (f64, f64),
    half_width: f64,
    length: f64,
    line_w: f64,
    goal_half: f64,
    goal_depth: f64,
    area_half: f64,
    area_depth: f64,
    ball_r: f64,
    robot_r: f64,
    colours: Colours,
}

#[derive(Debug, Clone, PartialEq)]
struct Colours {
    carpet: RGBColor,
    line: RGBColor,
    floor: RGBColor,
    goal: RGBColor,
    ball: RGBColor,
    robot: RGBColor,
}

/// Margin around the field and goal in the top-down view (px).
pub const TOPDOWN_MARGIN_PX: f64 = 6.0;
/// Height of the scale-bar strip above the field (px).
pub const TOPDOWN_SCALE_STRIP_PX: f64 = 22.0;
/// Colour of the robot's heading tick.
pub const HEADING_COLOUR: [u8; 3] = [255, 215, 0];
/// Colour of the robot's path.
pub const ROBOT_PATH_COLOUR: [u8; 3] = [10, 10, 10];
/// Colour of the ball's path.
pub const BALL_PATH_COLOUR: [u8; 3] = [255, 140, 0];

impl TopDown {
    /// A view `height_px` high of `scene`'s half field and goal; the width
    /// follows from the field's aspect ratio.
    pub fn new(scene: &Scene, height_px: u32) -> Self {
        let (f, g) = (&scene.field, &scene.goal);
        let half_width = f.width_mm / 2.0;
        let span_y = f.length_mm + g.depth_mm;
        let scale = (height_px as f64 - TOPDOWN_SCALE_STRIP_PX - TOPDOWN_MARGIN_PX).max(1.0) / span_y;
        let width_px = (f.width_mm * scale + 2.0 * TOPDOWN_MARGIN_PX).ceil() as u32;
        let c = |c: [u8; 3]| RGBColor(c[0], c[1], c[2]);
        Self {
            width_px,
            height_px,
            scale,
            origin_px: (TOPDOWN_MARGIN_PX, TOPDOWN_SCALE_STRIP_PX),
            half_width,
            length: f.length_mm,
            line_w: f.line_width_mm,
            goal_half: g.width_mm / 2.0,
            goal_depth: g.depth_mm,
            area_half: f.goal_area_width_mm / 2.0,
            area_depth: f.goal_area_depth_mm,
            ball_r: scene.ball.radius_mm,
            robot_r: scene.robot.radius_mm,
            colours: Colours {
                carpet: c(f.carpet_color),
                line: c(f.line_color),
                floor: c(f.floor_color),
                goal: c(g.color),
                ball: c(scene.ball.color),
                robot: c(scene.robot.color),
            },
        }
    }

    /// Pixel position (continuous: `u` right, `v` down, pixel `i` covers
    /// `[i, i+1)`) of the world point `(x, y)` (mm).
    pub fn to_px(&self, x: f64, y: f64) -> (f64, f64) {
        (self.origin_px.0 + (x + self.half_width) * self.scale, self.origin_px.1 + (self.length - y) * self.scale)
    }

    /// The pixel (column, row) that contains the world point `(x, y)` (mm).
    pub fn pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let (u, v) = self.to_px(x, y);
        (u.floor() as i32, v.floor() as i32)
    }

    /// Radius (px) drawn for a length `r` (mm), at least 2 px.
    fn radius(&self, r: f64) -> i32 {
        ((r * self.scale).round() as i32).max(2)
    }

    /// Draws the field with the robot and ball at the last entries of their
    /// paths (poses in mm and rad, ball centres in mm) and the paths so far as
    /// polylines; with `text`, the scale bar is labelled.
    pub fn draw(&self, robot_path: &[Pose], ball_path: &[[f64; 2]], text: bool) -> Result<RgbImage, ReplayError> {
        let (w, h) = (self.width_px, self.height_px);
        let mut img = RgbImage::new(w, h);
        let err = draw_err("top-down view");
        let c = &self.colours;
        {
            let root = BitMapBackend::with_buffer(img.as_mut(), (w, h)).into_drawing_area();
            root.fill(&c.floor).map_err(|e| err(&e))?;
            let p = |x: f64, y: f64| self.pixel(x, y);
            // A filled world rectangle [x0, x1] × [y0, y1] (mm), at least 1 px thick.
            let rect = |x0: f64, x1: f64, y0: f64, y1: f64, col: &RGBColor| {
                let (a, b) = (p(x0, y1), p(x1, y0));
                let b = (b.0.max(a.0 + 1), b.1.max(a.1 + 1));
                root.draw(&Rectangle::new([a, b], col.filled())).map_err(|e| err(&e))
            };
            rect(-self.half_width, self.half_width, 0.0, self.length, &c.carpet)?;
            let lw = self.line_w.max(1.0 / self.scale);
            let hl = lw / 2.0;
            let (hw, len) = (self.half_width, self.length);
            // Boundary (both touch lines, the far end), the goal line and the goal area.
            rect(-hw, -hw + lw, 0.0, len, &c.line)?;
            rect(hw - lw, hw, 0.0, len, &c.line)?;
            rect(-hw, hw, len - lw, len, &c.line)?;
            rect(-hw, hw, -hl, hl, &c.line)?;
            rect(-self.area_half - hl, -self.area_half + hl, 0.0, self.area_depth, &c.line)?;
            rect(self.area_half - hl, self.area_half + hl, 0.0, self.area_depth, &c.line)?;
            rect(-self.area_half, self.area_half, self.area_depth - hl, self.area_depth + hl, &c.line)?;
            // The goal, painted blue inside, behind the line.
            rect(-self.goal_half, self.goal_half, -self.goal_depth, -hl, &c.goal)?;
            // 1 m scale bar in the top strip, with end ticks.
            let (u0, v0) = (self.origin_px.0.round() as i32, (self.origin_px.1 * 0.7).round() as i32);
            let u1 = u0 + (1000.0 * self.scale).round() as i32;
            let white = ShapeStyle::from(&WHITE).stroke_width(2);
            root.draw(&PathElement::new(vec![(u0, v0), (u1, v0)], white)).map_err(|e| err(&e))?;
            for u in [u0, u1] {
                root.draw(&PathElement::new(vec![(u, v0 - 4), (u, v0 + 3)], white)).map_err(|e| err(&e))?;
            }
            if text {
                let style = ("sans-serif", 12).into_font().color(&WHITE);
                root.draw(&Text::new("1000 mm", (u1 + 6, v0 - 7), style)).map_err(|e| err(&e))?;
            }
            let col = |c: [u8; 3]| RGBColor(c[0], c[1], c[2]);
            let path = |pts: Vec<(i32, i32)>, colour: RGBColor| {
                if pts.len() < 2 {
                    return Ok(());
                }
                root.draw(&PathElement::new(pts, ShapeStyle::from(&colour).stroke_width(2))).map_err(|e| err(&e))
            };
            path(ball_path.iter().map(|b| p(b[0], b[1])).collect(), col(BALL_PATH_COLOUR))?;
            path(robot_path.iter().map(|r| p(r.x, r.y)).collect(), col(ROBOT_PATH_COLOUR))?;
            if let Some(r) = robot_path.last() {
                let centre = p(r.x, r.y);
                let rad = self.radius(self.robot_r);
                root.draw(&Circle::new(centre, rad, c.robot.filled())).map_err(|e| err(&e))?;
                // Heading tick from half the radius to beyond the rim; the centre stays robot-coloured.
                let (dx, dy) = (r.heading.cos(), -r.heading.sin());
                let at = |k: f64| (centre.0 + (k * dx).round() as i32, centre.1 + (k * dy).round() as i32);
                let tick = ShapeStyle::from(&col(HEADING_COLOUR)).stroke_width(2);
                root.draw(&PathElement::new(vec![at(0.5 * rad as f64), at(rad as f64 + 5.0)], tick))
                    .map_err(|e| err(&e))?;
            }
            if let Some(b) = ball_path.last() {
                root.draw(&Circle::new(p(b[0], b[1]), self.radius(self.ball_r), c.ball.filled()))
                    .map_err(|e| err(&e))?;
            }
            root.present().map_err(|e| err(&e))?;
        }
        Ok(img)
    }
}
