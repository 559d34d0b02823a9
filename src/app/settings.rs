//! What the window remembers between runs (TOML in the user's config folder): intensity per
//! nebula (the thesis's "Speicherfunktion", 5.2), step, method, the stars' limiting
//! magnitude (`[` / `]`), window size and the last camera pose (and selection, by name). A missing file gives defaults; a corrupt or unreadable one gives a warning
//! with its path and the parser's location, then defaults, never a crash.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::residency::ResidencySettings;
use crate::view::budget::{BUDGET_RANGE_MS, DEFAULT_BUDGET_MS, clamp_budget_ms};
use crate::view::starlight::FaintestMag;
use crate::view::{Intensity, Method, Step};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Intensity per nebula, by display name, where the user tuned it (others start at
    /// their catalog `Intensity`).
    pub intensity: BTreeMap<String, f32>,
    /// `None`: one sample per voxel (the default step of each volume).
    pub step: Option<f32>,
    pub method: Method,
    pub window_size: [u32; 2],
    pub last_position_ly: Option<[f64; 3]>,
    /// world_from_view as (x, y, z, w).
    pub last_orientation: Option<[f64; 4]>,
    pub last_selection: Option<String>,
    /// Load radius, hysteresis and GPU byte budget (SPEC §5).
    pub residency: ResidencySettings,
    /// The frame budget in ms (the window lowers the volumes' resolution to hold it).
    pub budget_ms: f64,
    /// The faintest apparent magnitude of the stars drawn (`[` / `]`), inside
    /// [`FaintestMag::MIN`, `FaintestMag::MAX`].
    pub faintest_mag: f32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            intensity: BTreeMap::new(),
            step: None,
            method: Method::default(),
            window_size: [1280, 720],
            last_position_ly: None,
            last_orientation: None,
            last_selection: None,
            residency: ResidencySettings::default(),
            budget_ms: DEFAULT_BUDGET_MS,
            faintest_mag: FaintestMag::DEFAULT,
        }
    }
}

impl Settings {
    /// `settings.toml` in the user's config folder (`NEBULON_CONFIG_DIR` overrides it).
    pub fn default_path() -> PathBuf {
        if let Ok(dir) = std::env::var("NEBULON_CONFIG_DIR") {
            return PathBuf::from(dir).join("settings.toml");
        }
        directories::ProjectDirs::from("org", "Nebulon", "nebulon").map_or_else(
            || PathBuf::from("nebulon-settings.toml"),
            |d| d.config_dir().join("settings.toml"),
        )
    }

    /// Loads `path`; any problem is a warning and the defaults.
    pub fn load(path: &Path) -> Self {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Self::default(),
            Err(e) => {
                log::warn!(
                    "cannot read settings ({e}), using defaults: {}",
                    path.display()
                );
                return Self::default();
            }
        };
        match toml::from_str::<Settings>(&text) {
            Ok(mut s) => {
                if let Some(w) = s.fix_faintest_mag(&text, path) {
                    log::warn!("{w}");
                }
                s.sanitized()
            }
            Err(e) => {
                let at = e.span().map_or_else(
                    || path.display().to_string(),
                    |span| {
                        let line = text[..span.start].matches('\n').count() + 1;
                        let col =
                            span.start - text[..span.start].rfind('\n').map_or(0, |i| i + 1) + 1;
                        format!("{}:{line}:{col}", path.display())
                    },
                );
                log::warn!(
                    "corrupt settings file, using defaults: {at}: {}",
                    e.message()
                );
                Self::default()
            }
        }
    }

    /// Values a user could have typed out of range are clamped, non-finite ones dropped.
    fn sanitized(mut self) -> Self {
        let ok = |x: f32| x.is_finite() && x > 0.0;
        self.intensity.retain(|_, v| ok(*v));
        for v in self.intensity.values_mut() {
            *v = Intensity::clamped(*v, 1.0).get();
        }
        self.step = self
            .step
            .filter(|s| ok(*s))
            .map(|s| Step::clamped(s, Step::MAX).get());
        self.window_size = self.window_size.map(|d| d.clamp(160, 16384));
        let r = &mut self.residency;
        let defaults = ResidencySettings::default();
        if !(r.load_radius_ly.is_finite() && r.load_radius_ly > 0.0) {
            r.load_radius_ly = defaults.load_radius_ly;
        }
        if !(r.hysteresis.is_finite() && r.hysteresis >= 0.0) {
            r.hysteresis = defaults.hysteresis;
        }
        r.budget_bytes = r.budget_bytes.max(1 << 20);
        let budget = clamp_budget_ms(self.budget_ms);
        if budget != self.budget_ms {
            let (lo, hi) = BUDGET_RANGE_MS;
            log::warn!(
                "settings: budget_ms {} is outside [{lo}, {hi}] ms, using {budget}",
                self.budget_ms
            );
            self.budget_ms = budget;
        }
        if self
            .last_position_ly
            .is_some_and(|p| !p.iter().all(|c| c.is_finite()))
        {
            self.last_position_ly = None;
        }
        if self.last_orientation.is_some_and(|q| {
            !DQuat::from_array(q).is_finite() || DQuat::from_array(q).length() < 1e-6
        }) {
            self.last_orientation = None;
        }
        self
    }

    /// Brings `faintest_mag` into range (the nearest limit; the default when not finite) and
    /// says so, located at its line in `text` (the file at `path`); `None` when it was fine.
    fn fix_faintest_mag(&mut self, text: &str, path: &Path) -> Option<String> {
        let v = self.faintest_mag;
        let fixed = FaintestMag::clamped(v).get();
        if fixed == v {
            return None;
        }
        self.faintest_mag = fixed;
        let at = text
            .lines()
            .position(|l| l.trim_start().starts_with("faintest_mag"))
            .map_or_else(
                || path.display().to_string(),
                |i| format!("{}:{}", path.display(), i + 1),
            );
        Some(format!(
            "{at}: faintest_mag {v} is outside [{}, {}] mag, using {fixed}",
            FaintestMag::MIN,
            FaintestMag::MAX
        ))
    }

    /// The stars' limiting magnitude as the star pass takes it.
    pub fn faintest(&self) -> FaintestMag {
        FaintestMag::clamped(self.faintest_mag)
    }

    /// Writes atomically (temp file + rename), creating the folder.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let text = toml::to_string_pretty(self).map_err(std::io::Error::other)?;
        let tmp = path.with_extension("toml.tmp");
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, path)
    }

    /// The tuned intensity of `name`, else `catalog_default`.
    pub fn intensity_for(&self, name: &str, catalog_default: f32) -> f32 {
        self.intensity.get(name).copied().unwrap_or(catalog_default)
    }

    pub fn last_pose(&self) -> Option<(DVec3, DQuat)> {
        Some((
            DVec3::from_array(self.last_position_ly?),
            DQuat::from_array(self.last_orientation?).normalize(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("nebulon-settings-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).expect("temp dir");
        d.join("settings.toml")
    }

    #[test]
    fn round_trip() {
        let p = tmp("rt");
        let mut s = Settings::default();
        s.intensity.insert("M2-9".into(), 4.5);
        s.step = Some(0.002);
        s.method = Method::Exact;
        s.last_position_ly = Some([1.0, 2.0, 3.0]);
        s.last_orientation = Some([0.0, 0.0, 0.0, 1.0]);
        s.last_selection = Some("HIP 32349".into());
        // Three presses of `]` from the default: an f32 that TOML writes as an f64.
        s.faintest_mag = FaintestMag::default().fainter().fainter().fainter().get();
        s.save(&p).expect("save");
        assert_eq!(Settings::load(&p), s);
        assert!((s.faintest_mag - 7.1).abs() < 1e-5, "{}", s.faintest_mag);
    }

    #[test]
    fn faintest_mag_out_of_range_is_located_and_clamped() {
        let p = tmp("mag");
        let path = Path::new("/cfg/settings.toml");
        for (text, want) in [
            ("method = \"exact\"\nfaintest_mag = 40.0\n", 15.0),
            ("faintest_mag = -3\n", 1.0),
            ("\n\nfaintest_mag = nan\n", 6.5),
            ("faintest_mag = -inf\n", 6.5),
        ] {
            let mut s: Settings = toml::from_str(text).expect(text);
            let w = s.fix_faintest_mag(text, path).expect("a warning");
            assert_eq!(s.faintest_mag, want, "{text:?}");
            let line = text
                .lines()
                .position(|l| l.starts_with("faintest"))
                .expect("line")
                + 1;
            assert!(
                w.starts_with(&format!("/cfg/settings.toml:{line}: faintest_mag ")),
                "{w}"
            );
            assert!(w.ends_with(&format!("using {want}")), "{w}");
            // Through the file: the same value.
            std::fs::write(&p, text).expect("write");
            assert_eq!(Settings::load(&p).faintest_mag, want, "{text:?}");
        }
        let mut s: Settings = toml::from_str("faintest_mag = 9.25").expect("ok");
        assert_eq!(s.fix_faintest_mag("", path), None);
        assert_eq!(s.faintest_mag, 9.25);
        // A missing key is the default; a corrupt value (a string) spoils the file as any
        // other corrupt value does: defaults everywhere.
        assert_eq!(Settings::default().faintest_mag, 6.5);
        std::fs::write(&p, "faintest_mag = \"dark\"\nbudget_ms = 20.0\n").expect("write");
        assert_eq!(Settings::load(&p), Settings::default());
    }

    #[test]
    fn corrupt_files_give_defaults() {
        let p = tmp("corrupt");
        for text in [
            "this is [not toml",
            "step = \"fast\"",
            "method = \"simpson\"",
            "\u{0}\u{1}\u{2}",
            "window_size = \"big\"",
        ] {
            std::fs::write(&p, text).expect("write");
            assert_eq!(Settings::load(&p), Settings::default(), "{text:?}");
        }
        // Out of range values are clamped rather than rejected.
        std::fs::write(&p, "step = 5.0\n[intensity]\n\"A\" = 1e9\n\"B\" = -3.0\n").expect("w");
        let s = Settings::load(&p);
        assert_eq!(s.step, Some(Step::MAX));
        assert!(!s.intensity.contains_key("B"));
        std::fs::write(&p, "budget_ms = 0.5\n").expect("w");
        assert_eq!(Settings::load(&p).budget_ms, 5.0);
        std::fs::write(&p, "budget_ms = \"fast\"\n").expect("w");
        assert_eq!(Settings::load(&p), Settings::default());
        assert_eq!(s.intensity["A"], Intensity::MAX);
        // A folder where the file should be is unreadable: defaults again.
        let d = tmp("dir");
        std::fs::create_dir_all(&d).expect("dir");
        assert_eq!(Settings::load(&d), Settings::default());
        assert_eq!(
            Settings::load(&tmp("missing").with_file_name("nope.toml")),
            Settings::default()
        );
    }
}
