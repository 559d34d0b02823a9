//! The GPU pass that fills a dusty nebula's optical-depth atlas (issue 28; the layout is
//! [`super::dust`]'s): `shaders/optical_depth.wgsl`, one invocation per τ voxel, a port of
//! [`crate::dust::optical_depth::tau_to_point`] function by function, whose CPU reference is
//! [`TauVolume::compute_coarse`].
//!
//! The atlas is dispatched in chunks (one star, a run of τ z-slices each), every chunk its
//! own submit that the caller's thread waits for: no single submit runs long (a driver
//! watchdog, and the frames that share the queue, see short pieces of work), progress is
//! real, and a cancelled load stops between chunks. A chunk holds about
//! [`PIECES_PER_CHUNK`] cell-walk pieces (each τ voxel walks at most `W + H + D + 3`).
//!
//! **The lattice factor** ([`tau_factor`]): each τ voxel walks the full-resolution field, so
//! the cost is `(τ voxels) × stars × (walk length)`; a 256³ field lit by 10 stars on the
//! full lattice is 1.7·10⁸ walks of ~400 pieces, minutes on lavapipe. A coarse lattice of
//! `factor`³ field voxels per τ voxel divides that by `factor³` ([`tau_factor`] keeps every
//! atlas within one budget). τ is smooth away from the star (it is an integral along the
//! line), and the march's trilinear read of τ errs where it is not: `measure_tau_atlas`
//! (tests/tau_gpu.rs) measures the coarse lattice's error against the full one.

use glam::Vec3;

use super::binding::one_group_layout;
use super::dust::{DUST_FORMAT, GpuDust, dust_texture};
use super::{GpuContext, RenderError};
use crate::dust::DustField;
#[cfg(doc)]
use crate::dust::optical_depth::TauVolume;

/// Cell-walk pieces (at most) per submitted chunk: about 10 ms of lavapipe on one core.
pub const PIECES_PER_CHUNK: u64 = 1 << 22;

/// The most cell-walk pieces one nebula's atlas may cost: [`tau_factor`]'s target. At
/// about 2.7·10⁻⁸ CPU-seconds a piece on lavapipe (`measure_tau_atlas`: 3.75 CPU-s for
/// 1.4·10⁸ pieces at factor 11), this is about 2.5 s of one core: a 256³ field lit by 10
/// stars (factor 12, 22³ τ voxels) is ready in about 1.3 s on two idle cores, within
/// issue 28's 2 s.
pub const TAU_WALK_BUDGET: u64 = 90_000_000;

/// The walk pieces (an upper bound) of `stars` atlases over a field of `field_dims` on a
/// lattice `factor` times coarser.
pub fn walk_pieces(field_dims: [u32; 3], stars: u32, factor: u32) -> u64 {
    let walk = u64::from(field_dims[0] + field_dims[1] + field_dims[2] + 3);
    let lattice: u64 = field_dims
        .iter()
        .map(|&d| u64::from(d.div_ceil(factor.max(1))))
        .product();
    u64::from(stars) * lattice * walk
}

/// The lattice factor for a field of `dims` lit by `stars` stars: the smallest that keeps
/// the atlas within [`TAU_WALK_BUDGET`] (1 for a small field or few stars). The cost is
/// the lattice's voxels times the walk, so the factor grows as the field's longest axis
/// does, and a nebula lit by fewer stars gets a finer lattice.
pub fn tau_factor(dims: [u32; 3], stars: u32) -> u32 {
    let longest = dims.into_iter().max().unwrap_or(1).max(1);
    (1..longest)
        .find(|&f| walk_pieces(dims, stars, f) <= TAU_WALK_BUDGET)
        .unwrap_or(longest)
}

/// The shader's uniforms, one 256-byte-aligned slot per chunk. Keep in sync with
/// `TauUniforms` in shaders/optical_depth.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TauUniforms {
    pub field_dims: [u32; 3],
    pub voxels_per_unit: f32,
    pub lattice: [u32; 3],
    pub factor: u32,
    pub half_extent: [f32; 3],
    pub slab: u32,
    pub star: [f32; 3],
    pub z0: u32,
}
const _: () = assert!(std::mem::size_of::<TauUniforms>() == 64);

/// One chunk of the atlas: star `slab`, τ z-slices `z0 .. z0 + slices`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Chunk {
    pub slab: u32,
    pub z0: u32,
    pub slices: u32,
}

/// The chunks that cover `stars` stars on `lattice` over a field of `field_dims`, in order,
/// each at most [`PIECES_PER_CHUNK`] walk pieces (and at least one slice).
pub fn chunks(field_dims: [u32; 3], lattice: [u32; 3], stars: u32) -> Vec<Chunk> {
    let walk = u64::from(field_dims[0] + field_dims[1] + field_dims[2] + 3);
    let slice = u64::from(lattice[0]) * u64::from(lattice[1]) * walk;
    let per = (PIECES_PER_CHUNK / slice.max(1)).clamp(1, u64::from(lattice[2])) as u32;
    let mut out = Vec::new();
    for slab in 0..stars {
        let mut z0 = 0;
        while z0 < lattice[2] {
            let slices = per.min(lattice[2] - z0);
            out.push(Chunk { slab, z0, slices });
            z0 += slices;
        }
    }
    out
}

/// The optical-depth pass: its pipeline and layout, created once.
#[derive(Debug)]
pub struct TauPass {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

/// The shader's workgroup: 8×8 τ voxels of one slice, so a chunk's slices are exact.
const WORKGROUP: u32 = 8;

impl TauPass {
    pub fn new(device: &wgpu::Device) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("TauPass::shader"),
            source: wgpu::ShaderSource::Wgsl(
                include_str!("../../shaders/optical_depth.wgsl").into(),
            ),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("TauPass::bind_group_layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(
                            std::mem::size_of::<TauUniforms>() as u64
                        ),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(4),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: DUST_FORMAT,
                        view_dimension: wgpu::TextureViewDimension::D3,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = one_group_layout(device, "TauPass::pipeline_layout", &layout);
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("TauPass::pipeline"),
            layout: Some(&pipeline_layout),
            module: &shader,
            entry_point: Some("cs_main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self { layout, pipeline }
    }

    /// Uploads `field` and fills its atlas for the stars at box points `stars_box` on a
    /// lattice `factor` (`>= 1`, see [`tau_factor`]) times coarser than the field, chunk
    /// by chunk. `progress` gets the fraction done after each chunk and returns whether to
    /// go on: `Ok(None)` when it said stop (a cancelled load).
    pub fn compute(
        &self,
        ctx: &GpuContext,
        field: &DustField,
        stars_box: &[Vec3],
        factor: u32,
        progress: &mut dyn FnMut(f32) -> bool,
    ) -> Result<Option<GpuDust>, RenderError> {
        let factor = factor.max(1);
        let lattice = field.dims.map(|d| d.div_ceil(factor));
        let stars = u32::try_from(stars_box.len()).map_err(|_| RenderError::BeyondLimit {
            what: format!("{} stars lighting one nebula", stars_box.len()),
            limit: "u32",
            value: u32::MAX.into(),
        })?;
        let size = GpuDust::atlas_size(lattice, stars);
        let max_3d = ctx.max_texture_dimension_3d();
        if size.iter().chain(field.dims.iter()).any(|&s| s > max_3d) {
            return Err(RenderError::BeyondLimit {
                what: format!(
                    "an optical-depth atlas of {size:?} texels for a {:?} field",
                    field.dims
                ),
                limit: "max_texture_dimension_3d",
                value: max_3d.into(),
            });
        }
        let kappa_bytes = 4 * field.kappa.len() as u64;
        let max_binding = ctx.device.limits().max_storage_buffer_binding_size;
        if kappa_bytes > max_binding {
            return Err(RenderError::BeyondLimit {
                what: format!("a {:?} dust field ({kappa_bytes} bytes)", field.dims),
                limit: "max_storage_buffer_binding_size",
                value: max_binding,
            });
        }
        // κ, and for a dust-only nebula lit by no star its 1×1×1 atlas of 0.
        let dust = GpuDust::from_cpu(ctx, field, &[])?;
        if stars == 0 {
            return Ok(Some(dust));
        }
        let dust = GpuDust {
            tau: dust_texture(ctx, "GpuDust::tau", size),
            lattice,
            factor,
            stars,
            ..dust
        };
        let plan = chunks(field.dims, lattice, stars);
        let uniforms = Self::uniforms(ctx, field, lattice, factor, stars_box, &plan);
        // The walk's copy of κ, dropped with the pass.
        let kappa = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("TauPass::kappa"),
            size: kappa_bytes.max(4),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ctx.queue
            .write_buffer(&kappa, 0, bytemuck::cast_slice(&field.kappa));
        let bind_group = self.bind_group(ctx, &uniforms, &kappa, &dust);
        for (k, chunk) in plan.iter().enumerate() {
            ctx.scoped("computing a nebula's optical depths", || {
                self.dispatch(ctx, &bind_group, lattice, k, chunk)
            })?;
            if !progress((k + 1) as f32 / plan.len() as f32) {
                return Ok(None);
            }
        }
        Ok(Some(dust))
    }

    /// One uniform slot per chunk, at the device's dynamic-offset alignment.
    fn uniforms(
        ctx: &GpuContext,
        field: &DustField,
        lattice: [u32; 3],
        factor: u32,
        stars_box: &[Vec3],
        plan: &[Chunk],
    ) -> wgpu::Buffer {
        let align = uniform_stride(ctx);
        let mut bytes = vec![0u8; plan.len().max(1) * align];
        for (k, c) in plan.iter().enumerate() {
            let u = TauUniforms {
                field_dims: field.dims,
                voxels_per_unit: field.voxels_per_unit,
                lattice,
                factor,
                half_extent: field.half_extent().to_array(),
                slab: c.slab,
                star: stars_box[c.slab as usize].to_array(),
                z0: c.z0,
            };
            bytes[k * align..k * align + 64].copy_from_slice(bytemuck::bytes_of(&u));
        }
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("TauPass::uniforms"),
            size: bytes.len() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ctx.queue.write_buffer(&buffer, 0, &bytes);
        buffer
    }

    fn bind_group(
        &self,
        ctx: &GpuContext,
        uniforms: &wgpu::Buffer,
        kappa: &wgpu::Buffer,
        dust: &GpuDust,
    ) -> wgpu::BindGroup {
        let tau = dust.tau.create_view(&Default::default());
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("TauPass::bind_group"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: uniforms,
                        offset: 0,
                        size: wgpu::BufferSize::new(std::mem::size_of::<TauUniforms>() as u64),
                    }),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: kappa.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&tau),
                },
            ],
        })
    }

    /// Submits chunk `k` of the plan and waits for it.
    fn dispatch(
        &self,
        ctx: &GpuContext,
        bind_group: &wgpu::BindGroup,
        [lx, ly, _]: [u32; 3],
        k: usize,
        chunk: &Chunk,
    ) -> Result<(), RenderError> {
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("TauPass::encoder"),
            });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("TauPass::pass"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            let offset = (k * uniform_stride(ctx)) as u32;
            pass.set_bind_group(0, bind_group, &[offset]);
            pass.dispatch_workgroups(lx.div_ceil(WORKGROUP), ly.div_ceil(WORKGROUP), chunk.slices);
        }
        ctx.submit_and_wait([encoder.finish()])
    }
}

fn uniform_stride(ctx: &GpuContext) -> usize {
    let align = ctx.device.limits().min_uniform_buffer_offset_alignment as usize;
    std::mem::size_of::<TauUniforms>().next_multiple_of(align.max(1))
}

impl GpuDust {
    /// Uploads `field` and computes its stars' optical depths on the GPU ([`TauPass`],
    /// built for this call; a long-lived caller keeps one and calls [`TauPass::compute`]).
    pub fn compute(
        ctx: &GpuContext,
        field: &DustField,
        stars_box: &[Vec3],
        factor: u32,
        progress: &mut dyn FnMut(f32) -> bool,
    ) -> Result<Option<Self>, RenderError> {
        TauPass::new(&ctx.device).compute(ctx, field, stars_box, factor, progress)
    }
}

impl GpuDust {
    /// Reads the atlas back, x fastest, slab after slab (`atlas_size` texels): how tests
    /// compare it with [`TauVolume::compute_coarse`].
    pub fn read_tau(&self, ctx: &GpuContext) -> Result<Vec<f32>, RenderError> {
        let size = self.tau.size();
        let (w, h, d) = (size.width, size.height, size.depth_or_array_layers);
        let row = (4 * w).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("GpuDust::read_tau"),
            size: u64::from(row) * u64::from(h) * u64::from(d),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("GpuDust::read_tau"),
            });
        encoder.copy_texture_to_buffer(
            self.tau.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            size,
        );
        ctx.submit_and_wait([encoder.finish()])?;
        let slice = buffer.slice(..);
        super::target::map_for_reading(ctx, &slice)?;
        let bytes = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Readback(format!("{e:?}")))?;
        let mut out = Vec::with_capacity((w * h * d) as usize);
        for r in bytes.chunks_exact(row as usize) {
            out.extend_from_slice(bytemuck::cast_slice::<u8, f32>(&r[..4 * w as usize]));
        }
        Ok(out)
    }
}
