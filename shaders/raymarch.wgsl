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
//   that is g0 + s·dg with s between 0 and a bounded multiple of the span: the ray's exit
//   from the box, or a few lattice points past it (a group's points that are no longer
//   live, a lookup after a jump), and k itself is clamped to 4e9, so it is finite;
// - `footprint` clamps a finite g to [0, dims − 1] before `floor`, so both corners i0 and
//   i1 = min(i0 + 1, dims − 1) lie in the texture; `brick_exit` clamps the same way, so
//   floor(g / brick) lies in [0, last brick] = [0, ceil(dims / brick) − 1], the
//   occupancy texture's size; `near_far` clamps the exact walk's corners in integers;
//   every load reads mip level 0, which always exists;
// - the one array index, `CUBE[index]`, is clamped to the array;
// - every loop counts its work (`samples`, `cells`) and stops at `nebula.max_samples`:
//   each iteration of a loop adds at least one (a lattice point, a cell, a jump past an
//   empty brick or a restart) or ends it;
// - there is no integer division or modulo.
// - the statistics entry points' one storage index (`fs_stats`, `fs_dusty_stats`) is
//   clamped to the array.
// The CPU port (src/raymarch/cpu.rs) asserts the bounds on every load it mirrors
// (`every_load_stays_inside_the_volume_and_the_brick_grid` drives it through the edge
// cases).
//
// Counters: every walk also counts what it did (`counts`: lattice points or cells
// evaluated, those of them where the field is non-zero, voxel loads, occupancy lookups),
// exactly as the CPU port's `RayCounts`. `fs_main` drops them (the compiler removes the
// dead arithmetic, and the colour is the same); `fs_stats`, a second fragment entry point
// that only `VolumeRenderer::ray_stats` builds a pipeline for, writes them with the
// unclamped sum into a storage buffer, one record per pixel, so that tests can show what
// skipping and early exit save on the GPU itself. The dusty march counts its own
// (`DustRay::counts`: steps, steps with κ > 0, texel loads), which `fs_dusty_stats` writes
// in the same records.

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
    // One of the METHOD_* constants, and FLAG_* bits. The shader reads the pipeline's
    // METHOD, SKIP_EMPTY and EARLY_EXIT, which the renderer sets from these two (and the
    // CPU port reads these).
    method: u32,
    flags: u32,
    // Edge of an occupancy brick, in voxels.
    brick: u32,
}

@group(0) @binding(0) var<uniform> nebula: Nebula;
@group(0) @binding(1) var volume: texture_3d<f32>;
// Per brick (4³ voxels, `nebula.brick`), its leaps toward the 8 octants of a ray's
// direction, one byte each (octant o in byte o % 4 of word o / 4; bit a of o set toward +a):
// 0 when the trilinear field may be non-zero somewhere a sample in the brick can reach (the
// max of every channel over the brick plus a one-voxel apron is non-zero), else the
// Chebyshev distance in bricks to the nearest such brick ahead in that octant
// (`brick_exit`, src/volume/occupancy.rs).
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

// The pipeline's specialization (src/gpu/volume_renderer.rs sets them from the draw's
// `method` and `flags`, which the CPU port reads): a SIMD rasterizer runs both sides of a
// branch on a uniform, so the method and the savings are constants of the pipeline.
override METHOD: u32 = 0u;
override SKIP_EMPTY: bool = true;
override EARLY_EXIT: bool = true;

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

// Where the trilinear field with clamp-to-edge reads at lattice position g (voxel centres
// at integers): the lower corner i0 and the upper corner i1 of its cell (clamped to the
// volume), and g's position f in that cell. The field there is `trilinear` of the 8
// corners at f, interpolated in f32: hardware filtering weights can have as few as 8
// fractional bits.
struct Footprint {
    i0: vec3<i32>,
    i1: vec3<i32>,
    f: vec3<f32>,
}

fn footprint(g: vec3<f32>) -> Footprint {
    let hi = vec3<f32>(nebula.dims - vec3<u32>(1u));
    let gc = clamp(g, vec3<f32>(0.0), hi);
    let base = floor(gc);
    let i0 = vec3<i32>(base);
    let i1 = min(i0 + vec3<i32>(1), vec3<i32>(nebula.dims) - vec3<i32>(1));
    return Footprint(i0, i1, gc - base);
}

// g's occupancy brick: x = how far along the ray from lattice position g the field stays
// zero for certain, y = 1 when the brick holds emission (x is then its own exit), 0 when
// it is empty. The occupancy texture holds each brick's leaps (src/volume/occupancy.rs): 0
// when it holds emission, else, per octant, its Chebyshev distance in bricks to the
// nearest one that does ahead in that octant. So the cube from the brick toward the ray's
// octant, leap − 1 bricks beyond it on each axis, is all empty, and x is the exit from that
// cube: one lookup leaves a whole empty region, not only one brick, and occupied bricks
// behind the ray do not shorten it. `walk` holds the per-ray constants (`brick_walk`).
// `inv_b` is 1 / dg per axis and +BIG on an axis the ray runs parallel to (it never
// leaves the cube that way); `ahead` is the offset of the face ahead from the brick's
// lower face: the brick's edge along a positive axis (and a parallel one), else 0. At
// the volume's edge a ray may leave an outermost brick into the half voxel the box has
// beyond the outer voxel centres, where the clamped field is that brick's: its exit
// there is 0, costing one lookup, never a sample. A cube reaching past the grid is still
// all empty where the clamped field reads. No branches: on a SIMD rasterizer both sides
// run.
fn brick_exit(g: vec3<f32>, walk: BrickWalk) -> vec2<f32> {
    let brick_size = f32(nebula.brick);
    // A power of two: multiplying by its reciprocal is exact.
    let per_brick = 1.0 / brick_size;
    let hi = vec3<f32>(nebula.dims - vec3<u32>(1u));
    let brick = floor(clamp(g, vec3<f32>(0.0), hi) * per_brick);
    let leaps = textureLoad(occupancy, vec3<i32>(brick), 0).xy;
    let leap = (select(leaps.x, leaps.y, walk.high) >> walk.shift) & 0xffu;
    // The cube's width beyond the brick, toward the face ahead on each axis.
    let reach = f32(max(leap, 1u) - 1u);
    let out = select(vec3<f32>(-reach), vec3<f32>(reach), walk.ahead > vec3<f32>(0.0));
    let t = ((brick + out) * brick_size + walk.ahead - g) * walk.inv_b;
    let exit = min(min(t.x, t.y), t.z);
    return vec2<f32>(max(exit, 0.0), select(0.0, 1.0, leap == 0u));
}

// The per-ray constants of `brick_exit`: `inv_b` and `ahead` (above), and where the ray's
// octant's leap lies in a brick's two words (`high`: the second; `shift`: its byte's bits).
struct BrickWalk {
    inv_b: vec3<f32>,
    ahead: vec3<f32>,
    high: bool,
    shift: u32,
}

fn brick_walk(dg: vec3<f32>) -> BrickWalk {
    let inv_b = select(vec3<f32>(1.0) / dg, vec3<f32>(BIG), abs(dg) < vec3<f32>(PARALLEL_EPS));
    let plus = inv_b > vec3<f32>(0.0);
    let ahead = select(vec3<f32>(0.0), vec3<f32>(f32(nebula.brick)), plus);
    // Bit a set toward +a; an axis the ray runs parallel to counts as +.
    let octant = select(0u, 1u, plus.x) | select(0u, 2u, plus.y) | select(0u, 4u, plus.z);
    return BrickWalk(inv_b, ahead, octant >= 4u, 8u * (octant & 3u));
}

fn saturated(sum: vec3<f32>) -> bool {
    return all(sum * nebula.intensity >= vec3<f32>(1.0));
}

// Lattice points (or cells) per loop iteration: 4, written out in each loop below.
// llvmpipe pays a loop iteration's control (its masks, the brick lookup, the early-exit
// test) per iteration rather than per sample, and does not unroll a loop this large
// itself (docs/numerics.md, "Groups of four").
//
// The per-ray constants of the fixed-step walk: the lattice position and direction, the
// span's start s0 and length, and the last sample that can be non-zero (relative to s0).
struct StepRay {
    g0: vec3<f32>,
    dg: vec3<f32>,
    s0: f32,
    length: f32,
    last: f32,
}

// The fixed-step walk's running state.
struct Steps {
    sum: vec3<f32>,
    // Loop work so far, against the cap: lattice points taken and brick jumps.
    samples: u32,
    // False from the first lattice point past the span, past `last` or past the cap.
    live: bool,
    // What the walk did ("Counters" above): x lattice points evaluated, y those where the
    // field is non-zero, z voxel loads, w occupancy lookups.
    counts: vec4<u32>,
}

// Lattice point k of the fixed-step quadrature: (its left end a, where it is sampled,
// its weight), all relative to the span's start.
fn lattice(k: u32, length: f32) -> vec3<f32> {
    let step = nebula.step;
    let a = f32(k) * step;
    let b = min(a + step, length);
    let s = select(a, 0.5 * (a + b), METHOD == METHOD_MIDPOINT);
    let weight = select(b - a, step, METHOD == METHOD_RIEMANN);
    return vec3<f32>(a, s, weight);
}

// Takes lattice points k to k + 3: a point is live while it lies inside the span, at or
// before the last plane that can be non-zero and under the cap; one that is not gets weight
// 0 and ends the ray. The sum adds the points in order. (Written out: with the test in a
// function of its own this was 4 % slower.) Their voxel loads go corner by corner across
// the four points: each point's first corners open new cache lines, and four misses in
// flight overlap where one point's misses would wait in turn (docs/numerics.md, "Loads in
// flight").
fn take_points(ray: StepRay, st: Steps, k: u32) -> Steps {
    let m = nebula.max_samples;
    let p0 = lattice(k + 0u, ray.length);
    let l0 = st.live && p0.x < ray.length && p0.y <= ray.last && st.samples < m;
    let n0 = st.samples + select(0u, 1u, l0);
    let p1 = lattice(k + 1u, ray.length);
    let l1 = l0 && p1.x < ray.length && p1.y <= ray.last && n0 < m;
    let n1 = n0 + select(0u, 1u, l1);
    let p2 = lattice(k + 2u, ray.length);
    let l2 = l1 && p2.x < ray.length && p2.y <= ray.last && n1 < m;
    let n2 = n1 + select(0u, 1u, l2);
    let p3 = lattice(k + 3u, ray.length);
    let l3 = l2 && p3.x < ray.length && p3.y <= ray.last && n2 < m;
    let n3 = n2 + select(0u, 1u, l3);
    let a = footprint(ray.g0 + (ray.s0 + p0.y) * ray.dg);
    let b = footprint(ray.g0 + (ray.s0 + p1.y) * ray.dg);
    let c = footprint(ray.g0 + (ray.s0 + p2.y) * ray.dg);
    let d = footprint(ray.g0 + (ray.s0 + p3.y) * ray.dg);
    // Written out: a select on a constant vector between i0 and i1 was not folded (+3 %).
    let a000 = voxel(vec3<i32>(a.i0.x, a.i0.y, a.i0.z));
    let b000 = voxel(vec3<i32>(b.i0.x, b.i0.y, b.i0.z));
    let c000 = voxel(vec3<i32>(c.i0.x, c.i0.y, c.i0.z));
    let d000 = voxel(vec3<i32>(d.i0.x, d.i0.y, d.i0.z));
    let a010 = voxel(vec3<i32>(a.i0.x, a.i1.y, a.i0.z));
    let b010 = voxel(vec3<i32>(b.i0.x, b.i1.y, b.i0.z));
    let c010 = voxel(vec3<i32>(c.i0.x, c.i1.y, c.i0.z));
    let d010 = voxel(vec3<i32>(d.i0.x, d.i1.y, d.i0.z));
    let a001 = voxel(vec3<i32>(a.i0.x, a.i0.y, a.i1.z));
    let b001 = voxel(vec3<i32>(b.i0.x, b.i0.y, b.i1.z));
    let c001 = voxel(vec3<i32>(c.i0.x, c.i0.y, c.i1.z));
    let d001 = voxel(vec3<i32>(d.i0.x, d.i0.y, d.i1.z));
    let a011 = voxel(vec3<i32>(a.i0.x, a.i1.y, a.i1.z));
    let b011 = voxel(vec3<i32>(b.i0.x, b.i1.y, b.i1.z));
    let c011 = voxel(vec3<i32>(c.i0.x, c.i1.y, c.i1.z));
    let d011 = voxel(vec3<i32>(d.i0.x, d.i1.y, d.i1.z));
    let a100 = voxel(vec3<i32>(a.i1.x, a.i0.y, a.i0.z));
    let b100 = voxel(vec3<i32>(b.i1.x, b.i0.y, b.i0.z));
    let c100 = voxel(vec3<i32>(c.i1.x, c.i0.y, c.i0.z));
    let d100 = voxel(vec3<i32>(d.i1.x, d.i0.y, d.i0.z));
    let a110 = voxel(vec3<i32>(a.i1.x, a.i1.y, a.i0.z));
    let b110 = voxel(vec3<i32>(b.i1.x, b.i1.y, b.i0.z));
    let c110 = voxel(vec3<i32>(c.i1.x, c.i1.y, c.i0.z));
    let d110 = voxel(vec3<i32>(d.i1.x, d.i1.y, d.i0.z));
    let a101 = voxel(vec3<i32>(a.i1.x, a.i0.y, a.i1.z));
    let b101 = voxel(vec3<i32>(b.i1.x, b.i0.y, b.i1.z));
    let c101 = voxel(vec3<i32>(c.i1.x, c.i0.y, c.i1.z));
    let d101 = voxel(vec3<i32>(d.i1.x, d.i0.y, d.i1.z));
    let a111 = voxel(vec3<i32>(a.i1.x, a.i1.y, a.i1.z));
    let b111 = voxel(vec3<i32>(b.i1.x, b.i1.y, b.i1.z));
    let c111 = voxel(vec3<i32>(c.i1.x, c.i1.y, c.i1.z));
    let d111 = voxel(vec3<i32>(d.i1.x, d.i1.y, d.i1.z));
    let fa = trilinear(Corners(a000, a100, a010, a110, a001, a101, a011, a111), a.f);
    let fb = trilinear(Corners(b000, b100, b010, b110, b001, b101, b011, b111), b.f);
    let fc = trilinear(Corners(c000, c100, c010, c110, c001, c101, c011, c111), c.f);
    let fd = trilinear(Corners(d000, d100, d010, d110, d001, d101, d011, d111), d.f);
    var sum = st.sum + fa * select(0.0, p0.z, l0);
    sum = sum + fb * select(0.0, p1.z, l1);
    sum = sum + fc * select(0.0, p2.z, l2);
    sum = sum + fd * select(0.0, p3.z, l3);
    let lit = lit_point(fa, l0) + lit_point(fb, l1) + lit_point(fc, l2) + lit_point(fd, l3);
    let counts = st.counts + vec4<u32>(n3 - st.samples, lit, 32u, 0u);
    return Steps(sum, n3, l3, counts);
}

// 1 for a live point where the field is non-zero (the counters' y).
fn lit_point(f: vec3<f32>, live: bool) -> u32 {
    return select(0u, 1u, live && any(f != vec3<f32>(0.0)));
}

// Fixed-step quadrature over [s0, s1] on the lattice s0 + kΔ (SPEC §3, thesis Listing 5.3).
// riemann: sample at the left end of each step, weight Δ (the last, partial step is
// over-weighted). riemann-last: the same samples, the last weighted by its true length.
// midpoint: sample at the middle of each step (the last at the middle of its partial step).
// Only the samples in [m0, m1] ⊆ [s0, s1] are taken: outside it the field is zero. The
// lattice and the weights still follow [s0, s1], so the sum is the full span's.
//
// Each iteration first looks up the brick of its first lattice point. While that brick is
// empty, every lattice point up to the exit from the cube of empty bricks around it reads
// zero, and the iteration moves on to the first one after the exit and looks again. Then it
// takes 4 consecutive lattice points, whatever bricks they fall in: a point in an empty
// brick reads zero and adds nothing. The lattice never changes, so neither does the sum.
fn integrate_steps(g0: vec3<f32>, dg: vec3<f32>, s0: f32, s1: f32, m0: f32, m1: f32) -> Ray {
    let step = nebula.step;
    let ray = StepRay(g0, dg, s0, s1 - s0, m1 - s0);
    let offset = select(0.0, 0.5 * step, METHOD == METHOD_MIDPOINT);
    let walk = brick_walk(dg);
    var st = Steps(vec3<f32>(0.0), 0u, true, vec4<u32>(0u));
    // Start one lattice point early: a sample before m0 reads zero, one missed would not.
    var k = u32(clamp(floor((m0 - s0 - offset) / step) - 1.0, 0.0, 4.0e9));
    loop {
        let first = lattice(k, ray.length);
        if first.x >= ray.length || first.y > ray.last || st.samples >= nebula.max_samples {
            break;
        }
        // Past every empty cube in a row, one lookup each (a lookup is an eighth of a
        // lattice point's loads): the group then starts in an occupied brick.
        if SKIP_EMPTY {
            loop {
                let p = lattice(k, ray.length);
                let brick = brick_exit(g0 + (s0 + p.y) * dg, walk);
                st.counts.w += 1u;
                if brick.y != 0.0 || p.x >= ray.length || p.y > ray.last || st.samples >= nebula.max_samples {
                    break;
                }
                let k_exit = u32(clamp(floor((p.y + brick.x - offset) / step), 0.0, 4.0e9));
                k = max(k + 1u, k_exit + 1u);
                st.samples += 1u;
            }
        }
        st = take_points(ray, st, k);
        k += 4u;
        if !st.live || (EARLY_EXIT && saturated(st.sum)) {
            break;
        }
    }
    return Ray(st.sum, st.counts);
}

// The 8 corners of a lattice cell, indexed from the ray's entry side (cABC: A, B, C = 1
// on the far side along x, y, z).
struct Corners {
    c000: vec3<f32>, c100: vec3<f32>, c010: vec3<f32>, c110: vec3<f32>,
    c001: vec3<f32>, c101: vec3<f32>, c011: vec3<f32>, c111: vec3<f32>,
}

// All 8 corners of the cell whose near and far corner are n and f (clamped to the volume).
fn load_corners(n: vec3<i32>, f: vec3<i32>) -> Corners {
    return Corners(
        voxel(vec3<i32>(n.x, n.y, n.z)), voxel(vec3<i32>(f.x, n.y, n.z)),
        voxel(vec3<i32>(n.x, f.y, n.z)), voxel(vec3<i32>(f.x, f.y, n.z)),
        voxel(vec3<i32>(n.x, n.y, f.z)), voxel(vec3<i32>(f.x, n.y, f.z)),
        voxel(vec3<i32>(n.x, f.y, f.z)), voxel(vec3<i32>(f.x, f.y, f.z)),
    );
}

// One of three values by axis (0, 1, 2).
fn by_axis(axis: u32, x: vec3<f32>, y: vec3<f32>, z: vec3<f32>) -> vec3<f32> {
    return select(select(z, y, axis == 1u), x, axis == 0u);
}

// The axis (0, 1, 2) as a one-hot mask.
fn one_hot(axis: u32) -> vec3<bool> {
    return vec3<bool>(axis == 0u, axis == 1u, axis == 2u);
}

// The far face of a cell entered across `axis`: its 4 corners with A = 1 on `axis` — the
// one far only on `axis` (`only`), far on `axis` and the next axis, a + 1 mod 3 (`next`),
// far on `axis` and the one after, a + 2 mod 3 (`after`), far on all three (`all`).
struct Face {
    only: vec3<f32>,
    next: vec3<f32>,
    after: vec3<f32>,
    all: vec3<f32>,
}

// The lattice index of far-face corner `which` (0: only, 1: next, 2: after) of the cell
// entered across `axis` whose near and far corner are nf (`all` is nf[1] itself).
fn face_corner(axis: u32, nf: array<vec3<i32>, 2>, which: u32) -> vec3<i32> {
    let e = one_hot(axis);
    let far = select(select(e | e.yzx, e | e.zxy, which == 1u), e, which == 0u);
    return select(nf[0], nf[1], far);
}

// The corners of the next cell along `axis` from the corners `c` of the cell the ray
// leaves and the next cell's far face: the face the two share is kept (the old far side
// on `axis` becomes the new near side), the far face is the one loaded.
fn shift_corners(c: Corners, axis: u32, face: Face) -> Corners {
    return Corners(
        by_axis(axis, c.c100, c.c010, c.c001),
        by_axis(axis, face.only, c.c110, c.c101),
        by_axis(axis, c.c110, face.only, c.c011),
        by_axis(axis, face.next, face.after, c.c111),
        by_axis(axis, c.c101, c.c011, face.only),
        by_axis(axis, face.after, c.c111, face.next),
        by_axis(axis, c.c111, face.next, face.after),
        face.all,
    );
}

// The trilinear field inside one lattice cell from its corners at the cell-local position
// w ∈ [0, 1]³: along x, then y, then z.
fn trilinear(c: Corners, w: vec3<f32>) -> vec3<f32> {
    let x00 = mix(c.c000, c.c100, w.x);
    let x10 = mix(c.c010, c.c110, w.x);
    let x01 = mix(c.c001, c.c101, w.x);
    let x11 = mix(c.c011, c.c111, w.x);
    return mix(mix(x00, x10, w.y), mix(x01, x11, w.y), w.z);
}

// a + t·d, fused.
fn lerp(a: vec3<f32>, d: vec3<f32>, t: f32) -> vec3<f32> {
    return fma(vec3<f32>(t), d, a);
}

// The differences along x between a cell's corners: far − near on each of the 4 x edges.
struct AlongX {
    d00: vec3<f32>,
    d10: vec3<f32>,
    d01: vec3<f32>,
    d11: vec3<f32>,
}

// The trilinear field inside a cell at the cell-local position w from its corners and
// their differences along x, every lerp one fma.
fn trilinear_fma(c: Corners, d: AlongX, w: vec3<f32>) -> vec3<f32> {
    let x00 = lerp(c.c000, d.d00, w.x);
    let x10 = lerp(c.c010, d.d10, w.x);
    let x01 = lerp(c.c001, d.d01, w.x);
    let x11 = lerp(c.c011, d.d11, w.x);
    let y0 = lerp(x00, x10 - x00, w.y);
    let y1 = lerp(x01, x11 - x01, w.y);
    return lerp(y0, y1 - y0, w.z);
}

// The trilinear field inside one lattice cell from its corners, at two cell-local
// positions wa and wb ∈ [0, 1]³ measured from the ray's entry side: f(wa) + f(wb). The two
// share the differences along x (docs/numerics.md, "The exact cell").
fn trilinear_pair(c: Corners, wa: vec3<f32>, wb: vec3<f32>) -> vec3<f32> {
    let d = AlongX(c.c100 - c.c000, c.c110 - c.c010, c.c101 - c.c001, c.c111 - c.c011);
    return trilinear_fma(c, d, wa) + trilinear_fma(c, d, wb);
}

// The per-ray constants of the exact walk.
struct ExactRay {
    g0: vec3<f32>,
    dg: vec3<f32>,
    // 1 / dg per axis, 0 on an axis the ray runs parallel to.
    inv_dg: vec3<f32>,
    s1: f32,
    // The direction's sign per axis, and whether it is negative.
    dir: vec3<f32>,
    negative: vec3<bool>,
    // max(dir, 0): the offset of the next plane ahead from a cell's lower corner.
    ahead: vec3<f32>,
}

// The exact walk's running state between cells.
struct Exact {
    // The cell the ray is in (its lower lattice corner), where the ray enters it and the s
    // at which it reaches the next integer plane on each axis.
    cell: vec3<f32>,
    s: f32,
    t_max: vec3<f32>,
    sum: vec3<f32>,
    // Loop work so far, against the cap: cells walked and restarts.
    cells: u32,
    // False from the first cell at or past s1 or past the cap.
    live: bool,
    // The axis of the plane the ray left the last cell through.
    axis: u32,
    // What the walk did, as `Steps::counts` (x: cells integrated).
    counts: vec4<u32>,
}

// The near and far corner of a cell (its lattice offsets on each axis toward the ray's
// entry and exit side), clamped to the volume.
fn near_far(ray: ExactRay, cell: vec3<f32>) -> array<vec3<i32>, 2> {
    let hi = vec3<i32>(nebula.dims) - vec3<i32>(1);
    let ci = vec3<i32>(cell);
    let near = select(vec3<i32>(0), vec3<i32>(1), ray.negative);
    return array<vec3<i32>, 2>(clamp(ci + near, vec3<i32>(0), hi), clamp(ci + vec3<i32>(1) - near, vec3<i32>(0), hi));
}

// s at which the ray from `cell` reaches the next integer plane on each axis, from the
// integer cell index (so the walk does not drift).
fn plane_ahead(ray: ExactRay, cell: vec3<f32>) -> vec3<f32> {
    return select((cell + ray.ahead - ray.g0) * ray.inv_dg, vec3<f32>(BIG), ray.inv_dg == vec3<f32>(0.0));
}

// One cell's piece of the ray: the cell, the middle and half length of the piece, and
// whether it counts (a piece past s1 or the cap, or of zero length, does not).
struct Piece {
    cell: vec3<f32>,
    mid: f32,
    half: f32,
    take: bool,
}

// The walk after a step out of the cell it is in, and that cell's piece.
struct Stepped {
    w: Exact,
    piece: Piece,
}

// Steps the walk out of the cell it is in (no loads, no sum).
fn step_cell(ray: ExactRay, w: Exact) -> Stepped {
    let live = w.live && w.s < ray.s1 && w.cells < nebula.max_samples;
    let s_next = min(min(w.t_max.x, w.t_max.y), w.t_max.z);
    // The axis whose plane comes first (x before y before z on a tie).
    let axis = select(select(2u, 1u, w.t_max.y == s_next), 0u, w.t_max.x == s_next);
    let s_end = min(s_next, ray.s1);
    let half = 0.5 * (s_end - w.s);
    let take = live && s_end > w.s;
    let e = one_hot(axis);
    let cell = w.cell + select(vec3<f32>(0.0), ray.dir, e);
    let next = Exact(
        cell,
        select(w.s, s_end, take),
        select(w.t_max, plane_ahead(ray, cell), e),
        w.sum,
        w.cells + select(0u, 1u, live),
        live,
        axis,
        w.counts,
    );
    return Stepped(next, Piece(w.cell, w.s + half, half, take));
}

// The integral over one piece from its cell's corners `c`.
fn integrate_piece(ray: ExactRay, p: Piece, c: Corners) -> vec3<f32> {
    // Gauss–Legendre nodes at mid ± half/√3.
    let node = 0.5773502691896258;
    // Cell-local positions of the two nodes, from the entry side.
    let la = ray.g0 + (p.mid - node * p.half) * ray.dg - p.cell;
    let lb = ray.g0 + (p.mid + node * p.half) * ray.dg - p.cell;
    let f = trilinear_pair(c, select(la, vec3<f32>(1.0) - la, ray.negative), select(lb, vec3<f32>(1.0) - lb, ray.negative));
    return select(vec3<f32>(0.0), p.half * f, p.take);
}

// The exact integral of the trilinear field (SPEC §3) over [s0, s1]: walk the lattice
// cells the ray crosses (Amanatides–Woo). Inside a cell the field along the ray is a cubic
// in s, which two-point Gauss–Legendre integrates exactly from the cell's 8 corner values.
//
// Each iteration first looks up the brick of the cell the ray is in: when that brick is
// empty and goes on past the cell, the walk restarts where the ray leaves the cube of
// empty bricks around it (`brick_exit`; a cell lies inside one brick: brick faces are
// lattice planes). Unlike the fixed step's, this lookup does not repeat until it finds an
// occupied brick: measured, a second restart cost 20 % here, more than the cells it saves
// (docs/numerics.md, "Leaps"). Then it integrates 4 consecutive cells: the first loads its
// 8 corners, each next one keeps the face it shares with the one before and loads only
// its 4 new corners. The group first steps through its 4 cells (no loads), then loads the
// far faces corner by corner across the cells, so that their cache misses are in flight
// together, then shifts the corners and integrates the cells in order (docs/numerics.md,
// "Loads in flight"). A cell in an empty brick adds nothing.
fn integrate_exact(g0: vec3<f32>, dg: vec3<f32>, inv_dg: vec3<f32>, s0: f32, s1: f32) -> Ray {
    let dir = sign(dg);
    let ray = ExactRay(g0, dg, inv_dg, s1, dir, dir < vec3<f32>(0.0), max(dir, vec3<f32>(0.0)));
    let walk = brick_walk(dg);
    let start = floor(g0 + s0 * dg);
    var w = Exact(start, s0, plane_ahead(ray, start), vec3<f32>(0.0), 0u, true, 0u, vec4<u32>(0u));
    loop {
        if w.s >= s1 || w.cells >= nebula.max_samples {
            break;
        }
        if SKIP_EMPTY {
            let s_end = min(min(min(w.t_max.x, w.t_max.y), w.t_max.z), s1);
            let mid = 0.5 * (w.s + s_end);
            let brick = brick_exit(g0 + mid * dg, walk);
            let s_exit = mid + brick.x;
            let restart = s_end > w.s && brick.y == 0.0 && s_exit > s_end;
            let s = select(w.s, min(s_exit, s1), restart);
            let cell = select(w.cell, floor(g0 + s * dg), vec3<bool>(restart));
            w.s = s;
            w.cell = cell;
            w.t_max = select(w.t_max, plane_ahead(ray, cell), vec3<bool>(restart));
            w.cells += select(0u, 1u, restart);
            w.counts.w += 1u;
        }
        let nf0 = near_far(ray, w.cell);
        let r0 = step_cell(ray, w);
        let nf1 = near_far(ray, r0.w.cell);
        let r1 = step_cell(ray, r0.w);
        let nf2 = near_far(ray, r1.w.cell);
        let r2 = step_cell(ray, r1.w);
        let nf3 = near_far(ray, r2.w.cell);
        let r3 = step_cell(ray, r2.w);
        let c0 = load_corners(nf0[0], nf0[1]);
        let only1 = voxel(face_corner(r0.w.axis, nf1, 0u));
        let only2 = voxel(face_corner(r1.w.axis, nf2, 0u));
        let only3 = voxel(face_corner(r2.w.axis, nf3, 0u));
        let next1 = voxel(face_corner(r0.w.axis, nf1, 1u));
        let next2 = voxel(face_corner(r1.w.axis, nf2, 1u));
        let next3 = voxel(face_corner(r2.w.axis, nf3, 1u));
        let after1 = voxel(face_corner(r0.w.axis, nf1, 2u));
        let after2 = voxel(face_corner(r1.w.axis, nf2, 2u));
        let after3 = voxel(face_corner(r2.w.axis, nf3, 2u));
        let c1 = shift_corners(c0, r0.w.axis, Face(only1, next1, after1, voxel(nf1[1])));
        let c2 = shift_corners(c1, r1.w.axis, Face(only2, next2, after2, voxel(nf2[1])));
        let c3 = shift_corners(c2, r2.w.axis, Face(only3, next3, after3, voxel(nf3[1])));
        w = r3.w;
        w.sum += integrate_piece(ray, r0.piece, c0);
        w.sum += integrate_piece(ray, r1.piece, c1);
        w.sum += integrate_piece(ray, r2.piece, c2);
        w.sum += integrate_piece(ray, r3.piece, c3);
        let taken = select(0u, 1u, r0.piece.take) + select(0u, 1u, r1.piece.take) + select(0u, 1u, r2.piece.take) + select(0u, 1u, r3.piece.take);
        let lit = lit_cell(r0.piece, c0) + lit_cell(r1.piece, c1) + lit_cell(r2.piece, c2) + lit_cell(r3.piece, c3);
        w.counts += vec4<u32>(taken, lit, 20u, 0u);
        if !w.live || (EARLY_EXIT && saturated(w.sum)) {
            break;
        }
    }
    return Ray(w.sum, w.counts);
}

// 1 for a piece that counts in a cell with a non-zero corner (the counters' y).
fn lit_cell(p: Piece, c: Corners) -> u32 {
    let zero = vec3<f32>(0.0);
    let any_lit = any(c.c000 != zero) || any(c.c100 != zero) || any(c.c010 != zero) || any(c.c110 != zero)
        || any(c.c001 != zero) || any(c.c101 != zero) || any(c.c011 != zero) || any(c.c111 != zero);
    return select(0u, 1u, p.take && any_lit);
}

// A ray's emission and what its walk did (`Steps::counts`).
struct Ray {
    sum: vec3<f32>,
    counts: vec4<u32>,
}

// C = intensity · ∫ c(u(s)) ds for the ray from `origin` along unit `dir` (box space).
fn integrate(origin: vec3<f32>, dir: vec3<f32>) -> Ray {
    let none = Ray(vec3<f32>(0.0), vec4<u32>(0u));
    let span = intersect_box(origin, dir, nebula.half_extent);
    if span.y <= span.x {
        return none;
    }
    // Lattice coordinates: g = u·N − ½ with u = b / (2h) + ½, i.e. g = b·max(N) + (N − 1)/2.
    let vpu = nebula.voxels_per_unit;
    let g0 = origin * vpu + 0.5 * (vec3<f32>(nebula.dims) - vec3<f32>(1.0));
    let dg = dir * vpu;
    // NaN fails both comparisons: only finite rays march ("Runtime checks" above).
    if !(all(abs(g0) < vec3<f32>(BIG)) && all(abs(dg) < vec3<f32>(BIG))) {
        return none;
    }
    let inv_dg = select(vec3<f32>(1.0) / dg, vec3<f32>(0.0), abs(dg) < vec3<f32>(PARALLEL_EPS));
    // With skipping on, only the part of the span inside the occupied bricks' box can
    // carry emission: the march starts and ends there.
    var m = span;
    if SKIP_EMPTY {
        let occ = intersect_range(g0, dg, occupied_box.lo, occupied_box.hi);
        m = vec2<f32>(max(span.x, occ.x), min(span.y, occ.y));
        if m.y < m.x {
            return none;
        }
    }
    var ray: Ray;
    if METHOD == METHOD_EXACT {
        ray = integrate_exact(g0, dg, inv_dg, m.x, m.y);
    } else {
        ray = integrate_steps(g0, dg, span.x, span.y, m.x, m.y);
    }
    return Ray(ray.sum * nebula.intensity, ray.counts);
}

// The ray of the fragment at `frag` (box space).
fn fragment_ray(frag: vec4<f32>) -> Ray {
    let dir = normalize((nebula.box_from_view * vec4<f32>(view_dir(frag.xy), 0.0)).xyz);
    return integrate(nebula.camera_box, dir);
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let c = fragment_ray(frag).sum;
    // Emission only: nebulae add up (blend One + One) and the target clamps to [0, 1].
    return vec4<f32>(min(c, vec3<f32>(1.0)), 1.0);
}

// One pixel's record of `fs_stats`. Keep in sync with `RayStats` in
// src/gpu/volume_renderer.rs.
struct RayStats {
    // The unclamped, intensity-scaled sum.
    sum: vec3<f32>,
    evaluated: u32,
    nonzero: u32,
    loads: u32,
    bricks: u32,
}

// Only `fs_stats` uses this group; the frame's pipelines have none.
@group(1) @binding(0) var<storage, read_write> ray_stats: array<RayStats>;

// `fs_main`, and the pixel's sum and counters into `ray_stats` (row-major from the top,
// `viewport_px.x` wide): the debug output behind `VolumeRenderer::ray_stats`.
@fragment
fn fs_stats(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let ray = fragment_ray(frag);
    let px = vec2<u32>(frag.xy);
    let index = min(px.y * u32(nebula.viewport_px.x) + px.x, arrayLength(&ray_stats) - 1u);
    ray_stats[index] = RayStats(ray.sum, ray.counts.x, ray.counts.y, ray.counts.z, ray.counts.w);
    return vec4<f32>(min(ray.sum, vec3<f32>(1.0)), 1.0);
}

// ---------------------------------------------------------------------------------------
// Dust (issue 28): emission, absorption and single scattering of the lighting stars' light,
// the CPU reference src/dust/scatter.rs ported function by function (each `// fn name`
// names its Rust twin). Only `fs_dusty` reads these, and only the dusty pipelines
// (`VolumeRenderer`'s second variant, with group 2 in their layout) use that entry point:
// an emission-only volume runs `fs_main` above, unchanged.
//
// Runtime checks (see the top of the file): `march_dusty` returns at once unless the ray's
// origin and direction are finite; every texture coordinate goes through
// `scalar_footprint`, which clamps a finite lattice position into [0, dims − 1] (the τ
// atlas's z then adds `k · lattice.z` with k < star_count, inside the atlas); the star
// loop runs k < min(star_count, MAX_DUST_STARS), the array's length; the march loop is
// bounded by MAX_DUST_SAMPLES.

// Keep in sync with `DustStarUniform` in src/gpu/dust_march.rs.
struct DustStar {
    // Box space (path-length units); may lie outside the box.
    pos_box: vec3<f32>,
    _pad0: f32,
    // Luminosity per channel: the irradiance at distance r is power / (4π r²).
    power: vec3<f32>,
    _pad1: f32,
}

// Keep in sync with `DustUniforms` in src/gpu/dust_march.rs.
struct Dust {
    stars: array<DustStar, 16>,
    // κ texture's dimensions (the dust field's), and how many stars the atlas holds.
    dims: vec3<u32>,
    star_count: u32,
    // One star's τ lattice and its field voxels per τ voxel.
    lattice: vec3<u32>,
    factor: u32,
    // The field's box half extent and voxels per path-length unit.
    half_extent: vec3<f32>,
    voxels_per_unit: f32,
    // κ's lattice-space box outside which the trilinear κ is 0 (lo > hi: no dust; ±BIG on
    // a side that reaches the edge), and the dust's albedo and Henyey–Greenstein g.
    occupied_lo: vec3<f32>,
    albedo: f32,
    occupied_hi: vec3<f32>,
    anisotropy: f32,
}

@group(2) @binding(0) var<uniform> dust: Dust;
// κ per voxel and the stars' optical depths (src/gpu/dust.rs), both R32Float, loaded.
@group(2) @binding(1) var dust_kappa: texture_3d<f32>;
@group(2) @binding(2) var dust_tau: texture_3d<f32>;

const MAX_DUST_STARS: u32 = 16u;
// The per-ray sample cap of the dusty march (src/dust/scatter.rs `MAX_DUST_SAMPLES`).
const MAX_DUST_SAMPLES: u32 = 8192u;
// Below this optical depth per step the step's weight is its length.
const THIN_STEP: f32 = 1.0e-4;
const PI: f32 = 3.1415927;
// Early exit: past this transmittance nothing further along the ray can be seen.
const DUST_OPAQUE: f32 = 1.0e-6;

// fn trilinear (src/dust/mod.rs): the clamp-to-edge footprint of lattice position g in a
// scalar texture of `dims` (g must be finite).
fn scalar_footprint(dims: vec3<u32>, g: vec3<f32>) -> Footprint {
    let hi = vec3<f32>(dims - vec3<u32>(1u));
    let gc = clamp(g, vec3<f32>(0.0), hi);
    let base = floor(gc);
    let i0 = vec3<i32>(base);
    let i1 = min(i0 + vec3<i32>(1), vec3<i32>(dims) - vec3<i32>(1));
    return Footprint(i0, i1, gc - base);
}

// fn trilinear (src/dust/mod.rs): the 8 corners c[k] (bit 0: x, 1: y, 2: z on the far side)
// interpolated in the same order and form.
fn trilinear_scalar(c0: f32, c1: f32, c2: f32, c3: f32, c4: f32, c5: f32, c6: f32, c7: f32, w: vec3<f32>) -> f32 {
    let x00 = c0 + (c1 - c0) * w.x;
    let x10 = c2 + (c3 - c2) * w.x;
    let x01 = c4 + (c5 - c4) * w.x;
    let x11 = c6 + (c7 - c6) * w.x;
    let y0 = x00 + (x10 - x00) * w.y;
    let y1 = x01 + (x11 - x01) * w.y;
    return y0 + (y1 - y0) * w.z;
}

fn kappa_load(i: vec3<i32>) -> f32 {
    return textureLoad(dust_kappa, i, 0).r;
}

// fn kappa_at (DustField::kappa_at inside the box): κ at field lattice position g.
fn kappa_at(g: vec3<f32>) -> f32 {
    let f = scalar_footprint(dust.dims, g);
    let a = f.i0;
    let b = f.i1;
    return trilinear_scalar(
        kappa_load(vec3<i32>(a.x, a.y, a.z)), kappa_load(vec3<i32>(b.x, a.y, a.z)),
        kappa_load(vec3<i32>(a.x, b.y, a.z)), kappa_load(vec3<i32>(b.x, b.y, a.z)),
        kappa_load(vec3<i32>(a.x, a.y, b.z)), kappa_load(vec3<i32>(b.x, a.y, b.z)),
        kappa_load(vec3<i32>(a.x, b.y, b.z)), kappa_load(vec3<i32>(b.x, b.y, b.z)),
        f.f,
    );
}

// Star `k`'s τ texel `i` of its slab in the atlas.
fn tau_load(i: vec3<i32>, z0: i32) -> f32 {
    return textureLoad(dust_tau, vec3<i32>(i.x, i.y, i.z + z0), 0).r;
}

// fn tau_at (TauVolume::at_box): star k's optical depth to box point p, trilinear on its
// lattice, clamp-to-edge inside its slab.
fn tau_at(k: u32, p: vec3<f32>) -> f32 {
    let f = f32(dust.factor);
    let g_field = p * dust.voxels_per_unit + 0.5 * (vec3<f32>(dust.dims) - vec3<f32>(1.0));
    let g = (g_field - vec3<f32>(0.5 * (f - 1.0))) / f;
    let fp = scalar_footprint(dust.lattice, g);
    let a = fp.i0;
    let b = fp.i1;
    let z0 = i32(k * dust.lattice.z);
    return trilinear_scalar(
        tau_load(vec3<i32>(a.x, a.y, a.z), z0), tau_load(vec3<i32>(b.x, a.y, a.z), z0),
        tau_load(vec3<i32>(a.x, b.y, a.z), z0), tau_load(vec3<i32>(b.x, b.y, a.z), z0),
        tau_load(vec3<i32>(a.x, a.y, b.z), z0), tau_load(vec3<i32>(b.x, a.y, b.z), z0),
        tau_load(vec3<i32>(a.x, b.y, b.z), z0), tau_load(vec3<i32>(b.x, b.y, b.z), z0),
        fp.f,
    );
}

// fn henyey_greenstein (src/dust/phase.rs): per steradian, normalised over the sphere.
fn henyey_greenstein(cos_theta: f32, g: f32) -> f32 {
    let g2 = g * g;
    let denom = max(1.0 + g2 - 2.0 * g * clamp(cos_theta, -1.0, 1.0), 1.0e-12);
    return (1.0 - g2) / (4.0 * PI * denom * sqrt(denom));
}

// fn starlight: the light the dust at box point p scatters towards the camera per unit κ
// and albedo, Σ E e^{−τ} p_HG(cos θ); `to_camera` is a unit vector.
fn starlight(p: vec3<f32>, to_camera: vec3<f32>) -> vec3<f32> {
    let r_min = 0.5 / dust.voxels_per_unit;
    var sum = vec3<f32>(0.0);
    let count = min(dust.star_count, MAX_DUST_STARS);
    for (var k = 0u; k < count; k += 1u) {
        let s = dust.stars[k];
        let from_star = p - s.pos_box;
        let r2 = max(dot(from_star, from_star), r_min * r_min);
        let len = length(from_star);
        // normalize_or_zero
        let cos_theta = select(0.0, dot(from_star / len, to_camera), len > 0.0);
        let irradiance = s.power / (4.0 * PI * r2);
        let tau = tau_at(k, p);
        sum += irradiance * (exp(-tau) * henyey_greenstein(cos_theta, dust.anisotropy));
    }
    return sum;
}

// The emission's trilinear field at its lattice position g (the level drawn).
fn emission_at(g: vec3<f32>) -> vec3<f32> {
    let f = footprint(g);
    return trilinear(load_corners(f.i0, f.i1), f.f);
}

// The radiance a dusty march gathers (unscaled by intensity), the transmittance of its
// whole span, and what it did (`DustCounts`: x steps taken, y of them with κ > 0 at a
// sample, z texel loads; w 0).
struct DustRay {
    radiance: vec3<f32>,
    transmittance: f32,
    counts: vec4<u32>,
}

// The march's ray in the two lattices (`DustMarch`): the span's start s0, the emission's
// and the dust's lattice rays, and the ray's spans inside their occupied boxes.
struct DustMarch {
    origin: vec3<f32>,
    dir: vec3<f32>,
    s0: f32,
    g0_e: vec3<f32>,
    dg_e: vec3<f32>,
    g0_d: vec3<f32>,
    dg_d: vec3<f32>,
    e: vec2<f32>,
    d: vec2<f32>,
}

// One sample of the march: κ and the source c + a·κ·starlight.
struct DustSample {
    kappa: f32,
    source: vec3<f32>,
    loads: u32,
}

// Half the distance between the two Gauss–Legendre nodes of a unit step, 1 / (2√3).
const GAUSS_HALF_GAP: f32 = 0.28867513;
const SQRT_3: f32 = 1.7320508;
const TWO_BY_SQRT_3: f32 = 1.1547005;
const ONE_12TH: f32 = 0.083333336;
const ONE_480TH: f32 = 0.0020833334;
const HALF_SQRT_3: f32 = 0.8660254;
const ONE_6TH: f32 = 0.16666667;
const ONE_40TH: f32 = 0.025;
const ONE_180TH: f32 = 0.0055555555;
// Below this optical depth per step `exact`'s source-slope moment is its series.
const THIN_MOMENT: f32 = 0.1;

// fn dust_sample: κ and the source at ray offset `s` from the span's start; a sample
// outside one of the occupied spans skips that field's loads (it is 0 there).
fn dust_sample(m: DustMarch, s_rel: f32) -> DustSample {
    let s = m.s0 + s_rel;
    let p = m.origin + m.dir * s;
    let in_d = s >= m.d.x && s <= m.d.y;
    let in_e = s >= m.e.x && s <= m.e.y;
    var kappa = 0.0;
    if in_d {
        kappa = kappa_at(m.g0_d + s * m.dg_d);
    }
    var c = vec3<f32>(0.0);
    if in_e {
        c = emission_at(m.g0_e + s * m.dg_e);
    }
    var light = vec3<f32>(0.0);
    if kappa > 0.0 {
        light = starlight(p, -m.dir) * (dust.albedo * kappa);
    }
    let lit = select(0u, min(dust.star_count, MAX_DUST_STARS), kappa > 0.0);
    return DustSample(kappa, c + light, 8u * (u32(in_d) + u32(in_e) + lit));
}

// fn uniform_step: a step of length h and uniform extinction κ: its weight
// (1 − e^{−κh})/κ (h where κh is tiny) and its transmittance e^{−κh}.
fn uniform_step(kappa: f32, h: f32) -> vec2<f32> {
    let tau_step = kappa * h;
    let thin = tau_step < THIN_STEP;
    let through_thick = exp(-tau_step);
    let weight = select((1.0 - through_thick) / max(kappa, 1.0e-30), h * (1.0 - 0.5 * tau_step), thin);
    let through = select(through_thick, 1.0 - tau_step, thin);
    return vec2<f32>(weight, through);
}

// fn slope_moment: √3/h · ∫₀ʰ (t − h/2) e^{−κt} dt, the weight of the source's node
// difference in `exact`'s step.
fn slope_moment(kappa: f32, h: f32) -> f32 {
    let x = kappa * h;
    let series = -SQRT_3 * h * exp(-0.5 * x) * x * (ONE_12TH + x * x * ONE_480TH);
    let through = exp(-x);
    let closed = SQRT_3 * ((1.0 - through) - 0.5 * x * (1.0 + through)) / max(kappa * x, 1.0e-30);
    return select(closed, series, x < THIN_MOMENT);
}

// What one step gives: its light (at transmittance 1 at its start), its transmittance,
// whether κ > 0 at a sample, and its loads.
struct DustStep {
    light: vec3<f32>,
    through: f32,
    dusty: bool,
    loads: u32,
}

// fn bend_moment: (√3/2)/h · ∫₀ʰ t(h − t) e^{−κt} dt, the weight of κ's node difference in
// `exact`'s step (a linear κ's optical depth within the step falls short of κ̄t).
fn bend_moment(kappa: f32, h: f32) -> f32 {
    let x = kappa * h;
    let series = HALF_SQRT_3 * h * h * (ONE_6TH - x * (ONE_12TH - x * (ONE_40TH - x * ONE_180TH)));
    let through = exp(-x);
    let closed = HALF_SQRT_3 * ((x - 2.0) + (x + 2.0) * through) / max(kappa * kappa * x, 1.0e-30);
    return select(closed, series, x < THIN_MOMENT);
}

// fn exact_step: `exact`'s step [a, a + h]: κ and the source at its two Gauss–Legendre
// nodes; the step passes e^{−κ̄h} (κ̄ the nodes' mean), and its light is the source linear
// through the nodes (its slope limited so that it stays ≥ 0 over the step) integrated
// exactly against e^{−κ̄t}, plus the first-order term of κ's slope within the step
// (limited to half the step's weight).
fn exact_step(m: DustMarch, a: f32, h: f32) -> DustStep {
    let near = dust_sample(m, a + (0.5 - GAUSS_HALF_GAP) * h);
    let far = dust_sample(m, a + (0.5 + GAUSS_HALF_GAP) * h);
    let kappa = 0.5 * (near.kappa + far.kappa);
    let w = uniform_step(kappa, h);
    let mean = 0.5 * (near.source + far.source);
    let limit = mean * TWO_BY_SQRT_3;
    let diff = clamp(far.source - near.source, -limit, limit);
    let bend = clamp((far.kappa - near.kappa) * bend_moment(kappa, h), -0.5 * w.x, 0.5 * w.x);
    let light = mean * (w.x + bend) + diff * slope_moment(kappa, h);
    return DustStep(light, w.y, near.kappa > 0.0 || far.kappa > 0.0, near.loads + far.loads);
}

// fn march_dusty: the ray from box point `origin` along unit `dir`, by the pipeline's
// METHOD (src/dust/scatter.rs documents each): the span L has n = ⌈L / Δ⌉ steps (capped;
// a longer span takes longer steps), `riemann` and `riemann-last` of Δ sampled at their
// starts, `midpoint` and `exact` of L / n sampled at their middles or their two
// Gauss–Legendre nodes. With SKIP_EMPTY only the steps near the hull of the emission's and
// the dust's occupied boxes are taken: outside both the emission and κ are 0, so a skipped
// step adds nothing and passes all light, and the sum is the full march's; within them a
// sample outside one of the boxes skips that box's loads (κ's box has a voxel of margin
// beyond its support, so rounding at its faces meets only zeros).
fn march_dusty(origin: vec3<f32>, dir: vec3<f32>) -> DustRay {
    let clear = DustRay(vec3<f32>(0.0), 1.0, vec4<u32>(0u));
    let span = intersect_box(origin, dir, dust.half_extent);
    if !(span.y > span.x) {
        return clear;
    }
    let vpu_e = nebula.voxels_per_unit;
    var m = DustMarch(
        origin,
        dir,
        span.x,
        origin * vpu_e + 0.5 * (vec3<f32>(nebula.dims) - vec3<f32>(1.0)),
        dir * vpu_e,
        origin * dust.voxels_per_unit + 0.5 * (vec3<f32>(dust.dims) - vec3<f32>(1.0)),
        dir * dust.voxels_per_unit,
        vec2<f32>(-BIG, BIG),
        vec2<f32>(-BIG, BIG),
    );
    // NaN fails both comparisons: only finite rays march ("Runtime checks" above).
    if !(all(abs(m.g0_e) < vec3<f32>(BIG)) && all(abs(m.dg_e) < vec3<f32>(BIG))
        && all(abs(m.g0_d) < vec3<f32>(BIG)) && all(abs(m.dg_d) < vec3<f32>(BIG))) {
        return clear;
    }
    let span_len = span.y - span.x;
    // n = ⌈L/Δ⌉ settled by multiplication: the number of k with kΔ < L, whatever the last
    // bit of the division.
    var steps = clamp(ceil(span_len / nebula.step), 1.0, 2.0 * f32(MAX_DUST_SAMPLES));
    steps -= select(0.0, 1.0, (steps - 1.0) * nebula.step >= span_len);
    steps += select(0.0, 1.0, steps * nebula.step < span_len);
    let n = u32(clamp(steps, 1.0, f32(MAX_DUST_SAMPLES)));
    let ds = span_len / f32(n);
    let riemann = METHOD == METHOD_RIEMANN || METHOD == METHOD_RIEMANN_LAST;
    let pitch = select(ds, max(nebula.step, ds), riemann);
    let offset = select(0.0, 0.5, METHOD == METHOD_MIDPOINT);
    var first = 0u;
    var last = n;
    if SKIP_EMPTY {
        m.e = intersect_range(m.g0_e, m.dg_e, occupied_box.lo, occupied_box.hi);
        m.d = intersect_range(m.g0_d, m.dg_d, dust.occupied_lo, dust.occupied_hi);
        let e_some = m.e.y >= m.e.x;
        let d_some = m.d.y >= m.d.x;
        let lo = select(select(BIG, m.d.x, d_some), select(m.e.x, min(m.e.x, m.d.x), d_some), e_some);
        let hi = select(select(-BIG, m.d.y, d_some), select(m.e.y, max(m.e.y, m.d.y), d_some), e_some);
        if hi < lo {
            return clear;
        }
        // Step k's samples lie in [k, k + 1]·pitch; one step of margin each side, counted
        // from the steps' centres (a box face on a step boundary would make the floor or
        // ceil depend on the division's last bit).
        first = u32(clamp(floor((lo - span.x) / pitch - 0.5) - 1.0, 0.0, f32(n)));
        last = u32(clamp(ceil((hi - span.x) / pitch - 0.5) + 2.0, 0.0, f32(n)));
    }
    var ray = clear;
    for (var k = first; k < last; k += 1u) {
        let a = f32(k) * pitch;
        var st: DustStep;
        if METHOD == METHOD_EXACT {
            st = exact_step(m, a, pitch);
            ray.radiance += st.light * ray.transmittance;
        } else {
            let h = select(pitch, min(a + pitch, span_len) - a, METHOD == METHOD_RIEMANN_LAST);
            let x = dust_sample(m, (f32(k) + offset) * pitch);
            let w = uniform_step(x.kappa, h);
            ray.radiance += x.source * (ray.transmittance * w.x);
            st = DustStep(vec3<f32>(0.0), w.y, x.kappa > 0.0, x.loads);
        }
        ray.transmittance *= st.through;
        ray.counts += vec4<u32>(1u, u32(st.dusty), st.loads, 0u);
        if EARLY_EXIT && (ray.transmittance < DUST_OPAQUE || saturated(ray.radiance)) {
            break;
        }
    }
    return ray;
}

// The dusty pipelines' fragment: premultiplied over (blend One, OneMinusSrcAlpha), so what
// is already in the frame behind the nebula is multiplied by its transmittance T and its
// own light added: dst·T + src. Alpha carries 1 − T.
@fragment
fn fs_dusty(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let dir = normalize((nebula.box_from_view * vec4<f32>(view_dir(frag.xy), 0.0)).xyz);
    let ray = march_dusty(nebula.camera_box, dir);
    let c = ray.radiance * nebula.intensity;
    return vec4<f32>(min(c, vec3<f32>(1.0)), 1.0 - ray.transmittance);
}

// `fs_dusty`, and the pixel's record into `ray_stats` (group 1, beside the dust's group 2),
// as `fs_stats` writes it: the intensity-scaled sum, then `DustRay::counts` as evaluated
// (steps), nonzero (steps with κ > 0) and loads; bricks 0. The debug output behind
// `VolumeRenderer::ray_stats` for a dusty draw.
@fragment
fn fs_dusty_stats(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let dir = normalize((nebula.box_from_view * vec4<f32>(view_dir(frag.xy), 0.0)).xyz);
    let ray = march_dusty(nebula.camera_box, dir);
    let c = ray.radiance * nebula.intensity;
    let px = vec2<u32>(frag.xy);
    let index = min(px.y * u32(nebula.viewport_px.x) + px.x, arrayLength(&ray_stats) - 1u);
    ray_stats[index] = RayStats(c, ray.counts.x, ray.counts.y, ray.counts.z, 0u);
    return vec4<f32>(min(c, vec3<f32>(1.0)), 1.0 - ray.transmittance);
}
