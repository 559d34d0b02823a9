//! The `.vol` emission-volume format (SPEC §1.2): a 12-byte header of three little-endian
//! `u32` dimensions, then `W·H·D` RGB voxels, x fastest. There is no opacity: a byte `v`
//! is emission `v/255`.
//!
//! Voxels stream from a read-only memory map of the file (SPEC §5): a slab is handed to
//! the caller as a slice of the map, with no copy on the host ([`VolumeFile::with_slices`]).
//! Another program may rewrite or truncate a volume while the viewer streams it in; a map
//! of a shrunk file faults with SIGBUS, which [`super::mapped`] contains (a zero page over
//! the lost page, a flag), and after every slab the flag and the file's length are checked:
//! a file that shrank is a [`VolumeError::Changed`] naming the file and both sizes, never a
//! signal. Where a file cannot be mapped (another platform, a file the kernel will not map)
//! or `NEBULON_NO_MMAP=1` says so, the same slabs are read with positioned reads (`pread`)
//! into the caller's bounded buffer, and a short read is the same error. The upload path in
//! [`crate::gpu::volume_texture`] takes one slab at a time, so a 400 MB volume still costs
//! only a slab of heap.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU8, Ordering};

use serde::Serialize;

use super::mapped::GuardedMap;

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
    /// The file shrank (another program rewrote or truncated it) while it was being read.
    #[error(
        "volume file changed while it was read: it had {expected} bytes when opened but now has {found} (reading bytes {start}..{end}): {path}"
    )]
    Changed {
        path: PathBuf,
        expected: u64,
        found: u64,
        start: u64,
        end: u64,
    },
    #[error("cannot read volume: {source} (bytes {start}..{end}): {path}")]
    Read {
        path: PathBuf,
        start: u64,
        end: u64,
        source: std::io::Error,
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

/// How a [`VolumeFile`] reads its voxels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Access {
    /// Slices of a guarded read-only memory map (the default).
    Map,
    /// Positioned reads into the caller's buffer.
    Read,
}

impl Access {
    pub fn as_str(self) -> &'static str {
        match self {
            Access::Map => "mmap",
            Access::Read => "read",
        }
    }

    /// What [`VolumeFile::open`] uses: [`set_default_access`]'s choice, else
    /// [`Access::Read`] when `NEBULON_NO_MMAP` is set to anything but `0` or nothing, else
    /// [`Access::Map`].
    pub fn default_for_process() -> Self {
        match DEFAULT_ACCESS.load(Ordering::Relaxed) {
            1 => Access::Map,
            2 => Access::Read,
            _ => match std::env::var("NEBULON_NO_MMAP") {
                Ok(v) if !v.is_empty() && v != "0" => Access::Read,
                _ => Access::Map,
            },
        }
    }
}

/// 0: not set (the environment decides), 1: map, 2: read.
static DEFAULT_ACCESS: AtomicU8 = AtomicU8::new(0);

/// Sets the access every later [`VolumeFile::open`] in this process uses (`bench load`
/// alternates the two to compare them).
pub fn set_default_access(access: Access) {
    let v = match access {
        Access::Map => 1,
        Access::Read => 2,
    };
    DEFAULT_ACCESS.store(v, Ordering::Relaxed);
}

/// A validated `.vol` file, open for reading its voxels slab by slab.
#[derive(Debug)]
pub struct VolumeFile {
    path: PathBuf,
    dims: [u32; 3],
    file: File,
    /// The length when opened (validated against the dimensions).
    len: u64,
    /// The file's map, when it is read through one.
    map: Option<GuardedMap>,
}

/// Bytes per read of [`VolumeFile::stats`] and [`VolumeFile::read_voxels`].
const READ_CHUNK: usize = 4 << 20;

impl VolumeFile {
    /// Opens and validates `path`, mapped unless the process says otherwise
    /// ([`Access::default_for_process`]). Nothing is read beyond the header until voxels
    /// are read.
    pub fn open(path: &Path) -> Result<Self, VolumeError> {
        Self::open_with(path, Access::default_for_process())
    }

    /// Opens and validates `path`, reading it as `access` says where it can: a file that
    /// cannot be mapped is read with positioned reads ([`Self::access`] tells which).
    pub fn open_with(path: &Path, access: Access) -> Result<Self, VolumeError> {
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
        let mut header = [0u8; HEADER_BYTES];
        let this = Self {
            path: path.to_owned(),
            dims: [1, 1, 1],
            file,
            len,
            map: None,
        };
        this.read_at(0, &mut header)?;
        let dims = validate(path, &header, len)?;
        let map = match access {
            Access::Read => None,
            Access::Map => GuardedMap::new(&this.file)
                .inspect_err(|e| {
                    log::debug!("{}: not mapped ({e}); read instead", path.display());
                })
                .ok(),
        };
        Ok(Self { dims, map, ..this })
    }

    /// How this file's voxels are read.
    pub fn access(&self) -> Access {
        if self.map.is_some() {
            Access::Map
        } else {
            Access::Read
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }

    /// Bytes of one z-slice.
    pub fn slice_bytes(&self) -> usize {
        self.dims[0] as usize * self.dims[1] as usize * BYTES_PER_VOXEL
    }

    /// Hands the voxels of z-slices `z0..z1` to `f`: a slice of the map, or read into
    /// `scratch` (resized to fit) where the file is not mapped. A file that shrank since it
    /// was opened is a [`VolumeError::Changed`], and `f`'s result is dropped.
    pub fn with_slices<R>(
        &self,
        z0: u32,
        z1: u32,
        scratch: &mut Vec<u8>,
        f: impl FnOnce(&[u8]) -> R,
    ) -> Result<R, VolumeError> {
        let (start, end) = self.slice_range(z0, z1);
        let Some(map) = &self.map else {
            scratch.resize((end - start) as usize, 0);
            self.read_at(start, scratch)?;
            return Ok(f(scratch));
        };
        let bytes = map
            .bytes()
            .get(start as usize..end as usize)
            .expect("the map covers the validated length");
        let r = f(bytes);
        // A truncation either faulted (the guard's flag) or ended inside a page that still
        // reads as zeros; the length tells the second.
        let found = self.file.metadata().map_or(0, |m| m.len());
        if map.faulted() || found < self.len {
            return Err(VolumeError::Changed {
                path: self.path.clone(),
                expected: self.len,
                found,
                start,
                end,
            });
        }
        Ok(r)
    }

    /// Copies the voxels of z-slices `z0..z1` into `out` (resized to fit). A file that
    /// shrank since it was opened is a [`VolumeError::Changed`].
    pub fn read_slices(&self, z0: u32, z1: u32, out: &mut Vec<u8>) -> Result<(), VolumeError> {
        if self.map.is_none() {
            return self.with_slices(z0, z1, out, |_| ());
        }
        out.clear();
        self.with_slices(z0, z1, &mut Vec::new(), |src| out.extend_from_slice(src))
    }

    /// The byte range of z-slices `z0..z1` (clamped to the volume) in the file.
    fn slice_range(&self, z0: u32, z1: u32) -> (u64, u64) {
        let n = self.slice_bytes() as u64;
        let (z0, z1) = (z0.min(self.dims[2]), z1.min(self.dims[2]).max(z0));
        let start = HEADER_BYTES as u64 + z0 as u64 * n;
        (start, start + (z1 - z0) as u64 * n)
    }

    /// All voxels in memory (for the CPU reference and `vol info`-sized uses; uploads read
    /// slabs instead).
    pub fn read_voxels(&self) -> Result<Vec<u8>, VolumeError> {
        let mut all = Vec::new();
        self.read_slices(0, self.dims[2], &mut all)?;
        Ok(all)
    }

    /// Fills `buf` from byte `offset`; a short read means the file shrank.
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> Result<(), VolumeError> {
        let end = offset + buf.len() as u64;
        let mut done = 0usize;
        while done < buf.len() {
            let at = offset + done as u64;
            match read_at(&self.file, &mut buf[done..], at) {
                Ok(0) => {
                    let found = self.file.metadata().map_or(at, |m| m.len());
                    return Err(VolumeError::Changed {
                        path: self.path.clone(),
                        expected: self.len,
                        found,
                        start: offset,
                        end,
                    });
                }
                Ok(k) => done += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(source) => {
                    return Err(VolumeError::Read {
                        path: self.path.clone(),
                        start: offset,
                        end,
                        source,
                    });
                }
            }
        }
        Ok(())
    }

    /// The file's size in bytes when it was opened, header included.
    pub fn file_bytes(&self) -> u64 {
        self.len
    }

    /// One pass over the voxels, a chunk at a time: non-zero fraction and per-channel
    /// min/mean/max.
    pub fn stats(&self) -> Result<VolumeStats, VolumeError> {
        let mut acc = StatsAccumulator::default();
        let per_chunk = (READ_CHUNK / self.slice_bytes().max(1)).max(1) as u32;
        let mut buf = Vec::new();
        let mut z = 0;
        while z < self.dims[2] {
            let z1 = (z + per_chunk).min(self.dims[2]);
            self.read_slices(z, z1, &mut buf)?;
            acc.add(&buf);
            z = z1;
        }
        Ok(acc.finish(self.dims, self.len))
    }
}

#[cfg(unix)]
fn read_at(file: &File, buf: &mut [u8], offset: u64) -> std::io::Result<usize> {
    std::os::unix::fs::FileExt::read_at(file, buf, offset)
}

#[cfg(windows)]
fn read_at(file: &File, buf: &mut [u8], offset: u64) -> std::io::Result<usize> {
    std::os::windows::fs::FileExt::seek_read(file, buf, offset)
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
        let mut acc = StatsAccumulator::default();
        acc.add(voxels);
        acc.finish(dims, bytes)
    }
}

/// [`VolumeStats`] over voxels that arrive in chunks (whole voxels each).
#[derive(Debug)]
struct StatsAccumulator {
    min: [u8; 3],
    max: [u8; 3],
    sum: [u64; 3],
    nonzero: u64,
    voxels: u64,
}

impl Default for StatsAccumulator {
    fn default() -> Self {
        Self {
            min: [u8::MAX; 3],
            max: [0; 3],
            sum: [0; 3],
            nonzero: 0,
            voxels: 0,
        }
    }
}

impl StatsAccumulator {
    fn add(&mut self, voxels: &[u8]) {
        for v in voxels.chunks_exact(BYTES_PER_VOXEL) {
            for (c, &x) in v.iter().enumerate() {
                self.min[c] = self.min[c].min(x);
                self.max[c] = self.max[c].max(x);
                self.sum[c] += x as u64;
            }
            self.nonzero += u64::from(v[0] | v[1] | v[2] != 0);
        }
        self.voxels += (voxels.len() / BYTES_PER_VOXEL) as u64;
    }

    fn finish(self, dims: [u32; 3], bytes: u64) -> VolumeStats {
        let n = self.voxels.max(1) as f64;
        VolumeStats {
            dims,
            bytes,
            nonzero_fraction: self.nonzero as f64 / n,
            min: self.min,
            mean: self.sum.map(|s| s as f64 / n),
            max: self.max,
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

/// Writes a whole volume to `path` atomically (see [`write_atomically`]).
pub fn write_atomic(path: &Path, dims: [u32; 3], voxels: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    write_atomically(path, |f| {
        f.write_all(&encode_header(dims))?;
        f.write_all(voxels)
    })
}

/// Every writer of volumes and their side files writes through the project's one atomic
/// write (`crate::fsutil`): a crash or a full disk never leaves a truncated file where a
/// loader looks, and two writers racing for one cache entry never share a temporary file.
pub use crate::fsutil::write_atomically;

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
        assert_eq!(vol.read_voxels().expect("read"), voxels);
        let mut slab = Vec::new();
        vol.read_slices(1, 2, &mut slab).expect("read");
        assert_eq!(slab, &voxels[18..36]);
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
    fn issue_11_a_file_that_shrinks_after_open_is_an_error_naming_file_and_sizes() {
        let path = tmp("shrinks.vol");
        let voxels = vec![9u8; 4 * 4 * 4 * 3];
        write(&path, [4, 4, 4], &voxels).expect("write");
        let vol = VolumeFile::open(&path).expect("open");
        let mut slab = Vec::new();
        vol.read_slices(0, 1, &mut slab)
            .expect("the first slice reads");
        // Another program truncates the file: later reads fail, the process lives on.
        std::fs::File::options()
            .write(true)
            .open(&path)
            .and_then(|f| f.set_len(100))
            .expect("truncate");
        let err = vol.read_slices(2, 4, &mut slab).expect_err("shrunk");
        assert!(
            matches!(
                err,
                VolumeError::Changed {
                    expected: 204,
                    found: 100,
                    start: 108,
                    end: 204,
                    ..
                }
            ),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("204")
                && msg.contains("100")
                && msg.ends_with(&path.display().to_string()),
            "{msg}"
        );
        assert!(vol.read_voxels().is_err());
        assert!(vol.stats().is_err());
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
