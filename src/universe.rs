//! The universe a session flies through: the loaded catalogs, their octree, and where each
//! nebula's volume comes from. [`Universe::frame_draws`] turns a camera pose into this
//! frame's raymarch draws; the window and `nebulon shot` both use it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context as _;
use glam::DVec3;

use crate::catalog::{Catalog, DeepSkyObject, LoadReport, ObjectKind, ObjectType};
use crate::octree::{Frustum, Octree};
use crate::render::points::{PointInstance, PointKind, sprite};
use crate::render::raymarch_cpu::{CpuVolume, render_rgba8};
use crate::render::target::OffscreenTarget;
use crate::render::volume_texture::reduce_rgb;
use crate::render::{
    Camera, Draw, FrameRenderer, GpuContext, NebulaPlacement, NebulaView, RenderSettings, Sprites,
};
use crate::tour::{Timeline, Tour, TourError, TourSettings, TourWorld};
use crate::volume::residency::{Residency, VolumeSource};
use crate::volume::residency::{ResidencySettings, SlotState};
use crate::volume::{DEFAULT_DEMO_SIZE, VolumeFile, VolumeLocation};

#[derive(Debug)]
pub struct Universe {
    pub catalog: Catalog,
    pub octree: Octree,
    /// Catalog index → where its volume comes from, for every nebula with a Mesh.
    pub volumes: HashMap<usize, VolumeLocation>,
    pub reports: Vec<LoadReport>,
    /// Reconstructed volumes' intensities, read once from beside the cached volume.
    reconstructed_intensity: std::sync::Mutex<HashMap<usize, f32>>,
}

/// The bundled demo catalog.
pub fn demo_catalog_path() -> PathBuf {
    crate::volume::bundled_catalog_dir().join("nebulae.dsc")
}

impl Universe {
    /// Loads `paths` (the bundled demo when empty). Located catalog problems are logged as
    /// warnings and the rest still loads; an unreadable path is an error.
    pub fn load(paths: &[PathBuf], demo_size: Option<u32>) -> anyhow::Result<Self> {
        let demo = [demo_catalog_path()];
        let paths: &[PathBuf] = if paths.is_empty() { &demo } else { paths };
        let mut catalog = Catalog::new();
        let mut reports = Vec::new();
        for path in paths {
            let r = catalog
                .load_path(path)
                .with_context(|| format!("loading catalog {}", path.display()))?;
            reports.extend(r);
        }
        for r in &reports {
            for d in &r.diagnostics {
                log::warn!("{d}");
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
        let volumes = catalog
            .objects()
            .iter()
            .enumerate()
            .filter_map(|(i, o)| match &o.kind {
                ObjectKind::Nebula {
                    mesh: Some(mesh), ..
                } if is_vol(mesh) => Some((i, VolumeLocation::resolve(mesh, demo_size))),
                _ => None,
            })
            .collect();
        Self {
            catalog,
            octree,
            volumes,
            reports,
            reconstructed_intensity: Default::default(),
        }
    }

    /// Deletes the cached demo volumes of this universe, so they are generated afresh on
    /// their next load (`--regenerate`).
    pub fn forget_generated_volumes(&self) {
        for loc in self.volumes.values() {
            if let VolumeLocation::Generated { path, .. }
            | VolumeLocation::Reconstructed { path, .. } = loc
                && path.exists()
            {
                match std::fs::remove_file(path) {
                    Ok(()) => log::info!("removed {} to regenerate it", path.display()),
                    Err(e) => log::warn!("cannot remove {} ({e})", path.display()),
                }
                // Best effort: a stale intensity is rewritten with the volume anyway.
                let _ = std::fs::remove_file(crate::volume::intensity_path(path));
            }
        }
    }

    /// Where object `id` sits, as the raymarcher places its box.
    pub fn placement(&self, id: usize) -> Option<NebulaPlacement> {
        let o = self.catalog.get(id)?;
        Some(placement_of(o))
    }

    /// The intensity nebula `id` starts with: its catalog `Intensity` (Nebulon's extension),
    /// 1 for anything else. For a volume reconstructed from a photograph it is a factor on
    /// the intensity that reproduces the photograph (which depends on the volume's size and
    /// is kept beside the cached volume), once that volume exists.
    pub fn catalog_intensity(&self, id: usize) -> f32 {
        let base = match self.catalog.get(id).map(|o| &o.kind) {
            Some(ObjectKind::Nebula { intensity, .. }) => *intensity,
            _ => 1.0,
        };
        match self.volumes.get(&id) {
            Some(VolumeLocation::Reconstructed { path, .. }) => {
                let mut known = self
                    .reconstructed_intensity
                    .lock()
                    .expect("intensity cache lock is never poisoned");
                if let Some(k) = known.get(&id) {
                    return (base * k).clamp(1e-3, 1e3);
                }
                match crate::volume::reconstructed_intensity(path) {
                    Some(k) => {
                        known.insert(id, k);
                        (base * k).clamp(1e-3, 1e3)
                    }
                    None => base,
                }
            }
            _ => base,
        }
    }

    /// The dimensions of nebula `id`'s volume without loading it (the header only).
    pub fn volume_dims(&self, id: usize) -> Option<[u32; 3]> {
        match self.volumes.get(&id)? {
            VolumeLocation::File(p) => VolumeFile::open(p).ok().map(|f| f.dims()),
            VolumeLocation::Generated { preset, size, .. } => Some(preset.dims(*size)),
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
                    location,
                })
            })
            .collect()
    }

    /// The infinite view frustum of `camera` on a `size` viewport.
    pub fn frustum(camera: &Camera, size: [u32; 2]) -> Frustum {
        let aspect = size[0].max(1) as f64 / size[1].max(1) as f64;
        Frustum::new(
            camera.position_ly,
            camera.forward(),
            camera.up(),
            camera.fov_y_rad,
            aspect,
            0.0,
        )
    }

    /// Runs residency for this pose: loads what came within range, unloads what left.
    pub fn update_residency(&self, residency: &mut Residency, camera: &Camera, size: [u32; 2]) {
        let radius = residency.settings().unload_radius_ly();
        let nearby = self.nearby_sources(camera.position_ly, radius);
        let frustum = Self::frustum(camera, size);
        residency.update(camera.position_ly, nearby, |id| {
            self.catalog
                .get(id)
                .is_some_and(|o| frustum.intersects_sphere(o.position_ly, o.bounding_radius_ly()))
        });
    }

    /// This frame's draws: every resident volume whose nebula is in the frustum. A nebula
    /// outside the view gets no raymarch pass.
    pub fn frame_draws<'a>(
        &self,
        residency: &'a Residency,
        camera: &Camera,
        size: [u32; 2],
        settings: impl Fn(usize) -> RenderSettings,
    ) -> Vec<Draw<'a>> {
        let frustum = Self::frustum(camera, size);
        residency
            .resident()
            .filter_map(|(id, volume)| {
                let o = self.catalog.get(id)?;
                let placement = placement_of(o);
                // The box's corners reach √3·Radius from its centre.
                if !frustum.intersects_sphere(placement.center_ly, o.radius_ly * 3f64.sqrt()) {
                    return None;
                }
                Some(Draw {
                    volume,
                    view: NebulaView::new(camera, size, &placement, volume.dims, &settings(id)),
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

    /// This frame's sprites: every visible object of `in_view` that has no resident volume
    /// (open clusters excepted: Celestia gives them only a label).
    pub fn frame_sprites(
        &self,
        residency: &Residency,
        camera: &Camera,
        size: [u32; 2],
        in_view: &[u32],
    ) -> Vec<PointInstance> {
        in_view
            .iter()
            .filter_map(|&i| {
                let id = i as usize;
                let o = self.catalog.get(id)?;
                let kind = match o.object_type() {
                    ObjectType::Galaxy => PointKind::Galaxy,
                    ObjectType::Globular => PointKind::Globular,
                    ObjectType::Nebula => PointKind::Nebula,
                    ObjectType::OpenCluster => return None,
                };
                if !o.visible || residency.volume(id).is_some() {
                    return None;
                }
                sprite(camera, size[1], o.position_ly, o.radius_ly, kind)
            })
            .collect()
    }
}

impl Universe {
    /// One headless frame from `camera` (see [`Headless::render`]).
    pub fn render_shot(
        &self,
        ctx: &GpuContext,
        camera: &Camera,
        size: [u32; 2],
        settings: impl Fn(usize) -> RenderSettings,
        cpu: bool,
    ) -> anyhow::Result<image::RgbaImage> {
        Headless::new(self, ctx, size).render(camera, settings, cpu)
    }
}

/// Headless frames of a universe with a persistent residency manager: `nebulon shot` (one
/// frame), `nebulon tour` (a movie) and the tour benchmark. Volumes load through the same
/// residency as in the window; a headless caller waits for loads to finish before each
/// frame, which the window never does.
pub struct Headless<'u> {
    universe: &'u Universe,
    ctx: GpuContext,
    renderer: Arc<FrameRenderer>,
    residency: Residency,
    target: OffscreenTarget,
    size: [u32; 2],
}

impl std::fmt::Debug for Headless<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Headless")
            .field("size", &self.size)
            .finish_non_exhaustive()
    }
}

impl<'u> Headless<'u> {
    pub fn new(universe: &'u Universe, ctx: &GpuContext, size: [u32; 2]) -> Self {
        let renderer = Arc::new(FrameRenderer::new(ctx));
        let residency = Residency::new(ctx, renderer.clone(), ResidencySettings::default());
        Self {
            universe,
            ctx: ctx.clone(),
            renderer,
            residency,
            target: OffscreenTarget::new(ctx, size),
            size,
        }
    }

    pub fn residency(&self) -> &Residency {
        &self.residency
    }

    /// Moves the camera: loads what came within range (waiting for it) and unloads what left.
    pub fn move_to(&mut self, camera: &Camera) {
        self.universe
            .update_residency(&mut self.residency, camera, self.size);
        self.residency.wait_idle();
        self.universe
            .update_residency(&mut self.residency, camera, self.size);
        for s in self.residency.status().slots {
            if let SlotState::Failed { error } = s.state {
                log::warn!("{}: {error}", s.name);
            }
        }
    }

    /// The frame from `camera`. `cpu` renders the nebulae with the CPU reference instead
    /// (no sprites).
    pub fn render(
        &mut self,
        camera: &Camera,
        settings: impl Fn(usize) -> RenderSettings,
        cpu: bool,
    ) -> anyhow::Result<image::RgbaImage> {
        self.move_to(camera);
        let size = self.size;
        if cpu {
            // The CPU reference reads the same files the residency manager loaded.
            let mut cpu_draws = Vec::new();
            for (id, volume) in self.residency.resident() {
                let Some(loc) = self.universe.volumes.get(&id) else {
                    continue;
                };
                let file = VolumeFile::open(loc.path())?;
                let (dims, voxels) = reduce_rgb(file.dims(), file.voxels(), volume.reduction);
                let placement = self
                    .universe
                    .placement(id)
                    .expect("volume ids are catalog ids");
                let view = NebulaView::new(camera, size, &placement, dims, &settings(id));
                cpu_draws.push((view, CpuVolume::new(dims, voxels)));
            }
            let refs: Vec<_> = cpu_draws.iter().map(|(v, c)| (*v, c)).collect();
            return Ok(render_rgba8(size, &refs));
        }
        let (draws, sprites) = self.scene(camera, settings);
        let sprites = Some(Sprites {
            camera,
            size,
            instances: &sprites,
        });
        Ok(self
            .target
            .render_with_sprites(&self.ctx, &self.renderer, &draws, sprites)?)
    }

    /// What the GPU draws from `camera` now: the raymarch draws and the sprites.
    fn scene(
        &self,
        camera: &Camera,
        settings: impl Fn(usize) -> RenderSettings,
    ) -> (Vec<Draw<'_>>, Vec<PointInstance>) {
        let size = self.size;
        let draws = self
            .universe
            .frame_draws(&self.residency, camera, size, settings);
        let in_view = self.universe.in_view(camera, size);
        let sprites = self
            .universe
            .frame_sprites(&self.residency, camera, size, &in_view);
        (draws, sprites)
    }

    /// The GPU time of the frame from `camera`, in ms, without reading it back (benchmarks;
    /// residency is settled before the clock starts).
    pub fn time_frame(
        &mut self,
        camera: &Camera,
        settings: impl Fn(usize) -> RenderSettings,
    ) -> anyhow::Result<f64> {
        self.move_to(camera);
        let size = self.size;
        let (draws, sprites) = self.scene(camera, settings);
        let t = std::time::Instant::now();
        self.target.render_no_readback_with_sprites(
            &self.ctx,
            &self.renderer,
            &draws,
            Some(Sprites {
                camera,
                size,
                instances: &sprites,
            }),
        )?;
        Ok(t.elapsed().as_secs_f64() * 1e3)
    }
}

/// The nebula the demo opens on.
pub const DEMO_START: &str = "M2-9";

impl Universe {
    /// Where a session starts without a saved pose: `name`'s near view (the demo's M2-9
    /// from a few radii), or a plain view of the origin when there is no such object.
    pub fn start_camera(&self, name: &str, fov_y_rad: f64) -> Camera {
        let near = self.catalog.find(name).and_then(|id| {
            let p = self.placement(id)?;
            let dims = self.volume_dims(id).unwrap_or([1, 1, 1]);
            Some(crate::scene::nebula_camera(
                &p,
                dims,
                crate::scene::View::Near,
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

fn is_vol(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("vol"))
}
