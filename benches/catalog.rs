//! Parse throughput of the shipped catalogs (criterion, `Throughput::Bytes` so the report is in
//! MB/s). Loading includes building the objects and the name index, as `Catalog::load_bytes`
//! does for the app.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nebulon::catalog::Catalog;

/// Celestia's catalogs, byte for byte as `catalogs/` ships them.
const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/catalogs/");

fn parse(c: &mut Criterion) {
    let mut group = c.benchmark_group("catalog_parse");
    for file in ["galaxies.dsc", "openclusters.dsc", "globulars.dsc"] {
        let path = Path::new(DATA).join(file);
        let bytes = std::fs::read(&path).expect("the bundled catalogs are readable");
        group.throughput(Throughput::Bytes(bytes.len() as u64));
        group.bench_function(file, |b| {
            b.iter(|| {
                let mut catalog = Catalog::new();
                let report = catalog.load_bytes(black_box(&bytes), &path);
                black_box((catalog.len(), report.diagnostics.len()))
            });
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = parse
}
criterion_main!(benches);
