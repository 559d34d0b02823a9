//! `nebulon bench octree`: the deep-sky octree against a linear scan, side by side in one run.
//!
//! Builds [`crate::octree::synthetic_items`] (1,000,000 objects, fixed seed), then times a
//! centre-distance query and a frustum query that each select a few tenths of a percent, as
//! the residency rule and the view do, with the octree and with a plain loop over all objects.
//! Each figure is the median of several repeats; both methods must return the same set, which
//! the report records. The criterion benches (`benches/octree.rs`) measure the same kind of
//! queries for regression tracking; this module gives one self-contained table.

use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use crate::octree::{Frustum, Octree, OctreeItem, synthetic_items};

/// Objects in the synthetic universe.
pub const OBJECTS: usize = 1_000_000;
/// Seed of the synthetic universe.
pub const SEED: u64 = 0x006e_6562_756c_6f6e;

#[derive(Clone, Debug, Serialize)]
pub struct OctreeBenchRow {
    pub query: String,
    /// Objects selected (by both methods).
    pub selected: usize,
    /// Median query time, microseconds.
    pub octree_us: f64,
    pub scan_us: f64,
    /// `scan_us / octree_us`.
    pub ratio: f64,
    /// Whether the octree and the scan returned the same set.
    pub agree: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct OctreeBenchReport {
    pub objects: usize,
    pub build_ms: f64,
    pub nodes: usize,
    pub rows: Vec<OctreeBenchRow>,
}

impl OctreeBenchReport {
    /// A human-readable table on stderr (stdout is for `--json`).
    pub fn print_table(&self) {
        eprintln!(
            "octree: {} objects, built in {:.1} ms ({} nodes)",
            self.objects, self.build_ms, self.nodes
        );
        eprintln!(
            "{:<34} {:>9} {:>12} {:>12} {:>8}",
            "query", "selected", "octree µs", "scan µs", "ratio"
        );
        for r in &self.rows {
            eprintln!(
                "{:<34} {:>9} {:>12.1} {:>12.1} {:>7.1}×{}",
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

/// The benchmark at full size.
pub fn run() -> OctreeBenchReport {
    run_with(OBJECTS, 15, 5)
}

/// The benchmark with `objects` items, taking the median of `octree_repeats` octree runs and
/// `scan_repeats` scans per query (small sizes are for tests).
pub fn run_with(objects: usize, octree_repeats: usize, scan_repeats: usize) -> OctreeBenchReport {
    let items = synthetic_items(objects, SEED);
    let start = Instant::now();
    let tree = Octree::build(&items);
    let build_ms = start.elapsed().as_secs_f64() * 1e3;

    let mut rows = Vec::new();
    let (point, distance) = distance_query();
    rows.push(compare(
        format!("within {distance:.0} ly of the centre"),
        octree_repeats,
        scan_repeats,
        |out| tree.within_distance(point, distance, out),
        |out| scan_distance(&items, point, distance, out),
    ));
    let frustum = frustum_query();
    rows.push(compare(
        "frustum 4°×6° through the cube".to_owned(),
        octree_repeats,
        scan_repeats,
        |out| tree.in_frustum(&frustum, out),
        |out| scan_frustum(&items, &frustum, out),
    ));
    OctreeBenchReport {
        objects,
        build_ms,
        nodes: tree.node_count(),
        rows,
    }
}

/// A sphere of 0.18 × the cube's half-size around its centre: about 0.3 % of the uniform
/// part, more where a cluster falls inside.
pub fn distance_query() -> (DVec3, f64) {
    (DVec3::new(1.0e5, -5.0e4, 2.0e4), 1.8e5)
}

/// An eye outside the cube looking through it with a 4° × 6° field of view.
pub fn frustum_query() -> Frustum {
    let eye = DVec3::new(-1.2e6, 3.0e4, -2.0e4);
    Frustum::new(
        eye,
        DVec3::new(1.0, 0.02, 0.01),
        DVec3::Y,
        4f64.to_radians(),
        1.5,
        1.0,
    )
}

/// The linear scan the octree must beat.
pub fn scan_distance(items: &[OctreeItem], point: DVec3, distance_ly: f64, out: &mut Vec<u32>) {
    out.clear();
    let d2 = distance_ly * distance_ly;
    for (i, it) in items.iter().enumerate() {
        if it.center_ly.distance_squared(point) <= d2 {
            out.push(i as u32);
        }
    }
}

pub fn scan_frustum(items: &[OctreeItem], frustum: &Frustum, out: &mut Vec<u32>) {
    out.clear();
    for (i, it) in items.iter().enumerate() {
        if frustum.intersects_sphere(it.center_ly, it.radius_ly.max(0.0)) {
            out.push(i as u32);
        }
    }
}

fn compare(
    query: String,
    octree_repeats: usize,
    scan_repeats: usize,
    mut octree: impl FnMut(&mut Vec<u32>),
    mut scan: impl FnMut(&mut Vec<u32>),
) -> OctreeBenchRow {
    let mut a = Vec::new();
    let mut b = Vec::new();
    let octree_us = median_us(octree_repeats, || octree(&mut a));
    let scan_us = median_us(scan_repeats, || scan(&mut b));
    a.sort_unstable();
    b.sort_unstable();
    OctreeBenchRow {
        query,
        selected: b.len(),
        octree_us,
        scan_us,
        ratio: scan_us / octree_us.max(1e-3),
        agree: a == b,
    }
}

fn median_us(repeats: usize, mut f: impl FnMut()) -> f64 {
    f(); // warm caches and the output vector's capacity
    let mut times: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_run_agrees_and_serializes() {
        let report = run_with(20_000, 3, 1);
        assert_eq!(report.rows.len(), 2);
        for row in &report.rows {
            assert!(row.agree, "{row:?}");
            assert!(row.selected > 0, "{row:?}");
        }
        let json = serde_json::to_value(&report).expect("serializable");
        assert!(json["rows"][0]["ratio"].is_number());
    }
}
