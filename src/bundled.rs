//! The bundled universe travels inside the binary: `build.rs` embeds every file of
//! `catalogs/` (the demo nebulae with their photographs, Celestia's deep sky, the star
//! catalogs), and [`root`] writes them out into the user's cache folder (`bundled-HASH/`,
//! named by their content hash). Everything downstream then reads ordinary files: a Mesh
//! resolves beside its catalog, a photograph is a path, as for any add-on a user brings. A
//! `cargo install`ed binary keeps working after the checkout is gone.
//!
//! The copy is not trusted because it exists: at every start each file is compared with
//! the bytes embedded in the binary (its length, then its contents: about 7.5 MB read from
//! the page cache, a few milliseconds), and a file that is missing, truncated or edited is
//! written out again. Each file is written through the one atomic write
//! (`crate::fsutil`), so two processes starting at once, or one repairing while another
//! reads, never see half a file.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod generated {
    include!(concat!(env!("OUT_DIR"), "/bundled_files.rs"));
}

/// The embedded files: paths relative to the repository root (`catalogs/nebulae.dsc`), and
/// their bytes.
pub fn files() -> &'static [(&'static str, &'static [u8])] {
    generated::FILES
}

/// The folder that holds the bundled files, checked against the embedded bytes and written
/// out where it differs, on first use in this process ([`write_out`]).
pub fn root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let dir = crate::cache::cache_dir().join(format!("bundled-{}", generated::HASH));
        let started = std::time::Instant::now();
        let result = write_out(&dir);
        log::debug!(
            "bundled universe checked in {:.1} ms: {}",
            started.elapsed().as_secs_f64() * 1e3,
            dir.display()
        );
        if let Err(e) = result {
            // Reading the files then fails where they are used, with their paths.
            log::error!(
                "cannot write the bundled universe to {}: {e}",
                dir.display()
            );
        }
        dir
    })
}

/// The bundled catalogs (`catalogs/`): the whole default universe.
pub fn catalog_dir() -> PathBuf {
    root().join("catalogs")
}

const COMPLETE: &str = ".complete";

/// Whether `path` lies inside a copy of this binary's bundled files, wherever it was
/// written out (another cache folder than this process's, too): the copy's marker holds
/// the content hash.
pub fn contains(path: &Path) -> bool {
    let Ok(path) = path.canonicalize() else {
        return false;
    };
    path.ancestors()
        .any(|dir| std::fs::read_to_string(dir.join(COMPLETE)).is_ok_and(|h| h == generated::HASH))
}

/// Makes `dir` hold every embedded file as embedded: each one missing or different is
/// written (again), then the marker. Returns how many files were written.
pub fn write_out(dir: &Path) -> std::io::Result<usize> {
    let marked = std::fs::read_to_string(dir.join(COMPLETE)).is_ok_and(|h| h == generated::HASH);
    let mut written = 0;
    for (rel, bytes) in files() {
        let path = dir.join(rel);
        if same_bytes(&path, bytes) {
            continue;
        }
        if let Some(p) = path.parent() {
            std::fs::create_dir_all(p)?;
        }
        crate::fsutil::write_bytes_atomically(&path, bytes)?;
        written += 1;
        if marked {
            log::warn!(
                "the bundled file {} was missing or damaged: written again",
                path.display()
            );
        }
    }
    if !marked {
        crate::fsutil::write_bytes_atomically(&dir.join(COMPLETE), generated::HASH.as_bytes())?;
    }
    Ok(written)
}

/// Whether the file at `path` holds exactly `want` (read in blocks, not all at once).
fn same_bytes(path: &Path, want: &[u8]) -> bool {
    use std::io::Read as _;
    let Ok(mut file) = std::fs::File::open(path) else {
        return false;
    };
    if file.metadata().map(|m| m.len()).ok() != Some(want.len() as u64) {
        return false;
    }
    let mut buf = vec![0u8; 1 << 16];
    let mut at = 0;
    while at < want.len() {
        let n = (want.len() - at).min(buf.len());
        if file.read_exact(&mut buf[..n]).is_err() || buf[..n] != want[at..at + n] {
            return false;
        }
        at += n;
    }
    // Nothing after the end (the file grew since its length was read).
    file.read(&mut buf[..1]).is_ok_and(|n| n == 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every file of the source tree's `catalogs/` is embedded, byte for byte
    /// (the walk of the source tree here is this test's own).
    #[test]
    fn every_bundled_file_is_embedded_and_written_out_as_it_is() {
        let src = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut on_disk = Vec::new();
        for folder in ["catalogs"] {
            let mut stack = vec![src.join(folder)];
            while let Some(dir) = stack.pop() {
                for e in std::fs::read_dir(&dir).expect("a bundled folder").flatten() {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if name.starts_with('.') || name.ends_with('~') || name.ends_with(".vol") {
                        continue;
                    }
                    if e.path().is_dir() {
                        stack.push(e.path());
                    } else {
                        on_disk.push(e.path());
                    }
                }
            }
        }
        assert!(on_disk.len() >= 5, "{on_disk:?}");
        assert_eq!(files().len(), on_disk.len());
        for path in on_disk {
            let rel = path.strip_prefix(src).expect("below the source tree");
            let written = root().join(rel);
            let (want, got) = (std::fs::read(&path), std::fs::read(&written));
            assert!(
                want.is_ok() && want.ok() == got.ok(),
                "{} differs from its copy {}",
                path.display(),
                written.display()
            );
        }
        assert!(catalog_dir().join("nebulae.dsc").is_file());
        assert!(contains(&catalog_dir()) && contains(&catalog_dir().join("ngc7009.png")));
        assert!(!contains(Path::new(env!("CARGO_MANIFEST_DIR"))));
    }
}
