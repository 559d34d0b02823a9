//! Embeds the bundled universe (`catalogs/`: catalogs, star catalogs, photographs) in the
//! binary, so that an installed `nebulon` finds it without the source tree
//! (`src/bundled.rs` writes it out on first use). Generates `$OUT_DIR/bundled_files.rs`:
//! every file below that folder, in sorted order, with a content hash that names the copy.
//! Also `$OUT_DIR/source_hashes.rs`: a hash of the source files of each producer of cached
//! volumes (`src/cache.rs` keys its entries by it, so an edited generator never serves an
//! older volume).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const FOLDERS: [&str; 1] = ["catalogs"];

/// Each producer of cached volumes and the sources whose bytes decide its output (the
/// `.vol` writer in each).
const PRODUCERS: [(&str, &[&str]); 3] = [
    (
        "GENERATOR",
        &[
            "src/volume/generate.rs",
            "src/volume/generate",
            "src/volume/format.rs",
        ],
    ),
    ("CMOD", &["src/volume/cmod", "src/volume/format.rs"]),
    (
        "RECONSTRUCTION",
        &[
            "src/volume/reconstruct",
            "src/imagery",
            "src/volume/format.rs",
        ],
    ),
];

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let mut files = Vec::new();
    for folder in FOLDERS {
        println!("cargo:rerun-if-changed={folder}");
        walk(&root, &root.join(folder), &mut files);
    }
    files.sort();
    // FNV-1a over names and contents: which copy of the universe this binary carries.
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut fnv = |bytes: &[u8]| {
        for &b in bytes {
            hash ^= u64::from(b);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    };
    let mut code = String::from("pub(crate) static FILES: &[(&str, &[u8])] = &[\n");
    for rel in &files {
        let bytes = std::fs::read(root.join(rel)).expect("a bundled file is readable");
        fnv(rel.as_bytes());
        fnv(&(bytes.len() as u64).to_le_bytes());
        fnv(&bytes);
        // Through the crate's own manifest folder, resolved when the crate is compiled: a
        // target folder copied from another checkout then still embeds this checkout's
        // files (rustc tracks them), not the other's, even if this output is reused.
        writeln!(
            code,
            "    ({rel:?}, include_bytes!(concat!(env!(\"CARGO_MANIFEST_DIR\"), {:?}))),",
            format!("/{rel}")
        )
        .expect("writing to a String");
    }
    code.push_str("];\n");
    writeln!(code, "pub(crate) const HASH: &str = \"{hash:016x}\";").expect("writing to a String");
    let out =
        PathBuf::from(std::env::var("OUT_DIR").expect("set by cargo")).join("bundled_files.rs");
    std::fs::write(out, code).expect("OUT_DIR is writable");
    source_hashes(&root);
}

/// FNV-1a over the names and bytes of each producer's source files, sorted.
fn source_hashes(root: &Path) {
    let mut code = String::new();
    for (name, sources) in PRODUCERS {
        let mut files = Vec::new();
        for source in sources {
            println!("cargo:rerun-if-changed={source}");
            let path = root.join(source);
            if path.is_dir() {
                walk(root, &path, &mut files);
            } else {
                files.push(source.to_string());
            }
        }
        files.sort();
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for rel in &files {
            let bytes = std::fs::read(root.join(rel)).expect("a source file is readable");
            for &b in rel.as_bytes().iter().chain(&bytes) {
                hash ^= u64::from(b);
                hash = hash.wrapping_mul(0x0100_0000_01b3);
            }
        }
        writeln!(code, "pub(super) const {name}: u64 = 0x{hash:016x};")
            .expect("writing to a String");
    }
    let out =
        PathBuf::from(std::env::var("OUT_DIR").expect("set by cargo")).join("source_hashes.rs");
    std::fs::write(out, code).expect("OUT_DIR is writable");
}

/// Every regular file below `dir`, as a `/`-separated path relative to `root`; dot files,
/// editor leftovers and volumes (generated into the cache, never shipped) are skipped.
fn walk(root: &Path, dir: &Path, files: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || name.ends_with('~') || name.ends_with(".vol") {
            continue;
        }
        if path.is_dir() {
            walk(root, &path, files);
        } else if path.is_file() {
            let rel = path.strip_prefix(root).expect("below the root");
            let parts: Vec<_> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect();
            files.push(parts.join("/"));
        }
    }
}
