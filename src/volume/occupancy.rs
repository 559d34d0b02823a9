//! The coarse occupancy grid for empty-space skipping: for every 4³ brick of voxels, the
//! maximum of every channel over the brick *plus a one-voxel apron*. The raymarcher reads a
//! brick of 0 as "the trilinear field is exactly zero wherever a sample in this brick can
//! look" (a sample at lattice position g reads voxels floor(g) and floor(g)+1), so skipping
//! it cannot change the image. Built in one streaming pass, slice by slice, while a volume
//! is uploaded.
//!
//! What the GPU reads is the *leap* grid derived from it ([`Occupancy::leap`]): per brick
//! and per octant of a ray's direction, 0 for a brick that holds emission, and for an empty
//! one its Chebyshev distance (in bricks, at most 255) to the nearest brick ahead in that
//! octant that does. The cube of bricks from the brick toward the octant, that distance − 1
//! wide beyond it, is empty too, so one lookup lets a ray leave a whole cube of empty
//! bricks, not only its own; and bricks behind the ray, which it never reaches, do not
//! shorten the leap.

/// Edge of an occupancy brick in voxels (the shader reads it from its uniforms). 4, not 8:
/// with leaps crossing wide empty regions from one lookup, the smaller brick keeps the walk
/// closer to where the field is non-zero (docs/numerics.md, "Brick size").
pub const BRICK: u32 = 4;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Occupancy {
    /// Bricks per axis: ceil(dims / BRICK).
    pub bricks: [u32; 3],
    /// Max channel value per brick, x fastest.
    pub data: Vec<u8>,
    /// Per brick, x fastest, and per octant (see [`octant`]): 0 when the brick holds
    /// emission, else its Chebyshev distance in bricks to the nearest brick that does among
    /// those ahead in the octant — b' with b'ₐ ≥ bₐ on each axis a the octant runs toward
    /// +a, b'ₐ ≤ bₐ on the others — 255 when that is farther or there is none. So the cube
    /// from b to b + (leap − 1) toward the octant on every axis is all empty: all that a ray
    /// of that octant passes from b until it leaves the cube.
    pub leap: Vec<[u8; OCTANTS]>,
}

/// Octants of a ray direction, one leap each.
pub const OCTANTS: usize = 8;

/// The octant of a direction: bit a set when it runs toward +a on axis a (or along the
/// axis's planes, where either side holds; the shader's `brick_walk` takes +).
pub fn octant(toward_plus: [bool; 3]) -> usize {
    (0..3).filter(|&a| toward_plus[a]).map(|a| 1 << a).sum()
}

impl Occupancy {
    /// The bricks of a whole RGB volume.
    pub fn from_rgb(dims: [u32; 3], voxels: &[u8]) -> Self {
        let mut builder = OccupancyBuilder::new(dims);
        let slice = dims[0] as usize * dims[1] as usize * 3;
        for (z, data) in voxels.chunks_exact(slice.max(1)).enumerate() {
            builder.add_slice(z as u32, data, 3);
        }
        builder.finish()
    }

    fn index(&self, brick: [u32; 3]) -> usize {
        let [bx, by, _] = self.bricks;
        (brick[0] + bx * (brick[1] + by * brick[2])) as usize
    }

    pub fn get(&self, brick: [u32; 3]) -> u8 {
        self.data[self.index(brick)]
    }

    /// The brick's [`Occupancy::leap`] toward `octant`.
    pub fn leap_at(&self, brick: [u32; 3], octant: usize) -> u8 {
        self.leap[self.index(brick)][octant]
    }

    /// The first and last brick index per axis over all bricks that hold emission, or
    /// `None` when none does.
    pub fn occupied_range(&self) -> Option<([u32; 3], [u32; 3])> {
        let [bx, by, _] = self.bricks;
        let mut range: Option<([u32; 3], [u32; 3])> = None;
        for (i, _) in self.data.iter().enumerate().filter(|(_, v)| **v != 0) {
            let i = i as u32;
            let b = [i % bx, (i / bx) % by, i / (bx * by)];
            let (lo, hi) = range.get_or_insert((b, b));
            for a in 0..3 {
                lo[a] = lo[a].min(b[a]);
                hi[a] = hi[a].max(b[a]);
            }
        }
        range
    }

    /// Fraction of bricks that are empty.
    pub fn empty_fraction(&self) -> f64 {
        self.data.iter().filter(|&&v| v == 0).count() as f64 / self.data.len().max(1) as f64
    }
}

/// The bricks whose apron-extended range [Bb − 1, Bb + B] holds voxel index `i`.
fn bricks_touching(i: u32, bricks: u32) -> impl Iterator<Item = u32> {
    let b = i / BRICK;
    let below = (i.is_multiple_of(BRICK) && b > 0).then(|| b - 1);
    let above = (i % BRICK == BRICK - 1 && b + 1 < bricks).then_some(b + 1);
    below.into_iter().chain(std::iter::once(b)).chain(above)
}

/// Accumulates z-slices in any order. [`OccupancyBuilder::plane`] is pure, so slices can be
/// reduced in parallel and folded in with [`OccupancyBuilder::add_plane`].
#[derive(Debug)]
pub struct OccupancyBuilder {
    dims: [u32; 3],
    occupancy: Occupancy,
}

impl OccupancyBuilder {
    pub fn new(dims: [u32; 3]) -> Self {
        let bricks = dims.map(|d| d.div_ceil(BRICK).max(1));
        Self {
            dims,
            occupancy: Occupancy {
                bricks,
                data: vec![0; (bricks[0] * bricks[1] * bricks[2]) as usize],
                leap: Vec::new(),
            },
        }
    }

    /// One slice's contribution: the max channel per (x, y) brick column, apron included.
    /// `data` holds W·H voxels of `stride` bytes whose first three are RGB.
    pub fn plane(&self, data: &[u8], stride: usize) -> Vec<u8> {
        let [w, h, _] = self.dims;
        let [bx, by, _] = self.occupancy.bricks;
        let mut plane = vec![0u8; (bx * by) as usize];
        for y in 0..h {
            let row = &data[(y * w) as usize * stride..((y + 1) * w) as usize * stride];
            for (x, v) in row.chunks_exact(stride).enumerate() {
                let m = v[0].max(v[1]).max(v[2]);
                if m == 0 {
                    continue;
                }
                for cy in bricks_touching(y, by) {
                    for cx in bricks_touching(x as u32, bx) {
                        let p = &mut plane[(cx + bx * cy) as usize];
                        *p = (*p).max(m);
                    }
                }
            }
        }
        plane
    }

    /// Folds slice `z`'s [`Self::plane`] into the bricks it touches.
    pub fn add_plane(&mut self, z: u32, plane: &[u8]) {
        let [bx, by, bz] = self.occupancy.bricks;
        let layer = (bx * by) as usize;
        for b in bricks_touching(z, bz) {
            let dst = &mut self.occupancy.data[b as usize * layer..(b as usize + 1) * layer];
            for (d, &p) in dst.iter_mut().zip(plane) {
                *d = (*d).max(p);
            }
        }
    }

    /// Adds slice `z` (see [`Self::plane`] for `data` and `stride`).
    pub fn add_slice(&mut self, z: u32, data: &[u8], stride: usize) {
        let plane = self.plane(data, stride);
        self.add_plane(z, &plane);
    }

    pub fn finish(self) -> Occupancy {
        let mut occupancy = self.occupancy;
        occupancy.leap = leaps(occupancy.bricks, &occupancy.data);
        occupancy
    }
}

/// The leap grid of [`Occupancy::leap`], octant by octant. An empty brick's leap is one
/// more than the least among its 7 neighbours toward the octant (b plus one step toward it
/// on any non-empty set of axes): the cube anchored at b, r + 1 bricks wide, is b and the 7
/// cubes r wide anchored at those neighbours. So one sweep that visits each brick after its
/// neighbours toward the octant fills it. A neighbour past the grid's edge counts as 255:
/// where a position beyond the grid clamps to, the field is that of the grid's own bricks
/// in the cube.
fn leaps(bricks: [u32; 3], data: &[u8]) -> Vec<[u8; OCTANTS]> {
    let mut leap = vec![[u8::MAX; OCTANTS]; data.len()];
    for o in 0..OCTANTS {
        sweep(bricks, data, o, &mut leap);
    }
    leap
}

/// Fills in the leaps toward octant `o` (see [`leaps`]).
fn sweep(bricks: [u32; 3], data: &[u8], o: usize, leap: &mut [[u8; OCTANTS]]) {
    let [bx, by, bz] = bricks.map(|b| b as usize);
    let plus = |a: usize| o & (1 << a) != 0;
    // The k-th coordinate visited on axis a (of n): the far end toward the octant first.
    let visit = |a: usize, k: usize, n: usize| if plus(a) { n - 1 - k } else { k };
    // The neighbour of coordinate c toward the octant on axis a, if inside the grid.
    let step = |a: usize, c: usize, n: usize| {
        if plus(a) {
            (c + 1 < n).then_some(c + 1)
        } else {
            c.checked_sub(1)
        }
    };
    for kz in 0..bz {
        let z = visit(2, kz, bz);
        for ky in 0..by {
            let y = visit(1, ky, by);
            for kx in 0..bx {
                let x = visit(0, kx, bx);
                let i = x + bx * (y + by * z);
                if data[i] != 0 {
                    leap[i][o] = 0;
                    continue;
                }
                let ahead = [step(0, x, bx), step(1, y, by), step(2, z, bz)];
                let here = [x, y, z];
                let mut least = u8::MAX;
                for e in 1..8usize {
                    let n = [0, 1, 2].map(|a| {
                        if e & (1 << a) != 0 {
                            ahead[a]
                        } else {
                            Some(here[a])
                        }
                    });
                    if let [Some(nx), Some(ny), Some(nz)] = n {
                        least = least.min(leap[nx + bx * (ny + by * nz)][o]);
                    }
                }
                leap[i][o] = least.saturating_add(1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apron_marks_neighbours() {
        // (3 bricks)³, one lit voxel at x = B (first voxel of brick 1), inside brick 1 on y
        // and z: bricks 0 and 1 on x.
        let b = BRICK as usize;
        let n = 3 * b;
        let dims = [n as u32; 3];
        let mut v = vec![0u8; n * n * n * 3];
        let idx = |x: usize, y: usize, z: usize| 3 * (x + n * (y + n * z));
        v[idx(b, b + b / 2, b + b / 2) + 1] = 9;
        let occ = Occupancy::from_rgb(dims, &v);
        assert_eq!(occ.bricks, [3, 3, 3]);
        assert_eq!(occ.get([0, 1, 1]), 9);
        assert_eq!(occ.get([1, 1, 1]), 9);
        assert_eq!(occ.get([2, 1, 1]), 0);
        assert_eq!(occ.get([1, 0, 1]), 0);
        // x = 2B − 1 (last voxel of brick 1) also reaches brick 2.
        let mut v = vec![0u8; n * n * n * 3];
        v[idx(2 * b - 1, b / 2, b / 2)] = 1;
        let occ = Occupancy::from_rgb(dims, &v);
        assert_eq!(occ.get([2, 0, 0]), 1);
        assert_eq!(occ.get([0, 0, 0]), 0);
    }

    /// Chebyshev distance in bricks from `b` to the nearest occupied brick ahead in octant
    /// `o`, by brute force.
    fn chebyshev(occ: &Occupancy, b: [u32; 3], o: usize) -> Option<u32> {
        let [bx, by, bz] = occ.bricks;
        let ahead = |a: usize, c: u32| {
            if o & (1 << a) != 0 {
                c >= b[a]
            } else {
                c <= b[a]
            }
        };
        let mut best = None;
        for z in 0..bz {
            for y in 0..by {
                for x in 0..bx {
                    let inside = ahead(0, x) && ahead(1, y) && ahead(2, z);
                    if inside && occ.get([x, y, z]) != 0 {
                        let d = [x.abs_diff(b[0]), y.abs_diff(b[1]), z.abs_diff(b[2])]
                            .into_iter()
                            .max()
                            .unwrap();
                        best = Some(best.map_or(d, |m: u32| m.min(d)));
                    }
                }
            }
        }
        best
    }

    #[test]
    fn leap_is_the_chebyshev_distance_to_the_nearest_occupied_brick_ahead() {
        // 10 × 6 × 5 bricks, lit at two places far apart.
        let b = BRICK as usize;
        let dims = [10 * BRICK, 6 * BRICK, 5 * BRICK];
        let [nx, ny, nz] = dims.map(|d| d as usize);
        let mut v = vec![0u8; nx * ny * nz * 3];
        let idx = |x: usize, y: usize, z: usize| 3 * (x + nx * (y + ny * z));
        v[idx(b / 2, b / 2, b / 2)] = 7;
        v[idx(9 * b + b / 2, 4 * b - 2, 2 * b + b / 2) + 2] = 200;
        let occ = Occupancy::from_rgb(dims, &v);
        assert_eq!(occ.bricks, [10, 6, 5]);
        let mut seen = [0usize; 11];
        for o in 0..OCTANTS {
            for z in 0..5 {
                for y in 0..6 {
                    for x in 0..10 {
                        let b = [x, y, z];
                        let got = occ.leap_at(b, o);
                        // No occupied brick ahead: the cap.
                        let want = chebyshev(&occ, b, o).unwrap_or(255);
                        assert_eq!(u32::from(got), want, "brick {b:?}, octant {o}");
                        assert_eq!(got == 0, occ.get(b) != 0, "brick {b:?}");
                        seen[(want as usize).min(10)] += 1;
                    }
                }
            }
        }
        // Leaps of 1 to 9 bricks all occur, and bricks with nothing ahead.
        assert!(seen[1..=9].iter().all(|&n| n > 0), "{seen:?}");
        assert!(seen[10] > 0, "{seen:?}");
    }

    #[test]
    fn leap_without_emission_is_the_cap() {
        let occ = Occupancy::from_rgb([20, 9, 33], &vec![0u8; 20 * 9 * 33 * 3]);
        assert!(occ.leap.iter().flatten().all(|&l| l == u8::MAX));
    }
}
