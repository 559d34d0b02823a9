//! The raycaster's GPU half: [`VolumeRenderer`] owns the raymarch shader, its bind group
//! layout and the two pipelines (front faces from outside, back faces from inside);
//! [`GpuVolume`] is a resident volume: its per-draw uniform buffer and its mip levels
//! ([`GpuLevel`]), each with its textures and occupied box; a [`Draw`] is one nebula to
//! draw this frame, from one level. The uniforms themselves are built without a device in
//! [`crate::raymarch::gpu_data`]. [`VolumeRenderer::ray_stats`] is the shader's debug
//! output: each pixel's unclamped sum and what its ray's march did ([`RayStats`]), for
//! the tests that show what skipping and early exit save (a dusty draw's through
//! `fs_dusty_stats`, counting the dusty march's steps).

use std::collections::HashMap;
use std::sync::{Mutex, PoisonError};

use super::binding::{frame_texture, texture_entry, uniform_entry};
use super::dust::GpuDust;
use super::dust_march::{DustLighting, DustUniforms};
use super::{FRAME_FORMAT, GpuContext, PipelineSpec, Pipelines, RenderError};
use crate::raymarch::gpu_data::{BOX_VERTICES, FLAG_EARLY_EXIT, FLAG_SKIP_EMPTY, OccupiedUniforms};
use crate::raymarch::{NebulaUniforms, NebulaView, SHADER_SOURCE};
use crate::view::Pass;

/// Owns the raymarch shader, its bind group layout and its pipelines, one per pass, target
/// format, method and savings (the shader's `METHOD`, `SKIP_EMPTY` and `EARLY_EXIT`
/// constants), each created on first use: a scene that never goes inside a nebula never
/// builds the back-face pipeline, and the window's surface format and the screenshot
/// format share everything else.
#[derive(Debug)]
pub struct VolumeRenderer {
    pipelines: Pipelines<PipelineKey>,
    stats: EntryPipelines,
    dusty: EntryPipelines,
    dusty_stats: EntryPipelines,
}

/// `dst·T + src` with the fragment's alpha `1 − T`, on colour and alpha alike: over a frame
/// of alpha 1 the alpha stays 1.
const PREMULTIPLIED_OVER: wgpu::BlendComponent = wgpu::BlendComponent {
    src_factor: wgpu::BlendFactor::One,
    dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
    operation: wgpu::BlendOperation::Add,
};

/// One pixel's record of the shader's `fs_stats`: its unclamped, intensity-scaled sum and
/// the counters of its ray's march, which mean what the CPU reference's
/// [`crate::raymarch::cpu::RayCounts`] fields of the same names mean. Keep in sync with
/// `struct RayStats` in shaders/raymarch.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct RayStats {
    pub sum: [f32; 3],
    /// Field evaluations (fixed step: lattice points; exact: cells integrated).
    pub evaluated: u32,
    /// Of those, the ones where the field (exact: any corner of the cell) is non-zero.
    pub nonzero: u32,
    /// Voxel loads.
    pub loads: u32,
    /// Occupancy lookups.
    pub bricks: u32,
    pub _pad: u32,
}

const _: () = assert!(std::mem::size_of::<RayStats>() == 32);

/// The raymarch pipelines of one more fragment entry point, built on first use, with the
/// frame pipeline's state (`PipelineKey::spec`) and a layout of its own:
/// - `fs_stats` (tests and benches only): the per-pixel storage buffer as group 1, no blend;
/// - `fs_dusty` (issue 28): the dust's group 2, premultiplied-over blending (what is behind
///   a dusty nebula is dimmed by its transmittance). A scene without dust never compiles
///   one, and every emission-only volume draws through `pipelines` as before;
/// - `fs_dusty_stats` (tests and benches only): `fs_dusty`'s march with the per-pixel
///   storage buffer as group 1 beside the dust's group 2, no blend.
#[derive(Debug)]
struct EntryPipelines {
    shader: wgpu::ShaderModule,
    /// The group this entry point adds to the frame's bind group.
    bind_group_layout: wgpu::BindGroupLayout,
    layout: wgpu::PipelineLayout,
    entry_point: &'static str,
    blend: Option<wgpu::BlendState>,
    built: Mutex<HashMap<PipelineKey, wgpu::RenderPipeline>>,
}

impl EntryPipelines {
    fn get(&self, device: &wgpu::Device, key: PipelineKey) -> wgpu::RenderPipeline {
        let mut built = self.built.lock().unwrap_or_else(PoisonError::into_inner);
        built
            .entry(key)
            .or_insert_with(|| {
                let spec = key.spec();
                let options = wgpu::PipelineCompilationOptions {
                    constants: &spec.constants,
                    ..Default::default()
                };
                let label = format!("VolumeRenderer::{}::{:?}", self.entry_point, key.pass);
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(&label),
                    layout: Some(&self.layout),
                    vertex: wgpu::VertexState {
                        module: &self.shader,
                        entry_point: Some("vs_main"),
                        compilation_options: options.clone(),
                        buffers: &[],
                    },
                    primitive: spec.primitive,
                    depth_stencil: None,
                    multisample: wgpu::MultisampleState::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &self.shader,
                        entry_point: Some(self.entry_point),
                        compilation_options: options,
                        targets: &[Some(wgpu::ColorTargetState {
                            format: key.format,
                            blend: self.blend,
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            })
            .clone()
    }

    fn built(&self) -> usize {
        self.built.lock().map_or(0, |p| p.len())
    }
}

/// A bool pipeline constant from one of `flags`' bits.
fn flag(flags: u32, bit: u32) -> f64 {
    if flags & bit != 0 { 1.0 } else { 0.0 }
}

/// What selects a raymarch pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct PipelineKey {
    pass: Pass,
    format: wgpu::TextureFormat,
    /// `NebulaUniforms::method` and `NebulaUniforms::flags` of the draw.
    method: u32,
    flags: u32,
}

impl PipelineKey {
    fn spec(self) -> PipelineSpec<'static> {
        let (label, cull) = match self.pass {
            Pass::Front => ("VolumeRenderer::front_pass", wgpu::Face::Back),
            Pass::Back => ("VolumeRenderer::back_pass", wgpu::Face::Front),
        };
        PipelineSpec {
            label,
            format: self.format,
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                front_face: wgpu::FrontFace::Ccw,
                cull_mode: Some(cull),
                ..Default::default()
            },
            buffers: &[],
            constants: vec![
                ("METHOD", f64::from(self.method)),
                ("SKIP_EMPTY", flag(self.flags, FLAG_SKIP_EMPTY)),
                ("EARLY_EXIT", flag(self.flags, FLAG_EARLY_EXIT)),
            ],
            over: false,
        }
    }
}

impl VolumeRenderer {
    pub fn new(device: &wgpu::Device) -> Self {
        let descriptor = wgpu::ShaderModuleDescriptor {
            label: Some("VolumeRenderer::shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        };
        // SAFETY: see "Runtime checks" in shaders/raymarch.wgsl.
        let shader = unsafe {
            device.create_shader_module_trusted(descriptor, wgpu::ShaderRuntimeChecks::unchecked())
        };
        let d3 = wgpu::TextureViewDimension::D3;
        let entries = [
            uniform_entry::<NebulaUniforms>(0, wgpu::ShaderStages::VERTEX_FRAGMENT),
            texture_entry(1, wgpu::TextureSampleType::Float { filterable: false }, d3),
            texture_entry(2, wgpu::TextureSampleType::Uint, d3),
            uniform_entry::<OccupiedUniforms>(3, wgpu::ShaderStages::FRAGMENT),
        ];
        let pipelines = Pipelines::new(device, "VolumeRenderer", shader.clone(), &entries);
        let stats_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("VolumeRenderer::stats_bind_group_layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: false },
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<RayStats>() as u64),
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("VolumeRenderer::stats_pipeline_layout"),
            bind_group_layouts: &[Some(&pipelines.bind_group_layout), Some(&stats_layout)],
            immediate_size: 0,
        });
        let dust_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("VolumeRenderer::dust_bind_group_layout"),
            entries: &[
                uniform_entry::<DustUniforms>(0, wgpu::ShaderStages::FRAGMENT),
                texture_entry(1, wgpu::TextureSampleType::Float { filterable: false }, d3),
                texture_entry(2, wgpu::TextureSampleType::Float { filterable: false }, d3),
            ],
        });
        let dusty_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("VolumeRenderer::dusty_pipeline_layout"),
            bind_group_layouts: &[Some(&pipelines.bind_group_layout), None, Some(&dust_layout)],
            immediate_size: 0,
        });
        let dusty_stats_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("VolumeRenderer::dusty_stats_pipeline_layout"),
            bind_group_layouts: &[
                Some(&pipelines.bind_group_layout),
                Some(&stats_layout),
                Some(&dust_layout),
            ],
            immediate_size: 0,
        });
        Self {
            pipelines,
            dusty_stats: EntryPipelines {
                shader: shader.clone(),
                // The stats group; the dust's is `dusty`'s.
                bind_group_layout: stats_layout.clone(),
                layout: dusty_stats_layout,
                entry_point: "fs_dusty_stats",
                blend: None,
                built: Mutex::new(HashMap::new()),
            },
            stats: EntryPipelines {
                shader: shader.clone(),
                bind_group_layout: stats_layout,
                layout,
                entry_point: "fs_stats",
                blend: None,
                built: Mutex::new(HashMap::new()),
            },
            dusty: EntryPipelines {
                shader,
                bind_group_layout: dust_layout,
                layout: dusty_layout,
                entry_point: "fs_dusty",
                blend: Some(wgpu::BlendState {
                    color: PREMULTIPLIED_OVER,
                    alpha: PREMULTIPLIED_OVER,
                }),
                built: Mutex::new(HashMap::new()),
            },
        }
    }

    /// The layout of every volume level's bind group.
    pub(crate) fn bind_group_layout(&self) -> &wgpu::BindGroupLayout {
        &self.pipelines.bind_group_layout
    }

    /// How many pipelines exist so far (the "no pipeline the scene does not use" tests).
    pub fn pipelines_built(&self) -> usize {
        self.pipelines.built()
    }

    fn pipeline(&self, device: &wgpu::Device, key: PipelineKey) -> wgpu::RenderPipeline {
        self.pipelines.get(device, key, || key.spec())
    }

    /// Draws `draw` alone through the shader's statistics entry point (`fs_stats`; a dusty
    /// draw, [`Draw::dusty`], through `fs_dusty_stats`) and returns, for each pixel of its
    /// viewport (row-major from the top), the unclamped sum and what its ray's march did
    /// (dusty: evaluated = steps taken, nonzero = those with κ > 0 at a sample, loads as
    /// [`crate::dust::scatter::DustCounts`], bricks 0). A pixel that no fragment covers
    /// stays zero. For tests and benchmarks: the frame path never builds these pipelines.
    pub fn ray_stats(
        &self,
        ctx: &GpuContext,
        draw: &Draw<'_>,
    ) -> Result<Vec<RayStats>, RenderError> {
        let device = &ctx.device;
        let [w, h] = draw.view.uniforms.viewport_px.map(|v| (v as u32).max(1));
        let pixels = u64::from(w) * u64::from(h);
        let bytes = pixels * std::mem::size_of::<RayStats>() as u64;
        let storage = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("VolumeRenderer::stats_buffer"),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("VolumeRenderer::stats_readback"),
            size: bytes,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("VolumeRenderer::stats_bind_group"),
            layout: &self.stats.bind_group_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: storage.as_entire_binding(),
            }],
        });
        let target = frame_texture(
            ctx,
            "VolumeRenderer::stats_target",
            [w, h],
            wgpu::TextureUsages::empty(),
        );
        let view = target.create_view(&Default::default());
        self.prepare(&ctx.queue, std::slice::from_ref(draw));
        let key = PipelineKey {
            pass: draw.view.pass,
            format: FRAME_FORMAT,
            method: draw.view.uniforms.method,
            flags: draw.view.uniforms.flags,
        };
        let dusty = draw.dusty();
        let pipeline = match dusty {
            Some(_) => self.dusty_stats.get(device, key),
            None => self.stats.get(device, key),
        };
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("VolumeRenderer::stats_encoder"),
        });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("VolumeRenderer::stats_pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &draw.level().bind_group, &[]);
            pass.set_bind_group(1, &group, &[]);
            if let Some((dust, lighting)) = dusty {
                let dust_group = lighting.bind_group(device, &self.dusty.bind_group_layout, dust);
                pass.set_bind_group(2, dust_group, &[]);
            }
            pass.draw(0..BOX_VERTICES, 0..1);
        }
        encoder.copy_buffer_to_buffer(&storage, 0, &readback, 0, bytes);
        ctx.queue.submit([encoder.finish()]);
        let err = |e: String| RenderError::Readback(e);
        let slice = readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| err(e.to_string()))?;
        rx.recv()
            .map_err(|e| err(e.to_string()))?
            .map_err(|e| err(e.to_string()))?;
        let stats = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| err(format!("{e:?}")))?;
            bytemuck::cast_slice::<u8, RayStats>(&data).to_vec()
        };
        readback.unmap();
        Ok(stats)
    }

    /// Writes each draw's uniforms; call before the render pass that [`Self::draw`]s them.
    pub fn prepare(&self, queue: &wgpu::Queue, draws: &[Draw<'_>]) {
        for d in draws {
            queue.write_buffer(&d.volume.uniforms, 0, bytemuck::bytes_of(&d.view.uniforms));
        }
    }

    /// Records the draws into `pass`, whose target has `format`. Emission is order
    /// independent: a frame of emission-only volumes draws them as given. A dusty volume
    /// dims what is behind it, so a frame with one draws every volume back to front (the
    /// box centre's depth); a dusty volume draws through the dusty pipelines.
    pub fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        draws: &[Draw<'_>],
    ) {
        let mut order: Vec<&Draw<'_>> = draws.iter().collect();
        if draws.iter().any(|d| d.dusty().is_some()) {
            order.sort_by(|a, b| b.depth().total_cmp(&a.depth()));
        }
        for d in order {
            let key = PipelineKey {
                pass: d.view.pass,
                format,
                method: d.view.uniforms.method,
                flags: d.view.uniforms.flags,
            };
            match d.dusty() {
                Some((dust, lighting)) => {
                    let group = lighting.bind_group(device, &self.dusty.bind_group_layout, dust);
                    pass.set_pipeline(&self.dusty.get(device, key));
                    pass.set_bind_group(2, group, &[]);
                }
                None => pass.set_pipeline(&self.pipeline(device, key)),
            }
            pass.set_bind_group(0, &d.level().bind_group, &[]);
            pass.draw(0..BOX_VERTICES, 0..1);
        }
    }

    /// How many dusty pipelines exist so far.
    pub fn dusty_pipelines_built(&self) -> usize {
        self.dusty.built()
    }
}

/// A resident volume on the GPU: its mip levels and the uniform buffer they share. Each
/// volume owns one uniform buffer because a nebula is drawn at most once per frame, from
/// one level. Every level spans the same box (see [`NebulaView::at_level`]).
#[derive(Clone, Debug)]
pub struct GpuVolume {
    /// Level 0's dimensions.
    pub dims: [u32; 3],
    /// The dimensions of the source file (larger when the volume was halved to fit).
    pub source_dims: [u32; 3],
    /// The box-filter factor applied per axis to fit (1: none; a power of two).
    pub reduction: u32,
    pub uniforms: wgpu::Buffer,
    /// The resident levels, finest first (a volume being loaded coarse first may hold only
    /// its coarse ones).
    pub levels: Vec<GpuLevel>,
    /// GPU bytes held by all its levels (volume + occupancy), and its dust.
    pub bytes: u64,
    /// The dust and its stars' optical depths (issue 28), shared by every level; `None`
    /// for an emission-only volume.
    pub dust: Option<super::dust::GpuDust>,
    /// The stars and optics the dusty march lights `dust` with
    /// ([`GpuVolume::set_lighting`]); a volume with dust but no lighting, or whose κ is 0
    /// everywhere, draws emission-only.
    pub lighting: Option<DustLighting>,
}

/// One mip level of a [`GpuVolume`]: its voxel and occupancy textures, its occupied box and
/// the bind group that draws it with the volume's uniform buffer. Cloning shares the
/// resources (wgpu handles), so a volume assembled from levels uploaded earlier holds no
/// second copy of any of them.
#[derive(Clone, Debug)]
pub struct GpuLevel {
    /// 0 is full resolution; level k has `volume::mip::level_dims(dims, k)` voxels.
    pub level: u32,
    pub dims: [u32; 3],
    pub texture: wgpu::Texture,
    pub occupancy: wgpu::Texture,
    /// The occupied bricks' box (`OccupiedUniforms`), written once at upload.
    pub occupied: wgpu::Buffer,
    pub bind_group: wgpu::BindGroup,
    /// GPU bytes held (volume + occupancy).
    pub bytes: u64,
}

impl GpuVolume {
    /// A volume of `levels` (built with `uniforms`, see [`GpuLevel::upload`]), level 0
    /// having `dims`. Sorts them finest first.
    pub fn assemble(
        dims: [u32; 3],
        source_dims: [u32; 3],
        reduction: u32,
        uniforms: wgpu::Buffer,
        mut levels: Vec<GpuLevel>,
    ) -> Self {
        levels.sort_by_key(|l| l.level);
        Self {
            dims,
            source_dims,
            reduction,
            uniforms,
            bytes: levels.iter().map(|l| l.bytes).sum(),
            levels,
            dust: None,
            lighting: None,
        }
    }

    /// Gives the volume its dust's lighting (built for the dust it holds).
    pub fn set_lighting(&mut self, lighting: DustLighting) {
        self.lighting = Some(lighting);
    }

    /// Gives the volume its dust (replacing any it had), counting its bytes.
    pub fn set_dust(&mut self, dust: super::dust::GpuDust) {
        if let Some(old) = self.dust.take() {
            self.bytes -= old.bytes();
        }
        self.bytes += dust.bytes();
        self.dust = Some(dust);
    }

    /// The resident level nearest to `want`, a finer one before a coarser one at the same
    /// distance (a volume has at least one level).
    pub fn nearest_level(&self, want: u32) -> &GpuLevel {
        self.levels
            .iter()
            .min_by_key(|l| (l.level.abs_diff(want), l.level))
            .expect("a volume has at least one level")
    }

    /// The finest resident level.
    pub fn finest(&self) -> &GpuLevel {
        &self.levels[0]
    }
}

/// One nebula to draw this frame: `volume`'s level `view.level`, which must be resident.
#[derive(Clone, Copy, Debug)]
pub struct Draw<'a> {
    pub volume: &'a GpuVolume,
    pub view: NebulaView,
}

impl Draw<'_> {
    /// The dust and lighting the dusty march reads, when the volume has both and some κ is
    /// above 0.
    pub fn dusty(&self) -> Option<(&GpuDust, &DustLighting)> {
        let dust = self.volume.dust.as_ref()?;
        let lighting = self.volume.lighting.as_ref()?;
        let u = &lighting.uniforms;
        let any_dust = (0..3).all(|a| u.occupied_lo[a] <= u.occupied_hi[a]);
        any_dust.then_some((dust, lighting))
    }

    /// The box centre's depth in front of the camera (clip w), for back-to-front order.
    fn depth(&self) -> f32 {
        let c = glam::Mat4::from_cols_array_2d(&self.view.uniforms.clip_from_box);
        c.w_axis.w
    }

    /// The level this draw samples.
    pub fn level(&self) -> &GpuLevel {
        let want = self.view.level;
        self.volume
            .levels
            .iter()
            .find(|l| l.level == want)
            .unwrap_or_else(|| panic!("level {want} of the volume is not resident"))
    }
}
