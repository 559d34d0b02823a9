//! The universe a session flies through: the loaded catalogs, their octree, and where each
//! nebula's volume comes from. [`Universe::frame_draws`] turns a camera pose into this
//! frame's raymarch draws; the window and `nebulon shot` both use it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use glam::DVec3;

use crate::catalog::{Catalog, DeepSkyObject, LoadReport, ObjectKind, ObjectType};
use crate::octree::{Frustum, Octree};
use crate::render::points::{PointInstance, PointKind, sprite};
use crate::render::{Camera, Draw, NebulaPlacement, NebulaView, RenderSettings};
use crate::volume::residency::{Residency, VolumeSource};
use crate::volume::{DEFAULT_DEMO_SIZE, VolumeFile, VolumeLocation};

#[derive(Debug)]
pub struct Universe {
    pub catalog: Catalog,
    pub octree: Octree,
    /// Catalog index → where its volume comes from, for every nebula with a Mesh.
    pub volumes: HashMap<usize, VolumeLocation>,
    pub reports: Vec<LoadReport>,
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
        }
    }

    /// Where object `id` sits, as the raymarcher places its box.
    pub fn placement(&self, id: usize) -> Option<NebulaPlacement> {
        let o = self.catalog.get(id)?;
        Some(placement_of(o))
    }

    /// The dimensions of nebula `id`'s volume without loading it (the header only).
    pub fn volume_dims(&self, id: usize) -> Option<[u32; 3]> {
        match self.volumes.get(&id)? {
            VolumeLocation::File(p) => VolumeFile::open(p).ok().map(|f| f.dims()),
            VolumeLocation::Generated { preset, size, .. } => Some(preset.dims(*size)),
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
                // The box's corners reach √3·Radius from the centre.
                if !frustum.intersects_sphere(o.position_ly, o.radius_ly * 3f64.sqrt()) {
                    return None;
                }
                let placement = placement_of(o);
                Some(Draw {
                    volume,
                    view: NebulaView::new(camera, size, &placement, volume.dims, &settings(id)),
                })
            })
            .collect()
    }
}

impl Universe {
    /// This frame's sprites: every visible object in the frustum that has no resident
    /// volume (open clusters excepted: Celestia gives them only a label).
    pub fn frame_sprites(
        &self,
        residency: &Residency,
        camera: &Camera,
        size: [u32; 2],
    ) -> Vec<PointInstance> {
        let frustum = Self::frustum(camera, size);
        let mut hits = Vec::new();
        self.octree.in_frustum(&frustum, &mut hits);
        hits.into_iter()
            .filter_map(|i| {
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

pub fn placement_of(o: &DeepSkyObject) -> NebulaPlacement {
    NebulaPlacement {
        center_ly: o.position_ly,
        orientation: o.orientation(),
        radius_ly: o.radius_ly,
    }
}

fn is_vol(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("vol"))
}
