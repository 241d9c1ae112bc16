//! The memory layout shared with `shaders/omni.wgsl`: uniforms, per-environment
//! input and output, per-row sums (`#[repr(C)]` + `Pod`; `tests/shaders.rs`
//! checks every size against naga's layout of the shader's structs), and the
//! uniforms of a scene.

use bytemuck::{Pod, Zeroable};
use nalgebra::Vector3;

use crate::optics::{CalibratedCamera, Lens, MirrorCamera, SceneRay, Surface};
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
    /// table of a coaxial turned profile (`table`), 3 the ray grid of a
    /// calibrated camera ([`RayGrid`]), 4 the ray grid of an offset or tilted
    /// turned profile.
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
/// and up components; distance −1 past the mirror. For an offset or tilted
/// profile (`general = 4`) it holds the profile's knots `(ρ, z, dz/dρ)`
/// instead (mm, mm, unitless), `quad[1]` of them. Keep in sync with
/// `struct RadialTable` in the shader.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct RadialTable {
    pub entries: [[f32; 4]; RADIAL_ENTRIES],
}

/// Entries per axis of the grid paths' grid ([`RayGrid`]).
pub const RAY_GRID: usize = 513;

/// The grid paths' values over the zoom-free sensor coordinates
/// `q = (x_s, y_s) / f` (image right and up, sensor mm per mm of focal
/// length), `n × n` entries on `[−q_max, q_max]²`, row `j` (up) after row
/// `j − 1`; `w ≥ 0` where there is a ray, `−1` where not.
///
/// - A calibrated camera (`general = 3`, docs/design.md §10.1): unit
///   robot-frame directions from the viewpoint, `w = 1` ([`RayGrid::ray`]). The
///   field-of-view mask is the shader's, on the interpolated ray.
/// - An offset or tilted turned profile (`general = 4`, docs/design.md §10):
///   where the camera ray meets the mirror (robot frame, mm), as the f64
///   tracer finds it ([`MirrorCamera::surface_point`]), the surface
///   continued a little past the rim, and in `w` the profile's piece there
///   ([`crate::optics::Profile::piece`], where the shader's search for the
///   sample's piece starts); the shader reflects the camera ray there about
///   the profile's normal, or sees the holder past the rim
///   ([`RayGrid::mirror_ray`]).
///   A perspective pinhole's or a telecentric lens's ray depends on `q`
///   alone, so one grid serves every focal length.
#[derive(Debug, Clone, PartialEq)]
pub struct RayGrid {
    pub n: usize,
    pub q_max: f64,
    /// The largest `|q|` at which a ray within the field of view is seen.
    pub q_reach: f64,
    pub entries: Vec<[f32; 4]>,
}

impl RayGrid {
    /// The grid of `cam` (at the scene's `focal_mm`), covering the image at
    /// the shortest focal length `zoom_min` (mm) or the camera's rays,
    /// whichever is less; `pitch` is the scene's pixel pitch (mm).
    pub fn of(cam: &CalibratedCamera, pitch: f64, focal: f64, zoom_min: f64) -> Self {
        let n = RAY_GRID;
        let (cx, cy) = cam.centre();
        let (w, h) = (cam.width as f64, cam.height as f64);
        let corners = cx.max(w - cx).max(cy.max(h - cy)) + 1.0;
        let q_image = corners * pitch / zoom_min;
        // The rays' own reach, along eight directions, at focal_mm.
        let reach = (0..8)
            .map(|i| {
                let (s, c) = (i as f64 * std::f64::consts::FRAC_PI_4).sin_cos();
                let mut r = 0.5;
                while r < 1e5 && cam.unmasked_ray(cx + r * c, cy + r * s).is_some() {
                    r *= 1.01;
                }
                r
            })
            .fold(0.0, f64::max);
        let q_max = q_image.min(reach * pitch / focal * 1.05);
        let cell = 2.0 * q_max / (n - 1) as f64;
        // With how far from the centre rays within the field of view are
        // seen: the rows' culling bound, a cell's diagonal further.
        let mut q_reach: f64 = 0.0;
        let mut entries = Vec::with_capacity(n * n);
        for j in 0..n {
            let qy = -q_max + cell * j as f64;
            for i in 0..n {
                let qx = -q_max + cell * i as f64;
                let (u, v) = (cx + qx * focal / pitch, cy - qy * focal / pitch);
                entries.push(match cam.unmasked_ray(u, v) {
                    Some(q) => {
                        if q.z >= cam.cos_half_fov - 1e-6 {
                            q_reach = q_reach.max(qx.hypot(qy));
                        }
                        let d = cam.camera_to_robot(q);
                        [d.x as f32, d.y as f32, d.z as f32, 1.0]
                    }
                    None => [0.0, 0.0, 0.0, -1.0],
                });
            }
        }
        RayGrid { n, q_max, q_reach: q_reach + 1.5 * cell, entries }
    }

    /// The grid of a mirror camera (any focal length: its rays depend on `q`
    /// alone), covering the rim's image or the image at the shortest focal
    /// length `zoom_min` (mm), whichever is less.
    pub fn of_mirror(cam: &MirrorCamera, zoom_min: f64) -> Self {
        let n = RAY_GRID;
        let (cx, cy) = cam.centre();
        let corners = cx.max(cy) * std::f64::consts::SQRT_2 + 1.0;
        let q_image = corners * cam.pitch / zoom_min;
        let q_max = q_image.min(cam.rim_radius_px() * cam.pitch / cam.focal * 1.05);
        let cell = 2.0 * q_max / (n - 1) as f64;
        // One row of entries and its reach; rows in parallel (each point is a
        // marched trace).
        let row = |j: usize| -> (Vec<[f32; 4]>, f64) {
            let qy = -q_max + cell * j as f64;
            let mut reach: f64 = 0.0;
            let entries = (0..n)
                .map(|i| {
                    let qx = -q_max + cell * i as f64;
                    let (u, v) = (cx + qx * cam.focal / cam.pitch, cy - qy * cam.focal / cam.pitch);
                    // Points a little past the rim too, so that the shader
                    // finds the rim between two entries.
                    match cam.surface_point(u, v, 1.25) {
                        Some((o, pl)) => {
                            let rho = pl.x.hypot(pl.y);
                            if rho <= cam.surface.rim() {
                                reach = reach.max(qx.hypot(qy));
                            }
                            let piece = match cam.surface {
                                Surface::Profile(p) => p.piece(rho),
                                Surface::Quadric(_) => 0,
                            };
                            [o.x as f32, o.y as f32, o.z as f32, piece as f32]
                        }
                        None => [0.0, 0.0, 0.0, -1.0],
                    }
                })
                .collect();
            (entries, reach)
        };
        let threads = std::thread::available_parallelism().map_or(1, |t| t.get()).min(n);
        let rows: Vec<(Vec<[f32; 4]>, f64)> = std::thread::scope(|s| {
            let row = &row;
            let parts: Vec<_> = (0..threads)
                .map(|t| s.spawn(move || (t * n / threads..(t + 1) * n / threads).map(row).collect::<Vec<_>>()))
                .collect();
            parts.into_iter().flat_map(|h| h.join().expect("a ray grid row panicked")).collect()
        });
        let q_reach = rows.iter().map(|r| r.1).fold(0.0, f64::max);
        let entries = rows.into_iter().flat_map(|r| r.0).collect();
        RayGrid { n, q_max, q_reach: q_reach + 1.5 * cell, entries }
    }

    /// The shader's reading of the grid at `q` (the twin of `trace_grid` in
    /// `shaders/omni.wgsl`): bilinear, `None` where a corner has no ray.
    pub fn ray(&self, qx: f64, qy: f64) -> Option<[f64; 3]> {
        let last = (self.n - 1) as f64;
        let gx = (qx + self.q_max) / (2.0 * self.q_max) * last;
        let gy = (qy + self.q_max) / (2.0 * self.q_max) * last;
        if !(gx >= 0.0 && gy >= 0.0 && gx <= last && gy <= last) {
            return None;
        }
        let (i, j) = ((gx as usize).min(self.n - 2), (gy as usize).min(self.n - 2));
        let (a, b) = (gx - i as f64, gy - j as f64);
        let e = |i: usize, j: usize| self.entries[j * self.n + i];
        let c = [e(i, j), e(i + 1, j), e(i, j + 1), e(i + 1, j + 1)];
        if c.iter().any(|x| x[3] < 0.0) {
            return None;
        }
        let wts = [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b];
        Some(std::array::from_fn(|k| (0..4).map(|m| wts[m] * c[m][k] as f64).sum()))
    }

    /// The scene ray at `q` of a mirror's grid as the shader makes it (the
    /// twin of `grid_mirror_ray` in `shaders/omni.wgsl`): the camera ray of
    /// `cam` reflected at the interpolated hit point about the surface's
    /// normal there.
    pub fn mirror_ray(&self, cam: &MirrorCamera, qx: f64, qy: f64) -> Option<SceneRay> {
        let p = Vector3::from(self.ray(qx, qy)?);
        let (cx, cy) = cam.centre();
        let (_, d) = cam.camera_ray(cx + qx * cam.focal / cam.pitch, cy - qy * cam.focal / cam.pitch);
        let rt = cam.rot.transpose();
        let (pl, dl) = (rt * (p - cam.shift), rt * d);
        // Past the rim: the holder.
        if pl.x * pl.x + pl.y * pl.y > cam.surface.rim().powi(2) {
            return None;
        }
        let ray = cam.reflect(pl, dl);
        // The shader's origin is the interpolated point itself.
        Some(SceneRay { origin: p, ..ray })
    }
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

    /// The uniforms of a scene, the radial path's table (zero unless
    /// the mirror is a coaxial turned profile) and the grid paths' ray grid
    /// (empty unless the camera is calibrated or the mirror a misaligned
    /// turned profile).
    pub fn with_table(scene: &Scene) -> Result<(Self, RadialTable, Vec<[f32; 4]>), SceneError> {
        let mut p = Self::eq1_part(scene);
        let table = RadialTable::zeroed();
        if scene.is_eq1() {
            return Ok((p, table, Vec::new()));
        }
        if scene.is_calibrated() {
            let c = &scene.camera;
            let cam = scene.calibrated_camera(c.focal_mm)?;
            let grid = RayGrid::of(&cam, c.pixel_pitch_mm, c.focal_mm, c.zoom_min_mm);
            let (cx, cy) = cam.centre();
            // The optical axis's height component in the robot frame: −1 down, 1 up.
            let axis = cam.camera_to_robot(nalgebra::Vector3::z()).z as f32;
            p.general = 3;
            p.cx = cx as f32;
            p.cy = cy as f32;
            p.cam = [cam.camera_height as f32, axis, cam.cos_half_fov as f32, grid.q_max as f32];
            p.quad = [grid.n as f32, 0.0, 0.0, 0.0];
            // The rows' culling takes the image of the rays seen as the rim's:
            // f / tan γ_rim = f · q_reach (sensor mm).
            p.tan_g_rim = (1.0 / grid.q_reach) as f32;
            return Ok((p, table, grid.entries));
        }
        let mut table = table;
        let cam = scene.mirror_camera(scene.camera.focal_mm)?;
        let k = match cam.lens {
            Lens::Perspective => 0.0,
            Lens::Telecentric { magnification_per_mm } => magnification_per_mm,
        };
        let big = |z: f64| z.clamp(-1e30, 1e30) as f32;
        let rim = cam.surface.rim();
        p.cam = [cam.camera_height as f32, k as f32, (rim * rim) as f32, 0.0];
        p.rot = std::array::from_fn(|i| [cam.rot[(i, 0)] as f32, cam.rot[(i, 1)] as f32, cam.rot[(i, 2)] as f32, 0.0]);
        p.shift = [cam.shift.x as f32, cam.shift.y as f32, cam.shift.z as f32, 0.0];
        match cam.surface {
            Surface::Profile(profile) if !cam.aligned() => {
                // An offset or tilted profile: its traced hit points on a grid
                // over (x_s, y_s) / f, its knots in the table for the normal.
                let grid = RayGrid::of_mirror(&cam, scene.camera.zoom_min_mm);
                p.general = 4;
                let knots = profile.knots();
                for (e, k) in table.entries.iter_mut().zip(knots) {
                    *e = [k[0] as f32, k[1] as f32, k[2] as f32, 0.0];
                }
                p.quad = [grid.n as f32, knots.len() as f32, 0.0, 0.0];
                p.cam[3] = grid.q_max as f32;
                p.tan_g_rim = (1.0 / grid.q_reach) as f32;
                return Ok((p, table, grid.entries));
            }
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
        // The rows' culling takes the rim's image radius as f / tan γ_rim
        // (sensor mm): a bound here, at every focal length.
        let rim_mm = cam.rim_radius_px() * cam.pitch;
        p.tan_g_rim = if rim_mm.is_finite() && rim_mm > 0.0 { (cam.focal / rim_mm) as f32 } else { 1e-6 };
        Ok((p, table, Vec::new()))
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
