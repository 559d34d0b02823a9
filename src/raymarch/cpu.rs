//! The CPU reference raymarcher: a port of `shaders/raymarch.wgsl`, function by function
//! and in `f32`, fed the same [`NebulaUniforms`]. It is the first reference for every GPU
//! test and is what `nebulon shot --cpu` renders. Keep the two in step: a change to one
//! function in the shader is the same change here. Where the shader computes a value and
//! discards it (it has no branch around work), this port may skip computing it; the values
//! kept are the same. [`shade_pixel_counted`] also reports what a ray's march did
//! ([`RayCounts`]), for `nebulon bench render`.

use std::cell::Cell;

use glam::{IVec3, Mat4, UVec3, Vec3};
use rayon::prelude::*;

use super::gpu_data::{
    BIG, FLAG_EARLY_EXIT, FLAG_SKIP_EMPTY, METHOD_EXACT, METHOD_MIDPOINT, METHOD_RIEMANN,
    NebulaUniforms, NebulaView, OccupiedUniforms, PARALLEL_EPS,
};
use crate::view::Pass;
use crate::volume::occupancy::{Occupancy, octant};

/// A volume as the shader sees it: RGB bytes (x fastest) and its occupancy bricks.
#[derive(Clone, Debug)]
pub struct CpuVolume {
    pub dims: [u32; 3],
    pub voxels: Vec<u8>,
    pub occupancy: Occupancy,
    /// The occupied bricks' box, as the GPU volume's second uniform block holds it.
    pub occupied: OccupiedUniforms,
}

impl CpuVolume {
    pub fn new(dims: [u32; 3], voxels: Vec<u8>) -> Self {
        assert_eq!(
            voxels.len(),
            3 * dims[0] as usize * dims[1] as usize * dims[2] as usize,
            "voxel count does not match the dimensions"
        );
        let occupancy = Occupancy::from_rgb(dims, &voxels);
        let occupied = OccupiedUniforms::new(&occupancy);
        Self {
            dims,
            voxels,
            occupancy,
            occupied,
        }
    }

    /// The shader's `textureLoad(volume, i, 0)`. It runs without wgpu's bounds checks
    /// ("Runtime checks" in shaders/raymarch.wgsl), so the port checks each load instead.
    fn voxel(&self, i: [i32; 3]) -> Vec3 {
        assert!(
            (0..3).all(|a| (0..self.dims[a] as i32).contains(&i[a])),
            "voxel load {i:?} outside the volume {:?}",
            self.dims
        );
        let [w, h, _] = self.dims;
        let idx = 3 * (i[0] as usize + w as usize * (i[1] as usize + h as usize * i[2] as usize));
        // Rgba8Unorm textureLoad returns v / 255.
        Vec3::new(
            self.voxels[idx] as f32 / 255.0,
            self.voxels[idx + 1] as f32 / 255.0,
            self.voxels[idx + 2] as f32 / 255.0,
        )
    }
}

/// What one ray's march did, counted by the CPU reference walking exactly the shader's
/// loop (`nebulon bench render` reports these beside the GPU's frame times).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Field evaluations (fixed step: samples; exact: cells integrated).
    pub evaluated: u64,
    /// Of those, the ones where the field (exact: any corner of the cell) is non-zero.
    pub nonzero: u64,
    /// Voxel loads (textureLoad of the volume).
    pub loads: u64,
    /// Occupancy lookups (bricks visited).
    pub bricks: u64,
}

impl std::ops::AddAssign for RayCounts {
    fn add_assign(&mut self, o: Self) {
        self.evaluated += o.evaluated;
        self.nonzero += o.nonzero;
        self.loads += o.loads;
        self.bricks += o.bricks;
    }
}

/// The shader's uniforms, unpacked once.
struct Uniforms<'a> {
    u: &'a NebulaUniforms,
    vol: &'a CpuVolume,
    dims: UVec3,
    counts: Cell<RayCounts>,
}

fn mix(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    a * (1.0 - t) + b * t
}

/// Lattice points (or cells) per loop iteration, as the shader writes them out.
const GROUP: u32 = 4;

// struct StepRay, Steps, ExactRay, Exact (see the shader)
struct StepRay {
    g0: Vec3,
    dg: Vec3,
    s0: f32,
    length: f32,
    last: f32,
}

#[derive(Clone, Copy)]
struct Steps {
    sum: Vec3,
    samples: u32,
    live: bool,
}

struct ExactRay {
    g0: Vec3,
    dg: Vec3,
    inv_dg: Vec3,
    s1: f32,
    dir: Vec3,
    negative: glam::BVec3,
    ahead: Vec3,
}

impl ExactRay {
    // (integrate_exact's ray setup)
    fn new(g0: Vec3, dg: Vec3, inv_dg: Vec3, s1: f32) -> Self {
        let dir = dg.signum() * Vec3::select(dg.cmpeq(Vec3::ZERO), Vec3::ZERO, Vec3::ONE);
        Self {
            g0,
            dg,
            inv_dg,
            s1,
            dir,
            negative: dir.cmplt(Vec3::ZERO),
            ahead: dir.max(Vec3::ZERO),
        }
    }

    /// The walk's state entering the cell at `g0 + s0·dg`.
    fn start(&self, s0: f32) -> Exact {
        let cell = (self.g0 + s0 * self.dg).floor();
        Exact {
            cell,
            s: s0,
            t_max: self.plane_ahead(cell),
            sum: Vec3::ZERO,
            cells: 0,
            live: true,
            axis: 0,
        }
    }

    // fn plane_ahead
    fn plane_ahead(&self, cell: Vec3) -> Vec3 {
        Vec3::select(
            self.inv_dg.cmpeq(Vec3::ZERO),
            Vec3::splat(BIG),
            (cell + self.ahead - self.g0) * self.inv_dg,
        )
    }
}

/// One cell's piece of the ray (the shader's `Piece`).
#[derive(Clone, Copy)]
struct Piece {
    cell: Vec3,
    mid: f32,
    half: f32,
    take: bool,
}

#[derive(Clone, Copy)]
struct Exact {
    cell: Vec3,
    s: f32,
    t_max: Vec3,
    sum: Vec3,
    cells: u32,
    live: bool,
    axis: usize,
}

/// The per-ray constants of `brick_exit` (the shader's `brick_walk`).
#[derive(Clone, Copy)]
struct BrickWalk {
    inv_b: Vec3,
    ahead: Vec3,
    octant: usize,
}

/// Corner k of a cell (bit 0, 1, 2 of k: far side along x, y, z) from its near and far
/// corner.
fn corner(k: usize, n: IVec3, f: IVec3) -> IVec3 {
    let pick = |a: usize| if k & (1 << a) != 0 { f[a] } else { n[a] };
    IVec3::new(pick(0), pick(1), pick(2))
}

impl<'a> Uniforms<'a> {
    fn new(u: &'a NebulaUniforms, vol: &'a CpuVolume) -> Self {
        Self {
            u,
            vol,
            dims: UVec3::from_array(vol.dims),
            counts: Cell::new(RayCounts::default()),
        }
    }

    // fn view_dir
    fn view_dir(&self, pixel: [f32; 2]) -> Vec3 {
        let u = self.u;
        let x = (2.0 * pixel[0] / u.viewport_px[0] - 1.0) * u.tan_half_fov * u.aspect;
        let y = (1.0 - 2.0 * pixel[1] / u.viewport_px[1]) * u.tan_half_fov;
        Vec3::new(x, y, -1.0).normalize()
    }

    fn count(&self, f: impl FnOnce(&mut RayCounts)) {
        let mut c = self.counts.get();
        f(&mut c);
        self.counts.set(c);
    }

    // fn voxel
    fn voxel(&self, i: IVec3) -> Vec3 {
        self.count(|c| c.loads += 1);
        self.vol.voxel(i.to_array())
    }

    // fn footprint: the cell's lower and upper corner, and g's position in the cell
    fn footprint(&self, g: Vec3) -> ([IVec3; 2], Vec3) {
        let hi = (self.dims - UVec3::ONE).as_vec3();
        let gc = g.clamp(Vec3::ZERO, hi);
        let base = gc.floor();
        let i0 = base.as_ivec3();
        ([i0, (i0 + 1).min(self.dims.as_ivec3() - 1)], gc - base)
    }

    // fn brick_exit
    fn brick_exit(&self, g: Vec3, walk: BrickWalk) -> [f32; 2] {
        self.count(|c| c.bricks += 1);
        let brick_size = self.u.brick as f32;
        let per_brick = 1.0 / brick_size;
        let hi = (self.dims - UVec3::ONE).as_vec3();
        let brick = (g.clamp(Vec3::ZERO, hi) * per_brick).floor();
        let index = brick.as_ivec3();
        let bricks = self.vol.occupancy.bricks;
        assert!(
            (0..3).all(|a| (0..bricks[a] as i32).contains(&index[a])),
            "occupancy load {index:?} outside the grid {bricks:?}"
        );
        let brick_index = index.as_uvec3().to_array();
        let leap = u32::from(self.vol.occupancy.leap_at(brick_index, walk.octant));
        let reach = (leap.max(1) - 1) as f32;
        let out = Vec3::select(
            walk.ahead.cmpgt(Vec3::ZERO),
            Vec3::splat(reach),
            Vec3::splat(-reach),
        );
        let t = ((brick + out) * brick_size + walk.ahead - g) * walk.inv_b;
        let exit = t.x.min(t.y).min(t.z);
        [exit.max(0.0), if leap == 0 { 1.0 } else { 0.0 }]
    }

    // fn brick_walk
    fn brick_walk(&self, dg: Vec3) -> BrickWalk {
        let inv_b = Vec3::select(
            dg.abs().cmplt(Vec3::splat(PARALLEL_EPS)),
            Vec3::splat(BIG),
            Vec3::ONE / dg,
        );
        let plus = inv_b.cmpgt(Vec3::ZERO);
        let ahead = Vec3::select(plus, Vec3::splat(self.u.brick as f32), Vec3::ZERO);
        BrickWalk {
            inv_b,
            ahead,
            octant: octant([plus.x, plus.y, plus.z]),
        }
    }

    fn saturated(&self, sum: Vec3) -> bool {
        (sum * self.u.intensity).cmpge(Vec3::ONE).all()
    }

    // fn lattice
    fn lattice(&self, k: u32, length: f32) -> [f32; 3] {
        let step = self.u.step;
        let a = k as f32 * step;
        let b = (a + step).min(length);
        let method = self.u.method;
        let s = if method == METHOD_MIDPOINT {
            0.5 * (a + b)
        } else {
            a
        };
        let weight = if method == METHOD_RIEMANN {
            step
        } else {
            b - a
        };
        [a, s, weight]
    }

    // fn take_points: the same values as the shader's; it orders the 32 loads corner by
    // corner across the four points, which changes no value.
    fn take_points(&self, ray: &StepRay, st: Steps, k: u32) -> Steps {
        let mut st = st;
        for u in 0..GROUP {
            let [a, s, weight] = self.lattice(k + u, ray.length);
            let live =
                st.live && a < ray.length && s <= ray.last && st.samples < self.u.max_samples;
            let (corners, w) = self.footprint(ray.g0 + (ray.s0 + s) * ray.dg);
            let f = trilinear(&self.load_corners(corners), w);
            if live {
                self.count(|c| {
                    c.evaluated += 1;
                    c.nonzero += u64::from(f != Vec3::ZERO);
                });
            }
            st = Steps {
                sum: st.sum + f * if live { weight } else { 0.0 },
                samples: st.samples + u32::from(live),
                live,
            };
        }
        st
    }

    // fn integrate_steps
    fn integrate_steps(&self, g0: Vec3, dg: Vec3, s0: f32, s1: f32, m0: f32, m1: f32) -> Vec3 {
        let step = self.u.step;
        let ray = StepRay {
            g0,
            dg,
            s0,
            length: s1 - s0,
            last: m1 - s0,
        };
        let offset = if self.u.method == METHOD_MIDPOINT {
            0.5 * step
        } else {
            0.0
        };
        let walk = self.brick_walk(dg);
        let mut st = Steps {
            sum: Vec3::ZERO,
            samples: 0,
            live: true,
        };
        let mut k = (((m0 - s0 - offset) / step).floor() - 1.0).clamp(0.0, 4.0e9) as u32;
        loop {
            let [a, s, _] = self.lattice(k, ray.length);
            if a >= ray.length || s > ray.last || st.samples >= self.u.max_samples {
                break;
            }
            if self.skip_empty() {
                loop {
                    let [a, s, _] = self.lattice(k, ray.length);
                    let brick = self.brick_exit(g0 + (s0 + s) * dg, walk);
                    if brick[1] != 0.0
                        || a >= ray.length
                        || s > ray.last
                        || st.samples >= self.u.max_samples
                    {
                        break;
                    }
                    let k_exit = ((s + brick[0] - offset) / step).floor().clamp(0.0, 4.0e9) as u32;
                    k = (k + 1).max(k_exit.saturating_add(1));
                    st.samples += 1;
                }
            }
            st = self.take_points(&ray, st, k);
            k += GROUP;
            if !st.live || (self.early_exit() && self.saturated(st.sum)) {
                break;
            }
        }
        st.sum
    }

    fn skip_empty(&self) -> bool {
        self.u.flags & FLAG_SKIP_EMPTY != 0
    }

    fn early_exit(&self) -> bool {
        self.u.flags & FLAG_EARLY_EXIT != 0
    }

    // fn near_far
    fn near_far(&self, ray: &ExactRay, cell: Vec3) -> [IVec3; 2] {
        let hi = self.dims.as_ivec3() - 1;
        let ci = cell.as_ivec3();
        let near = IVec3::select(ray.negative, IVec3::ONE, IVec3::ZERO);
        [
            (ci + near).clamp(IVec3::ZERO, hi),
            (ci + IVec3::ONE - near).clamp(IVec3::ZERO, hi),
        ]
    }

    // fn load_corners (c[bits]: bit 0, 1, 2 = far side along x, y, z)
    fn load_corners(&self, [n, f]: [IVec3; 2]) -> [Vec3; 8] {
        std::array::from_fn(|k| self.voxel(corner(k, n, f)))
    }

    // fn shift_corners, with the loads of the far face (`face_corner`) folded in: the face
    // shared with the cell left through `axis` is kept, the 4 corners on the far side of
    // `axis` are loaded. Corner k is on the far side of `axis` when bit `axis` of k is set;
    // otherwise it was corner k | (1 << axis) of the old cell. (The shader loads the far
    // faces of a group's cells first, corner by corner across the cells; no value changes.)
    fn shift_corners(&self, c: &[Vec3; 8], axis: usize, [n, f]: [IVec3; 2]) -> [Vec3; 8] {
        std::array::from_fn(|k| {
            if k & (1 << axis) != 0 {
                self.voxel(corner(k, n, f))
            } else {
                c[k | (1 << axis)]
            }
        })
    }

    // fn step_cell
    fn step_cell(&self, ray: &ExactRay, w: Exact) -> (Exact, Piece) {
        let live = w.live && w.s < ray.s1 && w.cells < self.u.max_samples;
        let s_next = w.t_max.x.min(w.t_max.y).min(w.t_max.z);
        let axis = if w.t_max.x == s_next {
            0
        } else if w.t_max.y == s_next {
            1
        } else {
            2
        };
        let s_end = s_next.min(ray.s1);
        let half = 0.5 * (s_end - w.s);
        let take = live && s_end > w.s;
        let mut cell = w.cell;
        cell[axis] += ray.dir[axis];
        let mut t_max = w.t_max;
        t_max[axis] = ray.plane_ahead(cell)[axis];
        let next = Exact {
            cell,
            s: if take { s_end } else { w.s },
            t_max,
            sum: w.sum,
            cells: w.cells + u32::from(live),
            live,
            axis,
        };
        let piece = Piece {
            cell: w.cell,
            mid: w.s + half,
            half,
            take,
        };
        (next, piece)
    }

    // fn integrate_piece
    fn integrate_piece(&self, ray: &ExactRay, p: Piece, c: &[Vec3; 8]) -> Vec3 {
        if !p.take {
            return Vec3::ZERO;
        }
        let node = 0.577_350_26_f32;
        let la = ray.g0 + (p.mid - node * p.half) * ray.dg - p.cell;
        let lb = ray.g0 + (p.mid + node * p.half) * ray.dg - p.cell;
        let f = trilinear_pair(
            c,
            Vec3::select(ray.negative, Vec3::ONE - la, la),
            Vec3::select(ray.negative, Vec3::ONE - lb, lb),
        );
        self.count(|k| {
            k.evaluated += 1;
            k.nonzero += u64::from(c.iter().any(|&v| v != Vec3::ZERO));
        });
        p.half * f
    }

    // fn integrate_exact
    fn integrate_exact(&self, g0: Vec3, dg: Vec3, inv_dg: Vec3, s0: f32, s1: f32) -> Vec3 {
        let ray = ExactRay::new(g0, dg, inv_dg, s1);
        let walk = self.brick_walk(dg);
        let mut w = ray.start(s0);
        loop {
            if w.s >= s1 || w.cells >= self.u.max_samples {
                break;
            }
            if self.skip_empty() {
                let s_end = w.t_max.x.min(w.t_max.y).min(w.t_max.z).min(s1);
                let mid = 0.5 * (w.s + s_end);
                let brick = self.brick_exit(g0 + mid * dg, walk);
                let s_exit = mid + brick[0];
                if s_end > w.s && brick[1] == 0.0 && s_exit > s_end {
                    w.s = s_exit.min(s1);
                    w.cell = (g0 + w.s * dg).floor();
                    w.t_max = ray.plane_ahead(w.cell);
                    w.cells += 1;
                }
            }
            let mut c = self.load_corners(self.near_far(&ray, w.cell));
            for u in 0..GROUP {
                let (next, piece) = self.step_cell(&ray, w);
                w.sum += self.integrate_piece(&ray, piece, &c);
                w = Exact { sum: w.sum, ..next };
                if u + 1 < GROUP {
                    c = self.shift_corners(&c, w.axis, self.near_far(&ray, w.cell));
                }
            }
            if !w.live || (self.early_exit() && self.saturated(w.sum)) {
                break;
            }
        }
        w.sum
    }

    // fn integrate
    fn integrate(&self, origin: Vec3, dir: Vec3) -> Vec3 {
        let span = intersect_box(origin, dir, Vec3::from_array(self.u.half_extent));
        if span[1] <= span[0] {
            return Vec3::ZERO;
        }
        let vpu = self.u.voxels_per_unit;
        let g0 = origin * vpu + 0.5 * (self.dims.as_vec3() - Vec3::ONE);
        let dg = dir * vpu;
        let finite = |v: Vec3| v.abs().cmplt(Vec3::splat(BIG)).all();
        if !(finite(g0) && finite(dg)) {
            return Vec3::ZERO;
        }
        let inv_dg = inv_dir(dg);
        let mut m = span;
        if self.skip_empty() {
            let occ = self.vol.occupied;
            let r = intersect_range(g0, dg, Vec3::from_array(occ.lo), Vec3::from_array(occ.hi));
            m = [span[0].max(r[0]), span[1].min(r[1])];
            if m[1] < m[0] {
                return Vec3::ZERO;
            }
        }
        let sum = if self.u.method == METHOD_EXACT {
            self.integrate_exact(g0, dg, inv_dg, m[0], m[1])
        } else {
            self.integrate_steps(g0, dg, span[0], span[1], m[0], m[1])
        };
        sum * self.u.intensity
    }
}

// fn slab
fn slab(o: f32, d: f32, h: f32) -> [f32; 2] {
    if d.abs() < PARALLEL_EPS {
        if o < -h || o > h {
            return [BIG, -BIG];
        }
        return [-BIG, BIG];
    }
    let t1 = (-h - o) / d;
    let t2 = (h - o) / d;
    [t1.min(t2), t1.max(t2)]
}

// fn trilinear (the corners as an array: c[bits], bit 0, 1, 2 = far along x, y, z)
fn trilinear(c: &[Vec3; 8], w: Vec3) -> Vec3 {
    let x00 = mix(c[0], c[1], w.x);
    let x10 = mix(c[2], c[3], w.x);
    let x01 = mix(c[4], c[5], w.x);
    let x11 = mix(c[6], c[7], w.x);
    mix(mix(x00, x10, w.y), mix(x01, x11, w.y), w.z)
}

// (integrate's inv_dg: 1 / dg per axis, 0 on an axis the ray runs parallel to)
fn inv_dir(dg: Vec3) -> Vec3 {
    Vec3::select(
        dg.abs().cmplt(Vec3::splat(PARALLEL_EPS)),
        Vec3::ZERO,
        Vec3::ONE / dg,
    )
}

// fn lerp
fn lerp(a: Vec3, d: Vec3, t: f32) -> Vec3 {
    Vec3::splat(t).mul_add(d, a)
}

// fn trilinear_pair (the corners as an array: c[bits], bit 0, 1, 2 = far along x, y, z)
fn trilinear_pair(c: &[Vec3; 8], wa: Vec3, wb: Vec3) -> Vec3 {
    let d00 = c[1] - c[0];
    let d10 = c[3] - c[2];
    let d01 = c[5] - c[4];
    let d11 = c[7] - c[6];
    let at = |w: Vec3| {
        let x00 = lerp(c[0], d00, w.x);
        let x10 = lerp(c[2], d10, w.x);
        let x01 = lerp(c[4], d01, w.x);
        let x11 = lerp(c[6], d11, w.x);
        let y0 = lerp(x00, x10 - x00, w.y);
        let y1 = lerp(x01, x11 - x01, w.y);
        lerp(y0, y1 - y0, w.z)
    };
    at(wa) + at(wb)
}

// fn range_slab
fn range_slab(o: f32, d: f32, lo: f32, hi: f32) -> [f32; 2] {
    if d.abs() < PARALLEL_EPS {
        if o < lo || o > hi {
            return [BIG, -BIG];
        }
        return [-BIG, BIG];
    }
    let t1 = (lo - o) / d;
    let t2 = (hi - o) / d;
    [t1.min(t2), t1.max(t2)]
}

// fn intersect_range
pub(crate) fn intersect_range(g0: Vec3, dg: Vec3, lo: Vec3, hi: Vec3) -> [f32; 2] {
    let x = range_slab(g0.x, dg.x, lo.x, hi.x);
    let y = range_slab(g0.y, dg.y, lo.y, hi.y);
    let z = range_slab(g0.z, dg.z, lo.z, hi.z);
    [x[0].max(y[0]).max(z[0]), x[1].min(y[1]).min(z[1])]
}

// fn intersect_box
/// The part of the ray in front of its origin and inside the box `[-h, h]`: `[s0, s1]`,
/// empty when `s1 <= s0`.
pub fn intersect_box(o: Vec3, d: Vec3, h: Vec3) -> [f32; 2] {
    let x = slab(o.x, d.x, h.x);
    let y = slab(o.y, d.y, h.y);
    let z = slab(o.z, d.z, h.z);
    let t_near = x[0].max(y[0]).max(z[0].max(0.0));
    let t_far = x[1].min(y[1]).min(z[1]);
    [t_near, t_far]
}

/// The intensity-scaled, unclamped emission of one pixel (centre at `pixel`, in framebuffer
/// coordinates: (i + 0.5, j + 0.5)), as `fs_main` computes it before the clamp.
pub fn shade_pixel(view: &NebulaView, volume: &CpuVolume, pixel: [f32; 2]) -> Vec3 {
    shade_pixel_counted(view, volume, pixel).0
}

/// [`shade_pixel`] and what its ray's march did.
pub fn shade_pixel_counted(
    view: &NebulaView,
    volume: &CpuVolume,
    pixel: [f32; 2],
) -> (Vec3, RayCounts) {
    let u = Uniforms::new(&view.uniforms, volume);
    if view.pass == Pass::Front && view.camera_in_raster_box {
        // From inside no face of the rasterized box faces the camera: the front pass
        // draws nothing.
        return (Vec3::ZERO, RayCounts::default());
    }
    let box_from_view = Mat4::from_cols_array_2d(&view.uniforms.box_from_view);
    let dir = box_from_view
        .mul_vec4(u.view_dir(pixel).extend(0.0))
        .truncate()
        .normalize();
    let c = u.integrate(Vec3::from_array(view.uniforms.camera_box), dir);
    (c, u.counts.get())
}

/// Renders the sum of several nebulae into linear RGB `f32` (unclamped), row-major from
/// the top, on all cores.
pub fn render_linear(size: [u32; 2], draws: &[(NebulaView, &CpuVolume)]) -> Vec<Vec3> {
    let (w, h) = (size[0] as usize, size[1] as usize);
    let mut out = vec![Vec3::ZERO; w * h];
    out.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(j, row)| {
            for (i, px) in row.iter_mut().enumerate() {
                let centre = [i as f32 + 0.5, j as f32 + 0.5];
                for (view, vol) in draws {
                    *px += shade_pixel(view, vol, centre).min(Vec3::ONE);
                }
            }
        });
    out
}

/// Renders into RGBA bytes exactly as the GPU target stores them (SPEC §3: clamp, then
/// `round(255·x)`, no sRGB transfer).
pub fn render_rgba8(size: [u32; 2], draws: &[(NebulaView, &CpuVolume)]) -> image::RgbaImage {
    let linear = render_linear(size, draws);
    let mut img = image::RgbaImage::new(size[0], size[1]);
    for (px, c) in img.pixels_mut().zip(linear) {
        *px = crate::view::pixel::rgba8(c.to_array());
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raymarch::gpu_data::METHOD_RIEMANN_LAST;
    use crate::volume::occupancy::BRICK;

    /// The shader runs without wgpu's runtime checks ("Runtime checks" in
    /// shaders/raymarch.wgsl): its own clamps must keep every load in range. This port
    /// asserts that on each load, so rays that reach every edge case of the walks — along
    /// faces, edges and diagonals, from corners, inside, parallel to an axis, through
    /// volumes of one voxel and of sizes that are no multiple of a brick — must not panic.
    /// The exact walk keeps the face a cell shares with the one before and loads only the
    /// other 4 corners: along rays in every octant, through the volume's edges, where the
    /// clamped corners coincide, the corners it holds are always the 8 a full load of the
    /// cell gives.
    #[test]
    fn the_corners_kept_across_a_face_are_the_new_cells_corners() {
        let dims = [9, 7, 11];
        let n = (dims[0] * dims[1] * dims[2]) as usize;
        let mut seed = 12_345u32;
        let voxels: Vec<u8> = (0..3 * n)
            .map(|_| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (seed >> 24) as u8
            })
            .collect();
        let vol = CpuVolume::new(dims, voxels);
        let uniforms = NebulaUniforms {
            dims,
            max_samples: 32_768,
            brick: BRICK,
            ..bytemuck::Zeroable::zeroed()
        };
        let u = Uniforms::new(&uniforms, &vol);
        let mut steps = 0;
        for d in [
            [1.0, 0.3, 0.2],
            [-0.4, 1.0, 0.7],
            [0.2, -0.5, -1.0],
            [-1.0, -1.0, 1.0],
            [0.0, 0.6, -1.0],
            [1.0, 0.0, 0.0],
        ] {
            let dg = Vec3::from_array(d).normalize() * 3.0;
            let inv_dg = inv_dir(dg);
            for g0 in [
                Vec3::new(-0.5, -0.5, -0.5),
                Vec3::new(4.2, 3.1, 5.3),
                Vec3::new(8.4, 0.2, 10.4),
            ] {
                let ray = ExactRay::new(g0, dg, inv_dg, 8.0);
                let mut w = ray.start(0.0);
                let mut c = u.load_corners(u.near_far(&ray, w.cell));
                for _ in 0..24 {
                    w = u.step_cell(&ray, w).0;
                    c = u.shift_corners(&c, w.axis, u.near_far(&ray, w.cell));
                    assert_eq!(
                        c,
                        u.load_corners(u.near_far(&ray, w.cell)),
                        "cell {} after axis {} along {dg} from {g0}",
                        w.cell,
                        w.axis
                    );
                    steps += 1;
                }
            }
        }
        assert_eq!(steps, 6 * 3 * 24);
    }

    /// The rays also check what the loads are for: skipping (and early exit, which these
    /// dim sums never trigger) leaves every ray's integral as it is without them, and the
    /// rays reach the emission (a share of them sums to non-zero, and with skipping on,
    /// lookups happen).
    #[test]
    fn every_load_stays_inside_the_volume_and_the_brick_grid() {
        let dims_cases = [[1, 1, 1], [9, 5, 13], [8, 8, 8], [17, 1, 3], [2, 16, 9]];
        for dims in dims_cases {
            // Emission in the first and the last voxel and one in the middle: occupied
            // bricks at both ends of the grid, empty ones between where there are any.
            let n = (dims[0] * dims[1] * dims[2]) as usize;
            let mut voxels = vec![0u8; 3 * n];
            for i in [0, n / 2, n - 1] {
                voxels[3 * i..3 * i + 3].copy_from_slice(&[200, 100, 50]);
            }
            let vol = CpuVolume::new(dims, voxels);
            let max_dim = *dims.iter().max().expect("three dims") as f32;
            let h = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) / max_dim * 0.5;
            let mut origins = Vec::new();
            for x in [-1.0, -0.5, 0.0, 0.3, 0.5, 1.0] {
                for y in [-1.0, -0.5, 0.0, 0.5, 1.0] {
                    for z in [-0.5, 0.0, 0.5, 1.0, 2.0] {
                        // Box units of h: ±1 on a face, beyond it outside.
                        origins.push(Vec3::new(x, y, z) * 2.0 * h);
                    }
                }
            }
            let mut dirs = vec![Vec3::X, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z];
            for d in [
                [1.0, 1.0, 1.0],
                [-1.0, 1.0, -1.0],
                [1.0, -0.5, 0.0],
                [0.3, 0.2, -1.0],
            ] {
                dirs.push(Vec3::from_array(d).normalize());
            }
            for method in [
                METHOD_RIEMANN,
                METHOD_RIEMANN_LAST,
                METHOD_MIDPOINT,
                METHOD_EXACT,
            ] {
                // The integrals without skipping, ray by ray, for the flags after it.
                let mut plain = Vec::new();
                for flags in [0, FLAG_SKIP_EMPTY, FLAG_SKIP_EMPTY | FLAG_EARLY_EXIT] {
                    let uniforms = NebulaUniforms {
                        voxels_per_unit: max_dim,
                        half_extent: h.to_array(),
                        step: 1.0 / max_dim,
                        dims,
                        max_samples: 32_768,
                        intensity: 1.0,
                        method,
                        flags,
                        brick: BRICK,
                        ..bytemuck::Zeroable::zeroed()
                    };
                    let u = Uniforms::new(&uniforms, &vol);
                    let mut ray = 0;
                    let mut lit = 0;
                    for &o in &origins {
                        for &d in &dirs {
                            // Aimed at the box's corners and centre as well as straight.
                            for aim in [d, (h - o).normalize_or(d), (-o).normalize_or(d)] {
                                let c = u.integrate(o, aim);
                                assert!(c.is_finite(), "{dims:?} from {o} along {aim}: {c}");
                                if flags == 0 {
                                    plain.push(c);
                                } else {
                                    let p = plain[ray];
                                    assert!(
                                        (c - p).abs().max_element()
                                            <= 1e-5 * p.max_element().max(1.0),
                                        "{dims:?} method {method} flags {flags} from {o} along \
                                         {aim}: {c} with skipping, {p} without"
                                    );
                                }
                                lit += usize::from(c != Vec3::ZERO);
                                ray += 1;
                            }
                        }
                    }
                    // A tenth of the rays at least meets the emission (1³: all that hit).
                    let counts = u.counts.get();
                    assert!(
                        lit * 10 >= ray && counts.nonzero > 0,
                        "{dims:?} method {method} flags {flags}: {lit} of {ray} rays lit, {counts:?}"
                    );
                    assert_eq!(
                        counts.bricks > 0,
                        flags & FLAG_SKIP_EMPTY != 0,
                        "{dims:?} method {method} flags {flags}: {counts:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn parallel_rays_on_a_face_stay_inside() {
        let h = Vec3::splat(0.5);
        // On the +x face, moving along y: inside the closed slab.
        let s = intersect_box(Vec3::new(0.5, -2.0, 0.0), Vec3::Y, h);
        assert_eq!(s, [1.5, 2.5]);
        // Just outside the face: a miss.
        let s = intersect_box(Vec3::new(0.5001, -2.0, 0.0), Vec3::Y, h);
        assert!(s[1] <= s[0]);
        // From a corner, along the diagonal inward.
        let d = Vec3::new(-1.0, -1.0, -1.0).normalize();
        let s = intersect_box(Vec3::splat(0.5), d, h);
        assert_eq!(s[0], 0.0);
        assert!((s[1] - 3f32.sqrt()).abs() < 1e-6);
    }
}
