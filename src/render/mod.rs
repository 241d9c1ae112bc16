//! The GPU renderer: a compute shader (`shaders/omni.wgsl`) ray-traces the
//! field through the hyperbolic mirror, for a batch of environments in one
//! dispatch.
//!
//! The CPU side builds the uniforms from a [`Scene`], owns every buffer
//! (created once, grown only when a larger batch arrives) and reads back either
//! whole frames ([`Renderer::render`]) or just a few numbers per environment
//! ([`Renderer::render_moments`]): the batched perception that keeps the
//! pixels on the GPU; or both from one dispatch
//! ([`Renderer::render_rgb_with_moments`]).

use image::{GrayImage, RgbImage};

use crate::geometry::Pose;
use crate::gpu::{GpuContext, GpuError};
use crate::scene::{Scene, SceneError};

mod layout;
mod readback;

pub use layout::{EnvGpu, FeatureGpu, Params, RayGrid, RowSums, WORKGROUP};
use layout::{ROW_SUMS_SIZE, RadialTable};
use readback::split_rgba_id;

/// WGSL source of the renderer.
pub const SHADER_SOURCE: &str = include_str!("../../shaders/omni.wgsl");

/// What can go wrong while rendering.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// A GPU-level failure.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A frame asks for something the scene does not allow.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An empty batch.
    #[error("a render batch needs at least one frame")]
    EmptyBatch,
    /// An output buffer of the wrong size.
    #[error("the colour buffer has {found} bytes, the batch needs {expected} (frames × height × width × 3)")]
    OutputSize { expected: usize, found: usize },
}

/// Per-pixel object ids of the ground-truth mask (the alpha byte of the GPU
/// output): the object hit by the pixel-centre ray.
pub mod object_id {
    /// Sky, walls, anything beyond the scene.
    pub const NONE: u8 = 0;
    /// Outside the mirror rim: the black mirror holder.
    pub const HOLDER: u8 = 1;
    /// Carpet or the grey floor around the field.
    pub const FLOOR: u8 = 2;
    /// A white field line.
    pub const LINE: u8 = 3;
    /// The inside of the goal (painted blue).
    pub const GOAL: u8 = 4;
    pub const BALL: u8 = 5;
    /// The robot's own body.
    pub const ROBOT: u8 = 6;
    /// The outer faces of the goal's walls.
    pub const GOAL_OUTER: u8 = 7;
    /// Names, indexed by id.
    pub const NAMES: [&str; 8] = ["none", "holder", "floor", "line", "goal", "ball", "robot", "goal_outer"];
}

/// One frame to render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSpec {
    /// Robot pose (mm, rad).
    pub pose: Pose,
    /// Ball centre on the floor plane, world x, y (mm); it rests on the floor.
    pub ball: [f64; 2],
    /// Focal length (mm).
    pub focal_mm: f64,
    /// Seed of this frame's sensor noise (used when the scene's noise σ > 0).
    pub noise_seed: u32,
}

impl FrameSpec {
    /// The frame of the robot at `robot` (x mm, y mm, heading rad) and the
    /// ball at `ball` (mm) at the scene's focal length, with noise seed
    /// `noise_seed`; refuses a robot off the field and a ball inside the
    /// robot or off the field.
    pub fn checked(scene: &Scene, robot: (f64, f64, f64), ball: [f64; 2], noise_seed: u32) -> Result<Self, SceneError> {
        let pose = Pose::new(robot.0, robot.1, robot.2);
        scene.check_robot(&pose)?;
        scene.check_ball(&pose, ball)?;
        Ok(FrameSpec { pose, ball, focal_mm: scene.camera.focal_mm, noise_seed })
    }
}

/// A rendered frame read back to the CPU.
#[derive(Debug, Clone)]
pub struct RenderedFrame {
    pub rgb: RgbImage,
    /// Object id per pixel (see [`object_id`]), row-major.
    pub ids: GrayImage,
}

/// Colour-blob moments of one environment, from the batched GPU perception:
/// counts and centroids of all ball-red and goal-blue pixels (one component
/// assumed), and the smallest image radius of the blue pixels. The colour
/// rule alone decides, as in the CPU segmenter with `refine_edges = false`
/// (outline refinement looks at neighbours, which this per-pixel pass has not).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BlobMoments {
    /// Ball-red pixel count.
    pub red_count: u32,
    /// Centroid of the red pixels (px, continuous; pixel centres at i + 0.5).
    pub red_centroid: (f64, f64),
    pub blue_count: u32,
    pub blue_centroid: (f64, f64),
    /// Smallest distance (px) of a blue pixel centre from the image centre.
    pub blue_min_radius: f64,
}

/// The calibrated path's ray grid on the device (a 16-byte placeholder for
/// the other paths, which never read it).
fn ray_buffer(device: &wgpu::Device, queue: &wgpu::Queue, rays: &[[f32; 4]]) -> wgpu::Buffer {
    let buf = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("omni ray grid"),
        size: (size_of_val(rays) as u64).max(16),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    if !rays.is_empty() {
        queue.write_buffer(&buf, 0, bytemuck::cast_slice(rays));
    }
    buf
}

/// What the pipelines are specialised on (the shader's pipeline constants).
#[derive(Debug, Clone, Copy, PartialEq)]
struct PipelineKey {
    n_sub: u32,
    noise: bool,
    shadows: bool,
    /// The optics path (`Params::general`).
    general: u32,
}

impl PipelineKey {
    fn of(params: &Params) -> Self {
        Self {
            n_sub: params.n_sub,
            noise: params.noise_sigma > 0.0,
            shadows: params.shadows != 0,
            general: params.general,
        }
    }
}

/// The shader's compute entry points (the discriminant is the slot in
/// [`Pipelines::compiled`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Entry {
    Image,
    Features,
    ImageFeatures,
    Reduce,
}

impl Entry {
    const COUNT: usize = 4;

    fn name(self) -> &'static str {
        match self {
            Entry::Image => "render_image",
            Entry::Features => "render_features",
            Entry::ImageFeatures => "render_image_features",
            Entry::Reduce => "reduce_features",
        }
    }
}

// Every entry has a slot.
const _: () = assert!(Entry::Reduce as usize + 1 == Entry::COUNT);

/// The entry points for one [`PipelineKey`], each compiled the first time a
/// dispatch needs it: a command uses one or two of the four, and on a CPU
/// driver each costs tens of milliseconds to build (a 100-frame `dataset`
/// spent a tenth of its time on the three it never ran).
struct Pipelines {
    key: PipelineKey,
    compiled: [Option<wgpu::ComputePipeline>; Entry::COUNT],
}

/// Which entry point a dispatch runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Output {
    /// `render_image`: frames into the frame buffer.
    Image,
    /// `render_features`: only per-environment moments.
    Moments,
    /// `render_image_features`: frames and the moments of those frames.
    Both,
}

impl Output {
    fn frames(self) -> bool {
        self != Output::Moments
    }

    fn moments(self) -> bool {
        self != Output::Image
    }

    /// The entry point that traces the rays.
    fn entry(self) -> Entry {
        match self {
            Output::Image => Entry::Image,
            Output::Moments => Entry::Features,
            Output::Both => Entry::ImageFeatures,
        }
    }
}

/// Buffers sized for a batch; recreated only when a larger batch arrives.
struct Buffers {
    /// Environments the per-environment buffers hold.
    envs: usize,
    /// Frames the frame buffer and its staging twin hold (0: a 4-byte
    /// placeholder, for batches that only read moments back).
    frames: usize,
    env_buf: wgpu::Buffer,
    out_buf: wgpu::Buffer,
    feat_buf: wgpu::Buffer,
    out_staging: wgpu::Buffer,
    feat_staging: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

/// The renderer: pipelines, uniforms and buffers, made once and reused.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    /// Compiled specialisations, the current scene's first; a handful at most.
    pipelines: Vec<Pipelines>,
    layout: wgpu::BindGroupLayout,
    params_buf: wgpu::Buffer,
    /// The radial path's table ([`RadialTable`]), written with each scene.
    table_buf: wgpu::Buffer,
    /// The calibrated path's ray grid ([`layout::RayGrid`]), made with each scene.
    rays_buf: wgpu::Buffer,
    params: Params,
    scene: Scene,
    buffers: Option<Buffers>,
    max_binding: u64,
    // Reused host-side scratch: no allocation per frame.
    env_scratch: Vec<EnvGpu>,
    moments: Vec<BlobMoments>,
}

impl Renderer {
    /// Creates the shader module and the uniforms for `scene` (each pipeline
    /// is compiled by the first dispatch that needs it).
    pub fn new(ctx: &GpuContext, scene: &Scene) -> Result<Self, RenderError> {
        scene.validate()?;
        let device = ctx.device.clone();
        let (module, layout, pipeline_layout, params_buf, table_buf) =
            crate::gpu::scoped(&device, "creating the render shader", || {
                let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("omni.wgsl"),
                    source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
                });
                let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
                    binding,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                };
                let uniform = |binding, size: usize| wgpu::BindGroupLayoutEntry {
                    binding,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(size as u64),
                    },
                    count: None,
                };
                let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("omni layout"),
                    entries: &[
                        uniform(0, size_of::<Params>()),
                        storage(1, true),
                        storage(2, false),
                        storage(3, false),
                        storage(4, false),
                        uniform(5, size_of::<RadialTable>()),
                        storage(6, true),
                    ],
                });
                let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("omni pipeline layout"),
                    bind_group_layouts: &[Some(&layout)],
                    immediate_size: 0,
                });
                let params_buf = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("omni params"),
                    size: size_of::<Params>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let table_buf = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("omni radial table"),
                    size: size_of::<RadialTable>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                (module, layout, pipeline_layout, params_buf, table_buf)
            })?;
        let limits = device.limits();
        let (params, table, rays) = Params::with_table(scene)?;
        ctx.queue.write_buffer(&table_buf, 0, bytemuck::bytes_of(&table));
        let rays_buf = ray_buffer(&device, &ctx.queue, &rays);
        let mut r = Self {
            device,
            queue: ctx.queue.clone(),
            module,
            pipeline_layout,
            pipelines: Vec::new(),
            layout,
            params_buf,
            table_buf,
            rays_buf,
            params,
            scene: scene.clone(),
            buffers: None,
            max_binding: limits.max_storage_buffer_binding_size.min(limits.max_buffer_size),
            env_scratch: Vec::new(),
            moments: Vec::new(),
        };
        r.ensure_pipelines();
        Ok(r)
    }

    /// Makes the pipelines for the current scene's specialisation the first
    /// entry (none compiled yet the first time it is asked for).
    fn ensure_pipelines(&mut self) {
        let key = PipelineKey::of(&self.params);
        match self.pipelines.iter().position(|p| p.key == key) {
            Some(k) => self.pipelines.swap(0, k),
            None => self.pipelines.insert(0, Pipelines { key, compiled: Default::default() }),
        }
    }

    /// The current specialisation's pipeline of `entry`, compiled now if no
    /// dispatch has needed it before.
    fn ensure_entry(&mut self, entry: Entry) -> Result<(), RenderError> {
        let slot = entry as usize;
        let p = &self.pipelines[0];
        if p.compiled[slot].is_some() {
            return Ok(());
        }
        let key = p.key;
        let (device, module, pl) = (&self.device, &self.module, &self.pipeline_layout);
        let pipeline = crate::gpu::scoped(device, "creating the render pipelines", || {
            let constants = [
                ("N_SUB", key.n_sub as f64),
                ("NOISE", if key.noise { 1.0 } else { 0.0 }),
                ("SHADOWS", if key.shadows { 1.0 } else { 0.0 }),
                ("GENERAL", if key.general == 1 { 1.0 } else { 0.0 }),
                ("RADIAL", if key.general == 2 { 1.0 } else { 0.0 }),
                ("GRID", if key.general >= 3 { 1.0 } else { 0.0 }),
                ("GRID_ORIGINS", if key.general == 4 { 1.0 } else { 0.0 }),
            ];
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry.name()),
                layout: Some(pl),
                module,
                entry_point: Some(entry.name()),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    // No workgroup memory in this shader.
                    zero_initialize_workgroup_memory: false,
                },
                cache: None,
            })
        })?;
        self.pipelines[0].compiled[slot] = Some(pipeline);
        Ok(())
    }

    fn pipeline(&self, entry: Entry) -> &wgpu::ComputePipeline {
        self.pipelines[0].compiled[entry as usize].as_ref().expect("ensure_entry compiled it")
    }

    /// The uniforms of the current scene (what [`crate::moments::frame_moments`]
    /// needs to reproduce the GPU moments of a frame read back).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The scene being rendered.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Switches to another scene (buffers regrow if the image grew; the
    /// pipelines are compiled once per supersampling / noise / shadow setting).
    pub fn set_scene(&mut self, scene: &Scene) -> Result<(), RenderError> {
        scene.validate()?;
        if scene.camera.width_px != self.scene.camera.width_px || scene.camera.height_px != self.scene.camera.height_px
        {
            self.buffers = None;
        }
        let (params, table, rays) = Params::with_table(scene)?;
        self.queue.write_buffer(&self.table_buf, 0, bytemuck::bytes_of(&table));
        // The bind group names the grid's buffer: a new one, a new group
        // (only where a calibrated camera comes or goes).
        if !rays.is_empty() || self.rays_buf.size() > 16 {
            self.rays_buf = ray_buffer(&self.device, &self.queue, &rays);
            self.buffers = None;
        }
        self.params = params;
        self.scene = scene.clone();
        self.ensure_pipelines();
        Ok(())
    }

    fn pixels(&self) -> u64 {
        self.params.width as u64 * self.params.height as u64
    }

    /// Bytes of `frames` frames' colours, `B·H·W·3` (px, 3 bytes each).
    pub fn rgb_len(&self, frames: usize) -> usize {
        self.pixels() as usize * 3 * frames
    }

    /// Buffers for `envs` environments, `frames` of them with frames (image
    /// batches; moments batches need none). Grown, never shrunk.
    fn ensure_buffers(&mut self, envs: usize, frames: usize) -> Result<(), RenderError> {
        let (envs, frames) = match &self.buffers {
            Some(b) if b.envs >= envs && b.frames >= frames => return Ok(()),
            Some(b) => (envs.max(b.envs), frames.max(b.frames)),
            None => (envs, frames),
        };
        let out_size = (self.pixels() * 4 * frames as u64).max(4);
        let rows_size = self.params.height as u64 * ROW_SUMS_SIZE * envs as u64;
        for (what, count, needed) in
            [("the frame batch", frames, out_size), ("the row sums of the batch", envs, rows_size)]
        {
            if needed > self.max_binding {
                return Err(GpuError::TooLarge { what, frames: count, needed, limit: self.max_binding }.into());
            }
        }
        let env_size = (size_of::<EnvGpu>() * envs) as u64;
        let feat_size = (size_of::<FeatureGpu>() * envs) as u64;
        let d = &self.device;
        let buf = |label, size, usage| {
            d.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        use wgpu::BufferUsages as U;
        let env_buf = buf("omni envs", env_size, U::STORAGE | U::COPY_DST);
        let out_buf = buf("omni frames", out_size, U::STORAGE | U::COPY_SRC);
        let feat_buf = buf("omni features", feat_size, U::STORAGE | U::COPY_SRC);
        let rows_buf = buf("omni row sums", rows_size, U::STORAGE);
        let out_staging = buf("omni frames staging", out_size, U::MAP_READ | U::COPY_DST);
        let feat_staging = buf("omni features staging", feat_size, U::MAP_READ | U::COPY_DST);
        let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("omni bind group"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: self.params_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: env_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: out_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: feat_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: rows_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 5, resource: self.table_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 6, resource: self.rays_buf.as_entire_binding() },
            ],
        });
        self.buffers =
            Some(Buffers { envs, frames, env_buf, out_buf, feat_buf, out_staging, feat_staging, bind_group });
        Ok(())
    }

    /// Uploads the batch and records the dispatches plus the copy of what is
    /// to be read back; submits it.
    fn dispatch(&mut self, frames: &[FrameSpec], output: Output) -> Result<(), RenderError> {
        if frames.is_empty() {
            return Err(RenderError::EmptyBatch);
        }
        for f in frames {
            self.scene.check_focal(f.focal_mm)?;
        }
        self.ensure_buffers(frames.len(), if output.frames() { frames.len() } else { 0 })?;
        let trace = output.entry();
        self.ensure_entry(trace)?;
        if output.moments() {
            self.ensure_entry(Entry::Reduce)?;
        }
        let r = self.scene.ball.radius_mm as f32;
        self.env_scratch.clear();
        self.env_scratch.extend(frames.iter().map(|f| {
            let (s, c) = f.pose.heading.sin_cos();
            EnvGpu {
                robot: [f.pose.x as f32, f.pose.y as f32, c as f32, s as f32],
                ball: [f.ball[0] as f32, f.ball[1] as f32, r, f.focal_mm as f32],
                seed: [f.noise_seed, 0, 0, 0],
            }
        }));
        let mut params = self.params;
        params.n_envs = frames.len() as u32;
        let b = self.buffers.as_ref().expect("buffers were just ensured");
        debug_assert!(self.pipelines[0].key == PipelineKey::of(&params), "pipelines follow the scene");
        self.queue.write_buffer(&self.params_buf, 0, bytemuck::bytes_of(&params));
        self.queue.write_buffer(&b.env_buf, 0, bytemuck::cast_slice(&self.env_scratch));
        let n = frames.len() as u32;
        let mut enc =
            self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("omni render") });
        {
            let mut pass = enc
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("omni trace"), timestamp_writes: None });
            pass.set_bind_group(0, &b.bind_group, &[]);
            // One invocation per row and environment.
            let rows = params.height.div_ceil(WORKGROUP);
            pass.set_pipeline(self.pipeline(trace));
            pass.dispatch_workgroups(rows, n, 1);
            if output.moments() {
                // Every field of every environment's `Feature` is written here.
                pass.set_pipeline(self.pipeline(Entry::Reduce));
                pass.dispatch_workgroups(n.div_ceil(WORKGROUP), 1, 1);
            }
        }
        if output.frames() {
            enc.copy_buffer_to_buffer(&b.out_buf, 0, &b.out_staging, 0, self.pixels() * 4 * n as u64);
        }
        if output.moments() {
            let len = (size_of::<FeatureGpu>() * n as usize) as u64;
            enc.copy_buffer_to_buffer(&b.feat_buf, 0, &b.feat_staging, 0, len);
        }
        self.queue.submit([enc.finish()]);
        Ok(())
    }

    /// Renders a batch and reads every frame back.
    pub fn render(&mut self, frames: &[FrameSpec]) -> Result<Vec<RenderedFrame>, RenderError> {
        let mut out = Vec::new();
        self.render_into(frames, &mut out)?;
        Ok(out)
    }

    /// Renders a batch into `out`, one frame per spec, reusing the images
    /// already in `out` (those of this renderer's size; others are replaced)
    /// before allocating new ones: a caller
    /// that renders batch after batch hands back the frames it is done with
    /// and the host never touches fresh memory (on a CPU driver the page
    /// faults of ten fresh megabytes a batch cost as much as copying them).
    pub fn render_into(&mut self, frames: &[FrameSpec], out: &mut Vec<RenderedFrame>) -> Result<(), RenderError> {
        self.dispatch(frames, Output::Image)?;
        let (w, h) = (self.params.width, self.params.height);
        let len = self.pixels() * 4 * frames.len() as u64;
        let b = self.buffers.as_ref().expect("buffers exist after dispatch");
        let fresh = || RenderedFrame { rgb: RgbImage::new(w, h), ids: GrayImage::new(w, h) };
        out.truncate(frames.len());
        for f in out.iter_mut().filter(|f| f.rgb.dimensions() != (w, h) || f.ids.dimensions() != (w, h)) {
            *f = fresh();
        }
        out.resize_with(frames.len(), fresh);
        // Split RGBA8 + id straight out of the mapped staging buffer (no
        // intermediate copy), on one thread per core: on a CPU driver the
        // GPU's threads are idle meanwhile, so this copy is on the critical
        // path of every batch.
        let px = self.pixels() as usize;
        crate::gpu::read_buffer(&self.device, &b.out_staging, len, |bytes| {
            let threads = std::thread::available_parallelism().map_or(1, |t| t.get()).min(out.len());
            let per = out.len().div_ceil(threads.max(1));
            std::thread::scope(|sc| {
                for (src, dst) in bytes.chunks(per * px * 4).zip(out.chunks_mut(per)) {
                    sc.spawn(move || {
                        for (s, f) in src.chunks_exact(px * 4).zip(dst) {
                            split_rgba_id(s, &mut f.rgb, &mut f.ids);
                        }
                    });
                }
            })
        })?;
        Ok(())
    }

    /// Renders a batch, writes every frame's colours into `rgb` (frame after
    /// frame, row-major, 3 bytes per px: `B·H·W·3` bytes, where the caller
    /// wants them, no copy in between) and returns the frames' colour-blob
    /// moments, both from one dispatch: the shader counts the moments of each
    /// pixel as it writes it, so they are those of the frame read back
    /// ([`crate::moments::frame_moments`]) and the colours are the bytes of
    /// [`Renderer::render`]'s frames.
    pub fn render_rgb_with_moments(
        &mut self,
        frames: &[FrameSpec],
        rgb: &mut [u8],
    ) -> Result<&[BlobMoments], RenderError> {
        let len = self.rgb_len(frames.len());
        if rgb.len() != len {
            return Err(RenderError::OutputSize { expected: len, found: rgb.len() });
        }
        self.dispatch(frames, Output::Both)?;
        let b = self.buffers.as_ref().expect("buffers exist after dispatch");
        crate::gpu::read_buffer(&self.device, &b.out_staging, len as u64 / 3 * 4, |bytes| {
            for (p, c) in bytes.chunks_exact(4).zip(rgb.chunks_exact_mut(3)) {
                c.copy_from_slice(&p[..3]);
            }
        })?;
        self.read_moments(frames.len())
    }

    /// Renders one frame.
    pub fn render_one(&mut self, frame: &FrameSpec) -> Result<RenderedFrame, RenderError> {
        Ok(self.render(std::slice::from_ref(frame))?.pop().expect("one frame in, one out"))
    }

    /// Renders a batch without writing the frames: only the per-environment
    /// colour-blob moments come back (a few numbers each).
    pub fn render_moments(&mut self, frames: &[FrameSpec]) -> Result<&[BlobMoments], RenderError> {
        self.dispatch(frames, Output::Moments)?;
        self.read_moments(frames.len())
    }

    /// The first `n` moments of the staging buffer (after a dispatch that wrote them).
    fn read_moments(&mut self, n: usize) -> Result<&[BlobMoments], RenderError> {
        let b = self.buffers.as_ref().expect("buffers exist after dispatch");
        let moments = &mut self.moments;
        moments.clear();
        crate::gpu::read_buffer(&self.device, &b.feat_staging, (size_of::<FeatureGpu>() * n) as u64, |bytes| {
            // Read unaligned: no alignment is promised for the mapped range.
            moments.extend(
                bytes
                    .chunks_exact(size_of::<FeatureGpu>())
                    .map(|c| bytemuck::pod_read_unaligned::<FeatureGpu>(c).moments()),
            )
        })?;
        Ok(&self.moments)
    }
}
