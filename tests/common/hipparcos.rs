//! Hipparcos (`hip2.dat`, CDS I/311) read here on its own (byte columns from the CDS
//! ReadMe), with SPEC §2's frame written out again: the independent reference that the
//! star tests hold Nebulon's catalogs and images against. The file is the extract in
//! `tests/data/stars/hip2-bright.dat`: every star brighter than Hp 5.5, each line the
//! first 171 bytes of its `hip2.dat` line (how it was cut: `tests/data/README.md`).

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

/// Light-years per parsec.
pub const LY_PER_PC: f64 = 3.261_563_777;

#[derive(Clone, Copy, Debug)]
pub struct HipStar {
    pub ra_rad: f64,
    pub dec_rad: f64,
    pub plx_mas: f64,
    pub hp_mag: f64,
}

impl HipStar {
    /// 1/parallax along the SPEC §2 direction, in ly.
    pub fn position_ly(&self) -> DVec3 {
        spec_direction(self.ra_rad, self.dec_rad) * (1000.0 / self.plx_mas * LY_PER_PC)
    }
}

/// The brightest stars of `hip2.dat` (Hp < 5.5) by HIP number: bytes 1–6 HIP, 16–28 RA
/// (rad), 30–42 Dec (rad), 44–50 parallax (mas), 130–136 Hp.
pub fn stars() -> HashMap<u32, HipStar> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/stars/hip2-bright.dat");
    let text = std::fs::read_to_string(&path).expect("tests/data/stars/hip2-bright.dat");
    text.lines()
        .filter_map(|line| {
            let f = |a: usize, b: usize| line.get(a - 1..b)?.trim().parse::<f64>().ok();
            Some((
                line.get(0..6)?.trim().parse().ok()?,
                HipStar {
                    ra_rad: f(16, 28)?,
                    dec_rad: f(30, 42)?,
                    plx_mas: f(44, 50)?,
                    hp_mag: f(130, 136)?,
                },
            ))
        })
        .collect()
}

/// SPEC §2's unit direction for α, δ in radians (ε = 23.4392911°).
pub fn spec_direction(alpha: f64, delta: f64) -> DVec3 {
    let e = 23.439_291_1f64.to_radians();
    DVec3::new(
        delta.cos() * alpha.cos(),
        e.cos() * delta.sin() - e.sin() * delta.cos() * alpha.sin(),
        -(e.sin() * delta.sin() + e.cos() * delta.cos() * alpha.sin()),
    )
}
