//! What the dusty raymarch (`fs_dusty` in shaders/raymarch.wgsl, issue 28) reads beside a
//! volume's emission: the lighting stars and the dust's optics as one uniform block
//! ([`DustUniforms`]), and [`DustLighting`], which a resident [`super::GpuVolume`] carries
//! with its [`super::dust::GpuDust`] and which binds the block with the dust's κ texture
//! and τ atlas (group 2 of the dusty pipelines). The march itself mirrors
//! [`crate::dust::scatter::march`].

use std::sync::{Arc, OnceLock};

use glam::Vec3;

use super::dust::GpuDust;
use super::{GpuContext, RenderError};
use crate::dust::DustField;
use crate::dust::phase::Optics;
use crate::dust::scatter::Star;
use crate::raymarch::gpu_data::BIG;

/// The most stars that light one nebula's dust on the device (the uniform block's array).
pub use crate::raymarch::gpu_data::MAX_DUST_STARS;

pub use crate::dust::scatter::{DUST_OPAQUE, kappa_occupied};

/// One lighting star. Keep in sync with `struct DustStar` in shaders/raymarch.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DustStarUniform {
    pub pos_box: [f32; 3],
    pub _pad0: f32,
    pub power: [f32; 3],
    pub _pad1: f32,
}

const _: () = assert!(std::mem::size_of::<DustStarUniform>() == 32);

/// The dust's uniform block. Keep in sync with `struct Dust` in shaders/raymarch.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DustUniforms {
    pub stars: [DustStarUniform; MAX_DUST_STARS],
    /// The κ texture's dimensions.
    pub dims: [u32; 3],
    pub star_count: u32,
    /// One star's τ lattice, and field voxels per τ voxel.
    pub lattice: [u32; 3],
    pub factor: u32,
    pub half_extent: [f32; 3],
    pub voxels_per_unit: f32,
    /// κ's lattice-space box outside which the trilinear κ is 0 (`lo > hi`: no dust).
    pub occupied_lo: [f32; 3],
    pub albedo: f32,
    pub occupied_hi: [f32; 3],
    pub anisotropy: f32,
}

const _: () = assert!(std::mem::size_of::<DustUniforms>() == 592);

impl DustUniforms {
    /// The block for `field` lit by `stars` (in the order of the atlas's slabs) through a
    /// τ lattice of `lattice` voxels, `factor` field voxels each.
    pub fn new(
        field: &DustField,
        lattice: [u32; 3],
        factor: u32,
        stars: &[Star],
        optics: Optics,
    ) -> Result<Self, RenderError> {
        if stars.len() > MAX_DUST_STARS {
            return Err(RenderError::BeyondLimit {
                what: "the stars lighting one nebula".into(),
                limit: "MAX_DUST_STARS",
                value: MAX_DUST_STARS as u64,
            });
        }
        if let Some(bad) = stars
            .iter()
            .find(|s| !s.pos_box.is_finite() || !s.power.is_finite() || s.power.min_element() < 0.0)
        {
            return Err(RenderError::Gpu {
                during: "lighting a nebula's dust".into(),
                message: format!(
                    "a star at {} of power {} is not finite",
                    bad.pos_box, bad.power
                ),
            });
        }
        let mut block = [DustStarUniform::default(); MAX_DUST_STARS];
        for (u, s) in block.iter_mut().zip(stars) {
            u.pos_box = s.pos_box.to_array();
            u.power = s.power.to_array();
        }
        let (lo, hi) = kappa_occupied(field).unwrap_or(([BIG; 3], [-BIG; 3]));
        Ok(Self {
            stars: block,
            dims: field.dims,
            star_count: stars.len() as u32,
            lattice,
            factor: factor.max(1),
            half_extent: field.half_extent().to_array(),
            voxels_per_unit: field.voxels_per_unit,
            occupied_lo: lo,
            albedo: optics.albedo(),
            occupied_hi: hi,
            anisotropy: optics.anisotropy(),
        })
    }

    /// The stars' box-space positions (for tests and the HUD's reach checks).
    pub fn star_positions(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.stars[..self.star_count as usize]
            .iter()
            .map(|s| Vec3::from_array(s.pos_box))
    }
}

/// A dusty volume's lighting on the device: its uniform block and, made on first draw, the
/// buffer and the bind group (group 2) that bind it with the volume's κ and τ textures.
/// Cloning shares them.
#[derive(Clone, Debug)]
pub struct DustLighting {
    pub uniforms: DustUniforms,
    bound: Arc<OnceLock<(wgpu::Buffer, wgpu::BindGroup)>>,
}

impl DustLighting {
    /// The lighting of `dust` (uploaded from `field`, see [`GpuDust::from_cpu`]) by `stars`,
    /// one per slab of its atlas, with `optics`.
    pub fn new(
        field: &DustField,
        dust: &GpuDust,
        stars: &[Star],
        optics: Optics,
    ) -> Result<Self, RenderError> {
        if stars.len() != dust.stars as usize {
            return Err(RenderError::Gpu {
                during: "lighting a nebula's dust".into(),
                message: format!(
                    "{} stars for an optical-depth atlas of {}",
                    stars.len(),
                    dust.stars
                ),
            });
        }
        Ok(Self {
            uniforms: DustUniforms::new(field, dust.lattice, dust.factor, stars, optics)?,
            bound: Arc::default(),
        })
    }

    /// The bind group of `dust` with this lighting, made the first time it is asked for.
    pub(crate) fn bind_group(
        &self,
        ctx_device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        dust: &GpuDust,
    ) -> &wgpu::BindGroup {
        &self
            .bound
            .get_or_init(|| {
                use wgpu::util::DeviceExt;
                let buffer = ctx_device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("VolumeRenderer::dust_uniforms"),
                    contents: bytemuck::bytes_of(&self.uniforms),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let kappa = dust.kappa.create_view(&Default::default());
                let tau = dust.tau.create_view(&Default::default());
                let group = super::binding::bind_group(
                    ctx_device,
                    "VolumeRenderer::dust_bind_group",
                    layout,
                    &[
                        buffer.as_entire_binding(),
                        wgpu::BindingResource::TextureView(&kappa),
                        wgpu::BindingResource::TextureView(&tau),
                    ],
                );
                (buffer, group)
            })
            .1
    }
}

/// Uploads `field` with CPU optical-depth volumes and its lighting in one go (tests, the
/// bench, and the reference path): [`GpuDust::from_cpu`] then [`DustLighting::new`].
pub fn upload_lit(
    ctx: &GpuContext,
    field: &DustField,
    taus: &[crate::dust::optical_depth::TauVolume],
    stars: &[Star],
    optics: Optics,
) -> Result<(GpuDust, DustLighting), RenderError> {
    let dust = GpuDust::from_cpu(ctx, field, taus)?;
    let lighting = DustLighting::new(field, &dust, stars, optics)?;
    Ok((dust, lighting))
}
