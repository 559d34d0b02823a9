//! Issue 6: the real window on a virtual X display (Xvfb), driven by a script: a captured
//! frame equals `nebulon shot` of the same pose, Shift makes the nebula brighter, and
//! PageDown changes the step the HUD shows.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{diff, mean_brightness};

fn run_with_timeout(mut cmd: Command, what: &str, secs: u64) {
    let mut child = cmd
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let t = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            assert!(status.success(), "{what} failed: {status}");
            return;
        }
        if t.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            panic!("{what} did not finish within {secs} s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("valid JSON")
}

fn vec3(v: &serde_json::Value) -> String {
    let a: Vec<String> = v
        .as_array()
        .expect("array")
        .iter()
        .map(|x| format!("{:.17e}", x.as_f64().expect("number")))
        .collect();
    a.join(",")
}

/// `--camera`, `--target` and `--up` for `nebulon shot` from a window state dump's camera.
fn pose_args(camera: &serde_json::Value) -> [String; 3] {
    let v = |key: &str| -> Vec<f64> {
        camera[key]
            .as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    let (p, f) = (v("position_ly"), v("forward"));
    let target: Vec<String> = (0..3).map(|i| format!("{:.17e}", p[i] + f[i])).collect();
    [
        format!("--camera={}", vec3(&camera["position_ly"])),
        format!("--target={}", target.join(",")),
        format!("--up={}", vec3(&camera["up"])),
    ]
}

#[test]
fn issue_6_window_matches_shot_and_reacts_to_tuning_keys() {
    common::in_process_cache();
    let dir = std::env::temp_dir().join(format!("nebulon-window-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = |name: &str| -> PathBuf { dir.join(name) };
    let script = out("script.txt");
    std::fs::write(
        &script,
        "wait-loaded\nwait 3\nhud off\ncapture a.png\ndump a.json\nkey Shift\nwait 2\ncapture b.png\nkey PageDown\nhud on\nwait 3\ndump c.json\nkey F10\nwait 2\nkey Enter\ntype cat's eye\nwait 2\nkey Enter\nwait 2\ndump d.json\nquit\n",
    )
    .expect("script");
    let (_xvfb, display) = common::x11::start_xvfb();
    let bin = env!("CARGO_BIN_EXE_nebulon");
    let mut fly = Command::new(bin);
    // The demo nebulae alone: the brightness checks below measure the nebula, not the
    // deep sky around it.
    let demo = nebulon::universe::demo_catalog_path();
    fly.args(["fly", "--size", "240x160", "--demo-size", "48", "--script"])
        .arg(&script)
        .arg("--catalog")
        .arg(&demo)
        .arg("--settings")
        .arg(out("settings.toml"))
        .env("DISPLAY", &display)
        .env("NEBULON_CACHE_DIR", out("cache"))
        .env("RUST_LOG", "warn")
        .current_dir(&dir)
        .stdout(Stdio::null());
    run_with_timeout(fly, "nebulon fly", 240);

    let a = image::open(out("a.png")).expect("capture a").to_rgba8();
    let b = image::open(out("b.png")).expect("capture b").to_rgba8();
    let state = json(&out("a.json"));
    let camera = &state["camera"];

    // The same pose through `nebulon shot`.
    let shot = |extra: &[String], name: &str| -> image::RgbaImage {
        let mut cmd = Command::new(bin);
        cmd.args([
            "shot",
            "--goto",
            "M2-9",
            "--size",
            "240x160",
            "--demo-size",
            "48",
        ])
        .args(pose_args(camera))
        .arg("--catalog")
        .arg(&demo)
        .args(extra)
        .arg("--out")
        .arg(out(name))
        .env("NEBULON_CACHE_DIR", out("cache"))
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null());
        run_with_timeout(cmd, "nebulon shot", 120);
        image::open(out(name)).expect("shot").to_rgba8()
    };
    let s = shot(&[], "shot.png");
    let d = diff(&a, &s);
    assert!(mean_brightness(&a) > 0.2, "the window shows the nebula");
    assert!(
        d.max <= 2 && d.mean <= 0.5,
        "window capture vs nebulon shot: max {} / 255, mean {:.3} / 255 (see {})",
        d.max,
        d.mean,
        dir.display()
    );

    // Shift raised the intensity by 1.25 and the nebula got brighter.
    assert!(
        mean_brightness(&b) > mean_brightness(&a) * 1.1,
        "Shift did not brighten the nebula: {:.3} → {:.3}",
        mean_brightness(&a),
        mean_brightness(&b)
    );

    // PageDown lowered the step, and the HUD says so.
    let after = json(&out("c.json"));
    let step_a = state["hud"]["step"].as_f64().expect("step");
    let step_c = after["hud"]["step"].as_f64().expect("step");
    assert!(
        (step_c - step_a / 1.25).abs() < 1e-6 * step_a,
        "step {step_a} → {step_c}"
    );
    let lines: Vec<String> = after["hud_lines"]
        .as_array()
        .expect("lines")
        .iter()
        .map(|l| l.as_str().expect("str").to_owned())
        .collect();
    let shown = format!("step {step_c:.3e}");
    assert!(
        lines.iter().any(|l| l.contains(&shown)),
        "HUD lines {lines:?} lack {shown:?}"
    );
    assert!(after["intensity"].as_f64().expect("intensity") > 1.2);

    // F10 (pressed with the HUD on) wrote the scene alone: the same bytes as `nebulon shot`
    // at that pose, intensity and step.
    let f10 = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("nebulon-") && n.ends_with(".png"))
        })
        .expect("F10 wrote nebulon-*.png into the working folder");
    let s2 = shot(
        &[
            format!(
                "--intensity={}",
                after["intensity"].as_f64().expect("intensity")
            ),
            format!(
                "--step={}",
                after["step"].as_f64().expect("step set by PageDown")
            ),
        ],
        "shot2.png",
    );
    let f10_img = image::open(&f10).expect("F10 png").to_rgba8();
    let d = diff(&f10_img, &s2);
    assert!(
        d.max <= 1,
        "F10 screenshot vs nebulon shot: max {} / 255",
        d.max
    );

    // Enter, a name prefix in any case, Enter: the completion is selected.
    let found = json(&out("d.json"));
    assert_eq!(found["selection"], "Cat's Eye Nebula", "{found}");
}
