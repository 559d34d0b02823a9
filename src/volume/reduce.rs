//! The box filter that halves a volume per axis when it is too large for the device or the
//! budget (SPEC §5): the upload applies it slice by slice while streaming, and
//! [`reduce_rgb`] applies it to a whole volume for the CPU reference and tests.

/// Averages `factor`³ blocks of source voxels into one output slice at a time (the box
/// filter; blocks at odd edges average the voxels that exist).
pub(crate) struct BoxReducer {
    dims: [u32; 3],
    factor: u32,
    pub(crate) out: [u32; 3],
}

impl BoxReducer {
    pub(crate) fn new(dims: [u32; 3], factor: u32) -> Self {
        Self {
            dims,
            factor,
            out: dims.map(|d| d.div_ceil(factor)),
        }
    }

    /// Writes output slice `z` as RGBA into `dst` (out W·H·4 bytes); `voxels` holds the
    /// source slices from `first_slice` on.
    pub(crate) fn reduce_slice(&self, voxels: &[u8], first_slice: u32, z: u32, dst: &mut [u8]) {
        let [w, h, d] = self.dims;
        let f = self.factor;
        let n = (self.out[0] * self.out[1]) as usize;
        let mut sums = vec![0u32; n * 3];
        let mut counts = vec![0u32; n];
        for sz in z * f..((z + 1) * f).min(d) {
            for sy in 0..h {
                let row =
                    3 * (w as usize * (sy as usize + h as usize * (sz - first_slice) as usize));
                let oy = (sy / f) as usize;
                for sx in 0..w {
                    let o = oy * self.out[0] as usize + (sx / f) as usize;
                    let v = &voxels[row + 3 * sx as usize..row + 3 * sx as usize + 3];
                    sums[3 * o] += v[0] as u32;
                    sums[3 * o + 1] += v[1] as u32;
                    sums[3 * o + 2] += v[2] as u32;
                    counts[o] += 1;
                }
            }
        }
        for ((s, &c), px) in sums
            .chunks_exact(3)
            .zip(&counts)
            .zip(dst.chunks_exact_mut(4))
        {
            let avg = |x: u32| ((x + c / 2) / c.max(1)) as u8;
            px.copy_from_slice(&[avg(s[0]), avg(s[1]), avg(s[2]), 255]);
        }
    }
}

/// The same reduction on the CPU for a whole volume, for the reference renderer and tests.
pub fn reduce_rgb(dims: [u32; 3], voxels: &[u8], factor: u32) -> ([u32; 3], Vec<u8>) {
    if factor <= 1 {
        return (dims, voxels.to_vec());
    }
    let r = BoxReducer::new(dims, factor);
    let out = r.out;
    let slice = (out[0] * out[1]) as usize * 4;
    let mut rgba = vec![0u8; slice * out[2] as usize];
    for (z, dst) in rgba.chunks_exact_mut(slice).enumerate() {
        r.reduce_slice(voxels, 0, z as u32, dst);
    }
    let rgb = rgba
        .chunks_exact(4)
        .flat_map(|c| [c[0], c[1], c[2]])
        .collect();
    (out, rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_filter_averages_blocks() {
        // 3x1x1 halved: (0 + 10) / 2 = 5 and the lone edge voxel 30.
        let (dims, rgb) = reduce_rgb([3, 1, 1], &[0, 0, 0, 10, 20, 30, 30, 30, 30], 2);
        assert_eq!(dims, [2, 1, 1]);
        assert_eq!(rgb, vec![5, 10, 15, 30, 30, 30]);
    }
}
