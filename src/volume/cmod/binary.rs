//! The binary encoding (`#celmodel_binary`), read as Celestia's `BinaryModelLoader` does:
//! little-endian throughout, 16-bit tokens and type tags, 32-bit counts, indices and
//! floats. Every error names the byte offset of the value that could not be read, and a
//! count larger than the rest of the file could hold is refused before anything is
//! allocated for it.

use std::path::Path;

use super::{
    Attribute, BlendMode, CmodError, Encoding, Format, Location, Material, Mesh, Model,
    PrimitiveGroup, PrimitiveKind, Semantic, TextureSlot, Warning,
};

const MATERIAL: i16 = 1001;
const END_MATERIAL: i16 = 1002;
const DIFFUSE: i16 = 1003;
const SPECULAR: i16 = 1004;
const SPECULAR_POWER: i16 = 1005;
const OPACITY: i16 = 1006;
const TEXTURE: i16 = 1007;
const MESH: i16 = 1009;
const END_MESH: i16 = 1010;
const VERTEX_DESC: i16 = 1011;
const END_VERTEX_DESC: i16 = 1012;
const VERTICES: i16 = 1013;
const EMISSIVE: i16 = 1014;
const BLEND: i16 = 1015;

// Value type tags (Celestia's `CmodType`).
const T_FLOAT1: i16 = 1;
const T_FLOAT2: i16 = 2;
const T_FLOAT3: i16 = 3;
const T_FLOAT4: i16 = 4;
const T_STRING: i16 = 5;
const T_UINT32: i16 = 6;
const T_COLOR: i16 = 7;

type R<T> = Result<T, CmodError>;

struct Reader<'a, 'w> {
    bytes: &'a [u8],
    pos: usize,
    path: &'a Path,
    warnings: &'w mut Vec<Warning>,
}

impl Reader<'_, '_> {
    fn error_at(&self, pos: usize, message: impl Into<String>) -> CmodError {
        CmodError::Syntax {
            path: self.path.to_owned(),
            at: Location::Offset(pos as u64),
            message: message.into(),
        }
    }

    fn take(&mut self, n: usize, what: &str) -> R<&[u8]> {
        let left = self.bytes.len() - self.pos;
        if n > left {
            return Err(self.error_at(
                self.pos,
                format!(
                    "the file ends {left} bytes into {what} ({n} bytes); it is {} bytes long",
                    self.bytes.len()
                ),
            ));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn i16(&mut self, what: &str) -> R<i16> {
        let b = self.take(2, what)?;
        Ok(i16::from_le_bytes([b[0], b[1]]))
    }

    fn u16(&mut self, what: &str) -> R<u16> {
        let b = self.take(2, what)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self, what: &str) -> R<u32> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn f32(&mut self, what: &str) -> R<f32> {
        let at = self.pos;
        let b = self.take(4, what)?;
        let v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        if !v.is_finite() {
            return Err(self.error_at(at, format!("{what} is {v}, not a finite number")));
        }
        Ok(v)
    }

    /// A type tag that must be `expected`.
    fn tag(&mut self, expected: i16, what: &str) -> R<()> {
        let at = self.pos;
        let t = self.i16(&format!("the type tag of {what}"))?;
        if t != expected {
            return Err(self.error_at(at, format!("{what} has type tag {t}, expected {expected}")));
        }
        Ok(())
    }

    fn color(&mut self, what: &str) -> R<[f32; 3]> {
        self.tag(T_COLOR, what)?;
        Ok([
            self.f32(&format!("the red of {what}"))?,
            self.f32(&format!("the green of {what}"))?,
            self.f32(&format!("the blue of {what}"))?,
        ])
    }

    fn model(&mut self) -> R<Model> {
        let mut model = Model {
            encoding: Encoding::Binary,
            materials: Vec::new(),
            meshes: Vec::new(),
        };
        while self.pos < self.bytes.len() {
            let at = self.pos;
            match self.i16("a block token")? {
                MATERIAL => {
                    if !model.meshes.is_empty() {
                        return Err(self.error_at(at, "materials must be defined before meshes"));
                    }
                    model.materials.push(self.material()?);
                }
                MESH => {
                    let mesh = self.mesh(at, model.materials.len())?;
                    model.meshes.push(mesh);
                }
                t => {
                    return Err(self.error_at(
                        at,
                        format!(
                            "unknown block token {t}, expected {MATERIAL} (material) or {MESH} \
                             (mesh)"
                        ),
                    ));
                }
            }
        }
        Ok(model)
    }

    fn material(&mut self) -> R<Material> {
        let mut m = Material::default();
        loop {
            let at = self.pos;
            match self.i16("a material token")? {
                END_MATERIAL => return Ok(m),
                DIFFUSE => m.diffuse = self.color("the diffuse colour")?,
                SPECULAR => m.specular = self.color("the specular colour")?,
                EMISSIVE => m.emissive = self.color("the emissive colour")?,
                SPECULAR_POWER => {
                    self.tag(T_FLOAT1, "the specular power")?;
                    m.specular_power = self.f32("the specular power")?;
                }
                OPACITY => {
                    self.tag(T_FLOAT1, "the opacity")?;
                    m.opacity = self.f32("the opacity")?;
                }
                BLEND => {
                    let at = self.pos;
                    let b = self.i16("the blend mode")?;
                    m.blend = BlendMode::from_binary(b).ok_or_else(|| {
                        self.error_at(at, format!("blend mode {b}, expected 0, 1 or 2"))
                    })?;
                }
                TEXTURE => {
                    let at = self.pos;
                    let t = self.i16("the texture slot")?;
                    let slot = TextureSlot::from_binary(t).ok_or_else(|| {
                        self.error_at(at, format!("texture slot {t}, expected 0..=3"))
                    })?;
                    self.tag(T_STRING, "the texture file name")?;
                    let len = self.u16("the texture name's length")? as usize;
                    let at = self.pos;
                    let name = self.take(len, "the texture file name")?;
                    if name.is_empty() {
                        return Err(self.error_at(at, "empty texture file name"));
                    }
                    m.maps[slot as usize] = Some(String::from_utf8_lossy(name).into_owned());
                }
                token => {
                    // Celestia skips a token it does not know together with its typed value.
                    let tag_at = self.pos;
                    let size = match self.i16("the type tag of an unknown material token")? {
                        T_FLOAT1 | T_UINT32 => 4,
                        T_FLOAT2 => 8,
                        T_FLOAT3 | T_COLOR => 12,
                        T_FLOAT4 => 16,
                        T_STRING => self.u16("a string's length")? as usize,
                        t => {
                            return Err(self.error_at(
                                tag_at,
                                format!("unknown material token {token} with unknown type tag {t}"),
                            ));
                        }
                    };
                    self.take(size, "the value of an unknown material token")?;
                    self.warnings.push(Warning {
                        path: self.path.to_owned(),
                        at: Some(Location::Offset(at as u64)),
                        message: format!(
                            "unknown material token {token} skipped, as Celestia does"
                        ),
                    });
                }
            }
        }
    }

    fn mesh(&mut self, at: usize, materials: usize) -> R<Mesh> {
        let desc_at = self.pos;
        let t = self.i16("the vertex description token")?;
        if t != VERTEX_DESC {
            return Err(self.error_at(
                desc_at,
                format!("expected the vertex description token {VERTEX_DESC}, found {t}"),
            ));
        }
        let mut attributes = Vec::new();
        loop {
            let sem_at = self.pos;
            let s = self.i16("a vertex attribute")?;
            if s == END_VERTEX_DESC {
                break;
            }
            let semantic = Semantic::from_binary(s).ok_or_else(|| {
                self.error_at(
                    sem_at,
                    format!("vertex attribute semantic {s}, expected 0..=11 or {END_VERTEX_DESC}"),
                )
            })?;
            let fmt_at = self.pos;
            let f = self.i16("a vertex attribute format")?;
            let format = Format::from_binary(f).ok_or_else(|| {
                self.error_at(
                    fmt_at,
                    format!("vertex attribute format {f}, expected 0..=4"),
                )
            })?;
            if attributes.len() == 16 {
                return Err(
                    self.error_at(sem_at, "more than 16 attributes in a vertex description")
                );
            }
            attributes.push(Attribute { semantic, format });
        }
        if attributes.is_empty() {
            return Err(self.error_at(desc_at, "the vertex description is empty"));
        }
        let vat = self.pos;
        let t = self.i16("the vertices token")?;
        if t != VERTICES {
            return Err(self.error_at(
                vat,
                format!("expected the vertices token {VERTICES}, found {t}"),
            ));
        }
        let count_at = self.pos;
        let count = self.u32("the vertex count")?;
        if count == 0 {
            return Err(self.error_at(count_at, "the vertex count is 0; a mesh needs vertices"));
        }
        let stride: usize = attributes.iter().map(|a| a.format.binary_bytes()).sum();
        let need = count as u64 * stride as u64;
        let left = (self.bytes.len() - self.pos) as u64;
        if need > left {
            return Err(self.error_at(
                count_at,
                format!(
                    "{count} vertices of {stride} bytes need {need} bytes but only {left} remain \
                     (the file is {} bytes long)",
                    self.bytes.len()
                ),
            ));
        }
        let mut values = Vec::with_capacity(count as usize * attributes.len());
        for v in 0..count {
            for a in &attributes {
                let mut val = [0f32; 4];
                if a.format == Format::UByte4 {
                    let b = self.take(4, "a ub4 attribute")?;
                    val = [b[0], b[1], b[2], b[3]].map(f32::from);
                } else {
                    for slot in val.iter_mut().take(a.format.components()) {
                        *slot = self.f32(&format!("{} of vertex {v}", a.semantic.name()))?;
                    }
                }
                values.push(val);
            }
        }
        let mut groups = Vec::new();
        loop {
            let gat = self.pos;
            let k = self.i16("a primitive group type or the end-of-mesh token")?;
            if k == END_MESH {
                break;
            }
            let kind = PrimitiveKind::from_binary(k).ok_or_else(|| {
                self.error_at(
                    gat,
                    format!("primitive group type {k}, expected 0..=6 or {END_MESH}"),
                )
            })?;
            let mat_at = self.pos;
            let mat = self.u32("the group's material index")?;
            let material = (mat != u32::MAX).then_some(mat);
            if let Some(m) = material
                && m as usize >= materials
            {
                self.warnings.push(Warning {
                    path: self.path.to_owned(),
                    at: Some(Location::Offset(mat_at as u64)),
                    message: format!(
                        "material index {m} but the model defines {materials}; the group draws \
                         with the default material"
                    ),
                });
            }
            let n_at = self.pos;
            let n = self.u32("the group's index count")?;
            let left = (self.bytes.len() - self.pos) as u64;
            if n as u64 * 4 > left {
                return Err(self.error_at(
                    n_at,
                    format!(
                        "{n} indices need {} bytes but only {left} remain (the file is {} bytes \
                         long)",
                        n as u64 * 4,
                        self.bytes.len()
                    ),
                ));
            }
            let mut indices = Vec::with_capacity(n as usize);
            for _ in 0..n {
                let iat = self.pos;
                let ix = self.u32("an index")?;
                if ix >= count {
                    return Err(self.error_at(
                        iat,
                        format!("index {ix} is out of range: the mesh has {count} vertices"),
                    ));
                }
                indices.push(ix);
            }
            groups.push(PrimitiveGroup {
                kind,
                material,
                indices,
                at: Location::Offset(gat as u64),
            });
        }
        Ok(Mesh {
            attributes,
            vertex_count: count,
            values,
            groups,
            at: Location::Offset(at as u64),
        })
    }
}

/// Parses a whole file whose first 16 bytes are the binary header.
pub(super) fn parse(bytes: &[u8], path: &Path, warnings: &mut Vec<Warning>) -> R<Model> {
    Reader {
        bytes,
        pos: 16,
        path,
        warnings,
    }
    .model()
}
