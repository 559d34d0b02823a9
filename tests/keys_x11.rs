//! Issue 11: the viewer driven by real X key events, as a user drives it. Xvfb with a
//! window manager (openbox), the built `nebulon` started with a fresh HOME, `xdotool key`
//! taps (each press and release back to back, far shorter than a lavapipe frame), then
//! Alt+F4 through the window manager; what the taps did is read back from the settings file
//! the viewer saves on close. The window test (`tests/window.rs`) drives the app through its
//! script path, which never goes through winit's keyboard events, so it cannot see this.

mod common;

use std::io::{BufRead as _, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use common::x11::{Guard, start_xvfb};

/// Runs `xdotool ARGS` on `display`; its stdout, or why it failed.
fn xdotool(display: &str, args: &[&str], secs: u64) -> Result<String, String> {
    let mut child = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", display)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| {
            panic!("cannot start xdotool ({e}); install it: apt-get install xdotool")
        });
    let t = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait for xdotool") {
            let out = child.wait_with_output().expect("xdotool output");
            let text = String::from_utf8_lossy(&out.stdout).trim().to_owned();
            return if status.success() {
                Ok(text)
            } else {
                Err(format!(
                    "xdotool {args:?}: {status}: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                ))
            };
        }
        if t.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("xdotool {args:?} did not finish within {secs} s"));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Polls `ok` every 100 ms for up to `secs`.
fn wait_until(secs: u64, what: &str, mut ok: impl FnMut() -> bool) {
    let t = Instant::now();
    while !ok() {
        assert!(
            t.elapsed() < Duration::from_secs(secs),
            "{what}: not within {secs} s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Collects the viewer's log lines; `wait_for` blocks until one contains `needle`.
struct Log {
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Log {
    fn wait_for(&mut self, needle: &str, secs: u64) {
        let deadline = Instant::now() + Duration::from_secs(secs);
        while !self.seen.iter().any(|l| l.contains(needle)) {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => self.seen.push(line),
                Err(_) => panic!(
                    "the viewer did not log {needle:?} within {secs} s; its log:\n{}",
                    self.seen.join("\n")
                ),
            }
        }
    }
}

fn find_file(dir: &Path, name: &str) -> Option<PathBuf> {
    for entry in std::fs::read_dir(dir).ok()?.flatten() {
        let p = entry.path();
        if p.is_dir() {
            if let Some(found) = find_file(&p, name) {
                return Some(found);
            }
        } else if p.file_name().and_then(|n| n.to_str()) == Some(name) {
            return Some(p);
        }
    }
    None
}

#[test]
fn issue_11_quick_key_taps_through_x_each_count_once() {
    let dir = std::env::temp_dir().join(format!("nebulon-keys-x11-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let home = dir.join("home");
    std::fs::create_dir_all(&home).expect("temp HOME");

    let (_xvfb, display) = start_xvfb();
    let _wm = Guard(
        Command::new("openbox")
            .env("DISPLAY", &display)
            .env("HOME", &home)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| {
                panic!("cannot start openbox ({e}); install it: apt-get install openbox")
            }),
    );
    // The window manager is up once it answers EWMH queries.
    wait_until(20, "openbox running", || {
        xdotool(&display, &["get_desktop"], 5).is_ok()
    });

    // A new user's start: a fresh HOME (no settings, no cache), the bundled demo. A small
    // window and demo volumes keep lavapipe's frames and the volume generation short.
    let mut viewer = Command::new(env!("CARGO_BIN_EXE_nebulon"));
    viewer
        .args(["fly", "--size", "320x240", "--demo-size", "32"])
        .current_dir(&dir)
        .env("DISPLAY", &display)
        .env("HOME", &home)
        .env("RUST_LOG", "info,wgpu=warn,naga=warn")
        .env_remove("XDG_CONFIG_HOME")
        .env_remove("XDG_CACHE_HOME")
        .env_remove("NEBULON_CONFIG_DIR")
        .env_remove("NEBULON_CACHE_DIR")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let mut child = viewer.spawn().expect("start nebulon");
    let stderr = child.stderr.take().expect("piped stderr");
    let mut viewer = Guard(child);
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut log = Log {
        lines: rx,
        seen: Vec::new(),
    };

    let window = xdotool(&display, &["search", "--sync", "--name", "^Nebulon$"], 120)
        .expect("the viewer's window maps");
    let window = window.lines().next().expect("a window id").to_owned();
    xdotool(&display, &["windowactivate", "--sync", &window], 20).expect("activate");
    wait_until(20, "the viewer's window has the focus", || {
        xdotool(&display, &["getwindowfocus"], 5).is_ok_and(|w| w == window)
    });
    // The step PageDown divides is the loaded volume's own, so tap once it is resident.
    log.wait_for("volume of M2-9 resident", 180);
    // A frame or two after the load, on a slow CPU adapter.
    std::thread::sleep(Duration::from_secs(2));

    // Six taps of Shift, three of PageDown: `xdotool key` presses and releases each key
    // back to back, 12 ms apart.
    xdotool(
        &display,
        &["key", "shift", "shift", "shift", "shift", "shift", "shift"],
        20,
    )
    .expect("Shift taps");
    xdotool(&display, &["key", "Next", "Next", "Next"], 20).expect("PageDown taps");
    std::thread::sleep(Duration::from_secs(2));

    // Alt+F4 is the window manager's: it asks the window to close, and the viewer saves.
    xdotool(&display, &["key", "alt+F4"], 20).expect("Alt+F4");
    let t = Instant::now();
    let status = loop {
        if let Some(s) = viewer.0.try_wait().expect("wait for the viewer") {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "Alt+F4 did not close the viewer; its log:\n{}",
            log.seen.join("\n")
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    while let Ok(line) = log.lines.try_recv() {
        log.seen.push(line);
    }
    assert!(
        status.success(),
        "the viewer exited with {status}; its log:\n{}",
        log.seen.join("\n")
    );

    let settings = find_file(&home, "settings.toml")
        .unwrap_or_else(|| panic!("the viewer saved no settings.toml under {}", home.display()));
    let text = std::fs::read_to_string(&settings).expect("read settings");
    let saved: toml::Value = toml::from_str(&text).expect("settings are TOML");
    let get = |v: Option<&toml::Value>| -> f64 {
        v.and_then(|v| v.as_float())
            .unwrap_or_else(|| panic!("settings lack a number: {text}"))
    };
    // The bundled catalog starts M2-9 at `Intensity 5`; each Shift multiplies by 1.25.
    let intensity = get(saved.get("intensity").and_then(|t| t.get("M2-9")));
    let want = 5.0 * 1.25f64.powi(6);
    assert!(
        (intensity - want).abs() < 1e-4 * want,
        "intensity {intensity}, expected 5·1.25⁶ = {want} (six Shift taps); settings:\n{text}"
    );
    // The default step is one sample per voxel, 1/32 for a 32-voxel volume, capped at the
    // documented maximum 1e-2 (SPEC: step range [1e-4, 1e-2]); each PageDown divides by 1.25.
    let step = get(saved.get("step"));
    let want = 0.01 / 1.25f64.powi(3);
    assert!(
        (step - want).abs() < 1e-4 * want,
        "step {step}, expected 0.01/1.25³ = {want} (three PageDown taps); settings:\n{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
