//! Issue 27, item 2, rendered: from beyond the Galactic centre, a catalog star seen through
//! the disk is fainter in `nebulon shot` by the dust in front of it less the dust its
//! magnitude already holds. The prediction is a fine march of the model's own κ
//! (`extinction_between`, 2 pc steps, independent of the tables the renderer reads); the
//! measurement inverts the star's pixel sum against shots of the same star without the
//! galaxy at magnitudes bracketing the prediction.
//!
//! The camera is 8 kpc above the plane, so no generated star is bright enough to be drawn
//! (the brightest bin, M_V −7.5, is drawn to V 6.5 only within 6.3 kpc); the `Milky Way`
//! entry is invisible, so its sprite does not cover the star.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use nebulon::astro::constants::J2000_OBLIQUITY_DEG;
use nebulon::galaxy::constants::{LY_PER_PC, SUN_ABOVE_PLANE_PC};
use nebulon::galaxy::frame::universe_from_equatorial;
use nebulon::galaxy::sky::{MarchRule, extinction_between};
use nebulon::galaxy::{GalacticFrame, GalaxyModel};

const SIZE: u32 = 64;

fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("nebulon-dust-shot-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// RA (degrees, as `.stc` has it), Dec (degrees) and distance (ly) of a universe point: the
/// inverse of SPEC §2's closed form.
fn equatorial_of(p: DVec3) -> (f64, f64, f64) {
    let d = p.length();
    let (se, ce) = J2000_OBLIQUITY_DEG.to_radians().sin_cos();
    let u = p / d;
    let sin_dec = ce * u.y - se * u.z;
    let cos_dec_sin_ra = -(se * u.y + ce * u.z);
    let ra = cos_dec_sin_ra.atan2(u.x).to_degrees().rem_euclid(360.0);
    (ra, sin_dec.asin().to_degrees(), d)
}

/// One star at `pos_ly` with absolute magnitude `abs_mag`, and an invisible `Milky Way`.
fn catalogs(dir: &Path, name: &str, pos_ly: DVec3, abs_mag: f64) -> Vec<PathBuf> {
    let (ra, dec, dist) = equatorial_of(pos_ly);
    let back = universe_from_equatorial(ra / 15.0, dec, dist);
    assert!((back - pos_ly).length() < 1e-6 * dist, "{back} vs {pos_ly}");
    let stc = dir.join(format!("{name}.stc"));
    std::fs::write(
        &stc,
        format!(
            "900001 \"Test\"\n{{\n RA {ra:.12}\n Dec {dec:.12}\n Distance {dist:.6}\n SpectralType \"G2V\"\n AbsMag {abs_mag:.6}\n}}\n"
        ),
    )
    .expect("write");
    let mw = dir.join("milky-way.dsc");
    std::fs::write(
        &mw,
        "Galaxy \"Milky Way\"\n{\n Type \"SBc\"\n RA 17.760278\n Dec -28.936111\n Distance 2.772e+04\n Radius 5e+04\n AbsMag -20.6\n Visible false\n}\n",
    )
    .expect("write");
    vec![stc, mw]
}

fn shot(
    cats: &[PathBuf],
    eye: DVec3,
    target: DVec3,
    up: DVec3,
    galaxy: bool,
    name: &str,
) -> image::RgbaImage {
    let dir = out_dir();
    let out = dir.join(format!("{name}.png"));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_nebulon"));
    cmd.args(["shot", "--size", &format!("{SIZE}x{SIZE}"), "--fov", "4"]);
    for c in cats {
        cmd.arg("--catalog").arg(c);
    }
    if galaxy {
        // The dust's dimming alone: the glow would light the pixels around the star.
        cmd.args(["--glow-brightness", "0"]);
    } else {
        cmd.arg("--no-galaxy");
    }
    cmd.args(common::pose_args(eye, target, up))
        .env("NEBULON_CACHE_DIR", dir.join("cache"));
    common::run_shot(&mut cmd, &out)
}

/// Σ max(r, g, b): the star's light whatever the dust did to its colour (a reddened colour
/// keeps its largest channel).
fn light(img: &image::RgbaImage) -> f64 {
    img.pixels()
        .map(|p| f64::from(p.0[0].max(p.0[1]).max(p.0[2])))
        .sum()
}

#[test]
fn from_beyond_the_centre_a_star_behind_the_disk_is_fainter_by_the_predicted_dust() {
    let centre = universe_from_equatorial(17.760278, -28.936111, 2.772e4);
    let frame = GalacticFrame::new(centre, SUN_ABOVE_PLANE_PC);
    let m = GalaxyModel::new(frame);
    // The star 300 pc below the Sun; the camera 30 kpc beyond the centre, 8 kpc above.
    let star_pc = m.sun_pc + DVec3::new(0.0, 0.0, -300.0);
    let cam_pc = DVec3::new(-30_000.0, 0.0, 8_000.0);
    let star = frame.universe_from_galactocentric_pc(star_pc);
    let eye = frame.universe_from_galactocentric_pc(cam_pc);
    let fine = MarchRule::equal(2.0, 1 << 20);
    let predicted = extinction_between(&m, cam_pc, star_pc, fine)[1]
        - extinction_between(&m, m.sun_pc, star_pc, fine)[1];
    // Bright enough to be V ≈ 3 from 39 kpc.
    let d_pc = (star_pc - cam_pc).length();
    let abs_mag = 3.0 - 5.0 * (d_pc / 10.0).log10();
    eprintln!(
        "star {:.0} ly away, M_V {abs_mag:.2}; predicted ΔA_V {predicted:.3} mag",
        d_pc * LY_PER_PC
    );
    assert!(predicted > 0.3, "{predicted}");

    let dir = out_dir();
    let up = frame.gc_z;
    let dimmed = light(&shot(
        &catalogs(&dir, "m", star, abs_mag),
        eye,
        star,
        up,
        true,
        "dimmed",
    ));
    let plain = light(&shot(
        &catalogs(&dir, "m", star, abs_mag),
        eye,
        star,
        up,
        false,
        "plain",
    ));
    let lo = predicted - 0.15;
    let hi = predicted + 0.15;
    let s_lo = light(&shot(
        &catalogs(&dir, "lo", star, abs_mag + lo),
        eye,
        star,
        up,
        false,
        "lo",
    ));
    let s_hi = light(&shot(
        &catalogs(&dir, "hi", star, abs_mag + hi),
        eye,
        star,
        up,
        false,
        "hi",
    ));
    // The magnitude the dimmed star is drawn at, by linear interpolation between the two.
    let measured = lo + (hi - lo) * (s_lo - dimmed) / (s_lo - s_hi);
    eprintln!(
        "pixel sums: plain {plain}, dimmed {dimmed}, at +{lo:.3} {s_lo}, at +{hi:.3} {s_hi}: measured ΔA_V {measured:.3} mag"
    );
    assert!(
        plain > s_lo && s_lo > s_hi && s_hi > 0.0,
        "{plain} {s_lo} {s_hi}"
    );
    assert!(dimmed < plain, "{dimmed} vs {plain}");
    assert!(
        (measured - predicted).abs() < 0.05,
        "{measured} vs {predicted}"
    );
}
