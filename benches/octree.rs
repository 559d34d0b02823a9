//! The octree against a linear scan over 1,000,000 synthetic objects (criterion): a
//! centre-distance query and a frustum query, each selecting well under 1 %. `nebulon bench
//! octree` prints the same comparison as one table; this is for regression tracking.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use nebulon::octree::{Frustum, Octree, OctreeItem, synthetic_items};

const OBJECTS: usize = 1_000_000;
const SEED: u64 = 0x006e_6562_756c_6f6e;

fn scan_distance(items: &[OctreeItem], p: DVec3, d: f64, out: &mut Vec<u32>) {
    out.clear();
    let d2 = d * d;
    out.extend(
        (0..items.len() as u32).filter(|&i| items[i as usize].center_ly.distance_squared(p) <= d2),
    );
}

fn scan_frustum(items: &[OctreeItem], f: &Frustum, out: &mut Vec<u32>) {
    out.clear();
    out.extend((0..items.len() as u32).filter(|&i| {
        f.intersects_sphere(items[i as usize].center_ly, items[i as usize].radius_ly)
    }));
}

fn queries(c: &mut Criterion) {
    let items = synthetic_items(OBJECTS, SEED);
    let tree = Octree::build(&items);
    let mut out = Vec::new();

    let (p, d) = (DVec3::new(1.0e5, -5.0e4, 2.0e4), 1.8e5);
    scan_distance(&items, p, d, &mut out);
    assert!(
        !out.is_empty() && out.len() < OBJECTS / 100,
        "selects ≤ 1 %: {}",
        out.len()
    );
    let mut g = c.benchmark_group("octree_distance");
    g.bench_function("octree", |b| {
        b.iter(|| tree.within_distance(black_box(p), d, &mut out));
    });
    g.bench_function("scan", |b| {
        b.iter(|| scan_distance(&items, black_box(p), d, &mut out));
    });
    g.finish();

    let eye = DVec3::new(-1.2e6, 3.0e4, -2.0e4);
    let f = Frustum::new(
        eye,
        DVec3::new(1.0, 0.02, 0.01),
        DVec3::Y,
        4f64.to_radians(),
        1.5,
        1.0,
    );
    scan_frustum(&items, &f, &mut out);
    assert!(
        !out.is_empty() && out.len() < OBJECTS / 100,
        "selects ≤ 1 %: {}",
        out.len()
    );
    let mut g = c.benchmark_group("octree_frustum");
    g.bench_function("octree", |b| {
        b.iter(|| tree.in_frustum(black_box(&f), &mut out));
    });
    g.bench_function("scan", |b| {
        b.iter(|| scan_frustum(&items, black_box(&f), &mut out));
    });
    g.finish();
}

fn build(c: &mut Criterion) {
    let items = synthetic_items(OBJECTS, SEED);
    let mut g = c.benchmark_group("octree_build");
    g.sample_size(10);
    g.bench_function("1M", |b| {
        b.iter(|| Octree::build(black_box(&items)).node_count());
    });
    g.finish();
}

criterion_group!(benches, queries, build);
criterion_main!(benches);
