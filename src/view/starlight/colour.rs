//! A star's colour from its temperature (the temperature of a spectral type is
//! `crate::catalog::stars::SpectralType::temperature_k`, Celestia's tables).
//!
//! The colour is that of a blackbody, computed the way Celestia's `starcolors.cpp` builds
//! its `Blackbody_D65` table (and Mitchell Charity's "What color is a blackbody?" table
//! that older Celestia shipped): Planck's law integrated against the CIE 1931 2° colour
//! matching functions, XYZ → linear sRGB with a D65 white point, scaled so that the
//! largest channel is 1, and an out-of-gamut colour (the coolest stars) mixed with the
//! white point until it is inside the gamut. Two differences, both documented here:
//! - the matching functions are the multi-lobe Gaussian fit of Wyman, Sloan and Shirley
//!   ("Simple Analytic Approximations to the CIE XYZ Color Matching Functions", JCGT 2013)
//!   sampled every nanometre from 360 to 830 nm, not the tabulated CIE data (the fit is
//!   within about 1/255 of the table for these smooth spectra);
//! - the result is sRGB-*encoded*: Nebulon's frames hold bytes that go to the display
//!   without a transfer function (SPEC §3), so the value stored is what the display should
//!   show, as in Charity's and old Celestia's tables.
//!
//! The table has Celestia's shape (0 to 40 000 K every 100 K, built once on first use) and
//! is read with linear interpolation.

use std::sync::OnceLock;

/// The table's hottest entry; hotter stars take its colour.
pub const MAX_TABLE_TEMPERATURE_K: f32 = 40_000.0;
/// The coolest colour the table resolves; cooler objects (Y dwarfs) take its colour.
pub const MIN_TABLE_TEMPERATURE_K: f32 = 500.0;
const TABLE_STEP_K: f32 = 100.0;
const TABLE_ENTRIES: usize = 401;

/// The display colour (sRGB-encoded, largest channel 1) of a blackbody at `temperature_k`.
/// A non-finite or non-positive temperature gives the colour of the coolest entry.
pub fn star_color(temperature_k: f32) -> [f32; 3] {
    let table = TABLE.get_or_init(build_table);
    let t = if temperature_k.is_finite() {
        temperature_k.clamp(MIN_TABLE_TEMPERATURE_K, MAX_TABLE_TEMPERATURE_K)
    } else {
        MIN_TABLE_TEMPERATURE_K
    };
    let x = t / TABLE_STEP_K;
    let i = (x.floor() as usize).min(TABLE_ENTRIES - 2);
    let f = x - i as f32;
    let (a, b) = (table[i], table[i + 1]);
    std::array::from_fn(|c| a[c] + (b[c] - a[c]) * f)
}

static TABLE: OnceLock<[[f32; 3]; TABLE_ENTRIES]> = OnceLock::new();

fn build_table() -> [[f32; 3]; TABLE_ENTRIES] {
    let xyz_to_rgb = xyz_to_linear_srgb();
    let white = mul(&xyz_to_rgb, D65_XYZ);
    std::array::from_fn(|i| {
        let t = (i as f64 * TABLE_STEP_K as f64).max(MIN_TABLE_TEMPERATURE_K as f64);
        let linear = into_gamut(normalised(mul(&xyz_to_rgb, blackbody_xyz(t))), white);
        linear.map(|c| srgb_encode(c) as f32)
    })
}

/// The D65 white point in XYZ (Y = 1), as Celestia uses it.
const D65_XYZ: [f64; 3] = [0.95047, 1.0, 1.08883];

/// One lobe of the Wyman–Sloan–Shirley fit: a Gaussian with different widths either side.
fn lobe(lambda_nm: f64, mean: f64, sigma_below: f64, sigma_above: f64) -> f64 {
    let sigma = if lambda_nm < mean {
        sigma_below
    } else {
        sigma_above
    };
    let t = (lambda_nm - mean) / sigma;
    (-0.5 * t * t).exp()
}

/// The CIE 1931 2° matching functions x̄, ȳ, z̄ at `lambda_nm` (Wyman et al. 2013, eq. 2).
fn cie_1931(lambda_nm: f64) -> [f64; 3] {
    let l = lambda_nm;
    [
        1.056 * lobe(l, 599.8, 37.9, 31.0) + 0.362 * lobe(l, 442.0, 16.0, 26.7)
            - 0.065 * lobe(l, 501.1, 20.4, 26.2),
        0.821 * lobe(l, 568.8, 46.9, 40.5) + 0.286 * lobe(l, 530.9, 16.3, 31.1),
        1.217 * lobe(l, 437.0, 11.8, 36.0) + 0.681 * lobe(l, 459.0, 26.0, 13.8),
    ]
}

/// Planck's spectral radiance up to a constant factor, λ in nm.
fn planck(lambda_nm: f64, temperature_k: f64) -> f64 {
    // h·c / k_B in nm·K.
    const HC_OVER_K_NM_K: f64 = crate::astro::constants::SECOND_RADIATION_NM_K;
    (lambda_nm / 1000.0).powi(-5) / (HC_OVER_K_NM_K / (lambda_nm * temperature_k)).exp_m1()
}

/// The blackbody's chromaticity as XYZ with X + Y + Z = 1.
fn blackbody_xyz(temperature_k: f64) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    for lambda in 360..=830 {
        let l = f64::from(lambda);
        let s = planck(l, temperature_k);
        for (acc, cmf) in xyz.iter_mut().zip(cie_1931(l)) {
            *acc += cmf * s;
        }
    }
    let sum: f64 = xyz.iter().sum();
    xyz.map(|c| c / sum)
}

/// XYZ → linear sRGB for the D65 white (Bruce Lindbloom's construction from the
/// primaries' chromaticities, as Celestia's `XYZRGBConverter`).
fn xyz_to_linear_srgb() -> [[f64; 3]; 3] {
    let primaries = [(0.64, 0.33), (0.30, 0.60), (0.15, 0.06)];
    // Columns: each primary's XYZ with Y = 1.
    let cols = primaries.map(|(x, y)| [x / y, 1.0, (1.0 - x - y) / y]);
    let m = [
        [cols[0][0], cols[1][0], cols[2][0]],
        [cols[0][1], cols[1][1], cols[2][1]],
        [cols[0][2], cols[1][2], cols[2][2]],
    ];
    let s = mul(&invert(&m), D65_XYZ);
    let scaled: [[f64; 3]; 3] = std::array::from_fn(|r| std::array::from_fn(|c| m[r][c] * s[c]));
    invert(&scaled)
}

fn mul(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

fn invert(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c = |r: usize, k: usize| {
        m[(r + 1) % 3][(k + 1) % 3] * m[(r + 2) % 3][(k + 2) % 3]
            - m[(r + 1) % 3][(k + 2) % 3] * m[(r + 2) % 3][(k + 1) % 3]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    // The inverse is the transposed cofactor matrix over the determinant.
    std::array::from_fn(|r| std::array::from_fn(|k| c(k, r) / det))
}

/// Scaled so that the largest channel is 1.
fn normalised(rgb: [f64; 3]) -> [f64; 3] {
    let max = rgb.into_iter().fold(f64::MIN, f64::max);
    rgb.map(|c| c / max)
}

/// Charity's (and Celestia's) fix for a colour outside the gamut: mix it with the white
/// point in linear RGB until the negative channel reaches 0, then normalise again.
fn into_gamut(rgb: [f64; 3], white: [f64; 3]) -> [f64; 3] {
    let (index, min) =
        rgb.iter().copied().enumerate().fold(
            (0, f64::MAX),
            |best, (i, c)| if c < best.1 { (i, c) } else { best },
        );
    if min >= 0.0 {
        return rgb;
    }
    let p = white[index] / (white[index] - min);
    let mixed: [f64; 3] = std::array::from_fn(|c| white[c] + p * (rgb[c] - white[c]));
    normalised(mixed.map(|c| c.max(0.0)))
}

/// The sRGB transfer function (IEC 61966-2-1).
fn srgb_encode(linear: f64) -> f64 {
    if linear <= 0.003_130_8 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mitchell Charity's blackbody table (vendian.org, "bbr_color.txt", rows "2deg", D65
    /// white, sRGB-encoded bytes): independent literature values. His "2deg" observer is
    /// Judd–Vos-corrected, not plain CIE 1931, which moves the coolest stars' blue by up to
    /// 5/255; hence the tolerance.
    const CHARITY_D65_2DEG: [(f32, [u8; 3]); 5] = [
        (3000.0, [255, 185, 105]),
        (4000.0, [255, 213, 161]),
        (5000.0, [255, 231, 204]),
        (5800.0, [255, 241, 231]),
        (6500.0, [255, 249, 251]),
    ];

    #[test]
    fn blackbody_colours_match_charitys_table() {
        for (t, want) in CHARITY_D65_2DEG {
            let got = star_color(t).map(|c| (c * 255.0).round() as i32);
            for c in 0..3 {
                assert!(
                    (got[c] - i32::from(want[c])).abs() <= 6,
                    "{t} K: got {got:?}, Charity's table has {want:?}"
                );
            }
        }
    }

    /// The CIE 1931 chromaticities of the Planckian locus (Wyszecki & Stiles, *Color
    /// Science*, table 1(3.11)).
    #[test]
    fn blackbody_chromaticities_lie_on_the_planckian_locus() {
        let locus = [
            (2000.0, 0.5267, 0.4133),
            (3000.0, 0.4369, 0.4041),
            (4000.0, 0.3805, 0.3768),
            (5000.0, 0.3451, 0.3516),
            (6500.0, 0.3135, 0.3236),
            (10000.0, 0.2807, 0.2884),
        ];
        for (t, x, y) in locus {
            let xyz = blackbody_xyz(t);
            assert!(
                (xyz[0] - x).abs() < 0.003 && (xyz[1] - y).abs() < 0.003,
                "{t} K: x, y = {:.4}, {:.4}; the locus has {x}, {y}",
                xyz[0],
                xyz[1]
            );
        }
    }

    #[test]
    fn the_sun_is_near_white_cool_stars_red_hot_stars_blue() {
        let sun = star_color(5800.0);
        assert!(
            sun.iter().all(|&c| c > 0.85),
            "the Sun is near white: {sun:?}"
        );
        assert!(
            sun[0] >= sun[1] && sun[1] >= sun[2],
            "and a little yellow: {sun:?}"
        );
        let red = star_color(3000.0);
        assert!(red[0] > red[2] + 0.4, "3000 K is clearly red: {red:?}");
        let blue = star_color(20_000.0);
        assert!(blue[2] > blue[0] + 0.2, "20 000 K is blue: {blue:?}");
        // Blue-to-red falls steadily from hot to cool.
        let ratio = |t: f32| star_color(t)[2] / star_color(t)[0];
        for t in [1500.0, 2500.0, 4000.0, 6000.0, 9000.0, 15_000.0] {
            assert!(ratio(t) < ratio(t * 1.3), "{t} K");
        }
    }

    #[test]
    fn every_colour_is_in_gamut_and_finite() {
        for t in [
            f32::NAN,
            f32::INFINITY,
            -5.0,
            0.0,
            3.0,
            499.0,
            1000.0,
            39_999.0,
            1e6,
        ] {
            let c = star_color(t);
            assert!(
                c.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
                "{t}: {c:?}"
            );
            let max = c.iter().fold(0f32, |a, &b| a.max(b));
            assert!((max - 1.0).abs() < 1e-4, "{t}: largest channel {max}");
        }
    }

    #[test]
    fn the_colour_matrix_maps_the_white_point_to_white() {
        let white = mul(&xyz_to_linear_srgb(), D65_XYZ);
        for c in white {
            assert!((c - 1.0).abs() < 1e-9, "{white:?}");
        }
    }
}
