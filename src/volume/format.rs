//! The `.vol` emission-volume format (SPEC §1.2): a 12-byte header of three little-endian
//! `u32` dimensions, then `W·H·D` RGB voxels, x fastest. There is no opacity: a byte `v`
//! is emission `v/255`.
//!
//! **Version 2: a dust channel** (issue 28). A volume may carry an extinction coefficient
//! per voxel beside its emission, for reflection and dark nebulae ([`crate::dust`]). Such a
//! file starts with a magic that no version-1 file can start with in practice:
//!
//! ```text
//! offset 0   b"NVOL"          (as a version-1 width this would be 1 280 267 854 voxels)
//! offset 4   u32 LE version   (2: emission and dust)
//! offset 8   u32 LE W, offset 12 H, offset 16 D
//! offset 20  u32 LE 0         (reserved; anything else is refused)
//! offset 24  W·H·D f32 LE dust κ, x fastest, then y, then z (4-byte aligned, so a map
//!            of it is a valid `&[f32]` and a slab uploads as an `R32Float` texture as is)
//! offset 24 + 4·W·H·D   W·H·D RGB voxels, exactly as in version 1
//! ```
//!
//! Exact length `24 + 7·W·H·D`. κ is the extinction coefficient in optical depth per
//! path-length unit of SPEC §3 (the box's longest edge is 1): a uniform κ across the
//! longest edge is an optical depth κ. Every κ is finite and `>= 0`; a slab holding any
//! other value is a [`VolumeError::BadDust`] naming the voxel's index, its value and the
//! path (the values are checked as they are read, like the shrink check, so opening reads
//! only the header). A file without the magic is version 1 and reads exactly as before,
//! byte for byte. A dust-only (dark) nebula is a version-2 file whose RGB voxels are 0.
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
/// The first four bytes of a version-2 (dusty) volume.
pub const DUSTY_MAGIC: [u8; 4] = *b"NVOL";
/// The version a dusty volume's header names.
pub const DUSTY_VERSION: u32 = 2;
/// Bytes before the first dust value of a version-2 volume.
pub const DUSTY_HEADER_BYTES: usize = 24;
/// Bytes per voxel of the dust channel (one `f32` LE).
pub const DUST_BYTES_PER_VOXEL: usize = 4;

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
    #[error("volume starts with NVOL but names version {found}, not {DUSTY_VERSION}: {path}")]
    UnknownVersion { path: PathBuf, found: u32 },
    #[error("dusty volume header's reserved word is {found}, not 0: {path}")]
    Reserved { path: PathBuf, found: u32 },
    #[error(
        "dusty volume {w}x{h}x{d} needs exactly {expected} bytes (24 + 7*{voxels}) but the file has {found} ({which}): {path}",
        voxels = (*expected - DUSTY_HEADER_BYTES as u64) / 7,
        which = if found < expected { "truncated" } else { "trailing bytes" }
    )]
    WrongDustyLength {
        path: PathBuf,
        w: u32,
        h: u32,
        d: u32,
        expected: u64,
        found: u64,
    },
    /// A dust value that is no extinction coefficient (negative, NaN or infinite).
    #[error(
        "dust voxel {index} (x {x}, y {y}, z {z}) has extinction {value}, not a finite value >= 0: {path}"
    )]
    BadDust {
        path: PathBuf,
        index: u64,
        x: u32,
        y: u32,
        z: u32,
        value: f32,
    },
}

/// What a volume file carries: its format version says whether the dust channel is there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    pub dims: [u32; 3],
    /// 1: the SPEC §1.2 layout (emission only); 2: emission and dust.
    pub version: u32,
}

impl Layout {
    pub fn has_dust(&self) -> bool {
        self.version == DUSTY_VERSION
    }

    fn voxels(&self) -> u64 {
        self.dims.iter().map(|&d| d as u64).product()
    }

    /// The byte offset of the first RGB voxel.
    pub fn emission_offset(&self) -> u64 {
        if self.has_dust() {
            DUSTY_HEADER_BYTES as u64 + DUST_BYTES_PER_VOXEL as u64 * self.voxels()
        } else {
            HEADER_BYTES as u64
        }
    }

    /// The byte offset of the first dust value (version 2 only).
    pub fn dust_offset(&self) -> Option<u64> {
        self.has_dust().then_some(DUSTY_HEADER_BYTES as u64)
    }
}

/// The 24-byte header of a version-2 (dusty) volume whose dimensions are `dims`.
pub fn encode_dusty_header(dims: [u32; 3]) -> [u8; DUSTY_HEADER_BYTES] {
    let mut header = [0u8; DUSTY_HEADER_BYTES];
    header[..4].copy_from_slice(&DUSTY_MAGIC);
    header[4..8].copy_from_slice(&DUSTY_VERSION.to_le_bytes());
    for (chunk, d) in header[8..20].chunks_exact_mut(4).zip(dims) {
        chunk.copy_from_slice(&d.to_le_bytes());
    }
    header
}

/// Validates a header of either version (`header` holds at least the file's first
/// [`DUSTY_HEADER_BYTES`] bytes where it has them) against the file length.
pub fn validate_layout(path: &Path, header: &[u8], file_len: u64) -> Result<Layout, VolumeError> {
    if !header.starts_with(&DUSTY_MAGIC) {
        return validate(path, header, file_len).map(|dims| Layout { dims, version: 1 });
    }
    let word = |i: usize| {
        header
            .get(4 * i..4 * i + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("slice of exactly four bytes")))
    };
    if header.len() < DUSTY_HEADER_BYTES || file_len < DUSTY_HEADER_BYTES as u64 {
        // A version word that is there is named; else the file is too short for any header.
        return Err(match word(1) {
            Some(v) if v != DUSTY_VERSION => VolumeError::UnknownVersion {
                path: path.to_owned(),
                found: v,
            },
            _ => VolumeError::NoHeader {
                path: path.to_owned(),
                found: file_len,
            },
        });
    }
    let word = |i| word(i).expect("the header is complete");
    if word(1) != DUSTY_VERSION {
        return Err(VolumeError::UnknownVersion {
            path: path.to_owned(),
            found: word(1),
        });
    }
    if word(5) != 0 {
        return Err(VolumeError::Reserved {
            path: path.to_owned(),
            found: word(5),
        });
    }
    let (w, h, d) = (word(2), word(3), word(4));
    if w == 0 || h == 0 || d == 0 {
        return Err(VolumeError::ZeroDimension {
            path: path.to_owned(),
            w,
            h,
            d,
        });
    }
    let expected = exact_len(
        path,
        [w, h, d],
        BYTES_PER_VOXEL + DUST_BYTES_PER_VOXEL,
        DUSTY_HEADER_BYTES,
    )?;
    if file_len != expected {
        return Err(VolumeError::WrongDustyLength {
            path: path.to_owned(),
            w,
            h,
            d,
            expected,
            found: file_len,
        });
    }
    Ok(Layout {
        dims: [w, h, d],
        version: DUSTY_VERSION,
    })
}

/// Checks dust bytes (f32 LE) whose first value is voxel `first` of a volume `dims`: the
/// first that is negative or not finite is a [`VolumeError::BadDust`].
pub fn check_dust(
    path: &Path,
    dims: [u32; 3],
    first: u64,
    bytes: &[u8],
) -> Result<(), VolumeError> {
    for (k, b) in bytes.chunks_exact(DUST_BYTES_PER_VOXEL).enumerate() {
        let value = f32::from_le_bytes(b.try_into().expect("chunk of four bytes"));
        if !(value.is_finite() && value >= 0.0) {
            let index = first + k as u64;
            let (w, h) = (dims[0] as u64, dims[1] as u64);
            return Err(VolumeError::BadDust {
                path: path.to_owned(),
                index,
                x: (index % w) as u32,
                y: (index / w % h) as u32,
                z: (index / (w * h)) as u32,
                value,
            });
        }
    }
    Ok(())
}

/// The header of a volume whose dimensions are `dims`.
pub fn encode_header(dims: [u32; 3]) -> [u8; HEADER_BYTES] {
    let mut header = [0u8; HEADER_BYTES];
    for (chunk, d) in header.chunks_exact_mut(4).zip(dims) {
        chunk.copy_from_slice(&d.to_le_bytes());
    }
    header
}

/// The exact length of a file of `dims` voxels of `bytes_per_voxel` after a `header`, or
/// the overflow error (a product beyond `u64`, or beyond what this machine can address).
fn exact_len(
    path: &Path,
    [w, h, d]: [u32; 3],
    bytes_per_voxel: usize,
    header: usize,
) -> Result<u64, VolumeError> {
    (w as u64)
        .checked_mul(h as u64)
        .and_then(|n| n.checked_mul(d as u64))
        .and_then(|n| n.checked_mul(bytes_per_voxel as u64))
        .and_then(|n| n.checked_add(header as u64))
        .filter(|&n| usize::try_from(n).is_ok())
        .ok_or_else(|| VolumeError::Overflow {
            path: path.to_owned(),
            w,
            h,
            d,
        })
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
    let expected = exact_len(path, [w, h, d], BYTES_PER_VOXEL, HEADER_BYTES)?;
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
    layout: Layout,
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
        let mut header = [0u8; DUSTY_HEADER_BYTES];
        let header_len = (len as usize).min(DUSTY_HEADER_BYTES);
        let this = Self {
            path: path.to_owned(),
            dims: [1, 1, 1],
            layout: Layout {
                dims: [1, 1, 1],
                version: 1,
            },
            file,
            len,
            map: None,
        };
        this.read_at(0, &mut header[..header_len])?;
        let layout = validate_layout(path, &header[..header_len], len)?;
        let dims = layout.dims;
        let map = match access {
            Access::Read => None,
            Access::Map => GuardedMap::new(&this.file)
                .inspect_err(|e| {
                    log::debug!("{}: not mapped ({e}); read instead", path.display());
                })
                .ok(),
        };
        Ok(Self {
            dims,
            layout,
            map,
            ..this
        })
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

    /// The file's version and what it carries.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Whether the file carries a dust channel (version 2).
    pub fn has_dust(&self) -> bool {
        self.layout.has_dust()
    }

    /// Bytes of one z-slice of the dust channel (`f32` LE per voxel).
    pub fn dust_slice_bytes(&self) -> usize {
        self.dims[0] as usize * self.dims[1] as usize * DUST_BYTES_PER_VOXEL
    }

    /// Hands the dust values (f32 LE bytes, x fastest) of z-slices `z0..z1` to `f`, the
    /// same way [`Self::with_slices`] hands emission: a slice of the map (4-byte aligned,
    /// `bytemuck::cast_slice` takes it as `&[f32]` there) or `scratch`. Every value is
    /// checked before `f` sees it ([`VolumeError::BadDust`]). `None` for a file without
    /// the channel.
    pub fn with_dust_slices<R>(
        &self,
        z0: u32,
        z1: u32,
        scratch: &mut Vec<u8>,
        f: impl FnOnce(&[u8]) -> R,
    ) -> Option<Result<R, VolumeError>> {
        let base = self.layout.dust_offset()?;
        let n = self.dust_slice_bytes() as u64;
        let (z0, z1) = (z0.min(self.dims[2]), z1.min(self.dims[2]).max(z0));
        let start = base + z0 as u64 * n;
        let first = z0 as u64 * (self.dims[0] as u64 * self.dims[1] as u64);
        Some(
            self.with_range(start, start + (z1 - z0) as u64 * n, scratch, |bytes| {
                check_dust(&self.path, self.dims, first, bytes).map(|()| f(bytes))
            })
            .and_then(|checked| checked),
        )
    }

    /// All dust values in memory, checked (`None` for a file without the channel).
    pub fn read_dust(&self) -> Option<Result<Vec<f32>, VolumeError>> {
        self.with_dust_slices(0, self.dims[2], &mut Vec::new(), |bytes| {
            bytes
                .chunks_exact(DUST_BYTES_PER_VOXEL)
                .map(|b| f32::from_le_bytes(b.try_into().expect("chunk of four bytes")))
                .collect()
        })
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
        self.with_range(start, end, scratch, f)
    }

    /// Hands bytes `start..end` of the file to `f`, mapped or read into `scratch`.
    fn with_range<R>(
        &self,
        start: u64,
        end: u64,
        scratch: &mut Vec<u8>,
        f: impl FnOnce(&[u8]) -> R,
    ) -> Result<R, VolumeError> {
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
        let start = self.layout.emission_offset() + z0 as u64 * n;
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
        let mut stats = acc.finish(self.dims, self.len);
        if self.has_dust() {
            let mut dust = DustAccumulator::default();
            let per_chunk = (READ_CHUNK / self.dust_slice_bytes().max(1)).max(1) as u32;
            let mut z = 0;
            while z < self.dims[2] {
                let z1 = (z + per_chunk).min(self.dims[2]);
                self.with_dust_slices(z, z1, &mut buf, |b| dust.add(b))
                    .expect("the file has a dust channel")?;
                z = z1;
            }
            stats.dust = Some(dust.finish());
        }
        Ok(stats)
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
    /// The dust channel, where the file has one (version 2); absent from the JSON of an
    /// emission-only file, whose output stays as it was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dust: Option<DustStats>,
}

/// The dust channel's extinction coefficients (optical depth per path-length unit).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct DustStats {
    pub format_version: u32,
    /// Fraction of voxels with κ > 0.
    pub nonzero_fraction: f64,
    pub min: f32,
    pub mean: f64,
    pub max: f32,
}

/// [`DustStats`] over checked dust bytes that arrive in chunks.
#[derive(Debug)]
struct DustAccumulator {
    min: f32,
    max: f32,
    sum: f64,
    nonzero: u64,
    voxels: u64,
}

impl Default for DustAccumulator {
    fn default() -> Self {
        Self {
            min: f32::INFINITY,
            max: 0.0,
            sum: 0.0,
            nonzero: 0,
            voxels: 0,
        }
    }
}

impl DustAccumulator {
    fn add(&mut self, bytes: &[u8]) {
        for b in bytes.chunks_exact(DUST_BYTES_PER_VOXEL) {
            let k = f32::from_le_bytes(b.try_into().expect("chunk of four bytes"));
            self.min = self.min.min(k);
            self.max = self.max.max(k);
            self.sum += k as f64;
            self.nonzero += u64::from(k > 0.0);
            self.voxels += 1;
        }
    }

    fn finish(self) -> DustStats {
        let n = self.voxels.max(1) as f64;
        DustStats {
            format_version: DUSTY_VERSION,
            nonzero_fraction: self.nonzero as f64 / n,
            min: self.min,
            mean: self.sum / n,
            max: self.max,
        }
    }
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
            dust: None,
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

/// Writes a whole in-memory version-2 volume: emission `voxels` (RGB) and dust `kappa`
/// (one extinction coefficient per voxel, x fastest), atomically (see
/// [`write_atomically`]). Values are written as given: a reader checks them.
pub fn write_dusty(
    path: &Path,
    dims: [u32; 3],
    voxels: &[u8],
    kappa: &[f32],
) -> std::io::Result<()> {
    use std::io::Write;
    let n: usize = dims.iter().map(|&d| d as usize).product();
    if voxels.len() != BYTES_PER_VOXEL * n || kappa.len() != n {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "a {}x{}x{} dusty volume needs {} emission bytes and {n} dust values, got {} and {}: {}",
                dims[0],
                dims[1],
                dims[2],
                BYTES_PER_VOXEL * n,
                voxels.len(),
                kappa.len(),
                path.display()
            ),
        ));
    }
    write_atomically(path, |f| {
        f.write_all(&encode_dusty_header(dims))?;
        for k in kappa {
            f.write_all(&k.to_le_bytes())?;
        }
        f.write_all(voxels)
    })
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

    fn dusty_fixture(name: &str) -> (PathBuf, Vec<u8>, Vec<f32>) {
        let path = tmp(name);
        let voxels: Vec<u8> = (0..3 * 2 * 4 * 3).map(|i| i as u8).collect();
        let kappa: Vec<f32> = (0..3 * 2 * 4).map(|i| 0.25 * i as f32).collect();
        write_dusty(&path, [3, 2, 4], &voxels, &kappa).expect("write");
        (path, voxels, kappa)
    }

    #[test]
    fn issue_28_dusty_round_trip_by_map_and_by_read() {
        let (path, voxels, kappa) = dusty_fixture("dusty.vol");
        let bytes = std::fs::read(&path).expect("read");
        // The layout as documented: magic, version, dims, reserved, dust, then RGB.
        assert_eq!(&bytes[..4], b"NVOL");
        assert_eq!(bytes.len(), 24 + 7 * 24);
        assert_eq!(u32::from_le_bytes(bytes[4..8].try_into().unwrap()), 2);
        assert_eq!(f32::from_le_bytes(bytes[28..32].try_into().unwrap()), 0.25);
        assert_eq!(&bytes[24 + 96..], &voxels[..]);
        for access in [Access::Map, Access::Read] {
            let vol = VolumeFile::open_with(&path, access).expect("open");
            assert!(vol.has_dust());
            assert_eq!(vol.dims(), [3, 2, 4]);
            assert_eq!(vol.read_voxels().expect("rgb"), voxels);
            assert_eq!(vol.read_dust().expect("channel").expect("dust"), kappa);
            let mut scratch = Vec::new();
            let slab: Vec<f32> = vol
                .with_dust_slices(1, 3, &mut scratch, |b| {
                    bytemuck::pod_collect_to_vec::<u8, f32>(b)
                })
                .expect("channel")
                .expect("slab");
            assert_eq!(slab, &kappa[6..18]);
            let mut slab = Vec::new();
            vol.read_slices(2, 3, &mut slab).expect("rgb slab");
            assert_eq!(slab, &voxels[36..54]);
            let s = vol.stats().expect("stats");
            let d = s.dust.expect("dust stats");
            assert_eq!((d.min, d.max, d.format_version), (0.0, 5.75, 2));
            assert!((d.mean - 2.875).abs() < 1e-12, "{}", d.mean);
            assert!((d.nonzero_fraction - 23.0 / 24.0).abs() < 1e-12);
        }
    }

    #[test]
    fn issue_28_an_emission_only_file_reads_as_before_and_has_no_dust() {
        let path = tmp("plain28.vol");
        let voxels: Vec<u8> = (0..2 * 2 * 2 * 3).map(|i| i as u8).collect();
        write(&path, [2, 2, 2], &voxels).expect("write");
        let vol = VolumeFile::open(&path).expect("open");
        assert_eq!(
            vol.layout(),
            Layout {
                dims: [2, 2, 2],
                version: 1
            }
        );
        assert!(vol.read_dust().is_none());
        assert_eq!(vol.read_voxels().expect("read"), voxels);
        let s = vol.stats().expect("stats");
        assert!(s.dust.is_none());
        let json = serde_json::to_string(&s).expect("json");
        assert!(!json.contains("dust"), "{json}");
    }

    #[test]
    fn issue_28_bad_dust_is_located() {
        for (bad, shown) in [(-0.5f32, "-0.5"), (f32::NAN, "NaN"), (f32::INFINITY, "inf")] {
            let path = tmp("bad-dust.vol");
            let mut kappa = vec![1.0f32; 24];
            kappa[17] = bad; // x 2, y 1, z 2 of 3x2x4
            write_dusty(&path, [3, 2, 4], &[0; 72], &kappa).expect("write");
            let vol = VolumeFile::open(&path).expect("the header is fine");
            let err = vol.read_dust().expect("channel").expect_err("bad value");
            assert!(
                matches!(
                    err,
                    VolumeError::BadDust {
                        index: 17,
                        x: 2,
                        y: 1,
                        z: 2,
                        ..
                    }
                ),
                "{err:?}"
            );
            let msg = err.to_string();
            assert!(
                msg.contains("17")
                    && msg.contains(shown)
                    && msg.ends_with(&path.display().to_string()),
                "{msg}"
            );
            assert!(vol.stats().is_err());
            // A slab that does not hold the bad voxel reads.
            assert!(
                vol.with_dust_slices(0, 1, &mut Vec::new(), |_| ())
                    .expect("ch")
                    .is_ok()
            );
        }
    }

    #[test]
    fn issue_28_dusty_lengths_versions_and_reserved_are_checked() {
        let (path, _, _) = dusty_fixture("dusty-len.vol");
        let good = std::fs::read(&path).expect("read");
        std::fs::write(&path, &good[..good.len() - 1]).expect("w");
        let msg = VolumeFile::open(&path).expect_err("short").to_string();
        assert!(
            msg.contains("192") && msg.contains("191") && msg.contains("truncated"),
            "{msg}"
        );
        std::fs::write(&path, [&good[..], &[0u8]].concat()).expect("w");
        let msg = VolumeFile::open(&path).expect_err("long").to_string();
        assert!(msg.contains("193") && msg.contains("trailing"), "{msg}");
        let mut v3 = good.clone();
        v3[4] = 3;
        std::fs::write(&path, &v3).expect("w");
        assert!(matches!(
            VolumeFile::open(&path),
            Err(VolumeError::UnknownVersion { found: 3, .. })
        ));
        let mut reserved = good.clone();
        reserved[20] = 1;
        std::fs::write(&path, &reserved).expect("w");
        assert!(matches!(
            VolumeFile::open(&path),
            Err(VolumeError::Reserved { found: 1, .. })
        ));
        std::fs::write(&path, &good[..20]).expect("w");
        assert!(matches!(
            VolumeFile::open(&path),
            Err(VolumeError::NoHeader { found: 20, .. })
        ));
        let mut zero = good;
        zero[12] = 0;
        std::fs::write(&path, &zero).expect("w");
        assert!(matches!(
            VolumeFile::open(&path),
            Err(VolumeError::ZeroDimension { h: 0, .. })
        ));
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
