// omni-keeper renderer: per pixel and supersample, the camera ray from the
// pinhole at the lower mirror focus F_c = (0, 0, -c) through the sensor point
// is intersected with the hyperboloid, reflected about its normal and traced
// into the field (floor and lines, goal, ball, robot body, ball shadow).
//
// The z dimension of a dispatch is the environment index of the batch. Two
// entry points: `render_image` writes one u32 per pixel, RGBA8 with the object
// id (see `ID_*`) of the pixel-centre ray in the alpha byte; `render_features`
// writes no frame, only the colour-blob moments of each environment for the
// batched perception (see `Feature` below).
//
// Units: mm for the scene, mm on the sensor; the mirror frame has X along the
// robot heading, Y to its left, Z up, origin at the hyperboloid centre.
//
// Keep `Params`, `Env` and `Feature` in sync with `src/render.rs`.

struct Params {
    a2: f32,            // mirror a² (mm²)
    b2: f32,            // mirror b² (mm²)
    c: f32,             // focal distance sqrt(a²+b²) (mm)
    mirror_h: f32,      // hyperboloid centre above the floor (mm)
    rim_r2: f32,        // rim radius squared (mm²)
    tan_g_rim: f32,     // tan γ of the camera ray through the rim
    pitch: f32,         // pixel pitch (mm)
    n_sub: u32,         // supersamples per axis
    width: u32,
    height: u32,
    cx: f32,            // principal point (px, continuous)
    cy: f32,
    noise_sigma: f32,   // 8-bit levels
    flags: u32,         // reserved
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
    shadows: u32,
    _pad1: u32,
    _pad2: u32,
    light_dir: vec4<f32>,  // unit, towards the light (world)
    carpet: vec4<f32>,     // albedos, 0..1
    line: vec4<f32>,
    floor: vec4<f32>,
    sky: vec4<f32>,
    goal_in: vec4<f32>,
    goal_out: vec4<f32>,
    ball: vec4<f32>,
    robot: vec4<f32>,
    // Colour rules of the batched perception (see perception.rs).
    // (channel, min level, min margin, min ratio · 256), as perception.rs.
    red_rule: vec4<u32>,
    blue_rule: vec4<u32>,
}

struct Env {
    robot: vec4<f32>,  // x, y (mm), cos heading, sin heading
    ball: vec4<f32>,   // x, y, z (mm) of the ball centre, focal length (mm)
    seed: vec4<u32>,   // noise seed, unused x3
}

// Per environment: for ball-red and goal-blue pixels, the count and the sums of
// the pixel-centre coordinates (u, v), fixed point (FIX units per px) to keep
// the atomics integer; for the goal also the smallest image radius (FIX units).
struct Feature {
    red_n: atomic<u32>,
    red_su: atomic<u32>,
    red_su_hi: atomic<u32>,
    red_sv: atomic<u32>,
    red_sv_hi: atomic<u32>,
    blue_n: atomic<u32>,
    blue_su: atomic<u32>,
    blue_su_hi: atomic<u32>,
    blue_sv: atomic<u32>,
    blue_sv_hi: atomic<u32>,
    blue_rmin: atomic<u32>,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> envs: array<Env>;
@group(0) @binding(2) var<storage, read_write> out_px: array<u32>;
@group(0) @binding(3) var<storage, read_write> feats: array<Feature>;

const ID_NONE: u32 = 0u;
const ID_HOLDER: u32 = 1u;
const ID_FLOOR: u32 = 2u;
const ID_LINE: u32 = 3u;
const ID_GOAL: u32 = 4u;
const ID_BALL: u32 = 5u;
const ID_ROBOT: u32 = 6u;
const ID_GOAL_OUTER: u32 = 7u;

const BIG: f32 = 1e30;

struct Hit {
    t: f32,
    id: u32,
    n: vec3<f32>,
    albedo: vec3<f32>,
}

fn ray_sphere(o: vec3<f32>, d: vec3<f32>, c: vec3<f32>, r: f32) -> f32 {
    let oc = o - c;
    let b = dot(oc, d);
    let cc = dot(oc, oc) - r * r;
    let disc = b * b - cc;
    if disc < 0.0 {
        return BIG;
    }
    let s = sqrt(disc);
    let t0 = -b - s;
    if t0 > 0.0 {
        return t0;
    }
    let t1 = -b + s;
    if t1 > 0.0 {
        return t1;
    }
    return BIG;
}

// Upright closed cylinder on the floor: returns t and writes the normal.
fn ray_cylinder(o: vec3<f32>, d: vec3<f32>, axis: vec2<f32>, r: f32, h: f32, n: ptr<function, vec3<f32>>) -> f32 {
    var best = BIG;
    let ox = o.x - axis.x;
    let oy = o.y - axis.y;
    let a = d.x * d.x + d.y * d.y;
    if a > 1e-12 {
        let b = ox * d.x + oy * d.y;
        let cc = ox * ox + oy * oy - r * r;
        let disc = b * b - a * cc;
        if disc >= 0.0 {
            let t = (-b - sqrt(disc)) / a;
            let z = o.z + t * d.z;
            if t > 0.0 && z >= 0.0 && z <= h {
                best = t;
                *n = vec3<f32>((ox + t * d.x) / r, (oy + t * d.y) / r, 0.0);
            }
        }
    }
    if abs(d.z) > 1e-12 {
        let t = (h - o.z) / d.z;
        let x = ox + t * d.x;
        let y = oy + t * d.y;
        if t > 0.0 && t < best && x * x + y * y <= r * r {
            best = t;
            *n = vec3<f32>(0.0, 0.0, 1.0);
        }
    }
    return best;
}

fn floor_albedo(x: f32, y: f32, id: ptr<function, u32>) -> vec3<f32> {
    let hw = P.field_hw;
    let lw = P.line_w;
    let in_field = abs(x) <= hw && y >= 0.0 && y <= P.field_len;
    if in_field {
        let ax = abs(x);
        var on_line = ax >= hw - lw || y <= lw || y >= P.field_len - lw;
        // Goal area box: two side lines and the front line.
        if y <= P.ga_depth && ax <= P.ga_hw && ax >= P.ga_hw - lw {
            on_line = true;
        }
        if ax <= P.ga_hw && y <= P.ga_depth && y >= P.ga_depth - lw {
            on_line = true;
        }
        if on_line {
            *id = ID_LINE;
            return P.line.xyz;
        }
        *id = ID_FLOOR;
        return P.carpet.xyz;
    }
    *id = ID_FLOOR;
    // The carpet continues under the goal.
    if abs(x) <= P.goal_hw && y < 0.0 && y >= -P.goal_d {
        return P.carpet.xyz;
    }
    return P.floor.xyz;
}

fn trace_scene(o: vec3<f32>, d: vec3<f32>, e: Env) -> Hit {
    var h: Hit;
    h.t = BIG;
    h.id = ID_NONE;
    h.n = vec3<f32>(0.0, 0.0, 1.0);
    h.albedo = P.sky.xyz;

    // Floor.
    if d.z < 0.0 {
        let t = -o.z / d.z;
        h.t = t;
        let p = o + t * d;
        var fid = ID_FLOOR;
        h.albedo = floor_albedo(p.x, p.y, &fid);
        h.id = fid;
        h.n = vec3<f32>(0.0, 0.0, 1.0);
    }
    // Ball.
    let tb = ray_sphere(o, d, e.ball.xyz, P.ball_r);
    if tb < h.t {
        h.t = tb;
        h.id = ID_BALL;
        h.n = normalize(o + tb * d - e.ball.xyz);
        h.albedo = P.ball.xyz;
    }
    // Robot body.
    var nr = vec3<f32>(0.0);
    let tr = ray_cylinder(o, d, e.robot.xy, P.robot_r, P.robot_h, &nr);
    if tr < h.t {
        h.t = tr;
        h.id = ID_ROBOT;
        h.n = nr;
        h.albedo = P.robot.xyz;
    }
    // Goal: back wall, two side walls, roof; the inside faces are painted.
    // Most rays miss its bounding box: test that first.
    let gw = P.goal_hw;
    let gd = P.goal_d;
    let gh = P.goal_h;
    let inv_d = 1.0 / d;
    let ta = (vec3<f32>(-gw, -gd, 0.0) - o) * inv_d;
    let tb2 = (vec3<f32>(gw, 0.0, gh) - o) * inv_d;
    let tmin = min(ta, tb2);
    let tmax = max(ta, tb2);
    let t_enter = max(max(tmin.x, tmin.y), tmin.z);
    let t_exit = min(min(tmax.x, tmax.y), tmax.z);
    if t_exit >= max(t_enter, 0.0) && t_enter < h.t {
        // Back wall y = −depth.
        let tback = (-gd - o.y) * inv_d.y;
        let pb = o + tback * d;
        if tback > 0.0 && tback < h.t && abs(pb.x) <= gw && pb.z >= 0.0 && pb.z <= gh {
            h.t = tback;
            let inside = o.y > -gd;
            h.id = select(ID_GOAL_OUTER, ID_GOAL, inside);
            h.n = vec3<f32>(0.0, select(-1.0, 1.0, inside), 0.0);
            h.albedo = select(P.goal_out.xyz, P.goal_in.xyz, inside);
        }
        // Side walls x = ±half width; the inside face looks towards x = 0.
        let xw = select(-gw, gw, d.x > 0.0);
        let xs = select(gw, -gw, d.x > 0.0);
        for (var k = 0; k < 2; k++) {
            let wx = select(xs, xw, k == 0);
            let tside = (wx - o.x) * inv_d.x;
            let ps = o + tside * d;
            if tside > 0.0 && tside < h.t && ps.y >= -gd && ps.y <= 0.0 && ps.z >= 0.0 && ps.z <= gh {
                h.t = tside;
                let inside = abs(o.x) < gw;
                h.id = select(ID_GOAL_OUTER, ID_GOAL, inside);
                h.n = vec3<f32>(select(sign(wx), -sign(wx), inside), 0.0, 0.0);
                h.albedo = select(P.goal_out.xyz, P.goal_in.xyz, inside);
            }
        }
        // Roof z = height.
        let troof = (gh - o.z) * inv_d.z;
        let pr = o + troof * d;
        if troof > 0.0 && troof < h.t && abs(pr.x) <= gw && pr.y >= -gd && pr.y <= 0.0 {
            h.t = troof;
            let inside = o.z < gh;
            h.id = select(ID_GOAL_OUTER, ID_GOAL, inside);
            h.n = vec3<f32>(0.0, 0.0, select(1.0, -1.0, inside));
            h.albedo = select(P.goal_out.xyz, P.goal_in.xyz, inside);
        }
    }
    return h;
}

fn shade(o: vec3<f32>, d: vec3<f32>, h: Hit, e: Env) -> vec3<f32> {
    if h.id == ID_NONE {
        return h.albedo;
    }
    let l = P.light_dir.xyz;
    var lambert = max(dot(h.n, l), 0.0);
    if lambert > 0.0 && P.shadows != 0u {
        let p = o + h.t * d + h.n * 0.5;
        var dummy = vec3<f32>(0.0);
        let occluded = ray_sphere(p, l, e.ball.xyz, P.ball_r) < BIG
            || (h.id != ID_ROBOT && ray_cylinder(p, l, e.robot.xy, P.robot_r, P.robot_h, &dummy) < BIG);
        if occluded {
            lambert = 0.0;
        }
    }
    return h.albedo * (P.ambient + P.diffuse * lambert);
}

// Traces one sensor point (px, continuous). Returns the colour and id.
fn trace_sample(sx: f32, sy: f32, e: Env, id: ptr<function, u32>) -> vec3<f32> {
    let f = e.ball.w;
    let xs = (sx - P.cx) * P.pitch;   // image right (mm)
    let ys = (P.cy - sy) * P.pitch;   // image up (mm)
    let rs2 = xs * xs + ys * ys;
    // Pixels outside the rim's image need no tracing: the holder is black.
    if f * f < P.tan_g_rim * P.tan_g_rim * rs2 {
        *id = ID_HOLDER;
        return vec3<f32>(0.0);
    }
    // Camera ray from F_c in the mirror frame: image-up is the heading (+X),
    // image-left is +Y (SPEC §3 orientation).
    let d = normalize(vec3<f32>(ys, -xs, f));
    let oz = -P.c;
    // Hyperboloid (X²+Y²)/a² − Z²/b² + 1 = 0 along o + t d, o = (0, 0, −c).
    let qa = (d.x * d.x + d.y * d.y) / P.a2 - d.z * d.z / P.b2;
    let qb = -2.0 * oz * d.z / P.b2;
    let qc = 1.0 - oz * oz / P.b2;
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 {
        *id = ID_HOLDER;
        return vec3<f32>(0.0);
    }
    // Of the two roots (lower and upper sheet) take the one with Z > 0.
    let sq = sqrt(disc);
    // Numerically stable pair of roots.
    let qq = -0.5 * (qb + sign(qb) * sq);
    let t1 = qq / qa;
    let t2 = qc / qq;
    var t = BIG;
    if t1 > 0.0 && oz + t1 * d.z > 0.0 {
        t = t1;
    }
    if t2 > 0.0 && oz + t2 * d.z > 0.0 && t2 < t {
        t = t2;
    }
    if t >= BIG {
        *id = ID_HOLDER;
        return vec3<f32>(0.0);
    }
    let pm = vec3<f32>(t * d.x, t * d.y, oz + t * d.z);
    if pm.x * pm.x + pm.y * pm.y > P.rim_r2 {
        *id = ID_HOLDER;
        return vec3<f32>(0.0);
    }
    let n = normalize(vec3<f32>(pm.x / P.a2, pm.y / P.a2, -pm.z / P.b2));
    let rd = d - 2.0 * dot(d, n) * n;
    // Mirror frame to world: rotate by the heading, lift by the mirror height.
    let ch = e.robot.z;
    let sh = e.robot.w;
    let ow = vec3<f32>(e.robot.x + ch * pm.x - sh * pm.y, e.robot.y + sh * pm.x + ch * pm.y, pm.z + P.mirror_h);
    let dw = vec3<f32>(ch * rd.x - sh * rd.y, sh * rd.x + ch * rd.y, rd.z);
    let h = trace_scene(ow, dw, e);
    *id = h.id;
    return shade(ow, dw, h, e);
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

// Ball-red / goal-blue rules on 8-bit colour, exactly as `Rule::hit` in
// perception.rs: the dominant channel's level d ≥ min level, and its lead over
// the larger other channel, d − m, ≥ min margin and ≥ ratio · d.
fn is_colour(c: vec3<u32>, rule: vec4<u32>) -> bool {
    let k = rule.x;
    let d = select(select(c.b, c.g, k == 1u), c.r, k == 0u);
    let m = select(select(max(c.r, c.g), max(c.r, c.b), k == 1u), max(c.g, c.b), k == 0u);
    let diff = select(0u, d - m, d > m);
    return d >= rule.y && diff >= rule.z && diff * 256u >= rule.w * d;
}

// One pixel: supersampled colour (8-bit, noise added) and the id of the
// sample nearest its centre.
fn pixel_colour(x: u32, y: u32, e: Env, env_seed: u32, id_out: ptr<function, u32>) -> vec3<u32> {
    let n = P.n_sub;
    let inv = 1.0 / f32(n);
    var acc = vec3<f32>(0.0);
    for (var j = 0u; j < n; j++) {
        for (var i = 0u; i < n; i++) {
            var id = ID_NONE;
            let sx = f32(x) + (f32(i) + 0.5) * inv;
            let sy = f32(y) + (f32(j) + 0.5) * inv;
            acc += trace_sample(sx, sy, e, &id);
            if i == n / 2u && j == n / 2u {
                *id_out = id;
            }
        }
    }
    var col = acc * (inv * inv) * 255.0;
    if P.noise_sigma > 0.0 {
        let pixel = y * P.width + x;
        col += P.noise_sigma * vec3<f32>(gauss(env_seed, pixel, 0u), gauss(env_seed, pixel, 1u), gauss(env_seed, pixel, 2u));
    }
    return vec3<u32>(clamp(round(col), vec3<f32>(0.0), vec3<f32>(255.0)));
}

// Frames: one invocation per pixel, RGBA8 + id written to `out_px`.
@compute @workgroup_size(8, 8, 1)
fn render_image(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= P.width || gid.y >= P.height {
        return;
    }
    let env_i = gid.z;
    let e = envs[env_i];
    var id = ID_NONE;
    let q = pixel_colour(gid.x, gid.y, e, e.seed.x, &id);
    out_px[(env_i * P.height + gid.y) * P.width + gid.x] = q.r | (q.g << 8u) | (q.b << 16u) | (id << 24u);
}

const FIX: f32 = 16.0;
// Pixels per invocation of the batched perception: sums are kept in
// registers over the strip and only strips with ball or goal pixels touch
// the global atomics (no workgroup barriers: they are costly on CPU drivers).
const STRIP: u32 = 8u;

fn add_wide(env_i: u32, which: u32, v: u32) {
    // 64-bit sums as (lo, hi) pairs: carry when lo wraps.
    if which == 0u {
        if atomicAdd(&feats[env_i].red_su, v) > 0xffffffffu - v { atomicAdd(&feats[env_i].red_su_hi, 1u); }
    } else if which == 1u {
        if atomicAdd(&feats[env_i].red_sv, v) > 0xffffffffu - v { atomicAdd(&feats[env_i].red_sv_hi, 1u); }
    } else if which == 2u {
        if atomicAdd(&feats[env_i].blue_su, v) > 0xffffffffu - v { atomicAdd(&feats[env_i].blue_su_hi, 1u); }
    } else {
        if atomicAdd(&feats[env_i].blue_sv, v) > 0xffffffffu - v { atomicAdd(&feats[env_i].blue_sv_hi, 1u); }
    }
}

// Batched perception: classify each pixel as ball-red / goal-blue with the
// segmenter's rules and accumulate the moments; frames are not written.
@compute @workgroup_size(8, 8, 1)
fn render_features(@builtin(global_invocation_id) gid: vec3<u32>) {
    let y = gid.y;
    let x0 = gid.x * STRIP;
    if x0 >= P.width || y >= P.height {
        return;
    }
    let env_i = gid.z;
    let e = envs[env_i];
    var rn = 0u;
    var rsu = 0u;
    var rsv = 0u;
    var bn = 0u;
    var bsu = 0u;
    var bsv = 0u;
    var brmin = 0xffffffffu;
    let x1 = min(x0 + STRIP, P.width);
    for (var x = x0; x < x1; x++) {
        var id = ID_NONE;
        let qc = pixel_colour(x, y, e, e.seed.x, &id);
        let fu = u32((f32(x) + 0.5) * FIX);
        let fv = u32((f32(y) + 0.5) * FIX);
        if is_colour(qc, P.red_rule) {
            rn += 1u;
            rsu += fu;
            rsv += fv;
        } else if is_colour(qc, P.blue_rule) {
            let du = f32(x) + 0.5 - P.cx;
            let dv = f32(y) + 0.5 - P.cy;
            bn += 1u;
            bsu += fu;
            bsv += fv;
            brmin = min(brmin, u32(sqrt(du * du + dv * dv) * FIX));
        }
    }
    if rn > 0u {
        atomicAdd(&feats[env_i].red_n, rn);
        add_wide(env_i, 0u, rsu);
        add_wide(env_i, 1u, rsv);
    }
    if bn > 0u {
        atomicAdd(&feats[env_i].blue_n, bn);
        add_wide(env_i, 2u, bsu);
        add_wide(env_i, 3u, bsv);
        atomicMin(&feats[env_i].blue_rmin, brmin);
    }
}
