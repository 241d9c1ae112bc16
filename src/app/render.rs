//! `omnikeeper render` and `omnikeeper info`.

use std::path::PathBuf;

use crate::app::{AppError, CameraArgs, parse_ball, parse_robot, scene_with_camera};
use crate::gpu::{AdapterSummary, GpuContext};
use crate::labels::{FrameLabels, frame_labels};
use crate::render::{FrameSpec, RenderedFrame, Renderer};
use crate::scene::Scene;

/// Options of `omnikeeper render`.
#[derive(Debug, Clone, clap::Args)]
pub struct RenderArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Robot pose X,Y,HEADING_DEG: mm, mm, degrees counter-clockwise from world +x.
    #[arg(long, value_parser = parse_robot, default_value = "0,500,90", allow_hyphen_values = true)]
    pub robot: (f64, f64, f64),
    /// Ball centre X,Y on the floor (mm).
    #[arg(long, value_parser = parse_ball, default_value = "600,1800", allow_hyphen_values = true)]
    pub ball: [f64; 2],
    /// Focal length (mm); the scene's start value when omitted.
    #[arg(long)]
    pub focal: Option<f64>,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the ground-truth labels (JSON).
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Also write the per-pixel object-id mask (greyscale PNG, ids in README).
    #[arg(long)]
    pub gt_mask: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
}

/// What `render` produced.
pub struct RenderOutcome {
    pub adapter: AdapterSummary,
    pub frame: RenderedFrame,
    pub labels: FrameLabels,
}

impl RenderArgs {
    /// The scene with this command's overrides applied, validated.
    pub fn scene(&self) -> Result<Scene, AppError> {
        Ok(scene_with_camera(self.scene.as_deref(), &self.camera, self.focal)?)
    }

    /// The frame to render, checked against the scene.
    pub fn frame(&self, scene: &Scene) -> Result<FrameSpec, AppError> {
        frame_spec(scene, self.robot, self.ball, self.seed)
    }
}

/// The frame `render` draws: robot pose `(x mm, y mm, heading rad)` and ball
/// `[x, y]` (mm) checked against the scene, at the scene's start focal
/// length, noise seed `seed`.
pub fn frame_spec(scene: &Scene, robot: (f64, f64, f64), ball: [f64; 2], seed: u32) -> Result<FrameSpec, AppError> {
    Ok(FrameSpec::checked(scene, robot, ball, seed)?)
}

/// Renders one frame to PNG, with optional labels and ground-truth mask.
pub fn render(ctx: &GpuContext, args: &RenderArgs) -> Result<RenderOutcome, AppError> {
    let mut outputs = vec![("--output", args.output.as_path())];
    outputs.extend(args.labels.as_deref().map(|p| ("--labels", p)));
    outputs.extend(args.gt_mask.as_deref().map(|p| ("--gt-mask", p)));
    let mut inputs = vec![];
    inputs.extend(args.scene.as_deref().map(|p| ("--scene", p)));
    crate::io::check_outputs(&inputs, &outputs, args.force)?;
    let scene = args.scene()?;
    let spec = args.frame(&scene)?;
    let mut renderer = Renderer::new(ctx, &scene)?;
    let frame = renderer.render_one(&spec)?;
    let labels = frame_labels(&scene, &spec.pose, spec.ball, spec.focal_mm)?;
    crate::io::save_png(&args.output, &frame.rgb)?;
    if let Some(p) = &args.labels {
        crate::io::save_json(p, &labels)?;
    }
    if let Some(p) = &args.gt_mask {
        crate::io::save_png(p, &frame.ids)?;
    }
    Ok(RenderOutcome { adapter: ctx.summary(), frame, labels })
}

/// The adapter in use, for `omnikeeper info`.
pub fn info(ctx: &GpuContext) -> AdapterSummary {
    ctx.summary()
}
