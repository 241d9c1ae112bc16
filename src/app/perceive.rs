//! `omnikeeper perceive`: the colour-blob segmenter on an image file.

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::app::{AppError, load_scene};
pub use crate::goal_fit::{Perception, perceive_image};

/// Options of `omnikeeper perceive`.
#[derive(Debug, Clone, clap::Args)]
pub struct PerceiveArgs {
    /// Image file (PNG, JPEG, GIF, BMP, TIFF or WebP; any size, detected from the content).
    pub image: PathBuf,
    /// Scene file (TOML) whose `[perception]` table is used; the built-in
    /// default scene when omitted.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Image centre U,V for the polar coordinates (px from the top-left
    /// corner; pixel i covers [i, i+1)); the middle of the image when omitted.
    #[arg(long, value_parser = parse_centre, allow_hyphen_values = true)]
    pub centre: Option<(f64, f64)>,
    /// Print the features as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also write the colour-coded segmentation mask (PNG): kept ball
    /// component red, kept goal component blue, other ball/goal-coloured
    /// pixels dark red/dark blue, the rest black.
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
    /// Focal length (mm) the image was taken at: also fit the goal mouth
    /// with the scene's camera model and goal size, which gives the
    /// direction of the goal-mouth centre (the blob centroid's is not) and
    /// its distance. The image must come from the scene's camera, at any
    /// size (the sensor keeps its size); not with --centre.
    #[arg(long)]
    pub focal: Option<f64>,
}

/// `U,V` (px).
pub fn parse_centre(s: &str) -> Result<(f64, f64), String> {
    let v = crate::app::parse_ball(s).map_err(|e| e.replace("X,Y (mm)", "U,V (px)"))?;
    Ok((v[0], v[1]))
}

/// Segments the image (and writes the mask when asked); with `--focal`
/// fits the goal mouth.
pub fn perceive(args: &PerceiveArgs) -> Result<Perception, AppError> {
    crate::goal_fit::check_centre_focal(args.centre, args.focal)?;
    if let Some(mask) = &args.mask {
        let mut inputs = vec![("IMAGE", args.image.as_path())];
        inputs.extend(args.scene.as_deref().map(|s| ("--scene", s)));
        crate::io::check_outputs(&inputs, &[("--mask", mask)], args.force)?;
    }
    let scene = load_scene(args.scene.as_deref())?;
    // Settings first, so that a bad focal length fails before the image is read.
    if let Some(f) = args.focal {
        scene.check_focal(f)?;
    }
    let img = crate::perception::load_image(&args.image)?;
    Ok(perceive_image(&scene, (&img).into(), args.centre, args.focal, args.mask.as_deref())?)
}

/// The features (and the goal fit) as a few lines of text (units in every line).
pub fn describe(p: &Perception) -> String {
    let f = &p.features;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "image {}x{} px, centre ({:.1}, {:.1}) px",
        f.width_px, f.height_px, f.centre_px[0], f.centre_px[1]
    );
    let b = &f.ball;
    if b.visible {
        let _ = writeln!(
            s,
            "ball: visible, area {} px, centroid ({:.2}, {:.2}) px, r = {:.2} px, θ = {:.2}°",
            b.area_px, b.u_px, b.v_px, b.r_px, b.theta_deg
        );
    } else {
        let _ = writeln!(s, "ball: not visible");
    }
    let g = &f.goal;
    if g.blob.visible {
        let _ = writeln!(
            s,
            "goal: visible, area {} px, centroid ({:.2}, {:.2}) px, r = {:.2} px, θ = {:.2}°, nearest r = {:.2} px, width {:.1}°",
            g.blob.area_px, g.blob.u_px, g.blob.v_px, g.blob.r_px, g.blob.theta_deg, g.min_r_px, g.width_deg
        );
    } else {
        let _ = writeln!(s, "goal: not visible");
    }
    if let Some(g) = &p.goal_fit {
        let _ = writeln!(
            s,
            "goal mouth (camera-model fit): centre θ = {:.2}°, {:.0} mm away; robot at ({:.0}, {:.0}) mm, heading {:.1}° in the goal's frame; misfit {:.3}",
            g.centre_theta_deg, g.centre_distance_mm, g.robot[0], g.robot[1], g.robot[2], g.misfit
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_parses() {
        assert_eq!(parse_centre("160.5,-3").unwrap(), (160.5, -3.0));
        let e = parse_centre("1").unwrap_err();
        assert!(e.contains("U,V (px)"), "{e}");
    }
}
