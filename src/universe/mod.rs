//! The universe a session flies through: the loaded catalogs (deep sky and stars), their
//! octrees, and where each nebula's volume comes from. [`Universe::frame_draws`] turns a
//! camera pose into this frame's raymarch draws, [`Universe::frame_sprites`] and
//! [`Universe::frame_stars`] into its deep-sky sprites and point stars; the window and
//! `nebulon shot` both use them, and [`headless`] renders frames without a window
//! (`nebulon shot`, `tour`, the benches).

pub mod dimming;
pub mod galaxy;
pub mod headless;
pub mod lights;

pub use headless::Headless;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::Context as _;
use glam::DVec3;

use crate::catalog::mesh_check::{self, MeshKind};
use crate::catalog::{Catalog, DeepSkyObject, LoadReport, ObjectKind, ObjectType};
use crate::gpu::points::{PointInstance, PointKind, sprite};
use crate::gpu::{Draw, GpuContext};
use crate::octree::{Frustum, Octree};
use crate::raymarch::NebulaView;
use crate::raymarch::lod::pixel_matched_level;
use crate::residency::{GpuResidency, VolumeSource};
use crate::star_octree::{StarOctree, StarQuery};
use crate::tour::{Timeline, Tour, TourError, TourSettings, TourWorld};
use crate::view::starlight::{
    FaintestMag, StarInstance, StarLight, StarView, apparent_magnitude, star_color, star_look,
};
use crate::view::{Camera, Intensity, Lod, NebulaPlacement, RenderSettings};
use crate::volume::mip::level_count;
use crate::volume::{DEFAULT_DEMO_SIZE, VolumeFile, VolumeLocation, light};

#[derive(Debug)]
pub struct Universe {
    pub catalog: Catalog,
    pub octree: Octree,
    /// The stars of `catalog.stars()`, by position and absolute magnitude.
    pub star_octree: StarOctree,
    /// Catalog index → where its volume comes from, for every nebula with a Mesh.
    pub volumes: HashMap<usize, VolumeLocation>,
    pub reports: Vec<LoadReport>,
    /// Catalog index → the intensity a derived volume needs (a reconstruction: its
    /// photograph's; a `.cmod`: Celestia's look), read once from beside its cached volume.
    stored_intensity: std::sync::Mutex<HashMap<usize, f32>>,
    /// The magnitudes of nebulae with a volume but no catalog `AbsMag`, from their
    /// volume's own light, measured off the render thread ([`VolumeLights`]).
    volume_lights: Arc<VolumeLights>,
    /// The generated stars, around the `Milky Way` entry ([`galaxy`]).
    galaxy: galaxy::GalaxyCell,
    /// The Milky Way's dust in front of the catalogs' objects ([`dimming`]).
    dust: dimming::DustCache,
    /// Catalog index → the stars that light its dust ([`lights`]), found on first use.
    lights: Mutex<HashMap<usize, Arc<[lights::NebulaLight]>>>,
}

/// What a nebula with a volume but no catalog `AbsMag` needs for the magnitude of its own
/// light (`crate::volume::light`): measured once its volume is made, by a background thread
/// (`nebulon-light`, polling each second for volumes made since) or by a headless caller,
/// which waits for it ([`Universe::settle_light`]). Until then the nebula's point is drawn as
/// the faintest there is: not at all.
#[derive(Debug, Default)]
struct VolumeLights {
    /// The nebulae whose volume is not made yet, or not yet measured.
    pending: Mutex<Vec<LightJob>>,
    /// Catalog index → the magnitude, or `None` for a volume that gives no light or cannot
    /// be read (never drawn as a point).
    known: Mutex<HashMap<usize, Option<f32>>>,
}

#[derive(Debug)]
struct LightJob {
    id: usize,
    location: VolumeLocation,
    /// The catalog's `Intensity` (a factor on a derived volume's stored intensity).
    own_intensity: f32,
    radius_ly: f64,
}

impl LightJob {
    /// The magnitude once the volume is there (`None` before), `Some(None)` for no light.
    fn measure(&self) -> Option<Option<f32>> {
        let mean = match self.location.mean_luminance()? {
            Ok(m) => m,
            Err(e) => {
                log::warn!("the light of a nebula's volume is unknown, so is its point: {e}");
                return Some(None);
            }
        };
        let dims = match VolumeFile::open(self.location.path()) {
            Ok(f) => f.dims(),
            Err(e) => {
                log::warn!("the light of a nebula's volume is unknown, so is its point: {e}");
                return Some(None);
            }
        };
        // The intensity it is drawn with ([`Universe::catalog_intensity`]).
        let own = self.own_intensity;
        let stored = self.location.stored_intensity().unwrap_or(1.0);
        let intensity = Intensity::clamped(own * stored, own).get();
        let light = light::total_light(f64::from(intensity), self.radius_ly, dims, mean);
        Some(light::abs_mag(light).map(|m| m as f32))
    }
}

impl VolumeLights {
    /// Measures every pending nebula whose volume is made; returns how many still wait.
    fn poll(&self) -> usize {
        let mut pending = lock(&self.pending);
        let mut still = Vec::new();
        for job in pending.drain(..) {
            match job.measure() {
                Some(m) => {
                    lock(&self.known).insert(job.id, m);
                }
                None => still.push(job),
            }
        }
        *pending = still;
        pending.len()
    }

    /// Measures in the background until every nebula is known or the universe is gone.
    fn spawn(lights: &Arc<Self>) {
        let weak = Arc::downgrade(lights);
        let spawned = std::thread::Builder::new()
            .name("nebulon-light".into())
            .spawn(move || {
                loop {
                    let Some(lights) = weak.upgrade() else { return };
                    if lights.poll() == 0 {
                        return;
                    }
                    drop(lights);
                    std::thread::sleep(std::time::Duration::from_secs(1));
                }
            });
        if let Err(e) = spawned {
            log::warn!("cannot start the thread that measures nebulae's light ({e})");
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The bundled demo nebulae alone (`catalogs/nebulae.dsc`), for scenes that want only them.
pub fn demo_catalog_path() -> PathBuf {
    crate::bundled::catalog_dir().join("nebulae.dsc")
}

impl Universe {
    /// Loads `paths` (the whole bundled universe when empty: the demo nebulae, Celestia's
    /// deep sky and the stars). Located catalog problems are logged as warnings and the rest
    /// still loads; an unreadable path is an error.
    pub fn load(paths: &[PathBuf], demo_size: Option<u32>) -> anyhow::Result<Self> {
        let bundled = [crate::bundled::catalog_dir()];
        let paths: &[PathBuf] = if paths.is_empty() { &bundled } else { paths };
        let mut catalog = Catalog::new();
        let mut reports = Vec::new();
        for path in paths {
            let r = catalog
                .load_path(path)
                .with_context(|| format!("loading catalog {}", path.display()))?;
            reports.extend(r);
        }
        for r in &reports {
            for line in crate::catalog::summary::shown_lines(r) {
                log::warn!("{line}");
            }
        }
        Ok(Self::from_catalog(
            catalog,
            reports,
            demo_size.unwrap_or(DEFAULT_DEMO_SIZE),
        ))
    }

    pub fn from_catalog(catalog: Catalog, reports: Vec<LoadReport>, demo_size: u32) -> Self {
        let octree = Octree::from_catalog(&catalog);
        let star_octree = StarOctree::build(catalog.stars().stars());
        let volumes = catalog
            .objects()
            .iter()
            .enumerate()
            .filter_map(|(i, o)| match &o.kind {
                // Meshes that are not volumes, or missing ones, are drawn as points (the
                // catalog's report warned about each where its file says it).
                ObjectKind::Nebula {
                    mesh: Some(mesh), ..
                } if mesh_check::classify(mesh) == MeshKind::Volume => {
                    Some((i, VolumeLocation::resolve(mesh, demo_size)))
                }
                _ => None,
            })
            .collect::<HashMap<_, _>>();
        let jobs: Vec<LightJob> = volumes
            .iter()
            .filter_map(|(&id, location)| {
                let o = catalog.get(id)?;
                let ObjectKind::Nebula { intensity, .. } = &o.kind else {
                    return None;
                };
                o.abs_mag.is_none().then(|| LightJob {
                    id,
                    location: location.clone(),
                    own_intensity: *intensity,
                    radius_ly: o.radius_ly,
                })
            })
            .collect();
        let volume_lights = Arc::new(VolumeLights {
            pending: Mutex::new(jobs),
            known: Mutex::default(),
        });
        if !lock(&volume_lights.pending).is_empty() {
            VolumeLights::spawn(&volume_lights);
        }
        Self {
            catalog,
            octree,
            star_octree,
            volumes,
            reports,
            stored_intensity: Default::default(),
            volume_lights,
            galaxy: Default::default(),
            dust: Default::default(),
            lights: Default::default(),
        }
    }

    /// Measures, now, the light of every nebula without an `AbsMag` whose volume is made
    /// (see [`VolumeLights`]): a headless frame waits for it, so that it draws the same
    /// points every time; the window leaves it to the background thread.
    pub fn settle_light(&self) {
        self.volume_lights.poll();
    }

    /// The absolute magnitude nebula `id`'s point is drawn with: its catalog `AbsMag`, else,
    /// for a nebula with a volume, that of the volume's own light
    /// (`crate::volume::light`) once it is measured. `None` while it is not known, for a
    /// volume without light, and for an object with neither.
    pub fn abs_mag(&self, id: usize) -> Option<f32> {
        let o = self.catalog.get(id)?;
        o.abs_mag
            .or_else(|| lock(&self.volume_lights.known).get(&id).copied().flatten())
    }

    /// Deletes the cached derived volumes of this universe (and their side files), so they
    /// are made afresh on their next load (`--regenerate`).
    pub fn forget_generated_volumes(&self) {
        for loc in self.volumes.values() {
            for path in loc.cache_files().iter().filter(|p| p.exists()) {
                match std::fs::remove_file(path) {
                    Ok(()) => log::info!("removed {} to regenerate it", path.display()),
                    Err(e) => log::warn!("cannot remove {} ({e})", path.display()),
                }
            }
        }
    }

    /// Where object `id` sits, as the raymarcher places its box.
    pub fn placement(&self, id: usize) -> Option<NebulaPlacement> {
        let o = self.catalog.get(id)?;
        Some(placement_of(o))
    }

    /// The intensity nebula `id` starts with: its catalog `Intensity` (Nebulon's extension),
    /// 1 for anything else. For a derived volume (a reconstruction, a converted `.cmod`) it
    /// is a factor on the intensity stored beside the cached volume, which makes it look as
    /// its source does, once that volume exists.
    pub fn catalog_intensity(&self, id: usize) -> f32 {
        let own = match self.catalog.get(id).map(|o| &o.kind) {
            Some(ObjectKind::Nebula { intensity, .. }) => *intensity,
            _ => 1.0,
        };
        Intensity::clamped(own * self.stored_intensity(id), own).get()
    }

    /// 1 unless nebula `id`'s volume is derived and already made.
    fn stored_intensity(&self, id: usize) -> f32 {
        let Some(loc) = self.volumes.get(&id) else {
            return 1.0;
        };
        let mut known = lock(&self.stored_intensity);
        if let Some(&k) = known.get(&id) {
            return k;
        }
        match loc.stored_intensity() {
            Some(k) => {
                known.insert(id, k);
                k
            }
            // Not made yet: nothing is drawn from it before it is.
            None => 1.0,
        }
    }

    /// The stars that light nebula `id`'s dust, brightest first, in the order of its
    /// optical-depth atlas (the residency loader computes slab `k` for star `k`); the HUD
    /// names them. Empty for a nebula without a dusty volume, or one whose volume is not
    /// made yet (the render thread never makes one); found once per nebula.
    pub fn nebula_lights(&self, id: usize) -> Arc<[lights::NebulaLight]> {
        if let Some(known) = lock(&self.lights).get(&id) {
            return known.clone();
        }
        let Some(location) = self.volumes.get(&id) else {
            return Arc::from([]);
        };
        // A preset says whether its volume has dust before it is made (so the first load
        // of a generated reflection nebula is lit); otherwise only a made volume says, and
        // one not made yet (a derived volume before its first load) is asked again next
        // time.
        let dims = match (location, VolumeFile::open(location.path())) {
            (VolumeLocation::Generated { preset, size, .. }, _) => {
                preset.has_dust().then(|| preset.dims(*size))
            }
            (_, Ok(f)) => f.has_dust().then(|| f.dims()),
            (VolumeLocation::File(_), Err(_)) => None,
            (_, Err(_)) => return Arc::from([]),
        };
        let found: Arc<[lights::NebulaLight]> = match (dims, self.placement(id)) {
            (Some(dims), Some(placement)) => {
                lights::lights_from_catalog(&placement, dims, self.catalog.stars()).into()
            }
            _ => Arc::from([]),
        };
        if !found.is_empty() {
            let names: Vec<&str> = found.iter().map(|l| l.name.as_str()).collect();
            log::info!(
                "{} is lit by {}",
                self.catalog.get(id).map_or("?", |o| o.name()),
                names.join(", ")
            );
        }
        lock(&self.lights).insert(id, found.clone());
        found
    }

    /// The dimensions of nebula `id`'s volume without loading it (the header only; a
    /// derived volume whose shape only its making decides is made here, once).
    pub fn volume_dims(&self, id: usize) -> Option<[u32; 3]> {
        match self.volumes.get(&id)? {
            VolumeLocation::File(p) => VolumeFile::open(p).ok().map(|f| f.dims()),
            VolumeLocation::Generated { preset, size, .. } => Some(preset.dims(*size)),
            VolumeLocation::Cmod { model, size, path } => VolumeFile::open(path)
                .ok()
                .map(|f| f.dims())
                .or_else(|| crate::volume::cmod::splat::dims_of(model, *size)),
            // The depth follows from the photograph's symmetry: reconstructed on first use.
            loc @ VolumeLocation::Reconstructed { .. } => match loc.materialize() {
                Ok(()) => VolumeFile::open(loc.path()).ok().map(|f| f.dims()),
                Err(e) => {
                    log::warn!("{e}");
                    None
                }
            },
        }
    }

    /// The volume sources within `radius_ly` of `camera_ly` (the octree's distance query).
    pub fn nearby_sources(&self, camera_ly: DVec3, radius_ly: f64) -> Vec<VolumeSource> {
        let mut hits = Vec::new();
        self.octree.within_distance(camera_ly, radius_ly, &mut hits);
        hits.into_iter()
            .filter_map(|i| {
                let id = i as usize;
                let location = self.volumes.get(&id)?.clone();
                let o = self.catalog.get(id)?;
                Some(VolumeSource {
                    id,
                    name: o.name().to_owned(),
                    center_ly: o.position_ly,
                    lights: self.nebula_lights(id).iter().map(|l| l.star).collect(),
                    optics: match &o.kind {
                        ObjectKind::Nebula { optics, .. } => *optics,
                        _ => Default::default(),
                    },
                    location,
                })
            })
            .collect()
    }

    /// The infinite view frustum of `camera` on a `size` viewport.
    pub fn frustum(camera: &Camera, size: [u32; 2]) -> Frustum {
        Frustum::new(
            camera.position_ly,
            camera.forward(),
            camera.up(),
            camera.fov_y_rad,
            camera.projection(size).aspect,
            0.0,
        )
    }

    /// Whether nebula `id`'s box can be in `frustum`: the one visibility rule, shared by
    /// residency (what was recently visible) and drawing (what gets a raymarch pass).
    pub fn nebula_in_view(&self, frustum: &Frustum, id: usize) -> bool {
        self.placement(id)
            .is_some_and(|p| frustum.intersects_sphere(p.center_ly, p.bounding_radius_ly()))
    }

    /// Runs residency for this pose: loads what came within range, unloads what left.
    pub fn update_residency(&self, residency: &mut GpuResidency, camera: &Camera, size: [u32; 2]) {
        let radius = residency.settings().unload_radius_ly();
        let nearby = self.nearby_sources(camera.position_ly, radius);
        let frustum = Self::frustum(camera, size);
        residency.update(camera.position_ly, nearby, |id| {
            self.nebula_in_view(&frustum, id)
        });
    }

    /// This frame's draws: every resident volume whose nebula is in the frustum, each from
    /// the resident level nearest the one `lod` asks for on a `size` target. A nebula
    /// outside the view gets no raymarch pass.
    pub fn frame_draws<'a>(
        &self,
        residency: &'a GpuResidency,
        camera: &Camera,
        size: [u32; 2],
        settings: impl Fn(usize) -> RenderSettings,
        lod: Lod,
    ) -> Vec<Draw<'a>> {
        let frustum = Self::frustum(camera, size);
        residency
            .resident()
            .filter(|&(id, _)| self.nebula_in_view(&frustum, id))
            .filter_map(|(id, volume)| {
                let placement = self.placement(id)?;
                let dims = volume.dims;
                let want = match lod {
                    Lod::Full => 0,
                    Lod::PixelMatched => {
                        pixel_matched_level(camera, size, &placement, dims, level_count(dims))
                    }
                };
                let level = volume.nearest_level(want).level;
                let s = settings(id);
                Some(Draw {
                    volume,
                    view: NebulaView::at_level(camera, size, &placement, dims, level, &s),
                })
            })
            .collect()
    }
}

impl Universe {
    /// Every object whose bounding sphere is in the view (the octree's frustum query); a
    /// frame asks once and hands the list to the sprites and the labels.
    pub fn in_view(&self, camera: &Camera, size: [u32; 2]) -> Vec<u32> {
        let mut hits = Vec::new();
        self.octree
            .in_frustum(&Self::frustum(camera, size), &mut hits);
        hits
    }

    /// Whether object `id` is a nebula: what Celestia's nebula render flag (`^`, the CLI's
    /// `--no-nebulae`) shows and hides, its volume and its sprite alike.
    pub fn is_nebula(&self, id: usize) -> bool {
        self.catalog
            .get(id)
            .is_some_and(|o| o.object_type() == ObjectType::Nebula)
    }

    /// This frame's sprites: every visible object of `in_view` that has no resident volume
    /// (open clusters excepted: Celestia gives them only a label), a galaxy or globular as
    /// bright as Celestia draws it for the stars' faintest visible magnitude
    /// ([`dso_brightness`]), a nebula as the star pass draws a star of its apparent
    /// magnitude ([`nebula_point_brightness`]); an object too faint to see from here gets
    /// no sprite.
    pub fn frame_sprites(
        &self,
        residency: &GpuResidency,
        camera: &Camera,
        size: [u32; 2],
        in_view: &[u32],
        faintest_mag: f32,
    ) -> Vec<PointInstance> {
        in_view
            .iter()
            .map(|&i| i as usize)
            .filter(|&id| residency.volume(id).is_none())
            .filter_map(|id| self.sprite_of(id, camera, size, faintest_mag))
            .collect()
    }

    /// Object `id`'s sprite when it has no resident volume ([`Self::frame_sprites`]). A
    /// nebula with a volume but no known magnitude yet (its light not measured) has none:
    /// the faintest choice, not the brightest.
    pub fn sprite_of(
        &self,
        id: usize,
        camera: &Camera,
        size: [u32; 2],
        faintest_mag: f32,
    ) -> Option<PointInstance> {
        let o = self.catalog.get(id)?;
        let kind = match o.object_type() {
            ObjectType::Galaxy => PointKind::Galaxy,
            ObjectType::Globular => PointKind::Globular,
            ObjectType::Nebula => PointKind::Nebula,
            ObjectType::OpenCluster => return None,
        };
        if !o.visible {
            return None;
        }
        let abs_mag = self.abs_mag(id);
        if kind == PointKind::Nebula && abs_mag.is_none() && self.volumes.contains_key(&id) {
            return None;
        }
        let mut s = sprite(camera, size[1], o.position_ly, o.radius_ly, kind)?;
        let d = (o.position_ly - camera.position_ly).length();
        // The dust between here and it, less what its magnitude already holds ([`dimming`]).
        let dust_v = self.dust_dimming().map_or(0.0, |c| c.object_v(id));
        // The share of the sprite's full alpha (its kind's, faded near the object by
        // [`crate::gpu::points::outside_fade`]) its light gives it.
        let share = match (kind, abs_mag) {
            (PointKind::Nebula, Some(m)) => {
                let light = StarLight {
                    faintest_mag: FaintestMag::clamped(faintest_mag),
                    ..StarLight::default()
                };
                // A star's light (the sprite's colour has its largest channel 1, as a
                // star's), at most the kind's full alpha.
                let b = nebula_point_brightness(m + dust_v, d, s.position_radius[3], &light);
                (b / kind.alpha()).min(1.0)
            }
            (PointKind::Galaxy, Some(m)) => {
                dso_brightness_through(GALAXY_AVERAGE_ABS_MAG, m, d, faintest_mag, dust_v)
            }
            (PointKind::Globular, Some(m)) => {
                dso_brightness_through(GLOBULAR_AVERAGE_ABS_MAG, m, d, faintest_mag, dust_v)
            }
            // No magnitude and no volume: drawn as it always was.
            _ => 1.0,
        };
        if share <= 0.0 {
            return None;
        }
        s.colour[3] *= share;
        if dust_v != 0.0 {
            let [r, g, b, _] = s.colour;
            let ext = crate::galaxy::dimming::bvr_of_v(f64::from(dust_v)).map(|e| e as f32);
            let [r, g, b] = galaxy::redden([r, g, b], ext);
            s.colour[..3].copy_from_slice(&[r, g, b]);
        }
        Some(s)
    }
}

impl Universe {
    /// The Milky Way's model for its glow: the generated stars' own ([`Universe::galaxy`]),
    /// around the catalog's `Milky Way` entry (SPEC §1.4), and the entry's id, whose sprite
    /// the glow replaces; `None` when no catalog has it.
    pub fn galaxy_glow(&self) -> Option<(crate::galaxy::GalaxyModel, usize)> {
        let id = self.catalog.find(galaxy::GALAXY_ENTRY)?;
        Some((self.galaxy()?.model().clone(), id))
    }

    /// Whether object `id` gets a label seen from `camera_ly`: what is drawn (a galaxy or a
    /// globular bright enough for a sprite, any nebula), and an open cluster, which has no
    /// sprite, only while it would shine brighter than magnitude 1 with Celestia's
    /// effective absolute magnitude for cluster labels (−6, `dsorenderer.cpp`), i.e.
    /// within about 820 ly. Celestia's thousands of distant clusters would otherwise bury
    /// the view in names.
    pub fn labelled(&self, id: usize, camera_ly: DVec3, faintest_mag: f32) -> bool {
        let Some(o) = self.catalog.get(id) else {
            return false;
        };
        let d = (o.position_ly - camera_ly).length();
        let average = match o.object_type() {
            ObjectType::Nebula => return o.visible,
            ObjectType::OpenCluster => {
                return o.visible && dso_app_mag(OPEN_CLUSTER_LABEL_ABS_MAG, d) < 1.0;
            }
            ObjectType::Galaxy => GALAXY_AVERAGE_ABS_MAG,
            ObjectType::Globular => GLOBULAR_AVERAGE_ABS_MAG,
        };
        o.visible
            && o.abs_mag
                .is_none_or(|m| dso_brightness(average, m, d, faintest_mag) > 0.0)
    }
}

/// The peak of a nebula's sprite seen as a point: the light the star pass draws for a star
/// of the nebula's apparent magnitude (SPEC §1.3) from `distance_ly`, under `light`
/// ([`star_look`]: its core's profile integrates to peak·πR²/3, its glare's to peak·πR²/10),
/// spread over the sprite's disc of `radius_px`, whose profile is the core's. So a nebula
/// is never brighter than a star of its magnitude, and not drawn where that star is not.
pub fn nebula_point_brightness(
    abs_mag: f32,
    distance_ly: f64,
    radius_px: f32,
    light: &StarLight,
) -> f32 {
    let app_mag = apparent_magnitude(f64::from(abs_mag), distance_ly) as f32;
    let Some(look) = star_look(app_mag, light) else {
        return 0.0;
    };
    let star_light = look.core_peak * look.core_radius_px.powi(2) / 3.0
        + look.glare_peak * look.glare_radius_px.powi(2) / 10.0;
    3.0 * star_light / radius_px.max(f32::MIN_POSITIVE).powi(2)
}

/// Celestia's effective absolute magnitude of an open cluster for its label.
const OPEN_CLUSTER_LABEL_ABS_MAG: f32 = -6.0;

/// Celestia's averages over its catalogs (`dsorenderer.cpp`): 10,937 galaxies, 150
/// globulars.
const GALAXY_AVERAGE_ABS_MAG: f32 = -19.04;
const GLOBULAR_AVERAGE_ABS_MAG: f32 = -6.86;

/// How bright a deep-sky object's sprite is, as Celestia's `DSORenderer` has it: with
/// `r = M / M_average`, linear in the apparent magnitude `m` from `r` at `m = M` to 0.2 at
/// the faintest visible magnitude, 0 below, times Celestia's correction
/// `2.3·(faintest − 4.75) / 8.5` for that magnitude limit (8.5 its faintest magnitude at 45°;
/// 0 below a limit of 4.75).
/// Closer than 10 pc, `m = M + 4·tanh(d/10 pc − 1)` (Celestia's "enhance"), so the Milky Way
/// seen from inside still shows. The result is the sprite's peak factor, clamped to [0, 1].
pub fn dso_brightness(
    average_abs_mag: f32,
    abs_mag: f32,
    distance_ly: f64,
    faintest_mag: f32,
) -> f32 {
    dso_brightness_through(average_abs_mag, abs_mag, distance_ly, faintest_mag, 0.0)
}

/// [`dso_brightness`] behind `dust_mag` more magnitudes of dust than the catalog's
/// magnitude holds: its apparent magnitude is that much fainter (the object's own
/// luminosity, Celestia's `r`, is not).
pub fn dso_brightness_through(
    average_abs_mag: f32,
    abs_mag: f32,
    distance_ly: f64,
    faintest_mag: f32,
    dust_mag: f32,
) -> f32 {
    let app_mag = dso_app_mag(abs_mag, distance_ly) + dust_mag;
    let r = abs_mag / average_abs_mag;
    let b = r - (r - 0.2) * (abs_mag - app_mag) / (abs_mag - faintest_mag);
    // Below magnitude 4.75 the correction turns negative: no sprite then (a negative line
    // times a negative correction would light every galaxy too faint to see).
    let correction = 2.3 * (faintest_mag - 4.75) / 8.5;
    (b.max(0.0) * correction.max(0.0)).min(1.0)
}

impl Universe {
    /// This frame's point stars: the star octree's query for stars in the view frustum
    /// brighter than the faintest visible magnitude seen from the camera, each turned into
    /// what the star pass draws (camera-relative, so the floating origin holds). Barycenters
    /// are points in space, not lights: their member stars are drawn instead.
    pub fn frame_stars(
        &self,
        camera: &Camera,
        size: [u32; 2],
        light: StarLight,
    ) -> Vec<StarInstance> {
        let frustum = Self::frustum(camera, size);
        // The dust in front of each star, less what its magnitude holds ([`dimming`]): a
        // star it brightens may come from beyond the faintest magnitude.
        let dust = self.dust_dimming();
        let mut hits = Vec::new();
        self.star_octree.query(
            &StarQuery {
                observer_ly: camera.position_ly,
                limit_app_mag: f64::from(light.faintest_mag.get())
                    + dust.as_ref().map_or(0.0, |d| d.brightest_gain_v),
                frustum: Some(&frustum),
            },
            &mut hits,
        );
        let view = StarView::new(camera, size, light);
        let stars = self.catalog.stars().stars();
        hits.iter()
            .filter_map(|&i| {
                let star = stars.get(i as usize)?;
                if star.is_barycenter() {
                    return None;
                }
                let dust_v = dust.as_ref().map_or(0.0, |d| d.star_v(i as usize));
                if dust_v == 0.0 {
                    return view.star(star.pos_ly, f64::from(star.abs_mag), star.temperature_k());
                }
                let d = (star.pos_ly - camera.position_ly).length();
                let app = apparent_magnitude(f64::from(star.abs_mag), d) + f64::from(dust_v);
                let ext = crate::galaxy::dimming::bvr_of_v(f64::from(dust_v)).map(|e| e as f32);
                let colour = galaxy::redden(star_color(star.temperature_k()), ext);
                view.star_with(star.pos_ly, app, colour)
            })
            .collect()
    }

    /// One headless frame from `camera` (see [`Headless::render`]).
    pub fn render_shot(
        &self,
        ctx: &GpuContext,
        camera: &Camera,
        size: [u32; 2],
        settings: impl Fn(usize) -> RenderSettings,
        cpu: bool,
    ) -> anyhow::Result<image::RgbaImage> {
        Headless::new(self, ctx, size)?.render(camera, settings, cpu)
    }
}

/// The nebula the demo opens on: NGC 6826, the Blinking Planetary, reconstructed from its
/// Hubble photograph, in the star fields of Cygnus.
pub const DEMO_START: &str = "NGC 6826";

impl Universe {
    /// Where a session starts without a saved pose: `name`'s near view (the demo's NGC 6826
    /// from a few radii), or a plain view of the origin when there is no such object.
    pub fn start_camera(&self, name: &str, fov_y_rad: f64) -> Camera {
        let near = self.catalog.find(name).and_then(|id| {
            let p = self.placement(id)?;
            let dims = self.volume_dims(id).unwrap_or([1, 1, 1]);
            Some(crate::view::scene::nebula_camera(
                &p,
                dims,
                crate::view::scene::View::Near,
                None,
                fov_y_rad,
            ))
        });
        near.unwrap_or_else(|| {
            Camera::look_at(DVec3::new(0.0, 0.0, 10.0), DVec3::ZERO, DVec3::Y, fov_y_rad)
        })
    }

    /// Compiles a tour file against this universe, starting from `start`.
    pub fn compile_tour(
        &self,
        path: &Path,
        start: Camera,
        settings: TourSettings,
    ) -> Result<(Tour, Timeline), Vec<TourError>> {
        let tour = Tour::load(path)?;
        let timeline = Timeline::compile(&tour, self, start, settings)?;
        Ok((tour, timeline))
    }
}

impl TourWorld for Universe {
    fn lookup(&self, name: &str) -> Option<(DVec3, f64)> {
        let o = self.catalog.get(self.catalog.find(name)?)?;
        Some((o.position_ly, o.bounding_radius_ly()))
    }
}

/// Where an object's volume box sits: centred on the object, or shifted so that its
/// `CentralStar` lands on the object's position (which is the star's).
pub fn placement_of(o: &DeepSkyObject) -> NebulaPlacement {
    let star = match &o.kind {
        ObjectKind::Nebula { central_star, .. } => *central_star,
        _ => DVec3::ZERO,
    };
    let orientation = o.orientation();
    NebulaPlacement {
        center_ly: o.position_ly - orientation * (star * o.radius_ly),
        orientation,
        radius_ly: o.radius_ly,
    }
}

/// A deep-sky object's apparent magnitude as Celestia takes it: the distance modulus from
/// 10 pc on, `M + 4·tanh(d/10 pc − 1)` closer.
fn dso_app_mag(abs_mag: f32, distance_ly: f64) -> f32 {
    // Celestia's deep-sky "10 parsecs", 32.6167 ly, on purpose rather than SPEC §1.3's
    // 32.6156: this reproduces `DSORenderer::process`, whose constant it is.
    const TEN_PC_LY: f64 = crate::astro::constants::CELESTIA_DSO_TEN_PARSECS_LY;
    if distance_ly >= TEN_PC_LY {
        abs_mag + 5.0 * (distance_ly / TEN_PC_LY).log10() as f32
    } else {
        abs_mag + 4.0 * (distance_ly / TEN_PC_LY - 1.0).tanh() as f32
    }
}

#[cfg(test)]
mod tests {
    use super::{Universe, dso_app_mag, dso_brightness, nebula_point_brightness};
    use crate::catalog::Catalog;
    use crate::view::Camera;
    use crate::view::starlight::{FaintestMag, StarLight};
    use glam::DVec3;

    /// The Sun lies inside the Milky Way's catalog entry (Celestia's `galaxies.dsc`: 27,720
    /// ly from its centre, radius 50,000 ly), so looking towards Sagittarius with the glow off
    /// shows no sprite for it; M 31, seen from the same place, keeps its own.
    #[test]
    fn no_sprite_for_a_galaxy_the_camera_is_inside() {
        let mut catalog = Catalog::new();
        let text = r#"
Galaxy "Milky Way" { Type "SBc" RA 17.760278 Dec -28.936111 Distance 2.772e+04
    Radius 5e+04 AbsMag -20.6 }
Galaxy "M 31" { Type "Sb" RA 0.7123 Dec 41.2689 Distance 2.5e+06 Radius 7.0e+04
    AbsMag -21.5 }
"#;
        let report = catalog.load_str(text, std::path::Path::new("two-galaxies.dsc"));
        assert!(report.diagnostics.is_empty(), "{:?}", report.diagnostics);
        let universe = Universe::from_catalog(catalog, Vec::new(), 16);
        let sprite_from_sun = |name: &str| {
            let id = universe.catalog.find(name).expect("loaded");
            let at = universe.catalog.get(id).expect("an object").position_ly;
            let camera = Camera::look_at(DVec3::ZERO, at, DVec3::Z, 45f64.to_radians());
            universe.sprite_of(id, &camera, [160, 120], 6.5)
        };
        assert_eq!(sprite_from_sun("Milky Way"), None);
        assert!(sprite_from_sun("M 31").is_some());
    }

    /// A nebula of V 8.8 seen as a 1.5 px point: its light is a V 8.8 star's, worked out by
    /// hand from Celestia's linear law (faintest − m) / max(faintest − 1, 6) on a 2.5 px core.
    #[test]
    fn a_nebula_point_carries_a_stars_light() {
        let light = |faintest: f32| StarLight {
            faintest_mag: FaintestMag::clamped(faintest),
            ..StarLight::default()
        };
        // M = 8.8 at 10 pc is m = 8.8.
        let ten_pc = 32.6156;
        // Limit 11: star peak 2.2 / 10 = 0.22, light 0.22 · 2.5² / 3; over 1.5 px.
        let want = 3.0 * (0.22 * 6.25 / 3.0) / 2.25;
        let got = nebula_point_brightness(8.8, ten_pc, 1.5, &light(11.0));
        assert!((got - want).abs() < 1e-5, "{got} vs {want}");
        // A point four times the area carries the same light at a quarter of the peak.
        let wide = nebula_point_brightness(8.8, ten_pc, 3.0, &light(11.0));
        assert!((wide - want / 4.0).abs() < 1e-5, "{wide}");
        // Where the star pass draws no star of that magnitude, no point either.
        assert_eq!(nebula_point_brightness(8.8, ten_pc, 1.5, &light(6.5)), 0.0);
        // Ten times farther is five magnitudes fainter: 13.8 is beyond a limit of 13.
        assert_eq!(
            nebula_point_brightness(8.8, 10.0 * ten_pc, 1.5, &light(13.0)),
            0.0
        );
        assert!(nebula_point_brightness(8.8, 10.0 * ten_pc, 1.5, &light(15.0)) > 0.0);
    }

    /// A cluster label shows while −6 + 5·log10(d / 10 pc) < 1: d < 32.6167·10^1.4 ly.
    #[test]
    fn open_cluster_labels_stop_near_820_ly() {
        let edge = 32.6167 * 10f64.powf(1.4);
        assert!((edge - 819.3).abs() < 0.1, "{edge}");
        assert!(dso_app_mag(-6.0, edge * 0.99) < 1.0);
        assert!(dso_app_mag(-6.0, edge * 1.01) > 1.0);
    }

    const TEN_PC: f64 = 32.6167;

    /// Celestia's line through (m = M, r) and (m = faintest, 0.2), times its correction
    /// 2.3·(6.5 − 4.75)/8.5 = 0.473529… at the default limit, worked out by hand.
    #[test]
    fn deep_sky_brightness_follows_celestias_line() {
        let corr = 2.3 * 1.75 / 8.5;
        let close = |a: f32, b: f64| (f64::from(a) - b).abs() < 1e-5;
        // An average galaxy at 10 pc: r = 1.
        assert!(close(dso_brightness(-19.04, -19.04, TEN_PC, 6.5), corr));
        // The same galaxy where it appears at the faintest magnitude: 0.2.
        let d = TEN_PC * 10f64.powf((6.5 + 19.04) / 5.0);
        assert!(close(dso_brightness(-19.04, -19.04, d, 6.5), 0.2 * corr));
        // Halfway in magnitude: halfway between 1 and 0.2.
        let d = TEN_PC * 10f64.powf((6.5 + 19.04) / 10.0);
        assert!(close(dso_brightness(-19.04, -19.04, d, 6.5), 0.6 * corr));
        // A typical catalog galaxy (m ≈ 13) is below the line: no sprite.
        let d = TEN_PC * 10f64.powf((13.0 + 19.04) / 5.0);
        assert_eq!(dso_brightness(-19.04, -19.04, d, 6.5), 0.0);
        // A limit below 4.75 (Celestia's correction turns negative) shows none, however
        // far beyond the limit a galaxy is (both factors negative must not make it lit).
        assert_eq!(dso_brightness(-19.04, -19.04, d, 1.0), 0.0);
        assert_eq!(dso_brightness(-19.04, -19.04, TEN_PC, 4.0), 0.0);
        // Twice as luminous as the average (r = 2) at 10 pc, limit 15: clamped to 1.
        assert_eq!(dso_brightness(-19.04, -38.08, TEN_PC, 15.0), 1.0);
        // Inside 10 pc (the Milky Way from the Sun): M + 4·tanh(d/10 pc − 1), finite.
        let b = dso_brightness(-19.04, -20.5, 0.0, 6.5);
        let app = -20.5 + 4.0 * (-1f64).tanh();
        let r = 20.5 / 19.04;
        let want = (r - (r - 0.2) * (-20.5 - app) / (-20.5 - 6.5)) * corr;
        assert!(close(b, want.clamp(0.0, 1.0)), "{b} vs {want}");
    }
}
