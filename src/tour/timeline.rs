//! A tour compiled against a world: every step's start time and start pose, and the
//! settings' fades, so that [`Timeline::at`] evaluates any instant directly.
//!
//! Compiling walks the steps once, carrying the camera from the end of each step into the
//! next; the end pose is computed by the same function that evaluation uses, so the join
//! is exact. Settings live on their own tracks because `set … over` runs in the
//! background, independently of the camera steps.

use glam::DVec3;

use super::{
    Command, Distance, Step, Tour, TourError, TourFrame, TourSettings, TourWarning, TourWorld,
    Velocity,
};
use crate::flight::{self, Flight};
use crate::view::{Camera, Intensity, Method, Step as StepSize};

/// A compiled tour: evaluate it at any time with [`Timeline::at`].
#[derive(Clone, Debug)]
pub struct Timeline {
    start: Camera,
    start_settings: TourSettings,
    /// One per tour step, in order; starts never decrease.
    segments: Vec<Segment>,
    intensity: Vec<Fade>,
    step: Vec<StepChange>,
    method: Vec<(f64, Method)>,
    duration_secs: f64,
    warnings: Vec<TourWarning>,
}

#[derive(Clone, Debug)]
struct Segment {
    start_secs: f64,
    duration_secs: f64,
    motion: Motion,
    selection: Option<String>,
}

/// The camera's motion during one step, from the pose the step starts at.
#[derive(Clone, Debug)]
enum Motion {
    Hold(Camera),
    Flight(Flight),
    Rotate {
        from: Camera,
        axis_view: DVec3,
        angle_rad: f64,
    },
    Orbit {
        from: Camera,
        center_ly: DVec3,
        axis_view: DVec3,
        angle_rad: f64,
    },
    Move {
        from: Camera,
        displacement_ly: DVec3,
    },
}

impl Motion {
    fn pose(&self, local_secs: f64, duration_secs: f64) -> Camera {
        let eased = || flight::smootherstep(flight::progress(local_secs, duration_secs));
        match self {
            Motion::Hold(camera) => *camera,
            Motion::Flight(f) => f.pose(local_secs),
            Motion::Rotate {
                from,
                axis_view,
                angle_rad,
            } => flight::rotate(from, *axis_view, angle_rad * eased()),
            Motion::Orbit {
                from,
                center_ly,
                axis_view,
                angle_rad,
            } => flight::orbit(from, *center_ly, *axis_view, angle_rad * eased()),
            Motion::Move {
                from,
                displacement_ly,
            } => Camera {
                position_ly: from.position_ly + *displacement_ly * eased(),
                ..*from
            },
        }
    }
}

/// A geometric fade of a positive value.
#[derive(Clone, Copy, Debug)]
struct Fade {
    start_secs: f64,
    duration_secs: f64,
    from: f32,
    to: f32,
}

impl Fade {
    fn value(&self, t_secs: f64) -> f32 {
        let s = flight::progress(t_secs - self.start_secs, self.duration_secs);
        if s >= 1.0 {
            return self.to;
        }
        if s <= 0.0 {
            return self.from;
        }
        let e = flight::smootherstep(s);
        let (from, to) = (f64::from(self.from), f64::from(self.to));
        (from.ln() + (to.ln() - from.ln()) * e).exp() as f32
    }
}

/// A change of the step: a fade when both ends are numbers, otherwise a jump.
#[derive(Clone, Copy, Debug)]
struct StepChange {
    start_secs: f64,
    duration_secs: f64,
    from: Option<f32>,
    to: Option<f32>,
}

impl StepChange {
    fn value(&self, t_secs: f64) -> Option<f32> {
        match (self.from, self.to) {
            (Some(from), Some(to)) => Some(
                Fade {
                    start_secs: self.start_secs,
                    duration_secs: self.duration_secs,
                    from,
                    to,
                }
                .value(t_secs),
            ),
            _ => self.to,
        }
    }
}

/// The last entry of `track` that has started by `t_secs`.
fn latest<T>(track: &[T], t_secs: f64, start: impl Fn(&T) -> f64) -> Option<&T> {
    let n = track.partition_point(|x| start(x) <= t_secs);
    n.checked_sub(1).map(|i| &track[i])
}

/// What is selected while compiling.
enum Selection {
    None,
    /// A `select` whose name was not found: already reported, so the commands that need
    /// it are skipped quietly instead of each adding an error.
    Unknown,
    Known {
        name: String,
        center_ly: DVec3,
        radius_ly: f64,
    },
}

impl Timeline {
    /// Compiles `tour` against `world`. `start`: the camera when the tour begins;
    /// `start_settings`: the settings then (clamped into their ranges). Unknown names and
    /// commands that need a selection before any `select` are errors, all reported,
    /// located at the name or the command.
    pub fn compile(
        tour: &Tour,
        world: &dyn TourWorld,
        start: Camera,
        start_settings: TourSettings,
    ) -> Result<Timeline, Vec<TourError>> {
        let start_settings = TourSettings {
            intensity: Intensity::clamped(start_settings.intensity, 1.0).get(),
            step: start_settings
                .step
                .map(|s| StepSize::clamped(s, StepSize::MAX).get()),
            method: start_settings.method,
        };
        let mut compiler = Compiler {
            world,
            path: tour.path(),
            timeline: Timeline {
                start,
                start_settings,
                segments: Vec::with_capacity(tour.steps().len()),
                intensity: Vec::new(),
                step: Vec::new(),
                method: Vec::new(),
                duration_secs: 0.0,
                warnings: Vec::new(),
            },
            errors: Vec::new(),
            selection: Selection::None,
            camera: start,
            t: 0.0,
        };
        for step in tour.steps() {
            compiler.step(step);
        }
        let Compiler {
            mut timeline,
            errors,
            t,
            ..
        } = compiler;
        if !errors.is_empty() {
            return Err(errors);
        }
        let fades_end = timeline
            .intensity
            .iter()
            .map(|f| f.start_secs + f.duration_secs)
            .chain(timeline.step.iter().map(|s| s.start_secs + s.duration_secs))
            .fold(0.0, f64::max);
        timeline.duration_secs = t.max(fades_end);
        Ok(timeline)
    }

    /// From the start of the first step to the end of the last step or fade.
    pub fn duration_secs(&self) -> f64 {
        self.duration_secs
    }

    /// The tour at `t_secs` (clamped to [0, duration]; NaN counts as 0). A pure function:
    /// the same `t` always gives the same frame, whatever was evaluated before.
    pub fn at(&self, t_secs: f64) -> TourFrame {
        let t = if t_secs.is_nan() {
            0.0
        } else {
            t_secs.clamp(0.0, self.duration_secs)
        };
        let n = self.segments.partition_point(|s| s.start_secs <= t);
        let (camera, selection, step_index) = match n.checked_sub(1) {
            Some(i) => {
                let s = &self.segments[i];
                (
                    s.motion.pose(t - s.start_secs, s.duration_secs),
                    s.selection.clone(),
                    i,
                )
            }
            None => (self.start, None, 0),
        };
        TourFrame {
            camera,
            settings: TourSettings {
                intensity: self.intensity_at(t),
                step: self.step_at(t),
                method: latest(&self.method, t, |m| m.0)
                    .map_or(self.start_settings.method, |m| m.1),
            },
            selection,
            step_index,
        }
    }

    /// How many frames a movie of the tour at `fps` has: frame `i` is `at(i / fps)`, from
    /// `t = 0` to the last frame at or before the end (at least one frame).
    pub fn frame_count(&self, fps: f64) -> usize {
        if fps.is_finite() && fps > 0.0 {
            // The epsilon keeps a frame that lands on the end (10 s at 30 fps) from being
            // lost to rounding in `duration · fps`.
            (self.duration_secs * fps + 1e-9).floor() as usize + 1
        } else {
            1
        }
    }

    /// The pose the tour ends at.
    pub fn end_camera(&self) -> Camera {
        self.at(self.duration_secs).camera
    }

    /// (start, end) in seconds of step `index` of the tour; `None` past the last step.
    pub fn step_span(&self, index: usize) -> Option<(f64, f64)> {
        self.segments
            .get(index)
            .map(|s| (s.start_secs, s.start_secs + s.duration_secs))
    }

    /// Warnings found while compiling (a step fade that had to jump); the caller shows
    /// them, together with [`Tour::warnings`].
    pub fn warnings(&self) -> &[TourWarning] {
        &self.warnings
    }

    fn intensity_at(&self, t_secs: f64) -> f32 {
        latest(&self.intensity, t_secs, |f| f.start_secs)
            .map_or(self.start_settings.intensity, |f| f.value(t_secs))
    }

    fn step_at(&self, t_secs: f64) -> Option<f32> {
        latest(&self.step, t_secs, |s| s.start_secs)
            .map_or(self.start_settings.step, |s| s.value(t_secs))
    }
}

/// The state of a compilation as it walks the steps: where the camera will be and what is
/// selected when the next step starts.
struct Compiler<'a> {
    world: &'a dyn TourWorld,
    path: &'a std::path::Path,
    timeline: Timeline,
    errors: Vec<TourError>,
    selection: Selection,
    camera: Camera,
    t: f64,
}

impl Compiler<'_> {
    /// Appends `step`'s segment and moves the clock and the camera to its end.
    fn step(&mut self, step: &Step) {
        let motion = self.motion(step);
        let duration_secs = step.command.duration_secs();
        self.camera = motion.pose(duration_secs, duration_secs);
        self.timeline.segments.push(Segment {
            start_secs: self.t,
            duration_secs,
            motion,
            selection: match &self.selection {
                Selection::Known { name, .. } => Some(name.clone()),
                _ => None,
            },
        });
        self.t += duration_secs;
    }

    /// The selection's centre and radius; an error when nothing was selected yet (an
    /// unknown name was reported where it was selected).
    fn selected(&mut self, step: &Step) -> Option<(DVec3, f64)> {
        match &self.selection {
            Selection::Known {
                center_ly,
                radius_ly,
                ..
            } => Some((*center_ly, *radius_ly)),
            Selection::Unknown => None,
            Selection::None => {
                self.errors.push(TourError::NoSelection {
                    path: self.path.to_path_buf(),
                    line: step.line,
                    col: step.col,
                    command: step.command.name().to_owned(),
                });
                None
            }
        }
    }

    fn motion(&mut self, step: &Step) -> Motion {
        let camera = self.camera;
        let hold = Motion::Hold(camera);
        match &step.command {
            Command::Select { name, col } => {
                self.selection = match self.world.lookup(name) {
                    Some((center_ly, radius_ly)) => Selection::Known {
                        name: name.clone(),
                        center_ly,
                        radius_ly,
                    },
                    None => {
                        self.errors.push(TourError::UnknownObject {
                            path: self.path.to_path_buf(),
                            line: step.line,
                            col: *col,
                            name: name.clone(),
                        });
                        Selection::Unknown
                    }
                };
                hold
            }
            Command::Goto {
                distance,
                duration_secs,
            } => match self.selected(step) {
                Some((center, radius)) => {
                    let d = match distance {
                        None => {
                            flight::goto_distance((camera.position_ly - center).length(), radius)
                        }
                        Some(Distance::Ly(d)) => *d,
                        Some(Distance::Radii(k)) => k * radius,
                    };
                    Motion::Flight(Flight::goto(&camera, center, d, *duration_secs))
                }
                None => hold,
            },
            Command::Center { duration_secs } => match self.selected(step) {
                Some((center, _)) => {
                    Motion::Flight(Flight::center(&camera, center, *duration_secs))
                }
                None => hold,
            },
            Command::Rotate {
                axis_view,
                angle_rad,
                ..
            } => Motion::Rotate {
                from: camera,
                axis_view: *axis_view,
                angle_rad: *angle_rad,
            },
            Command::Orbit {
                axis_view,
                angle_rad,
                ..
            } => match self.selected(step) {
                Some((center_ly, _)) => Motion::Orbit {
                    from: camera,
                    center_ly,
                    axis_view: *axis_view,
                    angle_rad: *angle_rad,
                },
                None => hold,
            },
            Command::Move {
                velocity,
                duration_secs,
            } => {
                let velocity_view = match velocity {
                    Velocity::LyPerSec(v) => Some(*v),
                    Velocity::RadiiPerSec(v) => self.selected(step).map(|(_, radius)| *v * radius),
                };
                match velocity_view {
                    Some(v) => Motion::Move {
                        from: camera,
                        displacement_ly: camera.orientation * (v * *duration_secs),
                    },
                    None => hold,
                }
            }
            Command::SetIntensity { .. } | Command::SetStep { .. } | Command::SetMethod { .. } => {
                self.setting(step);
                hold
            }
            Command::Wait { .. } => hold,
        }
    }

    /// A `set` command: a fade (or a jump) of a render setting, starting now.
    fn setting(&mut self, step: &Step) {
        let (t, timeline) = (self.t, &mut self.timeline);
        match &step.command {
            Command::SetIntensity {
                intensity,
                over_secs,
            } => {
                let from = timeline.intensity_at(t);
                timeline.intensity.push(Fade {
                    start_secs: t,
                    duration_secs: *over_secs,
                    from,
                    to: *intensity,
                });
            }
            Command::SetStep {
                step: to,
                over_secs,
            } => {
                let from = timeline.step_at(t);
                if *over_secs > 0.0 && (from.is_none() || to.is_none()) {
                    timeline.warnings.push(TourWarning {
                        path: self.path.to_path_buf(),
                        line: step.line,
                        col: step.col,
                        message: "the step jumps instead of changing `over` time: \
                                  each volume's default step (`auto`) is a different \
                                  value, so there is no single value to fade from or to"
                            .to_owned(),
                    });
                }
                timeline.step.push(StepChange {
                    start_secs: t,
                    duration_secs: *over_secs,
                    from,
                    to: *to,
                });
            }
            Command::SetMethod { method } => timeline.method.push((t, *method)),
            _ => {}
        }
    }
}
