//! The mip pyramid of a volume for level of detail: level k + 1 is the 2×2×2 box average of
//! level k, built while the volume streams in (SPEC §5: never two copies, bounded extra
//! host memory). [`MipBuilder`] is fed level 0's z-slices in order and hands out each
//! coarser level's slices as soon as they are complete, holding one partial slice per
//! level; [`mip_reference`] builds the same levels from a whole volume in memory, the
//! simple form the tests check the builder against. Uploading the levels is
//! `crate::gpu::volume_texture`; choosing one per draw is `crate::raymarch::lod`.
//!
//! The edge rule: level k + 1 has `dims.div_ceil(2)` voxels per axis, and output voxel
//! `i` averages the level-k voxels `2i` and `2i + 1` on each axis *that exist* — at an odd
//! edge the last block is one voxel thick and averages only the voxels present, so a
//! flat field stays flat and nothing beyond the edge is invented. Averages round to
//! nearest, `(sum + n/2) / n`, as the halving filter ([`super::reduce`]) does. Each level
//! is reduced from the previous level's rounded bytes, so the builder and the reference
//! agree byte for byte.
//!
//! The pyramid stops at the first level whose longest axis is at most [`SMALLEST`] voxels
//! (one occupancy brick): a coarser level would only blur a nebula already a few pixels
//! wide, and costs nothing to keep.

use rayon::prelude::*;

/// The longest axis, in voxels, at which the pyramid stops (one occupancy brick).
pub const SMALLEST: u32 = 8;

/// The dimensions of level `level` of a volume whose level 0 has `dims`.
pub fn level_dims(dims: [u32; 3], level: u32) -> [u32; 3] {
    dims.map(|d| {
        let cell = 1u64 << level.min(63);
        (d as u64).div_ceil(cell).max(1) as u32
    })
}

/// How many levels (level 0 included) the pyramid of `dims` has: down to the first level
/// whose longest axis is at most [`SMALLEST`]; 1 for a volume already that small.
pub fn level_count(dims: [u32; 3]) -> u32 {
    let mut k = 0;
    while level_dims(dims, k).into_iter().max().unwrap_or(1) > SMALLEST {
        k += 1;
    }
    k + 1
}

/// The bytes of one z-slice of `dims` at `stride` bytes a voxel.
fn slice_len(dims: [u32; 3], stride: usize) -> usize {
    dims[0] as usize * dims[1] as usize * stride
}

/// One coarser level being built: the sums of its current output slice.
#[derive(Debug)]
struct LevelAccum {
    /// The finer level's dimensions (the source of this one).
    src: [u32; 3],
    /// This level's dimensions.
    dims: [u32; 3],
    /// Per output voxel of the current slice: RGB sums of the source voxels added so far.
    sums: Vec<u16>,
    /// Source slices added to the current output slice (1 or 2).
    depth: u32,
    /// The finished output slice, RGBA, handed on to the next level and to the caller.
    out: Vec<u8>,
}

impl LevelAccum {
    fn new(src: [u32; 3]) -> Self {
        let dims = level_dims(src, 1);
        Self {
            src,
            dims,
            sums: vec![0; slice_len(dims, 3)],
            depth: 0,
            out: vec![0; slice_len(dims, 4)],
        }
    }

    /// Adds source slice `z` (W·H voxels of `stride` bytes whose first three are RGB).
    /// Returns the output slice's index when this slice completed it (its RGBA is then in
    /// `self.out`).
    fn add(&mut self, z: u32, data: &[u8], stride: usize) -> Option<u32> {
        let [sw, sh, sd] = self.src;
        let [w, _, _] = self.dims;
        let src_row = sw as usize * stride;
        // Rows in parallel: output row y reads source rows 2y and 2y + 1 (if it exists).
        self.sums
            .par_chunks_mut(w as usize * 3)
            .enumerate()
            .for_each(|(y, sums)| {
                for sy in 2 * y..(2 * y + 2).min(sh as usize) {
                    let row = &data[sy * src_row..(sy + 1) * src_row];
                    for (sx, v) in row.chunks_exact(stride).enumerate() {
                        let o = 3 * (sx / 2);
                        sums[o] += u16::from(v[0]);
                        sums[o + 1] += u16::from(v[1]);
                        sums[o + 2] += u16::from(v[2]);
                    }
                }
            });
        self.depth += 1;
        if z.is_multiple_of(2) && z + 1 < sd {
            return None;
        }
        let depth = self.depth;
        let present = |i: usize, n: u32| (n as usize - 2 * i).min(2) as u32;
        self.out
            .par_chunks_mut(w as usize * 4)
            .zip(self.sums.par_chunks_mut(w as usize * 3))
            .enumerate()
            .for_each(|(y, (out, sums))| {
                let cy = present(y, sh) * depth;
                for (x, (px, s)) in out
                    .chunks_exact_mut(4)
                    .zip(sums.chunks_exact_mut(3))
                    .enumerate()
                {
                    let c = present(x, sw) * cy;
                    let avg = |s: u16| ((u32::from(s) + c / 2) / c) as u8;
                    px.copy_from_slice(&[avg(s[0]), avg(s[1]), avg(s[2]), 255]);
                    s.fill(0);
                }
            });
        self.depth = 0;
        Some(z / 2)
    }
}

/// Builds levels 1.. of a pyramid from level 0's z-slices, fed in order. Extra memory: one
/// slice of sums and one output slice per level (a quarter of a level-0 slice and less).
#[derive(Debug)]
pub struct MipBuilder {
    dims: [u32; 3],
    levels: Vec<LevelAccum>,
    next_z: u32,
}

impl MipBuilder {
    /// A builder for levels 1 to `levels − 1` of a volume whose level 0 has `dims`
    /// (`levels` counts level 0, as [`level_count`] does; 1 builds nothing).
    pub fn new(dims: [u32; 3], levels: u32) -> Self {
        let levels = (1..levels)
            .map(|k| LevelAccum::new(level_dims(dims, k - 1)))
            .collect();
        Self {
            dims,
            levels,
            next_z: 0,
        }
    }

    /// Adds level 0's slice `z` (W·H voxels of `stride` bytes, 3 or 4, whose first three
    /// are RGB) and calls `emit(level, z, rgba)` for every coarser slice it completes, finer
    /// levels first. Slices must come in order, each once.
    pub fn add_slice(
        &mut self,
        z: u32,
        data: &[u8],
        stride: usize,
        mut emit: impl FnMut(u32, u32, &[u8]),
    ) {
        assert_eq!(z, self.next_z, "mip slices must come in order");
        assert_eq!(
            data.len(),
            slice_len(self.dims, stride),
            "a level-0 slice of {}x{} voxels at {stride} bytes",
            self.dims[0],
            self.dims[1]
        );
        self.next_z += 1;
        let Some((first, rest)) = self.levels.split_first_mut() else {
            return;
        };
        let Some(mut z) = first.add(z, data, stride) else {
            return;
        };
        emit(1, z, &first.out);
        let mut src = &first.out;
        for (k, level) in rest.iter_mut().enumerate() {
            match level.add(z, src, 4) {
                Some(out_z) => {
                    z = out_z;
                    emit(k as u32 + 2, z, &level.out);
                    src = &level.out;
                }
                None => return,
            }
        }
    }

    /// Whether every level-0 slice has been added (so every level is complete).
    pub fn is_complete(&self) -> bool {
        self.next_z == self.dims[2]
    }
}

/// Every level of the pyramid of a whole RGB volume (level 0 first, RGB bytes, x fastest),
/// computed directly from the definition: the reference for [`MipBuilder`].
pub fn mip_reference(dims: [u32; 3], rgb: &[u8]) -> Vec<([u32; 3], Vec<u8>)> {
    let mut levels = vec![(dims, rgb.to_vec())];
    for _ in 1..level_count(dims) {
        let (src, voxels) = levels.last().expect("level 0 is there");
        let out = level_dims(*src, 1);
        let [w, h, d] = out;
        let mut next = Vec::with_capacity(slice_len(out, 3) * d as usize);
        for z in 0..d {
            for y in 0..h {
                for x in 0..w {
                    let mut sum = [0u32; 3];
                    let mut n = 0u32;
                    for sz in 2 * z..(2 * z + 2).min(src[2]) {
                        for sy in 2 * y..(2 * y + 2).min(src[1]) {
                            for sx in 2 * x..(2 * x + 2).min(src[0]) {
                                let i = 3 * (sx + src[0] * (sy + src[1] * sz)) as usize;
                                for c in 0..3 {
                                    sum[c] += u32::from(voxels[i + c]);
                                }
                                n += 1;
                            }
                        }
                    }
                    next.extend(sum.map(|s| ((s + n / 2) / n) as u8));
                }
            }
        }
        levels.push((out, next));
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_stop_at_one_brick() {
        assert_eq!(level_count([8, 8, 8]), 1);
        assert_eq!(level_count([9, 1, 1]), 2);
        assert_eq!(level_count([128, 128, 128]), 5);
        assert_eq!(level_count([512, 300, 7]), 7);
        assert_eq!(level_dims([5, 4, 1], 1), [3, 2, 1]);
        assert_eq!(level_dims([5, 4, 1], 3), [1, 1, 1]);
    }

    #[test]
    fn odd_edges_average_only_present_voxels() {
        // 3x1x1 → 2x1x1: (0 + 10) / 2 = 5, and the lone edge voxel 30 stays 30.
        let levels = mip_reference([3, 1, 1], &[0, 0, 0, 10, 20, 30, 30, 30, 30]);
        assert_eq!(levels.len(), 1, "a 3-voxel volume is already one brick");
        let rgb: Vec<u8> = (0..9u8).flat_map(|i| [10 * i, 0, 255]).collect();
        let levels = mip_reference([9, 1, 1], &rgb);
        assert_eq!(levels[1].0, [5, 1, 1]);
        assert_eq!(
            levels[1].1,
            vec![5, 0, 255, 25, 0, 255, 45, 0, 255, 65, 0, 255, 80, 0, 255]
        );
    }

    #[test]
    fn builder_matches_the_reference_byte_for_byte() {
        let dims = [37, 20, 19];
        let n = (dims[0] * dims[1] * dims[2]) as usize;
        let rgb: Vec<u8> = (0..3 * n)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 7) as u8)
            .collect();
        let reference = mip_reference(dims, &rgb);
        let count = level_count(dims);
        let mut built: Vec<Vec<u8>> = vec![Vec::new(); count as usize];
        let mut b = MipBuilder::new(dims, count);
        let slice = slice_len(dims, 3);
        for (z, data) in rgb.chunks_exact(slice).enumerate() {
            b.add_slice(z as u32, data, 3, |k, kz, rgba| {
                let level = &mut built[k as usize];
                assert_eq!(
                    level.len(),
                    kz as usize * rgba.len() / 4 * 3,
                    "slices in order"
                );
                level.extend(rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]));
            });
        }
        assert!(b.is_complete());
        for (k, (dims_k, voxels)) in reference.iter().enumerate().skip(1) {
            assert_eq!(built[k].len(), slice_len(*dims_k, 3) * dims_k[2] as usize);
            assert!(built[k] == *voxels, "level {k} differs from the reference");
        }
    }
}
