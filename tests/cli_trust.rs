//! Issue 29: every failure is a message, through the built `nebulon`. A bad flag value is a
//! usage error (exit 2, clap's own message) whichever flag it is; a negative number is a
//! value; a free camera needs no object; no sentinel number reaches `--json`; the bundled
//! universe loads without a warning; and a nebula seen from afar is no brighter than a star
//! of its magnitude.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn nebulon(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nebulon"))
        .args(args)
        .env("RUST_LOG", "warn")
        .env(
            "NEBULON_CACHE_DIR",
            std::env::temp_dir().join("nebulon-cli-trust-cache"),
        )
        .output()
        .expect("run nebulon")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}): {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            stderr(out)
        )
    })
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-trust-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn demo_catalog() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("catalogs/nebulae.dsc")
}

fn out_png(dir: &Path) -> String {
    dir.join("shot.png").to_str().expect("utf-8").to_owned()
}

/// Exit 2 with clap's "invalid value" message naming `flag`, and nothing on stdout.
fn assert_usage_error(args: &[&str], flag: &str) {
    let out = nebulon(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains("invalid value") && err.contains(flag),
        "{args:?}: {err}"
    );
    assert!(out.stdout.is_empty(), "{args:?}");
}

#[test]
fn issue_29_a_bad_flag_value_is_a_usage_error_for_every_flag() {
    let dir = temp_dir("usage");
    let png = out_png(&dir);
    let shot = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["shot", "--out", &png, "--size", "32x24", "--goto", "M2-9"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    // Before issue 29, NaN, inf and −5 rendered a blank or mirrored image with exit 0.
    for d in ["nan", "inf", "-5", "0"] {
        let args = shot(&["--distance", d]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_usage_error(&args, "--distance");
    }
    // The flags that a command checked itself (exit 1) are clap's now.
    for fov in ["0", "180", "nan", "-30"] {
        let args = shot(&["--fov", fov]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_usage_error(&args, "--fov");
    }
    let vol = dir.join("missing.vol");
    let vol = vol.to_str().expect("utf-8");
    for r in ["0", "-1", "inf"] {
        assert_usage_error(
            &["shot", "--out", &png, "--vol", vol, "--radius", r],
            "--radius",
        );
    }
    let tour = Path::new(env!("CARGO_MANIFEST_DIR")).join("tours/grand.tour");
    let tour = tour.to_str().expect("utf-8");
    for fps in ["0", "-30", "5000", "nan"] {
        assert_usage_error(&["tour", tour, "--out", &png, "--fps", fps], "--fps");
    }
    assert_usage_error(&["bench", "render", "--frames", "0"], "--frames");
    assert_usage_error(&["bench", "accuracy", "--frames", "0"], "--frames");
    assert_usage_error(&["bench", "sky", "--frames", "0"], "--frames");
    // One voxel range for the demo's size, `vol gen`, `vol reconstruct`, `vol from-cmod`.
    let photo = Path::new(env!("CARGO_MANIFEST_DIR")).join("catalogs/ngc6826.png");
    let photo = photo.to_str().expect("utf-8");
    for size in ["0", "7", "1025", "100000", "-8"] {
        assert_usage_error(
            &[
                "vol", "gen", "--preset", "zero", "--size", size, "--out", &png,
            ],
            "--size",
        );
        assert_usage_error(
            &["vol", "reconstruct", photo, "--out", &png, "--size", size],
            "--size",
        );
        assert_usage_error(
            &["vol", "from-cmod", photo, "--out", &png, "--size", size],
            "--size",
        );
        // `fly` fails while parsing, before any window opens.
        assert_usage_error(&["fly", "--demo-size", size], "--demo-size");
        let args = shot(&["--demo-size", size]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_usage_error(&args, "--demo-size");
    }
    // Every message names the range.
    let out = nebulon(&[
        "vol", "gen", "--preset", "zero", "--size", "4096", "--out", &png,
    ]);
    assert!(
        stderr(&out).contains("size 4096 is outside 8..=1024 voxels"),
        "{}",
        stderr(&out)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `addon photo`'s placement flags own their ranges (`src/cli/values.rs`): out of range is
/// clap's usage error (exit 2) naming the flag and the range, before the image is read, and
/// a negative --dec or --rotation is a value.
#[test]
fn issue_29_addon_placement_flags_are_ranged() {
    let dir = temp_dir("addon-flags");
    let out = dir.join("addon");
    let out = out.to_str().expect("utf-8");
    let photo = Path::new(env!("CARGO_MANIFEST_DIR")).join("catalogs/ngc6826.png");
    let photo = photo.to_str().expect("utf-8");
    let run = |flag: &str, value: &str| {
        let mut args = vec![
            "addon",
            "photo",
            photo,
            "--name",
            "Flags",
            "--out",
            out,
            "--distance",
            "100",
            "--ra",
            "1",
            "--dec",
            "2",
            "--field",
            "30",
        ];
        match args.iter().position(|a| *a == flag) {
            Some(i) => args[i + 1] = value,
            None => args.extend([flag, value]),
        }
        args.into_iter().map(str::to_owned).collect::<Vec<String>>()
    };
    let cases: &[(&str, &[&str], &str)] = &[
        ("--distance", &["0", "-5", "nan", "inf", "2e11"], "distance"),
        ("--ra", &["24", "25", "-0.5", "nan"], "right ascension"),
        ("--dec", &["-90.5", "91", "nan"], "declination"),
        ("--field", &["0", "-30", "1e9", "nan"], "field"),
        ("--rotation", &["nan", "inf"], "angle"),
    ];
    for (flag, values, what) in cases {
        for v in *values {
            let args = run(flag, v);
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            assert_usage_error(&args, flag);
            let err = stderr(&nebulon(&args));
            assert!(
                // The message shows the number as Rust prints it (2e11 → 200000000000).
                err.to_lowercase().contains(&format!(
                    "{what} {} is outside",
                    v.parse::<f64>()
                        .expect("a number")
                        .to_string()
                        .to_lowercase()
                )),
                "{args:?}: {err}"
            );
        }
    }
    assert!(!Path::new(out).exists(), "nothing was written");
    // Negative in range: values, not unknown flags (the run then gets past parsing; a
    // missing image fails it with exit 1, so nothing is reconstructed here).
    let missing = dir.join("missing.png");
    let missing = missing.to_str().expect("utf-8");
    let out_run = nebulon(&[
        "addon",
        "photo",
        missing,
        "--name",
        "Flags",
        "--out",
        out,
        "--distance",
        "100",
        "--ra",
        "1",
        "--dec",
        "-45.5",
        "--field",
        "30",
        "--rotation",
        "-30",
    ]);
    assert_eq!(out_run.status.code(), Some(1), "{}", stderr(&out_run));
    assert!(
        stderr(&out_run).contains("missing.png"),
        "{}",
        stderr(&out_run)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_29_negative_numbers_are_values() {
    let dir = temp_dir("negative");
    let png = out_png(&dir);
    // Vectors: accepted (the command then fails on the missing file, exit 1, not clap).
    let vol = dir.join("missing.vol");
    let vol = vol.to_str().expect("utf-8");
    let out = nebulon(&[
        "shot", "--out", &png, "--vol", vol, "--camera", "-10,0,0", "--target", "-1,-2,-3", "--up",
        "0,-1,0",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(!err.contains("unexpected argument"), "{err}");
    assert!(err.contains("missing.vol"), "{err}");
    // A negative number where it is in range: accepted (same missing file).
    let out = nebulon(&[
        "vol",
        "reconstruct",
        vol,
        "--out",
        &png,
        "--inclination",
        "-10",
        "--axis",
        "-30",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(!err.contains("unexpected argument"), "{err}");
    // Out of range: the flag's own message, never "unexpected argument '-…'".
    for (args, want) in [
        (
            vec!["shot", "--out", &png, "--goto", "M2-9", "--distance", "-5"],
            "length -5 is outside",
        ),
        (
            vec!["shot", "--out", &png, "--goto", "M2-9", "--intensity", "-1"],
            "intensity -1 is outside",
        ),
        (
            vec!["shot", "--out", &png, "--goto", "M2-9", "--step", "-0.001"],
            "step -0.001 is outside",
        ),
        (
            vec![
                "shot",
                "--out",
                &png,
                "--goto",
                "M2-9",
                "--faintest-mag",
                "-2",
            ],
            "is not a magnitude",
        ),
        (vec!["fly", "--budget-ms", "-5"], "is not a budget"),
        (
            vec!["bench", "render", "--frames", "-3"],
            "expected a number for the count, found \"-3\"",
        ),
    ] {
        let out = nebulon(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
    // And a whole shot with a negative camera renders.
    let c = demo_catalog();
    let out = nebulon(&[
        "shot",
        "--out",
        &png,
        "--size",
        "32x24",
        "--catalog",
        c.to_str().expect("utf-8"),
        "--goto",
        "M2-9",
        "--camera",
        "-10,0,0",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Betelgeuse's position from `catalog find --json` (the universe frame, ly).
fn position_of(name: &str, catalog: Option<&Path>) -> [f64; 3] {
    let mut args = vec!["catalog", "find", name, "--json"];
    if let Some(c) = catalog {
        args.extend(["--catalog", c.to_str().expect("utf-8")]);
    }
    let doc = json(&nebulon(&args));
    let p = doc["position_ly"].as_array().expect("position_ly");
    [0, 1, 2].map(|i| p[i].as_f64().expect("number"))
}

fn vec3(p: [f64; 3]) -> String {
    format!("{},{},{}", p[0], p[1], p[2])
}

#[test]
fn issue_29_a_free_camera_needs_no_object() {
    let dir = temp_dir("free");
    let png = out_png(&dir);
    // From the Sun towards Orion, with no --goto: the bundled universe's stars.
    let betelgeuse = position_of("Betelgeuse", None);
    let out = nebulon(&[
        "shot",
        "--out",
        &png,
        "--size",
        "160x120",
        "--camera",
        "0,0,0",
        "--target",
        &vec3(betelgeuse),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let img = image::open(&png).expect("png").to_rgba8();
    let lit = img
        .pixels()
        .filter(|p| p[0].max(p[1]).max(p[2]) > 100)
        .count();
    assert!(lit >= 20, "{lit} bright pixels: no stars");
    // The target alone is enough: the camera defaults to the Sun (the same image).
    let png2 = dir.join("shot2.png");
    let out = nebulon(&[
        "shot",
        "--out",
        png2.to_str().expect("utf-8"),
        "--size",
        "160x120",
        "--target",
        &vec3(betelgeuse),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(image::open(&png2).expect("png").to_rgba8(), img);
    // A camera with nowhere to look is still a usage error.
    let out = nebulon(&["shot", "--out", &png, "--camera", "0,0,0"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every number in `v`, with its path.
fn numbers(v: &serde_json::Value, at: &str, out: &mut Vec<(String, f64)>) {
    match v {
        serde_json::Value::Number(n) => out.push((at.to_owned(), n.as_f64().expect("f64"))),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                numbers(x, &format!("{at}[{i}]"), out);
            }
        }
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                numbers(x, &format!("{at}.{k}"), out);
            }
        }
        _ => {}
    }
}

/// No −1000 "unknown" magnitude, no barycenter's "invisible" 30, no counted-down
/// catalog number (above 0xF000_0000).
fn assert_no_sentinels(doc: &serde_json::Value) {
    let mut all = Vec::new();
    numbers(doc, "", &mut all);
    for (at, v) in all {
        let ok = if at.ends_with("mag") {
            v > -100.0 && v < 30.0
        } else {
            v.abs() < f64::from(0xF000_0000u32)
        };
        assert!(ok, "{at} = {v}: {doc}");
    }
}

#[test]
fn issue_29_no_sentinel_numbers_in_json() {
    let dir = temp_dir("sentinels");
    // A nebula without AbsMag, and one with Celestia's "unknown" written out.
    let dsc = dir.join("addon.dsc");
    std::fs::write(
        &dsc,
        "Nebula \"Plain\" { RA 1 Dec 2 Distance 300 Radius 1 }\n\
         Nebula \"Unknown\" { RA 1 Dec 2 Distance 300 AbsMag -1000 }\n",
    )
    .expect("write");
    let c = dsc.to_str().expect("utf-8");
    for name in ["Plain", "Unknown"] {
        let doc = json(&nebulon(&[
            "catalog",
            "find",
            name,
            "--catalog",
            c,
            "--json",
        ]));
        assert!(doc["abs_mag"].is_null(), "{doc}");
        assert_no_sentinels(&doc);
    }
    // The bundled objects: NGC 6826 has its real magnitude now; a star with only a name
    // (no HIP number) has no catalog number; the Sun has no magnitude seen from itself.
    let doc = json(&nebulon(&["catalog", "find", "NGC 6826", "--json"]));
    let m = doc["abs_mag"].as_f64().expect("a magnitude");
    assert!((-2.0..2.0).contains(&m), "{doc}");
    for name in [
        "NGC 6826",
        "Pistol Star",
        "Sun",
        "Sirius",
        "Solar System Barycenter",
    ] {
        let doc = json(&nebulon(&["catalog", "find", name, "--json"]));
        assert_no_sentinels(&doc);
    }
    let pistol = json(&nebulon(&["catalog", "find", "Pistol Star", "--json"]));
    assert!(pistol["catalog_number"].is_null(), "{pistol}");
    assert!(pistol["hip"].is_null(), "{pistol}");
    // An unreadable file has no line or column, rather than a made-up 0.
    let missing = dir.join("missing.dsc");
    let out = nebulon(&[
        "catalog",
        "check",
        missing.to_str().expect("utf-8"),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let doc = json(&out);
    let e = &doc["files"][0]["errors"][0];
    assert!(e["line"].is_null() && e["col"].is_null(), "{doc}");
    assert!(
        e["message"]
            .as_str()
            .is_some_and(|m| m.contains("missing.dsc")),
        "{doc}"
    );
    let sun = json(&nebulon(&["catalog", "find", "Sun", "--json"]));
    assert!(sun["app_mag"].is_null(), "{sun}");
    assert_eq!(sun["catalog_number"], 0, "{sun}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_29_the_bundled_universe_loads_quietly() {
    let out = nebulon(&["catalog", "find", "Sirius"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("WARN") && !err.contains("warning"), "{err}");
}

/// The red channel's sum over the image, in units of a full pixel (the nebula sprite's
/// colour has red 1, its largest channel, as a star's largest channel is 1).
fn red_light(png: &str) -> f64 {
    let img = image::open(png).expect("png").to_rgba8();
    img.pixels().map(|p| f64::from(p[0]) / 255.0).sum()
}

/// What the star pass draws for an unsaturated star of apparent magnitude `m` under the
/// faintest magnitude `faintest` (README, "how stars are drawn": Celestia's linear law,
/// brightness (faintest − m) / max(faintest − 1, 6), a core of peak that brightness and
/// radius 2.5 px with the profile (1 − r²/R²)²): its light, peak · πR²/3.
fn star_light(m: f64, faintest: f64) -> f64 {
    let peak = ((faintest - m) / (faintest - 1.0).max(6.0)).max(0.0);
    assert!(peak <= 1.0, "saturated: not this closed form");
    peak * std::f64::consts::PI * 2.5 * 2.5 / 3.0
}

#[test]
fn issue_29_a_far_nebula_is_no_brighter_than_a_star_of_its_magnitude() {
    let dir = temp_dir("far");
    let png = out_png(&dir);
    let c = demo_catalog();
    let c = c.to_str().expect("utf-8");
    let rr = position_of("Red Rectangle", Some(Path::new(c)));
    let doc = json(&nebulon(&[
        "catalog",
        "find",
        "Red Rectangle",
        "--catalog",
        c,
        "--json",
    ]));
    let abs = doc["abs_mag"]
        .as_f64()
        .expect("the Red Rectangle has a magnitude");
    let d = (rr[0] * rr[0] + rr[1] * rr[1] + rr[2] * rr[2]).sqrt();
    // SPEC §1.3, from the Sun: V ≈ 9 (SIMBAD's 8.8 for HD 44179).
    let m = abs + 5.0 * (d / 32.6156).log10();
    assert!((m - 8.8).abs() < 0.05, "{m}");
    // From the Sun, only the demo nebulae (`--catalog` replaces the bundled universe, its
    // stars too: HD 44179 is one), a 2° field on an odd size (the point centred on a pixel).
    let shot = |faintest: &str| {
        let out = nebulon(&[
            "shot",
            "--out",
            &png,
            "--size",
            "63x63",
            "--fov",
            "2",
            "--catalog",
            c,
            // --goto only for the pose's defaults (the older `shot` needed it); the
            // explicit pose wins.
            "--goto",
            "M2-9",
            "--camera",
            "0,0,0",
            &format!("--target={}", vec3(rr)),
            "--faintest-mag",
            faintest,
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        red_light(&png)
    };
    // Celestia's default limit 6.5: a star of V 8.8 is not drawn, so neither is the nebula
    // (before issue 29 it was a pink point of peak 0.8, as bright as a 4th-magnitude star).
    assert_eq!(shot("6.5"), 0.0);
    // Limit 11: the star's light is 2.2/10 · π·2.5²/3 ≈ 1.44 pixels; the nebula's point
    // carries the same light (within the sampling of a 1.5 px disc and byte rounding).
    let want = star_light(m, 11.0);
    let got = shot("11");
    assert!(
        (got / want - 1.0).abs() < 0.1,
        "nebula {got:.3} vs star {want:.3}"
    );
    // Limit 15: the star would be brighter than the sprite can be; never above it.
    let got = shot("15");
    assert!(got > 0.0 && got <= 1.05 * star_light(m, 15.0), "{got}");
    let _ = std::fs::remove_dir_all(&dir);
}
