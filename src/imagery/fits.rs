//! A small FITS reader (Pence et al. 2010, "Definition of the Flexible Image Transport
//! System", FITS 4.0): the image of the primary HDU, or of the first `IMAGE` extension when
//! the primary has none; `BITPIX` 8, 16, 32, 64, −32, −64 (big-endian), `BSCALE`/`BZERO`
//! and `BLANK`; one plane (grey) or three (`NAXIS3 = 3`, read as R, G, B). The header's
//! cards are kept for the world coordinates ([`super::wcs`]).
//!
//! FITS's first row is the bottom of the picture (pixel (1, 1) at the lower left, as the
//! WCS counts); the plane's row 0 is the top, so rows are turned over here, once.

use std::path::Path;

use super::{Format, Image, ImageError, Kind, Plane, Wcs};

const BLOCK: usize = 2880;
const CARD: usize = 80;

/// A header value as written in its card.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Str(String),
    Bool(bool),
    Int(i64),
    Float(f64),
    /// A card with no value (`COMMENT`, `HISTORY`, blank) or one that does not parse.
    None,
}

impl std::fmt::Display for Value {
    /// As the card writes it (strings quoted, logicals `T`/`F`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Str(s) => write!(f, "'{s}'"),
            Value::Bool(b) => f.write_str(if *b { "T" } else { "F" }),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => write!(f, "{x:e}"),
            Value::None => f.write_str("(no value)"),
        }
    }
}

/// One HDU's header: its cards in order.
#[derive(Clone, Debug, Default)]
pub struct Header {
    pub cards: Vec<(String, Value)>,
}

impl Header {
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.cards.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    pub fn f64(&self, key: &str) -> Option<f64> {
        match self.get(key)? {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            _ => None,
        }
    }

    pub fn int(&self, key: &str) -> Option<i64> {
        match self.get(key)? {
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    pub fn str(&self, key: &str) -> Option<&str> {
        match self.get(key)? {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }
}

/// Parses one card's value field (columns 11–80 of a `KEY     = value / comment` card).
fn parse_value(field: &str) -> Value {
    let t = field.trim_start();
    if let Some(rest) = t.strip_prefix('\'') {
        // A string: '' inside is a quote; trailing spaces are not significant.
        let mut s = String::new();
        let mut chars = rest.chars().peekable();
        while let Some(c) = chars.next() {
            if c == '\'' {
                if chars.peek() == Some(&'\'') {
                    chars.next();
                    s.push('\'');
                } else {
                    return Value::Str(s.trim_end().to_owned());
                }
            } else {
                s.push(c);
            }
        }
        return Value::None;
    }
    let v = t.split('/').next().unwrap_or("").trim();
    match v {
        "T" => Value::Bool(true),
        "F" => Value::Bool(false),
        "" => Value::None,
        _ => {
            if let Ok(i) = v.parse::<i64>() {
                Value::Int(i)
            } else if let Ok(f) = v.replace(['D', 'd'], "E").parse::<f64>() {
                Value::Float(f)
            } else {
                Value::None
            }
        }
    }
}

/// Reads the header starting at byte `at`: its cards and the byte its data start at.
fn read_header(bytes: &[u8], at: usize, path: &Path) -> Result<(Header, usize), ImageError> {
    let err = |reason: String| ImageError::Fits {
        reason,
        path: path.to_owned(),
    };
    let mut header = Header::default();
    let mut pos = at;
    loop {
        if bytes.len().saturating_sub(pos) < BLOCK {
            return Err(err(format!(
                "truncated header: the block at byte {pos} needs {BLOCK} bytes, the file has \
                 {} (no END card)",
                bytes.len()
            )));
        }
        for card in bytes[pos..pos + BLOCK].chunks(CARD) {
            // ASCII only (the standard's rule), which also makes the column slices safe.
            let text = match std::str::from_utf8(card) {
                Ok(t) if card.is_ascii() => t,
                _ => {
                    return Err(err(format!(
                        "a header card in the block at byte {pos} is not ASCII text"
                    )));
                }
            };
            let key = text[..8].trim_end().to_owned();
            if key == "END" {
                return Ok((header, pos + BLOCK));
            }
            let value = if &text[8..10] == "= " {
                parse_value(&text[10..])
            } else {
                Value::None
            };
            header.cards.push((key, value));
        }
        pos += BLOCK;
    }
}

/// An HDU's data: its BITPIX, its axes and its size in bytes (before padding).
struct Data {
    bitpix: i64,
    axes: Vec<usize>,
    size: usize,
}

/// The data of the HDU whose header is `h` and whose data start at byte `data_at` of a file
/// of `len` bytes, from BITPIX, NAXISn, PCOUNT and GCOUNT (FITS 4.0 §4.4.1.1:
/// `|BITPIX|/8 · GCOUNT · (PCOUNT + NAXIS1 · … · NAXISn)`). The size is computed without
/// overflow and must fit in the file; an error names the cards and their values.
fn data_of(h: &Header, data_at: usize, len: usize, path: &Path) -> Result<Data, ImageError> {
    let err = |reason: String| ImageError::Fits {
        reason,
        path: path.to_owned(),
    };
    let bitpix = h
        .int("BITPIX")
        .ok_or_else(|| err("no BITPIX card".into()))?;
    if ![8, 16, 32, 64, -32, -64].contains(&bitpix) {
        return Err(err(format!(
            "BITPIX {bitpix} is not one of 8, 16, 32, 64, -32, -64"
        )));
    }
    let naxis = h.int("NAXIS").ok_or_else(|| err("no NAXIS card".into()))?;
    if !(0..=999).contains(&naxis) {
        return Err(err(format!("NAXIS {naxis} is outside 0..=999")));
    }
    let mut axes = Vec::new();
    let mut cards = Vec::new();
    for i in 1..=naxis {
        let key = format!("NAXIS{i}");
        let n = h
            .int(&key)
            .ok_or_else(|| err(format!("NAXIS is {naxis} but there is no {key} card")))?;
        let n = usize::try_from(n).map_err(|_| err(format!("{key} {n} is negative")))?;
        cards.push(format!("{key} {n}"));
        axes.push(n);
    }
    let count = |key: &str, default: i64| -> Result<u128, ImageError> {
        let v = h.int(key).unwrap_or(default);
        u128::try_from(v).map_err(|_| err(format!("{key} {v} is negative")))
    };
    let (pcount, gcount) = (count("PCOUNT", 0)?, count("GCOUNT", 1)?);
    let width = u128::from(bitpix.unsigned_abs() / 8);
    // In u128 with checked steps: 999 axes of 2⁶³ each overflow even that.
    let elements = if axes.is_empty() {
        Some(0)
    } else {
        axes.iter()
            .try_fold(1u128, |a, &n| a.checked_mul(n as u128))
    };
    let size = elements
        .and_then(|e| e.checked_add(pcount))
        .and_then(|e| e.checked_mul(gcount))
        .and_then(|e| e.checked_mul(width));
    let formula = || {
        format!(
            "{width} bytes (BITPIX {bitpix}) × GCOUNT {gcount} × (PCOUNT {pcount} + {})",
            if cards.is_empty() {
                "0".to_owned()
            } else {
                cards.join(" × ")
            }
        )
    };
    let available = len.saturating_sub(data_at);
    match size {
        None => Err(err(format!("the data size {} overflows", formula()))),
        Some(size) if size > available as u128 => Err(err(format!(
            "truncated data: {} = {size} bytes from byte {data_at}, the file has {available}",
            formula()
        ))),
        Some(size) => Ok(Data {
            bitpix,
            axes,
            size: size as usize,
        }),
    }
}

/// Decodes a FITS file's image.
pub fn decode(bytes: &[u8], path: &Path) -> Result<Image, ImageError> {
    let err = |reason: String| ImageError::Fits {
        reason,
        path: path.to_owned(),
    };
    let (primary, mut data_at) = read_header(bytes, 0, path)?;
    if primary.get("SIMPLE") != Some(&Value::Bool(true)) {
        return Err(err("SIMPLE is not T: not a standard FITS file".into()));
    }
    let mut data = data_of(&primary, data_at, bytes.len(), path)?;
    let primary_naxis = data.axes.len() as i64;
    let mut header = primary;
    // The primary has no image: the first IMAGE extension (tables are skipped).
    if data.axes.len() < 2 {
        loop {
            // The data fit in the file (`data_of`), so this cannot overflow.
            let next = data_at + data.size.div_ceil(BLOCK) * BLOCK;
            if next >= bytes.len() {
                return Err(ImageError::FitsNoImage {
                    naxis: primary_naxis,
                    path: path.to_owned(),
                });
            }
            let (h, at) = read_header(bytes, next, path)?;
            data = data_of(&h, at, bytes.len(), path)?;
            let is_image = h.str("XTENSION").is_some_and(|x| x.trim() == "IMAGE");
            (header, data_at) = (h, at);
            if is_image && data.axes.len() >= 2 {
                break;
            }
        }
    }
    let Data { bitpix, axes, size } = data;
    let (width, height) = (axes[0], axes[1]);
    let planes = axes.get(2).copied().unwrap_or(1);
    if planes != 1 && planes != 3 {
        return Err(err(format!(
            "NAXIS3 {planes}: one plane (grey) or three (RGB) expected"
        )));
    }
    if let Some((i, n)) = axes.iter().enumerate().skip(3).find(|(_, n)| **n != 1) {
        return Err(err(format!(
            "NAXIS{} {n}: an image has at most three axes",
            i + 1
        )));
    }
    if width == 0 || height == 0 {
        return Err(ImageError::ZeroSize {
            width,
            height,
            path: path.to_owned(),
        });
    }
    // The values the image needs, against those the data hold (GCOUNT 0 holds none):
    // in u128, since the axes' product fits the file only through the data size.
    let held = (size / (bitpix.unsigned_abs() as usize / 8)) as u128;
    let needed = (width as u128 * height as u128).saturating_mul(planes as u128);
    if needed > held {
        return Err(err(format!(
            "the data hold {held} values, the {width}x{height}x{planes} image needs {needed} \
             (GCOUNT {})",
            header.int("GCOUNT").unwrap_or(1)
        )));
    }
    // Now width·height·planes ≤ the data's values, which fit in memory.
    let data = &bytes[data_at..data_at + size];
    let values = physical(data, bitpix, &header, width * height * planes);
    let bscaled =
        header.f64("BSCALE").unwrap_or(1.0) != 1.0 || header.f64("BZERO").unwrap_or(0.0) != 0.0;
    let display = bitpix == 8 && !bscaled;
    // Row 0 of the plane is the top: FITS's last row.
    let n = width * height;
    let rgb: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let (row, col) = (i / width, i % width);
            let src = (height - 1 - row) * width + col;
            if planes == 3 {
                [values[src], values[n + src], values[2 * n + src]]
            } else {
                [values[src]; 3]
            }
        })
        .collect();
    let plane = if display {
        Plane {
            width,
            height,
            data: rgb
                .iter()
                .map(|p| {
                    p.map(|v| {
                        if v.is_finite() {
                            (v / 255.0) as f32
                        } else {
                            0.0
                        }
                    })
                })
                .collect(),
        }
    } else {
        super::normalised(width, height, &rgb)
    };
    let wcs = Wcs::from_header(&header, width, height, path)?;
    Ok(Image {
        plane,
        format: Format::Fits,
        bits: bitpix as i32,
        kind: if display { Kind::Display } else { Kind::Linear },
        wcs,
    })
}

/// The stored values as physical ones (`BZERO + BSCALE·v`); `BLANK` and NaN are NaN.
fn physical(data: &[u8], bitpix: i64, h: &Header, count: usize) -> Vec<f64> {
    let scale = h.f64("BSCALE").unwrap_or(1.0);
    let zero = h.f64("BZERO").unwrap_or(0.0);
    let blank = h.int("BLANK");
    let width = bitpix.unsigned_abs() as usize / 8;
    data.chunks_exact(width)
        .take(count)
        .map(|b| {
            let (raw, int) = match bitpix {
                8 => (f64::from(b[0]), Some(i64::from(b[0]))),
                16 => {
                    let v = i16::from_be_bytes([b[0], b[1]]);
                    (f64::from(v), Some(i64::from(v)))
                }
                32 => {
                    let v = i32::from_be_bytes([b[0], b[1], b[2], b[3]]);
                    (f64::from(v), Some(i64::from(v)))
                }
                64 => {
                    let v = i64::from_be_bytes(b.try_into().expect("8 bytes"));
                    (v as f64, Some(v))
                }
                -32 => (
                    f64::from(f32::from_be_bytes([b[0], b[1], b[2], b[3]])),
                    None,
                ),
                _ => (f64::from_be_bytes(b.try_into().expect("8 bytes")), None),
            };
            if int.is_some() && int == blank {
                f64::NAN
            } else {
                zero + scale * raw
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn card_values_parse_as_the_standard_writes_them() {
        assert_eq!(
            parse_value("'RA---TAN'           / projection"),
            Value::Str("RA---TAN".into())
        );
        assert_eq!(parse_value("'it''s'"), Value::Str("it's".into()));
        assert_eq!(parse_value("                   T"), Value::Bool(true));
        assert_eq!(parse_value("  -32 / float"), Value::Int(-32));
        assert_eq!(parse_value(" 1.5D-3"), Value::Float(1.5e-3));
        assert_eq!(parse_value(" -2.75E+01 / x"), Value::Float(-27.5));
        assert_eq!(parse_value("'unterminated"), Value::None);
    }

    #[test]
    fn non_ascii_headers_and_empty_groups_are_errors_not_panics() {
        let card = |t: &str| format!("{t:<80}");
        let mut h = card("SIMPLE  =                    T");
        h.push_str(&card("BITPIX  =                    8"));
        h.push_str(&card("NAXIS   =                    2"));
        h.push_str(&card("NAXIS1  =                    2"));
        h.push_str(&card("NAXIS2  =                    2"));
        let mut good = h.clone();
        good.push_str(&card("END"));
        let pad = |mut s: Vec<u8>| {
            s.resize(s.len().div_ceil(BLOCK) * BLOCK, b' ');
            s
        };
        // A multibyte character across the keyword's columns.
        let mut bad = "ÄÖ".to_owned();
        bad.push_str(&card("AU= 1")[4..]);
        let mut text = bad;
        text.push_str(&good);
        let e = decode(&pad(text.into_bytes()), Path::new("u.fits")).expect_err("not ASCII");
        assert!(e.to_string().contains("not ASCII"), "{e}");
        // GCOUNT 0: no data for the image.
        let mut zero = h;
        zero.push_str(&card("GCOUNT  =                    0"));
        zero.push_str(&card("END"));
        let mut bytes = pad(zero.into_bytes());
        bytes.extend([0u8; BLOCK]);
        let e = decode(&bytes, Path::new("g.fits")).expect_err("no data");
        assert!(e.to_string().contains("GCOUNT 0"), "{e}");
    }
}
