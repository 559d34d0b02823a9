//! Issue 29: the bundled universe written out into the cache is checked against the bytes
//! embedded in the binary at every start, not trusted because its marker exists: a file
//! edited, truncated or deleted in `bundled-HASH/` is written out again.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_nebulon");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "nebulon-issue29-bundled-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The bundled copy below a cache folder (the one folder named `bundled-…`).
fn copy_in(cache: &Path) -> PathBuf {
    let found: Vec<PathBuf> = std::fs::read_dir(cache)
        .expect("cache")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("bundled-"))
        })
        .collect();
    assert_eq!(found.len(), 1, "{found:?}");
    found[0].clone()
}

/// The source tree's copy of a bundled file: what the cache must hold.
fn source(rel: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).expect(rel)
}

/// Damages four files in four ways: an edit of the same length, a truncation, an appended
/// line, a deletion.
fn damage(copy: &Path) {
    let edit = copy.join("catalogs/nebulae.dsc");
    let mut bytes = std::fs::read(&edit).expect("read");
    bytes[100] ^= 0x20;
    std::fs::write(&edit, bytes).expect("edit");
    let cut = copy.join("catalogs/stars.dat");
    let len = std::fs::metadata(&cut).expect("stat").len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&cut)
        .expect("open")
        .set_len(len / 2)
        .expect("truncate");
    let grown = copy.join("catalogs/globulars.dsc");
    let mut bytes = std::fs::read(&grown).expect("read");
    bytes.extend(b"Globular \"X\" { }\n");
    std::fs::write(&grown, bytes).expect("grow");
    std::fs::remove_file(copy.join("catalogs/ngc7009.png")).expect("delete");
}

fn assert_whole(copy: &Path) {
    for rel in [
        "catalogs/nebulae.dsc",
        "catalogs/stars.dat",
        "catalogs/globulars.dsc",
        "catalogs/ngc7009.png",
    ] {
        let got = std::fs::read(copy.join(rel)).unwrap_or_default();
        assert!(
            got == source(rel),
            "{rel} is not restored ({} bytes)",
            got.len()
        );
    }
}

#[test]
fn issue_29_a_damaged_bundled_copy_is_written_again_at_the_next_start() {
    let cache = tmp("cli");
    // Any command that reads the bundled universe writes it out.
    let find = || {
        let o = Command::new(BIN)
            .args(["catalog", "find", "NGC 7009", "--json"])
            .env("NEBULON_CACHE_DIR", &cache)
            .output()
            .expect("runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let doc: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
        assert_eq!(doc["name"], "NGC 7009");
    };
    find();
    let copy = copy_in(&cache);
    assert_whole(&copy);
    damage(&copy);
    find();
    assert_whole(&copy);
}

#[test]
fn issue_29_write_out_rewrites_only_what_differs() {
    let dir = tmp("lib").join("bundled");
    let all = nebulon::bundled::files().len();
    assert_eq!(nebulon::bundled::write_out(&dir).expect("first"), all);
    assert_eq!(nebulon::bundled::write_out(&dir).expect("again"), 0);
    damage(&dir);
    // A file beside the bundled ones (a generated volume) is left alone.
    std::fs::write(dir.join("catalogs/m2-9.vol"), b"generated").expect("write");
    assert_eq!(nebulon::bundled::write_out(&dir).expect("repair"), 4);
    assert_whole(&dir);
    assert_eq!(
        std::fs::read(dir.join("catalogs/m2-9.vol")).expect("kept"),
        b"generated"
    );
    assert_eq!(nebulon::bundled::write_out(&dir).expect("whole"), 0);
    // No temporary file is left beside them.
    let stray: Vec<String> = std::fs::read_dir(dir.join("catalogs"))
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}
