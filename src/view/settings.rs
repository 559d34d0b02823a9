//! What a user tunes about a view, with no device in sight: the integration method, the
//! intensity and the step (each a type that owns its range, SPEC §3), the pass mode and the
//! raymarch settings that bundle them. Tours, settings files, the command line and the
//! window all name these; the raymarcher turns them into uniforms.

use std::fmt;

use clap::ValueEnum;

/// Parses a [`ValueEnum`] by name, case-insensitively, with a message that lists the names.
pub fn parse_named<T: ValueEnum>(s: &str, what: &str) -> Result<T, String> {
    T::from_str(s, true).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value().map(|p| p.get_name().to_owned()))
            .collect();
        format!("unknown {what} {s:?}; expected one of {}", names.join(", "))
    })
}

/// A scalar that only exists inside its range (SPEC §3). Input is parsed into one once, at
/// the boundary (command line, catalog, tour, settings file); everything after it holds a
/// value in range, so nothing downstream clamps again.
macro_rules! bounded {
    ($(#[$doc:meta])* $name:ident, $what:literal, $min:expr, $max:expr, $range:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
        pub struct $name(f32);

        impl $name {
            pub const MIN: f32 = $min;
            pub const MAX: f32 = $max;
            /// The range as users read it in messages.
            pub const RANGE: &'static str = $range;

            /// `v` if it is a finite value inside the range.
            pub fn new(v: f32) -> Result<Self, String> {
                if v.is_finite() && (Self::MIN..=Self::MAX).contains(&v) {
                    Ok(Self(v))
                } else {
                    Err(format!("{} {v} is outside {}", $what, Self::RANGE))
                }
            }

            /// `v` brought into the range; a non-finite value becomes `fallback`.
            pub fn clamped(v: f32, fallback: f32) -> Self {
                let v = if v.is_finite() { v } else { fallback };
                Self(v.clamp(Self::MIN, Self::MAX))
            }

            /// `v` brought into the range, with the warning to report when it was not in it
            /// (`what` names the value as the user wrote it). Non-finite becomes `fallback`.
            pub fn clamped_warning(v: f64, what: &str, fallback: f32) -> (Self, Option<String>) {
                let got = Self::clamped(v as f32, fallback);
                let inside = v.is_finite() && (f64::from(Self::MIN)..=f64::from(Self::MAX)).contains(&v);
                let warning = (!inside)
                    .then(|| format!("{what} {v} is outside {}; using {}", Self::RANGE, got.0));
                (got, warning)
            }

            pub fn get(self) -> f32 {
                self.0
            }

            /// This value times `factor`, kept in range (the window's tuning keys).
            pub fn scaled(self, factor: f32) -> Self {
                Self::clamped(self.0 * factor, self.0)
            }
        }

        $crate::ranged_value_text!($name, f32, $what);
    };
}

/// `FromStr` (a number, then the type's own range check `Self::new`) and `Display` for a
/// newtype that owns its range: the settings' `Step` and `Intensity`, and the command line's
/// ranged flags (`cli/values.rs`), which clap parses through `FromStr`.
#[macro_export]
macro_rules! ranged_value_text {
    ($name:ident, $t:ty, $what:expr) => {
        impl ::std::str::FromStr for $name {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                let v: $t = s
                    .trim()
                    .parse()
                    .map_err(|_| format!("expected a number for the {}, found {s:?}", $what))?;
                Self::new(v)
            }
        }

        impl ::std::fmt::Display for $name {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                self.0.fmt(f)
            }
        }
    };
}

bounded!(
    /// A nebula's intensity: the factor on its emission integral (SPEC §3).
    Intensity,
    "intensity",
    1e-3,
    1e3,
    "[1e-3, 1e3]"
);
bounded!(
    /// The raymarch step Δ in path units (SPEC §3, the thesis's range).
    Step,
    "step",
    1e-4,
    1e-2,
    "[1e-4, 1e-2]"
);

impl Step {
    /// The default step for a volume: one sample per voxel along the longest axis.
    pub fn default_for(dims: [u32; 3]) -> Self {
        let max = dims.into_iter().max().unwrap_or(1).max(1) as f32;
        Self::clamped(1.0 / max, Self::MAX)
    }
}

/// Integration methods (SPEC §3), selectable by name with `--method`. A dusty volume
/// (issue 28) marches with the same method: its analogue of each, in the same words, is
/// documented in src/dust/scatter.rs (`exact` there is a two-node Gauss–Legendre rule
/// per step, since with scattering there is no closed form).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
    ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The thesis's Listing 5.3: samples at s0 + kΔ while kΔ < L, each weighted Δ.
    #[default]
    Riemann,
    /// The same samples, the last one weighted by its true (partial) length.
    RiemannLast,
    /// One sample in the middle of each step; the last at the middle of its partial step
    /// (dusty volumes: ⌈L/Δ⌉ equal steps, each sampled at its middle).
    Midpoint,
    /// The exact integral of the trilinear field: cell walk plus two-point Gauss–Legendre per cell
    /// (dusty volumes, which have no closed form: two Gauss–Legendre nodes per midpoint step).
    Exact,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::Riemann,
        Method::RiemannLast,
        Method::Midpoint,
        Method::Exact,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Riemann => "riemann",
            Method::RiemannLast => "riemann-last",
            Method::Midpoint => "midpoint",
            Method::Exact => "exact",
        }
    }

    /// The method that follows this one (the window's method key cycles through them).
    pub fn next(self) -> Method {
        let i = Self::ALL.iter().position(|&m| m == self).unwrap_or(0);
        Self::ALL[(i + 1) % Self::ALL.len()]
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_named(s, "method")
    }
}

/// Which faces of the box to rasterize (SPEC §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, ValueEnum)]
pub enum PassMode {
    /// Front faces from outside, back faces from inside or when the camera touches the box.
    #[default]
    Auto,
    Front,
    Back,
}

impl std::str::FromStr for PassMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_named(s, "pass")
    }
}

/// Which mip level a frame's draws sample (#14).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Lod {
    /// The full-resolution level (or the finest one resident): `nebulon shot`, tours,
    /// benches and the window at rest.
    #[default]
    Full,
    /// The level whose voxels project to about one pixel at the box's near side
    /// (`raymarch::lod::pixel_matched_level`): the window while the camera moves.
    PixelMatched,
}

/// The pass a draw actually uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Pass {
    Front,
    Back,
}

/// The default per-ray cap on loop iterations: steps for the fixed-step methods (skipped
/// ones included), cells for `exact`. At the smallest step a ray along the unit cube's
/// diagonal takes √3·10⁴ ≈ 17,321 steps, and the largest 3D texture (2048³) has at most
/// 6,147 cells along a ray, so the default cap is only reached when a test lowers it. A
/// capped ray returns the integral of the part it walked.
pub const DEFAULT_MAX_SAMPLES: u32 = 1 << 15;

/// User-tunable raymarch settings. `step` and `intensity` stay plain numbers so settings
/// read as literals; [`Step`] and [`Intensity`] hold the range they are brought into.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Step Δ in path units; `None` is [`Step::default_for`] each volume.
    pub step: Option<f32>,
    pub intensity: f32,
    pub method: Method,
    pub pass: PassMode,
    pub max_samples: u32,
    /// Empty-space skipping with the occupancy grid (exact: the sample lattice is unchanged).
    pub skip_empty: bool,
    /// Stop a ray once every channel of intensity·sum reaches 1 (exact under the clamp).
    pub early_exit: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            step: None,
            intensity: 1.0,
            method: Method::Riemann,
            pass: PassMode::Auto,
            max_samples: DEFAULT_MAX_SAMPLES,
            skip_empty: true,
            early_exit: true,
        }
    }
}

impl RenderSettings {
    /// The step a volume of `dims` is marched with.
    pub fn step_for(&self, dims: [u32; 3]) -> Step {
        self.step
            .map_or_else(|| Step::default_for(dims), |s| Step::clamped(s, Step::MAX))
    }

    /// The intensity, in range.
    pub fn intensity(&self) -> Intensity {
        Intensity::clamped(self.intensity, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_values_hold_their_range() {
        assert!(Intensity::new(1e3).is_ok());
        assert!(Intensity::new(1001.0).is_err());
        assert!(Intensity::new(f32::NAN).is_err());
        assert_eq!(
            "5000".parse::<Intensity>().unwrap_err(),
            "intensity 5000 is outside [1e-3, 1e3]"
        );
        assert_eq!(Intensity::clamped(f32::INFINITY, 2.0).get(), 2.0);
        assert_eq!(Step::clamped(1.0, 1e-3).get(), Step::MAX);
        assert_eq!(Step::default_for([256, 16, 16]).get(), 1.0 / 256.0);
        assert_eq!(Step::default_for([1, 1, 1]).get(), Step::MAX);
        assert_eq!(Intensity::new(800.0).unwrap().scaled(2.0).get(), 1e3);
    }

    #[test]
    fn named_values_parse_case_insensitively() {
        assert_eq!("Exact".parse::<Method>(), Ok(Method::Exact));
        assert_eq!("riemann-last".parse::<Method>(), Ok(Method::RiemannLast));
        let e = "simpson".parse::<Method>().unwrap_err();
        assert!(e.contains("expected one of riemann, riemann-last"), "{e}");
        assert_eq!("BACK".parse::<PassMode>(), Ok(PassMode::Back));
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
        }
    }
}
