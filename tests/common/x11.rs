//! A virtual X display (Xvfb) for the window tests, ended with the test however it ends.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Displays already tried by this process: tests of one binary run in parallel threads
/// with one process id, and each must get its own display.
static TRIED: AtomicUsize = AtomicUsize::new(0);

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
    for _ in 0..20 {
        let n = TRIED.fetch_add(1, Ordering::Relaxed);
        let num = 300 + (std::process::id() as usize + n * 11) % 300;
        let socket = format!("/tmp/.X11-unix/X{num}");
        if Path::new(&socket).exists() || Path::new(&format!("/tmp/.X{num}-lock")).exists() {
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
            // The socket may be another server's that won a race for the number: ours is
            // the one still running a moment after it appeared.
            if Path::new(&socket).exists() {
                std::thread::sleep(Duration::from_millis(100));
                if let Ok(None) = guard.0.try_wait() {
                    return (guard, format!(":{num}"));
                }
                last_err = format!("Xvfb :{num} lost the display to another server");
                break;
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
