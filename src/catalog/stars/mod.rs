//! Stars: Celestia's star catalogs read as Celestia reads them, into one [`StarDatabase`].
//!
//! - [`celstars`]: the binary `stars.dat` (`CELSTARS` 0x0100), read and written;
//! - [`names`]: `starnames.dat` (`HIP:Name:Alias…`);
//! - [`stc`]: `.stc` text catalogs on the `.dsc` lexer and parser
//!   ([`crate::catalog::parser`]): `Add`/`Replace`/`Modify`, `Star`/`Barycenter`, HIP
//!   numbers, `OrbitBarycenter` with [`orbit`]'s `EllipticalOrbit` at J2000;
//! - [`spectral`]: spectral types (Celestia's packing, parser and temperature tables);
//! - [`hipparcos`]: the Hipparcos 2 reduction (`hip2.dat`) made into a CELSTARS file, the
//!   bundled `catalogs/stars.dat`.
//!
//! [`crate::catalog::Catalog::load_path`] applies them in Celestia's order (`loadStars`):
//! binary catalogs first, then star names, then `.stc` files, so that a `.stc` entry can
//! name a star (`Modify "Polaris"`, `OrbitBarycenter "Sirius"`) and its names replace
//! those of `starnames.dat`. The star octree is `crate::star_octree`; this module knows
//! nothing about drawing.
//!
//! Stars are identified by Celestia's catalog numbers: a HIP number (below 1,000,000), a
//! Tycho number, or, for a `.stc` star with only a name, a number counted down from
//! 0xFFFF_FFFE as Celestia's `nextAutoCatalogNumber` does.

pub mod celstars;
pub mod hipparcos;
pub(crate) mod names;
pub mod orbit;
pub mod spectral;
pub(crate) mod stc;

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::Path;
use std::sync::{Arc, OnceLock};

use glam::DVec3;
use serde::Serialize;

pub use orbit::KeplerOrbit;
pub use spectral::{LuminosityClass, SpectralClass, SpectralType, StarType};

use super::names::fold;

/// 10 parsecs in light-years (SPEC §1.3).
pub use crate::astro::constants::TEN_PARSECS_LY;
/// Absolute magnitude of a barycenter: invisible (Celestia's value).
pub const BARYCENTER_ABS_MAG: f32 = 30.0;
/// The largest HIP number Celestia names `HIP n`.
pub const MAX_HIP_NUMBER: u32 = 999_999;
/// Above this, a catalog number is one Celestia made up (`Star::MaxTychoCatalogNumber`).
pub const MAX_TYCHO_NUMBER: u32 = 0xF000_0000;
const FIRST_AUTO_NUMBER: u32 = 0xFFFF_FFFE;

/// Apparent magnitude of a star of absolute magnitude `abs_mag` seen from `distance_ly`
/// (SPEC §1.3): `M + 5·log10(d / 32.6156)`. At distance 0 this is −∞ (never NaN for a
/// finite magnitude): the caller decides what a star at the eye looks like.
pub fn app_mag(abs_mag: f64, distance_ly: f64) -> f64 {
    abs_mag + 5.0 * (distance_ly / TEN_PARSECS_LY).log10()
}

/// The inverse of [`app_mag`].
pub fn abs_mag(app_mag: f64, distance_ly: f64) -> f64 {
    app_mag - 5.0 * (distance_ly / TEN_PARSECS_LY).log10()
}

/// A star or the barycenter of a multiple system (invisible, a reference point for orbits).
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum StarKind {
    Star,
    Barycenter,
}

impl StarKind {
    pub const ALL: [StarKind; 2] = [StarKind::Star, StarKind::Barycenter];

    pub fn as_str(self) -> &'static str {
        match self {
            StarKind::Star => "Star",
            StarKind::Barycenter => "Barycenter",
        }
    }
}

impl fmt::Display for StarKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Where a star was last defined.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StarSource {
    pub path: Arc<Path>,
    /// 1-based line of a `.stc` entry's header; 0 for a binary record.
    pub line: u32,
}

#[derive(Clone, Debug)]
pub struct Star {
    /// Celestia's catalog number: HIP, Tycho, or made up (see the module docs).
    pub catalog_number: u32,
    pub kind: StarKind,
    /// Universe frame (SPEC §2), ly, at J2000: a star with an orbit is at its barycenter's
    /// position plus its orbit's offset.
    pub pos_ly: DVec3,
    /// Johnson V absolute magnitude ([`BARYCENTER_ABS_MAG`] for a barycenter).
    pub abs_mag: f32,
    pub spectral_type: SpectralType,
    /// A `.stc` file's `Temperature`, when it gives one.
    pub temperature_override_k: Option<f32>,
    /// The catalog number of the barycenter this star orbits.
    pub barycenter: Option<u32>,
    pub orbit: Option<KeplerOrbit>,
    pub source: StarSource,
    /// The position given in the catalog (for an orbiting star, its barycenter's when it
    /// was loaded); [`StarDatabase`] derives `pos_ly` from it.
    own_pos_ly: DVec3,
}

impl Star {
    pub fn is_barycenter(&self) -> bool {
        self.kind == StarKind::Barycenter
    }

    /// The `Temperature` given, else Celestia's estimate from the spectral type.
    pub fn temperature_k(&self) -> f32 {
        self.temperature_override_k
            .unwrap_or_else(|| self.spectral_type.temperature_k())
    }

    /// The HIP number, if the catalog number is one.
    pub fn hip(&self) -> Option<u32> {
        (self.catalog_number <= MAX_HIP_NUMBER).then_some(self.catalog_number)
    }

    /// Apparent magnitude seen from `observer_ly` ([`app_mag`]).
    pub fn app_mag_from(&self, observer_ly: DVec3) -> f64 {
        app_mag(f64::from(self.abs_mag), self.pos_ly.distance(observer_ly))
    }
}

/// `HIP n`, `TYC a-b-c`, or None for a made-up number (Celestia's `catalogNumberToString`).
pub fn catalog_designation(number: u32) -> Option<String> {
    if number <= MAX_HIP_NUMBER {
        Some(format!("HIP {number}"))
    } else if number <= MAX_TYCHO_NUMBER {
        let tyc3 = number / 1_000_000_000;
        let rest = number - tyc3 * 1_000_000_000;
        Some(format!("TYC {}-{}-{tyc3}", rest % 10_000, rest / 10_000))
    } else {
        None
    }
}

/// The catalog number a `HIP n` or `TYC a-b-c` designation names (case-insensitive).
fn parse_designation(name: &str) -> Option<u32> {
    let t = name.trim();
    let (prefix, rest) = t.split_at_checked(3)?;
    let rest = rest.trim_start();
    if prefix.eq_ignore_ascii_case("HIP") {
        let n: u32 = rest.parse().ok()?;
        return (n <= MAX_HIP_NUMBER).then_some(n);
    }
    if prefix.eq_ignore_ascii_case("TYC") {
        let mut parts = rest.split('-').map(|p| p.trim().parse::<u32>().ok());
        let (Some(Some(t1)), Some(Some(t2)), Some(Some(t3)), None) =
            (parts.next(), parts.next(), parts.next(), parts.next())
        else {
            return None;
        };
        let n = u64::from(t3) * 1_000_000_000 + u64::from(t2) * 10_000 + u64::from(t1);
        return u32::try_from(n)
            .ok()
            .filter(|&n| n > MAX_HIP_NUMBER && n <= MAX_TYCHO_NUMBER);
    }
    None
}

/// Every star loaded so far, with Celestia's star name database.
#[derive(Debug)]
pub struct StarDatabase {
    stars: Vec<Star>,
    by_number: HashMap<u32, u32>,
    /// Catalog number → its names in order (kept even while no star has the number yet:
    /// `starnames.dat` may name a star that a later `.stc` defines).
    names: HashMap<u32, Vec<String>>,
    /// Folded name → catalog number; the last added wins (Celestia's `NameDatabase`).
    name_index: HashMap<String, u32>,
    sorted_names: OnceLock<Vec<(String, u32, u32)>>,
    next_auto_number: u32,
}

impl Default for StarDatabase {
    fn default() -> Self {
        Self {
            stars: Vec::new(),
            by_number: HashMap::new(),
            names: HashMap::new(),
            name_index: HashMap::new(),
            sorted_names: OnceLock::new(),
            next_auto_number: FIRST_AUTO_NUMBER,
        }
    }
}

impl StarDatabase {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn stars(&self) -> &[Star] {
        &self.stars
    }

    pub fn get(&self, index: usize) -> Option<&Star> {
        self.stars.get(index)
    }

    pub fn len(&self) -> usize {
        self.stars.len()
    }

    pub fn is_empty(&self) -> bool {
        self.stars.is_empty()
    }

    /// Stars and barycenters.
    pub fn counts(&self) -> BTreeMap<StarKind, usize> {
        let mut c: BTreeMap<StarKind, usize> = StarKind::ALL.iter().map(|&k| (k, 0)).collect();
        for s in &self.stars {
            *c.entry(s.kind).or_default() += 1;
        }
        c
    }

    /// The index of the star with this catalog number.
    pub fn index_of(&self, catalog_number: u32) -> Option<usize> {
        self.by_number.get(&catalog_number).map(|&i| i as usize)
    }

    /// The star's names, proper name first (empty for most Hipparcos stars).
    pub fn names(&self, index: usize) -> &[String] {
        self.stars
            .get(index)
            .and_then(|s| self.names.get(&s.catalog_number))
            .map_or(&[], Vec::as_slice)
    }

    /// The first name, else the catalog designation (`HIP 12345`), else `#number`.
    pub fn display_name(&self, index: usize) -> String {
        let Some(star) = self.stars.get(index) else {
            return String::new();
        };
        self.names(index).first().cloned().unwrap_or_else(|| {
            catalog_designation(star.catalog_number)
                .unwrap_or_else(|| format!("#{}", star.catalog_number))
        })
    }

    /// A star by name or alias (case-insensitive, Greek abbreviations as for deep-sky
    /// names), or by designation: `HIP 32349`, `TYC 8959-1204-1`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.number_by_name(name).and_then(|n| self.index_of(n))
    }

    /// The catalog number a name stands for, whether or not a star has it yet.
    pub(crate) fn number_by_name(&self, name: &str) -> Option<u32> {
        super::lookup_variants(name)
            .into_iter()
            .find_map(|v| self.name_index.get(&fold(&v)).copied())
            .or_else(|| parse_designation(name))
    }

    /// Prefix completion over star names (as [`crate::catalog::Catalog::completions`]):
    /// `(folded name, display spelling)` pairs in folded order, at most `limit` per variant.
    pub(crate) fn completion_candidates<'s>(
        &'s self,
        key: &str,
        limit: usize,
        out: &mut BTreeMap<&'s str, &'s str>,
    ) {
        let sorted = self.sorted_names.get_or_init(|| {
            let mut v: Vec<(String, u32, u32)> = Vec::with_capacity(self.name_index.len());
            for (number, names) in &self.names {
                if !self.by_number.contains_key(number) {
                    continue;
                }
                for (i, n) in names.iter().enumerate() {
                    let k = fold(n);
                    if self.name_index.get(&k) == Some(number) {
                        v.push((k, *number, i as u32));
                    }
                }
            }
            v.sort_unstable_by(|a, b| a.0.cmp(&b.0));
            v.dedup_by(|a, b| a.0 == b.0);
            v
        });
        let start = sorted.partition_point(|(k, _, _)| k.as_str() < key);
        for (k, number, i) in sorted[start..]
            .iter()
            .take_while(|(k, _, _)| k.starts_with(key))
            .take(limit)
        {
            out.insert(k.as_str(), self.names[number][*i as usize].as_str());
        }
    }

    /// For a barycenter, the absolute magnitude of the light of all the stars orbiting it
    /// (directly or through other barycenters); for a star, its own. A barycenter with no
    /// star keeps [`BARYCENTER_ABS_MAG`].
    pub fn system_abs_mag(&self, index: usize) -> f32 {
        let Some(star) = self.stars.get(index) else {
            return BARYCENTER_ABS_MAG;
        };
        if !star.is_barycenter() {
            return star.abs_mag;
        }
        let members = self.members(index);
        let flux: f64 = members
            .iter()
            .filter(|&&i| !self.stars[i].is_barycenter())
            .map(|&i| 10f64.powf(-0.4 * f64::from(self.stars[i].abs_mag)))
            .sum();
        if flux > 0.0 {
            (-2.5 * flux.log10()) as f32
        } else {
            BARYCENTER_ABS_MAG
        }
    }

    /// Indices of the stars and barycenters whose barycenter chain reaches this one.
    pub fn members(&self, index: usize) -> Vec<usize> {
        let Some(root) = self.stars.get(index).map(|s| s.catalog_number) else {
            return Vec::new();
        };
        (0..self.stars.len())
            .filter(|&i| {
                let mut bc = self.stars[i].barycenter;
                for _ in 0..MAX_BARYCENTER_DEPTH {
                    match bc {
                        Some(n) if n == root => return true,
                        Some(n) => {
                            bc = self.index_of(n).and_then(|j| self.stars[j].barycenter);
                        }
                        None => return false,
                    }
                }
                false
            })
            .collect()
    }

    // ---- building (crate-internal) ----

    pub(crate) fn alloc_auto_number(&mut self) -> u32 {
        while self.by_number.contains_key(&self.next_auto_number) {
            self.next_auto_number -= 1;
        }
        let n = self.next_auto_number;
        self.next_auto_number -= 1;
        n
    }

    /// Adds a star, or replaces the one with the same catalog number. Returns its index.
    pub(crate) fn insert(&mut self, star: Star) -> usize {
        self.sorted_names = OnceLock::new();
        if let Some(i) = self.index_of(star.catalog_number) {
            self.stars[i] = star;
            i
        } else {
            let i = self.stars.len();
            self.by_number
                .insert(star.catalog_number, u32::try_from(i).expect("< 2^32 stars"));
            self.stars.push(star);
            i
        }
    }

    /// Celestia's `erase(number)` then `add(number, name)` for each name.
    pub(crate) fn set_names(&mut self, number: u32, names: Vec<String>) {
        self.sorted_names = OnceLock::new();
        if let Some(old) = self.names.remove(&number) {
            for n in old {
                let k = fold(&n);
                if self.name_index.get(&k) == Some(&number) {
                    self.name_index.remove(&k);
                }
            }
        }
        for n in &names {
            self.name_index.insert(fold(n), number);
        }
        self.names.insert(number, names);
    }

    /// Adds names to a number (`starnames.dat`, which Celestia adds without erasing).
    pub(crate) fn add_names(&mut self, number: u32, names: Vec<String>) {
        self.sorted_names = OnceLock::new();
        for n in &names {
            self.name_index.insert(fold(n), number);
        }
        let list = self.names.entry(number).or_default();
        for n in names {
            if !list.contains(&n) {
                list.push(n);
            }
        }
    }

    /// Recomputes every orbiting star's position from its barycenter chain.
    pub(crate) fn resolve_positions(&mut self) {
        for i in 0..self.stars.len() {
            if self.stars[i].barycenter.is_none() {
                self.stars[i].pos_ly = self.stars[i].own_pos_ly;
                continue;
            }
            let mut pos = DVec3::ZERO;
            let mut at = i;
            for _ in 0..MAX_BARYCENTER_DEPTH {
                let s = &self.stars[at];
                if let Some(o) = &s.orbit {
                    pos += o.offset_ly();
                }
                match s.barycenter.and_then(|n| self.index_of(n)) {
                    Some(j) => at = j,
                    None => break,
                }
            }
            let root = &self.stars[at];
            pos += if root.barycenter.is_none() {
                root.own_pos_ly
            } else {
                // A dangling barycenter: the position it had when this star was loaded.
                self.stars[i].own_pos_ly
            };
            self.stars[i].pos_ly = pos;
        }
    }

    /// Whether following barycenters from `from` reaches `target` (a cycle in the making).
    pub(crate) fn chain_reaches(&self, from: u32, target: u32) -> bool {
        let mut n = Some(from);
        for _ in 0..MAX_BARYCENTER_DEPTH {
            match n {
                Some(x) if x == target => return true,
                Some(x) => n = self.index_of(x).and_then(|i| self.stars[i].barycenter),
                None => return false,
            }
        }
        true
    }
}

/// Barycenter chains deeper than this are treated as cycles.
const MAX_BARYCENTER_DEPTH: usize = 32;

impl Star {
    pub(crate) fn new(
        catalog_number: u32,
        kind: StarKind,
        pos_ly: DVec3,
        abs_mag: f32,
        spectral_type: SpectralType,
        source: StarSource,
    ) -> Self {
        Star {
            catalog_number,
            kind,
            pos_ly,
            abs_mag,
            spectral_type,
            temperature_override_k: None,
            barycenter: None,
            orbit: None,
            source,
            own_pos_ly: pos_ly,
        }
    }

    pub(crate) fn own_pos_ly(&self) -> DVec3 {
        self.own_pos_ly
    }

    pub(crate) fn set_own_pos_ly(&mut self, pos: DVec3) {
        self.own_pos_ly = pos;
        self.pos_ly = pos;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magnitudes_at_ten_parsecs_and_zero() {
        assert!((app_mag(1.5, TEN_PARSECS_LY) - 1.5).abs() < 1e-12);
        assert!((app_mag(0.0, 10.0 * TEN_PARSECS_LY) - 5.0).abs() < 1e-12);
        assert!((abs_mag(app_mag(-3.0, 123.0), 123.0) + 3.0).abs() < 1e-12);
        assert_eq!(app_mag(4.8, 0.0), f64::NEG_INFINITY);
    }

    #[test]
    fn designations() {
        assert_eq!(catalog_designation(32349).as_deref(), Some("HIP 32349"));
        assert_eq!(parse_designation("hip  32349"), Some(32349));
        assert_eq!(parse_designation("HIP32349"), Some(32349));
        assert_eq!(parse_designation("HIP x"), None);
        // TYC 1-1204-1: tyc3 · 10⁹ + tyc2 · 10⁴ + tyc1 (Celestia's packing).
        let tyc = catalog_designation(1_012_040_001).expect("tycho");
        assert_eq!(tyc, "TYC 1-1204-1");
        assert_eq!(parse_designation(&tyc), Some(1_012_040_001));
        let n = 2_000_000_000 + 1234 * 10_000 + 567;
        assert_eq!(parse_designation("TYC 567-1234-2"), Some(n));
        assert_eq!(catalog_designation(n).as_deref(), Some("TYC 567-1234-2"));
        assert_eq!(catalog_designation(FIRST_AUTO_NUMBER), None);
    }
}
