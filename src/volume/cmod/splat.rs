//! Sprites to emission: every sprite of a `.cmod` model becomes a spherical blob of
//! emission in a `.vol`, placed in the nebula's box exactly where Celestia draws it (see
//! [`super::Placement`]), so the nebula flies like Nebulon's own.
//!
//! # The blob of one sprite
//! Celestia draws a sprite as a screen-facing square of half-width `s` (its normalised
//! `pointsize`) whose pixels add `colour · opacity · T.rgb · T.a` (`normal` and `add`
//! blending; `premultiplied` adds `colour · T.rgb`), `T` the sprite texture. Seen from any
//! direction, it is the same radial profile `p(ρ)`, ρ the distance from the centre in
//! units of `s`, read from the texture by averaging its texels in rings ([`Profile`]).
//! The volume gives each sprite the spherically symmetric density `f(r)` whose line
//! integral at impact parameter ρ is `p(ρ)` (the inverse Abel transform, solved by onion
//! peeling on [`RINGS`] shells), so the raymarched blob projects to the sprite's own
//! profile from every side; a Gaussian profile stays a Gaussian of the same σ. A texture
//! that cannot be found or read falls back to the smooth disc `p(ρ) = (1 − ρ²)²`.
//!
//! In the volume's units (SPEC §3: path length = local length / 2), a sprite of weight
//! `w` (RGB) and half-width `s` (local units) has density `D(x) = (2w/s) · f(|x − c|/s)`:
//! then `∫ D ds = w · p(ρ)`, what Celestia adds to a pixel. Each sprite is point-sampled
//! at the voxel centres within `s` and rescaled so that its voxels hold exactly its total
//! emission `(2w/s) · s³ · ∫f dV`; a sprite narrower than a voxel is deposited trilinearly
//! on the eight nearest voxels with that same total. Points without a `pointsize` (one
//! pixel in Celestia, no size in the world) are given a half-width of one voxel.
//!
//! # Resolution
//! The longest axis gets `ceil(16 / s_min)` voxels (16 voxels across the smallest
//! sprite), capped by `--size`; below 2 voxels across it is a warning. Why 16: the
//! raymarcher's trilinear reconstruction widens a profile by about a voxel, and Celestia's
//! sprite texture is a Gaussian of σ ≈ 0.26 half-widths; at 8 voxels across (σ ≈ 1
//! voxel) the peak of a sprite's line integral drops by 22 %, at 16 by under 6 % (tested).
//! The other axes follow the model's bounding box, rounded up so the box contains every
//! sprite.
//!
//! # Bytes and intensity
//! Bytes use their whole range: the brightest voxel (any channel) is 255, every voxel
//! `round(255 · D / D_max)`. A ray through the volume with intensity `I` integrates
//! `I · D / D_max`, so **intensity `D_max`** gives Celestia's brightness (for additive
//! blending; see [`super::look`] for how `normal` blending differs). The converter reports
//! it as `celestia_intensity`, and the universe applies it to a catalog's own Intensity.
//!
//! # Determinism
//! Voxels are computed z-slice by z-slice in parallel (rayon); each slice adds the
//! sprites that touch it in file order, so every voxel's sum has one order whatever the
//! thread count, and the bytes never change with it.

use std::io::{self, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{BlendMode, CmodError, Loaded, Material, Placement, Warning};
use crate::cache::{self, Producer};
use crate::volume::format::{BYTES_PER_VOXEL, encode_header};

/// Bumped whenever the bytes a model converts to change, so cached conversions
/// (`cmod-v{VERSION}/`) are never served stale.
pub const CONVERTER_VERSION: u32 = 1;
/// Shells of the onion-peeling inverse Abel transform.
pub const RINGS: usize = 64;
/// Voxels across the smallest sprite the resolution rule aims for.
pub const VOXELS_ACROSS_TARGET: f64 = 16.0;
/// Fewer voxels across the smallest sprite than this is a warning.
pub const VOXELS_ACROSS_MIN: f64 = 2.0;

/// A sprite's radial profile: its 2-D projection `p(ρ)` and the 3-D density `f(r)`
/// whose line integrals reproduce it, both in units of the sprite's half-width, RGB.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// `p` at ring centres `ρ_j = (j + 0.5) / RINGS`.
    pub projected: Vec<[f64; 3]>,
    /// `f` at shell centres `r_k = (k + 0.5) / RINGS` (shell k spans `[k, k+1] / RINGS`).
    pub density: Vec<[f64; 3]>,
    /// `∫ f dV` over the unit ball (= `∫ p dA` over the unit disc), per channel.
    pub mass: [f64; 3],
}

impl Profile {
    /// Inverts the projection `p` given at ring centres by onion peeling: with `f`
    /// constant on each shell, the chord of ring j through shell k is known in closed form,
    /// so the shells are solved from the outside in. Negative results (texture noise)
    /// become 0.
    pub fn from_projection(projected: Vec<[f64; 3]>) -> Self {
        let n = projected.len();
        let mut density = vec![[0.0; 3]; n];
        let chord = |j: usize, k: usize| {
            let rho = (j as f64 + 0.5) / n as f64;
            let outer = (k as f64 + 1.0) / n as f64;
            let inner = k as f64 / n as f64;
            let a = (outer * outer - rho * rho).max(0.0).sqrt();
            let b = (inner * inner - rho * rho).max(0.0).sqrt();
            2.0 * (a - b)
        };
        for j in (0..n).rev() {
            for c in 0..3 {
                let outside: f64 = (j + 1..n).map(|k| density[k][c] * chord(j, k)).sum();
                density[j][c] = ((projected[j][c] - outside) / chord(j, j)).max(0.0);
            }
        }
        let mut p = Self {
            projected,
            density,
            mass: [0.0; 3],
        };
        // The mass of the density as it is sampled (linear between shell centres), by a
        // fine midpoint rule, so that splats normalised to it keep their emission.
        let steps = 16 * n;
        let mut mass = [0.0; 3];
        for i in 0..steps {
            let r = (i as f64 + 0.5) / steps as f64;
            let f = p.density_at(r);
            for c in 0..3 {
                mass[c] += f[c] * 4.0 * std::f64::consts::PI * r * r / steps as f64;
            }
        }
        p.mass = mass;
        p
    }

    /// The profile of a function of ρ (tests, the fallback disc).
    pub fn from_fn(p: impl Fn(f64) -> [f64; 3]) -> Self {
        Self::from_projection(
            (0..RINGS)
                .map(|j| p((j as f64 + 0.5) / RINGS as f64))
                .collect(),
        )
    }

    /// The smooth disc `p(ρ) = (1 − ρ²)²` used when a sprite has no readable texture.
    pub fn smooth_disc() -> Self {
        Self::from_fn(|r| {
            let v = (1.0 - r * r).max(0.0).powi(2);
            [v; 3]
        })
    }

    /// The ring averages of a sprite texture: per channel `T.rgb · T.a` for `normal` and
    /// `add` blending, `T.rgb` for `premultiplied` (what each blend adds to the pixel).
    /// ρ is measured from the texture's centre in units of its half-width (half-height
    /// vertically), as `gl_PointCoord` stretches it over the square.
    pub fn from_texture(img: &image::RgbaImage, blend: BlendMode) -> Self {
        let (w, h) = img.dimensions();
        let mut sum = vec![[0.0f64; 3]; RINGS];
        let mut count = vec![0u32; RINGS];
        for (x, y, px) in img.enumerate_pixels() {
            let dx = (x as f64 + 0.5) / (w as f64 * 0.5) - 1.0;
            let dy = (y as f64 + 0.5) / (h as f64 * 0.5) - 1.0;
            let rho = (dx * dx + dy * dy).sqrt();
            let ring = (rho * RINGS as f64) as usize;
            if ring >= RINGS {
                continue;
            }
            let a = px[3] as f64 / 255.0;
            for c in 0..3 {
                let t = px[c] as f64 / 255.0;
                sum[ring][c] += match blend {
                    BlendMode::Premultiplied => t,
                    BlendMode::Normal | BlendMode::Add => t * a,
                };
            }
            count[ring] += 1;
        }
        // A small texture leaves inner rings without a texel: they take the value of the
        // nearest ring that has one.
        let mut projected = vec![[0.0; 3]; RINGS];
        for (j, p) in projected.iter_mut().enumerate() {
            let nearest = (0..RINGS)
                .filter(|&k| count[k] > 0)
                .min_by_key(|&k| k.abs_diff(j));
            if let Some(k) = nearest {
                *p = sum[k].map(|s| s / count[k] as f64);
            }
        }
        Self::from_projection(projected)
    }

    /// `f(r)`, linear between shell centres, `f_0` inside the first, falling linearly to
    /// 0 at r = 1 from the last centre.
    pub fn density_at(&self, r: f64) -> [f64; 3] {
        let n = self.density.len();
        // NaN lands here too.
        if r.partial_cmp(&1.0) != Some(std::cmp::Ordering::Less) {
            return [0.0; 3];
        }
        let x = r * n as f64 - 0.5;
        if x <= 0.0 {
            return self.density[0];
        }
        let k = x as usize;
        let t = x - k as f64;
        let a = self.density[k];
        let b = if k + 1 < n {
            self.density[k + 1]
        } else {
            [0.0; 3]
        };
        [0, 1, 2].map(|c| a[c] + (b[c] - a[c]) * t)
    }
}

/// One sprite in Nebulon's local box units, ready to splat.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalSprite {
    pub center: [f64; 3],
    /// Half-width in local units (0: a point without `pointsize`).
    pub radius: f64,
    /// What the sprite adds: `colour · opacity` (`colour` for premultiplied).
    pub weight: [f64; 3],
    /// The colour alone (the look renderer multiplies by the texture and blends).
    pub color: [f32; 3],
    /// Index into [`Prepared::looks`] and [`Prepared::profiles`].
    pub material: usize,
}

/// How a material's sprites look: what Celestia draws them with.
#[derive(Clone, Debug)]
pub struct SpriteLook {
    pub blend: BlendMode,
    pub opacity: f32,
    /// The sprite texture, `None` when the material has none or it cannot be read.
    pub texture: Option<Arc<image::RgbaImage>>,
}

/// A model's sprites, placed and weighted, with a profile per material.
#[derive(Clone, Debug)]
pub struct Prepared {
    pub placement: Placement,
    pub sprites: Vec<LocalSprite>,
    /// One per material of the model, then one for the default material (`-1`).
    pub profiles: Vec<Profile>,
    pub looks: Vec<SpriteLook>,
    pub warnings: Vec<Warning>,
}

/// Finds a sprite texture the way Celestia's texture manager does for an add-on model:
/// `ROOT/textures/{medres,hires,lores}/NAME`, ROOT being the folder above `models/`
/// (or the model's own folder), then the model's folder itself. A name that would leave
/// the add-on's folder (`..`, absolute) is never looked up.
pub fn find_texture(model_path: &Path, name: &str) -> Option<PathBuf> {
    let rel = Path::new(name);
    if !rel
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return None;
    }
    let dir = model_path.parent().unwrap_or(Path::new("."));
    let root = if dir.file_name().is_some_and(|n| n == "models") {
        dir.parent().unwrap_or(dir)
    } else {
        dir
    };
    ["medres", "hires", "lores"]
        .iter()
        .map(|res| root.join("textures").join(res).join(rel))
        .chain(std::iter::once(dir.join(rel)))
        .find(|p| p.is_file())
}

/// Places, weights and profiles the sprites of `loaded` (read from `model_path`, which
/// locates its textures).
pub fn prepare(loaded: &Loaded, model_path: &Path) -> Result<Prepared, CmodError> {
    let model = &loaded.model;
    let mut warnings = loaded.warnings.clone();
    let unusable = |message: String| CmodError::Unusable {
        path: model_path.to_owned(),
        message,
    };
    let sprites = model.sprites();
    if sprites.is_empty() {
        return Err(unusable(
            "the model has no points or sprites with f3 positions, so there is nothing to \
             turn into emission"
                .into(),
        ));
    }
    let placement = Placement::of(model)
        .ok_or_else(|| unusable("the model's bounding box has no extent".into()))?;

    let mut materials: Vec<Material> = model.materials.clone();
    materials.push(Material::default());
    let mut profiles = Vec::with_capacity(materials.len());
    let mut looks = Vec::with_capacity(materials.len());
    for (i, m) in materials.iter().enumerate() {
        let texture = m.texture0().and_then(|name| {
            let warn = |message: String| Warning {
                path: model_path.to_owned(),
                at: None,
                message,
            };
            match find_texture(model_path, name) {
                None => {
                    warnings.push(warn(format!(
                        "material {i}: texture \"{name}\" not found under textures/medres, \
                         hires or lores; its sprites are splatted as a smooth disc"
                    )));
                    None
                }
                Some(p) => match crate::imagery::load_rgba8(&p) {
                    Ok(img) => Some(Arc::new(img)),
                    Err(e) => {
                        warnings.push(warn(format!(
                            "material {i}: cannot read texture {} ({e}); its sprites are \
                             splatted as a smooth disc",
                            p.display()
                        )));
                        None
                    }
                },
            }
        });
        profiles.push(match &texture {
            Some(t) => Profile::from_texture(t, m.blend),
            None => Profile::smooth_disc(),
        });
        looks.push(SpriteLook {
            blend: m.blend,
            opacity: m.opacity,
            texture,
        });
    }
    let default_material = materials.len() - 1;
    let sprites = sprites
        .iter()
        .map(|s| {
            let material = s.material.map_or(default_material, |m| m as usize);
            let look = &looks[material];
            let alpha = match look.blend {
                BlendMode::Premultiplied => 1.0,
                BlendMode::Normal | BlendMode::Add => look.opacity as f64,
            };
            LocalSprite {
                center: placement.local(s.position),
                radius: (s.size as f64 * placement.scale).max(0.0),
                weight: s.color.map(|c| (c as f64).max(0.0) * alpha),
                color: s.color,
                material,
            }
        })
        .collect();
    Ok(Prepared {
        placement,
        sprites,
        profiles,
        looks,
        warnings,
    })
}

/// The voxel grid a model is splatted into.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub dims: [u32; 3],
    /// Voxels on the longest axis; the voxel edge is `2 / n` local units.
    pub n: u32,
}

impl Prepared {
    /// The radius of the smallest sprite that has a size (∞ when every sprite is a point).
    pub fn smallest_radius(&self) -> f64 {
        self.sprites
            .iter()
            .map(|s| s.radius)
            .filter(|&r| r > 0.0)
            .fold(f64::INFINITY, f64::min)
    }
}

impl Grid {
    /// The resolution rule (module docs), capped by `size`.
    pub fn for_model(prep: &Prepared, size: u32) -> Self {
        let size = size.max(1);
        let smallest = prep.smallest_radius();
        let wanted = if smallest.is_finite() {
            (VOXELS_ACROSS_TARGET / smallest).ceil().min(size as f64) as u32
        } else {
            size
        };
        Self::with_n(prep, wanted.clamp(1, size))
    }

    /// `n` voxels on the longest axis; the others cover the model's box, rounded up.
    pub fn with_n(prep: &Prepared, n: u32) -> Self {
        let n = n.max(1);
        let dims = prep
            .placement
            .half_extent
            .map(|e| ((e * n as f64 - 1e-9).ceil() as u32).clamp(1, n));
        Self { dims, n }
    }

    pub fn voxel(&self) -> f64 {
        2.0 / self.n as f64
    }

    /// The box half-extents `e = dims / max(dims)` (SPEC §2).
    pub fn half(&self) -> [f64; 3] {
        self.dims.map(|d| d as f64 / self.n as f64)
    }

    /// Voxels across the smallest sprite of `prep` (∞ when every sprite is a point).
    pub fn voxels_across_smallest(&self, prep: &Prepared) -> f64 {
        let smallest = prep.smallest_radius();
        2.0 * smallest / self.voxel()
    }
}

/// How one sprite lands in the grid.
#[derive(Clone, Copy, Debug)]
enum Splat {
    /// Point-sampled profile: `coef · f(r / radius)` at voxel centres within `radius`.
    Profile {
        lo: [u32; 3],
        hi: [u32; 3],
        coef: [f64; 3],
    },
    /// Narrower than a voxel: `mass` spread trilinearly from voxel `base` (+1 per axis).
    Point {
        base: [u32; 3],
        frac: [f64; 3],
        mass: [f64; 3],
    },
}

/// The splatter of one model into one grid.
#[derive(Debug)]
pub struct Splatter<'a> {
    prep: &'a Prepared,
    grid: Grid,
    splats: Vec<Splat>,
}

impl<'a> Splatter<'a> {
    pub fn new(prep: &'a Prepared, grid: Grid) -> Self {
        let h = grid.voxel();
        let half = grid.half();
        let splats = prep
            .sprites
            .par_iter()
            .map(|s| {
                let radius = if s.radius > 0.0 { s.radius } else { h };
                let profile = &prep.profiles[s.material];
                let amp = s.weight.map(|w| 2.0 * w / radius);
                // Total emission of the sprite, in density × voxels.
                let total =
                    [0, 1, 2].map(|c| amp[c] * radius.powi(3) * profile.mass[c] / h.powi(3));
                // Voxel coordinate of a local position: centres sit at integers.
                let vox = |a: usize, x: f64| (x + half[a]) / h - 0.5;
                let mut lo = [0u32; 3];
                let mut hi = [0u32; 3];
                for a in 0..3 {
                    let max = grid.dims[a] as f64 - 1.0;
                    lo[a] = vox(a, s.center[a] - radius).ceil().clamp(0.0, max) as u32;
                    hi[a] = vox(a, s.center[a] + radius).floor().clamp(0.0, max) as u32;
                }
                let mut sum = [0.0f64; 3];
                if radius >= h {
                    for k in lo[2]..=hi[2] {
                        for j in lo[1]..=hi[1] {
                            for i in lo[0]..=hi[0] {
                                let r = distance(s.center, voxel_center(&grid, [i, j, k])) / radius;
                                let f = profile.density_at(r);
                                for c in 0..3 {
                                    sum[c] += f[c];
                                }
                            }
                        }
                    }
                }
                if radius >= h && sum.iter().all(|&v| v > 0.0) {
                    Splat::Profile {
                        lo,
                        hi,
                        coef: [0, 1, 2].map(|c| total[c] / sum[c]),
                    }
                } else {
                    let mut base = [0u32; 3];
                    let mut frac = [0.0; 3];
                    for a in 0..3 {
                        let max = grid.dims[a].saturating_sub(1) as f64;
                        let v = vox(a, s.center[a]).clamp(0.0, max);
                        let b = v.floor().min((max - 1.0).max(0.0));
                        base[a] = b as u32;
                        frac[a] = (v - b).clamp(0.0, 1.0);
                    }
                    Splat::Point {
                        base,
                        frac,
                        mass: total,
                    }
                }
            })
            .collect();
        Self { prep, grid, splats }
    }

    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The density of z-slice `k`, `W·H` RGB values, x fastest. Sprites are added in
    /// file order, so the result never depends on threads.
    pub fn slice(&self, k: u32) -> Vec<[f32; 3]> {
        let [w, h, _] = self.grid.dims;
        let mut out = vec![[0f64; 3]; w as usize * h as usize];
        for (s, splat) in self.prep.sprites.iter().zip(&self.splats) {
            match *splat {
                Splat::Profile { lo, hi, coef } => {
                    if k < lo[2] || k > hi[2] {
                        continue;
                    }
                    let radius = if s.radius > 0.0 {
                        s.radius
                    } else {
                        self.grid.voxel()
                    };
                    let profile = &self.prep.profiles[s.material];
                    for j in lo[1]..=hi[1] {
                        for i in lo[0]..=hi[0] {
                            let r =
                                distance(s.center, voxel_center(&self.grid, [i, j, k])) / radius;
                            if r >= 1.0 {
                                continue;
                            }
                            let f = profile.density_at(r);
                            let v = &mut out[(j * w + i) as usize];
                            for c in 0..3 {
                                v[c] += coef[c] * f[c];
                            }
                        }
                    }
                }
                Splat::Point { base, frac, mass } => {
                    // Neighbours past the last voxel fold back onto it, so the weights
                    // always sum to 1 and the sprite keeps its whole emission.
                    let d = self.grid.dims[2];
                    for dk in 0..2u32 {
                        if (base[2] + dk).min(d - 1) != k {
                            continue;
                        }
                        let wk = if dk == 0 { 1.0 - frac[2] } else { frac[2] };
                        for dj in 0..2u32 {
                            let jj = (base[1] + dj).min(h - 1);
                            let wj = if dj == 0 { 1.0 - frac[1] } else { frac[1] };
                            for di in 0..2u32 {
                                let ii = (base[0] + di).min(w - 1);
                                let wi = if di == 0 { 1.0 - frac[0] } else { frac[0] };
                                let v = &mut out[(jj * w + ii) as usize];
                                for c in 0..3 {
                                    v[c] += mass[c] * wi * wj * wk;
                                }
                            }
                        }
                    }
                }
            }
        }
        out.into_iter().map(|v| v.map(|x| x as f32)).collect()
    }

    /// The brightest voxel of any channel (exact: a maximum has no order).
    pub fn max_density(&self) -> f32 {
        (0..self.grid.dims[2])
            .into_par_iter()
            .map(|k| {
                self.slice(k)
                    .iter()
                    .flat_map(|v| v.iter().copied())
                    .fold(0f32, f32::max)
            })
            .reduce(|| 0.0, f32::max)
    }

    /// Writes the `.vol` (header, then voxels scaled so `max` is 255) in chunks of
    /// slices computed in parallel and written in order.
    pub fn write_vol(&self, max: f32, out: &mut impl Write) -> io::Result<()> {
        out.write_all(&encode_header(self.grid.dims))?;
        let scale = if max > 0.0 { 255.0 / max } else { 0.0 };
        let depth = self.grid.dims[2];
        let chunk = rayon::current_num_threads().max(1) as u32 * 2;
        let mut k = 0;
        while k < depth {
            let end = (k + chunk).min(depth);
            let bytes: Vec<Vec<u8>> = (k..end)
                .into_par_iter()
                .map(|z| {
                    let s = self.slice(z);
                    let mut b = Vec::with_capacity(s.len() * BYTES_PER_VOXEL);
                    for v in s {
                        for c in v {
                            b.push((c * scale).round().clamp(0.0, 255.0) as u8);
                        }
                    }
                    b
                })
                .collect();
            for b in bytes {
                out.write_all(&b)?;
            }
            k = end;
        }
        out.flush()
    }

    /// The whole `.vol` in memory (tests, small volumes).
    pub fn to_vol_bytes(&self) -> (Vec<u8>, f32) {
        let max = self.max_density();
        let mut v = Vec::new();
        self.write_vol(max, &mut v)
            .expect("writing to a Vec cannot fail");
        (v, max)
    }
}

fn voxel_center(grid: &Grid, ijk: [u32; 3]) -> [f64; 3] {
    let h = grid.voxel();
    let half = grid.half();
    [0, 1, 2].map(|a| (ijk[a] as f64 + 0.5) * h - half[a])
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// What a conversion made; the universe's cache keeps it beside the `.vol` as JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Converted {
    pub dims: [u32; 3],
    pub sprites: usize,
    /// The intensity at which the raymarched volume is as bright as Celestia's sprites.
    pub celestia_intensity: f32,
    pub voxels_across_smallest: f64,
    pub converter_version: u32,
    pub warnings: Vec<String>,
}

/// The intensity range of SPEC §3.
fn clamp_intensity(max: f32) -> f32 {
    if max > 0.0 { max.clamp(1e-3, 1e3) } else { 1.0 }
}

/// Reads `model`, splats it at the resolution rule capped by `size`, and writes `out`
/// atomically (a hidden temporary file beside it, renamed into place when complete).
pub fn convert_file(model: &Path, size: u32, out: &Path) -> Result<Converted, CmodError> {
    let loaded = super::load(model)?;
    let prep = prepare(&loaded, model)?;
    let grid = Grid::for_model(&prep, size);
    let splatter = Splatter::new(&prep, grid);
    let max = splatter.max_density();
    let write_err = |source| CmodError::Write {
        path: out.to_owned(),
        source,
    };
    crate::volume::format::write_atomically(out, |f| splatter.write_vol(max, f))
        .map_err(write_err)?;
    let across = grid.voxels_across_smallest(&prep);
    let mut warnings: Vec<String> = prep.warnings.iter().map(|w| w.to_string()).collect();
    if across < VOXELS_ACROSS_MIN {
        warnings.push(format!(
            "{}: only {across:.2} voxels across the smallest sprite at {} voxels; raise --size \
             to at least {} to resolve it",
            model.display(),
            grid.n,
            (VOXELS_ACROSS_MIN * grid.n as f64 / across).ceil()
        ));
    }
    if max <= 0.0 {
        warnings.push(format!(
            "{}: every sprite is black (no color0 and a black diffuse colour), so the volume \
             is empty",
            model.display()
        ));
    }
    if max > 0.0 && clamp_intensity(max) != max {
        warnings.push(format!(
            "{}: Celestia's brightness needs intensity {max}, outside [1e-3, 1e3]; using {}",
            model.display(),
            clamp_intensity(max)
        ));
    }
    Ok(Converted {
        dims: grid.dims,
        sprites: prep.sprites.len(),
        celestia_intensity: clamp_intensity(max),
        voxels_across_smallest: across,
        converter_version: CONVERTER_VERSION,
        warnings,
    })
}

/// The dimensions `model` converts to at `size`, without splatting (the model is read).
pub fn dims_of(model: &Path, size: u32) -> Option<[u32; 3]> {
    let loaded = super::load(model).ok()?;
    let prep = prepare(&loaded, model).ok()?;
    Some(Grid::for_model(&prep, size).dims)
}

/// Where the universe caches the conversion of `model` at `size`: keyed by the model
/// file's content, [`CONVERTER_VERSION`] and the converter's source hash, so an edited
/// model or a changed converter never reuses an old volume. (An edited sprite texture is not part of the key: `--regenerate`
/// rebuilds.) `None` when the model cannot be read.
pub fn cache_path(model: &Path, size: u32) -> Option<PathBuf> {
    let bytes = std::fs::read(model).ok()?;
    let stem = model
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("model");
    let key = cache::content_hash_parts(&[
        &bytes,
        &cache::source_hash(Producer::CmodConverter).to_le_bytes(),
    ]);
    Some(
        cache::cache_dir()
            .join(format!("cmod-v{CONVERTER_VERSION}"))
            .join(format!("{stem}-{key:016x}-{size}.vol")),
    )
}

/// The JSON beside a cached volume.
pub fn info_path(vol: &Path) -> PathBuf {
    let mut name = vol.as_os_str().to_owned();
    name.push(".json");
    PathBuf::from(name)
}

/// Converts `model` into the cache entry `vol` (and its JSON) unless it is already there.
pub fn ensure_cached(model: &Path, size: u32, vol: &Path) -> Result<Converted, CmodError> {
    if vol.exists()
        && let Some(c) = read_info(vol)
    {
        return Ok(c);
    }
    if let Some(dir) = vol.parent() {
        std::fs::create_dir_all(dir).map_err(|source| CmodError::Write {
            path: dir.to_owned(),
            source,
        })?;
    }
    let converted = convert_file(model, size, vol)?;
    for w in &converted.warnings {
        log::warn!("{w}");
    }
    let info = info_path(vol);
    let json = serde_json::to_vec_pretty(&converted).expect("plain data serialises");
    crate::volume::format::write_atomically(&info, |f| f.write_all(&json))
        .map_err(|source| CmodError::Write { path: info, source })?;
    Ok(converted)
}

/// The JSON of a cached conversion, if it is there and readable.
pub fn read_info(vol: &Path) -> Option<Converted> {
    let bytes = std::fs::read(info_path(vol)).ok()?;
    serde_json::from_slice(&bytes).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Gaussian stays a Gaussian: f(r) = p(r) / (σ√(2π)) for p(ρ) = exp(−ρ²/2σ²).
    #[test]
    fn issue_15_onion_peeling_inverts_a_gaussian() {
        let sigma = 0.2;
        let p = Profile::from_fn(|r| [(-r * r / (2.0 * sigma * sigma)).exp(); 3]);
        let norm = 1.0 / (sigma * (2.0 * std::f64::consts::PI).sqrt());
        for k in [0usize, 8, 16, 24, 32] {
            let r = (k as f64 + 0.5) / RINGS as f64;
            let want = norm * (-r * r / (2.0 * sigma * sigma)).exp();
            let got = p.density[k][0];
            assert!(
                (got - want).abs() < 0.02 * norm,
                "shell {k}: f = {got}, closed form {want}"
            );
        }
        // Its mass is the 2-D integral of p: 2πσ² (the tail beyond ρ = 1 is e^-12.5).
        let mass = 2.0 * std::f64::consts::PI * sigma * sigma;
        assert!(
            (p.mass[0] - mass).abs() < 0.01 * mass,
            "{} vs {mass}",
            p.mass[0]
        );
    }
}
