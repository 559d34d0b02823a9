//! A virtual X display (Xvfb) for the window tests, ended with the test however it ends.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A child process killed (and reaped) when the test ends, however it ends.
pub struct Guard(pub Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A virtual X display on a free number; the guard ends it.
pub fn start_xvfb() -> (Guard, String) {
    let mut last_err = String::new();
    for n in 0..20 {
        let num = 300 + (std::process::id() as usize + n * 11) % 300;
        let socket = format!("/tmp/.X11-unix/X{num}");
        if Path::new(&socket).exists() {
            continue;
        }
        let child = Command::new("Xvfb")
            .args([
                &format!(":{num}"),
                "-screen",
                "0",
                "800x600x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| {
                panic!("cannot start Xvfb ({e}); install it: apt-get install xvfb")
            });
        let mut guard = Guard(child);
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(10) {
            if Path::new(&socket).exists() {
                return (guard, format!(":{num}"));
            }
            if let Ok(Some(status)) = guard.0.try_wait() {
                last_err = format!("Xvfb :{num} exited with {status}");
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    panic!("could not start Xvfb: {last_err}");
}
