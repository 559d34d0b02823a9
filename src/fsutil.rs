//! Writing files and folders so that a reader never sees half of one: the project's one
//! atomic-write mechanism, under every writer whose output another run reads back (volumes
//! and their side files in the cache, `settings.toml`, the bundled universe written out,
//! an add-on folder). It imports nothing from the crate: every layer may use it.
//!
//! The new bytes go to a hidden temporary name beside the destination, unique to this
//! process *and* this call (`.NAME.PID-N.tmp`), so two writers racing for one destination,
//! in two processes or two threads of one, never share a temporary file and the last to
//! finish wins whole. A file is flushed to the disk (`fsync`) before it is renamed over the
//! destination, so a crash leaves the old file or the new one, never a truncated one. On
//! any error the temporary file (or folder) is removed and the destination is untouched.

use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A hidden name beside `path` that no other writer uses: `.NAME.PID-N.tmp`.
pub fn temp_beside(path: &Path) -> std::io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let file_name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("the path has no file name: {}", path.display()),
        )
    })?;
    let mut name = std::ffi::OsString::from(".");
    name.push(file_name);
    name.push(format!(
        ".{}-{}.tmp",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    Ok(path.with_file_name(name))
}

/// Writes through `fill` into a temporary file beside `path`, flushes it to the disk and
/// renames it into place (see the module's paragraph). The folder must exist.
pub fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temp_beside(path)?;
    let result = (|| {
        let mut file = BufWriter::new(File::create(&tmp)?);
        fill(&mut file)?;
        file.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        // Best effort: the error that matters is the one being returned.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// [`write_atomically`] of a byte string.
pub fn write_bytes_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomically(path, |f| f.write_all(bytes))
}

/// A folder filled under a temporary name beside its destination and then moved there
/// ([`TempDir::publish`]); dropped unpublished (an error on the way), it is removed.
#[derive(Debug)]
pub struct TempDir {
    path: PathBuf,
}

impl TempDir {
    /// An empty temporary folder beside `dest` (whose parent must exist).
    pub fn beside(dest: &Path) -> std::io::Result<Self> {
        let path = temp_beside(dest)?;
        // A leftover of that name can only be a dead process's with the same id.
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir(&path)?;
        Ok(Self { path })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Moves the folder to `dest` in one rename; when `dest` is already a folder, each
    /// entry is renamed into it instead (replacing files of the same name, each whole).
    pub fn publish(self, dest: &Path) -> std::io::Result<()> {
        if !dest.exists() {
            return std::fs::rename(&self.path, dest);
        }
        if !dest.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                format!("{} exists and is not a folder", dest.display()),
            ));
        }
        for entry in std::fs::read_dir(&self.path)? {
            let entry = entry?;
            std::fs::rename(entry.path(), dest.join(entry.file_name()))?;
        }
        Ok(())
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        // Gone already when it was published whole; best effort otherwise.
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("nebulon-fsutil-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .expect("read_dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn temporary_names_differ_per_call_and_hide_beside_the_file() {
        let p = Path::new("/x/y/settings.toml");
        let (a, b) = (temp_beside(p).expect("a"), temp_beside(p).expect("b"));
        assert_ne!(a, b);
        assert_eq!(a.parent(), p.parent());
        let name = a.file_name().expect("name").to_string_lossy().into_owned();
        let pid = std::process::id();
        assert!(
            name.starts_with(&format!(".settings.toml.{pid}-")) && name.ends_with(".tmp"),
            "{name}"
        );
        assert!(temp_beside(Path::new("/")).is_err());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary_one() {
        let d = dir("fail");
        let p = d.join("f.txt");
        write_bytes_atomically(&p, b"old").expect("first");
        let e = write_atomically(&p, |f| {
            f.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        })
        .expect_err("fails");
        assert_eq!(e.to_string(), "disk full");
        assert_eq!(std::fs::read(&p).expect("read"), b"old");
        assert_eq!(names(&d), ["f.txt"]);
        write_bytes_atomically(&p, b"new").expect("second");
        assert_eq!(std::fs::read(&p).expect("read"), b"new");
        assert_eq!(names(&d), ["f.txt"]);
    }

    #[test]
    fn a_folder_appears_whole_or_not_at_all() {
        let d = dir("folder");
        let dest = d.join("addon");
        {
            let t = TempDir::beside(&dest).expect("tmp");
            std::fs::write(t.path().join("a"), b"1").expect("write");
            // Dropped without publishing: an error on the way.
        }
        assert!(names(&d).is_empty(), "{:?}", names(&d));
        let t = TempDir::beside(&dest).expect("tmp");
        std::fs::write(t.path().join("a"), b"1").expect("write");
        t.publish(&dest).expect("publish");
        assert_eq!(names(&d), ["addon"]);
        // Into an existing folder: entry by entry, others kept.
        std::fs::write(dest.join("keep"), b"k").expect("write");
        let t = TempDir::beside(&dest).expect("tmp");
        std::fs::write(t.path().join("a"), b"2").expect("write");
        t.publish(&dest).expect("publish");
        assert_eq!(names(&d), ["addon"]);
        assert_eq!(names(&dest), ["a", "keep"]);
        assert_eq!(std::fs::read(dest.join("a")).expect("read"), b"2");
        // Onto a file: refused, nothing left behind.
        let file = d.join("file");
        std::fs::write(&file, b"f").expect("write");
        let t = TempDir::beside(&file).expect("tmp");
        assert!(t.publish(&file).is_err());
        assert_eq!(names(&d), ["addon", "file"]);
    }
}
