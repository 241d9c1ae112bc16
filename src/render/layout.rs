//! The memory layout shared with `shaders/omni.wgsl`: uniforms, per-environment
//! input and output, per-row sums (`#[repr(C)]` + `Pod`; `tests/shaders.rs`
//! checks every size against naga's layout of the shader's structs), and the
//! uniforms of a scene.

use bytemuck::{Pod, Zeroable};

use crate::optics::{Lens, Surface};
use crate::scene::{Rgb, Scene, SceneError};

use super::BlobMoments;

/// Uniforms; keep in sync with `struct Params` in `shaders/omni.wgsl`
/// (`tests/shaders.rs` checks the size against naga's layout).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Params {
    pub a2: f32,
    pub b2: f32,
    pub c: f32,
    pub mirror_h: f32,
    pub rim_r2: f32,
    pub tan_g_rim: f32,
    pub pitch: f32,
    pub n_sub: u32,
    pub width: u32,
    pub height: u32,
    pub cx: f32,
    pub cy: f32,
    pub noise_sigma: f32,
    /// Which optics path the shader takes: 0 eq. 1's, 1 the general
    /// quadric ([`crate::optics`], `quad` … `shift` below), 2 the radial
    /// table of a turned profile (`table`).
    pub general: u32,
    pub n_envs: u32,
    pub _pad0: u32,
    pub field_hw: f32,
    pub field_len: f32,
    pub line_w: f32,
    pub ga_hw: f32,
    pub ga_depth: f32,
    pub goal_hw: f32,
    pub goal_h: f32,
    pub goal_d: f32,
    pub ball_r: f32,
    pub robot_r: f32,
    pub robot_h: f32,
    pub ambient: f32,
    pub diffuse: f32,
    pub shadows: u32,
    pub _pad1: u32,
    pub _pad2: u32,
    pub light_dir: [f32; 4],
    pub carpet: [f32; 4],
    pub line: [f32; 4],
    pub floor: [f32; 4],
    pub sky: [f32; 4],
    pub goal_in: [f32; 4],
    pub goal_out: [f32; 4],
    pub ball: [f32; 4],
    pub robot: [f32; 4],
    pub red_rule: [u32; 4],
    pub blue_rule: [u32; 4],
    /// General path: the quadric's `A`, `B` (mm), its sheet `z_min`, `z_max` (mm above the vertex).
    pub quad: [f32; 4],
    /// General path: camera height (mm, above the floor), telecentric
    /// magnification per mm of focal length (0: perspective), rim² (mm²).
    pub cam: [f32; 4],
    /// General path: rows of the mirror-to-robot rotation.
    pub rot: [[f32; 4]; 3],
    /// General path: the mirror's offset (mm) and vertex height (mm).
    pub shift: [f32; 4],
}

/// Entries of the radial path's table ([`RadialTable`]).
pub const RADIAL_ENTRIES: usize = 512;

/// The radial path's uniforms (`general = 2`, a turned profile), a binding
/// of their own so that the shader's per-invocation copy of [`Params`] stays
/// small: entry `k` is the scene ray at `r_sensor / f = k · cam[3]`: the
/// origin's distance from the axis and height (mm), the direction's outward
/// and up components; distance −1 past the mirror. Keep in sync with
/// `struct RadialTable` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct RadialTable {
    pub entries: [[f32; 4]; RADIAL_ENTRIES],
}

/// Per-environment input; keep in sync with `struct Env` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct EnvGpu {
    pub robot: [f32; 4],
    pub ball: [f32; 4],
    pub seed: [u32; 4],
}

/// Per-environment output of the batched perception; keep in sync with
/// `struct Feature` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct FeatureGpu {
    pub red_n: u32,
    pub red_su: u32,
    pub red_su_hi: u32,
    pub red_sv: u32,
    pub red_sv_hi: u32,
    pub blue_n: u32,
    pub blue_su: u32,
    pub blue_su_hi: u32,
    pub blue_sv: u32,
    pub blue_sv_hi: u32,
    pub blue_rmin: u32,
    pub _pad: u32,
}

impl FeatureGpu {
    /// The moments in px: counts, centroids and the smallest blue radius.
    pub fn moments(&self) -> BlobMoments {
        // Fixed point of the shader: FIX units per px.
        const FIX: f64 = 16.0;
        let wide = |lo: u32, hi: u32| ((hi as u64) << 32 | lo as u64) as f64 / FIX;
        let mean = |n: u32, s: f64| if n > 0 { s / n as f64 } else { f64::NAN };
        BlobMoments {
            red_count: self.red_n,
            red_centroid: (
                mean(self.red_n, wide(self.red_su, self.red_su_hi)),
                mean(self.red_n, wide(self.red_sv, self.red_sv_hi)),
            ),
            blue_count: self.blue_n,
            blue_centroid: (
                mean(self.blue_n, wide(self.blue_su, self.blue_su_hi)),
                mean(self.blue_n, wide(self.blue_sv, self.blue_sv_hi)),
            ),
            blue_min_radius: if self.blue_n > 0 { self.blue_rmin as f64 / FIX } else { f64::NAN },
        }
    }
}

/// Per-row moments of one environment; keep in sync with `struct RowSums`
/// in the shader (`tests/shaders.rs` checks the size).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct RowSums {
    /// Red pixels of the row.
    pub red_n: u32,
    /// Σ of their column centres (FIX units per px).
    pub red_su: u32,
    /// Blue pixels of the row.
    pub blue_n: u32,
    /// Σ of their column centres (FIX units per px).
    pub blue_su: u32,
    /// Smallest squared column offset of a blue pixel centre from the
    /// principal point (px²); `1e30` without one.
    pub blue_du2: f32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// Invocations per workgroup (`@workgroup_size` of every entry point): rows of
/// one environment in the render passes, environments in the reduction
/// (`tests/shaders.rs` checks it against the shader).
pub const WORKGROUP: u32 = 64;
/// Bytes of one `RowSums` of the shader (per-row moments).
pub(super) const ROW_SUMS_SIZE: u64 = size_of::<RowSums>() as u64;

fn albedo(c: Rgb) -> [f32; 4] {
    [c[0] as f32 / 255.0, c[1] as f32 / 255.0, c[2] as f32 / 255.0, 1.0]
}

impl Params {
    /// The uniforms of a scene.
    pub fn from_scene(scene: &Scene) -> Result<Self, SceneError> {
        Ok(Self::with_table(scene)?.0)
    }

    /// The uniforms of a scene and the radial path's table (zero unless
    /// the mirror is a turned profile).
    pub fn with_table(scene: &Scene) -> Result<(Self, RadialTable), SceneError> {
        let mut p = Self::eq1_part(scene);
        let mut table = RadialTable::zeroed();
        if scene.is_eq1() {
            return Ok((p, table));
        }
        let cam = scene.mirror_camera(scene.camera.focal_mm)?;
        let k = match cam.lens {
            Lens::Perspective => 0.0,
            Lens::Telecentric { magnification_per_mm } => magnification_per_mm,
        };
        let big = |z: f64| z.clamp(-1e30, 1e30) as f32;
        let rim = cam.surface.rim();
        p.cam = [cam.camera_height as f32, k as f32, (rim * rim) as f32, 0.0];
        match cam.surface {
            Surface::Quadric(q) => {
                p.general = 1;
                p.quad = [q.a as f32, q.b as f32, big(q.z_min), big(q.z_max)];
            }
            Surface::Profile(_) => {
                // The scene ray depends on r_sensor / f alone (the mirror is
                // coaxial): one table from the traced camera.
                p.general = 2;
                let (cx, cy) = cam.centre();
                let q_max = cam.rim_radius_px() * cam.pitch / cam.focal;
                let step = q_max / (RADIAL_ENTRIES - 1) as f64;
                p.cam[3] = step as f32;
                for (k, e) in table.entries.iter_mut().enumerate() {
                    let r_px = k as f64 * step * cam.focal / cam.pitch;
                    *e = match cam.pixel_ray(cx, cy - r_px) {
                        Some(r) => [r.origin.x as f32, r.origin.z as f32, r.dir.x as f32, r.dir.z as f32],
                        None => [-1.0, 0.0, 0.0, 0.0],
                    };
                }
            }
        }
        p.rot = std::array::from_fn(|i| [cam.rot[(i, 0)] as f32, cam.rot[(i, 1)] as f32, cam.rot[(i, 2)] as f32, 0.0]);
        p.shift = [cam.shift.x as f32, cam.shift.y as f32, cam.shift.z as f32, 0.0];
        // The rows' culling takes the rim's image radius as f / tan γ_rim
        // (sensor mm): a bound here, at every focal length.
        let rim_mm = cam.rim_radius_px() * cam.pitch;
        p.tan_g_rim = if rim_mm.is_finite() && rim_mm > 0.0 { (cam.focal / rim_mm) as f32 } else { 1e-6 };
        Ok((p, table))
    }

    /// The uniforms that eq. 1's path reads (the general ones zero).
    fn eq1_part(scene: &Scene) -> Self {
        let m = scene.mirror();
        let s = scene.sensor();
        let (cx, cy) = s.centre();
        let l = scene.light.direction;
        let ln = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        Params {
            a2: m.a2 as f32,
            b2: m.b2 as f32,
            c: m.c() as f32,
            mirror_h: m.height as f32,
            rim_r2: (m.rim_radius * m.rim_radius) as f32,
            tan_g_rim: m.tan_gamma_rim() as f32,
            pitch: s.pitch as f32,
            n_sub: scene.camera.supersampling,
            width: s.width,
            height: s.height,
            cx: cx as f32,
            cy: cy as f32,
            noise_sigma: scene.camera.noise_sigma as f32,
            general: 0,
            n_envs: 0,
            _pad0: 0,
            field_hw: scene.half_width() as f32,
            field_len: scene.field.length_mm as f32,
            line_w: scene.field.line_width_mm as f32,
            ga_hw: (scene.field.goal_area_width_mm / 2.0) as f32,
            ga_depth: scene.field.goal_area_depth_mm as f32,
            goal_hw: (scene.goal.width_mm / 2.0) as f32,
            goal_h: scene.goal.height_mm as f32,
            goal_d: scene.goal.depth_mm as f32,
            ball_r: scene.ball.radius_mm as f32,
            robot_r: scene.robot.radius_mm as f32,
            robot_h: scene.robot.height_mm as f32,
            ambient: scene.light.ambient as f32,
            diffuse: scene.light.diffuse as f32,
            shadows: scene.light.shadows as u32,
            _pad1: 0,
            _pad2: 0,
            light_dir: [(l[0] / ln) as f32, (l[1] / ln) as f32, (l[2] / ln) as f32, 0.0],
            carpet: albedo(scene.field.carpet_color),
            line: albedo(scene.field.line_color),
            floor: albedo(scene.field.floor_color),
            sky: albedo(scene.field.sky_color),
            goal_in: albedo(scene.goal.color),
            goal_out: albedo(scene.goal.outer_color),
            ball: albedo(scene.ball.color),
            robot: albedo(scene.robot.color),
            red_rule: scene.perception.ball.gpu_words(),
            blue_rule: scene.perception.goal.gpu_words(),
            quad: [0.0; 4],
            cam: [0.0; 4],
            rot: [[0.0; 4]; 3],
            shift: [0.0; 4],
        }
    }
}
