//! A volume's own light as a magnitude: what a nebula with a volume but no catalog `AbsMag`
//! shines with when it is seen as a point (`crate::universe` draws it).
//!
//! The raymarcher's pixel is `intensity · ∫ c ds` with `s` in units of the box's longest
//! edge (SPEC §3), so a nebula's surface brightness does not depend on its size; its whole
//! light, summed over the solid angle it covers from a distance `d`, is that times
//! `(Radius/d)²` times the box's volume in local units. So
//!
//! `L = intensity · Radius² · V_box · mean`,  `M = ZP − 2.5·log10(L)`
//!
//! with `Radius` in ly, `V_box = Π 2e_i` (`e = dims / max(dims)`, SPEC §2), and `mean` the
//! mean voxel value in `[0, 1]`, weighted by luminance (ITU-R BT.709: Y = 0.2126 R +
//! 0.7152 G + 0.0722 B, the channel weights closest to the V band Nebulon's stars use).
//! The zero point [`ZERO_POINT_MAG`] is fitted once on the demo's eight nebulae, which have
//! both a volume and a measured magnitude (`catalogs/nebulae.dsc`).
//!
//! The mean needs every voxel: [`mean_luminance_of_file`] streams it from the memory map in
//! slabs, off the render thread, and a derived volume in the cache keeps it beside itself
//! ([`light_path`]), so it is read once per cache entry.

use std::path::{Path, PathBuf};

use super::format::{BYTES_PER_VOXEL, VolumeError, VolumeFile};

/// ITU-R BT.709 (2015) luminance weights of R, G, B.
pub const LUMINANCE_WEIGHTS: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// The magnitude of a volume of light `L = 1` (intensity 1, Radius 1 ly, a unit-mean box of
/// volume 1). Fitted on the demo's eight nebulae at the demo size (128): the median over
/// them of `AbsMag + 2.5·log10(L)`, with each nebula's catalog AbsMag (sources in
/// `catalogs/nebulae.dsc`) and `L` from its generated or reconstructed volume at the
/// intensity it is drawn with. `tests/volume_light.rs` (`issue_29_demo_zero_point`)
/// recomputes it from the eight: −3.04 (between Calabash's −2.86 and NGC 7009's −3.23). The
/// scatter is wide, rms 2.9 mag, largest 5.7 (M2-9, whose volume at its intensity 5 gives
/// M ≈ 0 where its catalog V 14.7 gives 5.66; Cat's Eye −3.4 the other way): the demo's
/// intensities were chosen for the look of each nebula up close, not for its total light.
pub const ZERO_POINT_MAG: f64 = -3.04;

/// Where a derived volume's mean luminance is kept: `NAME.vol` → `NAME.light`.
pub fn light_path(vol: &Path) -> PathBuf {
    vol.with_extension("light")
}

/// Sums of the luminance of the voxels in `bytes` (whole voxels, R, G, B), in voxel units
/// (0..=255 each), and the count.
fn luminance_sum(bytes: &[u8]) -> (f64, u64) {
    // Integer sums per channel are exact; the weights apply once at the end.
    let mut sum = [0u64; 3];
    let mut n = 0u64;
    for v in bytes.chunks_exact(BYTES_PER_VOXEL) {
        sum[0] += u64::from(v[0]);
        sum[1] += u64::from(v[1]);
        sum[2] += u64::from(v[2]);
        n += 1;
    }
    let y = (0..3).map(|c| LUMINANCE_WEIGHTS[c] * sum[c] as f64).sum();
    (y, n)
}

/// The luminance-weighted mean voxel value of `voxels` (R, G, B bytes), in `[0, 1]`; 0 for
/// none.
pub fn mean_luminance(voxels: &[u8]) -> f64 {
    let (y, n) = luminance_sum(voxels);
    if n == 0 { 0.0 } else { y / (255.0 * n as f64) }
}

/// [`mean_luminance`] of a `.vol` file, streamed from its memory map a few slices at a
/// time, so that host memory stays bounded whatever the volume's size (SPEC §5).
pub fn mean_luminance_of_file(path: &Path) -> Result<f64, VolumeError> {
    let file = VolumeFile::open(path)?;
    let depth = file.dims()[2];
    // About 16 MiB per slab.
    let per_slab = (16usize << 20).div_ceil(file.slice_bytes().max(1)).max(1) as u32;
    let (mut y, mut n) = (0.0, 0u64);
    let mut scratch = Vec::new();
    let mut z = 0;
    while z < depth {
        let z1 = z.saturating_add(per_slab).min(depth);
        let (sy, sn) = file.with_slices(z, z1, &mut scratch, luminance_sum)?;
        y += sy;
        n += sn;
        z = z1;
    }
    Ok(if n == 0 { 0.0 } else { y / (255.0 * n as f64) })
}

/// The mean kept beside a derived volume, if it is there and valid.
pub fn stored_mean(vol: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(light_path(vol)).ok()?;
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|m| m.is_finite() && (0.0..=1.0).contains(m))
}

/// Keeps `mean` beside the cached volume `vol` (written under a temporary name and moved,
/// so a reader never sees half a number).
pub fn store_mean(vol: &Path, mean: f64) -> std::io::Result<()> {
    let side = light_path(vol);
    let tmp = side.with_extension(format!("light.tmp-{}", std::process::id()));
    std::fs::write(&tmp, format!("{mean}\n"))?;
    std::fs::rename(&tmp, &side)
}

/// The volume of the box `[-e, e]` in local units (SPEC §2): `Π 2·dims_i / max(dims)`.
pub fn box_volume(dims: [u32; 3]) -> f64 {
    let max = f64::from(dims.into_iter().max().unwrap_or(1).max(1));
    dims.iter().map(|&d| 2.0 * f64::from(d) / max).product()
}

/// The volume's whole light `L = intensity · Radius² · V_box · mean` (see the module).
pub fn total_light(intensity: f64, radius_ly: f64, dims: [u32; 3], mean: f64) -> f64 {
    intensity * radius_ly * radius_ly * box_volume(dims) * mean
}

/// The absolute magnitude of light `L`: `ZP − 2.5·log10(L)`; `None` for a volume that
/// gives no light (nothing to draw) or a light that is not a finite positive number.
pub fn abs_mag(light: f64) -> Option<f64> {
    (light.is_finite() && light > 0.0).then(|| ZERO_POINT_MAG - 2.5 * light.log10())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_and_the_mean_worked_by_hand() {
        // 4×2×1: e = (1, 0.5, 0.25), box 2·1·0.5 = 1.
        assert_eq!(box_volume([4, 2, 1]), 1.0);
        assert_eq!(box_volume([7, 7, 7]), 8.0);
        // Two voxels: pure red 255 and pure green 255: (0.2126 + 0.7152) / 2.
        let m = mean_luminance(&[255, 0, 0, 0, 255, 0]);
        assert!((m - 0.4639).abs() < 1e-12, "{m}");
        assert_eq!(mean_luminance(&[]), 0.0);
        // White is 1 (the weights sum to 1).
        assert!((mean_luminance(&[255; 30]) - 1.0).abs() < 1e-12);
        // L = 1 is the zero point; 100 times the light is 5 magnitudes brighter.
        assert_eq!(abs_mag(1.0), Some(ZERO_POINT_MAG));
        let m = abs_mag(100.0).expect("positive light");
        assert!((m - (ZERO_POINT_MAG - 5.0)).abs() < 1e-12);
        assert_eq!(abs_mag(0.0), None);
        assert_eq!(abs_mag(f64::NAN), None);
        assert_eq!(total_light(2.0, 3.0, [4, 2, 1], 0.5), 9.0);
    }

    #[test]
    fn the_file_mean_is_the_memory_mean_across_slabs() {
        let dir = std::env::temp_dir().join(format!("nebulon-light-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("ramp.vol");
        let dims = [33, 17, 9];
        let voxels: Vec<u8> = (0..33 * 17 * 9 * 3).map(|i| (i * 7 % 256) as u8).collect();
        crate::volume::format::write(&path, dims, &voxels).expect("write");
        let from_file = mean_luminance_of_file(&path).expect("read");
        assert!((from_file - mean_luminance(&voxels)).abs() < 1e-12);
        store_mean(&path, from_file).expect("store");
        assert_eq!(stored_mean(&path), Some(from_file));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
