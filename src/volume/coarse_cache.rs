//! The coarse mip levels of a volume file, cached so that a large volume shows within a
//! frame or two of coming into range (coarse first, #14): computing them needs a pass over
//! every voxel (0.1–0.2 s for 512³ from the page cache), reading them back needs a few
//! milliseconds. The first load of a file computes them during its full pass and stores
//! them here; every later load reads them before anything else.
//!
//! Each level is an ordinary `.vol` file (so it is read and checked by [`VolumeFile`]) in a
//! folder of Nebulon's cache named after the source file's name, length, modification time
//! and a hash of its full path: a file that changes gets a new folder, so stale levels are
//! never served. (The path hash is std's `DefaultHasher`, stable within one build; after a
//! toolchain change the levels are merely computed once more.) Anything missing, short or
//! of the wrong shape is a miss, never an error: the load computes the levels instead.

use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

use super::VolumeFile;
use super::format::write_atomic;

/// Bumped whenever the levels' definition changes, so old caches are never read.
const VERSION: u32 = 1;

/// One cached level: its number in the pyramid (0 = full resolution), its dimensions and its
/// RGB voxels (x fastest).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CachedLevel {
    pub level: u32,
    pub dims: [u32; 3],
    pub voxels: Vec<u8>,
}

/// The cache folder of the levels of `source`, or `None` when its metadata cannot be read.
pub fn folder_for(source: &Path) -> Option<PathBuf> {
    let meta = std::fs::metadata(source).ok()?;
    let modified = meta
        .modified()
        .ok()?
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?
        .as_nanos();
    let full = std::fs::canonicalize(source).unwrap_or_else(|_| source.to_owned());
    let mut hasher = std::hash::DefaultHasher::new();
    full.hash(&mut hasher);
    let stem: String = source
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .take(48)
        .collect();
    Some(
        crate::cache::cache_dir()
            .join(format!("coarse-v{VERSION}"))
            .join(format!(
                "{stem}-{}-{modified}-{:016x}",
                meta.len(),
                hasher.finish()
            )),
    )
}

fn level_path(folder: &Path, level: u32) -> PathBuf {
    folder.join(format!("level-{level}.vol"))
}

/// The levels `wanted` (level number, expected dimensions) of `source`, if every one of
/// them is cached with exactly those dimensions.
pub fn load(source: &Path, wanted: &[(u32, [u32; 3])]) -> Option<Vec<CachedLevel>> {
    let folder = folder_for(source)?;
    wanted
        .iter()
        .map(|&(level, dims)| {
            let file = VolumeFile::open(&level_path(&folder, level)).ok()?;
            (file.dims() == dims).then_some(())?;
            Some(CachedLevel {
                level,
                dims,
                voxels: file.read_voxels().ok()?,
            })
        })
        .collect()
}

/// Stores `levels` of `source` (each written atomically). A failure is logged and
/// otherwise ignored: the cache only saves time.
pub fn store(source: &Path, levels: &[CachedLevel]) {
    let Some(folder) = folder_for(source) else {
        return;
    };
    let result = std::fs::create_dir_all(&folder).and_then(|()| {
        levels
            .iter()
            .try_for_each(|l| write_atomic(&level_path(&folder, l.level), l.dims, &l.voxels))
    });
    if let Err(e) = result {
        log::warn!(
            "cannot cache the coarse levels of {} in {} ({e}); they are computed on each load",
            source.display(),
            folder.display()
        );
    }
}

/// Deletes the cached levels of `source` (benchmarks measure the first load too).
pub fn forget(source: &Path) {
    if let Some(folder) = folder_for(source) {
        let _ = std::fs::remove_dir_all(folder);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_round_trip_and_a_changed_file_misses() {
        let dir = std::env::temp_dir().join(format!("nebulon-coarse-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        // The source is unique to this process, so its cache folder is too.
        let src = dir.join("source.vol");
        super::super::format::write(&src, [4, 4, 4], &[7u8; 4 * 4 * 4 * 3]).expect("write");
        let levels = vec![
            CachedLevel {
                level: 1,
                dims: [2, 2, 2],
                voxels: vec![1; 2 * 2 * 2 * 3],
            },
            CachedLevel {
                level: 2,
                dims: [1, 1, 1],
                voxels: vec![2; 3],
            },
        ];
        store(&src, &levels);
        let wanted = [(1, [2, 2, 2]), (2, [1, 1, 1])];
        assert_eq!(load(&src, &wanted), Some(levels.clone()));
        // A wrong shape or a level never stored is a miss.
        assert_eq!(load(&src, &[(1, [2, 2, 1])]), None);
        assert_eq!(load(&src, &[(3, [1, 1, 1])]), None);
        // A rewritten source (another length) gets another folder.
        let before = folder_for(&src);
        super::super::format::write(&src, [4, 4, 5], &[7u8; 4 * 4 * 5 * 3]).expect("write");
        assert_ne!(folder_for(&src), before);
        assert_eq!(load(&src, &wanted), None);
        forget(&src);
        if let Some(old) = before {
            let _ = std::fs::remove_dir_all(old);
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}
