//! Deep-sky objects as sprites (`shaders/points.wgsl`): every catalog object in the view
//! frustum without a resident volume, sized by its angular radius, coloured by type. The
//! CPU subtracts the camera position in `f64` and hands the GPU view-space `f32`.
//!
//! A sprite is an object seen from outside. As the camera comes within
//! [`FADE_START_RADII`] of an object's centre its sprite fades out, and inside the object's
//! radius it has none: from inside the Milky Way's catalog entry (the Sun is 27,720 ly
//! from its centre, well inside its 50,000 ly radius) a disc of [`MAX_RADIUS_PX`] used to
//! hang towards Sagittarius whenever the glow that replaces it was off (`--no-galaxy`).

use glam::DVec3;

use super::quads::QuadPass;
use crate::view::Camera;

/// Sprites never shrink below this radius in pixels, so distant objects stay visible.
pub const MIN_RADIUS_PX: f32 = 1.5;
/// Nor grow beyond this: a galaxy filling the view is not drawn as a giant disc.
pub const MAX_RADIUS_PX: f32 = 64.0;
/// A sprite is whole beyond this many radii from its object's centre, and fades to nothing
/// at one radius (a smoothstep in the distance): the camera flying into an object does not
/// see a full-strength disc vanish at once.
pub const FADE_START_RADII: f64 = 2.0;

/// How much of a sprite shows with the camera `distance_ly` from the centre of an object
/// of `radius_ly`: 1 from [`FADE_START_RADII`] radii out, 0 at one radius and inside.
pub fn outside_fade(distance_ly: f64, radius_ly: f64) -> f32 {
    if radius_ly.is_nan() || radius_ly <= 0.0 {
        return 1.0;
    }
    let t = ((distance_ly / radius_ly - 1.0) / (FADE_START_RADII - 1.0)).clamp(0.0, 1.0);
    (t * t * (3.0 - 2.0 * t)) as f32
}

/// One sprite. Keep in sync with `Instance` in points.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PointInstance {
    pub position_radius: [f32; 4],
    pub colour: [f32; 4],
}

/// Keep in sync with `Points` in points.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PointsUniforms {
    pub clip_from_view: [[f32; 4]; 4],
    pub viewport: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<PointsUniforms>() == 80);
const _: () = assert!(std::mem::size_of::<PointInstance>() == 32);

/// What a sprite stands for; decides its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    Galaxy,
    Globular,
    OpenCluster,
    Nebula,
}

impl PointKind {
    /// The sprite's full alpha, outside its object: the most light a sprite of this kind
    /// carries.
    pub fn alpha(self) -> f32 {
        self.colour()[3]
    }

    fn colour(self) -> [f32; 4] {
        match self {
            PointKind::Galaxy => [0.75, 0.8, 1.0, 0.55],
            PointKind::Globular => [1.0, 0.9, 0.6, 0.6],
            PointKind::OpenCluster => [0.6, 0.8, 1.0, 0.45],
            PointKind::Nebula => [1.0, 0.55, 0.75, 0.8],
        }
    }
}

/// The sprite of an object at `pos_ly` with `radius_ly` seen by `camera` on a viewport of
/// `height_px` pixels, its alpha faded by [`outside_fade`]; `None` when it is behind the
/// camera or the camera is inside the object.
pub fn sprite(
    camera: &Camera,
    height_px: u32,
    pos_ly: DVec3,
    radius_ly: f64,
    kind: PointKind,
) -> Option<PointInstance> {
    let rel = camera.view_from_world(pos_ly);
    let depth = -rel.z;
    let fade = outside_fade(rel.length(), radius_ly);
    if depth <= 0.0 || fade <= 0.0 {
        return None;
    }
    let focal_px = camera.projection([1, height_px]).focal_px();
    let radius_px = (radius_ly / depth * focal_px) as f32;
    // Scale far positions down along the view ray: the projection is unchanged and f32 keeps
    // its precision (a galaxy 2e9 ly away is drawn at depth 1).
    let rel_unit = rel / depth;
    Some(PointInstance {
        position_radius: [
            rel_unit.x as f32,
            rel_unit.y as f32,
            rel_unit.z as f32,
            radius_px.clamp(MIN_RADIUS_PX, MAX_RADIUS_PX),
        ],
        colour: {
            let [r, g, b, a] = kind.colour();
            [r, g, b, a * fade]
        },
    })
}

/// The sprite pass: its pipeline (built on first use), uniforms and instance buffer.
#[derive(Debug)]
pub struct PointRenderer {
    pass: QuadPass,
}

pub const SHADER_SOURCE: &str = include_str!("../../shaders/points.wgsl");

const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4];

/// One [`PointInstance`] per instance.
const INSTANCE_LAYOUT: [Option<wgpu::VertexBufferLayout<'static>>; 1] =
    [Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<PointInstance>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &INSTANCE_ATTRIBUTES,
    })];

impl PointRenderer {
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            pass: QuadPass::new::<PointsUniforms>(
                device,
                ["PointRenderer", "PointRenderer::pipeline"],
                SHADER_SOURCE,
                &INSTANCE_LAYOUT,
            ),
        }
    }

    /// Uploads this frame's sprites; returns how many to draw.
    pub fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        camera: &Camera,
        size: [u32; 2],
        sprites: &[PointInstance],
    ) -> u32 {
        if sprites.is_empty() {
            return 0;
        }
        // Every sprite sits at depth 1 (see `sprite`), far beyond this near plane.
        let clip_from_view = camera.projection(size).clip_from_view(1e-9);
        let u = PointsUniforms {
            clip_from_view: clip_from_view.as_mat4().to_cols_array_2d(),
            viewport: [size[0] as f32, size[1] as f32, 0.0, 0.0],
        };
        self.pass.prepare(device, queue, &u, sprites)
    }

    pub fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        count: u32,
    ) {
        self.pass.draw(device, pass, format, count);
    }

    pub fn pipelines_built(&self) -> usize {
        self.pass.pipelines_built()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera_at_origin_looking_down_z() -> Camera {
        Camera::look_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 45f64.to_radians())
    }

    #[test]
    fn a_sprite_fades_from_two_radii_to_none_inside_its_object() {
        assert_eq!(outside_fade(30.0, 10.0), 1.0);
        assert_eq!(outside_fade(20.0, 10.0), 1.0);
        // Half-way between one radius and two, the smoothstep is one half.
        assert!((outside_fade(15.0, 10.0) - 0.5).abs() < 1e-6);
        assert_eq!(outside_fade(10.0, 10.0), 0.0);
        assert_eq!(outside_fade(2.0, 10.0), 0.0);
        // An object without a radius is a point: always seen from outside.
        assert_eq!(outside_fade(1.0, 0.0), 1.0);

        let cam = camera_at_origin_looking_down_z();
        let alpha = PointKind::Galaxy.alpha();
        let at = |d: f64| sprite(&cam, 120, DVec3::new(0.0, 0.0, -d), 10.0, PointKind::Galaxy);
        assert_eq!(at(50.0).expect("outside").colour[3], alpha);
        let half = at(15.0).expect("fading").colour[3];
        assert!((half - 0.5 * alpha).abs() < 1e-6, "{half}");
        assert_eq!(at(9.0), None, "the camera is inside the object");
    }
}
