// Emission-only raymarcher for one nebula volume (SPEC §3, §4; thesis 4.2, 5.2.1, 5.2.2).
//
// The box of the volume is rasterized (front faces from outside, back faces from inside);
// the faces only decide which pixels are covered. Every fragment then builds its own ray
// from the camera through the pixel centre and intersects it with the box analytically,
// so the front and the back pass compute the same integral by construction.
//
// All positions are in *box space*: the volume box centred at the origin, axis-aligned,
// scaled so that a distance of 1 is the path-length unit of SPEC §3 (the longest box edge
// has length 1). The CPU turns f64 universe positions into this camera-relative f32 frame.
//
// Keep in sync with `NebulaUniforms` and `OccupiedUniforms` in src/raymarch/gpu_data.rs and
// with the CPU port in src/raymarch/cpu.rs, which follows this file function by function.
//
// The loops are written for a SIMD rasterizer as well as a GPU: llvmpipe runs both sides
// of every branch under a lane mask, so the per-iteration work stays out of branches and
// branches only pick values (docs/numerics.md, "No work inside branches").
//
// Runtime checks: src/gpu/volume_renderer.rs creates this module without the checks wgpu
// would add (`ShaderRuntimeChecks::unchecked()`: no clamp per textureLoad or array index,
// no extra counter per loop, no guard per integer division). That is sound because the
// shader keeps each in range itself:
// - `integrate` returns at once unless the ray's lattice origin `g0` and direction `dg`
//   are finite (a NaN or infinite uniform draws nothing). Every lattice position after
//   that is g0 + s·dg with s between 0 and the ray's exit from the box, so it is finite;
// - `field` clamps a finite g to [0, dims − 1] before `floor`, so both corners i0 and
//   i1 = min(i0 + 1, dims − 1) lie in the texture; `brick_exit` clamps the same way, so
//   floor(g / brick) lies in [0, last brick] = [0, ceil(dims / brick) − 1], the
//   occupancy texture's size; `integrate_exact` clamps its corners in integers;
//   every load reads mip level 0, which always exists;
// - the one array index, `CUBE[index]`, is clamped to the array;
// - every loop counts its iterations (`samples`, `cells`) and stops at
//   `nebula.max_samples`; each iteration, `continue` included, adds one;
// - there is no integer division or modulo.
// The CPU port (src/raymarch/cpu.rs) asserts the bounds on every load it mirrors
// (`every_load_stays_inside_the_volume_and_the_brick_grid` drives it through the edge
// cases).

struct Nebula {
    clip_from_box: mat4x4<f32>,
    // Rotation only: view-space directions to box-space directions.
    box_from_view: mat4x4<f32>,
    // The camera in box space.
    camera_box: vec3<f32>,
    // Voxels per path unit (= the largest dimension).
    voxels_per_unit: f32,
    // Half extent of the box (path units).
    half_extent: vec3<f32>,
    // Step Δ (path units).
    step: f32,
    // Width and height in pixels.
    viewport_px: vec2<f32>,
    tan_half_fov: f32,
    // Width / height.
    aspect: f32,
    // Volume dimensions W, H, D.
    dims: vec3<u32>,
    // Per-ray cap on loop iterations (steps or cells).
    max_samples: u32,
    intensity: f32,
    // One of the METHOD_* constants.
    method: u32,
    // FLAG_* bits.
    flags: u32,
    // Edge of an occupancy brick, in voxels.
    brick: u32,
}

@group(0) @binding(0) var<uniform> nebula: Nebula;
@group(0) @binding(1) var volume: texture_3d<f32>;
// Max of every channel over an 8³ brick plus a one-voxel apron; 0 means the trilinear
// field is exactly zero everywhere a sample in that brick can reach.
@group(0) @binding(2) var occupancy: texture_3d<u32>;

// Lattice-space box around every occupied brick (one per volume, written at upload; see
// `OccupiedUniforms` in src/raymarch/gpu_data.rs). The field is zero outside it, so with
// skipping on a ray marches only through it. ±BIG on a side whose bricks reach the edge;
// lo > hi when the volume holds no emission.
struct Occupied {
    lo: vec3<f32>,
    hi: vec3<f32>,
}

@group(0) @binding(3) var<uniform> occupied_box: Occupied;

const METHOD_RIEMANN: u32 = 0u;
const METHOD_RIEMANN_LAST: u32 = 1u;
const METHOD_MIDPOINT: u32 = 2u;
const METHOD_EXACT: u32 = 3u;

const FLAG_SKIP_EMPTY: u32 = 1u;
const FLAG_EARLY_EXIT: u32 = 2u;

const BIG: f32 = 3.0e38;
// The rasterized box is this much larger than the volume's box, so that a pixel whose
// centre ray touches the closed box is always covered whatever the rasterizer's
// tie-breaking rule; the fragment's own ray-box intersection decides what it integrates.
const RASTER_INFLATE: f32 = 1.01;
// A direction component below this is treated as parallel to the slab: over the longest
// possible path (√3) the ray then moves less than 2e-12 along that axis.
const PARALLEL_EPS: f32 = 1.0e-12;

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
}

// The 12 triangles of the box, counter-clockwise seen from outside. A corner index holds
// the box's x, y, z sign in bits 0, 1, 2.
const BOX_VERTICES: u32 = 36u;
const CUBE: array<u32, BOX_VERTICES> = array<u32, BOX_VERTICES>(
    1u, 3u, 7u, 1u, 7u, 5u, // +x
    0u, 4u, 6u, 0u, 6u, 2u, // -x
    2u, 6u, 7u, 2u, 7u, 3u, // +y
    0u, 1u, 5u, 0u, 5u, 4u, // -y
    4u, 5u, 7u, 4u, 7u, 6u, // +z
    0u, 2u, 3u, 0u, 3u, 1u, // -z
);

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOutput {
    let corner = CUBE[min(index, BOX_VERTICES - 1u)];
    let sign = vec3<f32>(
        select(-1.0, 1.0, (corner & 1u) != 0u),
        select(-1.0, 1.0, (corner & 2u) != 0u),
        select(-1.0, 1.0, (corner & 4u) != 0u),
    );
    var out: VertexOutput;
    out.position = nebula.clip_from_box * vec4<f32>(sign * nebula.half_extent * RASTER_INFLATE, 1.0);
    return out;
}

// The ray through a pixel centre (SPEC §6), in view space (looking down -z).
fn view_dir(pixel: vec2<f32>) -> vec3<f32> {
    let x = (2.0 * pixel.x / nebula.viewport_px.x - 1.0) * nebula.tan_half_fov * nebula.aspect;
    let y = (1.0 - 2.0 * pixel.y / nebula.viewport_px.y) * nebula.tan_half_fov;
    return normalize(vec3<f32>(x, y, -1.0));
}

// One slab of the box: the ray's (t_near, t_far) inside it, or an empty interval.
fn slab(o: f32, d: f32, h: f32) -> vec2<f32> {
    if abs(d) < PARALLEL_EPS {
        // Parallel: inside the closed slab for every t, or never.
        if o < -h || o > h {
            return vec2<f32>(BIG, -BIG);
        }
        return vec2<f32>(-BIG, BIG);
    }
    let t1 = (-h - o) / d;
    let t2 = (h - o) / d;
    return vec2<f32>(min(t1, t2), max(t1, t2));
}

// The part of the ray in front of the camera and inside the box: (s0, s1), empty if s1 <= s0.
fn intersect_box(o: vec3<f32>, d: vec3<f32>, h: vec3<f32>) -> vec2<f32> {
    let x = slab(o.x, d.x, h.x);
    let y = slab(o.y, d.y, h.y);
    let z = slab(o.z, d.z, h.z);
    let t_near = max(max(x.x, y.x), max(z.x, 0.0));
    let t_far = min(min(x.y, y.y), z.y);
    return vec2<f32>(t_near, t_far);
}

// One axis of the closed range [lo, hi] along o + t·d: (t_near, t_far), empty if far < near.
fn range_slab(o: f32, d: f32, lo: f32, hi: f32) -> vec2<f32> {
    if abs(d) < PARALLEL_EPS {
        if o < lo || o > hi {
            return vec2<f32>(BIG, -BIG);
        }
        return vec2<f32>(-BIG, BIG);
    }
    let t1 = (lo - o) / d;
    let t2 = (hi - o) / d;
    return vec2<f32>(min(t1, t2), max(t1, t2));
}

// The part of the lattice-space ray g0 + s·dg inside the box [lo, hi] (no s >= 0 clamp:
// the caller intersects with the ray's span in the volume box).
fn intersect_range(g0: vec3<f32>, dg: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> vec2<f32> {
    let x = range_slab(g0.x, dg.x, lo.x, hi.x);
    let y = range_slab(g0.y, dg.y, lo.y, hi.y);
    let z = range_slab(g0.z, dg.z, lo.z, hi.z);
    return vec2<f32>(max(max(x.x, y.x), z.x), min(min(x.y, y.y), z.y));
}

fn voxel(i: vec3<i32>) -> vec3<f32> {
    return textureLoad(volume, i, 0).rgb;
}

// The trilinear field with clamp-to-edge at lattice position g (voxel centres at integers),
// interpolated in f32: hardware filtering weights can have as few as 8 fractional bits.
fn field(g: vec3<f32>) -> vec3<f32> {
    let hi = vec3<f32>(nebula.dims - vec3<u32>(1u));
    let gc = clamp(g, vec3<f32>(0.0), hi);
    let base = floor(gc);
    let f = gc - base;
    let i0 = vec3<i32>(base);
    let i1 = min(i0 + vec3<i32>(1), vec3<i32>(nebula.dims) - vec3<i32>(1));
    let c00 = mix(voxel(vec3<i32>(i0.x, i0.y, i0.z)), voxel(vec3<i32>(i1.x, i0.y, i0.z)), f.x);
    let c10 = mix(voxel(vec3<i32>(i0.x, i1.y, i0.z)), voxel(vec3<i32>(i1.x, i1.y, i0.z)), f.x);
    let c01 = mix(voxel(vec3<i32>(i0.x, i0.y, i1.z)), voxel(vec3<i32>(i1.x, i0.y, i1.z)), f.x);
    let c11 = mix(voxel(vec3<i32>(i0.x, i1.y, i1.z)), voxel(vec3<i32>(i1.x, i1.y, i1.z)), f.x);
    return mix(mix(c00, c10, f.y), mix(c01, c11, f.y), f.z);
}

// g's occupancy brick: x = how far along the ray from lattice position g the ray stays
// inside it, y = 1 when it holds emission, 0 when the field is zero throughout. The
// outermost bricks extend to infinity because the clamped field is constant beyond the
// outer voxel centres. `inv_dg` is 1 / dg per axis, 0 on an axis the ray runs parallel to
// (it never leaves the brick that way). No branches: on a SIMD rasterizer both sides run.
fn brick_exit(g: vec3<f32>, inv_dg: vec3<f32>) -> vec2<f32> {
    let brick_size = f32(nebula.brick);
    // A power of two: multiplying by its reciprocal is exact.
    let per_brick = 1.0 / brick_size;
    let hi = vec3<f32>(nebula.dims - vec3<u32>(1u));
    let brick = floor(clamp(g, vec3<f32>(0.0), hi) * per_brick);
    let occupied = textureLoad(occupancy, vec3<i32>(brick), 0).r != 0u;
    let last = floor(hi * per_brick);
    let ahead = inv_dg > vec3<f32>(0.0);
    // The face ahead on each axis, at infinity beyond an outermost brick or along an axis
    // the ray runs parallel to.
    let open = select(brick <= vec3<f32>(0.0), brick >= last, ahead) | (inv_dg == vec3<f32>(0.0));
    let face = (brick + select(vec3<f32>(0.0), vec3<f32>(1.0), ahead)) * brick_size;
    let t = select((face - g) * inv_dg, vec3<f32>(BIG), open);
    let exit = min(min(t.x, t.y), t.z);
    return vec2<f32>(max(exit, 0.0), select(0.0, 1.0, occupied));
}

fn saturated(sum: vec3<f32>) -> bool {
    return all(sum * nebula.intensity >= vec3<f32>(1.0));
}

// Fixed-step quadrature over [s0, s1] on the lattice s0 + kΔ (SPEC §3, thesis Listing 5.3).
// riemann: sample at the left end of each step, weight Δ (the last, partial step is
// over-weighted). riemann-last: the same samples, the last weighted by its true length.
// midpoint: sample at the middle of each step (the last at the middle of its partial step).
// Only the samples in [m0, m1] ⊆ [s0, s1] are taken: outside it the field is zero. The
// lattice and the weights still follow [s0, s1], so the sum is the full span's.
fn integrate_steps(g0: vec3<f32>, dg: vec3<f32>, inv_dg: vec3<f32>, s0: f32, s1: f32, m0: f32, m1: f32, method: u32) -> vec3<f32> {
    let step = nebula.step;
    let length = s1 - s0;
    let cap = nebula.max_samples;
    let flags = nebula.flags;
    let offset = select(0.0, 0.5 * step, method == METHOD_MIDPOINT);
    // The last sample that can be non-zero, relative to s0.
    let last = m1 - s0;
    var sum = vec3<f32>(0.0);
    // Start one lattice point early: a sample before m0 reads zero, one missed would not.
    var k = u32(clamp(floor((m0 - s0 - offset) / step) - 1.0, 0.0, 4.0e9));
    var samples = 0u;
    // Samples before this (relative) position lie in a brick already known to hold
    // emission, so they need no occupancy lookup.
    var occupied_until = -1.0;
    loop {
        let a = f32(k) * step;
        if a >= length || samples >= cap {
            break;
        }
        let b = min(a + step, length);
        var s = a;
        var weight = step;
        if method == METHOD_RIEMANN_LAST {
            weight = b - a;
        } else if method == METHOD_MIDPOINT {
            s = 0.5 * (a + b);
            weight = b - a;
        }
        if s > last {
            break;
        }
        let g = g0 + (s0 + s) * dg;
        if (flags & FLAG_SKIP_EMPTY) != 0u && s >= occupied_until {
            let brick = brick_exit(g, inv_dg);
            if brick.y == 0.0 {
                // Every lattice sample up to the brick exit reads zero: jump past the last
                // one at or before it, so the lattice itself is unchanged.
                let k_exit = u32(clamp(floor((s + brick.x - offset) / step), 0.0, 4.0e9));
                k = max(k + 1u, k_exit + 1u);
                samples += 1u;
                continue;
            }
            occupied_until = s + brick.x;
        }
        sum += field(g) * weight;
        samples += 1u;
        k += 1u;
        if (flags & FLAG_EARLY_EXIT) != 0u && saturated(sum) {
            break;
        }
    }
    return sum;
}

// The trilinear field inside one lattice cell from its 8 corner values, at the cell-local
// position w ∈ [0, 1]³ measured from the ray's entry side (corner cABC: A, B, C = 1 on the
// far side along x, y, z).
fn trilinear(
    c000: vec3<f32>, c100: vec3<f32>, c010: vec3<f32>, c110: vec3<f32>,
    c001: vec3<f32>, c101: vec3<f32>, c011: vec3<f32>, c111: vec3<f32>,
    w: vec3<f32>,
) -> vec3<f32> {
    let x00 = mix(c000, c100, w.x);
    let x10 = mix(c010, c110, w.x);
    let x01 = mix(c001, c101, w.x);
    let x11 = mix(c011, c111, w.x);
    return mix(mix(x00, x10, w.y), mix(x01, x11, w.y), w.z);
}

// The exact integral of the trilinear field (SPEC §3) over [s0, s1]: walk the lattice
// cells the ray crosses (Amanatides–Woo). Inside a cell the field along the ray is a cubic
// in s, which two-point Gauss–Legendre integrates exactly, from the cell's 8 corner values
// (loaded once per cell, where Simpson's rule on `field` took 16 loads for 2 evaluations).
// Corners are indexed from the ray's entry side (cABC: A, B, C = 1 on the far side along
// x, y, z).
//
// Every iteration does the same work and has no branch around work: on a SIMD rasterizer
// (llvmpipe) both sides of a branch run, so work in a branch costs every ray. Keeping the
// shared face of consecutive cells (4 loads a step, not 8) was measured there and lost:
// choosing the face and shifting the corners cost more arithmetic than 4 Rgba8Unorm
// loads.
fn integrate_exact(g0: vec3<f32>, dg: vec3<f32>, inv_dg: vec3<f32>, s0: f32, s1: f32) -> vec3<f32> {
    let cap = nebula.max_samples;
    let flags = nebula.flags;
    let skip_empty = (flags & FLAG_SKIP_EMPTY) != 0u;
    let hi = vec3<i32>(nebula.dims) - vec3<i32>(1);
    let step = sign(dg);
    let negative = step < vec3<f32>(0.0);
    let parallel = inv_dg == vec3<f32>(0.0);
    // Lattice offset of the near and far corner on each axis.
    let near = select(vec3<i32>(0), vec3<i32>(1), negative);
    let far = vec3<i32>(1) - near;
    let ahead = max(step, vec3<f32>(0.0));
    // Gauss–Legendre nodes at mid ± half/√3.
    let node = 0.5773502691896258;
    var cell = floor(g0 + s0 * dg);
    // s at which the ray reaches the next integer plane on each axis.
    var t_max = select((cell + ahead - g0) * inv_dg, vec3<f32>(BIG), parallel);
    var s = s0;
    var sum = vec3<f32>(0.0);
    var cells = 0u;
    loop {
        if s >= s1 || cells >= cap {
            break;
        }
        // The cap counts cells walked, so it cuts GPU and CPU rays at the same plane.
        cells += 1u;
        let s_next = min(min(t_max.x, t_max.y), t_max.z);
        // The axis whose plane comes first (x before y before z on a tie).
        let axis = select(select(2u, 1u, t_max.y == s_next), 0u, t_max.x == s_next);
        let s_end = min(s_next, s1);
        let mid = 0.5 * (s + s_end);
        let proper = s_end > s;
        // A cell lies inside one brick (brick faces are lattice planes). When that brick
        // is empty and goes on past this cell, the walk restarts at its exit.
        var restart = false;
        var s_exit = 0.0;
        if skip_empty {
            let brick = brick_exit(g0 + mid * dg, inv_dg);
            s_exit = mid + brick.x;
            restart = proper && brick.y == 0.0 && s_exit > s_end;
        }
        let ci = vec3<i32>(cell);
        let n = clamp(ci + near, vec3<i32>(0), hi);
        let f = clamp(ci + far, vec3<i32>(0), hi);
        let c000 = voxel(vec3<i32>(n.x, n.y, n.z));
        let c100 = voxel(vec3<i32>(f.x, n.y, n.z));
        let c010 = voxel(vec3<i32>(n.x, f.y, n.z));
        let c110 = voxel(vec3<i32>(f.x, f.y, n.z));
        let c001 = voxel(vec3<i32>(n.x, n.y, f.z));
        let c101 = voxel(vec3<i32>(f.x, n.y, f.z));
        let c011 = voxel(vec3<i32>(n.x, f.y, f.z));
        let c111 = voxel(vec3<i32>(f.x, f.y, f.z));
        let half = 0.5 * (s_end - s);
        // Cell-local positions of the two nodes, from the entry side.
        let la = g0 + (mid - node * half) * dg - cell;
        let lb = g0 + (mid + node * half) * dg - cell;
        let wa = select(la, vec3<f32>(1.0) - la, negative);
        let wb = select(lb, vec3<f32>(1.0) - lb, negative);
        let fa = trilinear(c000, c100, c010, c110, c001, c101, c011, c111, wa);
        let fb = trilinear(c000, c100, c010, c110, c001, c101, c011, c111, wb);
        let take = proper && !restart;
        sum += select(vec3<f32>(0.0), half * (fa + fb), take);
        s = select(s, s_end, take);
        // Step into the next cell on `axis`, or restart at the empty brick's exit;
        // recomputing t_max from the integer cell index keeps the walk free of drift.
        let on_axis = vec3<bool>(axis == 0u, axis == 1u, axis == 2u) & vec3<bool>(!restart);
        cell += select(vec3<f32>(0.0), step, on_axis);
        if restart {
            s = min(s_exit, s1);
            cell = floor(g0 + s * dg);
        }
        t_max = select(t_max, (cell + ahead - g0) * inv_dg, (on_axis | vec3<bool>(restart)) & !parallel);
        if (flags & FLAG_EARLY_EXIT) != 0u && saturated(sum) {
            break;
        }
    }
    return sum;
}

// C = intensity · ∫ c(u(s)) ds for the ray from `origin` along unit `dir` (box space).
fn integrate(origin: vec3<f32>, dir: vec3<f32>) -> vec3<f32> {
    let span = intersect_box(origin, dir, nebula.half_extent);
    if span.y <= span.x {
        return vec3<f32>(0.0);
    }
    // Lattice coordinates: g = u·N − ½ with u = b / (2h) + ½, i.e. g = b·max(N) + (N − 1)/2.
    let vpu = nebula.voxels_per_unit;
    let g0 = origin * vpu + 0.5 * (vec3<f32>(nebula.dims) - vec3<f32>(1.0));
    let dg = dir * vpu;
    // NaN fails both comparisons: only finite rays march ("Runtime checks" above).
    if !(all(abs(g0) < vec3<f32>(BIG)) && all(abs(dg) < vec3<f32>(BIG))) {
        return vec3<f32>(0.0);
    }
    let inv_dg = select(vec3<f32>(1.0) / dg, vec3<f32>(0.0), abs(dg) < vec3<f32>(PARALLEL_EPS));
    // With skipping on, only the part of the span inside the occupied bricks' box can
    // carry emission: the march starts and ends there.
    var m = span;
    if (nebula.flags & FLAG_SKIP_EMPTY) != 0u {
        let occ = intersect_range(g0, dg, occupied_box.lo, occupied_box.hi);
        m = vec2<f32>(max(span.x, occ.x), min(span.y, occ.y));
        if m.y < m.x {
            return vec3<f32>(0.0);
        }
    }
    let method = nebula.method;
    var sum: vec3<f32>;
    if method == METHOD_EXACT {
        sum = integrate_exact(g0, dg, inv_dg, m.x, m.y);
    } else {
        sum = integrate_steps(g0, dg, inv_dg, span.x, span.y, m.x, m.y, method);
    }
    return sum * nebula.intensity;
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let dir = normalize((nebula.box_from_view * vec4<f32>(view_dir(frag.xy), 0.0)).xyz);
    let c = integrate(nebula.camera_box, dir);
    // Emission only: nebulae add up (blend One + One) and the target clamps to [0, 1].
    return vec4<f32>(min(c, vec3<f32>(1.0)), 1.0);
}
