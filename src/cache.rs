//! The user's cache folder, where everything Nebulon derives on first use lives (the
//! bundled universe written out, generated demo volumes, converted `.cmod` models,
//! reconstructed photographs, a large file's coarse levels), and the one content hash that
//! names its entries. A ground room: `bundled` and `volume` both build on it, neither on
//! the other's cache.
//!
//! Each derived entry is keyed by what made it: its inputs, the producer's version number,
//! and a hash of the producer's source files that `build.rs` computes ([`source_hash`]),
//! so a changed generator, converter or reconstructor never serves an older volume, even
//! where nobody bumped the version.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod sources {
    include!(concat!(env!("OUT_DIR"), "/source_hashes.rs"));
}

/// A producer of cached volumes, whose source files `build.rs` hashes.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Producer {
    /// `volume/generate.rs` and `volume/generate/` (and the `.vol` writer).
    Generator,
    /// `volume/cmod/` (and the `.vol` writer).
    CmodConverter,
    /// `volume/reconstruct/` and `imagery/` (and the `.vol` writer).
    Reconstruction,
}

/// FNV-1a over the producer's source files, computed by `build.rs` at build time.
pub fn source_hash(producer: Producer) -> u64 {
    match producer {
        Producer::Generator => sources::GENERATOR,
        Producer::CmodConverter => sources::CMOD,
        Producer::Reconstruction => sources::RECONSTRUCTION,
    }
}

static PROCESS_DIR: OnceLock<PathBuf> = OnceLock::new();

/// The cache folder: the one set for this process by [`use_for_process`], else
/// `NEBULON_CACHE_DIR`, else the user's cache folder (`~/.cache/nebulon` on Linux; a temp
/// folder in the library's unit tests). Never the source tree.
pub fn cache_dir() -> PathBuf {
    if let Some(dir) = PROCESS_DIR.get() {
        return dir.clone();
    }
    if let Ok(dir) = std::env::var("NEBULON_CACHE_DIR") {
        return PathBuf::from(dir);
    }
    if cfg!(test) {
        // The library's own unit tests never touch the user's cache. Every entry is keyed
        // by its content or its producer's sources, so runs of different builds can share
        // this folder.
        return std::env::temp_dir().join("nebulon-unit-test-cache");
    }
    directories::ProjectDirs::from("org", "Nebulon", "nebulon").map_or_else(
        || std::env::temp_dir().join("nebulon-cache"),
        |d| d.cache_dir().to_path_buf(),
    )
}

/// Fixes this process's cache folder to `dir` without touching the environment (which
/// other threads may be reading): what a test binary calls before anything is cached.
/// Once set it stays; a second call with another folder returns the one in force.
pub fn use_for_process(dir: &Path) -> Result<(), PathBuf> {
    let set = PROCESS_DIR.get_or_init(|| dir.to_owned());
    if set == dir { Ok(()) } else { Err(set.clone()) }
}

/// 64-bit FNV-1a of `bytes`: the content hash in the names of cache entries.
pub fn content_hash(bytes: &[u8]) -> u64 {
    fnv_1a(0xcbf2_9ce4_8422_2325, bytes)
}

/// FNV-1a over several byte strings, each prefixed by its length so that no two splits of
/// the same bytes collide: a key over several inputs.
pub fn content_hash_parts(parts: &[&[u8]]) -> u64 {
    parts.iter().fold(0xcbf2_9ce4_8422_2325, |h, p| {
        fnv_1a(fnv_1a(h, &(p.len() as u64).to_le_bytes()), p)
    })
}

fn fnv_1a(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_1a_reference_values() {
        // The FNV-1a 64-bit test vectors (Fowler, Noll, Vo; IETF draft-eastlake-fnv).
        assert_eq!(content_hash(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(content_hash(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(content_hash(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn parts_are_delimited() {
        assert_ne!(
            content_hash_parts(&[b"ab", b"c"]),
            content_hash_parts(&[b"a", b"bc"])
        );
    }

    /// The generator's key is FNV-1a over its source files' names and bytes, recomputed
    /// here from the files themselves: so any edit to them changes every generated entry's
    /// name, and a stale volume can never be found.
    #[test]
    fn issue_29_the_generators_source_hash_covers_its_sources() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files = vec![
            "src/volume/format.rs".to_owned(),
            "src/volume/generate.rs".to_owned(),
        ];
        for entry in std::fs::read_dir(root.join("src/volume/generate")).expect("generate/") {
            let name = entry
                .expect("entry")
                .file_name()
                .to_string_lossy()
                .into_owned();
            files.push(format!("src/volume/generate/{name}"));
        }
        files.sort();
        let mut h = 0xcbf2_9ce4_8422_2325;
        for rel in &files {
            h = fnv_1a(h, rel.as_bytes());
            h = fnv_1a(h, &std::fs::read(root.join(rel)).expect("a source file"));
        }
        assert_eq!(source_hash(Producer::Generator), h, "{files:?}");
    }

    #[test]
    fn every_producer_has_its_own_source_hash() {
        let all = [
            Producer::Generator,
            Producer::CmodConverter,
            Producer::Reconstruction,
        ]
        .map(source_hash);
        assert!(all[0] != all[1] && all[1] != all[2] && all[0] != all[2]);
    }
}
