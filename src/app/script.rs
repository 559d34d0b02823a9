//! Scripted input for the real window (`nebulon fly --script FILE`): the tests drive the
//! window under Xvfb with it, and it makes demos repeatable. Commands run at frame
//! boundaries, one per line, `#` starts a comment:
//!
//! ```text
//! wait 10            # let 10 frames pass
//! wait-loaded        # wait until no volume load is in flight (and at least one is resident)
//! wait-file go.txt   # wait until this file exists (a test driving real X input says
//!                    # "my keys are sent" by creating it)
//! key Shift          # press and release a key (names: a, Shift, Ctrl, PageUp, F10, Enter…)
//! press a            # hold a key …
//! release a          # … and let it go
//! type M2-9          # type text (into the name search)
//! hud off            # hide or show the HUD
//! capture out.png    # save the window's own pixels (the next exact frame: the frame
//!                    # budget's refinement complete); later commands wait for it
//! dump state.json    # the HUD model, camera pose and settings as JSON
//! quit
//! ```

use std::path::{Path, PathBuf};

use winit::keyboard::Key;

use super::input::key_from_name;

#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Wait(u32),
    WaitLoaded,
    WaitFile(PathBuf),
    Key(Key),
    Press(Key),
    Release(Key),
    Type(String),
    Hud(bool),
    Capture(PathBuf),
    Dump(PathBuf),
    Quit,
}

#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("cannot read script: {source}: {path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}:{line}: {message}")]
    Syntax {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

/// A parsed script and where it has got to.
#[derive(Debug)]
pub struct Script {
    commands: Vec<Command>,
    next: usize,
    waiting: u32,
}

impl Script {
    pub fn load(path: &Path) -> Result<Self, ScriptError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScriptError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, ScriptError> {
        let base = path.parent().unwrap_or(Path::new("."));
        let mut commands = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let (word, arg) = line
                .split_once(char::is_whitespace)
                .map_or((line, ""), |(w, a)| (w, a.trim()));
            let err = |message: String| ScriptError::Syntax {
                path: path.to_owned(),
                line: i + 1,
                message,
            };
            let key =
                |arg: &str| key_from_name(arg).ok_or_else(|| err(format!("unknown key {arg:?}")));
            let file = |arg: &str| {
                if arg.is_empty() {
                    Err(err(format!("`{word}` needs a file name")))
                } else {
                    Ok(base.join(arg))
                }
            };
            commands.push(match word {
                "wait" => Command::Wait(
                    arg.parse()
                        .map_err(|_| err(format!("`wait` needs a frame count, got {arg:?}")))?,
                ),
                "wait-loaded" => Command::WaitLoaded,
                "wait-file" => Command::WaitFile(file(arg)?),
                "key" => Command::Key(key(arg)?),
                "press" => Command::Press(key(arg)?),
                "release" => Command::Release(key(arg)?),
                "type" => Command::Type(arg.to_owned()),
                "hud" => match arg {
                    "on" => Command::Hud(true),
                    "off" => Command::Hud(false),
                    _ => return Err(err(format!("`hud` takes on or off, got {arg:?}"))),
                },
                "capture" => Command::Capture(file(arg)?),
                "dump" => Command::Dump(file(arg)?),
                "quit" => Command::Quit,
                other => return Err(err(format!("unknown command {other:?}"))),
            });
        }
        Ok(Self {
            commands,
            next: 0,
            waiting: 0,
        })
    }

    /// The commands due this frame; `loads_idle` says whether `wait-loaded` may pass,
    /// `capture_pending` holds everything until the last capture was taken.
    pub fn due(&mut self, loads_idle: bool, capture_pending: bool) -> Vec<Command> {
        let mut out = Vec::new();
        if capture_pending {
            return out;
        }
        if self.waiting > 0 {
            self.waiting -= 1;
            return out;
        }
        while let Some(c) = self.commands.get(self.next) {
            match c {
                Command::Wait(n) => {
                    self.next += 1;
                    self.waiting = n.saturating_sub(1);
                    if *n > 0 {
                        break;
                    }
                }
                Command::WaitLoaded if !loads_idle => break,
                Command::WaitLoaded => self.next += 1,
                Command::WaitFile(path) if !path.exists() => break,
                Command::WaitFile(_) => self.next += 1,
                // A capture sees this frame's pixels: stop here so keys before it take
                // effect first.
                Command::Capture(_) => {
                    out.push(c.clone());
                    self.next += 1;
                    break;
                }
                _ => {
                    out.push(c.clone());
                    self.next += 1;
                }
            }
        }
        out
    }

    pub fn finished(&self) -> bool {
        self.next >= self.commands.len() && self.waiting == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_paces_commands() {
        let mut s = Script::parse(
            "key Shift\nwait 2\nwait-loaded\ncapture a.png # x\nquit\n",
            Path::new("/t/s.txt"),
        )
        .expect("parses");
        assert_eq!(s.due(true, false).len(), 1, "the key, then the wait starts");
        assert!(s.due(true, false).is_empty(), "second waited frame");
        assert!(s.due(false, false).is_empty(), "loads in flight");
        assert_eq!(
            s.due(true, false),
            vec![Command::Capture(PathBuf::from("/t/a.png"))]
        );
        assert!(s.due(true, true).is_empty(), "the capture is not taken yet");
        assert_eq!(s.due(true, false), vec![Command::Quit]);
        assert!(s.finished());
    }

    #[test]
    fn wait_file_holds_until_the_file_exists() {
        let dir = std::env::temp_dir().join(format!("nebulon-script-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let go = dir.join("go");
        let _ = std::fs::remove_file(&go);
        let mut s = Script::parse("wait-file go\nhud off\n", &dir.join("s.txt")).expect("parses");
        assert!(s.due(true, false).is_empty());
        assert!(s.due(true, false).is_empty(), "still no file");
        std::fs::write(&go, "").expect("touch");
        assert_eq!(s.due(true, false), vec![Command::Hud(false)]);
        assert!(s.finished());
        let e = Script::parse("wait-file\n", Path::new("s.txt")).expect_err("no file");
        assert_eq!(e.to_string(), "s.txt:1: `wait-file` needs a file name");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn errors_name_the_line() {
        let e = Script::parse("wait 1\nkey Hyper\n", Path::new("s.txt")).expect_err("bad key");
        assert_eq!(e.to_string(), "s.txt:2: unknown key \"Hyper\"");
        let e = Script::parse("jump\n", Path::new("s.txt")).expect_err("bad command");
        assert!(e.to_string().starts_with("s.txt:1:"));
    }
}
