//! The bundled universe travels inside the binary: `build.rs` embeds every file of
//! `catalogs/` (the demo nebulae with their photographs, Celestia's deep sky, the star
//! catalogs), and the first call here writes them out once into the user's cache
//! folder (`bundled-HASH/`, named by their content hash, written to a temporary folder and
//! renamed into place, so two processes starting at once never see half a copy). Everything
//! downstream then reads ordinary files: a Mesh resolves beside its catalog, a photograph
//! is a path, as for any add-on a user brings. A `cargo install`ed binary keeps working
//! after the checkout is gone.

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

/// The folder that holds the bundled files, written out on first use.
pub fn root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let dir = crate::cache::cache_dir().join(format!("bundled-{}", generated::HASH));
        if let Err(e) = write_out(&dir) {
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

fn write_out(dir: &Path) -> std::io::Result<()> {
    if dir.join(COMPLETE).exists() {
        return Ok(());
    }
    let parent = dir.parent().expect("a folder inside the cache folder");
    std::fs::create_dir_all(parent)?;
    let tmp = parent.join(format!(
        ".{}.tmp-{}",
        dir.file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("bundled"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    for (rel, bytes) in files() {
        let path = tmp.join(rel);
        if let Some(p) = path.parent() {
            std::fs::create_dir_all(p)?;
        }
        std::fs::write(&path, bytes)?;
    }
    std::fs::write(tmp.join(COMPLETE), generated::HASH)?;
    match std::fs::rename(&tmp, dir) {
        Ok(()) => Ok(()),
        // Another process finished first: its copy is the same bytes.
        Err(_) if dir.join(COMPLETE).exists() => {
            let _ = std::fs::remove_dir_all(&tmp);
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(e)
        }
    }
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
