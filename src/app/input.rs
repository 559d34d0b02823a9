//! Key bindings: Celestia's where they exist (reference part e), the thesis's for intensity
//! (Shift / Ctrl) and step (PageUp / PageDown). One table drives both the dispatch and the
//! help overlay, so the overlay cannot drift from what the keys do.

use winit::keyboard::{Key, NamedKey};

/// Everything a key can ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Action {
    Accelerate,
    Decelerate,
    Stop,
    Reverse,
    PitchUp,
    PitchDown,
    RollLeft,
    RollRight,
    Goto,
    Center,
    Search,
    Cancel,
    Screenshot,
    IntensityUp,
    IntensityDown,
    StepUp,
    StepDown,
    NextMethod,
    Help,
    ToggleHud,
    PauseTour,
}

impl Action {
    /// Held actions act every frame while down (speed, rotation) rather than once per press.
    pub fn is_continuous(self) -> bool {
        matches!(
            self,
            Action::Accelerate
                | Action::Decelerate
                | Action::PitchUp
                | Action::PitchDown
                | Action::RollLeft
                | Action::RollRight
        )
    }

    /// Tuning keys repeat while held (×1.25 per repeat).
    pub fn repeats(self) -> bool {
        matches!(
            self,
            Action::IntensityUp | Action::IntensityDown | Action::StepUp | Action::StepDown
        )
    }
}

/// (keys as shown, what they do, the actions) — the help overlay lists exactly these, plus
/// the mouse lines in [`MOUSE_HELP`].
pub const BINDINGS: &[(&str, &str, &[Action])] = &[
    (
        "A / Z",
        "speed up / slow down (hold)",
        &[Action::Accelerate, Action::Decelerate],
    ),
    ("S", "stop", &[Action::Stop]),
    ("Q", "reverse direction", &[Action::Reverse]),
    ("Up / Down", "pitch", &[Action::PitchUp, Action::PitchDown]),
    (
        "Left / Right",
        "roll",
        &[Action::RollLeft, Action::RollRight],
    ),
    ("G", "go to the selection (5 s flight)", &[Action::Goto]),
    ("C", "centre the selection", &[Action::Center]),
    (
        "Enter",
        "find an object by name (Tab completes)",
        &[Action::Search],
    ),
    ("Esc", "cancel motion, search or help", &[Action::Cancel]),
    (
        "F10",
        "save a screenshot PNG (same as `nebulon shot`)",
        &[Action::Screenshot],
    ),
    (
        "Shift / Ctrl",
        "raise / lower the nebula's intensity ×1.25",
        &[Action::IntensityUp, Action::IntensityDown],
    ),
    (
        "PageUp / PageDown",
        "raise / lower the step ×1.25",
        &[Action::StepUp, Action::StepDown],
    ),
    ("M", "next integration method", &[Action::NextMethod]),
    ("V", "show / hide the HUD", &[Action::ToggleHud]),
    (
        "Space",
        "pause / resume the tour (Esc aborts it)",
        &[Action::PauseTour],
    ),
    ("F1 or ?", "this help", &[Action::Help]),
];

pub const MOUSE_HELP: &[(&str, &str)] = &[
    ("left-drag", "look around"),
    ("right-drag", "orbit the selection"),
    ("wheel", "dolly towards / away from the selection"),
    ("click", "select the object under the cursor"),
];

/// The action of a logical key, if any. Letters are matched case-insensitively, except `?`.
pub fn action_for(key: &Key) -> Option<Action> {
    match key {
        Key::Named(named) => match named {
            NamedKey::ArrowUp => Some(Action::PitchUp),
            NamedKey::ArrowDown => Some(Action::PitchDown),
            NamedKey::ArrowLeft => Some(Action::RollLeft),
            NamedKey::ArrowRight => Some(Action::RollRight),
            NamedKey::Enter => Some(Action::Search),
            NamedKey::Escape => Some(Action::Cancel),
            NamedKey::F10 => Some(Action::Screenshot),
            NamedKey::F1 => Some(Action::Help),
            NamedKey::Shift => Some(Action::IntensityUp),
            NamedKey::Control => Some(Action::IntensityDown),
            NamedKey::PageUp => Some(Action::StepUp),
            NamedKey::PageDown => Some(Action::StepDown),
            NamedKey::Space => Some(Action::PauseTour),
            _ => None,
        },
        Key::Character(c) => match c.to_lowercase().as_str() {
            "a" => Some(Action::Accelerate),
            "z" => Some(Action::Decelerate),
            "s" => Some(Action::Stop),
            "q" => Some(Action::Reverse),
            "g" => Some(Action::Goto),
            "c" => Some(Action::Center),
            "m" => Some(Action::NextMethod),
            "v" => Some(Action::ToggleHud),
            "?" => Some(Action::Help),
            _ => None,
        },
        _ => None,
    }
}

/// Parses a key name as written in a script (`a`, `Shift`, `PageUp`, `F10`, `Enter`…).
pub fn key_from_name(name: &str) -> Option<Key> {
    let named = match name.to_ascii_lowercase().as_str() {
        "up" | "arrowup" => NamedKey::ArrowUp,
        "down" | "arrowdown" => NamedKey::ArrowDown,
        "left" | "arrowleft" => NamedKey::ArrowLeft,
        "right" | "arrowright" => NamedKey::ArrowRight,
        "enter" | "return" => NamedKey::Enter,
        "esc" | "escape" => NamedKey::Escape,
        "tab" => NamedKey::Tab,
        "f1" => NamedKey::F1,
        "f10" => NamedKey::F10,
        "shift" => NamedKey::Shift,
        "ctrl" | "control" => NamedKey::Control,
        "pageup" => NamedKey::PageUp,
        "pagedown" => NamedKey::PageDown,
        "space" => NamedKey::Space,
        _ => {
            let mut chars = name.chars();
            return match (chars.next(), chars.next()) {
                (Some(c), None) => Some(Key::Character(c.to_string().into())),
                _ => None,
            };
        }
    };
    Some(Key::Named(named))
}

/// Repeats a held tuning key: once on press, then after `DELAY` every `INTERVAL`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Repeater {
    held_secs: Option<f64>,
    fired: u32,
}

impl Repeater {
    pub const DELAY: f64 = 0.4;
    pub const INTERVAL: f64 = 0.1;

    pub fn press(&mut self) {
        if self.held_secs.is_none() {
            self.held_secs = Some(0.0);
            self.fired = 0;
        }
    }

    pub fn release(&mut self) {
        self.held_secs = None;
    }

    /// How many times the action fires during the next `dt` seconds.
    pub fn tick(&mut self, dt: f64) -> u32 {
        let Some(t) = self.held_secs.as_mut() else {
            return 0;
        };
        *t += dt.max(0.0);
        let due = if *t < Self::DELAY {
            1
        } else {
            2 + ((*t - Self::DELAY) / Self::INTERVAL) as u32
        };
        let n = due.saturating_sub(self.fired);
        self.fired = due;
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_action_is_bound_and_listed() {
        for a in BINDINGS.iter().flat_map(|(_, _, a)| a.iter()) {
            let bound = ["a", "z", "s", "q", "g", "c", "m", "v", "?"]
                .iter()
                .filter_map(|k| key_from_name(k))
                .chain(
                    [
                        "up", "down", "left", "right", "enter", "esc", "f10", "f1", "shift",
                        "ctrl", "pageup", "pagedown", "space",
                    ]
                    .iter()
                    .filter_map(|k| key_from_name(k)),
                )
                .any(|k| action_for(&k) == Some(*a));
            assert!(bound, "{a:?} is listed but no key triggers it");
        }
    }

    #[test]
    fn held_keys_repeat_after_a_delay() {
        let mut r = Repeater::default();
        assert_eq!(r.tick(0.1), 0);
        r.press();
        assert_eq!(r.tick(0.0), 1, "fires on press");
        assert_eq!(r.tick(0.2), 0);
        assert_eq!(r.tick(0.25), 1, "first repeat after the delay");
        assert_eq!(r.tick(0.3), 3);
        r.release();
        assert_eq!(r.tick(1.0), 0);
    }
}
