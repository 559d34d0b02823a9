//! Command-line tools end quietly when the reader of their output goes away
//! (`nebulon catalog check FILE 2>&1 | head -1`). Rust ignores SIGPIPE, so a write to a
//! closed pipe fails instead, and `println!`/`eprintln!` panic on that failure (exit 101,
//! "failed printing to stderr"). The usual Unix behaviour is restored for the tools: the
//! kernel ends the process on the first such write (exit status 141 in a shell), for stdout
//! and for log output alike. The window keeps ignoring SIGPIPE: a viewer must not vanish
//! because the terminal it was started from closed; its log lines are then dropped
//! (`env_logger` ignores write errors).

/// Lets a write to a closed pipe end the process, as it does for other command-line tools.
pub fn end_on_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: called from `main` before any thread is spawned; SIG_DFL is the
    // default disposition, so no handler code runs in signal context.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
