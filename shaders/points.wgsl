// Deep-sky objects as soft round sprites, sized by their angular radius (never below a
// minimum so that every object stays visible), blended additively like the nebulae.
//
// Keep in sync with `PointsUniforms` and `PointInstance` in src/gpu/points.rs.

struct Points {
    clip_from_view: mat4x4<f32>,
    // width, height in pixels; unused; unused.
    viewport: vec4<f32>,
}

@group(0) @binding(0) var<uniform> points: Points;

struct Instance {
    // xyz: camera-relative position in view space (f32 after the f64 subtraction);
    // w: sprite radius in pixels.
    @location(0) position_radius: vec4<f32>,
    // rgb: colour, a: peak brightness.
    @location(1) colour: vec4<f32>,
}

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
    // The corner of the sprite in units of its radius.
    @location(0) corner: vec2<f32>,
    @location(1) colour: vec4<f32>,
}

const CORNERS: array<vec2<f32>, 6> = array<vec2<f32>, 6>(
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
);

@vertex
fn vs_main(@builtin(vertex_index) index: u32, instance: Instance) -> VertexOutput {
    let corner = CORNERS[index];
    var clip = points.clip_from_view * vec4<f32>(instance.position_radius.xyz, 1.0);
    // Offset in pixels, scaled by w so the sprite keeps its pixel size after the divide.
    let pixels = corner * instance.position_radius.w;
    clip = vec4<f32>(clip.xy + pixels * 2.0 / points.viewport.xy * clip.w, clip.zw);
    var out: VertexOutput;
    out.position = clip;
    out.corner = corner;
    out.colour = instance.colour;
    return out;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    let r2 = dot(in.corner, in.corner);
    if r2 > 1.0 {
        discard;
    }
    // A soft disc: bright core, smooth falloff to zero at the rim.
    let falloff = (1.0 - r2) * (1.0 - r2);
    return vec4<f32>(in.colour.rgb * in.colour.a * falloff, 1.0);
}
