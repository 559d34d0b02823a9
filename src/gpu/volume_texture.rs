//! Uploading a volume: RGB voxels (read from the file a slab at a time, or already in
//! memory) → an `Rgba8Unorm` 3D texture, streamed in bounded z-slabs so extra host memory
//! stays far under 64 MiB whatever the volume's size, and never two full copies (SPEC §5,
//! thesis 5.2). A file that shrinks while it streams in fails the upload with its
//! [`VolumeError`]; nothing is mapped, so nothing can fault. A volume larger than
//! the device's `max_texture_dimension_3d` or the byte budget is halved per axis with a box
//! filter until it fits. The occupancy grid for empty-space skipping is built in the same
//! pass.

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use super::RenderError;
use super::context::GpuContext;
use super::volume_renderer::{GpuVolume, VolumeRenderer};
use crate::raymarch::NebulaUniforms;
use crate::raymarch::gpu_data::OccupiedUniforms;
use crate::volume::VolumeFile;
use crate::volume::format::BYTES_PER_VOXEL;
use crate::volume::occupancy::{BRICK, Occupancy, OccupancyBuilder};
use crate::volume::reduce::BoxReducer;

/// Upper bound on the RGBA bytes of one slab (plus as much again inside wgpu's staging).
pub const SLAB_BYTES: usize = 8 << 20;

/// Upper bound on the RGB source bytes read from a file for one slab (a halved volume reads
/// `factor` source slices per output slice), unless a single output slice needs more.
pub const SOURCE_SLAB_BYTES: usize = 16 << 20;

/// Where an upload's RGB voxels (x fastest) come from.
#[derive(Clone, Copy, Debug)]
pub enum Voxels<'a> {
    /// Already in memory (tests and benchmarks that build a volume in memory).
    Memory(&'a [u8]),
    /// Read slab by slab with positioned reads.
    File(&'a VolumeFile),
}

/// GPU bytes of a volume of `dims` (RGBA8 texture + occupancy bricks).
pub fn gpu_bytes(dims: [u32; 3]) -> u64 {
    let voxels = dims.iter().map(|&d| d as u64).product::<u64>();
    let bricks = dims
        .iter()
        .map(|&d| d.div_ceil(BRICK) as u64)
        .product::<u64>();
    voxels * 4 + bricks
}

/// The power-of-two reduction that makes `dims` fit both limits, and the dims it gives.
pub fn fit(dims: [u32; 3], max_dim: u32, budget_bytes: u64) -> (u32, [u32; 3]) {
    let mut factor = 1u32;
    loop {
        let out = dims.map(|d| d.div_ceil(factor));
        let fits = out.iter().all(|&d| d <= max_dim.max(1)) && gpu_bytes(out) <= budget_bytes;
        if fits || out == [1, 1, 1] {
            return (factor, out);
        }
        factor *= 2;
    }
}

/// What an upload reports while it runs (fraction done, 0–1).
pub type Progress<'a> = &'a (dyn Fn(f32) + Sync);

/// One volume to upload.
pub struct Upload<'a> {
    /// Names the volume in warnings.
    pub label: &'a str,
    pub dims: [u32; 3],
    pub voxels: Voxels<'a>,
    /// The most GPU bytes it may take; larger volumes are halved until they fit.
    pub budget_bytes: u64,
    pub progress: Progress<'a>,
    /// Checked between slabs.
    pub cancel: &'a AtomicBool,
}

impl std::fmt::Debug for Upload<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Upload")
            .field("label", &self.label)
            .field("dims", &self.dims)
            .finish_non_exhaustive()
    }
}

impl<'a> Upload<'a> {
    /// An upload of voxels in memory with no budget limit, no progress report and no
    /// cancellation.
    pub fn new(label: &'a str, dims: [u32; 3], voxels: &'a [u8]) -> Self {
        Self::of(label, dims, Voxels::Memory(voxels))
    }

    /// The same for a volume file, read a slab at a time.
    pub fn from_file(label: &'a str, file: &'a VolumeFile) -> Self {
        Self::of(label, file.dims(), Voxels::File(file))
    }

    fn of(label: &'a str, dims: [u32; 3], voxels: Voxels<'a>) -> Self {
        static NEVER: AtomicBool = AtomicBool::new(false);
        Self {
            label,
            dims,
            voxels,
            budget_bytes: u64::MAX,
            progress: &|_| {},
            cancel: &NEVER,
        }
    }
}

impl GpuVolume {
    /// Uploads a volume, halving as needed to fit the device's 3D limit and the budget.
    /// Returns `Ok(None)` when `cancel` was set before it finished.
    pub fn upload(
        ctx: &GpuContext,
        renderer: &VolumeRenderer,
        job: Upload<'_>,
    ) -> Result<Option<Self>, RenderError> {
        let Upload {
            label,
            dims,
            voxels,
            budget_bytes,
            progress,
            cancel,
        } = job;
        let (factor, out_dims) = fit(dims, ctx.max_texture_dimension_3d(), budget_bytes);
        if factor > 1 {
            log::warn!(
                "{label}: volume {}x{}x{} exceeds the device limit ({} per axis) or the budget ({} MiB); halved {}x to {}x{}x{}",
                dims[0],
                dims[1],
                dims[2],
                ctx.max_texture_dimension_3d(),
                budget_bytes >> 20,
                factor.trailing_zeros(),
                out_dims[0],
                out_dims[1],
                out_dims[2]
            );
        }
        let [w, h, d] = out_dims;
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("VolumeRenderer::volume_texture"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: d,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });

        let slice_rgba = w as usize * h as usize * 4;
        // Source bytes behind one output slice: `factor` source slices when halving.
        let source_slice = dims[0] as usize * dims[1] as usize * BYTES_PER_VOXEL;
        let source_per_out = source_slice * factor as usize;
        let slices_per_slab = (SLAB_BYTES / slice_rgba.max(1))
            .min(SOURCE_SLAB_BYTES / source_per_out.max(1))
            .clamp(1, d as usize) as u32;
        let mut slab: Vec<u8> = Vec::with_capacity(slices_per_slab as usize * slice_rgba);
        // The file's bytes for one slab, reused (empty for voxels in memory).
        let mut source: Vec<u8> = Vec::new();
        let mut occupancy = OccupancyBuilder::new(out_dims);
        let reducer = (factor > 1).then(|| BoxReducer::new(dims, factor));
        let mut z0 = 0u32;
        while z0 < d {
            if cancel.load(Ordering::Relaxed) {
                return Ok(None);
            }
            let z1 = (z0 + slices_per_slab).min(d);
            slab.resize((z1 - z0) as usize * slice_rgba, 0);
            // Source slices z0·factor .. z1·factor (the last block may be short).
            let first = z0 * factor;
            let last = (z1 * factor).min(dims[2]);
            let voxels: &[u8] = match voxels {
                Voxels::Memory(all) => {
                    &all[first as usize * source_slice..last as usize * source_slice]
                }
                Voxels::File(file) => {
                    file.read_slices(first, last, &mut source)?;
                    &source
                }
            };
            // Each slice of the slab is expanded to RGBA (or box-filtered) and reduced to its
            // occupancy plane on its own, in parallel; the planes are folded in order.
            let planes: Vec<Vec<u8>> = match reducer.as_ref() {
                None => {
                    let n = w as usize * h as usize * 3;
                    slab.par_chunks_mut(slice_rgba)
                        .zip(z0..z1)
                        .map(|(dst, z)| {
                            let k = (z - z0) as usize;
                            let src = &voxels[k * n..(k + 1) * n];
                            for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(3)) {
                                d.copy_from_slice(&[s[0], s[1], s[2], 255]);
                            }
                            occupancy.plane(dst, 4)
                        })
                        .collect()
                }
                Some(r) => slab
                    .par_chunks_mut(slice_rgba)
                    .zip(z0..z1)
                    .map(|(dst, z)| {
                        r.reduce_slice(voxels, first, z, dst);
                        occupancy.plane(dst, 4)
                    })
                    .collect(),
            };
            for (z, plane) in (z0..z1).zip(&planes) {
                occupancy.add_plane(z, plane);
            }
            ctx.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: 0, z: z0 },
                    aspect: wgpu::TextureAspect::All,
                },
                &slab,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(w * 4),
                    rows_per_image: Some(h),
                },
                wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: z1 - z0,
                },
            );
            // Submit and wait so wgpu's staging copy of this slab is freed before the next.
            ctx.queue.submit([]);
            ctx.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| RenderError::Device(e.to_string()))?;
            z0 = z1;
            progress(z0 as f32 / d as f32);
        }
        let occupancy = occupancy.finish();
        let mut volume = Self::from_parts(ctx, renderer, dims, out_dims, texture, &occupancy);
        volume.reduction = factor;
        Ok(Some(volume))
    }

    fn from_parts(
        ctx: &GpuContext,
        renderer: &VolumeRenderer,
        source_dims: [u32; 3],
        dims: [u32; 3],
        texture: wgpu::Texture,
        occupancy: &Occupancy,
    ) -> Self {
        let [bx, by, bz] = occupancy.bricks;
        let size = wgpu::Extent3d {
            width: bx,
            height: by,
            depth_or_array_layers: bz,
        };
        let occ = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("VolumeRenderer::occupancy_texture"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: wgpu::TextureFormat::R8Uint,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        ctx.queue.write_texture(
            occ.as_image_copy(),
            &occupancy.data,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(bx),
                rows_per_image: Some(by),
            },
            size,
        );
        let uniforms = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("VolumeRenderer::nebula_uniforms"),
            size: std::mem::size_of::<NebulaUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let occupied = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("VolumeRenderer::occupied_box"),
            size: std::mem::size_of::<OccupiedUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ctx.queue.write_buffer(
            &occupied,
            0,
            bytemuck::bytes_of(&OccupiedUniforms::new(occupancy)),
        );
        let volume_view = texture.create_view(&Default::default());
        let occ_view = occ.create_view(&Default::default());
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("VolumeRenderer::nebula_bind_group"),
            layout: &renderer.bind_group_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&volume_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&occ_view),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: occupied.as_entire_binding(),
                },
            ],
        });
        Self {
            dims,
            source_dims,
            reduction: 1,
            texture,
            occupancy: occ,
            uniforms,
            occupied,
            bind_group,
            bytes: gpu_bytes(dims),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_halves_until_it_fits() {
        assert_eq!(fit([256, 64, 16], 2048, u64::MAX), (1, [256, 64, 16]));
        assert_eq!(fit([300, 10, 10], 128, u64::MAX), (4, [75, 3, 3]));
        // 64³·4 = 1 MiB; a 300 KiB budget needs 32³ (128 KiB + bricks).
        assert_eq!(fit([64, 64, 64], 2048, 300 << 10), (2, [32, 32, 32]));
        assert_eq!(fit([5, 5, 5], 2048, 0), (8, [1, 1, 1]));
    }
}
