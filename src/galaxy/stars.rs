//! Stars beyond the catalog, generated from the model ([`super::model`]), as SpaceEngine
//! does: one population of points per luminosity-function bin.
//!
//! - **Cells.** Each bin has its own grid of cubes in galactocentric parsecs, sized so that
//!   a cell at the Sun holds about [`STARS_PER_LOCAL_CELL`] stars (10 pc to 1 kpc). A
//!   cell's stars are a pure function of (bin, cell index): a hash of both seeds a
//!   SplitMix64, which draws a Poisson count of candidates from an upper bound of the
//!   density over the cell, places them uniformly, and keeps each with probability
//!   density / bound (so the density follows the model, arms and all). The same cell gives
//!   the same stars whatever order cells are visited in and whatever the cache holds.
//! - **Magnitudes** are uniform inside the bin ([`LfBin::centre_mag`] ± ½), the spectral
//!   type is the bin's dwarf or, with the bin's giant share, its giant
//!   ([`super::constants::BIN_TYPES`]).
//! - **Never twice.** A star that the Sun would see brighter than V 7.5 (with the dust) is
//!   the catalog's, and is not generated. Fainter, the bundled catalog still holds part of
//!   the sky ([`super::constants::CATALOG_COMPLETENESS`]); a generated star there is kept
//!   with probability 1 − completeness, so catalog + generated is the model's sky.
//! - **What is seen.** From a camera, each bin is visited only out to the distance where
//!   its brightest stars fall below the faintest magnitude; a star is seen when
//!   M + 5 log10(d/10 pc) + A_V(camera → star) is at most the faintest magnitude.
//!   [`StarGenerator::for_each_visible`] is what a renderer draws and what
//!   [`StarGenerator::count`] counts.
//! - **Memory.** Generated cells sit in a cache with a byte cap (FIFO eviction); a cell
//!   that is evicted is generated again, identically.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};

use glam::DVec3;
use serde::Serialize;

use super::constants::{BIN_TYPES, CATALOG_COMPLETENESS, LY_PER_PC};
use super::model::{BOUND_HEIGHT_PC, BOUND_RADIUS_PC, GalaxyModel, NBINS, POPULATIONS, Population};
use super::sky::{EXTINCTION_RULE, extinction_between};
use crate::octree::SplitMix64;

/// A cell at the Sun holds about this many stars of its bin.
pub const STARS_PER_LOCAL_CELL: f64 = 16.0;
/// The smallest and largest cell edges, pc.
pub const MIN_CELL_PC: f64 = 10.0;
pub const MAX_CELL_PC: f64 = 1_000.0;
/// A cell whose expected number of candidates is below this is empty (it loses at most
/// this many stars on average).
pub const MIN_EXPECTED_PER_CELL: f64 = 1e-6;
/// The default byte cap of the cell cache (the whole galaxy's budget is 256 MiB).
pub const DEFAULT_CACHE_BYTES: usize = 128 << 20;
/// Below this V seen from the Sun, stars are the catalog's ("never twice").
pub const CATALOG_COMPLETE_TO_V: f64 = 7.5;
/// Latitude bands of [`SkyCount`], degrees.
pub const LATITUDE_EDGES_DEG: [f64; 8] = [-90.0, -60.0, -30.0, -10.0, 10.0, 30.0, 60.0, 90.0];
/// The first magnitude bin of [`SkyCount`] holds everything up to this.
pub const FIRST_BIN_MAX: f64 = -1.0;

/// Which cell: a bin and its integer cube.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CellKey {
    pub bin: u8,
    pub index: [i32; 3],
}

/// One generated star, as its cell stores it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneratedStar {
    /// Galactocentric position, pc (f32 is 2e-3 pc at 30 kpc).
    pub pos_pc: [f32; 3],
    pub abs_mag_v: f32,
    /// V extinction from the Sun, mag (NaN where the never-twice rule did not need it).
    pub av_from_sun: f32,
    pub bin: u8,
    pub giant: bool,
}

impl GeneratedStar {
    pub fn pos_pc(&self) -> DVec3 {
        DVec3::new(
            f64::from(self.pos_pc[0]),
            f64::from(self.pos_pc[1]),
            f64::from(self.pos_pc[2]),
        )
    }

    /// Its MK type, e.g. `K0III`.
    pub fn spectral_type(&self) -> &'static str {
        let t = &BIN_TYPES[usize::from(self.bin)];
        if self.giant { t.2 } else { t.0 }
    }

    /// Its surface temperature, K (for the colour).
    pub fn temperature_k(&self) -> f32 {
        let t = &BIN_TYPES[usize::from(self.bin)];
        if self.giant { t.3 } else { t.1 }
    }
}

/// A generated star as a camera sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeenStar {
    pub star: GeneratedStar,
    /// Its cell and index there: its name ([`SeenStar::name`]).
    pub cell: CellKey,
    pub index: u32,
    pub pos_ly: DVec3,
    pub distance_ly: f64,
    /// V seen from the camera, with the dust.
    pub app_mag_v: f64,
    /// The dust between the camera and the star, magnitudes [B, V, R].
    pub extinction_bvr: [f32; 3],
}

impl SeenStar {
    /// The name a click shows: `Generated b:x:y:z:i` (stable: the cell and index).
    pub fn name(&self) -> String {
        let [x, y, z] = self.cell.index;
        format!("Generated {}:{x}:{y}:{z}:{}", self.cell.bin, self.index)
    }
}

/// Counts of generated stars brighter than a magnitude.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SkyCount {
    pub from_ly: [f64; 3],
    pub faintest: f64,
    /// Half-magnitude bins: `generated` stars with V in (previous max, max]; the first bin
    /// holds everything up to [`FIRST_BIN_MAX`].
    pub bins: Vec<MagBin>,
    /// Per galactic-latitude band (IAU (l, b) directions from the camera).
    pub bands: Vec<LatitudeBand>,
    pub generated: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MagBin {
    pub max: f64,
    pub generated: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LatitudeBand {
    pub b_min_deg: f64,
    pub b_max_deg: f64,
    pub generated: u64,
    pub per_square_degree: f64,
}

impl SkyCount {
    /// Generated stars with V in (lo, hi].
    pub fn between(&self, lo: f64, hi: f64) -> u64 {
        let mut prev = f64::NEG_INFINITY;
        let mut n = 0;
        for b in &self.bins {
            if prev >= lo - 1e-9 && b.max <= hi + 1e-9 {
                n += b.generated;
            }
            prev = b.max;
        }
        n
    }
}

#[derive(Default)]
struct CellCache {
    map: HashMap<CellKey, Arc<Vec<GeneratedStar>>>,
    order: VecDeque<CellKey>,
    bytes: usize,
}

fn cell_bytes(n: usize) -> usize {
    n * std::mem::size_of::<GeneratedStar>() + 96
}

/// The generator: the model, each bin's cell size, and the cell cache.
pub struct StarGenerator {
    model: GalaxyModel,
    cell_size_pc: [f64; NBINS],
    /// Per bin: (the upper bound of the density's arm factor per population).
    cache: Mutex<CellCache>,
    cache_cap_bytes: usize,
}

impl std::fmt::Debug for StarGenerator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StarGenerator")
            .field("cache_bytes", &self.cache_bytes())
            .field("cache_cap_bytes", &self.cache_cap_bytes)
            .finish_non_exhaustive()
    }
}

/// The cell's deterministic seed.
fn cell_seed(key: CellKey) -> u64 {
    let mut h = SplitMix64(0x6A09_E667_F3BC_C909 ^ u64::from(key.bin));
    let mut s = h.next();
    for c in key.index {
        h.0 = s ^ (i64::from(c) as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93);
        s = h.next();
    }
    s
}

fn poisson(rng: &mut SplitMix64, lambda: f64) -> u64 {
    if lambda < 30.0 {
        let limit = (-lambda).exp();
        let mut k = 0;
        let mut p = rng.unit();
        while p > limit {
            k += 1;
            p *= rng.unit();
        }
        k
    } else {
        (lambda + lambda.sqrt() * rng.gauss()).round().max(0.0) as u64
    }
}

/// The completeness of the bundled catalog at V seen from the Sun.
pub fn catalog_completeness(v_from_sun: f64) -> f64 {
    CATALOG_COMPLETENESS
        .iter()
        .find(|(lo, hi, _)| v_from_sun > *lo && v_from_sun <= *hi)
        .map_or(0.0, |r| r.2)
}

fn distance_modulus(d_pc: f64) -> f64 {
    5.0 * (d_pc.max(1e-9) / 10.0).log10()
}

impl StarGenerator {
    pub fn new(model: GalaxyModel) -> Self {
        Self::with_cache_cap(model, DEFAULT_CACHE_BYTES)
    }

    pub fn with_cache_cap(model: GalaxyModel, cache_cap_bytes: usize) -> Self {
        let cell_size_pc = model.bins.map(|b| {
            (STARS_PER_LOCAL_CELL / b.stars_per_pc3)
                .cbrt()
                .clamp(MIN_CELL_PC, MAX_CELL_PC)
        });
        Self {
            model,
            cell_size_pc,
            cache: Mutex::new(CellCache::default()),
            cache_cap_bytes,
        }
    }

    pub fn model(&self) -> &GalaxyModel {
        &self.model
    }

    /// The cell edge of bin `b`, pc.
    pub fn cell_size_pc(&self, b: usize) -> f64 {
        self.cell_size_pc[b]
    }

    /// Bytes the cache holds now.
    pub fn cache_bytes(&self) -> usize {
        self.cache.lock().map_or(0, |c| c.bytes)
    }

    /// An upper bound of bin `b`'s star density over the box `[lo, hi]` (galactocentric pc).
    fn density_bound(&self, b: usize, lo: DVec3, hi: DVec3) -> f64 {
        let m = &self.model;
        let near = DVec3::ZERO.clamp(lo, hi);
        let r_min = near.x.hypot(near.y);
        let far_x = lo.x.abs().max(hi.x.abs());
        let far_y = lo.y.abs().max(hi.y.abs());
        let r_max = far_x.hypot(far_y);
        let z_min = near.z.abs();
        let mut bound = 0.0;
        for k in 0..POPULATIONS {
            let n = m.stars_per_shape[k][b];
            if n <= 0.0 {
                continue;
            }
            if k == Population::Bulge.index() {
                if m.components.bulge {
                    bound += n * m.bulge_bound(near.length());
                }
                continue;
            }
            let mut s = (-r_min / m.scale_length_pc[k] - z_min / m.scale_height_pc[k]).exp();
            if m.components.hole {
                s *= m.hole(r_max);
            }
            s *= m.arm_factor_max(k);
            bound += n * s / m.sun_norm[k];
        }
        bound
    }

    /// The stars of one cell (generated or from the cache).
    pub fn cell(&self, key: CellKey) -> Arc<Vec<GeneratedStar>> {
        if let Ok(c) = self.cache.lock() {
            if let Some(s) = c.map.get(&key) {
                return Arc::clone(s);
            }
        }
        let stars = Arc::new(self.generate_cell(key));
        if let Ok(mut c) = self.cache.lock() {
            let add = cell_bytes(stars.len());
            if !stars.is_empty() && add <= self.cache_cap_bytes && !c.map.contains_key(&key) {
                while c.bytes + add > self.cache_cap_bytes {
                    let Some(old) = c.order.pop_front() else {
                        break;
                    };
                    if let Some(v) = c.map.remove(&old) {
                        c.bytes -= cell_bytes(v.len());
                    }
                }
                c.bytes += add;
                c.order.push_back(key);
                c.map.insert(key, Arc::clone(&stars));
            }
        }
        stars
    }

    /// Generates a cell from nothing but its key (see the module docs).
    pub fn generate_cell(&self, key: CellKey) -> Vec<GeneratedStar> {
        let b = usize::from(key.bin);
        if b >= NBINS {
            return Vec::new();
        }
        let s = self.cell_size_pc[b];
        let lo = DVec3::new(
            f64::from(key.index[0]),
            f64::from(key.index[1]),
            f64::from(key.index[2]),
        ) * s;
        let hi = lo + DVec3::splat(s);
        let bound = self.density_bound(b, lo, hi);
        let lambda = bound * s * s * s;
        if lambda.is_nan() || lambda < MIN_EXPECTED_PER_CELL {
            return Vec::new();
        }
        let m = &self.model;
        let bin = m.bins[b];
        let types = BIN_TYPES[b];
        let mut rng = SplitMix64(cell_seed(key));
        let n = poisson(&mut rng, lambda);
        let mut out = Vec::new();
        let last_edge = CATALOG_COMPLETENESS
            .last()
            .map_or(CATALOG_COMPLETE_TO_V, |r| r.1);
        for _ in 0..n {
            let q = lo + DVec3::new(rng.unit(), rng.unit(), rng.unit()) * s;
            let accept = rng.unit() * bound;
            let mag = bin.centre_mag - 0.5 + rng.unit();
            let giant_u = rng.unit();
            let keep_u = rng.unit();
            let density = m.star_density(b, q);
            if accept >= density {
                continue;
            }
            let giant = giant_u < types.4;
            let v0 = mag + distance_modulus((q - m.sun_pc).length());
            let mut av_from_sun = f32::NAN;
            if v0 <= last_edge {
                let a = if m.components.dust {
                    extinction_between(m, m.sun_pc, q, EXTINCTION_RULE)[1]
                } else {
                    0.0
                };
                if keep_u < catalog_completeness(v0 + a) {
                    continue;
                }
                av_from_sun = a as f32;
            }
            out.push(GeneratedStar {
                pos_pc: [q.x as f32, q.y as f32, q.z as f32],
                abs_mag_v: mag as f32,
                av_from_sun,
                bin: key.bin,
                giant,
            });
        }
        out
    }

    /// Every generated star seen from `from_ly` (universe frame) at V ≤ `faintest`, with
    /// the dust, handed to `f` (bin by bin, cell by cell, in a fixed order).
    pub fn for_each_visible(&self, from_ly: DVec3, faintest: f64, mut f: impl FnMut(&SeenStar)) {
        let m = &self.model;
        let cam = m.frame.galactocentric_pc(from_ly);
        let at_sun = (cam - m.sun_pc).length() < 1e-6;
        for b in 0..NBINS {
            let bright = m.bins[b].centre_mag - 0.5;
            let d_max = 10.0 * 10f64.powf((faintest - bright) / 5.0);
            if !d_max.is_finite() || d_max < 1e-3 {
                continue;
            }
            let s = self.cell_size_pc[b];
            let lim = DVec3::new(BOUND_RADIUS_PC, BOUND_RADIUS_PC, BOUND_HEIGHT_PC);
            let lo_p = (cam - DVec3::splat(d_max)).max(-lim);
            let hi_p = (cam + DVec3::splat(d_max)).min(lim);
            if lo_p.cmpgt(hi_p).any() {
                continue;
            }
            let lo_i = (lo_p / s).floor();
            let hi_i = (hi_p / s).floor();
            for ix in lo_i.x as i32..=hi_i.x as i32 {
                for iy in lo_i.y as i32..=hi_i.y as i32 {
                    for iz in lo_i.z as i32..=hi_i.z as i32 {
                        let box_lo = DVec3::new(f64::from(ix), f64::from(iy), f64::from(iz)) * s;
                        let box_hi = box_lo + DVec3::splat(s);
                        if (cam.clamp(box_lo, box_hi) - cam).length() > d_max {
                            continue;
                        }
                        let key = CellKey {
                            bin: b as u8,
                            index: [ix, iy, iz],
                        };
                        let stars = self.cell(key);
                        for (i, st) in stars.iter().enumerate() {
                            let p = st.pos_pc();
                            let d = (p - cam).length();
                            let v0 = f64::from(st.abs_mag_v) + distance_modulus(d);
                            if v0 > faintest {
                                continue;
                            }
                            let ext = if !m.components.dust {
                                [0.0; 3]
                            } else if at_sun && st.av_from_sun.is_finite() {
                                let a = f64::from(st.av_from_sun);
                                super::constants::EXTINCTION_BVR_OVER_V.map(|r| r * a)
                            } else {
                                extinction_between(m, cam, p, EXTINCTION_RULE)
                            };
                            let v = v0 + ext[1];
                            if v > faintest {
                                continue;
                            }
                            f(&SeenStar {
                                star: *st,
                                cell: key,
                                index: i as u32,
                                pos_ly: m.frame.universe_from_galactocentric_pc(p),
                                distance_ly: d * LY_PER_PC,
                                app_mag_v: v,
                                extinction_bvr: ext.map(|e| e as f32),
                            });
                        }
                    }
                }
            }
        }
    }

    /// The generated stars seen from `from_ly` at V ≤ `faintest`.
    pub fn visible(&self, from_ly: DVec3, faintest: f64) -> Vec<SeenStar> {
        let mut out = Vec::new();
        self.for_each_visible(from_ly, faintest, |s| out.push(*s));
        out
    }

    /// What [`Self::for_each_visible`] draws, counted in half-magnitude bins and galactic
    /// latitude bands (`nebulon sky count`).
    pub fn count(&self, from_ly: DVec3, faintest: f64) -> SkyCount {
        let last_max = if faintest <= FIRST_BIN_MAX {
            FIRST_BIN_MAX
        } else {
            (faintest * 2.0).ceil() / 2.0
        };
        let nbins = ((last_max - FIRST_BIN_MAX) / 0.5).round() as usize + 1;
        let mut bins: Vec<MagBin> = (0..nbins)
            .map(|i| MagBin {
                max: FIRST_BIN_MAX + 0.5 * i as f64,
                generated: 0,
            })
            .collect();
        let mut bands: Vec<LatitudeBand> = LATITUDE_EDGES_DEG
            .windows(2)
            .map(|w| LatitudeBand {
                b_min_deg: w[0],
                b_max_deg: w[1],
                generated: 0,
                per_square_degree: 0.0,
            })
            .collect();
        let mut total = 0;
        let frame = self.model.frame;
        self.for_each_visible(from_ly, faintest, |s| {
            let i = if s.app_mag_v <= FIRST_BIN_MAX {
                0
            } else {
                (((s.app_mag_v - FIRST_BIN_MAX) / 0.5).ceil() as usize).min(nbins - 1)
            };
            bins[i].generated += 1;
            let (_, lat) = frame.galactic_from_direction(s.pos_ly - from_ly);
            if let Some(band) = bands
                .iter_mut()
                .find(|b| lat >= b.b_min_deg && lat <= b.b_max_deg)
            {
                band.generated += 1;
            }
            total += 1;
        });
        let sq_deg_per_sr = (180.0 / std::f64::consts::PI).powi(2);
        for b in &mut bands {
            let area = std::f64::consts::TAU
                * (b.b_max_deg.to_radians().sin() - b.b_min_deg.to_radians().sin())
                * sq_deg_per_sr;
            b.per_square_degree = b.generated as f64 / area;
        }
        SkyCount {
            from_ly: from_ly.to_array(),
            faintest,
            bins,
            bands,
            generated: total,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn generator() -> StarGenerator {
        StarGenerator::new(GalaxyModel::bundled())
    }

    #[test]
    fn the_same_cell_gives_the_same_stars_in_any_order() {
        let keys: Vec<CellKey> = (0..40)
            .map(|i| CellKey {
                bin: (i % 12) as u8,
                index: [i * 7 - 100, 2 - i, (i % 3) - 1],
            })
            .collect();
        // Real cells near the Sun too, where the never-twice rule bites.
        let g1 = generator();
        let sun = g1.model().sun_pc;
        let mut keys = keys;
        for b in [0u8, 5, 7, 9, 12] {
            let s = g1.cell_size_pc(usize::from(b));
            let i = (sun / s).floor();
            keys.push(CellKey {
                bin: b,
                index: [i.x as i32, i.y as i32, i.z as i32],
            });
        }
        // Bit for bit (NaN, where the Sun's dust was not needed, equals itself here).
        let bits = |v: &[GeneratedStar]| -> Vec<(u32, u32, u32, u32, u32, u8, bool)> {
            v.iter()
                .map(|s| {
                    (
                        s.pos_pc[0].to_bits(),
                        s.pos_pc[1].to_bits(),
                        s.pos_pc[2].to_bits(),
                        s.abs_mag_v.to_bits(),
                        s.av_from_sun.to_bits(),
                        s.bin,
                        s.giant,
                    )
                })
                .collect()
        };
        let first: Vec<_> = keys.iter().map(|&k| bits(&g1.cell(k))).collect();
        assert!(first.iter().map(Vec::len).sum::<usize>() > 0);
        // Reverse order, a tiny cache that evicts all the time.
        let g2 = StarGenerator::with_cache_cap(GalaxyModel::bundled(), 1024);
        for (i, k) in keys.iter().enumerate().rev() {
            assert!(bits(&g2.cell(*k)) == first[i], "{k:?}");
        }
        for (i, k) in keys.iter().enumerate() {
            assert!(bits(&g2.cell(*k)) == first[i], "{k:?} again");
        }
        assert!(g2.cache_bytes() <= 1024);
        // The whole sky from elsewhere, twice, with different caches.
        let from = DVec3::new(-1500.0, 800.0, 300.0);
        let a = g1.visible(from, 6.5);
        let b = g2.visible(from, 6.5);
        assert!(!a.is_empty());
        assert!(a.len() == b.len());
        for (x, y) in a.iter().zip(&b) {
            assert!(x.name() == y.name() && x.app_mag_v.to_bits() == y.app_mag_v.to_bits());
        }
    }

    #[test]
    fn never_twice_from_the_sun_nothing_brighter_than_7_5() {
        let g = generator();
        let c = g.count(DVec3::ZERO, 8.0);
        assert_eq!(c.between(f64::NEG_INFINITY, 7.5), 0, "{c:?}");
        assert!(c.between(7.5, 8.0) > 0, "{c:?}");
    }

    #[test]
    fn completeness_steps() {
        assert_eq!(catalog_completeness(3.0), 1.0);
        assert_eq!(catalog_completeness(7.5), 1.0);
        assert!((catalog_completeness(8.0) - 0.356).abs() < 0.01);
        assert_eq!(catalog_completeness(12.0), 0.0);
    }
}
