//! `.stc` star catalogs: Celestia's `StarDatabaseBuilder::load` on the `.dsc` lexer and
//! value grammar ([`crate::catalog::parser::Parser::hash_body`]), with the same located
//! diagnostics and recovery (SPEC §1.1): a broken entry is an error, the lexer resyncs at
//! the next line that starts an entry, and every other entry loads.
//!
//! ```text
//! entry := disposition? kind? number? string? hash
//! disposition := 'Add' | 'Replace' | 'Modify'      (default Add)
//! kind := 'Star' | 'Barycenter'                     (default Star)
//! ```
//!
//! What an entry does, as in Celestia: `Add` or `Replace` of a number that exists replaces
//! that star, of a name makes a new star; `Modify` changes only the keys it gives, and
//! names its star by number or by name. Keys read: `RA` (degrees), `Dec` (degrees),
//! `Distance` (ly), each with optional `<units>`; `Position` (ly); `AbsMag`, or `AppMag`
//! (with `Extinction`) at the entry's distance; `SpectralType`; `Temperature`;
//! `OrbitBarycenter` (number or name) and `EllipticalOrbit` ([`super::orbit`]). Every other
//! key (`Radius`, `UniformRotation`, `InfoURL`, `SemiAxes`, …) is accepted and not used.
//!
//! One departure: `Modify` of a star that is not loaded is a warning, not an error — it
//! depends on which catalogs are loaded with the file (Celestia's `stars-revised.stc`
//! modifies stars of Celestia's own `stars.dat`, which Nebulon does not ship).

use std::path::Path;
use std::sync::Arc;

use glam::DVec3;

use super::orbit::{J2000_JD, KeplerOrbit};
use super::spectral::SpectralType;
use super::{
    BARYCENTER_ABS_MAG, Star, StarDatabase, StarKind, StarSource, abs_mag, catalog_designation,
};
use crate::catalog::Diags;
use crate::catalog::astro::{J2000_OBLIQUITY_DEG, Units, universe_from_equatorial};
use crate::catalog::lexer::{Lexer, Pos, TokenKind};
use crate::catalog::names::split_names;
use crate::catalog::parser::{Entry, Parser, Value};

/// Below this distance (ly) from the origin an `AppMag` cannot give an absolute
/// magnitude (Celestia's `VALID_APPMAG_DISTANCE_THRESHOLD`).
const MIN_APPMAG_DISTANCE_LY: f64 = 1e-5;

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum Disposition {
    Add,
    Replace,
    Modify,
}

struct Header {
    pos: Pos,
    disposition: Disposition,
    /// Given explicitly (`Star` or `Barycenter`); Celestia's default is Star.
    kind: Option<StarKind>,
    number: Option<u32>,
    names: Vec<String>,
}

impl Header {
    fn kind(&self) -> StarKind {
        self.kind.unwrap_or(StarKind::Star)
    }

    /// How messages name the entry: `HIP 32349 "Sirius"`.
    fn describe(&self) -> String {
        match (
            self.number.and_then(catalog_designation),
            self.names.first(),
        ) {
            (Some(d), Some(n)) => format!("{d} \"{n}\""),
            (Some(d), None) => d,
            (None, Some(n)) => format!("\"{n}\""),
            (None, None) => "the entry".to_owned(),
        }
    }
}

/// What one file did to the database: stars and barycenters added or replaced.
#[derive(Default)]
pub(crate) struct StcCounts {
    pub stars: usize,
    pub barycenters: usize,
}

/// Parses `bytes` and applies every valid entry to `db` in order.
pub(crate) fn load<'a>(
    bytes: &'a [u8],
    path: &Path,
    db: &mut StarDatabase,
    diags: &mut Diags<'a>,
) -> StcCounts {
    let shared: Arc<Path> = Arc::from(path);
    let mut counts = StcCounts::default();
    let mut p = Parser::new(bytes, diags);
    while let Some((header, body)) = next_entry(&mut p) {
        let source = StarSource {
            path: Arc::clone(&shared),
            line: header.pos.line,
        };
        if let Some(kind) = apply(db, &header, &body, source, p.diags) {
            match kind {
                StarKind::Star => counts.stars += 1,
                StarKind::Barycenter => counts.barycenters += 1,
            }
        }
    }
    db.resolve_positions();
    counts
}

/// The next syntactically valid entry; errors are reported and skipped.
fn next_entry<'a>(p: &mut Parser<'a, '_>) -> Option<(Header, Vec<Entry<'a>>)> {
    loop {
        let mut t = p.lex.next_token();
        let start = t.start;
        if t.kind == TokenKind::End {
            return None;
        }
        let mut header = Header {
            pos: start,
            disposition: Disposition::Add,
            kind: None,
            number: None,
            names: Vec::new(),
        };
        if let TokenKind::Name(w) = t.kind {
            let d = match w {
                "Add" => Some(Disposition::Add),
                "Replace" => Some(Disposition::Replace),
                "Modify" => Some(Disposition::Modify),
                _ => None,
            };
            if let Some(d) = d {
                header.disposition = d;
                t = p.lex.next_token();
            }
        }
        if let TokenKind::Name(w) = t.kind {
            header.kind = match w {
                "Star" => Some(StarKind::Star),
                "Barycenter" => Some(StarKind::Barycenter),
                _ => {
                    let found = p.describe(&t);
                    fail(
                        p,
                        t.start,
                        format!(
                            "expected `Star`, `Barycenter`, a catalog number, a name or `{{` \
                             (an entry is `[Add|Replace|Modify] [Star|Barycenter] [HIP] [\"Name\"] {{ … }}`), \
                             found {found}"
                        ),
                        t.start,
                    )?;
                    continue;
                }
            };
            t = p.lex.next_token();
        }
        if let TokenKind::Number(n) = t.kind {
            if n >= 0.0 && n < f64::from(u32::MAX) && n.fract() == 0.0 {
                header.number = Some(n as u32);
            } else {
                let found = p.describe(&t);
                fail(
                    p,
                    t.start,
                    format!(
                        "invalid catalog number {found}: expected a whole number from 0 to 4294967294; entry dropped"
                    ),
                    t.start,
                )?;
                continue;
            }
            t = p.lex.next_token();
        }
        if let TokenKind::Str(ref s) = t.kind {
            header.names = split_names(s);
            t = p.lex.next_token();
        }
        match t.kind {
            TokenKind::BeginGroup if header.number.is_none() && header.names.is_empty() => {
                fail(
                    p,
                    start,
                    "entry has neither a catalog number nor a name; entry dropped".to_owned(),
                    t.start,
                )?;
            }
            TokenKind::BeginGroup => match p.hash_body(t.start, 1) {
                Ok(body) => return Some((header, body)),
                Err(f) => {
                    let what = header.describe();
                    fail(
                        p,
                        f.at,
                        format!("{}; {what} (line {}) dropped", f.message, start.line),
                        start,
                    )?;
                }
            },
            TokenKind::Error(ref e) => {
                let message = p.lex_message(e);
                fail(p, e.at, message, t.start)?;
            }
            _ => {
                let found = p.describe(&t);
                fail(
                    p,
                    t.start,
                    format!("expected `{{` to open the entry, found {found}"),
                    t.start,
                )?;
            }
        }
    }
}

/// Reports an error at `at`, then resyncs from the line after `line_of`'s line: an entry
/// whose header is damaged is skipped whole, and one whose body is damaged is never
/// re-read from its own header.
fn fail(p: &mut Parser<'_, '_>, at: Pos, message: String, line_of: Pos) -> Option<()> {
    p.diags.error(at, message);
    let bytes = p.lex.bytes();
    let rest = &bytes[line_of.offset.min(bytes.len())..];
    let Some(i) = rest.iter().position(|&b| b == b'\n' || b == b'\r') else {
        p.lex.seek(Pos {
            offset: bytes.len(),
            ..line_of
        });
        return None;
    };
    let mut end = line_of.offset + i;
    if bytes[end] == b'\r' && bytes.get(end + 1) == Some(&b'\n') {
        end += 1;
    }
    resync(
        p,
        Pos {
            offset: end + 1,
            line: line_of.line + 1,
            line_start: end + 1,
        },
    )
}

/// Moves the lexer to the next line (from `from`) that starts an entry: an optional
/// disposition, an optional kind, an optional number, an optional string on one line, then
/// `{` (comments may come between). None at the end of the file.
fn resync(p: &mut Parser<'_, '_>, from: Pos) -> Option<()> {
    p.resync_to(from, header_at)
}

/// Whether an entry header starts at `at` (after spaces): its position if so.
fn header_at(bytes: &[u8], at: Pos) -> Option<Pos> {
    let mut lex = Lexer::new(bytes);
    lex.seek(at);
    // Only spaces and tabs may come before the header on its line.
    let mut i = at.offset;
    while let Some(b' ' | b'\t') = bytes.get(i) {
        i += 1;
    }
    if matches!(bytes.get(i), None | Some(b'#' | b'\n' | b'\r')) {
        return None;
    }
    let start = Pos { offset: i, ..at };
    // A quote must close on its line (before any comment), so that no probe scans far.
    let line_end = bytes[i..]
        .iter()
        .position(|&b| b == b'\n' || b == b'\r')
        .map_or(bytes.len(), |n| i + n);
    let mut open = false;
    let mut k = i;
    while k < line_end {
        match bytes[k] {
            b'"' => open = !open,
            b'\\' if open => k += 1,
            b'#' if !open => break,
            _ => {}
        }
        k += 1;
    }
    if open {
        return None;
    }
    let mut t = lex.next_token();
    let mut any = false;
    if matches!(t.kind, TokenKind::Name("Add" | "Replace" | "Modify")) {
        t = lex.next_token();
    }
    if matches!(t.kind, TokenKind::Name("Star" | "Barycenter")) {
        t = lex.next_token();
    }
    if let TokenKind::Number(_) = t.kind {
        any = true;
        t = lex.next_token();
    }
    if let TokenKind::Str(_) = t.kind {
        any = true;
        t = lex.next_token();
    }
    (any && t.kind == TokenKind::BeginGroup).then_some(start)
}

/// The keys of one body, read with type checks (a value of the wrong type is a warning
/// and counts as absent, as Celestia's `getNumber` does).
struct Fields<'e, 'a> {
    entries: &'e [Entry<'a>],
}

impl<'e, 'a> Fields<'e, 'a> {
    fn get(&self, key: &str) -> Option<&'e Entry<'a>> {
        self.entries.iter().find(|e| e.key == key)
    }

    fn number(&self, key: &str, diags: &mut Diags<'_>) -> Option<(f64, Units)> {
        let e = self.get(key)?;
        match &e.value {
            Value::Number(v) => Some((*v, e.units)),
            other => {
                let found = other.describe();
                diags.warning(
                    e.value_pos,
                    format!("`{key}` should be a number, found {found}; ignored"),
                );
                None
            }
        }
    }

    fn string(&self, key: &str, diags: &mut Diags<'_>) -> Option<String> {
        let e = self.get(key)?;
        match &e.value {
            Value::Str(s) => Some(s.clone().into_owned()),
            other => {
                let found = other.describe();
                diags.warning(
                    e.value_pos,
                    format!("`{key}` should be a string, found {found}; ignored"),
                );
                None
            }
        }
    }

    fn angle_deg(&self, key: &str, diags: &mut Diags<'_>) -> Option<f64> {
        self.number(key, diags)
            .map(|(v, u)| u.angle.map_or(v, |a| v * a.in_deg()))
    }

    fn length_ly(&self, key: &str, diags: &mut Diags<'_>) -> Option<f64> {
        self.number(key, diags)
            .map(|(v, u)| u.length.map_or(v, |l| v * l.in_ly()))
    }

    fn pos(&self, key: &str, fallback: Pos) -> Pos {
        self.get(key).map_or(fallback, |e| e.value_pos)
    }
}

/// RA (degrees), Dec (degrees) and distance (ly) of a universe-frame position: the inverse
/// of SPEC §2's formula.
fn equatorial_from_universe(p: DVec3) -> (f64, f64, f64) {
    let eps = J2000_OBLIQUITY_DEG.to_radians();
    let (s, c) = eps.sin_cos();
    // Universe (x, y, z) = (X, cosε·Z_eq − sinε·Y_eq, −(sinε·Z_eq + cosε·Y_eq)).
    let x = p.x;
    let y_eq = -s * p.y - c * p.z;
    let z_eq = c * p.y - s * p.z;
    let d = p.length();
    let ra = y_eq.atan2(x).to_degrees().rem_euclid(360.0);
    let dec = if d > 0.0 {
        (z_eq / d).clamp(-1.0, 1.0).asin().to_degrees()
    } else {
        0.0
    };
    (ra, dec, d)
}

/// The position an entry gives: `Position`, or RA/Dec/Distance (all three, or for
/// `Modify` any of them, the rest taken from the star). Err(()) after an error.
fn position(
    h: &Header,
    f: &Fields<'_, '_>,
    existing: Option<&Star>,
    diags: &mut Diags<'_>,
) -> Result<Option<DVec3>, ()> {
    let ra = f.angle_deg("RA", diags);
    let dec = f.angle_deg("Dec", diags);
    let dist = f.length_ly("Distance", diags);
    let mut pos = match (ra, dec, dist) {
        (None, None, None) => None,
        (Some(ra), Some(dec), Some(d)) => Some(universe_from_equatorial(ra / 15.0, dec, d)),
        _ => match (h.disposition, existing) {
            (Disposition::Modify, Some(s)) => {
                let (ra0, dec0, d0) = equatorial_from_universe(s.own_pos_ly());
                Some(universe_from_equatorial(
                    ra.unwrap_or(ra0) / 15.0,
                    dec.unwrap_or(dec0),
                    dist.unwrap_or(d0),
                ))
            }
            _ => {
                diags.error(
                    h.pos,
                    format!(
                        "{}: incomplete coordinates: RA, Dec and Distance go together \
                         (RA {}, Dec {}, Distance {}); entry dropped",
                        h.describe(),
                        if ra.is_some() { "given" } else { "missing" },
                        if dec.is_some() { "given" } else { "missing" },
                        if dist.is_some() { "given" } else { "missing" },
                    ),
                );
                return Err(());
            }
        },
    };
    if let Some(e) = f.get("Position") {
        if let Value::Array(items) = &e.value
            && let [
                (Value::Number(x), _),
                (Value::Number(y), _),
                (Value::Number(z), _),
            ] = items.as_slice()
        {
            if pos.is_some() {
                diags.warning(
                    e.key_pos,
                    "`Position` given with RA/Dec/Distance: the coordinates are ignored, as in Celestia",
                );
            }
            let scale = e.units.length.map_or(1.0, |l| l.in_ly());
            pos = Some(DVec3::new(*x, *y, *z) * scale);
        } else {
            let found = e.value.describe();
            diags.warning(
                e.value_pos,
                format!("`Position` should be an array of 3 numbers (ly), found {found}; ignored"),
            );
        }
    }
    if let Some(p) = pos
        && !p.is_finite()
    {
        diags.error(
            h.pos,
            format!(
                "{}: position {p} is not finite; entry dropped",
                h.describe()
            ),
        );
        return Err(());
    }
    Ok(pos)
}

/// `OrbitBarycenter`: the barycenter's catalog number, after checking it exists and makes
/// no cycle. Ok(None) when absent.
fn barycenter(
    h: &Header,
    number: u32,
    f: &Fields<'_, '_>,
    db: &StarDatabase,
    diags: &mut Diags<'_>,
) -> Result<Option<u32>, ()> {
    let Some(e) = f.get("OrbitBarycenter") else {
        return Ok(None);
    };
    let what = h.describe();
    let bc = match &e.value {
        Value::Number(n) if *n >= 0.0 && n.fract() == 0.0 && *n < f64::from(u32::MAX) => {
            Some(*n as u32)
        }
        Value::Str(s) => db.number_by_name(s),
        other => {
            let found = other.describe();
            diags.error(
                e.value_pos,
                format!(
                    "{what}: `OrbitBarycenter` should be a catalog number or a name, found {found}; entry dropped"
                ),
            );
            return Err(());
        }
    };
    let shown = match &e.value {
        Value::Str(s) => format!("\"{s}\""),
        Value::Number(n) => n.to_string(),
        _ => String::new(),
    };
    let Some(bc) = bc.filter(|&n| db.index_of(n).is_some()) else {
        diags.error(
            e.value_pos,
            format!(
                "{what}: `OrbitBarycenter` {shown} names no star loaded before this entry; entry dropped"
            ),
        );
        return Err(());
    };
    if bc == number || db.chain_reaches(bc, number) {
        diags.error(
            e.value_pos,
            format!(
                "{what}: `OrbitBarycenter` {shown} makes a cycle of barycenters; entry dropped"
            ),
        );
        return Err(());
    }
    Ok(Some(bc))
}

/// `EllipticalOrbit { … }` in star units (years, AU); None with a warning when unusable.
fn elliptical_orbit(e: &Entry<'_>, diags: &mut Diags<'_>) -> Option<KeplerOrbit> {
    let Value::Hash(entries) = &e.value else {
        let found = e.value.describe();
        diags.warning(
            e.value_pos,
            format!("`EllipticalOrbit` should be a `{{…}}` group, found {found}; ignored"),
        );
        return None;
    };
    let f = Fields { entries };
    let num = |k: &str, d: &mut Diags<'_>| f.number(k, d).map(|(v, _)| v);
    let ang = |k: &str, d: &mut Diags<'_>| f.angle_deg(k, d);
    let au = |k: &str, d: &mut Diags<'_>| {
        f.number(k, d)
            .map(|(v, u)| u.length.map_or(KeplerOrbit::au_to_ly(v), |l| v * l.in_ly()))
    };
    let Some(period_years) = num("Period", diags).filter(|p| *p > 0.0 && p.is_finite()) else {
        diags.warning(
            e.key_pos,
            "`EllipticalOrbit` without a positive `Period` (years): orbit ignored",
        );
        return None;
    };
    let ecc = num("Eccentricity", diags).unwrap_or(0.0);
    if !(0.0..1.0).contains(&ecc) {
        diags.warning(
            f.pos("Eccentricity", e.key_pos),
            format!(
                "`Eccentricity` {ecc}: only bound orbits (0 ≤ e < 1) are computed; orbit ignored"
            ),
        );
        return None;
    }
    let a = match (au("SemiMajorAxis", diags), au("PericenterDistance", diags)) {
        (Some(a), _) => a,
        (None, Some(q)) => q / (1.0 - ecc),
        (None, None) => {
            diags.warning(
                e.key_pos,
                "`EllipticalOrbit` without `SemiMajorAxis` or `PericenterDistance`: orbit ignored",
            );
            return None;
        }
    };
    let node = ang("AscendingNode", diags).unwrap_or(0.0);
    let peri = match (
        ang("ArgOfPericenter", diags),
        ang("LongOfPericenter", diags),
    ) {
        (Some(w), _) => w,
        (None, Some(lp)) => lp - node,
        (None, None) => 0.0,
    };
    let mean = match (ang("MeanAnomaly", diags), ang("MeanLongitude", diags)) {
        (Some(m), _) => m,
        (None, Some(l)) => l - (peri + node),
        (None, None) => 0.0,
    };
    let orbit = KeplerOrbit {
        period_days: KeplerOrbit::years_to_days(period_years),
        semi_major_axis_ly: a,
        eccentricity: ecc,
        inclination_deg: ang("Inclination", diags).unwrap_or(0.0),
        ascending_node_deg: node,
        arg_of_pericenter_deg: peri,
        mean_anomaly_deg: mean,
        epoch_jd: num("Epoch", diags).unwrap_or(J2000_JD),
    };
    let finite = [
        orbit.semi_major_axis_ly,
        orbit.inclination_deg,
        orbit.ascending_node_deg,
        orbit.arg_of_pericenter_deg,
        orbit.mean_anomaly_deg,
        orbit.epoch_jd,
    ]
    .iter()
    .all(|v| v.is_finite());
    if !finite {
        diags.warning(
            e.key_pos,
            "`EllipticalOrbit` has a value that is not finite: orbit ignored",
        );
        return None;
    }
    Some(orbit)
}

/// The absolute magnitude an entry gives, Ok(None) when it gives none (allowed for
/// `Modify`). `distance_ly` is the entry's (or the star's) distance from the origin.
fn magnitude(
    h: &Header,
    f: &Fields<'_, '_>,
    existing: Option<&Star>,
    distance_ly: f64,
    diags: &mut Diags<'_>,
) -> Result<Option<f32>, ()> {
    let abs = f.number("AbsMag", diags).map(|(v, _)| v);
    let app = f.number("AppMag", diags).map(|(v, _)| v);
    if h.kind() == StarKind::Barycenter {
        for (key, v) in [("AbsMag", abs), ("AppMag", app)] {
            if v.is_some() {
                diags.warning(
                    f.pos(key, h.pos),
                    format!("`{key}` is ignored on a Barycenter (it is not drawn)"),
                );
            }
        }
        return Ok(Some(BARYCENTER_ABS_MAG));
    }
    let extinction = f.number("Extinction", diags).map_or(0.0, |(v, _)| v);
    let value = match (abs, app) {
        (Some(m), app) => {
            if app.is_some() {
                diags.warning(
                    f.pos("AppMag", h.pos),
                    "`AppMag` is ignored when `AbsMag` is given, as in Celestia",
                );
            }
            Some(m)
        }
        (None, Some(m)) if distance_ly < MIN_APPMAG_DISTANCE_LY => {
            diags.error(
                f.pos("AppMag", h.pos),
                format!(
                    "{}: `AppMag` cannot give a brightness at {distance_ly} ly from the origin \
                     (use `AbsMag`); entry dropped",
                    h.describe()
                ),
            );
            let _ = m;
            return Err(());
        }
        (None, Some(m)) => Some(abs_mag(m, distance_ly) - extinction),
        (None, None) => {
            let modifying_a_star = h.disposition == Disposition::Modify
                && existing.is_some_and(|s| !s.is_barycenter());
            if !modifying_a_star {
                diags.error(
                    h.pos,
                    format!(
                        "{}: a star needs `AbsMag` or `AppMag`; entry dropped",
                        h.describe()
                    ),
                );
                return Err(());
            }
            None
        }
    };
    Ok(value.map(|m| m as f32))
}

/// Applies one entry. Returns the kind of star it added or replaced (None for a `Modify`,
/// a dropped entry or an ignored one).
fn apply(
    db: &mut StarDatabase,
    h: &Header,
    body: &[Entry<'_>],
    source: StarSource,
    diags: &mut Diags<'_>,
) -> Option<StarKind> {
    let f = Fields { entries: body };
    let number = h.number.or_else(|| {
        if h.disposition == Disposition::Add {
            None
        } else {
            h.names.first().and_then(|n| db.number_by_name(n))
        }
    });
    let existing_index = number.and_then(|n| db.index_of(n));
    if h.disposition == Disposition::Modify && existing_index.is_none() {
        diags.warning(
            h.pos,
            format!(
                "`Modify`: {} is not in the loaded star catalogs; entry ignored",
                h.describe()
            ),
        );
        return None;
    }
    let number = number.unwrap_or_else(|| db.alloc_auto_number());
    let existing = existing_index.map(|i| db.stars()[i].clone());
    let spectral = spectral_type(h, &f, existing.as_ref(), diags).ok()?;
    let mut pos = position(h, &f, existing.as_ref(), diags).ok()?;
    let bc = barycenter(h, number, &f, db, diags).ok()?;
    if let Some(n) = bc {
        if pos.is_some() {
            diags.warning(
                f.pos("OrbitBarycenter", h.pos),
                "coordinates ignored in favour of `OrbitBarycenter`, as in Celestia",
            );
        }
        pos = db.index_of(n).map(|i| db.stars()[i].own_pos_ly());
    }
    // A position of its own ends an orbit; a Modify without one keeps the star's.
    let barycenter = match (bc, pos, &existing) {
        (Some(n), _, _) => Some(n),
        (None, None, Some(s)) if h.disposition == Disposition::Modify => s.barycenter,
        _ => None,
    };
    let orbit = match f.get("EllipticalOrbit") {
        Some(e) if barycenter.is_some() => elliptical_orbit(e, diags),
        Some(e) => {
            diags.warning(
                e.key_pos,
                "`EllipticalOrbit` ignored: the entry has no `OrbitBarycenter`",
            );
            None
        }
        None => existing
            .as_ref()
            .filter(|_| h.disposition == Disposition::Modify && barycenter.is_some())
            .and_then(|s| s.orbit),
    };
    if barycenter.is_some()
        && let Some(e) = f.get("CustomOrbit")
    {
        diags.warning(
            e.key_pos,
            "`CustomOrbit` is not computed: the star is placed at its barycenter",
        );
    }
    let Some(own_pos) = pos.or_else(|| existing.as_ref().map(Star::own_pos_ly)) else {
        diags.error(
            h.pos,
            format!(
                "{}: no position (RA/Dec/Distance, Position or OrbitBarycenter) and no star to update; entry dropped",
                h.describe()
            ),
        );
        return None;
    };
    let abs = magnitude(h, &f, existing.as_ref(), own_pos.length(), diags).ok()?;
    let temperature = f.number("Temperature", diags).and_then(|(t, _)| {
        if t > 0.0 {
            Some(t as f32)
        } else {
            diags.warning(
                f.pos("Temperature", h.pos),
                format!("`Temperature` {t} must be greater than zero; ignored"),
            );
            None
        }
    });

    let kind = if h.kind == Some(StarKind::Barycenter) {
        StarKind::Barycenter
    } else if h.disposition == Disposition::Modify && spectral.is_none() {
        existing.as_ref().map_or(StarKind::Star, |s| s.kind)
    } else {
        StarKind::Star
    };
    let mut star = match (&existing, h.disposition) {
        (Some(s), Disposition::Modify) => {
            let mut s = s.clone();
            s.kind = kind;
            s
        }
        _ => Star::new(
            number,
            kind,
            own_pos,
            0.0,
            SpectralType::UNKNOWN,
            source.clone(),
        ),
    };
    star.source = source;
    star.set_own_pos_ly(own_pos);
    if let Some(sp) = spectral {
        star.spectral_type = sp;
    }
    if let Some(m) = abs {
        star.abs_mag = m;
    }
    if temperature.is_some() || h.disposition != Disposition::Modify {
        star.temperature_override_k = temperature;
    }
    star.barycenter = barycenter;
    star.orbit = orbit;
    db.insert(star);
    if !h.names.is_empty() {
        db.set_names(number, h.names.clone());
    }
    (h.disposition != Disposition::Modify).then_some(kind)
}

/// `SpectralType`: required on a new star; ignored (with a warning) on a barycenter.
/// Ok(None) means "keep the star's" (Modify) or "a barycenter's".
fn spectral_type(
    h: &Header,
    f: &Fields<'_, '_>,
    existing: Option<&Star>,
    diags: &mut Diags<'_>,
) -> Result<Option<SpectralType>, ()> {
    let text = f.string("SpectralType", diags);
    if h.kind() == StarKind::Barycenter {
        if text.is_some() {
            diags.warning(
                f.pos("SpectralType", h.pos),
                "`SpectralType` is ignored on a Barycenter",
            );
        }
        return Ok(None);
    }
    match text {
        Some(t) => Ok(Some(SpectralType::parse(&t))),
        None if h.disposition == Disposition::Modify
            && existing.is_some_and(|s| !s.is_barycenter()) =>
        {
            Ok(None)
        }
        None => {
            diags.error(
                h.pos,
                format!(
                    "{}: a star needs a `SpectralType`; entry dropped",
                    h.describe()
                ),
            );
            Err(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equatorial_round_trip() {
        for (ra, dec, d) in [
            (101.287, -16.716, 8.6),
            (0.0, 89.9, 3.0),
            (279.2, 38.78, 25.0),
        ] {
            let p = universe_from_equatorial(ra / 15.0, dec, d);
            let (ra2, dec2, d2) = equatorial_from_universe(p);
            // RA 0 may come back as 360 − ε.
            let dra = ((ra - ra2 + 180.0).rem_euclid(360.0) - 180.0).abs();
            assert!(dra < 1e-9 && (dec - dec2).abs() < 1e-9 && (d - d2).abs() < 1e-12);
        }
    }

    #[test]
    fn header_probe() {
        let b = b"Modify 746 # Caph\n  # more\n{\n";
        assert!(header_at(b, Pos::START).is_some());
        assert!(header_at(b"Barycenter 32349 \"Sirius:Dog Star\"\n{", Pos::START).is_some());
        assert!(header_at(b"\t\"Sirius A\" {", Pos::START).is_some());
        assert!(header_at(b"RA 12.5\nDec 3", Pos::START).is_none());
        assert!(header_at(b"Modify {", Pos::START).is_none());
        assert!(header_at(b"EllipticalOrbit {", Pos::START).is_none());
    }
}
