// omni-keeper renderer: per pixel and supersample, the camera ray from the
// pinhole at the lower mirror focus F_c = (0, 0, -c) through the sensor point
// is intersected with the hyperboloid, reflected about its normal and traced
// into the field (floor and lines, goal, ball, robot body, and the shadows
// of the ball, the robot and the goal's faces).
//
// Entry points:
// - `render_image` writes one u32 per pixel, RGBA8 with the object id (see
//   `ID_*`) of the pixel-centre ray in the alpha byte;
// - `render_features` writes no frame, only per-row colour-blob sums, and
//   `reduce_features` adds the rows of each environment into its `Feature`
//   (batched perception);
// - `render_image_features` writes the frame and its row sums (then
//   `reduce_features`): frames and features from one dispatch.
//
// Layout of the work: one invocation per image row of one environment
// (global x = row, global y = environment). An invocation traces only the
// pixels of its row that can see the mirror (the chord of the rim's image,
// computed from the environment's focal length); the rest of the row is the
// black mirror holder. This layout is chosen for CPU drivers (llvmpipe): they
// run 8 invocations as the lanes of one SIMD vector and execute every branch
// of the shader for the whole vector; only loops end early when all lanes are
// done. Neighbouring rows have nearly the same chord, so the lanes of a vector
// stay busy, and pixels outside the rim cost nothing. The hot path is written
// branch-free (`select`) for the same reason.
//
// Units: mm for the scene, mm on the sensor; the mirror frame has X along the
// robot heading, Y to its left, Z up, origin at the hyperboloid centre.
//
// Keep `Params`, `Env`, `Feature` and `RowSums` in sync with `src/render/layout.rs` (`Feature` is `FeatureGpu` there).

// Pipeline constants, fixed per pipeline so that the compiler drops what is
// off: supersamples per axis (= Params.n_sub), sensor noise on
// (= Params.noise_sigma > 0), shadows on (= Params.shadows).
override N_SUB: u32 = 2u;
override NOISE: bool = false;
override SHADOWS: bool = true;
// The general optics path (docs/design.md §10): any mirror of revolution,
// offset or tilted, perspective or telecentric (= Params.general).
override GENERAL: bool = false;
// The radial path: a coaxial turned profile, its scene rays from a table
// over r_sensor / f (= Params.general == 2).
override RADIAL: bool = false;
const RADIAL_ENTRIES: u32 = 512u;
// The grid path: a calibrated camera (docs/design.md §10.1), its rays from a
// grid over (x_s, y_s) / f (= Params.general == 3).
override GRID: bool = false;
// With GRID, an offset or tilted turned profile: where the camera ray meets
// the mirror from a grid over (x_s, y_s) / f, the reflection about the
// profile's normal there (= Params.general == 4).
override GRID_ORIGINS: bool = false;

struct Params {
    a2: f32,            // mirror a² (mm²)
    b2: f32,            // mirror b² (mm²)
    c: f32,             // focal distance sqrt(a²+b²) (mm)
    mirror_h: f32,      // hyperboloid centre above the floor (mm)
    rim_r2: f32,        // rim radius squared (mm²)
    tan_g_rim: f32,     // tan γ of the camera ray through the rim
    pitch: f32,         // pixel pitch (mm)
    n_sub: u32,         // supersamples per axis (the pipeline uses N_SUB)
    width: u32,
    height: u32,
    cx: f32,            // principal point (px, continuous)
    cy: f32,
    noise_sigma: f32,   // 8-bit levels
    general: u32,       // the optics path: 1 general, 2 radial, 3 grid, 4 grid with origins (the pipeline constants)
    n_envs: u32,
    _pad0: u32,
    field_hw: f32,      // half field width (mm)
    field_len: f32,
    line_w: f32,
    ga_hw: f32,         // half goal-area width
    ga_depth: f32,
    goal_hw: f32,       // half goal-mouth width
    goal_h: f32,
    goal_d: f32,
    ball_r: f32,
    robot_r: f32,
    robot_h: f32,
    ambient: f32,
    diffuse: f32,
    shadows: u32,       // (the pipeline uses SHADOWS)
    _pad1: u32,
    _pad2: u32,
    light_dir: vec4<f32>,  // unit, towards the light (world), z > 0
    carpet: vec4<f32>,     // albedos, 0..1
    line: vec4<f32>,
    floor: vec4<f32>,
    sky: vec4<f32>,
    goal_in: vec4<f32>,
    goal_out: vec4<f32>,
    ball: vec4<f32>,
    robot: vec4<f32>,
    // Colour rules of the batched perception (see `src/perception/colour.rs`).
    // (channel, min level, min margin, min ratio · 256), as `src/perception/colour.rs`.
    red_rule: vec4<u32>,
    blue_rule: vec4<u32>,
    // General optics path (src/optics/mod.rs): mirror x² + y² + A z² + B z = 0
    // in its own frame (origin at the vertex), the part z_min ≤ z ≤ z_max.
    // Grid path: quad.x = rays per axis; cam = viewpoint height (mm), the
    // optical axis's z (−1 down, 1 up), cos of half the field of view,
    // the grid's half extent q_max.
    quad: vec4<f32>,       // A, B (mm), z_min, z_max (mm)
    cam: vec4<f32>,        // camera height (mm), telecentric k (1/mm, 0 = pinhole), rim² (mm²), radial step
    rot0: vec4<f32>,       // rows of the mirror-to-robot rotation
    rot1: vec4<f32>,
    rot2: vec4<f32>,
    shift: vec4<f32>,      // mirror offset x, y and vertex height (mm), unused
}

// Radial path (a binding of its own, read in place, not copied per
// invocation): the scene ray at r_sensor / f = k · cam.w: origin's distance
// from the axis and height (mm), direction's outward and up parts; −1 past
// the mirror. GRID_ORIGINS: the profile's knots (ρ, z, dz/dρ) instead,
// quad.y of them. Keep in sync with `RadialTable` in src/render/layout.rs.
struct RadialTable {
    entries: array<vec4<f32>, RADIAL_ENTRIES>,
}

struct Env {
    robot: vec4<f32>,  // x, y (mm), cos heading, sin heading
    ball: vec4<f32>,   // x, y, z (mm) of the ball centre, focal length (mm)
    seed: vec4<u32>,   // noise seed, unused x3
}

// Per environment: for ball-red and goal-blue pixels, the count and the sums of
// the pixel-centre coordinates (u, v) in fixed point (FIX units per px) as
// 64-bit (lo, hi) pairs; for the goal also the smallest image radius (FIX
// units, 0xffffffff when there is no blue pixel).
struct Feature {
    red_n: u32,
    red_su: u32,
    red_su_hi: u32,
    red_sv: u32,
    red_sv_hi: u32,
    blue_n: u32,
    blue_su: u32,
    blue_su_hi: u32,
    blue_sv: u32,
    blue_sv_hi: u32,
    blue_rmin: u32,
    _pad: u32,
}

// Per row of one environment (written by `render_features`): counts, sums of
// the fixed-point u of the red and blue pixels (the v of a row is one number),
// and the smallest squared horizontal offset (px²) of a blue pixel centre
// from the principal point.
struct RowSums {
    red_n: u32,
    red_su: u32,
    blue_n: u32,
    blue_su: u32,
    blue_du2: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> U: Params;
// The uniforms, copied once per invocation (`P = U` at the top of each entry
// point). llvmpipe turns uniform loads inside loops into bounds-checked
// per-lane gathers; a private copy lives in registers.
var<private> P: Params;

// Values derived from the uniforms, computed once per invocation (`derive`):
// the driver does not hoist loop-invariant work out of loops by itself.
struct Derived {
    ia2: f32,          // 1 / a²
    ib2: f32,          // 1 / b²
    qb: f32,           // 2c / b²: hyperboloid quadratic, t coefficient per unit d.z
    qc: f32,           // 1 − c² / b²: its constant term
    tg2: f32,          // tan² γ_rim
    ball_r2: f32,
    inv_ball_r: f32,
    robot_r2: f32,
    light_a: f32,      // |light.xy|²
    inv_light_a: f32,
    light_vertical: bool,
    inv_light_z: f32,
    inv_light: vec3<f32>,  // 1 / light_dir per axis (BIG where that axis is 0)
    goal_lo: vec3<f32>,    // the goal's box (mm, world): x, y, z lower corner
    goal_hi: vec3<f32>,    // and upper corner
}
var<private> K: Derived;

fn derive() {
    P = U;
    let l = P.light_dir.xyz;
    let la = dot(l.xy, l.xy);
    K = Derived(
        1.0 / P.a2,
        1.0 / P.b2,
        2.0 * P.c / P.b2,
        1.0 - P.c * P.c / P.b2,
        P.tan_g_rim * P.tan_g_rim,
        P.ball_r * P.ball_r,
        1.0 / P.ball_r,
        P.robot_r * P.robot_r,
        la,
        1.0 / max(la, 1e-20),
        la < 1e-12,
        1.0 / l.z,
        select(1.0 / l, vec3<f32>(BIG), abs(l) < vec3<f32>(1e-12)),
        vec3<f32>(-P.goal_hw, -P.goal_d, 0.0),
        vec3<f32>(P.goal_hw, 0.0, P.goal_h),
    );
}
@group(0) @binding(1) var<storage, read> envs: array<Env>;
@group(0) @binding(2) var<storage, read_write> out_px: array<u32>;
@group(0) @binding(3) var<storage, read_write> feats: array<Feature>;
@group(0) @binding(4) var<storage, read_write> rows: array<RowSums>;
@group(0) @binding(5) var<uniform> TABLE: RadialTable;
// Grid path: unit robot-frame directions (GRID_ORIGINS: hit points on the
// mirror, robot frame, mm, w the profile's piece there), w = −1 where there
// is no ray. Keep in sync with
// `RayGrid` in src/render/layout.rs.
@group(0) @binding(6) var<storage, read> RAYS: array<vec4<f32>>;

const ID_NONE: u32 = 0u;
const ID_HOLDER: u32 = 1u;
const ID_FLOOR: u32 = 2u;
const ID_LINE: u32 = 3u;
const ID_GOAL: u32 = 4u;
const ID_BALL: u32 = 5u;
const ID_ROBOT: u32 = 6u;
const ID_GOAL_OUTER: u32 = 7u;

const BIG: f32 = 1e30;
const FIX: f32 = 16.0;

// Colour (0..1, linear in the albedo) and object id of one traced sample.
struct Sample {
    rgb: vec3<f32>,
    id: u32,
}

// What an invocation needs of its environment, unpacked once.
struct View {
    robot: vec2<f32>,  // robot centre = mirror axis (mm, world)
    rot: vec2<f32>,    // cos, sin of the heading
    ball: vec3<f32>,   // ball centre (mm, world)
    f: f32,            // focal length (mm)
}

fn floor_albedo(x: f32, y: f32) -> vec4<f32> {
    // xyz: albedo, w: 1 on a field line. Signed distances (mm, ≤ 0 inside):
    // e_field to the field's boundary, e_ga to the goal area's.
    let ax = abs(x);
    let e_field = max(ax - P.field_hw, max(-y, y - P.field_len));
    let e_ga = max(ax - P.ga_hw, y - P.ga_depth);
    let lw = P.line_w;
    // Boundary, goal line, the goal area's two side lines and its front line.
    let on_line = e_field <= 0.0 && (e_field >= -lw || (e_ga <= 0.0 && e_ga >= -lw));
    // The carpet continues under the goal.
    let carpet = e_field <= 0.0 || (ax <= P.goal_hw && y < 0.0 && y >= -P.goal_d);
    let a = select(P.floor.xyz, P.carpet.xyz, carpet);
    return vec4<f32>(select(a, P.line.xyz, on_line), select(0.0, 1.0, on_line));
}

// Ray parameters at which `o + t d` (with `inv` = 1 / d per axis) meets the
// goal's four faces, thin rectangles: x the back wall (y = −depth), y the left
// side wall (x = −w/2), z the right one (x = +w/2), w the roof (z = height);
// BIG where the ray misses a face or meets it behind its origin.
fn goal_faces(o: vec3<f32>, d: vec3<f32>, inv: vec3<f32>) -> vec4<f32> {
    let gw = P.goal_hw;
    let gd = P.goal_d;
    let gh = P.goal_h;
    let tb = (-gd - o.y) * inv.y;
    let pb = o.xz + tb * d.xz;
    let tl = (-gw - o.x) * inv.x;
    let pl = o.yz + tl * d.yz;
    let tr = (gw - o.x) * inv.x;
    let pr = o.yz + tr * d.yz;
    let tf = (gh - o.z) * inv.z;
    let pf = o.xy + tf * d.xy;
    // Side walls span y ∈ [−depth, 0], z ∈ [0, height].
    let side_lo = vec2<f32>(-gd, 0.0);
    let side_hi = vec2<f32>(0.0, gh);
    return vec4<f32>(
        select(BIG, tb, tb > 0.0 && abs(pb.x) <= gw && pb.y >= 0.0 && pb.y <= gh),
        select(BIG, tl, tl > 0.0 && all(pl >= side_lo) && all(pl <= side_hi)),
        select(BIG, tr, tr > 0.0 && all(pr >= side_lo) && all(pr <= side_hi)),
        select(BIG, tf, tf > 0.0 && abs(pf.x) <= gw && pf.y >= -gd && pf.y <= 0.0),
    );
}

// Whether the shadow ray q + s l (s > 0, l towards the light) meets one of
// the goal's four faces. The goal is the box [−w/2, w/2] × [−depth, 0] ×
// [0, height] with its front (y = 0) and bottom (z = 0) open. A line meets a
// box's boundary at most twice: where it enters (the latest of the three
// slabs' near crossings) and where it leaves (the earliest far one); the ray
// meets a face iff one of those, ahead of q, is on a closed face. (Cheaper
// than `goal_faces`' four rectangles; the primary ray keeps those, since it
// needs the face and its side, and there the box measured no cheaper.)
fn goal_shadow(q: vec3<f32>) -> bool {
    let l = P.light_dir.xyz;
    let s1 = (K.goal_lo - q) * K.inv_light;
    let s2 = (K.goal_hi - q) * K.inv_light;
    let near = min(s1, s2);
    let far = max(s1, s2);
    let s_in = max(max(near.x, near.y), near.z);
    let s_out = min(min(far.x, far.y), far.z);
    // The axis of each crossing.
    let in_x = near.x >= max(near.y, near.z);
    let in_y = !in_x && near.y >= near.z;
    let out_x = far.x <= min(far.y, far.z);
    let out_y = !out_x && far.y <= far.z;
    // Entering by the front means moving to −y, by the bottom moving up;
    // leaving by them the other way.
    let in_open = select((l.z > 0.0), (l.y < 0.0), in_y) && !in_x;
    let out_open = select((l.z < 0.0), (l.y > 0.0), out_y) && !out_x;
    let crosses = s_in <= s_out && s_out > 0.0;
    return crosses && ((s_in > 0.0 && !in_open) || !out_open);
}

// Nearest hit along o + t d (d unit) and its shaded colour. Rays start on the
// mirror: above the robot's top and inside its radius, so of the robot body
// only the top disc can be hit.
fn trace_scene(o: vec3<f32>, d: vec3<f32>, v: View) -> Sample {
    let inv = 1.0 / d;
    let down = d.z < 0.0;
    // Floor.
    var t = select(BIG, -o.z * inv.z, down);
    var id = ID_NONE;
    id = select(id, ID_FLOOR, down);
    var n = vec3<f32>(0.0, 0.0, 1.0);
    // Robot top disc z = robot_h.
    let tr = (P.robot_h - o.z) * inv.z;
    let pr = o.xy + tr * d.xy - v.robot;
    let hit_r = down && tr < t && dot(pr, pr) <= K.robot_r2;
    t = select(t, tr, hit_r);
    id = select(id, ID_ROBOT, hit_r);
    // Ball (the ray starts outside it).
    let oc = o - v.ball;
    let bb = dot(oc, d);
    let disc = bb * bb - (dot(oc, oc) - K.ball_r2);
    let tb = -bb - sqrt(max(disc, 0.0));
    let hit_b = disc >= 0.0 && tb > 0.0 && tb < t;
    t = select(t, tb, hit_b);
    id = select(id, ID_BALL, hit_b);
    // Goal: back wall, two side walls, roof; the inside faces are painted.
    // Each face shows its inside (normal towards the goal's interior) to a
    // viewer on the interior side of its own plane: the back wall when
    // o.y > −depth, the left wall (x = −w/2) when o.x > −w/2, the right one
    // when o.x < w/2, the roof when o.z < height. From beside the goal the far
    // side wall's inside is seen through the mouth.
    let g = goal_faces(o, d, inv);
    let hit_back = g.x < t;
    let in_back = o.y > -P.goal_d;
    t = select(t, g.x, hit_back);
    id = select(id, select(ID_GOAL_OUTER, ID_GOAL, in_back), hit_back);
    n = select(n, vec3<f32>(0.0, select(-1.0, 1.0, in_back), 0.0), hit_back);
    let hit_lw = g.y < t;
    let in_l = o.x > -P.goal_hw;
    t = select(t, g.y, hit_lw);
    id = select(id, select(ID_GOAL_OUTER, ID_GOAL, in_l), hit_lw);
    n = select(n, vec3<f32>(select(-1.0, 1.0, in_l), 0.0, 0.0), hit_lw);
    let hit_rw = g.z < t;
    let in_r = o.x < P.goal_hw;
    t = select(t, g.z, hit_rw);
    id = select(id, select(ID_GOAL_OUTER, ID_GOAL, in_r), hit_rw);
    n = select(n, vec3<f32>(select(1.0, -1.0, in_r), 0.0, 0.0), hit_rw);
    let hit_roof = g.w < t;
    let in_roof = o.z < P.goal_h;
    t = select(t, g.w, hit_roof);
    id = select(id, select(ID_GOAL_OUTER, ID_GOAL, in_roof), hit_roof);
    n = select(n, vec3<f32>(0.0, 0.0, select(1.0, -1.0, in_roof)), hit_roof);

    let p = o + t * d;
    let is_ball = id == ID_BALL;
    n = select(n, (p - v.ball) * K.inv_ball_r, is_ball);
    let fl = floor_albedo(p.x, p.y);
    let is_floor = id == ID_FLOOR;
    id = select(id, ID_LINE, is_floor && fl.w > 0.5);
    var albedo = select(P.goal_out.xyz, P.goal_in.xyz, id == ID_GOAL);
    albedo = select(albedo, fl.xyz, is_floor);
    albedo = select(albedo, P.robot.xyz, id == ID_ROBOT);
    albedo = select(albedo, P.ball.xyz, is_ball);

    let l = P.light_dir.xyz;
    var lambert = max(dot(n, l), 0.0);
    if SHADOWS {
        let q = p + n * 0.5;
        // Ball: the shadow ray q + s l (s > 0) meets the sphere.
        let qc = q - v.ball;
        let sb = dot(qc, l);
        let sc = dot(qc, qc) - K.ball_r2;
        let ball_shadow = sb * sb >= sc && (sb < 0.0 || sc < 0.0);
        // Robot: the ray passes through the solid cylinder; the s-interval
        // inside its infinite radius against the one between its floor and top.
        let qo = q.xy - v.robot;
        let cb = dot(qo, l.xy);
        let cc = dot(qo, qo) - K.robot_r2;
        let cdisc = cb * cb - K.light_a * cc;
        let cs = sqrt(max(cdisc, 0.0));
        let s0 = select((-cb - cs) * K.inv_light_a, -BIG, K.light_vertical);
        let s1 = select((cs - cb) * K.inv_light_a, BIG, K.light_vertical);
        let round_ok = select(cdisc >= 0.0, cc <= 0.0, K.light_vertical);
        let lo = max(max(s0, -q.z * K.inv_light_z), 0.0);
        let hi = min(s1, (P.robot_h - q.z) * K.inv_light_z);
        let robot_shadow = id != ID_ROBOT && round_ok && lo <= hi;
        lambert = select(lambert, 0.0, ball_shadow || robot_shadow || goal_shadow(q));
    }
    let shaded = albedo * (P.ambient + P.diffuse * lambert);
    return Sample(select(shaded, P.sky.xyz, id == ID_NONE), id);
}

// The general path of one sensor point (xs, ys) (mm, image right and up):
// the twin of `MirrorCamera::pixel_ray` in src/optics/mod.rs.
fn trace_general(xs: f32, ys: f32, v: View) -> Sample {
    // The camera ray in the robot frame: a pinhole, or parallel rays.
    let tele = P.cam.y > 0.0;
    let m = v.f * P.cam.y;
    let o = select(vec3<f32>(0.0, 0.0, P.cam.x), vec3<f32>(ys / m, -xs / m, P.cam.x), tele);
    let d = select(vec3<f32>(ys, -xs, v.f), vec3<f32>(0.0, 0.0, 1.0), tele);
    // Into the mirror's frame: Rᵀ (o − shift), Rᵀ d.
    let w = o - P.shift.xyz;
    let ol = P.rot0.xyz * w.x + P.rot1.xyz * w.y + P.rot2.xyz * w.z;
    let dl = P.rot0.xyz * d.x + P.rot1.xyz * d.y + P.rot2.xyz * d.z;
    // x² + y² + A z² + B z = 0 along ol + t dl: the first root on the sheet.
    let qa = dl.x * dl.x + dl.y * dl.y + P.quad.x * dl.z * dl.z;
    let qb = 2.0 * (ol.x * dl.x + ol.y * dl.y + P.quad.x * ol.z * dl.z) + P.quad.y * dl.z;
    let qc = ol.x * ol.x + ol.y * ol.y + P.quad.x * ol.z * ol.z + P.quad.y * ol.z;
    let disc = qb * qb - 4.0 * qa * qc;
    let sq = sqrt(max(disc, 0.0));
    let q = -0.5 * (qb + select(-sq, sq, qb >= 0.0));
    let linear = abs(qa) <= 1e-6 * dot(dl, dl);
    let t1 = select(q / qa, -qc / qb, linear);
    let t2 = select(qc / q, -qc / qb, linear);
    let lo = min(t1, t2);
    let hi = max(t1, t2);
    let z_lo = ol.z + lo * dl.z;
    let z_hi = ol.z + hi * dl.z;
    let ok_lo = lo > 0.0 && z_lo >= P.quad.z && z_lo <= P.quad.w;
    let ok_hi = hi > 0.0 && z_hi >= P.quad.z && z_hi <= P.quad.w;
    let t = select(hi, lo, ok_lo);
    let pl = ol + t * dl;
    let n = vec3<f32>(2.0 * pl.x, 2.0 * pl.y, 2.0 * P.quad.x * pl.z + P.quad.y);
    let nn = dot(n, n);
    let rl = (dl * nn - (2.0 * dot(dl, n)) * n) * (1.0 / (sqrt(dot(dl, dl)) * nn));
    // Back to the robot frame.
    let pm = vec3<f32>(dot(P.rot0.xyz, pl), dot(P.rot1.xyz, pl), dot(P.rot2.xyz, pl)) + P.shift.xyz;
    let rn = vec3<f32>(dot(P.rot0.xyz, rl), dot(P.rot1.xyz, rl), dot(P.rot2.xyz, rl));
    let hit = (ok_lo || ok_hi) && (linear || disc >= 0.0);
    return leave_mirror(pm, rn, v, !hit || pl.x * pl.x + pl.y * pl.y > P.cam.z);
}

// The scene ray leaving the mirror at `pm` along `rn` (robot frame), traced
// in the world (heading, robot position); the black holder where `holder`.
// The general, radial and grid paths end here.
fn leave_mirror(pm: vec3<f32>, rn: vec3<f32>, v: View, holder: bool) -> Sample {
    let ch = v.rot.x;
    let sh = v.rot.y;
    let ow = vec3<f32>(v.robot.x + ch * pm.x - sh * pm.y, v.robot.y + sh * pm.x + ch * pm.y, pm.z);
    let dw = vec3<f32>(ch * rn.x - sh * rn.y, sh * rn.x + ch * rn.y, rn.z);
    let s = trace_scene(ow, dw, v);
    return Sample(select(s.rgb, vec3<f32>(0.0), holder), select(s.id, ID_HOLDER, holder));
}

// The radial path of one sensor point (xs, ys) (mm): the scene ray
// interpolated from the table, turned to the point's azimuth; the twin of
// `Params::from_scene`'s table and `MirrorCamera::pixel_ray`.
fn trace_radial(xs: f32, ys: f32, v: View) -> Sample {
    let rs = sqrt(xs * xs + ys * ys);
    let x = rs / (v.f * P.cam.w);
    let k = min(u32(x), RADIAL_ENTRIES - 2u);
    let w = x - f32(k);
    let a = TABLE.entries[k];
    let b = TABLE.entries[k + 1u];
    let e = a + w * (b - a);
    // Image-up is the heading: (y_s, −x_s) / r_s is the azimuth's direction.
    let az = select(vec2<f32>(ys, -xs) / rs, vec2<f32>(1.0, 0.0), rs <= 0.0);
    let pm = vec3<f32>(e.x * az.x, e.x * az.y, e.y);
    let rn = vec3<f32>(e.z * az.x, e.z * az.y, e.w);
    return leave_mirror(pm, rn, v, x >= f32(RADIAL_ENTRIES - 1u) || a.x < 0.0 || b.x < 0.0);
}

// The grid path of one sensor point (xs, ys) (mm): the value interpolated
// bilinearly from the grid at (xs, ys) / f; the twin of `RayGrid::ray`.
fn trace_grid(xs: f32, ys: f32, v: View) -> Sample {
    let n = u32(P.quad.x);
    let last = f32(n - 1u);
    let g = (vec2<f32>(xs, ys) / v.f + P.cam.w) / (2.0 * P.cam.w) * last;
    let inside = all(g >= vec2<f32>(0.0)) && all(g <= vec2<f32>(last));
    let ij = min(vec2<u32>(max(g, vec2<f32>(0.0))), vec2<u32>(n - 2u));
    let w = g - vec2<f32>(ij);
    let k = ij.y * n + ij.x;
    let a = RAYS[k];
    let b = RAYS[k + 1u];
    let c = RAYS[k + n];
    let e = RAYS[k + n + 1u];
    let d = mix(mix(a.xyz, b.xyz, w.x), mix(c.xyz, e.xyz, w.x), w.y);
    let seen = inside && min(min(a.w, b.w), min(c.w, e.w)) >= 0.0;
    if GRID_ORIGINS {
        if !seen {
            return Sample(vec3<f32>(0.0), ID_HOLDER);
        }
        return grid_mirror_ray(xs, ys, d, u32(a.w), v);
    }
    let len = length(d);
    // Nothing to trace outside the field of view (the lens is black there).
    if !seen || d.z * P.cam.y < P.cam.z * len {
        return Sample(vec3<f32>(0.0), ID_HOLDER);
    }
    return leave_mirror(vec3<f32>(0.0, 0.0, P.cam.x), d / len, v, false);
}

// The profile's slope dz/dρ at `rho` (mm): the knots' cubic Hermite, as
// `Profile::eval` in src/optics/mod.rs, on the piece found from `start`
// (a grid corner's piece: the sample's, or one across a knot).
fn profile_slope(rho: f32, start: u32) -> f32 {
    let last = u32(P.quad.y) - 2u;
    var i = min(start, last);
    var a = TABLE.entries[i];
    var b = TABLE.entries[i + 1u];
    for (var k = 0u; k < 64u; k++) {
        if i > 0u && rho < a.x {
            i -= 1u;
        } else if i < last && rho >= b.x {
            i += 1u;
        } else {
            break;
        }
        a = TABLE.entries[i];
        b = TABLE.entries[i + 1u];
    }
    let h = b.x - a.x;
    let t = (rho - a.x) / h;
    let t2 = t * t;
    return ((6.0 * t2 - 6.0 * t) * (a.y - b.y) + (3.0 * t2 - 4.0 * t + 1.0) * h * a.z
        + (3.0 * t2 - 2.0 * t) * h * b.z) / h;
}

// The scene ray of sensor point (xs, ys) (mm) that meets the offset or
// tilted profile at `pm` (robot frame, mm): the camera ray reflected about
// the profile's normal there; the twin of `RayGrid::mirror_ray`.
fn grid_mirror_ray(xs: f32, ys: f32, pm: vec3<f32>, piece: u32, v: View) -> Sample {
    let d = select(vec3<f32>(ys, -xs, v.f), vec3<f32>(0.0, 0.0, 1.0), P.cam.y > 0.0);
    // Into the mirror's frame: Rᵀ (pm − shift), Rᵀ d.
    let w = pm - P.shift.xyz;
    let pl = P.rot0.xyz * w.x + P.rot1.xyz * w.y + P.rot2.xyz * w.z;
    let dl = P.rot0.xyz * d.x + P.rot1.xyz * d.y + P.rot2.xyz * d.z;
    // Past the rim (the grid's points go a little beyond it): the holder.
    if dot(pl.xy, pl.xy) > P.cam.z {
        return Sample(vec3<f32>(0.0), ID_HOLDER);
    }
    let rho = length(pl.xy);
    let s = profile_slope(rho, piece) / max(rho, 1e-30);
    let n = select(vec3<f32>(s * pl.x, s * pl.y, -1.0), vec3<f32>(0.0, 0.0, -1.0), rho <= 0.0);
    let nn = dot(n, n);
    let rl = (dl * nn - (2.0 * dot(dl, n)) * n) * (1.0 / (sqrt(dot(dl, dl)) * nn));
    let rn = vec3<f32>(dot(P.rot0.xyz, rl), dot(P.rot1.xyz, rl), dot(P.rot2.xyz, rl));
    return leave_mirror(pm, rn, v, false);
}

// Traces one sensor point (px, continuous).
fn trace_sample(sx: f32, sy: f32, v: View) -> Sample {
    let xs = (sx - P.cx) * P.pitch;   // image right (mm)
    let ys = (P.cy - sy) * P.pitch;   // image up (mm)
    if GRID {
        return trace_grid(xs, ys, v);
    }
    if GENERAL {
        return trace_general(xs, ys, v);
    }
    if RADIAL {
        return trace_radial(xs, ys, v);
    }
    // Camera ray from F_c in the mirror frame: image-up is the heading (+X),
    // image-left is +Y (docs/design.md §3 orientation). Not normalised: the reflected
    // ray has the same length, normalised with the reflection's own scale.
    let d = vec3<f32>(ys, -xs, v.f);
    // Hyperboloid (X²+Y²)/a² − Z²/b² + 1 = 0 along (0, 0, −c) + t d. A ray
    // steeper than the asymptotes (qa < 0) meets the lower sheet, then the
    // upper one: the upper is the larger root (qb > 0, qc < 0).
    let qa = (d.x * d.x + d.y * d.y) * K.ia2 - d.z * d.z * K.ib2;
    let qb = K.qb * d.z;
    let disc = qb * qb - 4.0 * qa * K.qc;
    let t = -0.5 * (qb + sqrt(max(disc, 0.0))) / qa;
    let pm = vec3<f32>(t * d.x, t * d.y, t * d.z - P.c);
    // Reflect about the surface normal (the gradient, not normalised).
    let n = vec3<f32>(pm.x * K.ia2, pm.y * K.ia2, -pm.z * K.ib2);
    // d − 2 (d·n)/(n·n) n, normalised: one division for both scales (the
    // divisions and square roots are the shader's slowest instructions).
    let nn = dot(n, n);
    let rn = (d * nn - (2.0 * dot(d, n)) * n) * (1.0 / (sqrt(dot(d, d)) * nn));
    // Mirror frame to world: rotate by the heading, lift by the mirror height.
    let ch = v.rot.x;
    let sh = v.rot.y;
    let ow = vec3<f32>(v.robot.x + ch * pm.x - sh * pm.y, v.robot.y + sh * pm.x + ch * pm.y, pm.z + P.mirror_h);
    let dw = vec3<f32>(ch * rn.x - sh * rn.y, sh * rn.x + ch * rn.y, rn.z);
    let s = trace_scene(ow, dw, v);
    // Outside the rim's image the holder is black.
    let rs2 = xs * xs + ys * ys;
    let holder = v.f * v.f < K.tg2 * rs2 || disc < 0.0 || qa >= 0.0 || pm.z <= 0.0
        || pm.x * pm.x + pm.y * pm.y > P.rim_r2;
    return Sample(select(s.rgb, vec3<f32>(0.0), holder), select(s.id, ID_HOLDER, holder));
}

// PCG hash for the sensor noise: deterministic per seed, pixel and channel.
fn pcg(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

fn uniform01(h: u32) -> f32 {
    return (f32(h >> 8u) + 0.5) * (1.0 / 16777216.0);
}

fn gauss(seed: u32, pixel: u32, ch: u32) -> f32 {
    let h1 = pcg(seed ^ pcg(pixel * 8u + ch * 2u));
    let h2 = pcg(h1 ^ 0x9e3779b9u);
    let u1 = uniform01(h1);
    let u2 = uniform01(h2);
    return sqrt(-2.0 * log(u1)) * cos(6.2831853 * u2);
}

// 8-bit colour of a pixel from its mean linear colour, sensor noise added.
fn quantize(mean: vec3<f32>, seed: u32, x: u32, y: u32) -> vec3<f32> {
    var col = mean * 255.0;
    if NOISE {
        let pixel = y * P.width + x;
        col += P.noise_sigma * vec3<f32>(gauss(seed, pixel, 0u), gauss(seed, pixel, 1u), gauss(seed, pixel, 2u));
    }
    return clamp(round(col), vec3<f32>(0.0), vec3<f32>(255.0));
}

// One pixel: supersampled colour (8-bit, noise added) and, in w, an object id.
// With `centre_id`, the id is that of the ray through the pixel centre: with
// an odd N_SUB one of the samples, with an even one an extra ray (frames only;
// the moments pass needs no id).
fn pixel(x: u32, y: u32, v: View, seed: u32, centre_id: bool) -> vec4<f32> {
    let inv = 1.0 / f32(N_SUB);
    var acc = vec3<f32>(0.0);
    var id = ID_NONE;
    if N_SUB == 2u {
        // The default, written out: llvmpipe keeps the loops below as masked
        // loops, which cost about as much again as the four traces.
        let fx = f32(x);
        let fy = f32(y);
        let s00 = trace_sample(fx + 0.25, fy + 0.25, v);
        let s10 = trace_sample(fx + 0.75, fy + 0.25, v);
        let s01 = trace_sample(fx + 0.25, fy + 0.75, v);
        let s11 = trace_sample(fx + 0.75, fy + 0.75, v);
        acc = ((s00.rgb + s10.rgb) + s01.rgb) + s11.rgb;
        id = s11.id;
        if centre_id {
            id = trace_sample(fx + 0.5, fy + 0.5, v).id;
        }
        return vec4<f32>(quantize(acc * 0.25, seed, x, y), f32(id));
    }
    for (var j = 0u; j < N_SUB; j++) {
        for (var i = 0u; i < N_SUB; i++) {
            let s = trace_sample(f32(x) + (f32(i) + 0.5) * inv, f32(y) + (f32(j) + 0.5) * inv, v);
            acc += s.rgb;
            if i == N_SUB / 2u && j == N_SUB / 2u {
                id = s.id;
            }
        }
    }
    if centre_id && N_SUB % 2u == 0u {
        id = trace_sample(f32(x) + 0.5, f32(y) + 0.5, v).id;
    }
    return vec4<f32>(quantize(acc * (inv * inv), seed, x, y), f32(id));
}

// The environment's values, loaded once per invocation.
fn view_of(env_i: u32) -> View {
    let robot = envs[env_i].robot;
    let ball = envs[env_i].ball;
    return View(robot.xy, robot.zw, ball.xyz, ball.w);
}

// Columns [x0, x1) of row y that may see the mirror: every sample outside
// them is outside the rim's image (f² < tan²γ_rim · r_s²). Conservative by a
// pixel on each side; the per-sample test decides.
fn row_span(y: u32, f: f32) -> vec2<u32> {
    let inv = 1.0 / f32(N_SUB);
    let ys0 = (P.cy - (f32(y) + 0.5 * inv)) * P.pitch;
    let ys1 = (P.cy - (f32(y) + 1.0 - 0.5 * inv)) * P.pitch;
    let ys = select(min(abs(ys0), abs(ys1)), 0.0, ys0 * ys1 <= 0.0);
    let rr = f / P.tan_g_rim;
    let w2 = rr * rr * 1.0001 - ys * ys;
    let half = sqrt(max(w2, 0.0)) / P.pitch + 1.0;
    let x0 = u32(clamp(floor(P.cx - half), 0.0, f32(P.width)));
    let x1 = u32(clamp(ceil(P.cx + half), 0.0, f32(P.width)));
    return select(vec2<u32>(x0, x1), vec2<u32>(0u), w2 < 0.0 || y >= P.height);
}

// What a row invocation (one row y of environment env_i) works on.
struct RowJob {
    y: u32,
    env_i: u32,
    v: View,
    seed: u32,
    span: vec2<u32>,    // columns [x, y) that may see the mirror
    n_holder: u32,      // pixels of the row outside the span
}

fn row_job(gid: vec3<u32>) -> RowJob {
    derive();
    let v = view_of(gid.y);
    let span = row_span(gid.x, v.f);
    let n_holder = select(0u, P.width - (span.y - span.x), gid.x < P.height);
    return RowJob(gid.x, gid.y, v, envs[gid.y].seed.x, span, n_holder);
}

// Column of the k-th holder pixel of the row: those left of the span, then
// those right of it.
fn holder_x(k: u32, span: vec2<u32>) -> u32 {
    return select(k, k + (span.y - span.x), k >= span.x);
}


// Ball-red / goal-blue rules on 8-bit colour (integers held in f32, so the
// arithmetic is exact), as `Rule::hit` in `src/perception/colour.rs`: the dominant channel's
// level d ≥ min level, and its lead over the larger other channel, d − m,
// ≥ min margin and ≥ ratio · d. rule = (channel, min level, min margin,
// round(min ratio · 256)).
fn is_colour(q: vec3<f32>, rule: vec4<u32>) -> bool {
    let k = rule.x;
    let d = select(select(q.b, q.g, k == 1u), q.r, k == 0u);
    let m = select(select(max(q.r, q.g), max(q.r, q.b), k == 1u), max(q.g, q.b), k == 0u);
    let diff = max(d - m, 0.0);
    return d >= f32(rule.y) && diff >= f32(rule.z) && diff * 256.0 >= f32(rule.w) * d;
}

// Sums of one row so far: red and blue counts and Σ column (fixed point),
// and the smallest squared column offset from the centre of a blue pixel.
struct RowAcc {
    rn: u32,
    rsu: u32,
    bn: u32,
    bsu: u32,
    bdu2: f32,
}

// Adds pixel (x, ·) of colour q to the row's sums.
fn add_pixel(a: ptr<function, RowAcc>, q: vec3<f32>, x: u32) {
    let red = is_colour(q, P.red_rule);
    let blue = !red && is_colour(q, P.blue_rule);
    let fu = u32((f32(x) + 0.5) * FIX);
    let du = f32(x) + 0.5 - P.cx;
    (*a).rn += select(0u, 1u, red);
    (*a).rsu += select(0u, fu, red);
    (*a).bn += select(0u, 1u, blue);
    (*a).bsu += select(0u, fu, blue);
    (*a).bdu2 = select((*a).bdu2, min((*a).bdu2, du * du), blue);
}

// Batched perception, pass 1: classify each pixel of the row as ball-red /
// goal-blue with the segmenter's rules and write the row's sums.
@compute @workgroup_size(64, 1, 1)
fn render_features(@builtin(global_invocation_id) gid: vec3<u32>) {
    let j = row_job(gid);
    var acc = RowAcc(0u, 0u, 0u, 0u, BIG);
    for (var x = j.span.x; x < j.span.y; x++) {
        add_pixel(&acc, pixel(x, j.y, j.v, j.seed, false).rgb, x);
    }
    if NOISE {
        // Noise alone can make a holder pixel pass a colour rule.
        for (var k = 0u; k < j.n_holder; k++) {
            let x = holder_x(k, j.span);
            add_pixel(&acc, quantize(vec3<f32>(0.0), j.seed, x, j.y), x);
        }
    }
    store_row(j, acc);
}

fn store_row(j: RowJob, acc: RowAcc) {
    if j.y < P.height {
        rows[j.env_i * P.height + j.y] = RowSums(acc.rn, acc.rsu, acc.bn, acc.bsu, acc.bdu2, 0u, 0u, 0u);
    }
}

// Writes the frame pixels of one row; with `sums` (a literal at each call,
// so the compiler drops what is off) also adds them to the row's colour-blob
// sums, as `render_features` would, from the very colours written.
fn image_row(j: RowJob, sums: bool) -> RowAcc {
    var acc = RowAcc(0u, 0u, 0u, 0u, BIG);
    let base = (j.env_i * P.height + j.y) * P.width;
    for (var k = 0u; k < j.n_holder; k++) {
        let x = holder_x(k, j.span);
        let q = quantize(vec3<f32>(0.0), j.seed, x, j.y);
        out_px[base + x] = u32(q.r) | (u32(q.g) << 8u) | (u32(q.b) << 16u) | (ID_HOLDER << 24u);
        if sums && NOISE {
            add_pixel(&acc, q, x);
        }
    }
    for (var x = j.span.x; x < j.span.y; x++) {
        let q = pixel(x, j.y, j.v, j.seed, true);
        out_px[base + x] = u32(q.r) | (u32(q.g) << 8u) | (u32(q.b) << 16u) | (u32(q.w) << 24u);
        if sums {
            add_pixel(&acc, q.rgb, x);
        }
    }
    return acc;
}

// Frames: one invocation per row and environment.
@compute @workgroup_size(64, 1, 1)
fn render_image(@builtin(global_invocation_id) gid: vec3<u32>) {
    image_row(row_job(gid), false);
}

// Frames and, in the same invocation, pass 1 of the batched perception on
// them (`reduce_features` follows): frames and features from one dispatch.
@compute @workgroup_size(64, 1, 1)
fn render_image_features(@builtin(global_invocation_id) gid: vec3<u32>) {
    let j = row_job(gid);
    store_row(j, image_row(j, true));
}

// Batched perception, pass 2: one invocation per environment adds its rows.
@compute @workgroup_size(64, 1, 1)
fn reduce_features(@builtin(global_invocation_id) gid: vec3<u32>) {
    derive();
    let env_i = gid.x;
    if env_i >= P.n_envs {
        return;
    }
    var f = Feature(0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0xffffffffu, 0u);
    for (var y = 0u; y < P.height; y++) {
        let r = rows[env_i * P.height + y];
        let fv = u32((f32(y) + 0.5) * FIX);
        let dv = f32(y) + 0.5 - P.cy;
        // 64-bit sums as (lo, hi) pairs: carry when lo wraps.
        f.red_n += r.red_n;
        f.red_su += r.red_su;
        f.red_su_hi += select(0u, 1u, f.red_su < r.red_su);
        let rsv = r.red_n * fv;
        f.red_sv += rsv;
        f.red_sv_hi += select(0u, 1u, f.red_sv < rsv);
        f.blue_n += r.blue_n;
        f.blue_su += r.blue_su;
        f.blue_su_hi += select(0u, 1u, f.blue_su < r.blue_su);
        let bsv = r.blue_n * fv;
        f.blue_sv += bsv;
        f.blue_sv_hi += select(0u, 1u, f.blue_sv < bsv);
        let rmin = u32(sqrt(r.blue_du2 + dv * dv) * FIX);
        f.blue_rmin = select(f.blue_rmin, min(f.blue_rmin, rmin), r.blue_n > 0u);
    }
    feats[env_i] = f;
}
