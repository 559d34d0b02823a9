//! The `.dsc` tokenizer: a byte-slice lexer that follows Celestia's `util::Tokenizer` rules
//! (reference §a) and never allocates for names, numbers, or strings without escapes.
//!
//! Differences from Celestia, all deliberate (SPEC §1.1): an error is a token that carries a
//! reason and a position, and lexing can go on after it (the parser resynchronises);
//! Celestia stops at the first `Error` token. Positions count lines from 1 (LF, CRLF and a
//! lone CR each end a line) and are turned into columns only when a diagnostic is made.
//!
//! Choices where the reference leaves room:
//! - A UTF-8 byte order mark is an error token wherever it is, including at 1:1; the parser
//!   reports it and carries on after it, so a file saved "with BOM" still loads.
//! - Inside a string, CR LF becomes one LF and a lone CR becomes LF (the reference: "a CR
//!   inside a string becomes LF"; turning CR LF into two LFs would double blank lines).
//! - A number that overflows an `f64` is an error (Celestia's `strtod` reports ERANGE), reported
//!   at its last digit; one that underflows is 0.
//! - Errors are reported where the problem is noticed: the character after a lone `-`, the end
//!   of the file for an unterminated string. Both are at or after the actual damage.

use std::borrow::Cow;

/// A place in the input: byte offset, 1-based line, and the byte offset where that line starts
/// (the column is computed from these on demand, see [`column`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Pos {
    pub offset: usize,
    pub line: u32,
    pub line_start: usize,
}

impl Pos {
    pub const START: Pos = Pos {
        offset: 0,
        line: 1,
        line_start: 0,
    };
}

/// The 1-based column of `pos`, counting chars (invalid UTF-8 counts as U+FFFD, as shown).
pub fn column(bytes: &[u8], pos: Pos) -> u32 {
    let line = &bytes[pos.line_start.min(bytes.len())..pos.offset.min(bytes.len())];
    let chars = if line.is_ascii() {
        line.len()
    } else {
        String::from_utf8_lossy(line).chars().count()
    };
    u32::try_from(chars).unwrap_or(u32::MAX).saturating_add(1)
}

#[derive(Clone, Debug, PartialEq)]
pub enum TokenKind<'a> {
    Name(&'a str),
    Number(f64),
    Str(Cow<'a, str>),
    /// `{`
    BeginGroup,
    /// `}`
    EndGroup,
    /// `[`
    BeginArray,
    /// `]`
    EndArray,
    /// `<`
    BeginUnits,
    /// `>`
    EndUnits,
    /// `=` (a token in Celestia's grammar, but never valid in a `.dsc` file)
    Equals,
    /// `|` (likewise)
    Bar,
    Error(LexError),
    End,
}

/// Why a token is an error, and where the problem was noticed (which may be after the token's
/// start: the end of file for an unterminated string, the character after a lone sign).
#[derive(Clone, Debug, PartialEq)]
pub struct LexError {
    pub at: Pos,
    pub kind: LexErrorKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum LexErrorKind {
    /// A character that starts no token (`,` `;` `@`, control characters, non-ASCII).
    UnexpectedChar(char),
    /// A byte that is not valid UTF-8, outside a string.
    InvalidUtf8(u8),
    /// A UTF-8 byte order mark (Celestia's tokenizer rejects it too).
    ByteOrderMark,
    /// `+`, `-` or `.` not followed by a digit; `found` is what followed (None at end of file).
    LoneSign { sign: char, found: Option<char> },
    /// A number too large for an `f64` (Celestia's `strtod` reports ERANGE).
    NumberOutOfRange(String),
    /// No closing `"` before the end of the file.
    UnterminatedString { opened: Pos },
    /// `\x` for any x other than `"`, `\`, `n`, `u`.
    BadEscape(Option<char>),
    /// `\u` not followed by 4 hex digits, or naming a surrogate.
    BadUnicodeEscape(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Token<'a> {
    pub kind: TokenKind<'a>,
    pub start: Pos,
    /// The position just after the token.
    pub end: Pos,
}

/// The lexer state is a cursor into the bytes; cloning it is how the parser looks ahead.
#[derive(Clone, Debug)]
pub struct Lexer<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u32,
    line_start: usize,
    /// Smallest string-content offset known to run to the end of the file without a closing
    /// quote. Any string starting later does too (its opening quote was escaped in that scan),
    /// so repeated unterminated strings after recovery stay linear instead of quadratic.
    unterminated_from: Option<(usize, Pos)>,
}

impl<'a> Lexer<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        let Pos {
            offset,
            line,
            line_start,
        } = Pos::START;
        Lexer {
            bytes,
            pos: offset,
            line,
            line_start,
            unterminated_from: None,
        }
    }

    pub fn bytes(&self) -> &'a [u8] {
        self.bytes
    }

    pub fn pos(&self) -> Pos {
        Pos {
            offset: self.pos,
            line: self.line,
            line_start: self.line_start,
        }
    }

    /// Moves the cursor (used by recovery, which scans ahead on its own).
    pub fn seek(&mut self, pos: Pos) {
        self.pos = pos.offset.min(self.bytes.len());
        self.line = pos.line;
        self.line_start = pos.line_start;
    }

    fn peek_byte(&self, ahead: usize) -> Option<u8> {
        self.bytes.get(self.pos + ahead).copied()
    }

    /// Advances over one line ending at the cursor (`\n`, `\r\n` or a lone `\r`).
    fn newline(&mut self) {
        if self.bytes[self.pos] == b'\r' && self.peek_byte(1) == Some(b'\n') {
            self.pos += 1;
        }
        self.pos += 1;
        self.line += 1;
        self.line_start = self.pos;
    }

    /// Skips whitespace (only space, tab, CR, LF) and `#` comments.
    pub fn skip_trivia(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            match b {
                b' ' | b'\t' => self.pos += 1,
                b'\n' | b'\r' => self.newline(),
                b'#' => {
                    let rest = &self.bytes[self.pos..];
                    self.pos += rest
                        .iter()
                        .position(|&c| c == b'\n' || c == b'\r')
                        .unwrap_or(rest.len());
                }
                _ => break,
            }
        }
    }

    pub fn next_token(&mut self) -> Token<'a> {
        self.skip_trivia();
        let start = self.pos();
        let Some(&b) = self.bytes.get(self.pos) else {
            return Token {
                kind: TokenKind::End,
                start,
                end: start,
            };
        };
        let kind = match b {
            b'{' => self.punct(TokenKind::BeginGroup),
            b'}' => self.punct(TokenKind::EndGroup),
            b'[' => self.punct(TokenKind::BeginArray),
            b']' => self.punct(TokenKind::EndArray),
            b'<' => self.punct(TokenKind::BeginUnits),
            b'>' => self.punct(TokenKind::EndUnits),
            b'=' => self.punct(TokenKind::Equals),
            b'|' => self.punct(TokenKind::Bar),
            b'"' => self.string(start),
            b'0'..=b'9' | b'+' | b'-' | b'.' => self.number(),
            b'A'..=b'Z' | b'a'..=b'z' | b'_' => self.name(),
            _ => self.bad_char(start),
        };
        Token {
            kind,
            start,
            end: self.pos(),
        }
    }

    fn punct(&mut self, kind: TokenKind<'a>) -> TokenKind<'a> {
        self.pos += 1;
        kind
    }

    fn name(&mut self) -> TokenKind<'a> {
        let start = self.pos;
        self.pos += 1;
        while let Some(b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'_') = self.bytes.get(self.pos) {
            self.pos += 1;
        }
        let name = std::str::from_utf8(&self.bytes[start..self.pos]).expect("names are ASCII");
        TokenKind::Name(name)
    }

    fn digits(&mut self) -> usize {
        let start = self.pos;
        while self.bytes.get(self.pos).is_some_and(u8::is_ascii_digit) {
            self.pos += 1;
        }
        self.pos - start
    }

    /// `[+-]? ( digits ( . digits? )? | . digits ) ( [eE] [+-]? digits )?`; a dangling exponent
    /// is consumed but not part of the value, as in Celestia.
    fn number(&mut self) -> TokenKind<'a> {
        let start = self.pos;
        let sign = self.bytes[self.pos];
        if sign == b'+' || sign == b'-' {
            self.pos += 1;
        }
        let int_digits = self.digits();
        let mut frac_digits = 0;
        let had_dot = self.peek_byte(0) == Some(b'.');
        if had_dot {
            self.pos += 1;
            frac_digits = self.digits();
        }
        if int_digits == 0 && frac_digits == 0 {
            // A lone `+`, `-`, `.` or `-.`: report at what follows, which is the actual problem.
            let at = self.pos();
            let found = self.char_at(self.pos);
            let sign = if had_dot { '.' } else { char::from(sign) };
            return TokenKind::Error(LexError {
                at,
                kind: LexErrorKind::LoneSign { sign, found },
            });
        }
        let mut value_end = self.pos;
        if let Some(b'e' | b'E') = self.peek_byte(0) {
            self.pos += 1;
            if let Some(b'+' | b'-') = self.peek_byte(0) {
                self.pos += 1;
            }
            if self.digits() > 0 {
                value_end = self.pos;
            }
        }
        let text = &self.bytes[start..value_end];
        let text = std::str::from_utf8(text).expect("numbers are ASCII");
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => TokenKind::Number(v),
            // Reported at the number's last digit: any digit may be the one that overflows it.
            _ => TokenKind::Error(LexError {
                at: Pos {
                    offset: value_end - 1,
                    line: self.line,
                    line_start: self.line_start,
                },
                kind: LexErrorKind::NumberOutOfRange(text.to_owned()),
            }),
        }
    }

    /// The char at `offset` (U+FFFD for invalid UTF-8), or None at the end.
    fn char_at(&self, offset: usize) -> Option<char> {
        let rest = self.bytes.get(offset..)?;
        let head = &rest[..rest.len().min(4)];
        match std::str::from_utf8(head) {
            Ok(s) => s.chars().next(),
            Err(e) if e.valid_up_to() > 0 => std::str::from_utf8(&head[..e.valid_up_to()])
                .ok()
                .and_then(|s| s.chars().next()),
            Err(_) => (!head.is_empty()).then_some(char::REPLACEMENT_CHARACTER),
        }
    }

    /// Bytes taken by the char at `offset` (1 for an invalid byte).
    fn char_len(&self, offset: usize) -> usize {
        match self.char_at(offset) {
            Some(char::REPLACEMENT_CHARACTER)
                if !self.bytes[offset..].starts_with("\u{FFFD}".as_bytes()) =>
            {
                1
            }
            Some(c) => c.len_utf8(),
            None => 0,
        }
    }

    fn bad_char(&mut self, start: Pos) -> TokenKind<'a> {
        if self.bytes[self.pos..].starts_with(b"\xEF\xBB\xBF") {
            self.pos += 3;
            return TokenKind::Error(LexError {
                at: start,
                kind: LexErrorKind::ByteOrderMark,
            });
        }
        let b = self.bytes[self.pos];
        let kind = match self.char_at(self.pos) {
            Some(char::REPLACEMENT_CHARACTER) if self.char_len(self.pos) == 1 => {
                LexErrorKind::InvalidUtf8(b)
            }
            Some(c) => LexErrorKind::UnexpectedChar(c),
            None => LexErrorKind::InvalidUtf8(b),
        };
        self.pos += self.char_len(self.pos).max(1);
        TokenKind::Error(LexError { at: start, kind })
    }

    /// A `"…"` string. The fast path borrows the bytes; escapes, CR (which becomes LF) and
    /// invalid UTF-8 (which becomes U+FFFD) take the slow path.
    fn string(&mut self, start: Pos) -> TokenKind<'a> {
        let content_start = self.pos + 1;
        if let Some((from, eof)) = self.unterminated_from
            && content_start >= from
        {
            self.seek(eof);
            return TokenKind::Error(LexError {
                at: eof,
                kind: LexErrorKind::UnterminatedString { opened: start },
            });
        }
        self.pos = content_start;
        let mut simple = true;
        loop {
            let Some(&b) = self.bytes.get(self.pos) else {
                let eof = self.pos();
                self.unterminated_from = Some((content_start, eof));
                return TokenKind::Error(LexError {
                    at: eof,
                    kind: LexErrorKind::UnterminatedString { opened: start },
                });
            };
            match b {
                b'"' => break,
                b'\\' => {
                    simple = false;
                    self.pos += 1;
                    // The escaped byte is skipped here and checked in `unescape`; a line ending
                    // still has to be counted.
                    match self.bytes.get(self.pos) {
                        Some(b'\n' | b'\r') => self.newline(),
                        Some(_) => self.pos += 1,
                        None => {}
                    }
                }
                b'\n' => self.newline(),
                b'\r' => {
                    simple = false;
                    self.newline();
                }
                _ => self.pos += 1,
            }
        }
        let content = &self.bytes[content_start..self.pos];
        self.pos += 1; // the closing quote
        if simple {
            return match std::str::from_utf8(content) {
                Ok(s) => TokenKind::Str(Cow::Borrowed(s)),
                Err(_) => TokenKind::Str(Cow::Owned(String::from_utf8_lossy(content).into_owned())),
            };
        }
        match unescape(content, content_start) {
            Ok(s) => TokenKind::Str(Cow::Owned(s)),
            Err((offset, kind)) => {
                let at = self.pos_of(offset, start);
                TokenKind::Error(LexError { at, kind })
            }
        }
    }

    /// The position of `offset`, counting lines from the known position `from` (≤ offset).
    fn pos_of(&self, offset: usize, from: Pos) -> Pos {
        let mut p = from;
        let mut i = from.offset;
        while i < offset {
            match self.bytes[i] {
                b'\n' => {
                    p.line += 1;
                    p.line_start = i + 1;
                }
                b'\r' if self.bytes.get(i + 1) != Some(&b'\n') => {
                    p.line += 1;
                    p.line_start = i + 1;
                }
                _ => {}
            }
            i += 1;
        }
        p.offset = offset;
        p
    }
}

/// Decodes escapes and line endings of a string's content. Errors give the byte offset (in the
/// whole input) of the backslash.
fn unescape(content: &[u8], base: usize) -> Result<String, (usize, LexErrorKind)> {
    let mut out = String::with_capacity(content.len());
    let mut seg = 0;
    let mut i = 0;
    let flush = |out: &mut String, from: usize, to: usize| {
        out.push_str(&String::from_utf8_lossy(&content[from..to]));
    };
    while i < content.len() {
        match content[i] {
            b'\\' => {
                flush(&mut out, seg, i);
                let escaped = content.get(i + 1).copied();
                match escaped {
                    Some(b'"') => out.push('"'),
                    Some(b'\\') => out.push('\\'),
                    Some(b'n') => out.push('\n'),
                    Some(b'u') => {
                        let hex = content
                            .get(i + 2..i + 6)
                            .filter(|h| h.iter().all(u8::is_ascii_hexdigit));
                        let Some(hex) = hex else {
                            let got =
                                String::from_utf8_lossy(&content[i..content.len().min(i + 6)])
                                    .into_owned();
                            return Err((base + i, LexErrorKind::BadUnicodeEscape(got)));
                        };
                        let hex = std::str::from_utf8(hex).expect("hex digits are ASCII");
                        let code = u32::from_str_radix(hex, 16).expect("4 hex digits fit in u32");
                        let Some(c) = char::from_u32(code) else {
                            return Err((
                                base + i,
                                LexErrorKind::BadUnicodeEscape(format!("\\u{hex}")),
                            ));
                        };
                        out.push(c);
                        i += 4;
                    }
                    _ => {
                        let c = escaped.map(|_| {
                            String::from_utf8_lossy(&content[i + 1..content.len().min(i + 5)])
                                .chars()
                                .next()
                                .unwrap_or(char::REPLACEMENT_CHARACTER)
                        });
                        return Err((base + i, LexErrorKind::BadEscape(c)));
                    }
                }
                i += 2;
                seg = i;
            }
            b'\r' => {
                flush(&mut out, seg, i);
                out.push('\n');
                i += if content.get(i + 1) == Some(&b'\n') {
                    2
                } else {
                    1
                };
                seg = i;
            }
            _ => i += 1,
        }
    }
    flush(&mut out, seg, content.len());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<TokenKind<'_>> {
        let mut lx = Lexer::new(text.as_bytes());
        let mut out = Vec::new();
        loop {
            let t = lx.next_token();
            if t.kind == TokenKind::End {
                return out;
            }
            out.push(t.kind);
            assert!(out.len() < 1000, "lexer made no progress on {text:?}");
        }
    }

    fn num(v: f64) -> TokenKind<'static> {
        TokenKind::Number(v)
    }

    #[test]
    fn number_forms() {
        assert_eq!(
            kinds("2.772e+04 5e+04 10 -28.936111"),
            vec![num(27720.0), num(5e4), num(10.0), num(-28.936111)]
        );
        assert_eq!(
            kinds("5. .5 -.5 +3"),
            vec![num(5.0), num(0.5), num(-0.5), num(3.0)]
        );
        // Two numbers with no separator (Celestia's tokenizer_test), and a number then a name.
        assert_eq!(kinds("+0+0.0"), vec![num(0.0), num(0.0)]);
        assert_eq!(kinds("1.5abc"), vec![num(1.5), TokenKind::Name("abc")]);
        // A dangling exponent is cut back to the mantissa and consumed.
        assert_eq!(
            kinds("1e 2e+ 3E-x"),
            vec![num(1.0), num(2.0), num(3.0), TokenKind::Name("x")]
        );
    }

    #[test]
    fn lone_signs_and_dots_are_errors_at_what_follows() {
        for (text, col) in [("-", 2), ("- 1", 2), (".", 2), ("+x", 2), ("-.", 3)] {
            let mut lx = Lexer::new(text.as_bytes());
            let t = lx.next_token();
            let TokenKind::Error(e) = t.kind else {
                panic!("{text:?}: {t:?}")
            };
            assert!(matches!(e.kind, LexErrorKind::LoneSign { .. }), "{text:?}");
            assert_eq!(column(text.as_bytes(), e.at), col, "{text:?}");
        }
    }

    #[test]
    fn out_of_range_number() {
        assert!(matches!(
            &kinds("1e999")[0],
            TokenKind::Error(LexError {
                kind: LexErrorKind::NumberOutOfRange(_),
                ..
            })
        ));
    }

    #[test]
    fn strings_and_escapes() {
        assert_eq!(kinds(r#""a b""#), vec![TokenKind::Str("a b".into())]);
        assert_eq!(
            kinds(r#""q\"\\\n\u03c9""#),
            vec![TokenKind::Str("q\"\\\nω".into())]
        );
        assert_eq!(
            kinds("\"a\r\nb\rc\""),
            vec![TokenKind::Str("a\nb\nc".into())]
        );
        let bad = b"\"a\xffb\"";
        let mut lx = Lexer::new(bad);
        assert_eq!(lx.next_token().kind, TokenKind::Str("a\u{FFFD}b".into()));
    }

    #[test]
    fn bad_escapes() {
        for text in [r#""\x""#, r#""\u12""#, r#""\uD800""#, "\"\\"] {
            let k = kinds(text);
            assert!(matches!(k[0], TokenKind::Error(_)), "{text:?}: {k:?}");
        }
    }

    #[test]
    fn unterminated_string_is_reported_at_end_of_file() {
        let text = "Galaxy \"M 31\n{";
        let mut lx = Lexer::new(text.as_bytes());
        lx.next_token();
        let t = lx.next_token();
        let TokenKind::Error(LexError {
            at,
            kind: LexErrorKind::UnterminatedString { opened },
        }) = t.kind
        else {
            panic!("{t:?}")
        };
        assert_eq!((at.line, column(text.as_bytes(), at)), (2, 2));
        assert_eq!((opened.line, column(text.as_bytes(), opened)), (1, 8));
        // A second string after it is known to be unterminated without rescanning.
        let mut lx2 = lx.clone();
        lx2.seek(Pos {
            offset: 7,
            line: 1,
            line_start: 0,
        });
        assert!(matches!(lx2.next_token().kind, TokenKind::Error(_)));
    }

    #[test]
    fn comments_whitespace_and_lines() {
        let text = "# c\r\n\tRA 1 # trailing\r\n\rDec\n";
        let mut lx = Lexer::new(text.as_bytes());
        let a = lx.next_token();
        assert_eq!((a.kind, a.start.line), (TokenKind::Name("RA"), 2));
        lx.next_token();
        let d = lx.next_token();
        assert_eq!(
            (d.kind, d.start.line, column(text.as_bytes(), d.start)),
            (TokenKind::Name("Dec"), 4, 1)
        );
    }

    #[test]
    fn bom_form_feed_comma_and_non_ascii_are_errors() {
        for text in ["\u{FEFF}", "\x0c", ",", "ω", "\u{00A0}"] {
            let k = kinds(text);
            assert_eq!(k.len(), 1, "{text:?}: {k:?}");
            assert!(matches!(k[0], TokenKind::Error(_)), "{text:?}");
        }
        let mut lx = Lexer::new(b"\xff\xfeA");
        assert!(matches!(
            lx.next_token().kind,
            TokenKind::Error(LexError {
                kind: LexErrorKind::InvalidUtf8(0xff),
                ..
            })
        ));
    }

    #[test]
    fn columns_count_chars() {
        let text = "\"ωωω\" x";
        let mut lx = Lexer::new(text.as_bytes());
        lx.next_token();
        let x = lx.next_token();
        assert_eq!(column(text.as_bytes(), x.start), 7);
    }
}
