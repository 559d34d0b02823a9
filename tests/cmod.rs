//! Issue 15: Celestia `.cmod` sprite models become emission volumes. The readers run on
//! small models written here (every primitive kind, every attribute format, mixed line
//! ends, hand-encoded binary); the splat is checked against the closed form of one
//! Gaussian sprite; and the real community models are drawn the way Celestia draws them
//! and compared with Nebulon's raymarched volume of the same pose.

mod common;

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, render_linear};
use nebulon::view::scene::{View, nebula_camera};
use nebulon::view::{Camera, Method, NebulaPlacement, RenderSettings};
use nebulon::volume::VolumeFile;
use nebulon::volume::cmod::splat::{self, Grid, Splatter};
use nebulon::volume::cmod::{
    self, BlendMode, CmodError, Encoding, Format, Location, PrimitiveKind, Semantic, look,
};

/// LukeCEL/spritestest (public domain), copied into tests/data with its credits.
const COMMUNITY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/celestia/community/LukeCEL-spritestest"
);

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-issue15-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A model using every ASCII vertex semantic, every format, every primitive kind, a
/// comment, and CR, LF and CR LF line ends (hltau.cmod mixes CR and LF).
const ASCII_MODEL: &str = "#celmodel__ascii\n\
material # the first\r\n\
  diffuse 0.1 0.2 0.3\n\
  specular 0.4 0.5 0.6\r\
  emissive 0.7 0.8 0.9\n\
  specpower 12.5\n\
  opacity 0.25\n\
  blend add\n\
  texture0 \"spot.png\"\n\
  normalmap \"n.png\"\n\
  specularmap \"s.png\"\n\
  emissivemap \"e.png\"\n\
end_material\n\
material\n\
  blend premultiplied\n\
end_material\n\
\n\
mesh\n\
vertexdesc\n\
pointsize f1\n\
color0 ub4\n\
position f3\n\
color1 f4\n\
normal f3\n\
tangent f3\n\
texcoord0 f2\n\
texcoord1 f1\n\
texcoord2 f4\n\
texcoord3 f2\n\
end_vertexdesc\n\
vertices 3\n\
0.5 255 128 0 255 1 2 3 0.1 0.2 0.3 0.4 0 0 1 1 0 0 0.5 0.5 0.25 1 2 3 4 -1e-2 2.5E1\r\
0.25\t0 0 255 7\t-1 -2 -3 1 1 1 1 0 1 0 0 1 0 0 0 0.75 0 0 0 0 0 0\r\n\
1 10 20 30 40 0 0 0 0 0 0 0 1 0 0 1 0 0 0 0 0 0 0 0 0 0 0\n\
trilist 0 3\n0 1 2\n\
tristrip 0 3 0 1 2\n\
trifan 1 3 0 1 2\n\
linelist -1 2 0 1\n\
linestrip 0 3 0 1 2\n\
points 1 2 2 0\n\
sprites 0 3\r0 1 2\r\
end_mesh\n";

#[test]
fn issue_15_ascii_reader_reads_every_kind_and_format() {
    let loaded = cmod::parse(ASCII_MODEL.as_bytes(), Path::new("t.cmod")).expect("valid model");
    let m = &loaded.model;
    assert_eq!(m.encoding, Encoding::Ascii);
    assert_eq!(m.materials.len(), 2);
    let a = &m.materials[0];
    assert_eq!(a.diffuse, [0.1, 0.2, 0.3]);
    assert_eq!(a.specular, [0.4, 0.5, 0.6]);
    assert_eq!(a.emissive, [0.7, 0.8, 0.9]);
    assert_eq!(a.specular_power, 12.5);
    assert_eq!(a.opacity, 0.25);
    assert_eq!(a.blend, BlendMode::Add);
    assert_eq!(
        a.maps,
        [
            Some("spot.png".into()),
            Some("n.png".into()),
            Some("s.png".into()),
            Some("e.png".into())
        ]
    );
    // Celestia's defaults.
    let b = &m.materials[1];
    assert_eq!(b.blend, BlendMode::Premultiplied);
    assert_eq!(
        (b.opacity, b.specular_power, b.diffuse),
        (1.0, 1.0, [0.0; 3])
    );

    let mesh = &m.meshes[0];
    let want = [
        (Semantic::PointSize, Format::Float1),
        (Semantic::Color0, Format::UByte4),
        (Semantic::Position, Format::Float3),
        (Semantic::Color1, Format::Float4),
        (Semantic::Normal, Format::Float3),
        (Semantic::Tangent, Format::Float3),
        (Semantic::Texture0, Format::Float2),
        (Semantic::Texture1, Format::Float1),
        (Semantic::Texture2, Format::Float4),
        (Semantic::Texture3, Format::Float2),
    ];
    let got: Vec<_> = mesh
        .attributes
        .iter()
        .map(|a| (a.semantic, a.format))
        .collect();
    assert_eq!(got, want);
    assert_eq!(mesh.vertex_count, 3);
    assert_eq!(mesh.value(0, 0), [0.5, 0.0, 0.0, 0.0]);
    assert_eq!(mesh.value(0, 1), [255.0, 128.0, 0.0, 255.0]);
    assert_eq!(mesh.value(0, 2), [1.0, 2.0, 3.0, 0.0]);
    assert_eq!(mesh.value(0, 3), [0.1, 0.2, 0.3, 0.4]);
    assert_eq!(mesh.value(0, 9), [-1e-2, 25.0, 0.0, 0.0]);
    assert_eq!(mesh.value(1, 2), [-1.0, -2.0, -3.0, 0.0]);
    assert_eq!(mesh.value(1, 7), [0.75, 0.0, 0.0, 0.0]);
    assert_eq!(mesh.value(2, 1), [10.0, 20.0, 30.0, 40.0]);

    let kinds: Vec<_> = mesh.groups.iter().map(|g| (g.kind, g.material)).collect();
    assert_eq!(
        kinds,
        [
            (PrimitiveKind::TriList, Some(0)),
            (PrimitiveKind::TriStrip, Some(0)),
            (PrimitiveKind::TriFan, Some(1)),
            (PrimitiveKind::LineList, None),
            (PrimitiveKind::LineStrip, Some(0)),
            (PrimitiveKind::Points, Some(1)),
            (PrimitiveKind::Sprites, Some(0)),
        ]
    );
    assert_eq!(mesh.groups[5].indices, [2, 0]);
    assert_eq!(mesh.groups[6].indices, [0, 1, 2]);

    // Five surface and line groups: read, reported as not drawn, each at its own line.
    // Line 4 ends in a lone CR and line 2 in CR LF: both count as one line end.
    let lines: Vec<_> = loaded
        .warnings
        .iter()
        .map(|w| {
            assert!(w.message.contains("not drawn"), "{w}");
            match w.at {
                Some(Location::Line { line, col }) => (line, col),
                other => panic!("ASCII warnings carry a line: {other:?}"),
            }
        })
        .collect();
    assert_eq!(lines, [(35, 1), (37, 1), (38, 1), (39, 1), (40, 1)]);

    // Sprites in draw order: points then sprites; ub4 colours are divided by 255.
    let sprites = m.sprites();
    assert_eq!(sprites.len(), 5);
    assert_eq!(sprites[0].position, [0.0, 0.0, 0.0]);
    assert_eq!(sprites[0].size, 1.0);
    assert_eq!(sprites[1].position, [1.0, 2.0, 3.0]);
    assert_eq!(sprites[1].color, [1.0, 128.0 / 255.0, 0.0]);
    assert_eq!(sprites[4].size, 1.0);
    assert_eq!(sprites[4].material, Some(0));
}

/// The same model hand-encoded as Celestia's binary writer lays it out.
fn binary_model() -> Vec<u8> {
    let mut b = Vec::new();
    let t = |b: &mut Vec<u8>, v: i16| b.extend_from_slice(&v.to_le_bytes());
    let f = |b: &mut Vec<u8>, v: f32| b.extend_from_slice(&v.to_le_bytes());
    let u = |b: &mut Vec<u8>, v: u32| b.extend_from_slice(&v.to_le_bytes());
    b.extend_from_slice(b"#celmodel_binary");
    t(&mut b, 1001); // material
    for (token, c) in [
        (1003, [0.1, 0.2, 0.3]),
        (1004, [0.4, 0.5, 0.6]),
        (1014, [0.7, 0.8, 0.9]),
    ] {
        t(&mut b, token);
        t(&mut b, 7); // colour
        for v in c {
            f(&mut b, v);
        }
    }
    t(&mut b, 1005);
    t(&mut b, 1);
    f(&mut b, 12.5);
    t(&mut b, 1006);
    t(&mut b, 1);
    f(&mut b, 0.25);
    t(&mut b, 1015);
    t(&mut b, 1); // add
    for (slot, name) in [(0i16, "spot.png"), (1, "n.png"), (2, "s.png"), (3, "e.png")] {
        t(&mut b, 1007);
        t(&mut b, slot);
        t(&mut b, 5);
        b.extend_from_slice(&(name.len() as u16).to_le_bytes());
        b.extend_from_slice(name.as_bytes());
    }
    t(&mut b, 1002);
    t(&mut b, 1001);
    t(&mut b, 1015);
    t(&mut b, 2); // premultiplied
    t(&mut b, 1002);
    t(&mut b, 1009); // mesh
    t(&mut b, 1011);
    // pointsize f1, color0 ub4, position f3, color1 f4, normal f3, tangent f3,
    // texcoord0 f2, texcoord1 f1, texcoord2 f4, texcoord3 f2
    for (s, fm) in [
        (9, 0),
        (1, 4),
        (0, 2),
        (2, 3),
        (3, 2),
        (4, 2),
        (5, 1),
        (6, 0),
        (7, 3),
        (8, 1),
    ] {
        t(&mut b, s);
        t(&mut b, fm);
    }
    t(&mut b, 1012);
    t(&mut b, 1013);
    u(&mut b, 3);
    let vertex = |b: &mut Vec<u8>, ps: f32, c0: [u8; 4], rest: &[f32]| {
        f(b, ps);
        b.extend_from_slice(&c0);
        for &v in rest {
            f(b, v);
        }
    };
    vertex(
        &mut b,
        0.5,
        [255, 128, 0, 255],
        &[
            1., 2., 3., 0.1, 0.2, 0.3, 0.4, 0., 0., 1., 1., 0., 0., 0.5, 0.5, 0.25, 1., 2., 3., 4.,
            -1e-2, 25.,
        ],
    );
    vertex(
        &mut b,
        0.25,
        [0, 0, 255, 7],
        &[
            -1., -2., -3., 1., 1., 1., 1., 0., 1., 0., 0., 1., 0., 0., 0., 0.75, 0., 0., 0., 0.,
            0., 0.,
        ],
    );
    vertex(
        &mut b,
        1.0,
        [10, 20, 30, 40],
        &[
            0., 0., 0., 0., 0., 0., 0., 1., 0., 0., 1., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
        ],
    );
    let groups: [(i16, u32, &[u32]); 7] = [
        (0, 0, &[0, 1, 2]),
        (1, 0, &[0, 1, 2]),
        (2, 1, &[0, 1, 2]),
        (3, u32::MAX, &[0, 1]),
        (4, 0, &[0, 1, 2]),
        (5, 1, &[2, 0]),
        (6, 0, &[0, 1, 2]),
    ];
    for (kind, mat, ix) in groups {
        t(&mut b, kind);
        u(&mut b, mat);
        u(&mut b, ix.len() as u32);
        for &i in ix {
            u(&mut b, i);
        }
    }
    t(&mut b, 1010);
    b
}

#[test]
fn issue_15_binary_reader_matches_the_ascii_model() {
    let ascii = cmod::parse(ASCII_MODEL.as_bytes(), Path::new("t.cmod")).expect("ascii");
    let bin = cmod::parse(&binary_model(), Path::new("t.cmod")).expect("binary");
    assert_eq!(bin.model.encoding, Encoding::Binary);
    assert_eq!(bin.model.materials, ascii.model.materials);
    let (a, b) = (&ascii.model.meshes[0], &bin.model.meshes[0]);
    assert_eq!(a.attributes, b.attributes);
    assert_eq!(a.values, b.values);
    let strip = |m: &cmod::Mesh| -> Vec<_> {
        m.groups
            .iter()
            .map(|g| (g.kind, g.material, g.indices.clone()))
            .collect()
    };
    assert_eq!(strip(a), strip(b));
    assert_eq!(ascii.model.sprites(), bin.model.sprites());
    // Binary warnings carry byte offsets; the first group starts right after the
    // vertices: 16 + material blocks + mesh header + 3 vertices.
    assert_eq!(bin.warnings.len(), 5);
    let Some(Location::Offset(first)) = bin.warnings[0].at else {
        panic!("binary warnings carry an offset")
    };
    let vertices_end = binary_model().len() as u64
        - 2 // end_mesh
        - (7 * 10 + 4 * (3 + 3 + 3 + 2 + 3 + 2 + 3)) as u64;
    assert_eq!(first, vertices_end);
}

#[test]
fn issue_15_binary_only_semantics_and_unknown_tokens() {
    // Semantics 10 and 11 exist only in binary files; an unknown material token with a
    // typed value is skipped (with a warning), as Celestia does.
    let mut b = b"#celmodel_binary".to_vec();
    for v in [1001i16, 1100, 6] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&7u32.to_le_bytes());
    for v in [1002i16, 1009, 1011, 0, 2, 10, 2, 11, 0, 1012, 1013] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&1u32.to_le_bytes());
    for v in [1f32, 2., 3., 4., 5., 6., 7.] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&6i16.to_le_bytes());
    for v in [0u32, 1, 0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&1010i16.to_le_bytes());
    let l = cmod::parse(&b, Path::new("b.cmod")).expect("valid");
    assert_eq!(
        l.model.meshes[0].attributes[1].semantic,
        Semantic::NextPosition
    );
    assert_eq!(
        l.model.meshes[0].attributes[2].semantic,
        Semantic::ScaleFactor
    );
    assert_eq!(l.model.meshes[0].value(0, 2), [7.0, 0.0, 0.0, 0.0]);
    assert_eq!(l.warnings.len(), 1);
    assert_eq!(l.warnings[0].at, Some(Location::Offset(18)));
}

fn syntax_at(r: Result<cmod::Loaded, CmodError>) -> Location {
    match r {
        Err(CmodError::Syntax { at, .. }) => at,
        Err(e) => panic!("expected a located error, got {e}"),
        Ok(_) => panic!("expected an error"),
    }
}

#[test]
fn issue_15_truncated_garbled_and_empty_files_are_located_errors() {
    let p = Path::new("x.cmod");
    assert_eq!(
        syntax_at(cmod::parse(b"", p)),
        Location::Line { line: 1, col: 1 }
    );
    assert_eq!(syntax_at(cmod::parse(b"#celmod", p)), Location::Offset(0));

    // Every prefix of the binary model: an error inside the file, never a panic (the
    // only valid prefixes end exactly after a whole block).
    let bin = binary_model();
    for n in 0..bin.len() {
        match cmod::parse(&bin[..n], p) {
            Err(CmodError::Syntax {
                at: Location::Offset(o),
                ..
            }) => {
                assert!(o <= n as u64, "prefix {n}: offset {o} is past the end");
            }
            Err(CmodError::Syntax { at, .. }) => assert!(n == 0, "prefix {n}: {at:?}"),
            Err(e) => panic!("prefix {n}: {e}"),
            Ok(l) => assert!(l.model.meshes.is_empty(), "prefix {n} read a whole mesh"),
        }
    }
    // Every prefix of the ASCII model: located within the text read so far.
    let text = ASCII_MODEL.as_bytes();
    let lines = ASCII_MODEL.split(['\n', '\r']).count() as u32;
    for n in 16..text.len() {
        if let Err(e) = cmod::parse(&text[..n], p) {
            match e {
                CmodError::Syntax {
                    at: Location::Line { line, .. },
                    ..
                } => {
                    assert!(line <= lines, "prefix {n}: line {line}");
                }
                e => panic!("prefix {n}: {e}"),
            }
        }
    }
    // Garbled: every byte of the binary model replaced in turn, deterministic; none panics.
    let mut state = 0x9E37_79B9u32;
    for i in 16..bin.len() {
        let mut g = bin.clone();
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        g[i] ^= (state >> 24) as u8 | 1;
        let _ = cmod::parse(&g, p);
    }
    // A garbled vertex count cannot make the reader allocate what the file cannot hold.
    let mut huge = bin.clone();
    let at = huge
        .windows(2)
        .position(|w| w == 1013i16.to_le_bytes())
        .expect("vertices")
        + 2;
    huge[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_eq!(
        syntax_at(cmod::parse(&huge, p)),
        Location::Offset(at as u64)
    );
    // ASCII: a bad number names its line and column.
    let bad = ASCII_MODEL.replace("12.5", "1x.5");
    assert_eq!(
        syntax_at(cmod::parse(bad.as_bytes(), p)),
        Location::Line { line: 6, col: 11 }
    );
}

#[test]
fn issue_15_cli_bad_models_exit_1_with_the_location() {
    let dir = temp_dir("cli");
    let real = std::fs::read(Path::new(COMMUNITY).join("models/abell39.cmod")).expect("abell39");
    let cases: [(&str, Vec<u8>, &str); 3] = [
        (
            "truncated.cmod",
            real[..5000].to_vec(),
            "truncated.cmod: byte 64: 655 vertices",
        ),
        (
            "garbled.cmod",
            {
                let mut g = real.clone();
                g[0x30] = 0x77;
                g
            },
            "garbled.cmod: byte 48: vertex attribute semantic 119",
        ),
        (
            "empty.cmod",
            Vec::new(),
            "empty.cmod:1:1: the file is empty",
        ),
    ];
    for (name, bytes, want) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).expect("write");
        let out = common::nebulon_with_cache(&dir.join("cache"))
            .args(["vol", "from-cmod"])
            .arg(&path)
            .arg("--out")
            .arg(dir.join("out.vol"))
            .output()
            .expect("run nebulon");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(stderr.contains(want), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    assert!(
        !dir.join("out.vol").exists(),
        "nothing is written for a bad model"
    );
}

/// A white RGBA texture whose alpha is a Gaussian of σ (in units of its half-width).
fn gaussian_texture(path: &Path, sigma: f64) {
    let n = 256u32;
    let img = image::RgbaImage::from_fn(n, n, |x, y| {
        let dx = (x as f64 + 0.5) / (n as f64 * 0.5) - 1.0;
        let dy = (y as f64 + 0.5) / (n as f64 * 0.5) - 1.0;
        let a = (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp();
        image::Rgba([255, 255, 255, (255.0 * a).round() as u8])
    });
    img.save(path).expect("write texture");
}

/// One Gaussian sprite at the centre of a model folder laid out like an add-on.
fn gaussian_model(dir: &Path, sigma: f64, color: [f32; 3], opacity: f32) -> PathBuf {
    std::fs::create_dir_all(dir.join("models")).expect("models");
    std::fs::create_dir_all(dir.join("textures/medres")).expect("textures");
    gaussian_texture(&dir.join("textures/medres/gauss.png"), sigma);
    let model = dir.join("models/gauss.cmod");
    let text = format!(
        "#celmodel__ascii\nmaterial\n opacity {opacity}\n texture0 \"gauss.png\"\nend_material\n\
         mesh\nvertexdesc\nposition f3\ncolor0 f3\npointsize f1\nend_vertexdesc\n\
         vertices 1\n0 0 0 {} {} {} 1\nsprites 0 1\n0\nend_mesh\n",
        color[0], color[1], color[2]
    );
    std::fs::write(&model, text).expect("write model");
    model
}

/// The splat of one Gaussian sprite against its closed form: its voxels hold the
/// sprite's whole emission `(2w/s)·s³·2πσ²`, and a ray through the volume integrates
/// `w·exp(−ρ²/2σ²)`, the texture's own profile, at every impact parameter ρ.
#[test]
fn issue_15_gaussian_sprite_splat_matches_the_closed_form() {
    let dir = temp_dir("gauss");
    let sigma = 0.25;
    let color = [0.8f32, 0.5, 0.25];
    let opacity = 0.5;
    let model = gaussian_model(&dir, sigma, color, opacity);
    let loaded = cmod::load(&model).expect("model");
    let prep = splat::prepare(&loaded, &model).expect("prepare");
    assert!(prep.warnings.is_empty(), "{:?}", prep.warnings);
    // The sprite fills the normalised box: centre 0, half-width 1.
    assert_eq!(prep.sprites[0].radius, 1.0);
    // The resolution rule: 16 voxels across the only sprite.
    assert_eq!(Grid::for_model(&prep, 128).dims, [16, 16, 16]);
    assert_eq!(Grid::for_model(&prep, 6).dims, [6, 6, 6]);

    let w = color.map(|c| (c * opacity) as f64);
    for n in [4u32, 16, 64] {
        let grid = Grid::with_n(&prep, n);
        let splatter = Splatter::new(&prep, grid);
        let h = grid.voxel();
        // Total emission, from the f32 densities (before bytes).
        let mut total = [0f64; 3];
        for k in 0..grid.dims[2] {
            for v in splatter.slice(k) {
                for c in 0..3 {
                    total[c] += v[c] as f64 * h.powi(3);
                }
            }
        }
        // The closed form (the Gaussian's tail beyond ρ = 1 is e^-8 of its peak; the
        // texture's 8-bit alpha adds ≈ 0.2 %).
        for c in 0..3 {
            let want = 2.0 * w[c] * 2.0 * std::f64::consts::PI * sigma * sigma;
            assert!(
                (total[c] - want).abs() < 0.01 * want,
                "n = {n}, channel {c}: total emission {} vs closed form {want}",
                total[c]
            );
        }
    }

    // Through the bytes and the raymarcher: the line integral at impact parameter ρ (in
    // sprite half-widths) is w·exp(−ρ²/2σ²) once intensity is the converter's.
    let out = dir.join("gauss.vol");
    let c = splat::convert_file(&model, 64, &out).expect("convert");
    let file = VolumeFile::open(&out).expect("vol");
    let cpu = CpuVolume::new(file.dims(), file.read_voxels().expect("read"));
    // At --size 64 the rule still picks 16 voxels; redo it at 64 for a finer profile.
    assert_eq!(c.dims, [16, 16, 16]);
    let fine = dir.join("gauss64.vol");
    let (bytes, max) = Splatter::new(&prep, Grid::with_n(&prep, 64)).to_vol_bytes();
    std::fs::write(&fine, &bytes).expect("write");
    let fine_file = VolumeFile::open(&fine).expect("vol");
    let fine_cpu = CpuVolume::new(fine_file.dims(), fine_file.read_voxels().expect("read"));
    let placement = NebulaPlacement {
        center_ly: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
        radius_ly: 1.0,
    };
    for (cpu, intensity, tol, what) in [
        (&fine_cpu, max, 0.02, "64 voxels"),
        (&cpu, c.celestia_intensity, 0.06, "the rule's 16 voxels"),
    ] {
        for rho in [0.0, 0.2, 0.4] {
            // A camera on +z far away, looking at (rho, 0, 0) in a 1-pixel image: one ray
            // parallel to z through that point (the view's 1e-6 rad cone is negligible).
            let eye = DVec3::new(rho, 0.0, 1e6);
            let camera = Camera::look_at(eye, DVec3::new(rho, 0.0, 0.0), DVec3::Y, 1e-6);
            let settings = RenderSettings {
                intensity,
                method: Method::Exact,
                ..RenderSettings::default()
            };
            let view = NebulaView::new(&camera, [1, 1], &placement, cpu.dims, &settings);
            let px = render_linear([1, 1], &[(view, cpu)])[0];
            for ch in 0..3 {
                let want = w[ch] * (-rho * rho / (2.0 * sigma * sigma)).exp();
                let got = px[ch] as f64;
                assert!(
                    (got - want).abs() < tol * w[ch],
                    "{what}, ρ = {rho}, channel {ch}: line integral {got} vs closed form {want}"
                );
            }
        }
    }
}

#[test]
fn issue_15_splat_bytes_do_not_depend_on_threads() {
    let model = Path::new(COMMUNITY).join("models/hltau.cmod");
    let loaded = cmod::load(&model).expect("hltau");
    let prep = splat::prepare(&loaded, &model).expect("prepare");
    let grid = Grid::for_model(&prep, 64);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| Splatter::new(&prep, grid).to_vol_bytes())
    };
    let (one, max1) = run(1);
    let (three, max3) = run(3);
    assert_eq!(max1, max3);
    assert!(one == three, "the bytes differ between 1 and 3 threads");
}

#[test]
fn issue_15_real_models_read_and_place_as_celestia_does() {
    let a39 = cmod::load(&Path::new(COMMUNITY).join("models/abell39.cmod")).expect("abell39");
    assert_eq!(a39.model.encoding, Encoding::Binary);
    assert!(a39.warnings.is_empty(), "{:?}", a39.warnings);
    let s = a39.model.sprites();
    assert_eq!(s.len(), 655);
    assert_eq!((s[0].position, s[0].size), ([0.0, -1.0, 0.0], 0.3));
    assert_eq!(a39.model.materials[0].texture0(), Some("27px.png"));
    assert!((a39.model.materials[0].opacity - 0.09).abs() < 1e-6);
    // Positions on the unit sphere, each ±0.3: the box is ±1.3 on every axis, so
    // Celestia's normalisation scales by 2/2.6.
    let p = cmod::Placement::of(&a39.model).expect("box");
    assert!((p.scale - 2.0 / 2.6).abs() < 1e-3, "{}", p.scale);

    let hl = cmod::load(&Path::new(COMMUNITY).join("models/hltau.cmod")).expect("hltau");
    assert_eq!(hl.model.encoding, Encoding::Ascii);
    let s = hl.model.sprites();
    assert_eq!(s.len(), 2048);
    assert_eq!(s[0].color, [0.55, 0.46, 0.40]);
    assert_eq!(hl.model.materials[0].blend, BlendMode::Normal);
}

/// Pixel difference statistics between two linear images.
struct Diff {
    /// Σ|a − b| / Σ a over all pixels and channels.
    relative_l1: f64,
    /// (Σ b − Σ a) / Σ a: the total flux of b relative to a.
    flux: f64,
}

fn diff(celestia: &[[f32; 3]], nebulon: &[glam::Vec3]) -> Diff {
    let (mut l1, mut sa, mut sb) = (0.0f64, 0.0f64, 0.0f64);
    for (a, b) in celestia.iter().zip(nebulon) {
        for c in 0..3 {
            let (a, b) = (a[c].clamp(0.0, 1.0) as f64, b[c].clamp(0.0, 1.0) as f64);
            l1 += (a - b).abs();
            sa += a;
            sb += b;
        }
    }
    Diff {
        relative_l1: l1 / sa,
        flux: (sb - sa) / sa,
    }
}

/// A linear image turned 90° clockwise about its centre on a canvas of its own size
/// (black where the turned image does not reach).
fn turned_90(px: &[glam::Vec3], [w, h]: [u32; 2]) -> Vec<glam::Vec3> {
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    (0..w * h)
        .map(|p| {
            let (x, y) = ((p % w) as f64 + 0.5 - cx, (p / w) as f64 + 0.5 - cy);
            let (sx, sy) = (cx + y, cy - x);
            if sx < 0.0 || sy < 0.0 || sx >= w as f64 || sy >= h as f64 {
                glam::Vec3::ZERO
            } else {
                px[(sy as u32 * w + sx as u32) as usize]
            }
        })
        .collect()
}

/// A linear image moved right by `dx` and down by `dy` pixels.
fn shifted_by(px: &[glam::Vec3], [w, h]: [u32; 2], dx: u32, dy: u32) -> Vec<glam::Vec3> {
    (0..w * h)
        .map(|p| {
            let (x, y) = (p % w, p / w);
            if x < dx || y < dy {
                glam::Vec3::ZERO
            } else {
                px[((y - dy) * w + x - dx) as usize]
            }
        })
        .collect()
}

fn save_linear(path: &Path, size: [u32; 2], px: impl Fn(usize) -> [f32; 3]) {
    let img = image::RgbImage::from_fn(size[0], size[1], |i, j| {
        let v = px((j * size[0] + i) as usize);
        image::Rgb(v.map(|x| (255.0 * x.clamp(0.0, 1.0)).round() as u8))
    });
    img.save(path).expect("save png");
}

/// Celestia's look against Nebulon's volume, two poses per community model (near: the
/// `--view near` pose; side: 3 radii away along the nebula's own x, the disk edge-on).
///
/// Two comparisons, because they are two models of the same sprites, not one renderer
/// twice:
/// 1. Against the sprites drawn with *additive* blending, the conversion's own check:
///    the volume keeps every sprite's projected profile and its whole emission, so what
///    remains is (a) Celestia's point size `pointScale · size / length(eye → sprite)`,
///    which uses the distance, not the depth: a sprite θ off the view axis is drawn
///    cos θ smaller than its perspective projection, its flux cos² θ (−12 % at 20°; with
///    the depth instead, the flux gap measured 2–5 % instead of 6–10 %), and (b) the
///    voxel grid, which widens each sprite by about a voxel (its emission is kept). Bound:
///    relative L1 per pose the measured value with a quarter's margin (measured Abell 39
///    0.098 near, 0.072 side; the disk 0.085, 0.068), and flux within −3 %..+15 %
///    (measured +6–10 %).
/// 2. Against Celestia's real `normal` blending: every sprite also dims what lies behind
///    it by `1 − opacity·T.a`, which an emission volume cannot do, so Celestia loses flux
///    where sprites pile up (measured: Abell 39 −10 %, opacity 0.09; the disk −28 %
///    from 19° above and −49 % edge-on, opacity 0.5, where the layers saturate to the sprite
///    colour while the volume's sum clamps to white). The volume is never darker than
///    Celestia (flux ≥ −3 %); the relative L1 bounds per pose are the measured values
///    with margin (0.214, 0.187, 0.467, 1.104), a regression guard, not a claim of likeness.
///
/// Negative controls: Nebulon's image moved by (6, 4) px must fail every bound (measured
/// against the additive sprites 0.25, 0.28, 0.69, 1.02; against normal blending 0.32,
/// 0.33, 0.88, 1.88), and turned 90° about the view's centre must fail the additive bound
/// (0.149, 0.120, 1.39, 1.96) and, for the disk, the normal one (1.69, 2.98). Abell 39 is
/// a round shell: turned, its image against normal blending (0.229, 0.203) differs from
/// Celestia's little more than its own does, so that control is left out for it.
#[test]
fn issue_15_volume_matches_celestias_look() {
    let size = [320u32, 240];
    let out_dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("issue_15");
    std::fs::create_dir_all(&out_dir).expect("out dir");
    struct Case {
        file: &'static str,
        radius: f64,
        /// Relative L1 bounds against the additive sprites, near and side.
        max_l1_add: [f64; 2],
        /// Relative L1 bounds against Celestia's normal blending, near and side.
        max_l1_normal: [f64; 2],
        /// Round: a turned image is no control against normal blending.
        round: bool,
    }
    let cases = [
        Case {
            file: "abell39.cmod",
            radius: 2.54,
            max_l1_add: [0.12, 0.1],
            max_l1_normal: [0.24, 0.21],
            round: true,
        },
        Case {
            file: "hltau.cmod",
            radius: 0.3,
            max_l1_add: [0.11, 0.09],
            max_l1_normal: [0.52, 1.2],
            round: false,
        },
    ];
    let mut report = String::new();
    let mut failures = String::new();
    for case in cases {
        let model = Path::new(COMMUNITY).join("models").join(case.file);
        let loaded = cmod::load(&model).expect("model");
        let prep = splat::prepare(&loaded, &model).expect("prepare");
        assert!(prep.looks[0].texture.is_some(), "27px.png is found");
        let grid = Grid::for_model(&prep, 128);
        let (bytes, max) = Splatter::new(&prep, grid).to_vol_bytes();
        let cpu = CpuVolume::new(grid.dims, bytes[12..].to_vec());
        let placement = NebulaPlacement {
            center_ly: DVec3::new(10.0, -20.0, 30.0),
            orientation: DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7),
            radius_ly: case.radius,
        };
        let fov = 45f64.to_radians();
        let near = nebula_camera(&placement, grid.dims, View::Near, None, fov);
        // Side on, from the nebula's own +x, 3 radii away.
        let side_eye = placement.center_ly
            + placement.orientation * DVec3::new(3.0, 0.0, 0.0) * placement.radius_ly;
        let side = Camera::look_at(
            side_eye,
            placement.center_ly,
            placement.orientation * DVec3::Y,
            fov,
        );
        let stem = case.file.trim_end_matches(".cmod");
        let mut additive = prep.clone();
        for l in &mut additive.looks {
            l.blend = BlendMode::Add;
        }
        for (p, (pose, camera)) in [("near", near), ("side", side)].into_iter().enumerate() {
            let celestia = look::render_linear(&prep, &placement, &camera, size);
            let celestia_add = look::render_linear(&additive, &placement, &camera, size);
            let settings = RenderSettings {
                intensity: max,
                method: Method::Exact,
                ..RenderSettings::default()
            };
            let view = NebulaView::new(&camera, size, &placement, grid.dims, &settings);
            let nebulon = render_linear(size, &[(view, &cpu)]);
            let d = diff(&celestia, &nebulon);
            let a = diff(&celestia_add, &nebulon);
            // Negative controls: Nebulon's image turned 90° about its centre, and moved by
            // (6, 4) px, against the same references.
            let turned = turned_90(&nebulon, size);
            let moved = shifted_by(&nebulon, size, 6, 4);
            let controls = [
                (diff(&celestia_add, &turned), diff(&celestia, &turned)),
                (diff(&celestia_add, &moved), diff(&celestia, &moved)),
            ];
            report += &format!(
                "{stem} {pose}: vs additive sprites L1 {:.3}, flux {:+.3}; vs Celestia (normal) \
                 L1 {:.3}, flux {:+.3}; turned: {:.3} / {:.3}, moved: {:.3} / {:.3}\n",
                a.relative_l1,
                a.flux,
                d.relative_l1,
                d.flux,
                controls[0].0.relative_l1,
                controls[0].1.relative_l1,
                controls[1].0.relative_l1,
                controls[1].1.relative_l1,
            );
            save_linear(
                &out_dir.join(format!("{stem}-{pose}-celestia.png")),
                size,
                |i| celestia[i],
            );
            save_linear(
                &out_dir.join(format!("{stem}-{pose}-nebulon.png")),
                size,
                |i| nebulon[i].to_array(),
            );
            let add_bound = case.max_l1_add[p];
            if !(a.relative_l1 <= add_bound && (-0.03..=0.15).contains(&a.flux)) {
                failures += &format!(
                    "{stem} {pose}: against additive sprites relative L1 {:.3} (bound {add_bound}), \
                     flux {:+.3} (bounds -0.03..=0.15)\n",
                    a.relative_l1, a.flux,
                );
            }
            let normal_bound = case.max_l1_normal[p];
            for (what, (add, normal), check_normal) in [
                ("turned", &controls[0], !case.round),
                ("moved", &controls[1], true),
            ] {
                if add.relative_l1 <= add_bound
                    || (check_normal && normal.relative_l1 <= normal_bound)
                {
                    failures += &format!(
                        "{stem} {pose}: the image {what} passes a bound: L1 {:.3} against the \
                         additive sprites (bound {add_bound}), {:.3} against normal blending \
                         (bound {normal_bound})\n",
                        add.relative_l1, normal.relative_l1,
                    );
                }
            }
            if !(d.relative_l1 <= normal_bound && d.flux >= -0.03) {
                failures += &format!(
                    "{stem} {pose}: against Celestia relative L1 {:.3} (bound {}), flux {:+.3} \
                     (at least -0.03)\n",
                    d.relative_l1, case.max_l1_normal[p], d.flux,
                );
            }
        }
    }
    eprintln!("{report}");
    assert!(
        failures.is_empty(),
        "{failures}images in {}",
        out_dir.display()
    );
}

/// The done-when shots, through the universe: a `.cmod` Mesh resolves to a volume that
/// is converted into the cache on first use (with its JSON), rendered on the GPU equal to
/// the CPU reference of the same files, and shows the model: Abell 39's shell is
/// limb-brightened (a glow would peak at the centre), the disk is much wider than tall.
#[test]
fn issue_15_shots_of_the_community_nebulae_show_the_models() {
    let dir = temp_dir("shots");
    let cache = dir.join("cache");
    let shot = |name: &str, out: &Path, cpu: bool| {
        let mut cmd = common::nebulon_with_cache(&cache);
        cmd.args([
            "shot",
            "--catalog",
            COMMUNITY,
            "--goto",
            name,
            "--view",
            "near",
        ])
        .args(["--size", "160x120", "--out"])
        .arg(out);
        if cpu {
            cmd.arg("--cpu");
        }
        let o = cmd.output().expect("run nebulon");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        image::open(out).expect("png").to_rgba8()
    };
    let lum = |img: &image::RgbaImage, x: u32, y: u32| {
        let p = img.get_pixel(x, y);
        p[0] as f64 + p[1] as f64 + p[2] as f64
    };
    for (name, stem) in [("Abell 39", "abell39"), ("Disk Test", "hltau")] {
        let gpu = shot(name, &dir.join(format!("{stem}.png")), false);
        let cpu = shot(name, &dir.join(format!("{stem}-cpu.png")), true);
        let entries: Vec<_> = std::fs::read_dir(cache.join("cmod-v1"))
            .expect("the conversion is cached")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(stem))
            .collect();
        // Issue 29: and its mean light (`.light`, for a point without an AbsMag).
        assert_eq!(
            entries.len(),
            3,
            "{entries:?}: the .vol, its .vol.json and its .light"
        );
        let (mut max, mut sum) = (0u8, 0u64);
        for (a, b) in gpu.pixels().zip(cpu.pixels()) {
            for c in 0..3 {
                let d = a[c].abs_diff(b[c]);
                max = max.max(d);
                sum += d as u64;
            }
        }
        let mean = sum as f64 / (3 * 160 * 120) as f64;
        // The project's GPU-vs-CPU tolerance (tests/common: 2 units, mean 0.25).
        assert!(
            max <= 2 && mean <= 0.25,
            "{name}: GPU vs CPU max {max}, mean {mean:.3}"
        );

        // Brightness profile along the middle row.
        let row: Vec<f64> = (0..160).map(|x| lum(&gpu, x, 60)).collect();
        let peak = row.iter().copied().fold(0.0, f64::max);
        assert!(peak > 60.0, "{name}: the nebula is visible (peak {peak})");
        if stem == "abell39" {
            let centre = lum(&gpu, 80, 60);
            assert!(
                peak > 1.8 * centre,
                "{name}: a shell is brighter at its limb ({peak}) than at its centre ({centre})"
            );
        } else {
            let lit = |v: f64| v > 0.1 * peak;
            let width = row.iter().filter(|&&v| lit(v)).count();
            let height = (0..120).filter(|&y| lit(lum(&gpu, 80, y))).count();
            assert!(
                width > 2 * height,
                "{name}: a disk seen from slightly above is wide ({width} px) and flat ({height} px)"
            );
        }
    }
}
