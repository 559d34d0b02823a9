//! Issue 29: a reconstruction does not depend on the container. Each bundled photograph as
//! PNG and as JPEG (quality 95, encoded here with the `image` crate) gives the same volume
//! dimensions at `--size 48` (depth within 2 voxels): the extent along the line of sight
//! follows the nebula, not the JPEG noise in its faint outskirts. A guard: the issue's
//! held-out photograph (48×48×19 as PNG, ×29 as JPEG) is not among these four, and all four
//! agree already (measured: 48, 41, 48 and 21 voxels deep, the same from both). Not fixed:
//! with `--stretch asinh` the Calabash gives 48×48×41 as PNG and 48×48×48 as JPEG.

use std::path::Path;

use nebulon::imagery::{self, Stretch};
use nebulon::volume::reconstruct::{Options, reconstruct};

fn dims(bytes: &[u8], name: &str) -> [u32; 3] {
    let img = imagery::decode(bytes, Path::new(name)).expect(name);
    let opts = Options {
        size: 48,
        ..Options::default()
    };
    reconstruct(&img.prepared(Stretch::Linear), &opts, &|_| {})
        .expect(name)
        .dims
}

fn jpeg95(png: &[u8]) -> Vec<u8> {
    let img = image::load_from_memory(png).expect("png").to_rgb8();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95)
        .encode_image(&img)
        .expect("jpeg");
    out
}

#[test]
fn issue_29_png_and_jpeg_give_the_same_depth() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("catalogs");
    let mut report = Vec::new();
    for name in ["calabash", "red-rectangle", "ngc6826", "ngc7009"] {
        let png = std::fs::read(dir.join(format!("{name}.png"))).expect("photo");
        let a = dims(&png, &format!("{name}.png"));
        let b = dims(&jpeg95(&png), &format!("{name}.jpg"));
        eprintln!("{name}: PNG {a:?}, JPEG q95 {b:?}");
        report.push((name, a, b));
    }
    for (name, a, b) in &report {
        assert_eq!(a[..2], b[..2], "{name}");
        assert!(
            a[2].abs_diff(b[2]) <= 2,
            "{name}: PNG {a:?}, JPEG {b:?}; all: {report:?}"
        );
    }
}
