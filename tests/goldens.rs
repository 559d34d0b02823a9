//! Issue 4: golden screenshots of the eight demo nebulae from far, near and inside (the
//! thesis's "aus der Ferne, aus der Nähe, aus dem Inneren"), rendered through the same path
//! as `nebulon shot --goto NAME --view V` (catalog, residency, generated demo volumes).
//! Each golden was reviewed by eye; `NEBULON_UPDATE_GOLDENS=1` rewrites them.

mod common;

use nebulon::catalog::ObjectKind;
use nebulon::universe::{Universe, demo_catalog_path};
use nebulon::view::RenderSettings;
use nebulon::view::scene::{View, nebula_camera};

use common::{check_golden, gpu, mean_brightness};

const SIZE: [u32; 2] = [128, 72];
const DEMO_SIZE: u32 = 48;

#[test]
fn issue_4_golden_views_of_the_eight_nebulae() {
    common::in_process_cache();
    let universe = Universe::load(&[demo_catalog_path()], Some(DEMO_SIZE))
        .expect("the bundled demo catalog loads");
    let mut ids: Vec<usize> = universe.volumes.keys().copied().collect();
    ids.sort_unstable();
    assert_eq!(ids.len(), 8, "eight nebulae with volumes in the demo");
    let mut failures = Vec::new();
    for id in ids {
        let o = universe.catalog.get(id).expect("id");
        let placement = universe.placement(id).expect("placement");
        let dims = universe.volume_dims(id).expect("dims");
        // Named by the catalog's Mesh (`m2-9.vol`, `calabash.png`), not by the cache file.
        let stem = match &o.kind {
            ObjectKind::Nebula {
                mesh: Some(mesh), ..
            } => mesh.file_stem().and_then(|s| s.to_str()).expect("stem"),
            other => panic!("{}: {other:?}", o.name()),
        }
        .to_owned();
        for view in View::ALL {
            let camera = nebula_camera(&placement, dims, view, None, 45f64.to_radians());
            let img = universe
                .render_shot(
                    gpu(),
                    &camera,
                    SIZE,
                    |i| RenderSettings {
                        intensity: universe.catalog_intensity(i),
                        ..RenderSettings::default()
                    },
                    false,
                )
                .expect("render");
            assert!(
                mean_brightness(&img) > 0.3,
                "{} {}: blank",
                o.name(),
                view.name()
            );
            if let Err(e) = check_golden(&format!("{stem}-{}", view.name()), &img) {
                failures.push(e);
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
