//! Camera tours: scripted fly-throughs made of timed `select`, `goto`, `center`, `rotate`,
//! `orbit`, `move`, `set` and `wait` steps, like Celestia's CEL scripts and the camera
//! flights that the thesis's outlook (ch. 7) builds from goto, rotate and move commands,
//! each with a duration.
//!
//! A tour is parsed once ([`Tour::parse`], [`Tour::load`]; the lexer and parser live in
//! `parse`), then compiled against a world of named objects ([`Timeline::compile`]; the
//! evaluation lives in `timeline`). The compiled [`Timeline`] knows the start pose of every
//! step, so any time is evaluated directly with [`Timeline::at`]: there is no integration
//! of frame times, and frame `i` of a movie (`t = i / fps`) is a pure function of the tour,
//! the same pose a still taken at that time would get. Each step's motion is a
//! [`crate::flight`] function eased with smootherstep, so every step starts and ends at
//! rest and steps join without a jump or a jerk.
//!
//! # The format
//!
//! UTF-8 text, one command per line. Blank lines are fine; `#` starts a comment that runs
//! to the end of the line (outside a name).
//! - Commands, keywords and units are words, matched case-insensitively.
//! - Object names are in double quotes (`\"` and `\\` escape a quote and a backslash) and
//!   are matched case-insensitively against the catalogs' names and aliases.
//! - Numbers are decimal (`12`, `-0.5`, `.25`, `2.5e3`). A unit may follow, with or without
//!   a space (`5s`, `5 s`): distances in `ly` (the default) or `radii` of the selection;
//!   times in `s` (the default); angles in `deg` (the default) or `rad`; velocities in
//!   `ly/s` (the default) or `radii/s`.
//! - A command's options (`distance …`, `duration …`, `axis …`) come in any order.
//! - Axes and velocities are in the camera frame as it is when the step starts: x right,
//!   y up, z towards the viewer (the camera looks down −z). Rotations follow the right-hand
//!   rule: `rotate axis 0 1 0 angle 90` turns the view to the left.
//!
//! | command | what it does | time it takes |
//! |---|---|---|
//! | `select "NAME"` | selects an object for the commands that follow | 0 |
//! | `goto [distance D] [duration T]` | flies to `D` from the selection's centre, on the line from the centre towards the camera, ending looking at it. Default `D`: Celestia's `G` (5 radii from further than 50 radii, else 10× closer, never below 1.01 radii); default `T`: 5 s | `T` |
//! | `center [duration T]` | turns in place to look at the selection (Celestia's `C`); default `T`: 0.5 s | `T` |
//! | `rotate axis X Y Z angle A duration T` | turns the camera in place about an axis of its own frame | `T` |
//! | `orbit axis X Y Z angle A duration T` | orbits the selection's centre about an axis of the camera frame; the view turns with it, so the selection stays put on screen | `T` |
//! | `move velocity VX VY VZ duration T` | moves by `V·T` in the camera frame: `V` is the mean velocity, eased so the speed starts and ends at zero (peak 1.875 `V`) | `T` |
//! | `set intensity I [over T]` | the emission intensity, a factor on each nebula's own (its catalog `Intensity` or the value tuned in the window), clamped to [1e-3, 1e3] | 0 |
//! | `set step S [over T]` | the raymarch step in box units, clamped to [1e-4, 1e-2]; `set step auto` returns to each volume's own default | 0 |
//! | `set method NAME` | the integration method: `riemann`, `riemann-last`, `midpoint` or `exact` | 0 |
//! | `wait T` | holds the pose | `T` |
//!
//! `set intensity` and `set step` with `over T` change the value geometrically (smootherstep
//! eased) over `T` seconds **in the background**: the next command starts at once, so a
//! fade can run during a flight; follow it with `wait T` to watch it instead. A later `set`
//! of the same value takes over from wherever the earlier one had got to. A tour lasts
//! until its last step and its last fade have ended. Values outside their range are
//! clamped with a located warning ([`Tour::warnings`]).
//!
//! Mistakes are reported all at once, each as `path:line:col: message` (columns count
//! characters from 1); names unknown to the world are reported by [`Timeline::compile`].
//!
//! ## Example
//!
//! ```text
//! # A look at the Cat's Eye, then on to NGC 6826.
//! set intensity 1
//! set method exact
//! select "Cat's Eye Nebula"
//! goto duration 8                    # Celestia's distance: 5 radii from afar
//! wait 2
//! goto distance 2.6 radii duration 4
//! orbit axis 0 1 0 angle 360 duration 20
//! set intensity 4 over 3             # brightens while the next steps run
//! rotate axis 1 0 0 angle -10deg duration 2
//! move velocity 0 0 -0.05 duration 4 # 0.2 ly forwards
//! center
//! set step 0.002
//! wait 3s
//! select "NGC 6826"
//! goto distance 12 radii duration 10
//! set step auto
//! wait 2
//! ```

mod parse;
mod timeline;

use std::fmt;
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::view::{Intensity, Method};

pub use timeline::Timeline;

/// What a tour needs to know about the universe.
pub trait TourWorld {
    /// (centre in ly, radius in ly) of an object by name, case-insensitive.
    fn lookup(&self, name: &str) -> Option<(DVec3, f64)>;
}

/// Any lookup function is a world: `&|name: &str| catalog.find(name).map(…)`.
impl<F: Fn(&str) -> Option<(DVec3, f64)>> TourWorld for F {
    fn lookup(&self, name: &str) -> Option<(DVec3, f64)> {
        self(name)
    }
}

/// Everything that can be wrong with a tour. Each message starts `path:line:col:`
/// (a file that cannot be read: `path:`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TourError {
    /// The text does not follow the format.
    #[error("{}:{line}:{col}: {message}", path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        col: usize,
        message: String,
    },
    /// `select` names an object the world does not have.
    #[error("{}:{line}:{col}: no object named \"{name}\" in the loaded catalogs", path.display())]
    UnknownObject {
        path: PathBuf,
        line: usize,
        col: usize,
        name: String,
    },
    /// A command that needs a selection comes before any `select`.
    #[error(
        "{}:{line}:{col}: `{command}` needs a selection; put `select \"NAME\"` before it",
        path.display()
    )]
    NoSelection {
        path: PathBuf,
        line: usize,
        col: usize,
        command: String,
    },
    /// The file could not be read.
    #[error("{}: cannot read the tour: {message}", path.display())]
    Read { path: PathBuf, message: String },
}

impl TourError {
    pub fn path(&self) -> &Path {
        match self {
            TourError::Syntax { path, .. }
            | TourError::UnknownObject { path, .. }
            | TourError::NoSelection { path, .. }
            | TourError::Read { path, .. } => path,
        }
    }

    /// (line, column), both from 1; `None` for a file that could not be read.
    pub fn location(&self) -> Option<(usize, usize)> {
        match self {
            TourError::Syntax { line, col, .. }
            | TourError::UnknownObject { line, col, .. }
            | TourError::NoSelection { line, col, .. } => Some((*line, *col)),
            TourError::Read { .. } => None,
        }
    }
}

/// Something in a tour that was accepted but changed or may surprise: a clamped value, a
/// fade that has to jump. Shown as `path:line:col: warning: message`.
#[derive(Clone, Debug, PartialEq)]
pub struct TourWarning {
    pub path: PathBuf,
    pub line: usize,
    pub col: usize,
    pub message: String,
}

impl fmt::Display for TourWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: warning: {}",
            self.path.display(),
            self.line,
            self.col,
            self.message
        )
    }
}

/// A distance as written in a tour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distance {
    Ly(f64),
    /// In radii of the selection.
    Radii(f64),
}

/// A `move` velocity as written, in the camera frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Velocity {
    LyPerSec(DVec3),
    /// In radii of the selection per second.
    RadiiPerSec(DVec3),
}

/// One parsed command. Angles are in radians, times in seconds, whatever units were
/// written; intensity and step are already clamped.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Select {
        name: String,
        /// Column of the name, for errors found when it is looked up.
        col: usize,
    },
    Goto {
        distance: Option<Distance>,
        duration_secs: f64,
    },
    Center {
        duration_secs: f64,
    },
    Rotate {
        axis_view: DVec3,
        angle_rad: f64,
        duration_secs: f64,
    },
    Orbit {
        axis_view: DVec3,
        angle_rad: f64,
        duration_secs: f64,
    },
    Move {
        velocity: Velocity,
        duration_secs: f64,
    },
    SetIntensity {
        intensity: f32,
        over_secs: f64,
    },
    /// `None`: each volume's own default step.
    SetStep {
        step: Option<f32>,
        over_secs: f64,
    },
    SetMethod {
        method: Method,
    },
    Wait {
        duration_secs: f64,
    },
}

impl Command {
    /// The command's word in the format.
    pub fn name(&self) -> &'static str {
        match self {
            Command::Select { .. } => "select",
            Command::Goto { .. } => "goto",
            Command::Center { .. } => "center",
            Command::Rotate { .. } => "rotate",
            Command::Orbit { .. } => "orbit",
            Command::Move { .. } => "move",
            Command::SetIntensity { .. } => "set intensity",
            Command::SetStep { .. } => "set step",
            Command::SetMethod { .. } => "set method",
            Command::Wait { .. } => "wait",
        }
    }

    /// How long the step holds up the commands after it. `set … over T` runs in the
    /// background, so it takes no time here.
    pub fn duration_secs(&self) -> f64 {
        match self {
            Command::Goto { duration_secs, .. }
            | Command::Center { duration_secs }
            | Command::Rotate { duration_secs, .. }
            | Command::Orbit { duration_secs, .. }
            | Command::Move { duration_secs, .. }
            | Command::Wait { duration_secs } => *duration_secs,
            Command::Select { .. }
            | Command::SetIntensity { .. }
            | Command::SetStep { .. }
            | Command::SetMethod { .. } => 0.0,
        }
    }
}

/// A command and where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub line: usize,
    /// Column of the command word.
    pub col: usize,
    pub command: Command,
}

/// A parsed tour: its steps in order, not yet tied to any universe.
#[derive(Clone, Debug, PartialEq)]
pub struct Tour {
    path: PathBuf,
    steps: Vec<Step>,
    warnings: Vec<TourWarning>,
}

impl Tour {
    /// Parses a tour. `path` is only used in messages. All mistakes of the text are
    /// returned, in order, not just the first.
    pub fn parse(text: &str, path: &Path) -> Result<Tour, Vec<TourError>> {
        let parsed = parse::parse(text);
        if !parsed.errors.is_empty() {
            return Err(parsed
                .errors
                .into_iter()
                .map(|p| TourError::Syntax {
                    path: path.to_path_buf(),
                    line: p.line,
                    col: p.col,
                    message: p.message,
                })
                .collect());
        }
        Ok(Tour {
            path: path.to_path_buf(),
            warnings: parsed
                .warnings
                .into_iter()
                .map(|p| TourWarning {
                    path: path.to_path_buf(),
                    line: p.line,
                    col: p.col,
                    message: p.message,
                })
                .collect(),
            steps: parsed.steps,
        })
    }

    /// Reads and parses a tour file.
    pub fn load(path: &Path) -> Result<Tour, Vec<TourError>> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            vec![TourError::Read {
                path: path.to_path_buf(),
                message: e.to_string(),
            }]
        })?;
        Self::parse(&text, path)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn steps(&self) -> &[Step] {
        &self.steps
    }

    /// Values that were clamped into range; the caller shows them (they are not logged
    /// here, so that each is reported once).
    pub fn warnings(&self) -> &[TourWarning] {
        &self.warnings
    }
}

/// The render settings a tour controls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TourSettings {
    pub intensity: f32,
    /// `None`: each volume's default step (SPEC §3).
    pub step: Option<f32>,
    pub method: Method,
}

impl TourSettings {
    /// The raymarch settings of a nebula whose own intensity (catalog `Intensity` or the
    /// value tuned in the window) is `own_intensity`: the tour's intensity is a factor on it.
    pub fn render_settings(&self, own_intensity: f32) -> crate::view::RenderSettings {
        crate::view::RenderSettings {
            step: self.step,
            intensity: Intensity::clamped(own_intensity * self.intensity, 1.0).get(),
            method: self.method,
            ..crate::view::RenderSettings::default()
        }
    }
}

impl Default for TourSettings {
    fn default() -> Self {
        Self {
            intensity: 1.0,
            step: None,
            method: Method::default(),
        }
    }
}

/// Everything a renderer needs at one instant of a tour.
#[derive(Clone, Debug, PartialEq)]
pub struct TourFrame {
    pub camera: crate::view::Camera,
    pub settings: TourSettings,
    /// The selected object's name as the tour wrote it.
    pub selection: Option<String>,
    /// Index into [`Tour::steps`] of the step running at this time (the last one that
    /// has started; 0 for an empty tour).
    pub step_index: usize,
}
