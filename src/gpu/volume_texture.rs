//! Uploading a volume: RGB voxels (read from the file a slab at a time, or already in
//! memory) → an `Rgba8Unorm` 3D texture, streamed in bounded z-slabs so extra host memory
//! stays far under 64 MiB whatever the volume's size, and never two full copies (SPEC §5,
//! thesis 5.2). A mapped file's slabs are expanded straight from the map; a file that
//! shrinks while it streams in fails the upload with its [`VolumeError`] (the map's fault
//! is contained, `crate::volume::mapped`). A volume larger than
//! the device's `max_texture_dimension_3d` or the byte budget is halved per axis with a box
//! filter until it fits. Every level of the mip pyramid ([`crate::volume::mip`]) and each
//! level's occupancy grid for empty-space skipping are built in the same pass.

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use super::RenderError;
use super::binding::{bind_group, uniform_buffer};
use super::context::GpuContext;
use super::volume_renderer::{GpuLevel, GpuVolume, VolumeRenderer};
use crate::raymarch::NebulaUniforms;
use crate::raymarch::gpu_data::OccupiedUniforms;
use crate::volume::VolumeFile;
use crate::volume::format::BYTES_PER_VOXEL;
use crate::volume::mip::{MipBuilder, level_count, level_dims};
use crate::volume::occupancy::{BRICK, OCTANTS, Occupancy, OccupancyBuilder};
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
    /// Read slab by slab from the file's map (or with positioned reads).
    File(&'a VolumeFile),
}

/// GPU bytes of one level of `dims` (RGBA8 texture + 8 leaps per occupancy brick).
pub fn gpu_bytes(dims: [u32; 3]) -> u64 {
    let voxels = dims.iter().map(|&d| d as u64).product::<u64>();
    let bricks = dims
        .iter()
        .map(|&d| d.div_ceil(BRICK) as u64)
        .product::<u64>();
    voxels * 4 + bricks * OCTANTS as u64
}

/// GPU bytes of a volume whose level 0 has `dims`: every level of its mip pyramid (about
/// 8/7 of level 0).
pub fn volume_bytes(dims: [u32; 3]) -> u64 {
    (0..level_count(dims))
        .map(|k| gpu_bytes(level_dims(dims, k)))
        .sum()
}

/// The power-of-two reduction that makes `dims` fit both limits (the budget holding every
/// level), and the level-0 dims it gives.
pub fn fit(dims: [u32; 3], max_dim: u32, budget_bytes: u64) -> (u32, [u32; 3]) {
    let mut factor = 1u32;
    loop {
        let out = dims.map(|d| d.div_ceil(factor));
        let fits = out.iter().all(|&d| d <= max_dim.max(1)) && volume_bytes(out) <= budget_bytes;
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
    /// Coarse levels already resident (coarse first): the upload builds only the finer
    /// ones and the volume shares these (ignored when level 0 has to be halved to fit).
    pub coarse: Option<Coarse<'a>>,
}

/// The coarse levels of a volume uploaded before the rest, with the uniform buffer they
/// were built with (see [`GpuLevel::upload`]).
#[derive(Clone, Copy, Debug)]
pub struct Coarse<'a> {
    pub uniforms: &'a wgpu::Buffer,
    /// Consecutive levels down to the coarsest.
    pub levels: &'a [GpuLevel],
}

impl Coarse<'_> {
    /// The finest level it holds (the upload builds the levels above it).
    fn first_level(&self) -> Option<u32> {
        self.levels.iter().map(|l| l.level).min()
    }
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
            coarse: None,
        }
    }
}

/// A level being written: its voxel texture and its occupancy so far.
struct LevelTarget {
    level: u32,
    dims: [u32; 3],
    texture: wgpu::Texture,
    occupancy: OccupancyBuilder,
}

impl LevelTarget {
    fn new(ctx: &GpuContext, level: u32, dims: [u32; 3]) -> Self {
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("VolumeRenderer::volume_texture"),
            size: extent(dims),
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        Self {
            level,
            dims,
            texture,
            occupancy: OccupancyBuilder::new(dims),
        }
    }

    /// Writes RGBA slices `z0..` (as many as `rgba` holds) into the texture.
    fn write(&self, ctx: &GpuContext, z0: u32, rgba: &[u8]) {
        let [w, h, _] = self.dims;
        let depth = (rgba.len() / (w as usize * h as usize * 4)) as u32;
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.texture,
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: 0, z: z0 },
                aspect: wgpu::TextureAspect::All,
            },
            rgba,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 4),
                rows_per_image: Some(h),
            },
            extent([w, h, depth]),
        );
    }

    fn finish(
        self,
        ctx: &GpuContext,
        renderer: &VolumeRenderer,
        uniforms: &wgpu::Buffer,
    ) -> GpuLevel {
        let occupancy = self.occupancy.finish();
        GpuLevel::from_parts(
            ctx,
            renderer,
            uniforms,
            self.level,
            self.dims,
            self.texture,
            &occupancy,
        )
    }
}

fn extent([w, h, d]: [u32; 3]) -> wgpu::Extent3d {
    wgpu::Extent3d {
        width: w,
        height: h,
        depth_or_array_layers: d,
    }
}

/// Level 0's slabs, read (or taken from memory) and expanded to RGBA or box-filtered.
struct Slabs<'a> {
    voxels: Voxels<'a>,
    source_dims: [u32; 3],
    dims: [u32; 3],
    factor: u32,
    reducer: Option<BoxReducer>,
    /// The file's bytes for one slab where it is read rather than mapped, reused (empty
    /// for voxels in memory and for a mapped file).
    source: Vec<u8>,
}

impl Slabs<'_> {
    /// Level-0 slices per slab: at most [`SLAB_BYTES`] of RGBA and [`SOURCE_SLAB_BYTES`] of
    /// source (a halved volume reads `factor` source slices per output slice).
    fn slices_per_slab(&self) -> u32 {
        let slice_rgba = self.dims[0] as usize * self.dims[1] as usize * 4;
        let source_slice =
            self.source_dims[0] as usize * self.source_dims[1] as usize * BYTES_PER_VOXEL;
        (SLAB_BYTES / slice_rgba.max(1))
            .min(SOURCE_SLAB_BYTES / (source_slice * self.factor as usize).max(1))
            .clamp(1, self.dims[2] as usize) as u32
    }

    /// Fills `slab` with level-0 slices `z0..z1` as RGBA and returns each slice's occupancy
    /// plane (slices are expanded and reduced in parallel; the planes fold in order).
    fn fill(
        &mut self,
        z0: u32,
        z1: u32,
        slab: &mut Vec<u8>,
        occupancy: &OccupancyBuilder,
    ) -> Result<Vec<Vec<u8>>, RenderError> {
        let [w, h, _] = self.dims;
        let slice_rgba = w as usize * h as usize * 4;
        let source_slice =
            self.source_dims[0] as usize * self.source_dims[1] as usize * BYTES_PER_VOXEL;
        slab.resize((z1 - z0) as usize * slice_rgba, 0);
        // Source slices z0·factor .. z1·factor (the last block may be short).
        let first = z0 * self.factor;
        let last = (z1 * self.factor).min(self.source_dims[2]);
        let reducer = self.reducer.as_ref();
        let mut expand = |voxels: &[u8]| -> Vec<Vec<u8>> {
            match reducer {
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
            }
        };
        Ok(match self.voxels {
            Voxels::Memory(all) => {
                expand(&all[first as usize * source_slice..last as usize * source_slice])
            }
            // Straight from the map (or the read buffer where the file is not mapped).
            Voxels::File(file) => file.with_slices(first, last, &mut self.source, expand)?,
        })
    }
}

fn warn_halved(label: &str, dims: [u32; 3], out: [u32; 3], factor: u32, max_dim: u32, budget: u64) {
    log::warn!(
        "{label}: volume {}x{}x{} exceeds the device limit ({max_dim} per axis) or the budget ({} MiB); halved {}x to {}x{}x{}",
        dims[0],
        dims[1],
        dims[2],
        budget >> 20,
        factor.trailing_zeros(),
        out[0],
        out[1],
        out[2]
    );
}

impl GpuVolume {
    /// The uniform buffer a volume's levels share (one draw a frame writes it).
    pub fn new_uniforms(ctx: &GpuContext) -> wgpu::Buffer {
        uniform_buffer::<NebulaUniforms>(&ctx.device, "VolumeRenderer::nebula_uniforms")
    }

    /// Uploads a volume with its whole mip pyramid in one pass over its voxels, halving
    /// level 0 as needed to fit the device's 3D limit and the budget. Level 0 streams in
    /// slabs; the coarser levels stream from a [`MipBuilder`] fed level 0's slices, so the
    /// extra host memory is one slab plus one partial slice per level.
    /// Returns `Ok(None)` when `cancel` was set before it finished; a GPU error on the way
    /// is the upload's `Err` ([`GpuContext::scoped`]).
    pub fn upload(
        ctx: &GpuContext,
        renderer: &VolumeRenderer,
        job: Upload<'_>,
    ) -> Result<Option<Self>, RenderError> {
        let during = format!("uploading the volume {}", job.label);
        ctx.scoped(&during, || Self::upload_unscoped(ctx, renderer, job))
    }

    fn upload_unscoped(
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
            coarse,
        } = job;
        let max_dim = ctx.max_texture_dimension_3d();
        let (factor, out_dims) = fit(dims, max_dim, budget_bytes);
        if factor > 1 {
            warn_halved(label, dims, out_dims, factor, max_dim, budget_bytes);
        }
        // Levels from `built` down are the coarse ones already resident, if any.
        let coarse = coarse.filter(|_| factor == 1);
        let built = coarse
            .and_then(|c| c.first_level())
            .unwrap_or_else(|| level_count(out_dims));
        let mut targets: Vec<LevelTarget> = (0..built)
            .map(|k| LevelTarget::new(ctx, k, level_dims(out_dims, k)))
            .collect();
        let mut mip = MipBuilder::new(out_dims, built);
        let mut slabs = Slabs {
            voxels,
            source_dims: dims,
            dims: out_dims,
            factor,
            reducer: (factor > 1).then(|| BoxReducer::new(dims, factor)),
            source: Vec::new(),
        };
        let per_slab = slabs.slices_per_slab();
        let slice_rgba = out_dims[0] as usize * out_dims[1] as usize * 4;
        let mut slab: Vec<u8> = Vec::with_capacity(per_slab as usize * slice_rgba);
        let d = out_dims[2];
        let mut z0 = 0u32;
        while z0 < d {
            if cancel.load(Ordering::Relaxed) {
                return Ok(None);
            }
            let z1 = (z0 + per_slab).min(d);
            let planes = slabs.fill(z0, z1, &mut slab, &targets[0].occupancy)?;
            for (z, plane) in (z0..z1).zip(&planes) {
                targets[0].occupancy.add_plane(z, plane);
            }
            targets[0].write(ctx, z0, &slab);
            for (z, slice) in (z0..z1).zip(slab.chunks_exact(slice_rgba)) {
                mip.add_slice(z, slice, 4, |k, kz, rgba| {
                    let t = &mut targets[k as usize];
                    t.occupancy.add_slice(kz, rgba, 4);
                    t.write(ctx, kz, rgba);
                });
            }
            // Wait, so wgpu's staging copy of this slab is freed before the next.
            ctx.submit_and_wait([])?;
            z0 = z1;
            progress(z0 as f32 / d as f32);
        }
        debug_assert!(mip.is_complete());
        let uniforms = coarse.map_or_else(|| Self::new_uniforms(ctx), |c| c.uniforms.clone());
        let levels = targets
            .into_iter()
            .map(|t| t.finish(ctx, renderer, &uniforms))
            .chain(coarse.into_iter().flat_map(|c| c.levels.iter().cloned()))
            .collect();
        Ok(Some(Self::assemble(
            out_dims, dims, factor, uniforms, levels,
        )))
    }
}

impl GpuLevel {
    /// Uploads level `level` from its RGB voxels in memory (x fastest, `dims`), in slabs of
    /// at most [`SLAB_BYTES`], for a volume whose levels share `uniforms`
    /// ([`GpuVolume::new_uniforms`]); [`GpuVolume::assemble`] puts levels together.
    pub fn upload(
        ctx: &GpuContext,
        renderer: &VolumeRenderer,
        uniforms: &wgpu::Buffer,
        level: u32,
        dims: [u32; 3],
        rgb: &[u8],
    ) -> Result<Self, RenderError> {
        let slice = dims[0] as usize * dims[1] as usize;
        assert_eq!(
            rgb.len(),
            slice * 3 * dims[2] as usize,
            "voxel count does not match the dimensions"
        );
        let mut target = LevelTarget::new(ctx, level, dims);
        let per_slab = (SLAB_BYTES / (slice * 4).max(1)).max(1);
        let mut slab = Vec::with_capacity(per_slab * slice * 4);
        for (i, chunk) in rgb.chunks(per_slab * slice * 3).enumerate() {
            let z0 = (i * per_slab) as u32;
            slab.clear();
            slab.extend(chunk.chunks_exact(3).flat_map(|s| [s[0], s[1], s[2], 255]));
            for (z, data) in (z0..).zip(slab.chunks_exact(slice * 4)) {
                target.occupancy.add_slice(z, data, 4);
            }
            target.write(ctx, z0, &slab);
            ctx.submit_and_wait([])?;
        }
        Ok(target.finish(ctx, renderer, uniforms))
    }

    fn from_parts(
        ctx: &GpuContext,
        renderer: &VolumeRenderer,
        uniforms: &wgpu::Buffer,
        level: u32,
        dims: [u32; 3],
        texture: wgpu::Texture,
        occupancy: &Occupancy,
    ) -> Self {
        let [bx, by, _] = occupancy.bricks;
        let occ = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("VolumeRenderer::occupancy_texture"),
            size: extent(occupancy.bricks),
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            // A brick's 8 leaps, octant o in byte o % 4 of word o / 4 (little-endian).
            format: wgpu::TextureFormat::Rg32Uint,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        ctx.queue.write_texture(
            occ.as_image_copy(),
            bytemuck::cast_slice(&occupancy.leap),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(bx * OCTANTS as u32),
                rows_per_image: Some(by),
            },
            extent(occupancy.bricks),
        );
        let occupied =
            uniform_buffer::<OccupiedUniforms>(&ctx.device, "VolumeRenderer::occupied_box");
        ctx.queue.write_buffer(
            &occupied,
            0,
            bytemuck::bytes_of(&OccupiedUniforms::new(occupancy)),
        );
        let volume_view = texture.create_view(&Default::default());
        let occ_view = occ.create_view(&Default::default());
        let bind_group = bind_group(
            &ctx.device,
            "VolumeRenderer::nebula_bind_group",
            renderer.bind_group_layout(),
            &[
                uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(&volume_view),
                wgpu::BindingResource::TextureView(&occ_view),
                occupied.as_entire_binding(),
            ],
        );
        Self {
            level,
            dims,
            texture,
            occupancy: occ,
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
    fn levels_add_about_a_seventh() {
        let (full, all) = (gpu_bytes([256; 3]), volume_bytes([256; 3]));
        assert!(
            all > full && all * 7 < full * 8 + full / 50,
            "{all} vs {full}"
        );
    }

    #[test]
    fn fit_halves_until_it_fits() {
        assert_eq!(fit([256, 64, 16], 2048, u64::MAX), (1, [256, 64, 16]));
        assert_eq!(fit([300, 10, 10], 128, u64::MAX), (4, [75, 3, 3]));
        // 64³·4 = 1 MiB; a 300 KiB budget needs 32³ (128 KiB + bricks + levels).
        assert_eq!(fit([64, 64, 64], 2048, 300 << 10), (2, [32, 32, 32]));
        // The budget holds every level, not level 0 alone.
        assert_eq!(fit([64, 64, 64], 2048, volume_bytes([64; 3])), (1, [64; 3]));
        assert_eq!(fit([64, 64, 64], 2048, gpu_bytes([64; 3])), (2, [32; 3]));
        assert_eq!(fit([5, 5, 5], 2048, 0), (8, [1, 1, 1]));
    }
}
