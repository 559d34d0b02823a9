//! The `.dsc` grammar (reference §a) on top of [`super::lexer`], with error recovery.
//!
//! ```text
//! file  := entry*
//! entry := TypeName String hash
//! hash  := '{' ( Name units? value )* '}'
//! units := '<' Name* '>'
//! value := Number | String | 'true' | 'false' | '[' value* ']' | hash
//! ```
//!
//! Celestia aborts the rest of the file at the first syntax error. Here (SPEC §1.1) the error
//! is reported with its position and the parser **resynchronises**: it looks, line by line, for
//! the next `Name "String" {` at the start of a line and carries on from there. Resync scans
//! lines afresh instead of trusting the token stream, so a missing or stray `"` (which flips
//! what is inside and outside strings) loses only the object it is in. After an error in an
//! object's name or body the scan starts on the line after that object's header, because the error may be
//! noticed well after the damage (a missing `"` swallows text up to the next quote); body
//! lines themselves never look like a header, since a `{` never follows `Key "value"`.
//!
//! Some real files leave out the type keyword and put the class in a `Type` property instead
//! (`"Andromeda Galaxy" { Type "Galaxy" … }`). Each such object is an error with a hint that
//! shows the Celestia form; where its `Type` names a deep-sky class the intent is plain, and
//! the object is recovered as that class (as an object with a catalog number before its type
//! is). Resync also stops at such untyped headers, so one of them does not hide the rest of
//! the file.
//!
//! The objects are handed to a callback ([`super::object`] turns them into deep-sky objects).

use std::borrow::Cow;

use super::Diags;
use super::astro::{Unit, Units};
use super::lexer::{LexError, LexErrorKind, Lexer, Pos, Token, TokenKind};
use super::object::{GalaxyType, NebulaType, ObjectType};

/// Arrays and hashes nested deeper than this are an error (recursion must not overflow the
/// stack on hostile input such as a million `[`).
const MAX_NESTING: u32 = 32;

/// One `Key <units> value` of a hash. Only the first occurrence of a key is kept.
#[derive(Debug)]
pub struct Entry<'a> {
    pub key: &'a str,
    pub key_pos: Pos,
    pub units: Units,
    pub value: Value<'a>,
    pub value_pos: Pos,
}

#[derive(Debug)]
pub enum Value<'a> {
    Number(f64),
    Str(Cow<'a, str>),
    Bool(bool),
    Array(Vec<(Value<'a>, Pos)>),
    Hash(Vec<Entry<'a>>),
}

impl Value<'_> {
    /// How a value is named in "found …" messages.
    pub fn describe(&self) -> String {
        match self {
            Value::Number(_) => "a number".into(),
            Value::Str(_) => "a string".into(),
            Value::Bool(_) => "a boolean".into(),
            Value::Array(items) => match items.len() {
                1 => "an array of 1 value".into(),
                n => format!("an array of {n} values"),
            },
            Value::Hash(entries) => format!("a `{{…}}` group of {} keys", entries.len()),
        }
    }
}

/// A syntactically valid entry: `TypeName "name" { body }`.
#[derive(Debug)]
pub struct RawObject<'a> {
    pub type_name: &'a str,
    pub type_pos: Pos,
    pub name: Cow<'a, str>,
    pub body: Vec<Entry<'a>>,
}

impl RawObject<'_> {
    /// Where `key`'s value is, for a warning about it (the header when the key is absent).
    pub fn value_pos(&self, key: &str) -> Pos {
        self.body
            .iter()
            .find(|e| e.key == key)
            .map_or(self.type_pos, |e| e.value_pos)
    }
}

/// A syntax error that ends the current object.
pub(crate) struct Fail {
    pub at: Pos,
    pub message: String,
}

/// The parser state; `.stc` files ([`super::stars::stc`]) drive it with their own headers
/// and share the value grammar, messages and limits through [`Parser::hash_body`].
pub(crate) struct Parser<'a, 'd> {
    pub lex: Lexer<'a>,
    pub diags: &'d mut Diags<'a>,
}

/// Parses a whole file, calling `on_object` for every syntactically valid entry in order and
/// recording syntax errors (and unit or duplicate-key warnings) in `diags`.
pub fn parse<'a>(
    bytes: &'a [u8],
    diags: &mut Diags<'a>,
    mut on_object: impl FnMut(RawObject<'a>, &mut Diags<'a>),
) {
    let mut p = Parser {
        lex: Lexer::new(bytes),
        diags,
    };
    while let Some(obj) = p.next_object() {
        on_object(obj, p.diags);
    }
}

impl<'a, 'd> Parser<'a, 'd> {
    pub fn new(bytes: &'a [u8], diags: &'d mut Diags<'a>) -> Self {
        Parser {
            lex: Lexer::new(bytes),
            diags,
        }
    }
}

impl<'a> Parser<'a, '_> {
    fn loc(&self, pos: Pos) -> String {
        self.diags.loc(pos)
    }

    /// The next valid object, or None at the end of the file. Errors are reported on the way.
    fn next_object(&mut self) -> Option<RawObject<'a>> {
        loop {
            let t = self.lex.next_token();
            let type_name = match t.kind {
                TokenKind::End => return None,
                TokenKind::Name(n) => n,
                TokenKind::Error(ref e) => {
                    let message = self.lex_message(e);
                    self.diags.error(e.at, message);
                    self.resync(resume_point(&t))?;
                    continue;
                }
                TokenKind::Str(ref name) if self.next_is_group() => {
                    let name = name.clone();
                    match self.untyped(t.start, name) {
                        Some(obj) => return Some(obj),
                        None => continue,
                    }
                }
                _ => {
                    let found = self.describe(&t);
                    self.diags.error(
                        t.start,
                        format!("expected an object type (Galaxy, Globular, Nebula or OpenCluster), found {found}"),
                    );
                    self.resync(resume_point(&t))?;
                    continue;
                }
            };

            let name_tok = self.lex.next_token();
            let name = match name_tok.kind {
                TokenKind::Str(s) => s,
                TokenKind::Error(ref e) => {
                    let message = self.lex_message(e);
                    self.diags.error(e.at, message);
                    self.resync(resume_point(&name_tok))?;
                    continue;
                }
                _ if ["Add", "Modify", "Replace"]
                    .iter()
                    .any(|d| d.eq_ignore_ascii_case(type_name)) =>
                {
                    // The damage is the disposition word itself: report it there and go on
                    // with the object written after it.
                    self.diags.error(
                        t.start,
                        format!(
                            "`{type_name}` is not supported: Celestia's .dsc grammar has no Add/Modify/Replace \
                             dispositions (the object after it is loaded as written)"
                        ),
                    );
                    self.resync(resume_point(&name_tok))?;
                    continue;
                }
                _ => {
                    let found = self.describe(&name_tok);
                    self.diags.error(
                        name_tok.start,
                        format!("expected the object's name (a string in quotes) after `{type_name}`, found {found}"),
                    );
                    self.resync(resume_point(&name_tok))?;
                    continue;
                }
            };

            let open = self.lex.next_token();
            match open.kind {
                TokenKind::BeginGroup => {}
                TokenKind::Error(ref e) => {
                    let message = format!("{}; object \"{name}\" dropped", self.lex_message(e));
                    self.diags.error(e.at, message);
                    self.resync(inside(name_tok.start))?;
                    continue;
                }
                _ => {
                    let found = self.describe(&open);
                    self.diags.error(
                        open.start,
                        format!(
                            "expected `{{` after the name \"{name}\", found {found}; object dropped"
                        ),
                    );
                    self.resync(inside(name_tok.start))?;
                    continue;
                }
            }

            match self.hash_body(open.start, 1) {
                Ok(body) => {
                    return Some(RawObject {
                        type_name,
                        type_pos: t.start,
                        name,
                        body,
                    });
                }
                Err(fail) => {
                    self.diags.error(
                        fail.at,
                        format!(
                            "{}; object \"{name}\" (line {}) dropped",
                            fail.message, t.start.line
                        ),
                    );
                    // The damage may lie anywhere after the header, even in the name string if
                    // it runs across lines (a lost closing quote): scan from the header's line.
                    self.resync(inside(name_tok.start))?;
                }
            }
        }
    }

    /// Whether the next token is `{` (comments and spaces before it are skipped).
    fn next_is_group(&mut self) -> bool {
        self.lex.skip_trivia();
        self.lex.bytes().get(self.lex.pos().offset) == Some(&b'{')
    }

    /// `"Name" { … }` without a type keyword, the lexer just after the name: always an error
    /// (with the Celestia form as a hint); recovered as the class its `Type` property names,
    /// if it names one. None when the object is dropped (the lexer is then after it, or
    /// resynchronised).
    fn untyped(&mut self, at: Pos, name: Cow<'a, str>) -> Option<RawObject<'a>> {
        let open = self.lex.next_token();
        let mut body = match self.hash_body(open.start, 1) {
            Ok(body) => body,
            Err(fail) => {
                self.diags.error(
                    fail.at,
                    format!(
                        "{}; object \"{name}\" (line {}) dropped",
                        fail.message, at.line
                    ),
                );
                let _ = self.resync(inside(at));
                return None;
            }
        };
        let type_value = body.iter().position(|e| e.key == "Type").and_then(|i| {
            let Value::Str(s) = &body[i].value else {
                return None;
            };
            Some((i, s.to_string()))
        });
        let class = type_value
            .as_ref()
            .and_then(|(i, t)| ObjectType::from_type_name(t).map(|c| (*i, c)));
        match class {
            Some((i, class)) => {
                let written = type_value.map(|(_, t)| t).unwrap_or_default();
                self.diags.error(
                    at,
                    format!(
                        "object \"{name}\" has no type keyword before its name; Celestia writes \
                         `{class} \"{name}\" {{`: loaded as a {class} from its `Type \"{written}\"`"
                    ),
                );
                // The property named the class, not a galaxy or nebula subtype.
                body.remove(i);
                Some(RawObject {
                    type_name: class.as_str(),
                    type_pos: at,
                    name,
                    body,
                })
            }
            None => {
                // A subtype still tells which class was meant, for the hint.
                let guess = type_value.as_ref().and_then(|(_, t)| {
                    if GalaxyType::parse(t).is_some() {
                        Some(ObjectType::Galaxy)
                    } else if NebulaType::parse(t).is_some() {
                        Some(ObjectType::Nebula)
                    } else {
                        None
                    }
                });
                let hint = match (guess, &type_value) {
                    (Some(class), Some((_, t))) => format!(
                        "`{class} \"{name}\" {{`; object dropped (its `Type \"{t}\"` is a \
                         {} subtype, not a class)",
                        class.as_str().to_lowercase()
                    ),
                    _ => format!(
                        "`Galaxy \"{name}\" {{` (or Globular, Nebula, OpenCluster); object dropped \
                         (no `Type` property names its class)"
                    ),
                };
                self.diags.error(
                    at,
                    format!(
                        "object \"{name}\" has no type keyword before its name; Celestia writes {hint}"
                    ),
                );
                None
            }
        }
    }

    /// Moves the lexer to the next line (or `from` itself) that starts with
    /// `Name "String" {` (or `"String" {`, an untyped header); None (and the lexer at the
    /// end) when there is none.
    fn resync(&mut self, from: Pos) -> Option<()> {
        self.resync_to(from, header_at)
    }

    /// Moves the lexer to the first line from `from` (or `from` itself) where `header`
    /// finds an entry's start; None (and the lexer at the end) when there is none. The
    /// line walk of every catalog grammar's recovery (`.dsc` here, `.stc` in
    /// `stars::stc`), CRLF, LF and lone CR alike.
    pub(crate) fn resync_to(
        &mut self,
        from: Pos,
        header: impl Fn(&[u8], Pos) -> Option<Pos>,
    ) -> Option<()> {
        let bytes = self.lex.bytes();
        let mut cand = from;
        loop {
            if let Some(at) = header(bytes, cand) {
                self.lex.seek(at);
                return Some(());
            }
            let rest = &bytes[cand.offset.min(bytes.len())..];
            let Some(i) = rest.iter().position(|&b| b == b'\n' || b == b'\r') else {
                self.lex.seek(Pos {
                    offset: bytes.len(),
                    ..cand
                });
                return None;
            };
            let mut end = cand.offset + i;
            if bytes[end] == b'\r' && bytes.get(end + 1) == Some(&b'\n') {
                end += 1;
            }
            cand = Pos {
                offset: end + 1,
                line: cand.line + 1,
                line_start: end + 1,
            };
        }
    }

    pub fn hash_body(&mut self, open: Pos, depth: u32) -> Result<Vec<Entry<'a>>, Fail> {
        let mut entries: Vec<Entry<'a>> = Vec::with_capacity(12);
        loop {
            let t = self.lex.next_token();
            match t.kind {
                TokenKind::EndGroup => return Ok(entries),
                TokenKind::Name(key) => {
                    let mut vt = self.lex.next_token();
                    let mut units = Units::default();
                    if vt.kind == TokenKind::BeginUnits {
                        units = self.units(vt.start)?;
                        vt = self.lex.next_token();
                    }
                    let value_pos = vt.start;
                    let value = self.value(vt, depth, key)?;
                    if let Some(first) = entries.iter().find(|e| e.key == key) {
                        let message = format!(
                            "duplicate key `{key}` ignored: the first one (at {}) is kept, as in Celestia",
                            self.loc(first.key_pos)
                        );
                        self.diags.warning(t.start, message);
                    } else {
                        entries.push(Entry {
                            key,
                            key_pos: t.start,
                            units,
                            value,
                            value_pos,
                        });
                    }
                }
                TokenKind::End => {
                    return Err(Fail {
                        at: t.start,
                        message: format!(
                            "unterminated `{{` (opened at {}): the file ends inside it",
                            self.loc(open)
                        ),
                    });
                }
                TokenKind::Error(ref e) => return Err(self.lex_fail(e)),
                _ => {
                    let found = self.describe(&t);
                    return Err(Fail {
                        at: t.start,
                        message: format!("expected a key or `}}`, found {found}"),
                    });
                }
            }
        }
    }

    fn units(&mut self, open: Pos) -> Result<Units, Fail> {
        let mut units = Units::default();
        loop {
            let t = self.lex.next_token();
            match t.kind {
                TokenKind::EndUnits => return Ok(units),
                // As in Celestia's readUnits, the last unit of each dimension wins.
                TokenKind::Name(name) => match Unit::from_name(name) {
                    Some(Unit::Length(l)) => units.length = Some(l),
                    Some(Unit::Angle(a)) => units.angle = Some(a),
                    Some(Unit::Time | Unit::Mass) => units.other = true,
                    None => self.diags.warning(
                        t.start,
                        format!(
                            "unknown unit `{name}` ignored (known: km m cm rE rJ rS au AU ly pc kpc Mpc, \
                             mas arcsec arcmin deg hRA rad, s min h d y, kg mE mJ)"
                        ),
                    ),
                },
                TokenKind::End => {
                    return Err(Fail {
                        at: t.start,
                        message: format!("unterminated `<` (opened at {}): the file ends inside it", self.loc(open)),
                    });
                }
                TokenKind::Error(ref e) => return Err(self.lex_fail(e)),
                _ => {
                    // Celestia skips such tokens and would read on to the next `>` anywhere in the
                    // file (or loop forever at its end); a unit list is only names.
                    let found = self.describe(&t);
                    return Err(Fail {
                        at: t.start,
                        message: format!(
                            "expected a unit name or `>` to close the `<` at {}, found {found}",
                            self.loc(open)
                        ),
                    });
                }
            }
        }
    }

    fn value(&mut self, t: Token<'a>, depth: u32, key: &str) -> Result<Value<'a>, Fail> {
        match t.kind {
            TokenKind::Number(v) => Ok(Value::Number(v)),
            TokenKind::Str(s) => Ok(Value::Str(s)),
            TokenKind::Name("true") => Ok(Value::Bool(true)),
            TokenKind::Name("false") => Ok(Value::Bool(false)),
            TokenKind::Name(word) => Err(Fail {
                at: t.start,
                message: format!(
                    "`{word}` is not a value for `{key}`: strings need quotes, and booleans are lower-case `true` or `false`"
                ),
            }),
            TokenKind::BeginArray | TokenKind::BeginGroup if depth >= MAX_NESTING => Err(Fail {
                at: t.start,
                message: format!("values nested more than {MAX_NESTING} deep"),
            }),
            TokenKind::BeginArray => {
                let mut items = Vec::with_capacity(3);
                loop {
                    let item = self.lex.next_token();
                    match item.kind {
                        TokenKind::EndArray => return Ok(Value::Array(items)),
                        TokenKind::End => {
                            return Err(Fail {
                                at: item.start,
                                message: format!(
                                    "unterminated `[` (opened at {}): the file ends inside it",
                                    self.loc(t.start)
                                ),
                            });
                        }
                        _ => {
                            let pos = item.start;
                            items.push((self.value(item, depth + 1, key)?, pos));
                        }
                    }
                }
            }
            TokenKind::BeginGroup => Ok(Value::Hash(self.hash_body(t.start, depth + 1)?)),
            TokenKind::Error(ref e) => Err(self.lex_fail(e)),
            _ => {
                let found = self.describe(&t);
                Err(Fail {
                    at: t.start,
                    message: format!("expected a value for `{key}`, found {found}"),
                })
            }
        }
    }

    fn lex_fail(&self, e: &LexError) -> Fail {
        Fail {
            at: e.at,
            message: self.lex_message(e),
        }
    }

    pub fn lex_message(&self, e: &LexError) -> String {
        match &e.kind {
            LexErrorKind::UnexpectedChar(',') => {
                "unexpected character `,`: array values are separated by spaces, not commas".into()
            }
            LexErrorKind::UnexpectedChar(c) if c.is_ascii_graphic() => format!("unexpected character `{c}`"),
            LexErrorKind::UnexpectedChar(c) if c.is_ascii() || c.is_whitespace() => format!(
                "unexpected character U+{:04X} (only space, tab, CR and LF count as whitespace)",
                u32::from(*c)
            ),
            LexErrorKind::UnexpectedChar(c) => {
                format!("unexpected character `{c}` (U+{:04X}): only strings may contain non-ASCII text", u32::from(*c))
            }
            LexErrorKind::InvalidUtf8(b) => format!("invalid UTF-8 byte 0x{b:02X} outside a string"),
            LexErrorKind::ByteOrderMark => {
                "UTF-8 byte order mark (U+FEFF) is not allowed (Celestia rejects the file; Nebulon skips it)".into()
            }
            LexErrorKind::LoneSign { sign, found } => {
                format!("expected a digit after `{sign}`, found {}", describe_char(*found))
            }
            LexErrorKind::NumberOutOfRange(text) => format!("number `{text}` is out of range"),
            LexErrorKind::UnterminatedString { opened } => format!(
                "unterminated string (opened at {}): no closing `\"` before the end of the file",
                self.loc(*opened)
            ),
            LexErrorKind::BadEscape(Some(c)) => {
                let shown = if c.is_control() { format!("U+{:04X}", u32::from(*c)) } else { c.to_string() };
                format!("invalid escape `\\{shown}` in a string (allowed: \\\", \\\\, \\n and \\uXXXX)")
            }
            LexErrorKind::BadEscape(None) => "a `\\` ends the file inside a string".into(),
            LexErrorKind::BadUnicodeEscape(text) => {
                format!("invalid Unicode escape `{text}`: expected \\u and 4 hex digits naming a character")
            }
        }
    }

    /// How a token is named in "found …" messages.
    pub fn describe(&self, t: &Token<'_>) -> String {
        let source = || {
            let bytes = self.lex.bytes();
            String::from_utf8_lossy(&bytes[t.start.offset..t.end.offset.min(bytes.len())])
                .into_owned()
        };
        match &t.kind {
            TokenKind::Name(n) => format!("`{n}`"),
            TokenKind::Number(_) => format!("the number `{}`", source()),
            TokenKind::Str(s) => {
                let mut shown: String = s.chars().take(24).collect();
                if s.chars().nth(24).is_some() {
                    shown.push('…');
                }
                format!("the string \"{}\"", shown.replace('\n', "\\n"))
            }
            TokenKind::BeginGroup => "`{`".into(),
            TokenKind::EndGroup => "`}`".into(),
            TokenKind::BeginArray => "`[`".into(),
            TokenKind::EndArray => "`]`".into(),
            TokenKind::BeginUnits => "`<`".into(),
            TokenKind::EndUnits => "`>`".into(),
            TokenKind::Equals => "`=`".into(),
            TokenKind::Bar => "`|`".into(),
            TokenKind::Error(e) => self.lex_message(e),
            TokenKind::End => "the end of the file".into(),
        }
    }
}

fn describe_char(c: Option<char>) -> String {
    match c {
        None => "the end of the file".into(),
        Some(' ') => "a space".into(),
        Some('\t') => "a tab".into(),
        Some('\n' | '\r') => "the end of the line".into(),
        Some(c) if c.is_ascii_graphic() => format!("`{c}`"),
        Some(c) => format!("U+{:04X}", u32::from(c)),
    }
}

/// Just after the first byte of a token that starts with an ASCII byte (such as a `"`): resync
/// from there tries the rest of that line and then every line after it.
pub(crate) fn inside(start: Pos) -> Pos {
    Pos {
        offset: start.offset + 1,
        ..start
    }
}

/// Where resync starts after an unexpected token: at a name (it may begin the next header, as
/// the `Galaxy` after `Modify` does), just inside a string (a stray `"` before a header on the
/// same line), else after the token.
fn resume_point(t: &Token<'_>) -> Pos {
    let is_string = matches!(
        &t.kind,
        TokenKind::Str(_)
            | TokenKind::Error(LexError {
                kind: LexErrorKind::UnterminatedString { .. }
                    | LexErrorKind::BadEscape(_)
                    | LexErrorKind::BadUnicodeEscape(_),
                ..
            })
    );
    match t.kind {
        TokenKind::Name(_) => t.start,
        _ if is_string => inside(t.start),
        _ => t.end,
    }
}

/// If `Name "String" {` starts at `at` (after spaces or tabs), the position of the name. The
/// string must close on the same line, which keeps each probe short: resync stays linear.
fn header_at(bytes: &[u8], at: Pos) -> Option<Pos> {
    let mut i = at.offset;
    while let Some(b' ' | b'\t') = bytes.get(i) {
        i += 1;
    }
    let name_start = i;
    // The type name; absent in an untyped header (`"String" {`), reported when it is parsed.
    if matches!(bytes.get(i), Some(b'A'..=b'Z' | b'a'..=b'z' | b'_')) {
        while let Some(b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'_') = bytes.get(i) {
            i += 1;
        }
        while let Some(b' ' | b'\t') = bytes.get(i) {
            i += 1;
        }
    }
    if bytes.get(i) != Some(&b'"') {
        return None;
    }
    i += 1;
    loop {
        match bytes.get(i)? {
            b'"' => break,
            b'\n' | b'\r' => return None,
            b'\\' => {
                if matches!(bytes.get(i + 1), None | Some(b'\n' | b'\r')) {
                    return None;
                }
                i += 2;
            }
            _ => i += 1,
        }
    }
    let mut after = Lexer::new(bytes);
    after.seek(Pos {
        offset: i + 1,
        ..at
    });
    after.skip_trivia();
    (bytes.get(after.pos().offset) == Some(&b'{')).then_some(Pos {
        offset: name_start,
        ..at
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn run(text: &str) -> (Vec<String>, Vec<String>) {
        let mut diags = Diags::new(text.as_bytes(), Path::new("t.dsc"));
        let mut names = Vec::new();
        parse(text.as_bytes(), &mut diags, |o, _| {
            names.push(format!("{} {}", o.type_name, o.name));
        });
        (names, diags.list.iter().map(|d| d.to_string()).collect())
    }

    #[test]
    fn header_probe() {
        let b = b"  Galaxy \"A\" # c\n\n {";
        assert_eq!(header_at(b, Pos::START).map(|p| p.offset), Some(2));
        assert_eq!(header_at(b"Type \"SBc\"\nRA 1", Pos::START), None);
        assert_eq!(header_at(b"Galaxy \"A\nB\" {", Pos::START), None);
        assert_eq!(
            header_at(b"Galaxy \"A\\\"B\" {", Pos::START).map(|p| p.offset),
            Some(0)
        );
    }

    #[test]
    fn values_units_and_nesting() {
        let (names, diags) =
            run("Nebula \"N\" { Position <pc kpc> [1 2 3] Visible false Sub { A [\"x\" [1]] } }");
        assert_eq!(names, vec!["Nebula N"]);
        assert!(diags.is_empty(), "{diags:?}");
    }

    #[test]
    fn recovery_after_body_error_keeps_the_next_object() {
        let text = "Galaxy \"A\"\n{\n  RA 1,2\n}\nGalaxy \"B\"\n{\n}\n";
        let (names, diags) = run(text);
        assert_eq!(names, vec!["Galaxy B"]);
        assert_eq!(diags.len(), 1);
        assert!(
            diags[0].starts_with("t.dsc:3:7: error: unexpected character `,`"),
            "{diags:?}"
        );
        assert!(
            diags[0].ends_with("object \"A\" (line 1) dropped"),
            "{diags:?}"
        );
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let text = format!(
            "Galaxy \"A\" {{ K {} }}\nGalaxy \"B\" {{ }}\n",
            "[".repeat(100_000)
        );
        let (names, diags) = run(&text);
        assert_eq!(names, vec!["Galaxy B"]);
        assert!(diags[0].contains("nested more than 32 deep"), "{diags:?}");
    }
}
