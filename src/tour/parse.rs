//! The tour format's lexer and parser (the format is described in the parent module).
//!
//! Commands never span lines, so each line is lexed and parsed on its own: a mistake
//! ends its line only, and every line's first mistake is reported. Columns count
//! characters from 1, so they match what an editor shows for non-ASCII names too.

use std::f64::consts::PI;

use glam::DVec3;

use super::{Command, Distance, Step, Velocity};
// The raymarch step, not a tour's own `Step`.
use crate::view::{Intensity, Method, Step as StepSize};

/// A located message, before the path is attached.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Problem {
    pub line: usize,
    pub col: usize,
    pub message: String,
}

#[derive(Debug, Default)]
pub(super) struct Parsed {
    pub steps: Vec<Step>,
    pub errors: Vec<Problem>,
    pub warnings: Vec<Problem>,
}

pub(super) fn parse(text: &str) -> Parsed {
    let mut parsed = Parsed::default();
    // A BOM is an editor's artefact, not a mistake of the author's.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let located = |(col, message): (usize, String)| Problem { line, col, message };
        let (tokens, eol_col) = match lex(raw) {
            Ok(lexed) => lexed,
            Err(e) => {
                parsed.errors.push(located(e));
                continue;
            }
        };
        if tokens.is_empty() {
            continue;
        }
        let mut cursor = Cursor {
            tokens: &tokens,
            pos: 0,
            eol_col,
            warnings: Vec::new(),
        };
        match cursor.command() {
            Ok(step) => parsed.steps.push(Step {
                line,
                col: tokens[0].col,
                command: step,
            }),
            Err(e) => parsed.errors.push(located(e)),
        }
        parsed
            .warnings
            .extend(cursor.warnings.into_iter().map(located));
    }
    parsed
}

/// (column, message).
type Error = (usize, String);

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    Word,
    Number(f64),
    Str(String),
}

#[derive(Clone, Debug)]
struct Token {
    kind: Kind,
    /// The token as written (for a string, without the quotes).
    text: String,
    col: usize,
    /// Directly after the previous token, with no space: `5s`.
    attached: bool,
}

impl Token {
    /// A word, lower-cased, since words are case-insensitive.
    fn word(&self) -> Option<String> {
        (self.kind == Kind::Word).then(|| self.text.to_ascii_lowercase())
    }
}

fn describe(token: Option<&Token>) -> String {
    match token {
        None => "end of line".to_owned(),
        Some(t) => match &t.kind {
            Kind::Word => format!("`{}`", t.text),
            Kind::Number(_) => format!("number {}", t.text),
            Kind::Str(s) => format!("name \"{s}\""),
        },
    }
}

/// Splits one line into tokens; returns them and the column just after the last one.
fn lex(line: &str) -> Result<(Vec<Token>, usize), Error> {
    let chars: Vec<char> = line.chars().collect();
    let mut tokens = Vec::new();
    let mut i = 0;
    let mut previous_end = None;
    while i < chars.len() {
        let c = chars[i];
        if c == ' ' || c == '\t' || c == '\r' {
            i += 1;
            continue;
        }
        if c == '#' {
            break;
        }
        let start = i;
        let kind = if c == '"' {
            let (value, end) = lex_string(&chars, i)?;
            i = end;
            Kind::Str(value)
        } else if c.is_ascii_digit() || c == '.' || c == '+' || c == '-' {
            let (value, end) = lex_number(&chars, i)?;
            i = end;
            Kind::Number(value)
        } else if c.is_ascii_alphabetic() || c == '_' {
            i += 1;
            while i < chars.len()
                && (chars[i].is_ascii_alphanumeric() || matches!(chars[i], '_' | '-' | '/'))
            {
                i += 1;
            }
            Kind::Word
        } else {
            let hint = match c {
                ',' | ';' => "; separate numbers with spaces",
                '\'' | '“' | '”' => "; names go in plain double quotes \"…\"",
                _ if !c.is_ascii() => "; outside a quoted name only ASCII is allowed",
                _ => "",
            };
            return Err((i + 1, format!("unexpected character `{c}`{hint}")));
        };
        let text = match &kind {
            Kind::Str(s) => s.clone(),
            _ => chars[start..i].iter().collect(),
        };
        tokens.push(Token {
            kind,
            text,
            col: start + 1,
            attached: previous_end == Some(start),
        });
        previous_end = Some(i);
    }
    Ok((tokens, previous_end.map_or(1, |end| end + 1)))
}

/// A quoted name starting at `chars[start] == '"'`; returns it and the index after it.
fn lex_string(chars: &[char], start: usize) -> Result<(String, usize), Error> {
    let mut value = String::new();
    let mut i = start + 1;
    loop {
        match chars.get(i) {
            None => {
                return Err((
                    start + 1,
                    "unterminated name: close it with `\"` on the same line".to_owned(),
                ));
            }
            Some('"') => return Ok((value, i + 1)),
            Some('\\') => match chars.get(i + 1) {
                Some(&c @ ('"' | '\\')) => {
                    value.push(c);
                    i += 2;
                }
                other => {
                    let found = other.map_or("end of line".to_owned(), |c| format!("`\\{c}`"));
                    return Err((
                        i + 1,
                        format!("unknown escape {found}; only `\\\"` and `\\\\` are allowed"),
                    ));
                }
            },
            Some(&c) => {
                value.push(c);
                i += 1;
            }
        }
    }
}

/// `[+-]? (digits (. digits?)? | . digits) ([eE] [+-]? digits)?`; returns the value and
/// the index after it. An `e` not followed by digits is left for the next token, where it
/// reads as an (unknown) unit rather than silently as part of the number.
fn lex_number(chars: &[char], start: usize) -> Result<(f64, usize), Error> {
    let digits_from = |mut i: usize| {
        while chars.get(i).is_some_and(char::is_ascii_digit) {
            i += 1;
        }
        i
    };
    let mut i = start;
    if matches!(chars[i], '+' | '-') {
        i += 1;
    }
    let int_end = digits_from(i);
    let mut mantissa_digits = int_end - i;
    i = int_end;
    if chars.get(i) == Some(&'.') {
        let frac_end = digits_from(i + 1);
        mantissa_digits += frac_end - (i + 1);
        i = frac_end;
    }
    if mantissa_digits == 0 {
        let written: String = chars[start..i].iter().collect();
        return Err((
            start + 1,
            format!("expected a number like 1, -0.5 or 2.5e3, found `{written}`"),
        ));
    }
    if matches!(chars.get(i), Some('e' | 'E')) {
        let mut j = i + 1;
        if matches!(chars.get(j), Some('+' | '-')) {
            j += 1;
        }
        let exp_end = digits_from(j);
        if exp_end > j {
            i = exp_end;
        }
    }
    let written: String = chars[start..i].iter().collect();
    let value: f64 = written
        .parse()
        .map_err(|_| (start + 1, format!("malformed number `{written}`")))?;
    if !value.is_finite() {
        return Err((start + 1, format!("number `{written}` is out of range")));
    }
    Ok((value, i))
}

/// What a number measures, for its units and messages.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Quantity {
    Duration,
    Angle,
    Distance,
    Velocity,
    /// Takes no unit: axis components, intensity, step; named for messages.
    Plain(&'static str),
}

const UNITS: [&str; 7] = ["s", "deg", "rad", "ly", "radii", "ly/s", "radii/s"];

impl Quantity {
    fn units(self) -> &'static [&'static str] {
        match self {
            Quantity::Duration => &["s"],
            Quantity::Angle => &["deg", "rad"],
            Quantity::Distance => &["ly", "radii"],
            Quantity::Velocity => &["ly/s", "radii/s"],
            Quantity::Plain(_) => &[],
        }
    }

    fn name(self) -> &'static str {
        match self {
            Quantity::Duration => "a duration",
            Quantity::Angle => "an angle",
            Quantity::Distance => "a distance",
            Quantity::Velocity => "a velocity",
            Quantity::Plain(name) => name,
        }
    }
}

fn one_of(words: &[&str]) -> String {
    let quoted: Vec<String> = words.iter().map(|w| format!("`{w}`")).collect();
    listed(&quoted, "or")
}

/// `a`, `a or b`, `a, b or c` (with `conjunction` in place of "or").
fn listed(items: &[String], conjunction: &str) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} {conjunction} {last}", init.join(", ")),
    }
}

struct Cursor<'a> {
    tokens: &'a [Token],
    pos: usize,
    eol_col: usize,
    warnings: Vec<Error>,
}

impl<'a> Cursor<'a> {
    fn peek(&self) -> Option<&'a Token> {
        self.tokens.get(self.pos)
    }

    /// The column of the next token, or of the end of the line.
    fn col(&self) -> usize {
        self.peek().map_or(self.eol_col, |t| t.col)
    }

    fn expected(&self, what: &str) -> Error {
        (
            self.col(),
            format!("expected {what}, found {}", describe(self.peek())),
        )
    }

    fn end(&mut self) -> Result<(), Error> {
        match self.peek() {
            None => Ok(()),
            Some(_) => Err(self.expected("end of line")),
        }
    }

    /// A bare number; returns it and its column.
    fn number(&mut self, what: &str) -> Result<(f64, usize), Error> {
        match self.peek() {
            Some(Token {
                kind: Kind::Number(v),
                col,
                ..
            }) => {
                self.pos += 1;
                Ok((*v, *col))
            }
            _ => Err(self.expected(what)),
        }
    }

    /// The unit after a number, if one is written: a word attached to the number, or
    /// any unit word after a space. Returns `None` for the default unit.
    fn unit(&mut self, quantity: Quantity) -> Result<Option<&'static str>, Error> {
        let Some(token) = self.peek() else {
            return Ok(None);
        };
        let Some(word) = token.word() else {
            return Ok(None);
        };
        let known = UNITS.iter().find(|&&u| u == word);
        if known.is_none() && !token.attached {
            // A keyword such as `duration`: not ours.
            return Ok(None);
        }
        let allowed = quantity.units();
        match known {
            Some(unit) if allowed.contains(unit) => {
                self.pos += 1;
                Ok(Some(unit))
            }
            _ if allowed.is_empty() => Err((
                token.col,
                format!("{} takes no unit, found `{}`", quantity.name(), token.text),
            )),
            Some(_) => Err((
                token.col,
                format!(
                    "`{}` is not a unit of {}; expected {}",
                    token.text,
                    quantity.name(),
                    one_of(allowed)
                ),
            )),
            None => Err((
                token.col,
                format!(
                    "unknown unit `{}` for {}; expected {}",
                    token.text,
                    quantity.name(),
                    one_of(allowed)
                ),
            )),
        }
    }

    fn duration(&mut self) -> Result<f64, Error> {
        let (value, col) = self.number("a duration in seconds")?;
        self.unit(Quantity::Duration)?;
        if value < 0.0 {
            return Err((col, format!("a duration must be ≥ 0 s, found {value}")));
        }
        Ok(value)
    }

    fn angle(&mut self) -> Result<f64, Error> {
        let (value, _) = self.number("an angle in degrees")?;
        Ok(match self.unit(Quantity::Angle)? {
            Some("rad") => value,
            _ => value * PI / 180.0,
        })
    }

    fn distance(&mut self) -> Result<Distance, Error> {
        let (value, col) = self.number("a distance")?;
        let unit = self.unit(Quantity::Distance)?;
        if value < 0.0 {
            return Err((col, format!("a distance must be ≥ 0, found {value}")));
        }
        Ok(match unit {
            Some("radii") => Distance::Radii(value),
            _ => Distance::Ly(value),
        })
    }

    /// Three bare numbers; returns them and the column of the first.
    fn vector(&mut self, what: &str) -> Result<(DVec3, usize), Error> {
        let mut v = [0.0; 3];
        let mut first_col = 0;
        for (i, (component, name)) in v.iter_mut().zip(["X", "Y", "Z"]).enumerate() {
            let (value, col) = self.number(&format!("the {name} component of {what}"))?;
            if i == 0 {
                first_col = col;
            }
            *component = value;
            // Only the last component may carry a velocity's unit.
            if i < 2 {
                self.unit(Quantity::Plain("a vector component"))?;
            }
        }
        Ok((DVec3::from_array(v), first_col))
    }

    fn axis(&mut self) -> Result<DVec3, Error> {
        let (axis, col) = self.vector("the axis")?;
        self.unit(Quantity::Plain("an axis"))?;
        if axis == DVec3::ZERO {
            return Err((col, "the axis must not be zero".to_owned()));
        }
        Ok(axis)
    }

    fn velocity(&mut self) -> Result<Velocity, Error> {
        let (v, _) = self.vector("the velocity")?;
        Ok(match self.unit(Quantity::Velocity)? {
            Some("radii/s") => Velocity::RadiiPerSec(v),
            _ => Velocity::LyPerSec(v),
        })
    }

    /// A value clamped into `range`, with a warning at `col` when it was outside.
    /// Keeps a value's warning, if it had to be brought into range.
    fn warn_at(&mut self, col: usize, warning: Option<String>) {
        if let Some(w) = warning {
            self.warnings.push((col, w));
        }
    }

    /// Named options in any order, each at most once. Calls `option` with each keyword
    /// (lower-cased) after consuming it, until the end of the line.
    fn options(
        &mut self,
        allowed: &[&'static str],
        mut option: impl FnMut(&mut Self, &str) -> Result<(), Error>,
    ) -> Result<Vec<&'static str>, Error> {
        let mut seen: Vec<(&'static str, usize)> = Vec::new();
        while let Some(token) = self.peek() {
            let found = token
                .word()
                .and_then(|w| allowed.iter().find(|&&a| a == w).copied());
            let Some(keyword) = found else {
                let mut choices: Vec<&str> = allowed.to_vec();
                choices.push("end of line");
                let list = one_of(&choices).replace("`end of line`", "end of line");
                return Err(self.expected(&list));
            };
            if let Some((_, first)) = seen.iter().find(|(k, _)| *k == keyword) {
                return Err((
                    token.col,
                    format!("`{keyword}` is given twice (first at column {first})"),
                ));
            }
            seen.push((keyword, token.col));
            self.pos += 1;
            option(self, keyword)?;
        }
        Ok(seen.into_iter().map(|(k, _)| k).collect())
    }

    /// Fails at the end of the line if any of `required` was not given.
    fn require(
        &self,
        command: &str,
        given: &[&str],
        required: &[(&str, &str)],
    ) -> Result<(), Error> {
        let missing: Vec<String> = required
            .iter()
            .filter(|(k, _)| !given.contains(k))
            .map(|(_, shown)| (*shown).to_owned())
            .collect();
        if missing.is_empty() {
            return Ok(());
        }
        Err((
            self.eol_col,
            format!("`{command}` is missing {}", listed(&missing, "and")),
        ))
    }

    fn command(&mut self) -> Result<Command, Error> {
        const COMMANDS: [&str; 8] = [
            "select", "goto", "center", "rotate", "orbit", "move", "set", "wait",
        ];
        let Some(token) = self.peek() else {
            return Err(self.expected("a command"));
        };
        let Some(word) = token.word() else {
            return Err(self.expected(&format!("a command ({})", one_of(&COMMANDS))));
        };
        self.pos += 1;
        match word.as_str() {
            "select" => self.select(),
            "goto" => self.goto(),
            "center" | "centre" => {
                let mut duration_secs = crate::flight::CENTER_DURATION_SECS;
                self.options(&["duration"], |c, _| {
                    duration_secs = c.duration()?;
                    Ok(())
                })?;
                Ok(Command::Center { duration_secs })
            }
            "rotate" | "orbit" => self.turn(&word),
            "move" => self.move_(),
            "set" => self.set(),
            "wait" => {
                let duration_secs = self.duration()?;
                self.end()?;
                Ok(Command::Wait { duration_secs })
            }
            _ => Err((
                token.col,
                format!(
                    "unknown command `{}`; expected {}",
                    token.text,
                    one_of(&COMMANDS)
                ),
            )),
        }
    }

    fn select(&mut self) -> Result<Command, Error> {
        let command = match self.peek() {
            Some(Token {
                kind: Kind::Str(name),
                col,
                ..
            }) => {
                self.pos += 1;
                Command::Select {
                    name: name.clone(),
                    col: *col,
                }
            }
            Some(
                t @ Token {
                    kind: Kind::Word, ..
                },
            ) => {
                return Err((
                    t.col,
                    format!(
                        "expected the object's name in double quotes (\"{}\"), found `{}`",
                        t.text, t.text
                    ),
                ));
            }
            _ => return Err(self.expected("the object's name in double quotes")),
        };
        self.end()?;
        Ok(command)
    }

    fn goto(&mut self) -> Result<Command, Error> {
        let mut distance = None;
        let mut duration_secs = crate::flight::GOTO_DURATION_SECS;
        self.options(&["distance", "duration"], |c, keyword| {
            match keyword {
                "distance" => distance = Some(c.distance()?),
                _ => duration_secs = c.duration()?,
            }
            Ok(())
        })?;
        Ok(Command::Goto {
            distance,
            duration_secs,
        })
    }

    fn turn(&mut self, word: &str) -> Result<Command, Error> {
        let (mut axis_view, mut angle_rad, mut duration_secs) = (DVec3::ZERO, 0.0, 0.0);
        let given = self.options(&["axis", "angle", "duration"], |c, keyword| {
            match keyword {
                "axis" => axis_view = c.axis()?,
                "angle" => angle_rad = c.angle()?,
                _ => duration_secs = c.duration()?,
            }
            Ok(())
        })?;
        self.require(
            word,
            &given,
            &[
                ("axis", "`axis X Y Z`"),
                ("angle", "`angle A`"),
                ("duration", "`duration T`"),
            ],
        )?;
        Ok(if word == "rotate" {
            Command::Rotate {
                axis_view,
                angle_rad,
                duration_secs,
            }
        } else {
            Command::Orbit {
                axis_view,
                angle_rad,
                duration_secs,
            }
        })
    }

    fn move_(&mut self) -> Result<Command, Error> {
        let mut velocity = Velocity::LyPerSec(DVec3::ZERO);
        let mut duration_secs = 0.0;
        let given = self.options(&["velocity", "duration"], |c, keyword| {
            match keyword {
                "velocity" => velocity = c.velocity()?,
                _ => duration_secs = c.duration()?,
            }
            Ok(())
        })?;
        self.require(
            "move",
            &given,
            &[
                ("velocity", "`velocity VX VY VZ`"),
                ("duration", "`duration T`"),
            ],
        )?;
        Ok(Command::Move {
            velocity,
            duration_secs,
        })
    }

    fn over(&mut self) -> Result<f64, Error> {
        let mut over_secs = 0.0;
        self.options(&["over"], |c, _| {
            over_secs = c.duration()?;
            Ok(())
        })?;
        Ok(over_secs)
    }

    fn set(&mut self) -> Result<Command, Error> {
        const SETTINGS: [&str; 3] = ["intensity", "step", "method"];
        let what = self.peek().and_then(Token::word);
        match what.as_deref() {
            Some("intensity") => {
                self.pos += 1;
                let (value, col) = self.number("an intensity")?;
                self.unit(Quantity::Plain("an intensity"))?;
                let (intensity, warning) = Intensity::clamped_warning(value, "intensity", 1.0);
                self.warn_at(col, warning);
                let intensity = intensity.get();
                let over_secs = self.over()?;
                Ok(Command::SetIntensity {
                    intensity,
                    over_secs,
                })
            }
            Some("step") => {
                self.pos += 1;
                let step = match self.peek().and_then(Token::word).as_deref() {
                    Some("auto" | "default") => {
                        self.pos += 1;
                        None
                    }
                    _ => {
                        let (value, col) = self.number("a step in box units, or `auto`")?;
                        self.unit(Quantity::Plain("a step"))?;
                        let (step, warning) =
                            StepSize::clamped_warning(value, "step", StepSize::MAX);
                        self.warn_at(col, warning);
                        Some(step.get())
                    }
                };
                let over_secs = self.over()?;
                Ok(Command::SetStep { step, over_secs })
            }
            Some("method") => {
                self.pos += 1;
                let method = match self.peek() {
                    Some(
                        t @ Token {
                            kind: Kind::Word | Kind::Str(_),
                            ..
                        },
                    ) => {
                        let method: Method = t.text.parse().map_err(|e: String| (t.col, e))?;
                        self.pos += 1;
                        method
                    }
                    _ => return Err(self.expected("a method name")),
                };
                self.end()?;
                Ok(Command::SetMethod { method })
            }
            _ => Err(self.expected(&format!("{} after `set`", one_of(&SETTINGS)))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn only_error(text: &str) -> Problem {
        let parsed = parse(text);
        assert_eq!(parsed.errors.len(), 1, "{:?}", parsed.errors);
        parsed.errors[0].clone()
    }

    #[test]
    fn units_attached_or_spaced() {
        let parsed = parse("wait 5s\nwait 5 s\nrotate axis 0 1 0 angle 1.5rad duration 2");
        assert!(parsed.errors.is_empty(), "{:?}", parsed.errors);
        assert_eq!(parsed.steps[0].command, parsed.steps[1].command);
        match parsed.steps[2].command {
            Command::Rotate { angle_rad, .. } => assert_eq!(angle_rad, 1.5),
            ref other => panic!("{other:?}"),
        }
    }

    #[test]
    fn numbers() {
        let (tokens, eol) = lex("1 -0.5 .25 5. +2 2.5e3 1e").expect("valid numbers");
        let values: Vec<_> = tokens
            .iter()
            .filter_map(|t| match t.kind {
                Kind::Number(v) => Some(v),
                _ => None,
            })
            .collect();
        assert_eq!(values, [1.0, -0.5, 0.25, 5.0, 2.0, 2500.0, 1.0]);
        assert_eq!(tokens.last().map(|t| t.text.as_str()), Some("e"));
        assert_eq!(eol, 26);
        assert_eq!(lex("wait -").unwrap_err().0, 6);
        assert_eq!(lex("wait 1e999").unwrap_err().0, 6);
    }

    #[test]
    fn escapes_and_columns_count_characters() {
        let p = parse("select \"Cat's \\\"Eye\\\\\"");
        assert_eq!(
            p.steps[0].command,
            Command::Select {
                name: "Cat's \"Eye\\".into(),
                col: 8
            }
        );
        // "é" is one column.
        let e = only_error("select \"é\" x");
        assert_eq!(e.col, 12);
    }

    #[test]
    fn wrong_unit_and_missing_options() {
        let e = only_error("wait 5 deg");
        assert_eq!(e.col, 8);
        assert!(e.message.contains("expected `s`"), "{}", e.message);
        let e = only_error("orbit axis 0 1 0");
        assert_eq!(e.col, 17);
        assert_eq!(e.message, "`orbit` is missing `angle A` and `duration T`");
    }
}
