//! Celestia catalogs: `.dsc` deep-sky catalogs and the star catalogs (`.stc`, `stars.dat`,
//! `starnames.dat`); loading files and folders, the objects, and name lookup.
//!
//! - [`lexer`] and [`parser`] read the grammar of `shared/reference/celestia-dsc.md` §a and
//!   recover from errors (SPEC §1.1);
//! - [`object`] turns entries into [`DeepSkyObject`]s (keys, units, defaults);
//! - [`stars`] reads the star catalogs into a [`StarDatabase`] (its own name index);
//! - [`names`] splits names and applies Celestia's Greek rewrite;
//! - [`astro`] has the RA/Dec → universe-frame conversion and the units.
//!
//! The octree over deep-sky objects is [`crate::octree`], the one over stars
//! [`crate::star_octree`]; drawing them is `crate::gpu`, which this module does not know.
//!
//! Loading never fails on content: a syntax error is a [`Diagnostic`] in the file's
//! [`LoadReport`], every valid object before and after it is kept, and only I/O failures are
//! a [`CatalogError`].

pub mod addon;
pub mod astro;
pub(crate) mod lexer;
pub mod mesh_check;
pub mod names;
pub mod object;
pub(crate) mod parser;
pub mod stars;
pub mod summary;

use std::cell::Cell;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use serde::Serialize;

pub use astro::universe_from_equatorial;
pub use object::{
    DeepSkyObject, GalaxyType, NebulaType, ObjectKind, ObjectType, SourceLocation, UNKNOWN_ABS_MAG,
    resolve_mesh,
};

use lexer::Pos;
pub use stars::{Star, StarDatabase, StarKind};

#[derive(Debug, thiserror::Error)]
pub enum CatalogError {
    #[error("cannot read catalog: {source}: {}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
        })
    }
}

/// A located problem in a catalog file. Displays as `path:line:col: error: message`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Diagnostic {
    pub path: PathBuf,
    /// 1-based.
    pub line: u32,
    /// 1-based, in chars (not bytes).
    pub col: u32,
    pub severity: Severity,
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}: {}",
            self.path.display(),
            self.line,
            self.col,
            self.severity,
            self.message
        )
    }
}

/// What loading one file found.
#[derive(Clone, Debug, Serialize)]
pub struct LoadReport {
    pub path: PathBuf,
    /// Deep-sky objects loaded per type (every type is present, possibly with 0).
    pub counts: BTreeMap<ObjectType, usize>,
    /// Stars and barycenters added or replaced (both present, possibly with 0); a `.stc`
    /// `Modify` entry adds nothing and is not counted.
    pub star_counts: BTreeMap<StarKind, usize>,
    pub diagnostics: Vec<Diagnostic>,
}

impl LoadReport {
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Error)
    }

    pub fn warnings(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Warning)
    }

    /// Objects loaded from this file, deep-sky and stars.
    pub fn total(&self) -> usize {
        self.counts.values().sum::<usize>() + self.star_counts.values().sum::<usize>()
    }

    fn new(path: &Path, diagnostics: Vec<Diagnostic>) -> Self {
        LoadReport {
            path: path.to_path_buf(),
            counts: ObjectType::ALL.iter().map(|&t| (t, 0)).collect(),
            star_counts: StarKind::ALL.iter().map(|&k| (k, 0)).collect(),
            diagnostics,
        }
    }
}

/// What a file holds, by its name (Celestia's catalog files have fixed names or extensions).
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum CatalogFile {
    /// A binary `stars.dat` or `*.stars` (CELSTARS); loaded first.
    StarDatabase,
    /// `starnames.dat`; loaded after the binary catalogs.
    StarNames,
    /// `*.stc`; loaded after the names.
    Stars,
    /// `*.dsc`.
    DeepSky,
}

impl CatalogFile {
    /// The kind a folder walk loads this file as (case-insensitive), or None to skip it.
    pub fn of(path: &Path) -> Option<Self> {
        let name = path.file_name()?.to_str()?.to_ascii_lowercase();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match (name.as_str(), ext.as_deref()) {
            ("starnames.dat", _) => Some(Self::StarNames),
            ("stars.dat", _) | (_, Some("stars")) => Some(Self::StarDatabase),
            (_, Some("stc")) => Some(Self::Stars),
            (_, Some("dsc")) => Some(Self::DeepSky),
            _ => None,
        }
    }

    /// The kind of a file named explicitly: by name, else by content (a CELSTARS header),
    /// else `.dsc` whatever its extension.
    pub fn of_named(path: &Path, bytes: &[u8]) -> Self {
        Self::of(path).unwrap_or(if stars::celstars::looks_like(bytes) {
            Self::StarDatabase
        } else {
            Self::DeepSky
        })
    }
}

/// Which catalog a name found: an index into [`Catalog::objects`] or into
/// [`StarDatabase::stars`].
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum CatalogRef {
    DeepSky(usize),
    Star(usize),
}

/// Collects diagnostics for one file; columns are computed only here, when one is made.
pub(crate) struct Diags<'a> {
    bytes: &'a [u8],
    path: &'a Path,
    pub list: Vec<Diagnostic>,
    /// The last column computed: `(line_start, offset, col)`. Diagnostics come roughly in
    /// file order, so counting from the previous one keeps a file written on one long line
    /// (minified) linear instead of quadratic.
    last_col: Cell<(usize, usize, u32)>,
}

impl<'a> Diags<'a> {
    pub fn new(bytes: &'a [u8], path: &'a Path) -> Self {
        Diags {
            bytes,
            path,
            list: Vec::new(),
            last_col: Cell::new((0, 0, 1)),
        }
    }

    fn column(&self, pos: Pos) -> u32 {
        let (line_start, offset, col) = self.last_col.get();
        let chars = |from: usize, to: usize| {
            let span = &self.bytes[from.min(self.bytes.len())..to.min(self.bytes.len())];
            let n = if span.is_ascii() {
                span.len()
            } else {
                String::from_utf8_lossy(span).chars().count()
            };
            u32::try_from(n).unwrap_or(u32::MAX)
        };
        let c = if line_start != pos.line_start {
            lexer::column(self.bytes, pos)
        } else if pos.offset >= offset {
            col.saturating_add(chars(offset, pos.offset))
        } else {
            col.saturating_sub(chars(pos.offset, offset))
        };
        self.last_col.set((pos.line_start, pos.offset, c));
        c
    }

    /// `line:col` of a position, for messages that point elsewhere ("opened at 12:3").
    pub fn loc(&self, pos: Pos) -> String {
        format!("{}:{}", pos.line, self.column(pos))
    }

    fn push(&mut self, pos: Pos, severity: Severity, message: String) {
        let col = self.column(pos);
        self.list.push(Diagnostic {
            path: self.path.to_path_buf(),
            line: pos.line,
            col,
            severity,
            message,
        });
    }

    pub fn error(&mut self, pos: Pos, message: impl Into<String>) {
        self.push(pos, Severity::Error, message.into());
    }

    pub fn warning(&mut self, pos: Pos, message: impl Into<String>) {
        self.push(pos, Severity::Warning, message.into());
    }
}

/// Which object a name points to: an object index and the index of the name in its `names`.
#[derive(Copy, Clone, Debug)]
struct NameRef {
    object: u32,
    name: u32,
}

/// Every deep-sky object loaded so far, with Celestia's name index.
#[derive(Default, Debug)]
pub struct Catalog {
    objects: Vec<DeepSkyObject>,
    /// Case-folded name → the object that has it. A later object with the same name replaces
    /// the earlier one, as in Celestia's `NameDatabase` (`nameIndex[fname] = n`). A hash map
    /// (std's DoS-resistant hasher: add-on catalogs are not trusted) loads twice as fast as
    /// an ordered map; completion uses a sorted copy made when first needed.
    names: HashMap<String, NameRef>,
    /// `names` sorted by key, built by the first [`Catalog::completions`] after a load.
    sorted_names: OnceLock<Vec<(String, NameRef)>>,
    /// Stars, with their own index and names.
    stars: StarDatabase,
}

impl Catalog {
    pub fn new() -> Self {
        Self::default()
    }

    /// A file, or a directory walked recursively for catalog files ([`CatalogFile::of`]:
    /// `*.dsc`, `*.stc`, `stars.dat` / `*.stars`, `starnames.dat`, case-insensitive). A
    /// folder's files load in Celestia's order — binary star catalogs, star names, `.stc`
    /// files, then `.dsc` files — each group in sorted path order, as Celestia loads its
    /// extras. A file named explicitly is read by its name, else as a CELSTARS file if it
    /// starts like one, else as `.dsc` whatever its extension. Only I/O failure is an `Err`
    /// (files loaded before it stay loaded); content problems are diagnostics in the
    /// reports. Symlinked folders are followed once.
    pub fn load_path(&mut self, path: &Path) -> Result<Vec<LoadReport>, CatalogError> {
        fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CatalogError + '_ {
            move |source| CatalogError::Io {
                path: path.to_path_buf(),
                source,
            }
        }
        let meta = std::fs::metadata(path).map_err(io(path))?;
        if !meta.is_dir() {
            let bytes = std::fs::read(path).map_err(io(path))?;
            let kind = CatalogFile::of_named(path, &bytes);
            return Ok(vec![self.load_file_bytes(kind, &bytes, path)]);
        }
        let mut files = Vec::new();
        let mut seen = HashSet::new();
        collect_catalog_files(path, &mut files, &mut seen)?;
        files.sort();
        let mut reports = Vec::with_capacity(files.len());
        for (kind, file) in files {
            let bytes = std::fs::read(&file).map_err(io(&file))?;
            reports.push(self.load_file_bytes(kind, &bytes, &file));
        }
        Ok(reports)
    }

    /// Loads one file's bytes as `kind`.
    pub fn load_file_bytes(&mut self, kind: CatalogFile, bytes: &[u8], path: &Path) -> LoadReport {
        match kind {
            CatalogFile::DeepSky => self.load_bytes(bytes, path),
            CatalogFile::Stars => self.load_stc_bytes(bytes, path),
            CatalogFile::StarNames => self.load_star_names_bytes(bytes, path),
            CatalogFile::StarDatabase => self.load_star_database_bytes(bytes, path),
        }
    }

    /// A `.stc` star catalog ([`stars::stc`]).
    pub fn load_stc_bytes(&mut self, bytes: &[u8], path: &Path) -> LoadReport {
        let mut diags = Diags::new(bytes, path);
        let c = stars::stc::load(bytes, path, &mut self.stars, &mut diags);
        let mut report = LoadReport::new(path, diags.list);
        report.star_counts.insert(StarKind::Star, c.stars);
        report
            .star_counts
            .insert(StarKind::Barycenter, c.barycenters);
        report
    }

    /// `starnames.dat` ([`stars::names`]): names added to catalog numbers, as Celestia's
    /// `StarNameDatabase` adds them.
    pub fn load_star_names_bytes(&mut self, bytes: &[u8], path: &Path) -> LoadReport {
        let mut diags = Diags::new(bytes, path);
        for (number, names) in stars::names::read(bytes, &mut diags) {
            self.stars.add_names(number, names);
        }
        LoadReport::new(path, diags.list)
    }

    /// A binary CELSTARS star database ([`stars::celstars`]). Its diagnostics are at line
    /// 1, column = byte offset + 1 (a binary file is one long line).
    pub fn load_star_database_bytes(&mut self, bytes: &[u8], path: &Path) -> LoadReport {
        let read = stars::celstars::read(bytes);
        let shared: Arc<Path> = Arc::from(path);
        let mut n = 0usize;
        for (record, spectral) in &read.records {
            self.stars.insert(Star::new(
                record.catalog_number,
                StarKind::Star,
                record.pos_ly(),
                record.abs_mag(),
                *spectral,
                stars::StarSource {
                    path: Arc::clone(&shared),
                    line: 0,
                },
            ));
            n += 1;
        }
        self.stars.resolve_positions();
        let diagnostics = read
            .problems
            .iter()
            .map(|p| Diagnostic {
                path: path.to_path_buf(),
                line: 1,
                col: u32::try_from(p.offset)
                    .unwrap_or(u32::MAX)
                    .saturating_add(1),
                severity: Severity::Error,
                message: format!("byte {}: {}", p.offset, p.message),
            })
            .collect();
        let mut report = LoadReport::new(path, diagnostics);
        report.star_counts.insert(StarKind::Star, n);
        report
    }

    /// The stars loaded so far.
    pub fn stars(&self) -> &StarDatabase {
        &self.stars
    }

    /// A star or a deep-sky object by name, alias or designation (`HIP 32349`). Stars are
    /// looked up first, as Celestia's `Universe::find` does; [`Catalog::find`] looks only
    /// at deep-sky objects.
    pub fn lookup(&self, name: &str) -> Option<CatalogRef> {
        self.stars
            .find(name)
            .map(CatalogRef::Star)
            .or_else(|| self.find(name).map(CatalogRef::DeepSky))
    }

    /// Loads catalog text. `path` is used in messages and to resolve relative Mesh / InfoURL.
    pub fn load_str(&mut self, text: &str, path: &Path) -> LoadReport {
        self.load_bytes(text.as_bytes(), path)
    }

    /// Like [`Catalog::load_str`] for raw bytes: invalid UTF-8 inside strings becomes U+FFFD,
    /// elsewhere it is an error.
    pub fn load_bytes(&mut self, bytes: &[u8], path: &Path) -> LoadReport {
        let mut report = LoadReport::new(path, Vec::new());
        let counts = &mut report.counts;
        let shared_path: Arc<Path> = Arc::from(path);
        let dir = path.parent().unwrap_or(Path::new(""));
        let ctx = object::FileContext {
            path: shared_path,
            dir,
        };
        let mut diags = Diags::new(bytes, path);
        let first_new = self.objects.len();
        parser::parse(bytes, &mut diags, |raw, diags| {
            let number = u32::try_from(self.objects.len()).unwrap_or(u32::MAX);
            if let Some(obj) = object::build_object(&raw, &ctx, number, diags) {
                *counts.entry(obj.object_type()).or_default() += 1;
                self.objects.push(obj);
            }
        });
        if self.objects.len() > first_new {
            self.sorted_names = OnceLock::new();
        }
        for index in first_new..self.objects.len() {
            self.index_names(index);
        }
        report.diagnostics = diags.list;
        report
    }

    fn index_names(&mut self, index: usize) {
        let object = u32::try_from(index).expect("fewer than 2^32 objects");
        for (i, name) in self.objects[index].names.iter().enumerate() {
            let name_ref = NameRef {
                object,
                name: u32::try_from(i).expect("fewer than 2^32 names"),
            };
            self.names.insert(names::fold(name), name_ref);
        }
    }

    pub fn objects(&self) -> &[DeepSkyObject] {
        &self.objects
    }

    pub fn get(&self, index: usize) -> Option<&DeepSkyObject> {
        self.objects.get(index)
    }

    pub fn len(&self) -> usize {
        self.objects.len()
    }

    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }

    /// Distinct names (case-insensitively) in the index.
    pub fn name_count(&self) -> usize {
        self.names.len()
    }

    /// Case-insensitive, exact spacing, last loaded wins (Celestia's `NameDatabase`). Accepts
    /// the stored spelling (`ω Cen`), the abbreviation Celestia rewrote (`OME Cen`, `Omega Cen`),
    /// and, unlike Celestia, the abbreviation typed in lower case (`ome cen`).
    pub fn find(&self, name: &str) -> Option<usize> {
        lookup_variants(name)
            .into_iter()
            .find_map(|v| self.names.get(&names::fold(&v)))
            .map(|r| r.object as usize)
    }

    /// Case-insensitive prefix completion over every name and alias of deep-sky objects and
    /// stars (each name once, in the spelling of the object it points to; a deep-sky object
    /// and a star of the same name give one entry), sorted case-insensitively, at most `limit`.
    /// A Greek abbreviation in the prefix also completes the rewritten names (`OME` → `ω Cen`).
    pub fn completions(&self, prefix: &str, limit: usize) -> Vec<String> {
        let sorted = self.sorted_names.get_or_init(|| {
            let mut v: Vec<(String, NameRef)> =
                self.names.iter().map(|(k, r)| (k.clone(), *r)).collect();
            v.sort_unstable_by(|a, b| a.0.cmp(&b.0));
            v
        });
        let mut found: BTreeMap<&str, &str> = BTreeMap::new();
        for variant in lookup_variants(prefix) {
            let key = names::fold(&variant);
            let start = sorted.partition_point(|(k, _)| k.as_str() < key.as_str());
            for (k, r) in sorted[start..]
                .iter()
                .take_while(|(k, _)| k.starts_with(&key))
                .take(limit)
            {
                found.insert(
                    k.as_str(),
                    self.objects[r.object as usize].names[r.name as usize].as_str(),
                );
            }
            self.stars.completion_candidates(&key, limit, &mut found);
        }
        found.into_values().take(limit).map(str::to_owned).collect()
    }
}

/// The name as given and its Greek-abbreviation rewrites, without repeats.
fn lookup_variants<'n>(name: &'n str) -> Vec<std::borrow::Cow<'n, str>> {
    let mut v = vec![std::borrow::Cow::Borrowed(name)];
    for rewritten in [
        names::replace_greek_abbr(name),
        names::replace_greek_abbr_any_case(name),
    ] {
        if !v.contains(&rewritten) {
            v.push(rewritten);
        }
    }
    v
}

fn collect_catalog_files(
    dir: &Path,
    out: &mut Vec<(CatalogFile, PathBuf)>,
    seen: &mut HashSet<PathBuf>,
) -> Result<(), CatalogError> {
    let io = |source| CatalogError::Io {
        path: dir.to_path_buf(),
        source,
    };
    // Guards against symlink cycles: each real folder is walked once.
    if !seen.insert(std::fs::canonicalize(dir).map_err(io)?) {
        return Ok(());
    }
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        let meta = std::fs::metadata(&path).map_err(|source| CatalogError::Io {
            path: path.clone(),
            source,
        })?;
        if meta.is_dir() {
            collect_catalog_files(&path, out, seen)?;
        } else if let Some(kind) = CatalogFile::of(&path) {
            out.push((kind, path));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &str) -> (Catalog, LoadReport) {
        let mut c = Catalog::new();
        let r = c.load_str(text, Path::new("t.dsc"));
        (c, r)
    }

    #[test]
    fn minimal_objects_and_defaults() {
        let (c, r) = load("Galaxy \"A:B\" { }\nOpenCluster \"C\" { RA 6 Dec 0 Distance 10 }\n");
        assert!(r.diagnostics.is_empty(), "{:?}", r.diagnostics);
        assert_eq!(c.len(), 2);
        let a = &c.objects()[0];
        assert_eq!(a.names, vec!["A", "B"]);
        assert_eq!(a.radius_ly, 1.0);
        assert_eq!(a.abs_mag, None);
        assert_eq!(a.axis, glam::DVec3::X);
        // Distance defaults to 1 ly at RA 0, Dec 0: the vernal equinox direction.
        assert!((a.position_ly - glam::DVec3::X).length() < 1e-12);
        assert_eq!(
            a.kind,
            ObjectKind::Galaxy {
                galaxy_type: GalaxyType::Irr,
                detail: 1.0,
                custom_template: None
            }
        );
        assert_eq!(r.counts[&ObjectType::Galaxy], 1);
        assert_eq!(r.counts[&ObjectType::Nebula], 0);
        assert_eq!(c.objects()[1].catalog_number, 1);
    }

    #[test]
    fn find_is_case_insensitive_and_last_wins() {
        let (c, _) =
            load("Galaxy \"X:Shared\" {}\nGalaxy \"Y:shared\" {}\nGlobular \"OME Cen\" {}\n");
        assert_eq!(c.find("SHARED"), Some(1));
        assert_eq!(c.find("x"), Some(0));
        assert_eq!(c.find("OME Cen"), Some(2));
        assert_eq!(c.find("Omega Cen"), Some(2));
        assert_eq!(c.find("ω CEN"), Some(2));
        assert_eq!(c.find("ome cen"), Some(2));
        assert_eq!(c.find("OMECen"), None);
        assert_eq!(c.objects()[2].name(), "ω Cen");
    }

    #[test]
    fn completions_are_sorted_unique_and_limited() {
        let (c, _) = load(
            "Galaxy \"NGC 2:ngc 10\" {}\nGalaxy \"NGC 1:NGC 3\" {}\nGlobular \"OME Cen\" {}\n",
        );
        assert_eq!(
            c.completions("ngc ", 10),
            vec!["NGC 1", "ngc 10", "NGC 2", "NGC 3"]
        );
        assert_eq!(c.completions("NGC", 2), vec!["NGC 1", "ngc 10"]);
        assert_eq!(c.completions("OME", 5), vec!["ω Cen"]);
        assert!(c.completions("zzz", 5).is_empty());
        assert!(c.completions("NGC", 0).is_empty());
    }

    #[test]
    fn diagnostic_display() {
        let d = Diagnostic {
            path: "a/b.dsc".into(),
            line: 3,
            col: 7,
            severity: Severity::Error,
            message: "boom".into(),
        };
        assert_eq!(d.to_string(), "a/b.dsc:3:7: error: boom");
        let e = CatalogError::Io {
            path: "x.dsc".into(),
            source: std::io::Error::other("nope"),
        };
        assert_eq!(e.to_string(), "cannot read catalog: nope: x.dsc");
    }

    #[test]
    fn report_serializes_counts_by_type_name() {
        let (_, r) = load("Nebula \"N\" {}\n");
        let json = serde_json::to_value(&r).expect("serializable");
        assert_eq!(json["counts"]["Nebula"], 1);
        assert_eq!(json["counts"]["Galaxy"], 0);
    }
}
