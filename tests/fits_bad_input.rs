//! Issue 29: every failure reading a FITS file is a message. Sizes and offsets from a
//! header are computed without overflow (`NAXIS1 = 2⁶³−1` exits 1, it does not panic), a
//! WCS must map the image to a real place on the sky (`CRPIX1 = 1E308` is refused before an
//! add-on with `RA NaN` is written), and a seeded mutation of headers and data (cards'
//! values replaced by extreme numbers, truncations, flipped bytes) gives `Ok` or a clean
//! `Err`, never a panic, never a NaN. The files are written here by hand
//! (`common/fits.rs`), independently of the reader.

#[path = "common/fits.rs"]
mod fits;

use std::path::{Path, PathBuf};
use std::process::Command;

use fits::{header, padded, primary};
use nebulon::imagery::{self, Stretch};

const BIN: &str = env!("CARGO_BIN_EXE_nebulon");

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-issue29-fits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn owned(cards: &[(&'static str, &str)]) -> Vec<(&'static str, String)> {
    cards.iter().map(|(k, v)| (*k, (*v).to_owned())).collect()
}

/// A TAN WCS near the Ring Nebula, 0.36″ a pixel, north up, east left.
fn wcs_cards(w: usize, h: usize) -> Vec<(&'static str, String)> {
    let mut c = owned(&[
        ("CTYPE1", "'RA---TAN'"),
        ("CTYPE2", "'DEC--TAN'"),
        ("CRVAL1", "283.396"),
        ("CRVAL2", "33.029"),
        ("CD1_1", "-1.0E-4"),
        ("CD1_2", "0.0"),
        ("CD2_1", "0.0"),
        ("CD2_2", "1.0E-4"),
    ]);
    c.push(("CRPIX1", format!("{}", (w as f64 + 1.0) / 2.0)));
    c.push(("CRPIX2", format!("{}", (h as f64 + 1.0) / 2.0)));
    c
}

/// A nebula-like blob: a Gaussian ring on a faint sky, `[0, 1]`.
fn blob(i: usize, j: usize, w: usize, h: usize) -> f64 {
    let (x, y) = (i as f64 - w as f64 / 2.0, j as f64 - h as f64 / 2.0);
    let r = (x * x + y * y).sqrt() / (w.min(h) as f64 / 2.0);
    0.02 + (-((r - 0.5) * (r - 0.5)) / 0.02).exp()
}

/// 16-bit grey with BSCALE, BZERO and BLANK, and a CD-matrix WCS.
fn grey16(w: usize, h: usize) -> Vec<u8> {
    let mut extra = owned(&[("BSCALE", "2.0"), ("BZERO", "100.0"), ("BLANK", "-32768")]);
    extra.extend(wcs_cards(w, h));
    let mut data = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let v = if (i, j) == (1, 1) {
                -32768
            } else {
                (blob(i, j, w, h) * 30000.0) as i16
            };
            data.extend(v.to_be_bytes());
        }
    }
    [header(&primary(16, &[w, h], &extra)), padded(data)].concat()
}

/// Three float planes (RGB) placed by CDELT and CROTA2.
fn rgb_float(w: usize, h: usize) -> Vec<u8> {
    let mut extra = wcs_cards(w, h);
    extra.retain(|(k, _)| !k.starts_with("CD"));
    extra.extend(owned(&[
        ("CDELT1", "-1.0E-4"),
        ("CDELT2", "1.0E-4"),
        ("CROTA2", "30.0"),
    ]));
    let planes: Vec<Vec<f32>> = (0..3)
        .map(|c| {
            (0..w * h)
                .map(|k| (blob(k % w, k / w, w, h) * (1.0 + c as f64)) as f32)
                .collect()
        })
        .collect();
    fits::float_image(w, h, &planes, &extra)
}

/// No image in the primary; a binary table, then an 8-bit IMAGE extension with a PC
/// matrix WCS.
fn extension8(w: usize, h: usize) -> Vec<u8> {
    let table = owned(&[
        ("XTENSION", "'BINTABLE'"),
        ("BITPIX", "8"),
        ("NAXIS", "2"),
        ("NAXIS1", "12"),
        ("NAXIS2", "5"),
        ("PCOUNT", "7"),
        ("GCOUNT", "1"),
        ("TFIELDS", "1"),
    ]);
    let mut image = owned(&[("XTENSION", "'IMAGE'"), ("BITPIX", "8"), ("NAXIS", "2")]);
    image.push(("NAXIS1", w.to_string()));
    image.push(("NAXIS2", h.to_string()));
    image.extend(owned(&[("PCOUNT", "0"), ("GCOUNT", "1")]));
    let mut wcs = wcs_cards(w, h);
    wcs.retain(|(k, _)| !k.starts_with("CD"));
    wcs.extend(owned(&[
        ("CDELT1", "-1.0E-4"),
        ("CDELT2", "1.0E-4"),
        ("PC1_1", "0.9"),
        ("PC1_2", "0.1"),
        ("PC2_1", "-0.1"),
        ("PC2_2", "0.9"),
    ]));
    image.extend(wcs);
    let pixels: Vec<u8> = (0..w * h)
        .map(|k| (blob(k % w, k / w, w, h) * 250.0) as u8)
        .collect();
    [
        header(&primary(8, &[], &owned(&[("EXTEND", "T")]))),
        header(&table),
        padded(vec![7; 12 * 5 + 7]),
        header(&image),
        padded(pixels),
    ]
    .concat()
}

/// 64-bit integers and doubles, no WCS.
fn wide(w: usize, h: usize, bitpix: i32) -> Vec<u8> {
    let mut data = Vec::new();
    for k in 0..w * h {
        let v = blob(k % w, k / w, w, h);
        if bitpix == 64 {
            data.extend(((v * 1e12) as i64).to_be_bytes());
        } else {
            data.extend((v * 1e-3).to_be_bytes());
        }
    }
    [header(&primary(bitpix, &[w, h], &[])), padded(data)].concat()
}

/// xorshift64*: deterministic and enough to spread damage around.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Values a card may be given: the edges of every integer type, the largest, smallest and
/// non-finite floats, zero and negatives, strings and logicals where numbers belong.
const EXTREMES: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "3",
    "4",
    "999",
    "1000",
    "-32",
    "-64",
    "64",
    "2147483647",
    "-2147483648",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "9223372036854775808",
    "18446744073709551615",
    "4503599627370497",
    "1E15",
    "1E308",
    "-1E308",
    "1.7976931348623157E308",
    "1E309",
    "-1E309",
    "1E-308",
    "4.9E-324",
    "1E-200",
    "1D300",
    "NaN",
    "inf",
    "-inf",
    "0.5",
    "-0.5",
    "90",
    "-90",
    "90.000001",
    "360",
    "T",
    "F",
    "'RA---TAN'",
    "'DEC--TAN'",
    "'RA---SIN'",
    "'IMAGE'",
    "''",
    "'",
    "",
];

/// The byte ranges of the value fields (columns 11–30) of `bytes`' header cards with `= `.
fn value_fields(bytes: &[u8]) -> Vec<usize> {
    bytes
        .chunks(80)
        .enumerate()
        .filter(|(_, c)| c.len() == 80 && &c[8..10] == b"= " && c[0] != b' ')
        .map(|(i, _)| i * 80 + 10)
        .collect()
}

fn set_value(bytes: &mut [u8], at: usize, value: &str) {
    let v = format!("{value:>20}");
    let v = &v.as_bytes()[..v.len().min(70)];
    bytes[at..at + 70].fill(b' ');
    bytes[at..at + v.len()].copy_from_slice(v);
}

/// Decodes `bytes`; a panic is a failure, and an image that decodes must be a real one:
/// its values in `[0, 1]`, its WCS (if any) placing every pixel on the sky.
fn check(bytes: &[u8], what: &str) -> Result<bool, String> {
    let path = Path::new("mutated.fits");
    let decoded = std::panic::catch_unwind(|| imagery::decode(bytes, path))
        .map_err(|_| format!("{what}: panicked"))?;
    let Ok(img) = decoded else {
        let e = decoded.expect_err("an error");
        let m = e.to_string();
        if !m.ends_with(": mutated.fits") {
            return Err(format!(
                "{what}: the message does not end with the path: {m}"
            ));
        }
        return Ok(false);
    };
    let p = &img.plane;
    if p.width == 0 || p.height == 0 || p.data.len() != p.width * p.height {
        return Err(format!(
            "{what}: a {}x{} plane of {}",
            p.width,
            p.height,
            p.data.len()
        ));
    }
    if let Some(v) = p.data.iter().flatten().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(format!("{what}: a value {v} outside [0, 1]"));
    }
    if let Some(sky) = img.sky() {
        let unit = |v: glam::DVec3| v.is_finite() && (v.length() - 1.0).abs() < 1e-9;
        if !(unit(sky.centre) && unit(sky.up) && sky.rad_per_px.is_finite()) {
            return Err(format!("{what}: the sky frame is not a place: {sky:?}"));
        }
        let (w, h) = (p.width as f64, p.height as f64);
        for (x, y) in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h), (w / 2.0, h / 2.0)] {
            let d = sky.direction(x, y);
            if !unit(d) {
                return Err(format!("{what}: ({x}, {y}) lies at {d} on the sky"));
            }
        }
        let (ra, dec) = sky.ra_dec();
        if !(ra.is_finite() && dec.is_finite() && sky.rotation_deg().is_finite()) {
            return Err(format!("{what}: RA {ra} h, Dec {dec}°"));
        }
    }
    let _ = img.prepared(Stretch::Asinh);
    Ok(true)
}

#[test]
fn issue_29_fits_mutations_are_ok_or_clean_errors() {
    let originals = [
        ("grey16", grey16(24, 16)),
        ("rgb-float", rgb_float(16, 20)),
        ("extension8", extension8(20, 20)),
        ("int64", wide(12, 10, 64)),
        ("double", wide(10, 12, -64)),
    ];
    let mut rng = Rng(0x5eed_0029_f175_0001);
    let mut failures = Vec::new();
    let (mut ok, mut err) = (0, 0);
    for (name, original) in &originals {
        assert_eq!(check(original, name), Ok(true), "{name} decodes as written");
        let fields = value_fields(original);
        for n in 0..600 {
            let mut bytes = original.clone();
            let what = match rng.below(5) {
                // One card's value, then perhaps a second one's.
                0 | 1 => {
                    let mut w = String::new();
                    for _ in 0..1 + rng.below(2) {
                        let at = fields[rng.below(fields.len())];
                        let key = String::from_utf8_lossy(&bytes[at - 10..at - 2]).into_owned();
                        let v = EXTREMES[rng.below(EXTREMES.len())];
                        set_value(&mut bytes, at, v);
                        w.push_str(&format!("{} = {v:?}; ", key.trim()));
                    }
                    w
                }
                // Truncated anywhere, a header block or the data.
                2 => {
                    let len = rng.below(bytes.len());
                    bytes.truncate(len);
                    format!("truncated to {len} bytes")
                }
                // Bytes flipped anywhere.
                3 => {
                    let k = 1 + rng.below(8);
                    for _ in 0..k {
                        let at = rng.below(bytes.len());
                        bytes[at] ^= 1 + rng.below(255) as u8;
                    }
                    format!("{k} bytes flipped")
                }
                // Bytes flipped in the headers' cards only (keys, `=`, values).
                _ => {
                    let at = fields[rng.below(fields.len())] - 10 + rng.below(30);
                    bytes[at] = b" =-.0123456789ED'TFXN/"[rng.below(22)];
                    format!("byte {at} of a card set to {:?}", bytes[at] as char)
                }
            };
            match check(&bytes, &format!("{name} #{n}: {what}")) {
                Ok(true) => ok += 1,
                Ok(false) => err += 1,
                Err(f) => failures.push(f),
            }
        }
    }
    eprintln!("{ok} mutations decoded, {err} refused with a message");
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // Both outcomes occur, so the mutations reach past the first check.
    assert!(ok > 200 && err > 200, "{ok} decoded, {err} refused");
}

/// Each card of a good file given each extreme value, one at a time: every combination.
#[test]
fn issue_29_every_card_at_every_extreme() {
    let mut failures = Vec::new();
    for (name, original) in [("grey16", grey16(9, 8)), ("extension8", extension8(8, 9))] {
        for at in value_fields(&original) {
            for v in EXTREMES {
                let mut bytes = original.clone();
                set_value(&mut bytes, at, v);
                let key = String::from_utf8_lossy(&original[at - 10..at - 2]).into_owned();
                if let Err(f) = check(&bytes, &format!("{name}: {} = {v:?}", key.trim())) {
                    failures.push(f);
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// A header's sizes: each named in the message with its value.
#[test]
fn issue_29_huge_axes_are_messages_that_name_the_cards() {
    for (bitpix, naxis2) in [(8, "1"), (16, "1"), (8, "2"), (-64, "9223372036854775807")] {
        let mut bytes = grey16(4, 4);
        let fields = value_fields(&bytes);
        // BITPIX, NAXIS, NAXIS1, NAXIS2 follow SIMPLE.
        set_value(&mut bytes, fields[1], &bitpix.to_string());
        set_value(&mut bytes, fields[3], "9223372036854775807");
        set_value(&mut bytes, fields[4], naxis2);
        let e = imagery::decode(&bytes, Path::new("x.fits")).expect_err("too big");
        let m = e.to_string();
        assert!(m.contains("NAXIS1 9223372036854775807"), "{m}");
        assert!(m.contains(&format!("NAXIS2 {naxis2}")), "{m}");
        assert!(m.ends_with(": x.fits"), "{m}");
    }
    // GCOUNT 0 holds no values for a 2⁶³−1 × 2⁶³−1 image: refused without overflow.
    let mut bytes = grey16(4, 4);
    let fields = value_fields(&bytes);
    set_value(&mut bytes, fields[3], "9223372036854775807");
    set_value(&mut bytes, fields[4], "9223372036854775807");
    // The BSCALE card's place, as a GCOUNT.
    let at = fields[5];
    bytes[at - 10..at - 2].copy_from_slice(b"GCOUNT  ");
    set_value(&mut bytes, at, "0");
    let m = imagery::decode(&bytes, Path::new("x.fits"))
        .expect_err("no data")
        .to_string();
    assert!(m.contains("GCOUNT 0"), "{m}");
}

#[test]
fn issue_29_a_wcs_must_map_the_image_to_the_sky() {
    for (key, value, named) in [
        ("CRPIX1", "1E308", "CRPIX1 = 1e308"),
        (
            "CRPIX2",
            "-1.7976931348623157E308",
            "CRPIX2 = -1.7976931348623157e308",
        ),
        ("CD1_1", "1E200", "CD1_1 = 1e200"),
        // A pixel 10⁻¹⁶⁰° wide: the matrix is not singular, but a step of one pixel does
        // not move on the sky in f64.
        ("CD2_2", "1E-160", "CD2_2 = 1e-160"),
    ] {
        let mut bytes = grey16(8, 8);
        let at = value_fields(&bytes)
            .into_iter()
            .find(|&at| bytes[at - 10..at - 2].starts_with(key.as_bytes()))
            .expect("the card");
        set_value(&mut bytes, at, value);
        let m = imagery::decode(&bytes, Path::new("x.fits"))
            .expect_err(key)
            .to_string();
        assert!(m.starts_with(&format!("FITS WCS: {named}: ")), "{key}: {m}");
        assert!(m.ends_with(": x.fits"), "{m}");
    }
}

fn run(args: &[&str], path: &Path, out: &Path) -> (i32, String) {
    let o = Command::new(BIN)
        .args(args)
        .arg(path)
        .arg("--out")
        .arg(out)
        .env("NEBULON_CACHE_DIR", tmp("cache"))
        .output()
        .expect("runs");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn issue_29_the_cli_exits_1_on_a_huge_axis_and_a_wcs_off_the_sky() {
    let mut huge = grey16(4, 4);
    let fields = value_fields(&huge);
    set_value(&mut huge, fields[3], "9223372036854775807");
    set_value(&mut huge, fields[4], "1");
    let huge_path = tmp("huge.fits");
    std::fs::write(&huge_path, &huge).expect("write");
    let mut off = grey16(32, 32);
    let at = value_fields(&off)
        .into_iter()
        .find(|&at| off[at - 10..at - 2].starts_with(b"CRPIX1"))
        .expect("CRPIX1");
    set_value(&mut off, at, "1E308");
    let off_path = tmp("off-sky.fits");
    std::fs::write(&off_path, &off).expect("write");
    let addon = ["addon", "photo", "--name", "Ring", "--distance", "2570"];
    for (args, path, want) in [
        (
            &["vol", "reconstruct"][..],
            &huge_path,
            "NAXIS1 9223372036854775807",
        ),
        (&addon[..], &huge_path, "NAXIS1 9223372036854775807"),
        (&addon[..], &off_path, "CRPIX1 = 1e308"),
    ] {
        let out = tmp("out-addon");
        let _ = std::fs::remove_dir_all(&out);
        let out = if args[0] == "vol" {
            tmp("out.vol")
        } else {
            out
        };
        let (code, stderr) = run(args, path, &out);
        assert_eq!(code, 1, "{args:?} {}: {stderr}", path.display());
        assert!(stderr.contains(want), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!out.exists(), "{} was written", out.display());
    }
    // Nothing half-made beside the add-on's folder either.
    let leftovers: Vec<String> = std::fs::read_dir(tmp(""))
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".out-addon"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
