//! Celestia's binary star database, `stars.dat` (`CELSTARS`, version 0x0100), read as
//! `StarDatabaseBuilder::loadBinary` reads it and written by the Hipparcos builder
//! ([`super::hipparcos`]) in the same layout, so one reader serves both.
//!
//! ```text
//! offset 0   8 bytes  "CELSTARS"
//! offset 8   u16 LE   version, 0x0100
//! offset 10  u32 LE   star count N
//! offset 14  N records of 20 bytes:
//!            u32 LE catalog number, f32 LE x, y, z (ly, universe frame),
//!            i16 LE absolute magnitude × 256, u16 LE packed spectral type
//! ```
//!
//! Damage is reported, never a panic: a short header, a wrong magic or version is an
//! error that loads nothing; a file shorter than its count says keeps the whole records
//! before the cut and names both sizes; bytes after the last record are an error and are
//! ignored; a record with a bad spectral type or a non-finite position is an error and is
//! skipped (Celestia skips it too).

use glam::DVec3;

use super::spectral::SpectralType;

pub const MAGIC: &[u8; 8] = b"CELSTARS";
pub const VERSION: u16 = 0x0100;
pub const HEADER_BYTES: usize = 14;
pub const RECORD_BYTES: usize = 20;

/// One record as stored.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct StarRecord {
    pub catalog_number: u32,
    pub pos_ly: [f32; 3],
    /// Absolute magnitude × 256, as stored.
    pub abs_mag_256: i16,
    pub spectral_type: u16,
}

impl StarRecord {
    pub fn abs_mag(&self) -> f32 {
        f32::from(self.abs_mag_256) / 256.0
    }

    pub fn pos_ly(&self) -> DVec3 {
        DVec3::new(
            f64::from(self.pos_ly[0]),
            f64::from(self.pos_ly[1]),
            f64::from(self.pos_ly[2]),
        )
    }
}

/// A problem with the file, at a byte offset.
#[derive(Clone, Debug, PartialEq)]
pub struct BinaryProblem {
    pub offset: usize,
    pub message: String,
}

/// What was read: the usable records and every problem.
#[derive(Clone, Debug, Default)]
pub struct BinaryCatalog {
    pub records: Vec<(StarRecord, SpectralType)>,
    pub problems: Vec<BinaryProblem>,
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// Whether `bytes` start like a CELSTARS file (used to recognise one by content).
pub fn looks_like(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

/// Reads a whole file's bytes.
pub fn read(bytes: &[u8]) -> BinaryCatalog {
    let mut out = BinaryCatalog::default();
    let mut problem = |offset: usize, message: String| {
        out.problems.push(BinaryProblem { offset, message });
    };
    if bytes.len() < HEADER_BYTES {
        problem(
            0,
            format!(
                "truncated header: a CELSTARS file starts with {HEADER_BYTES} bytes, found {}",
                bytes.len()
            ),
        );
        return out;
    }
    if &bytes[..8] != MAGIC {
        let shown: String = bytes[..8]
            .iter()
            .map(|&b| {
                if b.is_ascii_graphic() {
                    char::from(b)
                } else {
                    '.'
                }
            })
            .collect();
        problem(
            0,
            format!("not a Celestia star database: expected the magic `CELSTARS`, found `{shown}`"),
        );
        return out;
    }
    let version = u16::from_le_bytes([bytes[8], bytes[9]]);
    if version != VERSION {
        problem(
            8,
            format!("unsupported CELSTARS version 0x{version:04x}: only 0x0100 is read"),
        );
        return out;
    }
    let count = u32_at(bytes, 10) as usize;
    let expected = count
        .checked_mul(RECORD_BYTES)
        .and_then(|n| n.checked_add(HEADER_BYTES));
    let body = bytes.len() - HEADER_BYTES;
    let whole = body / RECORD_BYTES;
    let readable = whole.min(count);
    match expected {
        Some(e) if e == bytes.len() => {}
        Some(e) if e < bytes.len() => problem(
            e,
            format!(
                "{} bytes after the last of the {count} stars the header counts \
                 ({e} bytes expected, {} found): ignored",
                bytes.len() - e,
                bytes.len()
            ),
        ),
        _ => problem(
            HEADER_BYTES + readable * RECORD_BYTES,
            format!(
                "truncated: the header counts {count} stars ({} bytes expected), the file has {} \
                 bytes: {readable} whole stars read",
                expected.map_or_else(|| "more than 2^64".to_owned(), |e| e.to_string()),
                bytes.len()
            ),
        ),
    }
    out.records.reserve(readable);
    for i in 0..readable {
        let at = HEADER_BYTES + i * RECORD_BYTES;
        let r = &bytes[at..at + RECORD_BYTES];
        let record = StarRecord {
            catalog_number: u32_at(r, 0),
            pos_ly: [f32_at(r, 4), f32_at(r, 8), f32_at(r, 12)],
            abs_mag_256: i16::from_le_bytes([r[16], r[17]]),
            spectral_type: u16::from_le_bytes([r[18], r[19]]),
        };
        let Some(spectral) = SpectralType::unpack_v1(record.spectral_type) else {
            problem(
                at + 18,
                format!(
                    "star #{} (record {i}): bad spectral type 0x{:04x}; star skipped",
                    record.catalog_number, record.spectral_type
                ),
            );
            continue;
        };
        if !record.pos_ly.iter().all(|c| c.is_finite()) {
            problem(
                at + 4,
                format!(
                    "star #{} (record {i}): position {:?} is not finite; star skipped",
                    record.catalog_number, record.pos_ly
                ),
            );
            continue;
        }
        out.records.push((record, spectral));
    }
    out
}

/// The bytes of a CELSTARS 0x0100 file holding `records` in the order given.
pub fn write(records: &[StarRecord]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES + records.len() * RECORD_BYTES);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    let count = u32::try_from(records.len()).expect("fewer than 2^32 stars");
    out.extend_from_slice(&count.to_le_bytes());
    for r in records {
        out.extend_from_slice(&r.catalog_number.to_le_bytes());
        for c in r.pos_ly {
            out.extend_from_slice(&c.to_le_bytes());
        }
        out.extend_from_slice(&r.abs_mag_256.to_le_bytes());
        out.extend_from_slice(&r.spectral_type.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(n: u32) -> StarRecord {
        StarRecord {
            catalog_number: n,
            pos_ly: [n as f32, -1.5, 2.25],
            abs_mag_256: -300,
            spectral_type: 0x0216,
        }
    }

    #[test]
    fn layout_is_celestias() {
        let bytes = write(&[rec(7)]);
        assert_eq!(bytes.len(), 34);
        assert_eq!(&bytes[..8], b"CELSTARS");
        assert_eq!(&bytes[8..10], &[0x00, 0x01]);
        assert_eq!(&bytes[10..14], &[1, 0, 0, 0]);
        assert_eq!(&bytes[14..18], &[7, 0, 0, 0]);
        assert_eq!(&bytes[18..22], &7.0f32.to_le_bytes());
        assert_eq!(&bytes[30..32], &(-300i16).to_le_bytes());
        assert_eq!(&bytes[32..34], &[0x16, 0x02]);
        let back = read(&bytes);
        assert!(back.problems.is_empty());
        assert_eq!(back.records[0].0, rec(7));
        assert!((back.records[0].0.abs_mag() + 300.0 / 256.0).abs() < 1e-6);
    }

    #[test]
    fn damage_is_reported_with_the_numbers() {
        let bytes = write(&[rec(1), rec(2), rec(3)]);
        let cut = read(&bytes[..bytes.len() - 5]);
        assert_eq!(cut.records.len(), 2);
        assert_eq!(
            cut.problems[0].message,
            "truncated: the header counts 3 stars (74 bytes expected), the file has 69 bytes: \
             2 whole stars read"
        );
        assert_eq!(cut.problems[0].offset, 54);
        let mut long = bytes.clone();
        long.extend_from_slice(&[0; 3]);
        let r = read(&long);
        assert_eq!(r.records.len(), 3);
        assert!(
            r.problems[0].message.starts_with("3 bytes after the last"),
            "{:?}",
            r.problems
        );
        let mut bad = bytes.clone();
        bad[14 + 20 + 19] = 0x40; // second star: star type 4
        let r = read(&bad);
        assert_eq!(r.records.len(), 2);
        assert!(
            r.problems[0]
                .message
                .contains("star #2 (record 1): bad spectral type 0x4016")
        );
        assert!(read(b"CELSTA").problems[0].message.contains("found 6"));
        let mut magic = bytes.clone();
        magic[0] = b'X';
        assert!(
            read(&magic).problems[0]
                .message
                .contains("found `XELSTARS`")
        );
        let mut version = bytes;
        version[9] = 2;
        assert!(read(&version).problems[0].message.contains("0x0200"));
        // A count whose size overflows is truncation, not a panic.
        let mut huge = write(&[]);
        huge[10..14].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(read(&huge).records.len(), 0);
    }
}
