//! Issue 24: every image format read through `nebulon::imagery`, on closed-form pictures
//! written in each format. PNG, JPEG and TIFF are written with the `image` crate's
//! encoders; FITS files are written by hand here, card by card and byte by byte from the
//! standard (not with the reader's own code), so the reader is not checked by its mirror.

use std::path::PathBuf;

mod common;

use common::fits::{header, padded, primary};
use nebulon::imagery::{self, Format, Kind};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-issue24-img-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

/// The closed-form picture: channel `c` of pixel `(x, y)` (row 0 at the top), in bytes.
fn byte(x: u32, y: u32, c: u32) -> u8 {
    ((x * 7 + y * 13 + c * 50) % 256) as u8
}

const W: u32 = 24;
const H: u32 = 16;

fn rgb8() -> image::RgbImage {
    image::RgbImage::from_fn(W, H, |x, y| image::Rgb([0, 1, 2].map(|c| byte(x, y, c))))
}

#[test]
fn issue_24_png_and_8_bit_tiff_read_as_bytes_over_255() {
    for (name, fmt) in [
        ("p.png", image::ImageFormat::Png),
        ("p.tif", image::ImageFormat::Tiff),
    ] {
        let path = tmp(name);
        rgb8().save_with_format(&path, fmt).expect("write");
        let img = imagery::load(&path).expect("reads");
        assert_eq!(img.bits, 8);
        assert_eq!(img.kind, Kind::Display);
        assert_eq!(
            (img.plane.width, img.plane.height),
            (W as usize, H as usize)
        );
        for y in 0..H {
            for x in 0..W {
                let v = img.plane.get(x as usize, y as usize);
                for c in 0..3 {
                    assert_eq!(
                        v[c as usize],
                        byte(x, y, c) as f32 / 255.0,
                        "{name} {x} {y}"
                    );
                }
            }
        }
    }
}

#[test]
fn issue_24_sixteen_bit_tiff_is_linear_over_65535() {
    let path = tmp("p16.tif");
    let img = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(W, H, |x, y| {
        image::Rgb([0, 1, 2].map(|c| byte(x, y, c) as u16 * 251 + c as u16))
    });
    image::DynamicImage::ImageRgb16(img)
        .save_with_format(&path, image::ImageFormat::Tiff)
        .expect("write");
    let got = imagery::load(&path).expect("reads");
    assert_eq!(
        (got.format, got.bits, got.kind),
        (Format::Tiff, 16, Kind::Linear)
    );
    let v = got.plane.get(5, 3);
    for c in 0..3u32 {
        let want = (byte(5, 3, c) as u16 * 251 + c as u16) as f32 / 65535.0;
        assert!((v[c as usize] - want).abs() < 1e-7, "{v:?}");
    }
}

#[test]
fn issue_24_jpeg_at_quality_95_reads_close_to_its_source() {
    // A smooth picture (JPEG's case); quality 95 keeps it within a few levels.
    let smooth = image::RgbImage::from_fn(64, 48, |x, y| {
        let r = ((x as f32 - 32.0).powi(2) + (y as f32 - 24.0).powi(2)).sqrt();
        let v = (200.0 * (-r * r / 300.0).exp()) as u8;
        image::Rgb([v, v / 2, 255 - v])
    });
    let path = tmp("p.jpg");
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95)
        .encode_image(&smooth)
        .expect("encode");
    std::fs::write(&path, &bytes).expect("write");
    let got = imagery::load(&path).expect("reads");
    assert_eq!(
        (got.format, got.bits, got.kind),
        (Format::Jpeg, 8, Kind::Display)
    );
    let mut sum = 0.0;
    for (p, q) in got.plane.data.iter().zip(smooth.pixels()) {
        for c in 0..3 {
            sum += (p[c] * 255.0 - q[c] as f32).abs() as f64;
        }
    }
    let mean = sum / (3.0 * 64.0 * 48.0);
    assert!(mean < 2.0, "mean {mean}/255");
}

/// The FITS pixel value of the closed form at FITS (col, row) = (i, j), 0-based, row 0 the
/// bottom: the picture's row `H − 1 − j`.
fn fits_value(i: usize, j: usize, c: u32) -> f64 {
    byte(i as u32, H - 1 - j as u32, c) as f64
}

fn write_fits(name: &str, parts: &[Vec<u8>]) -> PathBuf {
    let path = tmp(name);
    std::fs::write(&path, parts.concat()).expect("write");
    path
}

#[test]
fn issue_24_fits_bitpix_scaling_and_rows_from_the_bottom() {
    let (w, h) = (W as usize, H as usize);
    // BITPIX 16, BZERO 32768 (unsigned 16-bit), BSCALE 2: physical = 32768 + 2·stored.
    let mut data = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let physical = 32768.0 + 100.0 * fits_value(i, j, 0);
            let stored = ((physical - 32768.0) / 2.0) as i16;
            data.extend(stored.to_be_bytes());
        }
    }
    let extra = [("BSCALE", "2.0".to_owned()), ("BZERO", "32768".to_owned())];
    let path = write_fits(
        "u16.fits",
        &[header(&primary(16, &[w, h], &extra)), padded(data)],
    );
    let img = imagery::load(&path).expect("reads");
    assert_eq!(
        (img.format, img.bits, img.kind),
        (Format::Fits, 16, Kind::Linear)
    );
    // Linear data from the smallest to the largest value: the closed form's bytes span
    // min..max, so a value maps to (b − bmin)/(bmax − bmin), grey in all three channels.
    let bytes: Vec<u8> = (0..h)
        .flat_map(|y| (0..w).map(move |x| byte(x as u32, y as u32, 0)))
        .collect();
    let (lo, hi) = (
        *bytes.iter().min().expect("some") as f32,
        *bytes.iter().max().expect("some") as f32,
    );
    for y in 0..h {
        for x in 0..w {
            let want = (byte(x as u32, y as u32, 0) as f32 - lo) / (hi - lo);
            let v = img.plane.get(x, y);
            assert!(
                (v[0] - want).abs() < 1e-6 && v[0] == v[2],
                "{x} {y}: {v:?} vs {want}"
            );
        }
    }

    // BITPIX 8, unscaled: a display image, v/255, with three planes as R, G, B.
    let mut data = Vec::new();
    for c in 0..3 {
        for j in 0..h {
            for i in 0..w {
                data.push(fits_value(i, j, c) as u8);
            }
        }
    }
    let path = write_fits(
        "rgb8.fits",
        &[header(&primary(8, &[w, h, 3], &[])), padded(data)],
    );
    let img = imagery::load(&path).expect("reads");
    assert_eq!((img.bits, img.kind), (8, Kind::Display));
    for y in 0..h {
        for x in 0..w {
            let v = img.plane.get(x, y);
            for c in 0..3u32 {
                assert_eq!(v[c as usize], byte(x as u32, y as u32, c) as f32 / 255.0);
            }
        }
    }
}

#[test]
fn issue_24_fits_floats_ints_blank_and_the_first_image_extension() {
    let (w, h) = (W as usize, H as usize);
    // The same picture as −32, −64 and 32-bit integers; NaN / BLANK at FITS pixel (0, 0)
    // (the picture's bottom-left) reads 0 and is not the minimum.
    let cases: [(i32, &str); 3] = [(-32, "f32"), (-64, "f64"), (32, "i32")];
    for (bitpix, name) in cases {
        let mut data = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let v = 1000.0 + fits_value(i, j, 1) * 3.5;
                let hole = i == 0 && j == 0;
                match bitpix {
                    -32 => data.extend((if hole { f32::NAN } else { v as f32 }).to_be_bytes()),
                    -64 => data.extend((if hole { f64::NAN } else { v }).to_be_bytes()),
                    _ => {
                        data.extend((if hole { -999_i32 } else { (v * 2.0) as i32 }).to_be_bytes());
                    }
                }
            }
        }
        let extra = if bitpix == 32 {
            vec![("BLANK", "-999".to_owned())]
        } else {
            vec![]
        };
        let path = write_fits(
            &format!("{name}.fits"),
            &[header(&primary(bitpix, &[w, h], &extra)), padded(data)],
        );
        let img = imagery::load(&path).expect(name);
        assert_eq!((img.bits, img.kind), (bitpix, Kind::Linear), "{name}");
        let vals: Vec<f32> = (0..h)
            .flat_map(|y| (0..w).map(move |x| byte(x as u32, y as u32, 1) as f32))
            .enumerate()
            .filter(|(k, _)| *k != (h - 1) * w)
            .map(|(_, v)| v)
            .collect();
        let lo = vals.iter().copied().fold(f32::MAX, f32::min);
        let hi = vals.iter().copied().fold(f32::MIN, f32::max);
        assert_eq!(img.plane.get(0, h - 1), [0.0; 3], "{name}: the hole");
        let want = (byte(7, 2, 1) as f32 - lo) / (hi - lo);
        assert!((img.plane.get(7, 2)[0] - want).abs() < 1e-5, "{name}");
    }

    // An empty primary (NAXIS 0), a binary table, then the image.
    let table = [
        ("XTENSION", "'BINTABLE'".to_owned()),
        ("BITPIX", "8".to_owned()),
        ("NAXIS", "2".to_owned()),
        ("NAXIS1", "4".to_owned()),
        ("NAXIS2", "700".to_owned()),
        ("PCOUNT", "0".to_owned()),
        ("GCOUNT", "1".to_owned()),
        ("TFIELDS", "1".to_owned()),
    ];
    let ext = [
        ("XTENSION", "'IMAGE   '".to_owned()),
        ("BITPIX", "-32".to_owned()),
        ("NAXIS", "2".to_owned()),
        ("NAXIS1", w.to_string()),
        ("NAXIS2", h.to_string()),
        ("PCOUNT", "0".to_owned()),
        ("GCOUNT", "1".to_owned()),
    ];
    let mut data = Vec::new();
    for j in 0..h {
        for i in 0..w {
            data.extend((fits_value(i, j, 2) as f32).to_be_bytes());
        }
    }
    let path = write_fits(
        "ext.fits",
        &[
            header(&[
                ("SIMPLE", "T".to_owned()),
                ("BITPIX", "8".to_owned()),
                ("NAXIS", "0".to_owned()),
                ("EXTEND", "T".to_owned()),
            ]),
            header(&table),
            padded(vec![7; 2800]),
            header(&ext),
            padded(data),
        ],
    );
    let img = imagery::load(&path).expect("the extension's image");
    assert_eq!((img.plane.width, img.plane.height, img.bits), (w, h, -32));
    // The top-left pixel is FITS row h−1.
    let col: Vec<u8> = (0..h)
        .flat_map(|y| (0..w).map(move |x| byte(x as u32, y as u32, 2)))
        .collect();
    let (lo, hi) = (
        *col.iter().min().expect("some") as f32,
        *col.iter().max().expect("some") as f32,
    );
    let want = (byte(0, 0, 2) as f32 - lo) / (hi - lo);
    assert!((img.plane.get(0, 0)[0] - want).abs() < 1e-6);
}

#[test]
fn issue_24_a_fits_wcs_is_read_from_cd_or_cdelt_and_crota2() {
    let (w, h) = (8usize, 6usize);
    let data = padded(vec![0u8; w * h * 4]);
    let wcs = |extra: &[(&'static str, String)]| {
        let mut cards = vec![
            ("CTYPE1", "'RA---TAN'".to_owned()),
            ("CTYPE2", "'DEC--TAN'".to_owned()),
            ("CRVAL1", "283.396".to_owned()),
            ("CRVAL2", "33.0292".to_owned()),
            ("CRPIX1", "4.5".to_owned()),
            ("CRPIX2", "3.5".to_owned()),
        ];
        cards.extend(extra.iter().cloned());
        cards
    };
    let cdelt = wcs(&[
        ("CDELT1", "-2.0E-4".to_owned()),
        ("CDELT2", "2.0E-4".to_owned()),
        ("CROTA2", "30.0".to_owned()),
    ]);
    let path = write_fits(
        "wcs-crota.fits",
        &[header(&primary(-32, &[w, h], &cdelt)), data.clone()],
    );
    let img = imagery::load(&path).expect("reads");
    let got = img.wcs.expect("a WCS");
    // CD = [[c1 cos ρ, −c2 sin ρ], [c1 sin ρ, c2 cos ρ]] by hand, ρ = 30°.
    let (s, c) = (0.5f64, 3f64.sqrt() / 2.0);
    let want = [[-2e-4 * c, -2e-4 * s], [-2e-4 * s, 2e-4 * c]];
    for (got_row, want_row) in got.cd_deg.iter().zip(&want) {
        for (g, w) in got_row.iter().zip(want_row) {
            assert!((g - w).abs() < 1e-15, "{:?}", got.cd_deg);
        }
    }
    assert_eq!(got.crpix, [4.5, 3.5]);
    let sky = img.sky().expect("placed");
    // Image up is (CD1_2, CD2_2) in (east, north): turned 30° towards west.
    assert!(
        (sky.rotation_deg() + 30.0).abs() < 1e-6,
        "{}",
        sky.rotation_deg()
    );
    assert!((sky.field_arcsec() - 8.0 * 0.72).abs() < 1e-9);

    // A non-TAN projection is refused, naming both CTYPEs and the file.
    let sin = vec![
        ("CTYPE1", "'RA---SIN'".to_owned()),
        ("CTYPE2", "'DEC--SIN'".to_owned()),
        ("CRVAL1", "1.0".to_owned()),
        ("CRVAL2", "2.0".to_owned()),
        ("CRPIX1", "1.0".to_owned()),
        ("CRPIX2", "1.0".to_owned()),
        ("CDELT1", "-1E-4".to_owned()),
        ("CDELT2", "1E-4".to_owned()),
    ];
    let path = write_fits("sin.fits", &[header(&primary(-32, &[w, h], &sin)), data]);
    let e = imagery::load(&path).expect_err("SIN");
    let msg = e.to_string();
    assert!(
        msg.contains("RA---SIN") && msg.contains("only TAN"),
        "{msg}"
    );
    assert!(msg.ends_with(&path.display().to_string()), "{msg}");
}

#[test]
fn issue_24_broken_images_are_located_errors() {
    let (w, h) = (8usize, 6usize);
    let full = [
        header(&primary(16, &[w, h], &[])),
        padded(vec![0u8; w * h * 2]),
    ]
    .concat();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("trunc.fits", full[..2880 + 40].to_vec(), "truncated data"),
        ("trunc-head.fits", full[..1000].to_vec(), "truncated header"),
        (
            "naxis0.fits",
            header(&primary(16, &[], &[])),
            "no image in the file",
        ),
        (
            "text.jpg",
            b"hello, I am text, not a JPEG".to_vec(),
            "not an image",
        ),
        (
            "naxis3.fits",
            [
                header(&primary(8, &[w, h, 2], &[])),
                padded(vec![0; w * h * 2]),
            ]
            .concat(),
            "NAXIS3 2",
        ),
        (
            "bitpix.fits",
            header(&primary(12, &[w, h], &[])),
            "BITPIX 12",
        ),
        ("zero.tif", tiff_zero_width(), "0"),
    ];
    for (name, bytes, want) in cases {
        let path = tmp(name);
        std::fs::write(&path, &bytes).expect("write");
        let e = imagery::load(&path).expect_err(name);
        let msg = e.to_string();
        assert!(msg.contains(want), "{name}: {msg}");
        assert!(msg.ends_with(&path.display().to_string()), "{name}: {msg}");
    }
}

/// A hand-made little-endian baseline TIFF whose ImageWidth is 0.
pub fn tiff_zero_width() -> Vec<u8> {
    let entries: [(u16, u16, u32, u32); 9] = [
        (256, 3, 1, 0),  // ImageWidth 0
        (257, 3, 1, 10), // ImageLength
        (258, 3, 1, 8),  // BitsPerSample
        (259, 3, 1, 1),  // no compression
        (262, 3, 1, 1),  // black is zero
        (273, 4, 1, 8),  // StripOffsets
        (277, 3, 1, 1),  // SamplesPerPixel
        (278, 3, 1, 10), // RowsPerStrip
        (279, 4, 1, 0),  // StripByteCounts
    ];
    let mut b = b"II*\0".to_vec();
    b.extend(8u32.to_le_bytes());
    b.extend((entries.len() as u16).to_le_bytes());
    for (tag, ty, count, value) in entries {
        b.extend(tag.to_le_bytes());
        b.extend(ty.to_le_bytes());
        b.extend(count.to_le_bytes());
        if ty == 3 {
            b.extend((value as u16).to_le_bytes());
            b.extend([0, 0]);
        } else {
            b.extend(value.to_le_bytes());
        }
    }
    b.extend(0u32.to_le_bytes());
    b
}
