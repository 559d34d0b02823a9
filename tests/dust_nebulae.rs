//! Issue 28's shipped reflection and dark nebulae: the `vol gen` presets' optical depths
//! against the cited extinctions (integrated here from the file's κ with this test's own
//! trilinear sampler, SPEC §2 and §3), their determinism and channels, and the bundled
//! catalog entries: they load quietly, their names resolve, their lighting stars are in the
//! shipped star catalogs, and the geometry that makes them look as they do holds (the
//! Pleiades' dust in front of Merope, IC 2118's head towards Rigel, the Iris Nebula's cloud
//! fading out inside its box). Volumes are 40 voxels on the longest axis (64 for the
//! window's test and the Iris Nebula's outline). Each test prints what it measured
//! (`--nocapture`).

mod common;

use std::path::PathBuf;
use std::process::Command;

use glam::DVec3;
use nebulon::catalog::{Catalog, CatalogRef, DeepSkyObject, ObjectKind};
use nebulon::volume::VolumeFile;
use nebulon::volume::generate::{self, Preset, dusty};

const SIZE: u32 = 40;
/// A_V per optical depth: 2.5·log10(e), written here from its definition.
fn av_of(tau: f64) -> f64 {
    2.5 * std::f64::consts::E.log10() * tau
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-dustneb-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A generated volume read back through the `.vol` reader: dims, RGB, κ.
struct Vol {
    dims: [u32; 3],
    rgb: Vec<u8>,
    kappa: Vec<f32>,
}

fn written(preset: Preset, dir: &std::path::Path) -> Vol {
    written_at(preset, dir, SIZE)
}

fn written_at(preset: Preset, dir: &std::path::Path, size: u32) -> Vol {
    let path = dir.join(format!("{preset}-{size}.vol"));
    generate::generate_to_file(preset, size, &path, false).expect("generate");
    let vol = VolumeFile::open(&path).expect("open");
    assert!(vol.has_dust(), "{preset} has no dust channel");
    Vol {
        dims: vol.dims(),
        rgb: vol.read_voxels().expect("emission"),
        kappa: vol
            .read_dust()
            .expect("a dust channel")
            .expect("valid dust"),
    }
}

impl Vol {
    fn n(&self) -> DVec3 {
        DVec3::new(
            self.dims[0] as f64,
            self.dims[1] as f64,
            self.dims[2] as f64,
        )
    }

    /// Half extents of the box in local units (the longest half-edge 1).
    fn e(&self) -> DVec3 {
        self.n() / self.n().max_element()
    }

    /// Trilinear κ at a local point, clamp-to-edge, 0 outside the box (SPEC §2).
    fn kappa_at(&self, p: DVec3) -> f64 {
        let e = self.e();
        if p.abs().cmpgt(e).any() {
            return 0.0;
        }
        let n = self.n();
        let g = ((p / (2.0 * e) + 0.5) * n - 0.5).clamp(DVec3::ZERO, n - 1.0);
        let b = g.floor();
        let w = g - b;
        let [w0, h0, _] = self.dims.map(|d| d as usize);
        let at = |i: usize, j: usize, k: usize| -> f64 {
            let (mx, my, mz) = (
                self.dims[0] as usize - 1,
                self.dims[1] as usize - 1,
                self.dims[2] as usize - 1,
            );
            self.kappa[i.min(mx) + w0 * (j.min(my) + h0 * k.min(mz))] as f64
        };
        let (i, j, k) = (b.x as usize, b.y as usize, b.z as usize);
        let mut sum = 0.0;
        for c in 0..8 {
            let (di, dj, dk) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
            let wx = if di == 1 { w.x } else { 1.0 - w.x };
            let wy = if dj == 1 { w.y } else { 1.0 - w.y };
            let wz = if dk == 1 { w.z } else { 1.0 - w.z };
            sum += wx * wy * wz * at(i + di, j + dj, k + dk);
        }
        sum
    }

    /// Optical depth along z through local `(x, y)`, from the back face to the front face,
    /// in SPEC §3's path-length unit (local units are twice it).
    fn tau_z(&self, x: f64, y: f64) -> f64 {
        let ez = self.e().z;
        let steps = 4000;
        let dz = 2.0 * ez / steps as f64;
        (0..steps)
            .map(|k| self.kappa_at(DVec3::new(x, y, -ez + (k as f64 + 0.5) * dz)))
            .sum::<f64>()
            * dz
            * 0.5
    }

    /// Optical depth through the whole box along `axis` (0 x, 1 y, 2 z) through `p` (its
    /// `axis` component ignored), as [`Vol::tau_z`].
    fn tau_along(&self, axis: usize, p: DVec3) -> f64 {
        let ea = self.e()[axis];
        let steps = 2000;
        let ds = 2.0 * ea / steps as f64;
        (0..steps)
            .map(|k| {
                let mut q = p;
                q[axis] = -ea + (k as f64 + 0.5) * ds;
                self.kappa_at(q)
            })
            .sum::<f64>()
            * ds
            * 0.5
    }

    /// The mean of [`Vol::tau_z`] over a square beam of half-width `beam` (5 × 5 rays), as
    /// an extinction map's beam averages (the presets' docs define their reference so).
    fn tau_beam(&self, x: f64, y: f64, beam: f64) -> f64 {
        let o = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let mut sum = 0.0;
        for dy in o {
            for dx in o {
                sum += self.tau_z(x + dx * beam, y + dy * beam);
            }
        }
        sum / 25.0
    }

    /// Voxel `v`'s centre in local units.
    fn centre(&self, v: usize) -> DVec3 {
        let [w, h, _] = self.dims.map(|d| d as usize);
        let idx = DVec3::new((v % w) as f64, ((v / w) % h) as f64, (v / (w * h)) as f64);
        ((idx + 0.5) / self.n() - 0.5) * 2.0 * self.e()
    }

    /// The κ-weighted mean position (local units).
    fn dust_centroid(&self) -> DVec3 {
        let (mut sum, mut mass) = (DVec3::ZERO, 0.0);
        for (v, &k) in self.kappa.iter().enumerate() {
            sum += self.centre(v) * k as f64;
            mass += k as f64;
        }
        sum / mass
    }
}

/// The extinction each nebula's sources give along its reference ray, and the range the
/// generated volume's must fall in (the grid's trilinear sampling of sharp features costs a
/// few per cent): written here from the papers, not from the presets.
fn cited_av(preset: Preset) -> (f64, std::ops::RangeInclusive<f64>) {
    match preset {
        // E(B−V) ≈ 0.04 × R_V 3.1 (Breger 1986; An et al. 2007).
        Preset::Ngc1435 => (0.12, 0.10..=0.14),
        // A few magnitudes in L1174 around HD 200775 (Fuente et al. 1998).
        Preset::Ngc7023 => (5.0, 4.3..=5.7),
        // A_K ≈ 1 in Orion B around NGC 2068 (Lombardi et al. 2011).
        Preset::M78 => (9.0, 7.8..=10.2),
        // ≈ 1 through the head (Kun et al. 2001).
        Preset::Ic2118 => (1.0, 0.85..=1.15),
        // "A_V up to ~30" through the centre (Alves, Lada & Lada 2001).
        Preset::Barnard68 => (30.0, 25.0..=35.0),
        // ≈ 10 through the head (Habart et al. 2005).
        Preset::Horsehead => (10.0, 8.5..=11.5),
        other => panic!("{other} has no dust"),
    }
}

#[test]
fn issue_28_each_dusty_preset_has_its_cited_extinction_through_its_reference_ray() {
    let dir = temp_dir("tau");
    for preset in Preset::DUSTY {
        let vol = written(preset, &dir);
        let shape = dusty::shape(preset).expect("a dusty preset has a shape");
        let [x, y] = shape.reference_xy.map(|c| c as f64);
        let av = av_of(vol.tau_beam(x, y, dusty::BEAM as f64));
        let (cited, range) = cited_av(preset);
        println!(
            "{preset}: {:?} A_V {av:.3} along z through ({x}, {y}) (beam {}), cited {cited}",
            vol.dims,
            dusty::BEAM
        );
        assert_eq!(
            shape.reference_av, cited,
            "{preset}'s preset and its source differ"
        );
        assert!(
            range.contains(&av),
            "{preset}: A_V {av:.3} not in {range:?}"
        );
    }
    // Barnard 68's centre is its most opaque line of sight; beside it the sphere thins out.
    let b68 = written(Preset::Barnard68, &dir);
    let (centre, half) = (b68.tau_z(0.0, 0.0), b68.tau_z(0.45, 0.0));
    println!(
        "barnard68: A_V {:.2} at the centre, {:.2} half-way out",
        av_of(centre),
        av_of(half)
    );
    assert!(half < 0.5 * centre && half > 0.05 * centre);
    assert_eq!(
        b68.tau_z(0.0, 0.95),
        0.0,
        "dust outside the globule's radius"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dusty_presets_are_deterministic_finite_and_glow_only_in_ic_434() {
    let dir = temp_dir("channels");
    for preset in Preset::DUSTY {
        let a = (
            generate::generate(preset, 33),
            generate::generate_dust(preset, 33).expect("dusty"),
        );
        let b = (
            generate::generate(preset, 33),
            generate::generate_dust(preset, 33).expect("dusty"),
        );
        assert!(a == b, "{preset} differs between two runs");
        let vol = written(preset, &dir);
        assert!(
            vol.kappa.iter().all(|k| k.is_finite() && *k >= 0.0),
            "{preset}"
        );
        let max = vol.kappa.iter().copied().fold(0.0, f32::max);
        let lit = vol.rgb.iter().filter(|&&b| b != 0).count();
        println!("{preset}: max κ {max:.3}, {lit} non-zero emission bytes");
        assert!(max > 0.0, "{preset} has no dust");
        if preset == Preset::Horsehead {
            assert!(lit > 0, "IC 434 does not glow");
        } else {
            assert_eq!(lit, 0, "{preset} is dust only but emits");
        }
        // Nothing on the box faces: the dust ends inside the box.
        for (v, &k) in vol.kappa.iter().enumerate() {
            let c = vol.centre(v).abs();
            let face = (vol.e() - c).min_element() < 1.0 / SIZE as f64 * 1.01;
            assert!(!face || k == 0.0, "{preset}: κ {k} on a face at {c}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_horsehead_hides_ic_434_behind_it() {
    let dir = temp_dir("horsehead");
    let vol = written(Preset::Horsehead, &dir);
    // IC 434's emission lies behind (−z, away from the Sun) the dust in front of it.
    let (mut ez, mut e) = (0.0, 0.0);
    for v in 0..vol.kappa.len() {
        let r = vol.rgb[3 * v] as f64;
        ez += vol.centre(v).z * r;
        e += r;
    }
    let glow_z = ez / e;
    let dust_z = vol.dust_centroid().z;
    println!("horsehead: emission at z {glow_z:.3}, dust at z {dust_z:.3}");
    assert!(glow_z < dust_z - 0.2);
    // Seen from the Sun (+z), the red glow behind the head is dimmed by e^{−τ} of the dust
    // in front of each sample; beside the head (west of it) it comes through.
    let shape = dusty::shape(Preset::Horsehead).expect("dusty");
    let seen = |x: f64, y: f64| -> (f64, f64) {
        let (w, h, d) = (
            vol.dims[0] as usize,
            vol.dims[1] as usize,
            vol.dims[2] as usize,
        );
        let i = (((x / vol.e().x + 1.0) * 0.5 * w as f64) as usize).min(w - 1);
        let j = (((y / vol.e().y + 1.0) * 0.5 * h as f64) as usize).min(h - 1);
        let ds = 1.0 / SIZE as f64;
        let (mut tau, mut through, mut behind) = (0.0, 0.0, 0.0);
        for k in (0..d).rev() {
            let v = i + w * (j + h * k);
            let kappa = vol.kappa[v] as f64;
            let c = vol.rgb[3 * v] as f64 / 255.0;
            through += c * ds * (-(tau + 0.5 * kappa * ds)).exp();
            behind += c * ds;
            tau += kappa * ds;
        }
        (through, behind)
    };
    let [hx, hy] = shape.reference_xy.map(|c| c as f64);
    let (head, head_behind) = seen(hx, hy);
    let (beside, beside_behind) = seen(0.5, hy);
    println!(
        "horsehead: glow seen through the head {head:.2e} of {head_behind:.2e}; beside it {beside:.2e} of {beside_behind:.2e}"
    );
    assert!(head_behind > 0.0 && head < 1e-3 * head_behind);
    assert!(beside > 0.3 * beside_behind && beside > 100.0 * head);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn vol_info_shows_the_dust_of_each_preset() {
    let dir = temp_dir("info");
    for preset in Preset::DUSTY {
        let path = dir.join(format!("{preset}.vol"));
        let bin = env!("CARGO_BIN_EXE_nebulon");
        let gen_out = Command::new(bin)
            .env("NEBULON_CACHE_DIR", dir.join("cache"))
            .args([
                "vol",
                "gen",
                "--preset",
                preset.name(),
                "--size",
                "32",
                "--out",
            ])
            .arg(&path)
            .output()
            .expect("run vol gen");
        assert!(gen_out.status.success(), "{preset}: {gen_out:?}");
        let info = Command::new(bin)
            .env("NEBULON_CACHE_DIR", dir.join("cache"))
            .args(["vol", "info", "--json"])
            .arg(&path)
            .output()
            .expect("run vol info");
        assert!(info.status.success(), "{preset}: {info:?}");
        let json: serde_json::Value = serde_json::from_slice(&info.stdout).expect("json");
        let dust = &json["dust"];
        println!("{preset}: {dust}");
        assert_eq!(dust["format_version"], 2, "{preset}: {json}");
        assert!(
            dust["max"].as_f64().is_some_and(|m| m > 0.0),
            "{preset}: {json}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// --- The bundled catalog. --------------------------------------------------------------

const NEBULA_FILE: &str = "reflection-and-dark-nebulae.dsc";
const STAR_FILE: &str = "stars-nebulae.stc";

fn bundled() -> Catalog {
    // The bundled catalogs as this test binary's own cache holds them (never the user's).
    common::in_process_cache();
    let mut catalog = Catalog::new();
    let reports = catalog
        .load_path(&nebulon::bundled::catalog_dir())
        .expect("the bundled catalogs load");
    for report in &reports {
        let name = report
            .path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("");
        if name == NEBULA_FILE || name == STAR_FILE {
            assert!(
                report.diagnostics.is_empty(),
                "{name} is not quiet: {:?}",
                report.diagnostics
            );
        }
    }
    for file in [NEBULA_FILE, STAR_FILE] {
        assert!(
            reports.iter().any(|r| r.path.ends_with(file)),
            "{file} is not among the bundled catalogs"
        );
    }
    catalog
}

fn nebula<'c>(catalog: &'c Catalog, name: &str) -> &'c DeepSkyObject {
    let index = catalog
        .find(name)
        .unwrap_or_else(|| panic!("no object named {name:?}"));
    catalog.get(index).expect("found")
}

fn star_pos(catalog: &Catalog, name: &str) -> DVec3 {
    match catalog.lookup(name) {
        Some(CatalogRef::Star(i)) => catalog.stars().get(i).expect("found").pos_ly,
        other => panic!("{name:?} is not a star of the shipped catalogs: {other:?}"),
    }
}

/// A universe-frame point in a nebula's box, local units (SPEC §2: T · R(q) · S(Radius)).
fn local_of(obj: &DeepSkyObject, p: DVec3) -> DVec3 {
    obj.orientation().inverse() * (p - obj.position_ly) / obj.radius_ly
}

#[test]
fn issue_28_nebulae_and_their_stars_resolve_by_every_name() {
    let catalog = bundled();
    for (names, preset) in [
        (&["NGC 1435", "Merope Nebula"][..], Preset::Ngc1435),
        (&["NGC 7023", "Iris Nebula"][..], Preset::Ngc7023),
        (&["M 78", "NGC 2068"][..], Preset::M78),
        (&["IC 2118", "Witch Head Nebula"][..], Preset::Ic2118),
        (&["Barnard 68"][..], Preset::Barnard68),
        (
            &["Horsehead Nebula", "Barnard 33", "IC 434"][..],
            Preset::Horsehead,
        ),
    ] {
        let first = nebula(&catalog, names[0]);
        for name in names {
            let obj = nebula(&catalog, name);
            assert!(std::ptr::eq(obj, first), "{name:?} names another object");
        }
        let ObjectKind::Nebula { mesh, .. } = &first.kind else {
            panic!("{} is not a nebula", names[0]);
        };
        let stem = mesh
            .as_ref()
            .and_then(|m| m.file_stem())
            .and_then(|s| s.to_str())
            .expect("a Mesh");
        assert_eq!(Preset::from_name(stem), Some(preset), "{}", names[0]);
        println!(
            "{}: {:.1} ly away, Radius {} ly",
            names[0],
            first.position_ly.length(),
            first.radius_ly
        );
    }
    for star in [
        "Merope",
        "Alcyone",
        "Electra",
        "Maia",
        "HD 200775",
        "HD 38563 A",
        "HD 38563 B",
        "Rigel",
    ] {
        star_pos(&catalog, star);
    }
    // `catalog find` resolves them as users type them.
    let out = Command::new(env!("CARGO_BIN_EXE_nebulon"))
        .env("NEBULON_CACHE_DIR", temp_dir("find"))
        .args(["catalog", "find", "Witch Head Nebula", "--json"])
        .output()
        .expect("run catalog find");
    assert!(out.status.success(), "{out:?}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(json["name"], "IC 2118", "{json}");
}

#[test]
fn issue_28_the_stars_sit_where_their_nebulae_need_them() {
    let catalog = bundled();
    // HD 200775 at the Iris Nebula's centre; HD 38563 A and B inside M 78's box, north.
    let iris = nebula(&catalog, "Iris Nebula");
    let hd200775 = local_of(iris, star_pos(&catalog, "HD 200775"));
    assert!(hd200775.length() < 0.05, "HD 200775 at {hd200775}");
    let m78 = nebula(&catalog, "M 78");
    for star in ["HD 38563 A", "HD 38563 B"] {
        let p = local_of(m78, star_pos(&catalog, star));
        println!("{star} in M 78's box: {p:.3}");
        assert!(p.abs().max_element() < 0.8 && p.y > 0.1, "{star} at {p}");
    }
    // Rigel lights IC 2118 from about 40 ly, off the head's end of the box: the densest
    // dust (the head) is nearer Rigel than the dust's centre of mass is.
    let witch = nebula(&catalog, "Witch Head Nebula");
    let rigel_ly = star_pos(&catalog, "Rigel");
    let rigel = local_of(witch, rigel_ly);
    let gap = (rigel_ly - witch.position_ly).length();
    println!("Rigel in IC 2118's box: {rigel:.3}, {gap:.1} ly from its centre");
    assert!((30.0..=50.0).contains(&gap), "{gap}");
    assert!(rigel.x < -1.0, "Rigel is not off the head's side");
    let dir = temp_dir("witch");
    let vol = written(Preset::Ic2118, &dir);
    let densest = vol
        .kappa
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(v, _)| vol.centre(v))
        .expect("voxels");
    let centroid = vol.dust_centroid();
    println!("IC 2118: head (densest) at {densest:.3}, centre of mass at {centroid:.3}");
    assert!((densest - rigel).length() < (centroid - rigel).length() - 0.2);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_28_the_pleiades_dust_lies_mostly_in_front_of_merope() {
    let catalog = bundled();
    let neb = nebula(&catalog, "Merope Nebula");
    let merope = star_pos(&catalog, "Merope");
    let dir = temp_dir("pleiades");
    let vol = written(Preset::Ngc1435, &dir);
    // Each voxel's dust into the universe frame; the Sun is at the origin.
    let world = |local: DVec3| neb.position_ly + neb.orientation() * (local * neb.radius_ly);
    let (mut sum, mut mass, mut nearer) = (DVec3::ZERO, 0.0, 0.0);
    for (v, &k) in vol.kappa.iter().enumerate() {
        let p = world(vol.centre(v));
        sum += p * k as f64;
        mass += k as f64;
        if p.length() < merope.length() {
            nearer += k as f64;
        }
    }
    let centroid = sum / mass;
    println!(
        "Pleiades dust: centre of mass {:.2} ly from the Sun, Merope {:.2} ly; {:.1} % of the dust nearer the Sun than Merope",
        centroid.length(),
        merope.length(),
        100.0 * nearer / mass
    );
    assert!(centroid.length() < merope.length() - 0.5);
    assert!(nearer > 0.9 * mass);
    // Merope is under the sheet as seen from the Sun: inside the box's footprint.
    let m = local_of(neb, merope);
    assert!(m.x.abs() < 0.9 && m.y.abs() < 0.9, "Merope at {m}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_28_no_box_face_shows_the_dust_and_glow_fall_to_zero_inside_the_box() {
    // The box's faces must never show as a cut: on the outer shell of voxels both κ and
    // the emission are exactly 0, and the outer 10 % of each axis (voxel centres with
    // |c| > 0.9 e on any axis) holds only a sliver of the totals: the fields fall off
    // smoothly well inside the faces, not in the last voxel or two. At 64 voxels, so that
    // the outer 10 % is several voxels deep on every axis.
    let dir = temp_dir("window");
    for preset in Preset::DUSTY {
        let vol = written_at(preset, &dir, 64);
        let [w, h, d] = vol.dims.map(|n| n as usize);
        let e = vol.e();
        let (mut kappa_all, mut kappa_outer) = (0.0f64, 0.0f64);
        let (mut glow_all, mut glow_outer) = (0.0f64, 0.0f64);
        for v in 0..w * h * d {
            let (i, j, k) = (v % w, (v / w) % h, v / (w * h));
            let kappa = vol.kappa[v] as f64;
            let glow: f64 = vol.rgb[3 * v..3 * v + 3].iter().map(|&b| b as f64).sum();
            let shell = i == 0 || j == 0 || k == 0 || i == w - 1 || j == h - 1 || k == d - 1;
            if shell {
                assert_eq!(kappa, 0.0, "{preset}: κ at the shell voxel ({i}, {j}, {k})");
                assert_eq!(
                    glow, 0.0,
                    "{preset}: emission at the shell voxel ({i}, {j}, {k})"
                );
            }
            let c = vol.centre(v);
            let outer = (c.abs() - 0.9 * e).max_element() > 0.0;
            kappa_all += kappa;
            glow_all += glow;
            if outer {
                kappa_outer += kappa;
                glow_outer += glow;
            }
        }
        let kappa_share = kappa_outer / kappa_all;
        let glow_share = if glow_all > 0.0 {
            glow_outer / glow_all
        } else {
            0.0
        };
        println!(
            "{preset}: outer 10 % holds {:.4} % of κ, {:.4} % of the emission",
            100.0 * kappa_share,
            100.0 * glow_share
        );
        assert!(kappa_all > 0.0, "{preset} has dust");
        assert!(
            kappa_share < 0.01,
            "{preset}: {kappa_share} of κ near the faces"
        );
        assert!(
            glow_share < 0.01,
            "{preset}: {glow_share} of the glow near the faces"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_28_the_iris_nebulas_cloud_is_soft_and_well_inside_its_box_from_every_side() {
    // L1174 goes on beyond the 18′ box (Fuente et al. 1998): seen from any axis, against
    // the Milky Way's glow, the cloud must not fill the box's window with an opaque body
    // whose rim is sharp (the issue: τ rose from 0.05 to 6.7 within 20 of 128 voxels near
    // the ellipsoid's x extremes, and the τ > 1 silhouette was a box's). So on a grid over
    // each face: the opaque part (τ > 1) covers under a quarter of the face (it was about a
    // third), and the penumbra (0.1 < τ ≤ 1), where the glow shows through dimmed, is
    // at least half as large as the opaque part (it was about a third): the cloud fades
    // out, it is not cut off.
    let dir = temp_dir("iris");
    let vol = written_at(Preset::Ngc7023, &dir, 64);
    let e = vol.e();
    let n = 48;
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let (mut opaque, mut penumbra) = (0usize, 0usize);
        for j in 0..n {
            for i in 0..n {
                let mut p = DVec3::ZERO;
                p[u] = ((i as f64 + 0.5) / n as f64 * 2.0 - 1.0) * e[u];
                p[v] = ((j as f64 + 0.5) / n as f64 * 2.0 - 1.0) * e[v];
                let tau = vol.tau_along(axis, p);
                if tau > 1.0 {
                    opaque += 1;
                } else if tau > 0.1 {
                    penumbra += 1;
                }
            }
        }
        let (opaque_share, ratio) = (
            opaque as f64 / (n * n) as f64,
            penumbra as f64 / opaque.max(1) as f64,
        );
        println!(
            "ngc7023 along axis {axis}: τ > 1 on {:.1} % of the face, penumbra / opaque {ratio:.2}",
            100.0 * opaque_share
        );
        assert!(opaque > 0, "no opaque cloud along axis {axis}");
        assert!(opaque_share < 0.25, "axis {axis}: {opaque_share}");
        assert!(ratio > 0.5, "axis {axis}: {ratio}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
