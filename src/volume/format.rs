//! The `.vol` emission-volume format (SPEC §1.2): a 12-byte header of three little-endian
//! `u32` dimensions, then `W·H·D` RGB voxels, x fastest. There is no opacity: a byte `v`
//! is emission `v/255`.
//!
//! Files are opened through `memmap2` so that a 400 MB volume costs no heap: the upload
//! path in [`crate::gpu::volume_texture`] streams slabs straight from the map.

use std::fs::File;
use std::path::{Path, PathBuf};

use memmap2::Mmap;
use serde::Serialize;

/// Bytes before the first voxel.
pub const HEADER_BYTES: usize = 12;
/// Bytes per voxel (R, G, B).
pub const BYTES_PER_VOXEL: usize = 3;

/// Everything that can be wrong with a `.vol` file. Messages state the numbers, path last.
#[derive(Debug, thiserror::Error)]
pub enum VolumeError {
    #[error("cannot open volume: {source}: {path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("volume is {found} bytes, shorter than the {HEADER_BYTES}-byte header: {path}")]
    NoHeader { path: PathBuf, found: u64 },
    #[error("volume has a zero dimension ({w}x{h}x{d}): {path}")]
    ZeroDimension {
        path: PathBuf,
        w: u32,
        h: u32,
        d: u32,
    },
    #[error("volume dimensions {w}x{h}x{d} overflow the voxel byte count: {path}")]
    Overflow {
        path: PathBuf,
        w: u32,
        h: u32,
        d: u32,
    },
    #[error(
        "volume {w}x{h}x{d} needs exactly {expected} bytes (12 + 3*{voxels}) but the file has {found} ({which}): {path}",
        voxels = (*expected - HEADER_BYTES as u64) / 3,
        which = if found < expected { "truncated" } else { "trailing bytes" }
    )]
    WrongLength {
        path: PathBuf,
        w: u32,
        h: u32,
        d: u32,
        expected: u64,
        found: u64,
    },
}

/// The header of a volume whose dimensions are `dims`.
pub fn encode_header(dims: [u32; 3]) -> [u8; HEADER_BYTES] {
    let mut header = [0u8; HEADER_BYTES];
    for (chunk, d) in header.chunks_exact_mut(4).zip(dims) {
        chunk.copy_from_slice(&d.to_le_bytes());
    }
    header
}

/// Validates a header against the file length and returns the dimensions.
pub fn validate(path: &Path, header: &[u8], file_len: u64) -> Result<[u32; 3], VolumeError> {
    if header.len() < HEADER_BYTES || file_len < HEADER_BYTES as u64 {
        return Err(VolumeError::NoHeader {
            path: path.to_owned(),
            found: file_len,
        });
    }
    let dim = |i: usize| {
        u32::from_le_bytes(
            header[4 * i..4 * i + 4]
                .try_into()
                .expect("slice of exactly four bytes"),
        )
    };
    let (w, h, d) = (dim(0), dim(1), dim(2));
    if w == 0 || h == 0 || d == 0 {
        return Err(VolumeError::ZeroDimension {
            path: path.to_owned(),
            w,
            h,
            d,
        });
    }
    let expected = (w as u64)
        .checked_mul(h as u64)
        .and_then(|n| n.checked_mul(d as u64))
        .and_then(|n| n.checked_mul(BYTES_PER_VOXEL as u64))
        .and_then(|n| n.checked_add(HEADER_BYTES as u64))
        .filter(|&n| usize::try_from(n).is_ok())
        .ok_or_else(|| VolumeError::Overflow {
            path: path.to_owned(),
            w,
            h,
            d,
        })?;
    if file_len != expected {
        return Err(VolumeError::WrongLength {
            path: path.to_owned(),
            w,
            h,
            d,
            expected,
            found: file_len,
        });
    }
    Ok([w, h, d])
}

/// A validated, memory-mapped `.vol` file.
#[derive(Debug)]
pub struct VolumeFile {
    path: PathBuf,
    dims: [u32; 3],
    map: Mmap,
}

impl VolumeFile {
    /// Opens and validates `path`. Nothing is read beyond the header until voxels are touched.
    pub fn open(path: &Path) -> Result<Self, VolumeError> {
        let io = |source| VolumeError::Io {
            path: path.to_owned(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        if len < HEADER_BYTES as u64 {
            return Err(VolumeError::NoHeader {
                path: path.to_owned(),
                found: len,
            });
        }
        // SAFETY: the map is read-only. Another process truncating the file while it is
        // mapped would fault; volumes are treated as immutable assets, as Celestia does.
        let map = unsafe { Mmap::map(&file) }.map_err(io)?;
        let dims = validate(path, &map[..HEADER_BYTES], len)?;
        #[cfg(unix)]
        {
            // Uploads read the map front to back once.
            let _ = map.advise(memmap2::Advice::Sequential);
        }
        Ok(Self {
            path: path.to_owned(),
            dims,
            map,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }

    /// The RGB voxels, x fastest.
    pub fn voxels(&self) -> &[u8] {
        &self.map[HEADER_BYTES..]
    }

    /// The voxels of z-slices `z0..z1`.
    pub fn slices(&self, z0: u32, z1: u32) -> &[u8] {
        let slice_bytes = self.dims[0] as usize * self.dims[1] as usize * BYTES_PER_VOXEL;
        &self.voxels()[z0 as usize * slice_bytes..z1 as usize * slice_bytes]
    }

    /// The file's size in bytes, header included.
    pub fn file_bytes(&self) -> u64 {
        self.map.len() as u64
    }

    /// One pass over the voxels: non-zero fraction and per-channel min/mean/max.
    pub fn stats(&self) -> VolumeStats {
        VolumeStats::of(self.dims, self.voxels(), self.file_bytes())
    }
}

/// What `nebulon vol info` prints.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct VolumeStats {
    pub dims: [u32; 3],
    pub bytes: u64,
    /// Fraction of voxels with any channel non-zero.
    pub nonzero_fraction: f64,
    /// Per channel, in byte units 0–255.
    pub min: [u8; 3],
    pub mean: [f64; 3],
    pub max: [u8; 3],
}

impl VolumeStats {
    pub fn of(dims: [u32; 3], voxels: &[u8], bytes: u64) -> Self {
        let mut min = [u8::MAX; 3];
        let mut max = [0u8; 3];
        let mut sum = [0u64; 3];
        let mut nonzero = 0u64;
        for v in voxels.chunks_exact(BYTES_PER_VOXEL) {
            for c in 0..3 {
                min[c] = min[c].min(v[c]);
                max[c] = max[c].max(v[c]);
                sum[c] += v[c] as u64;
            }
            nonzero += u64::from(v[0] | v[1] | v[2] != 0);
        }
        let n = (voxels.len() / BYTES_PER_VOXEL).max(1) as f64;
        Self {
            dims,
            bytes,
            nonzero_fraction: nonzero as f64 / n,
            min,
            mean: sum.map(|s| s as f64 / n),
            max,
        }
    }
}

/// Writes a whole in-memory volume (tests and small sizes; the generator streams instead).
pub fn write(path: &Path, dims: [u32; 3], voxels: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut file = std::io::BufWriter::new(File::create(path)?);
    file.write_all(&encode_header(dims))?;
    file.write_all(voxels)?;
    file.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("nebulon-format-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        dir.join(name)
    }

    #[test]
    fn round_trip() {
        let path = tmp("rt.vol");
        let voxels: Vec<u8> = (0..2 * 3 * 4 * 3).map(|i| i as u8).collect();
        write(&path, [2, 3, 4], &voxels).expect("write");
        let vol = VolumeFile::open(&path).expect("open");
        assert_eq!(vol.dims(), [2, 3, 4]);
        assert_eq!(vol.voxels(), &voxels[..]);
        assert_eq!(vol.slices(1, 2), &voxels[18..36]);
    }

    #[test]
    fn lengths_are_exact() {
        let path = tmp("short.vol");
        std::fs::write(&path, [&encode_header([2, 2, 2])[..], &[0u8; 23]].concat()).expect("w");
        let err = VolumeFile::open(&path).expect_err("short");
        let msg = err.to_string();
        assert!(
            msg.contains("36") && msg.contains("35") && msg.contains("truncated"),
            "{msg}"
        );
        assert!(msg.ends_with(&path.display().to_string()), "{msg}");

        std::fs::write(&path, [&encode_header([2, 2, 2])[..], &[0u8; 25]].concat()).expect("w");
        let msg = VolumeFile::open(&path).expect_err("long").to_string();
        assert!(msg.contains("37") && msg.contains("trailing"), "{msg}");
    }

    #[test]
    fn zero_and_overflowing_dimensions() {
        let path = tmp("zero.vol");
        std::fs::write(&path, encode_header([4, 0, 4])).expect("w");
        assert!(matches!(
            VolumeFile::open(&path),
            Err(VolumeError::ZeroDimension {
                w: 4,
                h: 0,
                d: 4,
                ..
            })
        ));
        std::fs::write(&path, encode_header([u32::MAX, u32::MAX, u32::MAX])).expect("w");
        assert!(matches!(
            VolumeFile::open(&path),
            Err(VolumeError::Overflow { .. })
        ));
        std::fs::write(&path, [1u8, 2, 3]).expect("w");
        assert!(matches!(
            VolumeFile::open(&path),
            Err(VolumeError::NoHeader { found: 3, .. })
        ));
        let missing = tmp("does-not-exist.vol");
        let msg = VolumeFile::open(&missing).expect_err("missing").to_string();
        assert!(msg.contains("does-not-exist.vol"), "{msg}");
    }

    #[test]
    fn stats_per_channel() {
        let s = VolumeStats::of([2, 1, 1], &[0, 0, 0, 10, 20, 30], 18);
        assert_eq!(s.min, [0, 0, 0]);
        assert_eq!(s.max, [10, 20, 30]);
        assert_eq!(s.mean, [5.0, 10.0, 15.0]);
        assert_eq!(s.nonzero_fraction, 0.5);
    }
}
