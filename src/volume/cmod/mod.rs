//! Celestia's `.cmod` models, read so that their point-sprite nebulae can become emission
//! volumes. Celestia has no volumes: a 3-D nebula there is a `.cmod` model of point sprites
//! (a position, a size and a colour per vertex, drawn with a soft sprite texture). This
//! module reads both encodings as Celestia's `src/celmodel/modelfile.cpp` defines them
//! ([`ascii`]: `#celmodel__ascii`, [`binary`]: `#celmodel_binary`), [`splat`] turns the
//! sprites into a `.vol` the raymarcher streams like any other, and [`look`] draws the
//! sprites the way Celestia does, as the reference the volume is compared with.
//! Nothing here touches the GPU.
//!
//! # The format (as Celestia reads it)
//! A model is `{ material } { mesh }`: every material comes before the first mesh.
//! - A material has a diffuse, specular and emissive colour (default black), a specular
//!   power (1), an opacity (1), a blend mode (`normal`, `add`, `premultiplied`; default
//!   `normal`) and up to four texture maps (`texture0`, `normalmap`, `specularmap`,
//!   `emissivemap`).
//! - A mesh has a vertex description (attributes in any order: `position`, `color0`,
//!   `color1`, `normal`, `tangent`, `texcoord0`–`texcoord3`, `pointsize`, each `f1`–`f4`
//!   or `ub4`), a vertex pool (`vertices N` then the values vertex by vertex, attribute
//!   by attribute) and primitive groups (`trilist`, `tristrip`, `trifan`, `linelist`,
//!   `linestrip`, `points`, `sprites`), each with a material index (`-1`: none) and its
//!   vertex indices (each below the vertex count).
//! - Binary files use the same structure with little-endian 16-bit tokens (1001
//!   `material` … 1015 `blend`), 16-bit semantic/format/primitive numbers, 32-bit counts
//!   and indices and 32-bit floats; `ub4` is four raw bytes.
//!
//! # What Nebulon does with it
//! Only `points` and `sprites` groups are splatted. Triangle and line groups are read and
//! reported as "not drawn" (a located [`Warning`]); the model still converts. Any file
//! that does not follow the grammar, is cut short or is empty is a [`CmodError`] with its
//! location (`line:col` for ASCII, the byte offset for binary), never a panic.
//!
//! # How Celestia places and draws a sprite model (read from Celestia's sources)
//! - `Model::normalize` (`celmodel/model.cpp`, called by the geometry manager for every
//!   nebula mesh): the bounding box of all meshes, where a vertex with a `pointsize`
//!   counts as the cube `position ± pointsize`, is centred on the origin and scaled by
//!   `2 / longest edge`, point sizes included, so the model fills `[-1, 1]` on its longest
//!   axis. `NebulaRenderer::renderNebula` then draws it with `translate · scale(Radius) ·
//!   rotate(orientation)`: the longest half-edge of the box is `Radius`, exactly the box
//!   Nebulon gives a volume (SPEC §2). See [`Placement`].
//! - Sprite size: the point-size scale is `2·Radius / pixelSize` (`pixelSize` = the angle
//!   of one pixel) and the vertex shader sets `gl_PointSize = pointScale · pointsize /
//!   distance`, so a sprite is a screen-aligned square whose side is `2·pointsize` in
//!   normalised model units: `pointsize` is the sprite's half-width, matching the bounding
//!   box rule above. The texture spans the whole square (`gl_PointCoord`).
//! - Colour: the unlit ("emissive model") shader writes `vec4(color0.rgb, opacity) ·
//!   texture(gl_PointCoord)`, with the material's diffuse colour when the vertices have no
//!   `color0` (the emissive colour is not used). Blending: `normal` is `SRC_ALPHA,
//!   ONE_MINUS_SRC_ALPHA`, `add` is `SRC_ALPHA, ONE`, `premultiplied` is `ONE,
//!   ONE_MINUS_SRC_ALPHA`; sprites are drawn in file order, unsorted.

pub mod ascii;
pub mod binary;
pub mod look;
pub mod splat;

use std::fmt;
use std::path::{Path, PathBuf};

/// The first 16 bytes of an ASCII model.
pub const ASCII_HEADER: &[u8; 16] = b"#celmodel__ascii";
/// The first 16 bytes of a binary model.
pub const BINARY_HEADER: &[u8; 16] = b"#celmodel_binary";

/// Where in a model file something is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// ASCII: 1-based line and column (bytes). CR, LF and CR LF each end a line.
    Line { line: u32, col: u32 },
    /// Binary: the byte offset from the start of the file.
    Offset(u64),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line { line, col } => write!(f, "{line}:{col}"),
            Location::Offset(o) => write!(f, "byte {o}"),
        }
    }
}

/// `path:line:col` or `path: byte N`, the way every located message starts.
fn located(path: &Path, at: &Location) -> String {
    match at {
        Location::Line { .. } => format!("{}:{at}", path.display()),
        Location::Offset(_) => format!("{}: {at}", path.display()),
    }
}

/// Everything that stops a model from being read or converted. Messages state the numbers.
#[derive(Debug, thiserror::Error)]
pub enum CmodError {
    #[error("cannot read model: {source}: {}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file breaks the grammar, is cut short, or is empty.
    #[error("{}: {message}", located(path, at))]
    Syntax {
        path: PathBuf,
        at: Location,
        message: String,
    },
    /// The model reads but has nothing a volume can be made of.
    #[error("{message}: {}", path.display())]
    Unusable { path: PathBuf, message: String },
    #[error("cannot write volume: {source}: {}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Something in a model that Nebulon reads but does not draw, or reads differently from
/// Celestia; the rest of the model still converts.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    pub path: PathBuf,
    /// `None` for what has no place in the file (a texture that cannot be found).
    pub at: Option<Location>,
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.at {
            Some(at) => write!(f, "{}: {}", located(&self.path, at), self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

/// Which encoding a model was read from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Ascii,
    Binary,
}

/// A vertex attribute's meaning. The discriminants are Celestia's binary numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Semantic {
    Position = 0,
    Color0 = 1,
    Color1 = 2,
    Normal = 3,
    Tangent = 4,
    Texture0 = 5,
    Texture1 = 6,
    Texture2 = 7,
    Texture3 = 8,
    PointSize = 9,
    /// Celestia's internal line-drawing attributes; legal in binary files, unused here.
    NextPosition = 10,
    ScaleFactor = 11,
}

impl Semantic {
    pub const ALL: [Semantic; 12] = [
        Semantic::Position,
        Semantic::Color0,
        Semantic::Color1,
        Semantic::Normal,
        Semantic::Tangent,
        Semantic::Texture0,
        Semantic::Texture1,
        Semantic::Texture2,
        Semantic::Texture3,
        Semantic::PointSize,
        Semantic::NextPosition,
        Semantic::ScaleFactor,
    ];

    /// The ASCII name (the binary-only semantics have none).
    pub fn name(self) -> &'static str {
        match self {
            Semantic::Position => "position",
            Semantic::Color0 => "color0",
            Semantic::Color1 => "color1",
            Semantic::Normal => "normal",
            Semantic::Tangent => "tangent",
            Semantic::Texture0 => "texcoord0",
            Semantic::Texture1 => "texcoord1",
            Semantic::Texture2 => "texcoord2",
            Semantic::Texture3 => "texcoord3",
            Semantic::PointSize => "pointsize",
            Semantic::NextPosition => "nextposition",
            Semantic::ScaleFactor => "scalefactor",
        }
    }

    /// The semantics an ASCII file may name (Celestia's `parseVertexAttributeSemantic`).
    pub fn from_ascii(name: &str) -> Option<Self> {
        Self::ALL[..10].iter().copied().find(|s| s.name() == name)
    }

    pub fn from_binary(n: i16) -> Option<Self> {
        usize::try_from(n)
            .ok()
            .and_then(|i| Self::ALL.get(i).copied())
    }
}

/// A vertex attribute's storage. The discriminants are Celestia's binary numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    Float1 = 0,
    Float2 = 1,
    Float3 = 2,
    Float4 = 3,
    /// Four unsigned bytes (colours: each divided by 255 when drawn, as OpenGL does).
    UByte4 = 4,
}

impl Format {
    pub const ALL: [Format; 5] = [
        Format::Float1,
        Format::Float2,
        Format::Float3,
        Format::Float4,
        Format::UByte4,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Format::Float1 => "f1",
            Format::Float2 => "f2",
            Format::Float3 => "f3",
            Format::Float4 => "f4",
            Format::UByte4 => "ub4",
        }
    }

    pub fn from_ascii(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|f| f.name() == name)
    }

    pub fn from_binary(n: i16) -> Option<Self> {
        usize::try_from(n)
            .ok()
            .and_then(|i| Self::ALL.get(i).copied())
    }

    /// How many values a vertex stores for this attribute.
    pub fn components(self) -> usize {
        match self {
            Format::Float1 => 1,
            Format::Float2 => 2,
            Format::Float3 => 3,
            Format::Float4 | Format::UByte4 => 4,
        }
    }

    /// Bytes per vertex in a binary file.
    pub fn binary_bytes(self) -> usize {
        match self {
            Format::UByte4 => 4,
            f => 4 * f.components(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Attribute {
    pub semantic: Semantic,
    pub format: Format,
}

/// A primitive group's kind. The discriminants are Celestia's binary numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PrimitiveKind {
    TriList = 0,
    TriStrip = 1,
    TriFan = 2,
    LineList = 3,
    LineStrip = 4,
    Points = 5,
    Sprites = 6,
}

impl PrimitiveKind {
    pub const ALL: [PrimitiveKind; 7] = [
        PrimitiveKind::TriList,
        PrimitiveKind::TriStrip,
        PrimitiveKind::TriFan,
        PrimitiveKind::LineList,
        PrimitiveKind::LineStrip,
        PrimitiveKind::Points,
        PrimitiveKind::Sprites,
    ];

    pub fn name(self) -> &'static str {
        match self {
            PrimitiveKind::TriList => "trilist",
            PrimitiveKind::TriStrip => "tristrip",
            PrimitiveKind::TriFan => "trifan",
            PrimitiveKind::LineList => "linelist",
            PrimitiveKind::LineStrip => "linestrip",
            PrimitiveKind::Points => "points",
            PrimitiveKind::Sprites => "sprites",
        }
    }

    pub fn from_ascii(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|k| k.name() == name)
    }

    pub fn from_binary(n: i16) -> Option<Self> {
        usize::try_from(n)
            .ok()
            .and_then(|i| Self::ALL.get(i).copied())
    }

    /// Points and sprites become emission; surfaces and lines have no volume to give.
    pub fn is_splatted(self) -> bool {
        matches!(self, PrimitiveKind::Points | PrimitiveKind::Sprites)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BlendMode {
    #[default]
    Normal = 0,
    Add = 1,
    Premultiplied = 2,
}

impl BlendMode {
    pub fn from_ascii(name: &str) -> Option<Self> {
        match name {
            "normal" => Some(BlendMode::Normal),
            "add" => Some(BlendMode::Add),
            "premultiplied" => Some(BlendMode::Premultiplied),
            _ => None,
        }
    }

    pub fn from_binary(n: i16) -> Option<Self> {
        match n {
            0 => Some(BlendMode::Normal),
            1 => Some(BlendMode::Add),
            2 => Some(BlendMode::Premultiplied),
            _ => None,
        }
    }
}

/// Texture map slots, in Celestia's binary order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextureSlot {
    Diffuse = 0,
    Normal = 1,
    Specular = 2,
    Emissive = 3,
}

impl TextureSlot {
    pub fn from_ascii(name: &str) -> Option<Self> {
        match name {
            "texture0" => Some(TextureSlot::Diffuse),
            "normalmap" => Some(TextureSlot::Normal),
            "specularmap" => Some(TextureSlot::Specular),
            "emissivemap" => Some(TextureSlot::Emissive),
            _ => None,
        }
    }

    pub fn from_binary(n: i16) -> Option<Self> {
        match n {
            0 => Some(TextureSlot::Diffuse),
            1 => Some(TextureSlot::Normal),
            2 => Some(TextureSlot::Specular),
            3 => Some(TextureSlot::Emissive),
            _ => None,
        }
    }
}

/// A material with Celestia's defaults (`modelfile.cpp`: black colours, specular power 1,
/// opacity 1, normal blending, no textures).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
    pub emissive: [f32; 3],
    pub specular_power: f32,
    pub opacity: f32,
    pub blend: BlendMode,
    /// Texture file names by [`TextureSlot`], as written in the model.
    pub maps: [Option<String>; 4],
}

impl Default for Material {
    fn default() -> Self {
        Self {
            diffuse: [0.0; 3],
            specular: [0.0; 3],
            emissive: [0.0; 3],
            specular_power: 1.0,
            opacity: 1.0,
            blend: BlendMode::Normal,
            maps: Default::default(),
        }
    }
}

impl Material {
    /// The sprite texture (`texture0`).
    pub fn texture0(&self) -> Option<&str> {
        self.maps[TextureSlot::Diffuse as usize].as_deref()
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveGroup {
    pub kind: PrimitiveKind,
    /// Index into [`Model::materials`]; `None` is Celestia's `-1` (no material).
    pub material: Option<u32>,
    pub indices: Vec<u32>,
    /// Where the group starts in the file, for warnings.
    pub at: Location,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub attributes: Vec<Attribute>,
    pub vertex_count: u32,
    /// `vertex_count × attributes.len()` values, vertex-major, each padded to four
    /// components (`ub4` keeps its bytes 0–255 as floats).
    pub values: Vec<[f32; 4]>,
    pub groups: Vec<PrimitiveGroup>,
    pub at: Location,
}

impl Mesh {
    /// The attribute of `semantic`, if the vertex description has it (the last one wins
    /// if it is repeated, as in Celestia's semantic map).
    pub fn attribute(&self, semantic: Semantic) -> Option<(usize, Format)> {
        self.attributes
            .iter()
            .enumerate()
            .rev()
            .find(|(_, a)| a.semantic == semantic)
            .map(|(i, a)| (i, a.format))
    }

    /// Vertex `v`'s value of attribute number `attr`.
    pub fn value(&self, v: u32, attr: usize) -> [f32; 4] {
        self.values[v as usize * self.attributes.len() + attr]
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub encoding: Encoding,
    pub materials: Vec<Material>,
    pub meshes: Vec<Mesh>,
}

/// A model and what was read but will not be drawn.
#[derive(Clone, Debug)]
pub struct Loaded {
    pub model: Model,
    pub warnings: Vec<Warning>,
}

/// Reads a model file, ASCII or binary by its header.
pub fn load(path: &Path) -> Result<Loaded, CmodError> {
    let bytes = std::fs::read(path).map_err(|source| CmodError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse(&bytes, path)
}

/// Reads a model from memory; `path` only names it in messages.
pub fn parse(bytes: &[u8], path: &Path) -> Result<Loaded, CmodError> {
    let syntax = |at, message: String| CmodError::Syntax {
        path: path.to_owned(),
        at,
        message,
    };
    if bytes.is_empty() {
        return Err(syntax(
            Location::Line { line: 1, col: 1 },
            "the file is empty; a model starts with #celmodel__ascii or #celmodel_binary".into(),
        ));
    }
    if bytes.len() < ASCII_HEADER.len() {
        let what = if ASCII_HEADER.starts_with(bytes) || BINARY_HEADER.starts_with(bytes) {
            "is cut short"
        } else {
            "is not one"
        };
        return Err(syntax(
            Location::Offset(0),
            format!(
                "the file is {} bytes long and {what} of the 16-byte headers #celmodel__ascii \
                 and #celmodel_binary",
                bytes.len()
            ),
        ));
    }
    let header = &bytes[..16];
    let mut warnings = Vec::new();
    let model = if header == ASCII_HEADER {
        ascii::parse(bytes, path, &mut warnings)?
    } else if header == BINARY_HEADER {
        binary::parse(bytes, path, &mut warnings)?
    } else {
        return Err(syntax(
            Location::Offset(0),
            format!(
                "not a Celestia model: the file starts with {:?}, not #celmodel__ascii or \
                 #celmodel_binary",
                String::from_utf8_lossy(header)
            ),
        ));
    };
    warn_undrawn(&model, path, &mut warnings);
    Ok(Loaded { model, warnings })
}

/// Triangle and line groups are read but not turned into emission.
fn warn_undrawn(model: &Model, path: &Path, warnings: &mut Vec<Warning>) {
    for mesh in &model.meshes {
        for g in &mesh.groups {
            if !g.kind.is_splatted() {
                warnings.push(Warning {
                    path: path.to_owned(),
                    at: Some(g.at),
                    message: format!(
                        "{} group of {} indices is not drawn: only points and sprites become \
                         emission",
                        g.kind.name(),
                        g.indices.len()
                    ),
                });
            }
        }
        if mesh.groups.iter().any(|g| g.kind.is_splatted())
            && mesh.attribute(Semantic::Position).map(|a| a.1) != Some(Format::Float3)
        {
            warnings.push(Warning {
                path: path.to_owned(),
                at: Some(mesh.at),
                message: "mesh has no f3 position; Celestia draws nothing of it, and neither \
                          does Nebulon"
                    .into(),
            });
        }
    }
}

/// One sprite as Celestia would draw it, in the model file's own units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sprite {
    pub position: [f32; 3],
    /// Half-width of the sprite's square (Celestia's `pointsize`); 0 when the mesh has
    /// no `pointsize` (a one-pixel point in Celestia).
    pub size: f32,
    /// `color0.rgb` (ub4 divided by 255), else the material's diffuse colour.
    pub color: [f32; 3],
    /// Index into [`Model::materials`]; `None` draws with the default material.
    pub material: Option<u32>,
}

impl Model {
    /// Every vertex of every `points` and `sprites` group, in draw order (groups in file
    /// order, indices in group order; a repeated index is drawn twice, as in Celestia).
    pub fn sprites(&self) -> Vec<Sprite> {
        let mut out = Vec::new();
        for mesh in &self.meshes {
            let Some((pos, Format::Float3)) = mesh.attribute(Semantic::Position) else {
                continue;
            };
            let size = mesh
                .attribute(Semantic::PointSize)
                .filter(|a| a.1 == Format::Float1);
            let color = mesh.attribute(Semantic::Color0);
            for g in mesh.groups.iter().filter(|g| g.kind.is_splatted()) {
                let material = g.material.filter(|&m| (m as usize) < self.materials.len());
                let diffuse = material.map_or([0.0; 3], |m| self.materials[m as usize].diffuse);
                for &v in &g.indices {
                    let p = mesh.value(v, pos);
                    let c = match color {
                        Some((i, Format::UByte4)) => {
                            let c = mesh.value(v, i);
                            [c[0] / 255.0, c[1] / 255.0, c[2] / 255.0]
                        }
                        // An f1 or f2 colour leaves the missing channels at OpenGL's
                        // defaults (0 for green and blue).
                        Some((i, _)) => {
                            let c = mesh.value(v, i);
                            [c[0], c[1], c[2]]
                        }
                        None => diffuse,
                    };
                    out.push(Sprite {
                        position: [p[0], p[1], p[2]],
                        size: size.map_or(0.0, |(i, _)| mesh.value(v, i)[0]),
                        color: c,
                        material,
                    });
                }
            }
        }
        out
    }

    /// The material a sprite draws with (Celestia's default one for `-1`).
    pub fn material(&self, index: Option<u32>) -> Material {
        index
            .and_then(|m| self.materials.get(m as usize))
            .cloned()
            .unwrap_or_default()
    }
}

/// How Celestia fits a model into a nebula's `Radius` (`Model::normalize`): model-file
/// coordinates `p` become normalised ones `(p − centre) · scale`, point sizes `size ·
/// scale`, so that the bounding box (sprites counted as `position ± pointsize`) spans
/// `[-1, 1]` on its longest axis. Normalised coordinates are Nebulon's local box units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub center: [f64; 3],
    pub scale: f64,
    /// Half-extents of the normalised bounding box (the longest is 1).
    pub half_extent: [f64; 3],
}

impl Placement {
    /// `None` when the model has no f3 positions or its box has no extent.
    pub fn of(model: &Model) -> Option<Self> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for mesh in &model.meshes {
            let Some((pos, Format::Float3)) = mesh.attribute(Semantic::Position) else {
                continue;
            };
            let size = mesh
                .attribute(Semantic::PointSize)
                .filter(|a| a.1 == Format::Float1);
            for v in 0..mesh.vertex_count {
                let p = mesh.value(v, pos);
                let s = size.map_or(0.0, |(i, _)| mesh.value(v, i)[0] as f64);
                for a in 0..3 {
                    lo[a] = lo[a].min(p[a] as f64 - s);
                    hi[a] = hi[a].max(p[a] as f64 + s);
                }
            }
        }
        let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let longest = extent[0].max(extent[1]).max(extent[2]);
        if !(longest.is_finite() && longest > 0.0) {
            return None;
        }
        let scale = 2.0 / longest;
        Some(Self {
            center: [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a])),
            scale,
            half_extent: extent.map(|e| 0.5 * e * scale),
        })
    }

    pub fn local(&self, p: [f32; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| (p[a] as f64 - self.center[a]) * self.scale)
    }
}
