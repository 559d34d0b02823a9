//! The raycaster's GPU half: [`VolumeRenderer`] owns the raymarch shader, its bind group
//! layout and the two pipelines (front faces from outside, back faces from inside);
//! [`GpuVolume`] is a resident volume: its per-draw uniform buffer and its mip levels
//! ([`GpuLevel`]), each with its textures and occupied box; a [`Draw`] is one nebula to
//! draw this frame, from one level. The uniforms themselves are built without a device in
//! [`crate::raymarch::gpu_data`].

use super::binding::{texture_entry, uniform_entry};
use super::{PipelineSpec, Pipelines};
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
        Self {
            pipelines: Pipelines::new(device, "VolumeRenderer", shader, &entries),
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
        self.pipelines.get(device, key, || {
            let (label, cull) = match key.pass {
                Pass::Front => ("VolumeRenderer::front_pass", wgpu::Face::Back),
                Pass::Back => ("VolumeRenderer::back_pass", wgpu::Face::Front),
            };
            PipelineSpec {
                label,
                format: key.format,
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: Some(cull),
                    ..Default::default()
                },
                buffers: &[],
                constants: vec![
                    ("METHOD", f64::from(key.method)),
                    ("SKIP_EMPTY", flag(key.flags, FLAG_SKIP_EMPTY)),
                    ("EARLY_EXIT", flag(key.flags, FLAG_EARLY_EXIT)),
                ],
            }
        })
    }

    /// Writes each draw's uniforms; call before the render pass that [`Self::draw`]s them.
    pub fn prepare(&self, queue: &wgpu::Queue, draws: &[Draw<'_>]) {
        for d in draws {
            queue.write_buffer(&d.volume.uniforms, 0, bytemuck::bytes_of(&d.view.uniforms));
        }
    }

    /// Records the draws into `pass`, whose target has `format`. Emission is order
    /// independent: no sorting.
    pub fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        draws: &[Draw<'_>],
    ) {
        for d in draws {
            let key = PipelineKey {
                pass: d.view.pass,
                format,
                method: d.view.uniforms.method,
                flags: d.view.uniforms.flags,
            };
            pass.set_pipeline(&self.pipeline(device, key));
            pass.set_bind_group(0, &d.level().bind_group, &[]);
            pass.draw(0..BOX_VERTICES, 0..1);
        }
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
    /// GPU bytes held by all its levels (volume + occupancy).
    pub bytes: u64,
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
        }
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
