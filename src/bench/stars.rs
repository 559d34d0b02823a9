//! `nebulon bench stars`: the star octree ([`crate::star_octree`]) against a linear scan of
//! every star, side by side in one run, on the bundled catalog's real stars (`catalogs/`:
//! Hipparcos plus Celestia's `.stc` files) and on 1,000,000 synthetic ones
//! ([`crate::star_octree::synthetic_stars`], fixed seed).
//!
//! Each query is what a frame asks: the stars brighter than a limit seen from a point,
//! all-sky or in a 60° × 40° frustum. Each figure is the median of several repeats; both
//! methods must return the same set, which the report records.

use std::path::Path;
use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use crate::catalog::Catalog;
use crate::octree::Frustum;
use crate::star_octree::{StarOctree, StarQuery, scan, synthetic_stars};

/// Synthetic stars in the large run.
pub const SYNTHETIC_STARS: usize = 1_000_000;
const SEED: u64 = 0x0073_7461_7273;

#[derive(Clone, Debug, Serialize)]
pub struct StarBenchRow {
    pub sky: String,
    pub query: String,
    pub stars: usize,
    pub selected: usize,
    pub octree_us: f64,
    pub scan_us: f64,
    /// `scan_us / octree_us`.
    pub ratio: f64,
    pub agree: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct StarBenchReport {
    pub rows: Vec<StarBenchRow>,
    /// Octree build times, ms, per sky.
    pub build_ms: Vec<(String, f64)>,
}

impl StarBenchReport {
    /// A table on stderr (stdout is for `--json`).
    pub fn print_table(&self) {
        for (sky, ms) in &self.build_ms {
            eprintln!("star octree over {sky}: built in {ms:.1} ms");
        }
        eprintln!(
            "{:<14} {:<44} {:>9} {:>11} {:>11} {:>8}",
            "sky", "query", "selected", "octree µs", "scan µs", "ratio"
        );
        for r in &self.rows {
            eprintln!(
                "{:<14} {:<44} {:>9} {:>11.1} {:>11.1} {:>7.1}×{}",
                r.sky,
                r.query,
                r.selected,
                r.octree_us,
                r.scan_us,
                r.ratio,
                if r.agree { "" } else { "  MISMATCH" }
            );
        }
    }
}

/// The queries: (label, observer, limit, frustum?).
fn queries() -> Vec<(String, DVec3, f64, Option<Frustum>)> {
    let view =
        |eye: DVec3, dir: DVec3| Frustum::new(eye, dir, DVec3::Y, 40f64.to_radians(), 1.5, 1e-6);
    let far = DVec3::new(800.0, 30.0, -600.0);
    vec![
        (
            "from the Sun, all sky, m ≤ 6.5".to_owned(),
            DVec3::ZERO,
            6.5,
            None,
        ),
        (
            "from the Sun, 60°×40° view, m ≤ 8".to_owned(),
            DVec3::ZERO,
            8.0,
            Some(view(DVec3::ZERO, DVec3::new(1.0, 0.2, 0.3))),
        ),
        ("1000 ly out, all sky, m ≤ 6.5".to_owned(), far, 6.5, None),
        (
            "1000 ly out, 60°×40° view, m ≤ 10".to_owned(),
            far,
            10.0,
            Some(view(far, -far)),
        ),
    ]
}

/// The benchmark: the real stars of `catalog_dir` (the bundled `catalogs/` in
/// `nebulon bench stars`) and `synthetic` synthetic ones, with the median of `repeats` runs.
pub fn run(
    catalog_dir: &Path,
    synthetic: usize,
    repeats: usize,
) -> anyhow::Result<StarBenchReport> {
    let mut catalog = Catalog::new();
    catalog.load_path(catalog_dir)?;
    let real: Vec<(DVec3, f64)> = catalog
        .stars()
        .stars()
        .iter()
        .map(|s| (s.pos_ly, f64::from(s.abs_mag)))
        .collect();
    let fake = synthetic_stars(synthetic, SEED);
    let mut report = StarBenchReport {
        rows: Vec::new(),
        build_ms: Vec::new(),
    };
    for (sky, items) in [("real", &real), ("synthetic", &fake)] {
        let label = format!("{sky} ({} stars)", items.len());
        let t = Instant::now();
        let tree = StarOctree::from_points(items);
        report
            .build_ms
            .push((label, t.elapsed().as_secs_f64() * 1e3));
        for (query, observer, limit, frustum) in queries() {
            let q = StarQuery {
                observer_ly: observer,
                limit_app_mag: limit,
                frustum: frustum.as_ref(),
            };
            let (mut a, mut b) = (Vec::new(), Vec::new());
            let octree_us = super::median(&mut times(repeats, || tree.query(&q, &mut a)));
            let scan_us = super::median(&mut times(repeats, || scan(items, &q, &mut b)));
            a.sort_unstable();
            report.rows.push(StarBenchRow {
                sky: sky.to_owned(),
                query,
                stars: items.len(),
                selected: b.len(),
                octree_us,
                scan_us,
                ratio: scan_us / octree_us.max(1e-3),
                agree: a == b,
            });
        }
    }
    Ok(report)
}

fn times(repeats: usize, mut f: impl FnMut()) -> Vec<f64> {
    f(); // warm caches and the output's capacity
    (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_run_agrees() {
        let dir = crate::bundled::catalog_dir();
        let report = run(&dir, 20_000, 1).expect("runs");
        assert_eq!(report.rows.len(), 8);
        for row in &report.rows {
            assert!(row.agree, "{row:?}");
        }
        assert!(report.rows.iter().any(|r| r.selected > 0));
    }
}
