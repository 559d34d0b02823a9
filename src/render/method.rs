//! The integration methods of the emission integral (SPEC §3), by name. Kept apart from
//! the GPU code so that tours and settings can name a method without a device.

/// Step limits (SPEC §3, the thesis's range).
pub const STEP_MIN: f32 = 1e-4;
pub const STEP_MAX: f32 = 1e-2;
/// Intensity limits (SPEC §3).
pub const INTENSITY_MIN: f32 = 1e-3;
pub const INTENSITY_MAX: f32 = 1e3;

/// Integration methods (SPEC §3), selectable by name with `--method`.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The thesis's Listing 5.3: samples at s0 + kΔ while kΔ < L, each weighted Δ.
    #[default]
    Riemann,
    /// The same samples, the last one weighted by its true (partial) length.
    RiemannLast,
    /// One sample in the middle of each step; the last at the middle of its partial step.
    Midpoint,
    /// The exact integral of the trilinear field: cell walk plus Simpson per cell.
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

    /// The value of `config.x` in the shader.
    pub fn shader_id(self) -> u32 {
        match self {
            Method::Riemann => 0,
            Method::RiemannLast => 1,
            Method::Midpoint => 2,
            Method::Exact => 3,
        }
    }

    /// The method that follows this one (the window's method key cycles through them).
    pub fn next(self) -> Method {
        let i = Self::ALL.iter().position(|&m| m == self).unwrap_or(0);
        Self::ALL[(i + 1) % Self::ALL.len()]
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                let names: Vec<_> = Self::ALL.iter().map(|m| m.name()).collect();
                format!("unknown method {s:?}; expected one of {}", names.join(", "))
            })
    }
}
