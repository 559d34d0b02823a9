//! What a person reads of a file's diagnostics: the first few of each kind, then one line
//! per kind that counts the rest. A machine-written catalog with the same mistake on every
//! object would otherwise print hundreds of near-identical lines on every `check`, `find`
//! and `shot`; the JSON of `catalog check` keeps them all.
//!
//! The kind of a diagnostic is its severity and its message with the specifics blanked:
//! whatever is quoted (`` `…` `` and `"…"`) and every number.

use super::{Diagnostic, LoadReport};

/// Diagnostics of one kind printed per file before the rest are only counted.
pub const SHOWN_PER_KIND: usize = 5;

/// The lines to print for `report`: its diagnostics in order, at most [`SHOWN_PER_KIND`] of
/// each kind, then `path: … and N more errors: <kind>` for each kind that had more.
pub fn shown_lines(report: &LoadReport) -> Vec<String> {
    shown(&report.diagnostics, &report.path.display().to_string())
}

fn shown(diagnostics: &[Diagnostic], path: &str) -> Vec<String> {
    // (kind, count) in order of first appearance: the summaries follow the file's order.
    let mut kinds: Vec<(String, usize)> = Vec::new();
    let mut lines = Vec::new();
    for d in diagnostics {
        let key = format!("{}s: {}", d.severity, kind_of(&d.message));
        let i = match kinds.iter().position(|(k, _)| *k == key) {
            Some(i) => i,
            None => {
                kinds.push((key, 0));
                kinds.len() - 1
            }
        };
        kinds[i].1 += 1;
        if kinds[i].1 <= SHOWN_PER_KIND {
            lines.push(d.to_string());
        }
    }
    for (kind, n) in kinds {
        if n > SHOWN_PER_KIND {
            lines.push(format!("{path}: … and {} more {kind}", n - SHOWN_PER_KIND));
        }
    }
    lines
}

/// `message` with quoted text and numbers replaced by `…`.
fn kind_of(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut chars = message.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '`' | '"' => {
                out.push(c);
                out.push('…');
                for d in chars.by_ref() {
                    if d == c {
                        break;
                    }
                }
                out.push(c);
            }
            c if c.is_ascii_digit() => {
                out.push('…');
                while chars
                    .peek()
                    .is_some_and(|d| d.is_ascii_digit() || matches!(d, '.' | 'e' | 'E' | '-' | '+'))
                {
                    chars.next();
                }
            }
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::Severity;

    fn diag(line: u32, severity: Severity, message: &str) -> Diagnostic {
        Diagnostic {
            path: "m.dsc".into(),
            line,
            col: 1,
            severity,
            message: message.into(),
        }
    }

    #[test]
    fn issue_11_the_first_few_of_each_kind_then_a_count() {
        let mut all: Vec<Diagnostic> = (1..=150)
            .map(|i| {
                diag(
                    i,
                    Severity::Error,
                    &format!("expected an object type, found the number `{i}`"),
                )
            })
            .collect();
        all.insert(
            3,
            diag(900, Severity::Warning, "unknown unit `parsec` ignored"),
        );
        all.push(diag(
            901,
            Severity::Error,
            "unterminated `{` (opened at 3:1)",
        ));
        let lines = shown(&all, "m.dsc");
        assert_eq!(lines.len(), 5 + 1 + 1 + 1, "{lines:#?}");
        assert_eq!(
            lines[0],
            "m.dsc:1:1: error: expected an object type, found the number `1`"
        );
        assert_eq!(
            lines[3],
            "m.dsc:900:1: warning: unknown unit `parsec` ignored"
        );
        assert_eq!(
            lines[5],
            "m.dsc:5:1: error: expected an object type, found the number `5`"
        );
        assert_eq!(
            lines[6],
            "m.dsc:901:1: error: unterminated `{` (opened at 3:1)"
        );
        assert_eq!(
            lines[7],
            "m.dsc: … and 145 more errors: expected an object type, found the number `…`"
        );
    }

    #[test]
    fn kinds_blank_quotes_and_numbers() {
        assert_eq!(
            kind_of("object \"A\" (line 12) dropped: `x` at 1.5e3"),
            "object \"…\" (line …) dropped: `…` at …"
        );
        assert_eq!(kind_of("no specifics"), "no specifics");
    }
}
