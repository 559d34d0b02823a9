//! The ASCII encoding (`#celmodel__ascii`), read token by token as Celestia's
//! `AsciiModelLoader` does: names, numbers, quoted strings and `#` comments, separated by
//! any whitespace. CR, LF and CR LF each end a line (real files mix them: the community
//! `hltau.cmod` ends its vertex lines with CR and its header lines with LF), so every
//! error names the line and column a text editor shows.

use std::path::Path;

use super::{
    Attribute, BlendMode, CmodError, Encoding, Format, Location, Material, Mesh, Model,
    PrimitiveGroup, PrimitiveKind, Semantic, TextureSlot, Warning,
};

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Name(String),
    /// The value and whether it was written as an integer (no `.`, no exponent).
    Number(f64, bool),
    Str(String),
    End,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Name(n) => format!("`{n}`"),
            Tok::Number(v, _) => format!("the number {v}"),
            Tok::Str(s) => format!("the string \"{s}\""),
            Tok::End => "the end of the file".into(),
        }
    }
}

struct Lexer<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u32,
    col: u32,
}

impl<'a> Lexer<'a> {
    fn at(&self) -> Location {
        Location::Line {
            line: self.line,
            col: self.col,
        }
    }

    fn bump(&mut self) -> Option<u8> {
        let b = *self.bytes.get(self.pos)?;
        self.pos += 1;
        match b {
            b'\n' => {
                self.line += 1;
                self.col = 1;
            }
            // A CR ends the line unless an LF follows (then the LF does).
            b'\r' if self.bytes.get(self.pos) != Some(&b'\n') => {
                self.line += 1;
                self.col = 1;
            }
            b'\r' => {}
            _ => self.col += 1,
        }
        Some(b)
    }

    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }

    fn next(&mut self) -> Result<(Tok, Location), (Location, String)> {
        loop {
            match self.peek() {
                Some(b) if b.is_ascii_whitespace() => {
                    self.bump();
                }
                Some(b'#') => {
                    while !matches!(self.peek(), None | Some(b'\n' | b'\r')) {
                        self.bump();
                    }
                }
                _ => break,
            }
        }
        let at = self.at();
        let Some(b) = self.peek() else {
            return Ok((Tok::End, at));
        };
        if b.is_ascii_alphabetic() || b == b'_' {
            let start = self.pos;
            while self
                .peek()
                .is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
            {
                self.bump();
            }
            let name = String::from_utf8_lossy(&self.bytes[start..self.pos]).into_owned();
            return Ok((Tok::Name(name), at));
        }
        if b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.') {
            return self.number(at);
        }
        if b == b'"' {
            self.bump();
            let mut s = Vec::new();
            loop {
                match self.bump() {
                    None => {
                        return Err((at, "unterminated string: the file ends inside it".into()));
                    }
                    Some(b'"') => break,
                    Some(b'\\') => match self.bump() {
                        Some(c @ (b'"' | b'\\')) => s.push(c),
                        Some(b'n') => s.push(b'\n'),
                        Some(c) => {
                            return Err((
                                at,
                                format!("unknown escape \\{} in a string", char::from(c)),
                            ));
                        }
                        None => {
                            return Err((
                                at,
                                "unterminated string: the file ends inside it".into(),
                            ));
                        }
                    },
                    Some(b'\n' | b'\r') => {
                        return Err((at, "unterminated string: the line ends inside it".into()));
                    }
                    Some(c) => s.push(c),
                }
            }
            return Ok((Tok::Str(String::from_utf8_lossy(&s).into_owned()), at));
        }
        Err((
            at,
            if b.is_ascii_graphic() {
                format!("unexpected character `{}`", char::from(b))
            } else {
                format!("unexpected byte 0x{b:02x}")
            },
        ))
    }

    fn number(&mut self, at: Location) -> Result<(Tok, Location), (Location, String)> {
        let start = self.pos;
        let mut integral = true;
        if matches!(self.peek(), Some(b'-' | b'+')) {
            self.bump();
        }
        let mut digits = 0;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.bump();
            digits += 1;
        }
        if self.peek() == Some(b'.') {
            integral = false;
            self.bump();
            while self.peek().is_some_and(|c| c.is_ascii_digit()) {
                self.bump();
                digits += 1;
            }
        }
        if digits > 0 && matches!(self.peek(), Some(b'e' | b'E')) {
            integral = false;
            self.bump();
            if matches!(self.peek(), Some(b'-' | b'+')) {
                self.bump();
            }
            let mut exp = 0;
            while self.peek().is_some_and(|c| c.is_ascii_digit()) {
                self.bump();
                exp += 1;
            }
            if exp == 0 {
                return Err((at, "a number's exponent has no digits".into()));
            }
        }
        if self
            .peek()
            .is_some_and(|c| c.is_ascii_alphanumeric() || matches!(c, b'_' | b'.' | b'-' | b'+'))
        {
            // `1x.5`, `0.5.1`: one garbled word, reported whole where it starts.
            while self.peek().is_some_and(|c| c.is_ascii_graphic()) {
                self.bump();
            }
            let word = String::from_utf8_lossy(&self.bytes[start..self.pos]);
            return Err((at, format!("`{word}` is not a number")));
        }
        let text = std::str::from_utf8(&self.bytes[start..self.pos]).expect("ASCII digits");
        if digits == 0 {
            return Err((at, format!("`{text}` is not a number")));
        }
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok((Tok::Number(v, integral), at)),
            _ => Err((at, format!("`{text}` is not a finite number"))),
        }
    }
}

struct Parser<'a, 'w> {
    lex: Lexer<'a>,
    path: &'a Path,
    warnings: &'w mut Vec<Warning>,
}

type R<T> = Result<T, CmodError>;

impl Parser<'_, '_> {
    fn error(&self, at: Location, message: impl Into<String>) -> CmodError {
        CmodError::Syntax {
            path: self.path.to_owned(),
            at,
            message: message.into(),
        }
    }

    fn next(&mut self) -> R<(Tok, Location)> {
        self.lex.next().map_err(|(at, m)| self.error(at, m))
    }

    fn name(&mut self, what: &str) -> R<(String, Location)> {
        match self.next()? {
            (Tok::Name(n), at) => Ok((n, at)),
            (t, at) => Err(self.error(at, format!("expected {what}, found {}", t.describe()))),
        }
    }

    fn keyword(&mut self, kw: &str) -> R<Location> {
        match self.next()? {
            (Tok::Name(n), at) if n == kw => Ok(at),
            (t, at) => Err(self.error(at, format!("expected `{kw}`, found {}", t.describe()))),
        }
    }

    fn number(&mut self, what: &str) -> R<(f64, bool, Location)> {
        match self.next()? {
            (Tok::Number(v, int), at) => Ok((v, int, at)),
            (t, at) => Err(self.error(at, format!("expected {what}, found {}", t.describe()))),
        }
    }

    /// An integer in `lo..=hi`.
    fn integer(&mut self, what: &str, lo: i64, hi: i64) -> R<(i64, Location)> {
        let (v, int, at) = self.number(what)?;
        if !int || v < lo as f64 || v > hi as f64 {
            return Err(self.error(
                at,
                format!("expected {what} (an integer {lo}..={hi}), found {v}"),
            ));
        }
        Ok((v as i64, at))
    }

    fn model(&mut self) -> R<Model> {
        let mut model = Model {
            encoding: Encoding::Ascii,
            materials: Vec::new(),
            meshes: Vec::new(),
        };
        loop {
            match self.next()? {
                (Tok::End, _) => break,
                (Tok::Name(n), at) if n == "material" => {
                    if !model.meshes.is_empty() {
                        return Err(self.error(at, "materials must be defined before meshes"));
                    }
                    model.materials.push(self.material()?);
                }
                (Tok::Name(n), at) if n == "mesh" => {
                    let mesh = self.mesh(at, model.materials.len())?;
                    model.meshes.push(mesh);
                }
                (t, at) => {
                    return Err(self.error(
                        at,
                        format!("expected `material` or `mesh`, found {}", t.describe()),
                    ));
                }
            }
        }
        Ok(model)
    }

    fn material(&mut self) -> R<Material> {
        let mut m = Material::default();
        loop {
            let (prop, at) = self.name("a material property or `end_material`")?;
            if prop == "end_material" {
                return Ok(m);
            }
            if let Some(slot) = TextureSlot::from_ascii(&prop) {
                match self.next()? {
                    (Tok::Str(s), _) => m.maps[slot as usize] = Some(s),
                    (t, at) => {
                        return Err(self.error(
                            at,
                            format!(
                                "expected a texture file name in quotes, found {}",
                                t.describe()
                            ),
                        ));
                    }
                }
                continue;
            }
            match prop.as_str() {
                "blend" => {
                    let (mode, at) = self.name("a blend mode (normal, add, premultiplied)")?;
                    m.blend = BlendMode::from_ascii(&mode).ok_or_else(|| {
                        self.error(
                            at,
                            format!("unknown blend mode `{mode}` (normal, add, premultiplied)"),
                        )
                    })?;
                }
                "opacity" => m.opacity = self.number("the opacity")?.0 as f32,
                "specpower" => m.specular_power = self.number("the specular power")?.0 as f32,
                _ => {
                    // Celestia reads three numbers for any other property and keeps them
                    // only for the three colours.
                    let mut c = [0f32; 3];
                    for v in &mut c {
                        *v = self.number(&format!("a {prop} colour component"))?.0 as f32;
                    }
                    match prop.as_str() {
                        "diffuse" => m.diffuse = c,
                        "specular" => m.specular = c,
                        "emissive" => m.emissive = c,
                        _ => self.warnings.push(Warning {
                            path: self.path.to_owned(),
                            at: Some(at),
                            message: format!(
                                "unknown material property `{prop}`: its three numbers are \
                                 ignored, as Celestia does"
                            ),
                        }),
                    }
                }
            }
        }
    }

    fn mesh(&mut self, at: Location, materials: usize) -> R<Mesh> {
        self.keyword("vertexdesc")?;
        let mut attributes = Vec::new();
        loop {
            let (name, at) = self.name("a vertex attribute or `end_vertexdesc`")?;
            if name == "end_vertexdesc" {
                break;
            }
            let semantic = Semantic::from_ascii(&name).ok_or_else(|| {
                self.error(
                    at,
                    format!(
                        "unknown vertex attribute `{name}` (position, normal, color0, color1, \
                         tangent, texcoord0..texcoord3, pointsize)"
                    ),
                )
            })?;
            let (fmt, at) = self.name("a vertex format (f1, f2, f3, f4, ub4)")?;
            let format = Format::from_ascii(&fmt).ok_or_else(|| {
                self.error(
                    at,
                    format!("unknown vertex format `{fmt}` (f1, f2, f3, f4, ub4)"),
                )
            })?;
            if attributes.len() == 16 {
                return Err(self.error(at, "more than 16 attributes in a vertex description"));
            }
            attributes.push(Attribute { semantic, format });
        }
        if attributes.is_empty() {
            return Err(self.error(at, "the vertex description is empty"));
        }
        self.keyword("vertices")?;
        let (count, count_at) = self.integer("the vertex count", 1, u32::MAX as i64)?;
        let count = count as u32;
        // Each value takes at least two bytes of text; a garbled count must not allocate
        // more than the file could hold.
        let remaining = (self.lex.bytes.len() - self.lex.pos) / 2;
        let n_values = count as usize * attributes.len();
        let mut values = Vec::with_capacity(n_values.min(remaining));
        for v in 0..count {
            for a in &attributes {
                let mut val = [0f32; 4];
                for (c, slot) in val.iter_mut().enumerate().take(a.format.components()) {
                    let what = || {
                        format!(
                            "value {} of {} ({}) of vertex {v} of {count} (declared at {count_at})",
                            c + 1,
                            a.semantic.name(),
                            a.format.name()
                        )
                    };
                    *slot = if a.format == Format::UByte4 {
                        self.integer(&what(), 0, 255)?.0 as f32
                    } else {
                        self.number(&what())?.0 as f32
                    };
                }
                values.push(val);
            }
        }
        let mut groups = Vec::new();
        loop {
            let (name, at) = self.name("a primitive group or `end_mesh`")?;
            if name == "end_mesh" {
                break;
            }
            let kind = PrimitiveKind::from_ascii(&name).ok_or_else(|| {
                self.error(
                    at,
                    format!(
                        "unknown primitive group `{name}` (trilist, tristrip, trifan, linelist, \
                         linestrip, points, sprites)"
                    ),
                )
            })?;
            let (mat, mat_at) = self.integer("a material index", -1, u32::MAX as i64 - 1)?;
            let material = u32::try_from(mat).ok();
            if let Some(m) = material
                && m as usize >= materials
            {
                self.warnings.push(Warning {
                    path: self.path.to_owned(),
                    at: Some(mat_at),
                    message: format!(
                        "material index {m} but the model defines {materials}; the group draws \
                         with the default material"
                    ),
                });
            }
            let (n, _) = self.integer("the index count", 0, u32::MAX as i64)?;
            let remaining = (self.lex.bytes.len() - self.lex.pos) / 2;
            let mut indices = Vec::with_capacity((n as usize).min(remaining));
            for i in 0..n {
                let (ix, _) = self.integer(
                    &format!(
                        "index {} of {n} of this {name} group (below {count})",
                        i + 1
                    ),
                    0,
                    count as i64 - 1,
                )?;
                indices.push(ix as u32);
            }
            groups.push(PrimitiveGroup {
                kind,
                material,
                indices,
                at,
            });
        }
        Ok(Mesh {
            attributes,
            vertex_count: count,
            values,
            groups,
            at,
        })
    }
}

/// Parses a whole file whose first 16 bytes are the ASCII header.
pub(super) fn parse(bytes: &[u8], path: &Path, warnings: &mut Vec<Warning>) -> R<Model> {
    let mut p = Parser {
        lex: Lexer {
            bytes,
            pos: 16,
            line: 1,
            col: 17,
        },
        path,
        warnings,
    };
    p.model()
}
