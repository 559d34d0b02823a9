// Stars as points of light: one screen-aligned quad per star, a smooth core and, for
// saturated stars, a glare, added in the frame's linear bytes like every emitter (SPEC §3).
// The CPU builds each star's look from its magnitude (src/view/starlight/mod.rs,
// Celestia's mapping) and hands over a unit direction in view space (floating origin).
//
// Keep in sync with `StarsUniforms` and `StarInstance` in src/view/starlight/mod.rs; the
// CPU port of this file is src/view/starlight/cpu.rs.

struct Stars {
    clip_from_view: mat4x4<f32>,
    // width, height in pixels; unused; unused.
    viewport: vec4<f32>,
}

@group(0) @binding(0) var<uniform> stars: Stars;

struct Instance {
    // xyz: unit direction to the star in view space; w: core radius in pixels.
    @location(0) direction_core: vec4<f32>,
    // rgb: colour; a: core peak.
    @location(1) colour: vec4<f32>,
    // x: glare peak; y: glare radius in pixels (0: no glare); zw: unused.
    @location(2) glare: vec4<f32>,
}

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
    // The star's centre in pixels from the top left, where the fragment's position lives.
    @location(0) @interpolate(flat) centre_px: vec2<f32>,
    @location(1) @interpolate(flat) colour: vec4<f32>,
    // x: core radius; y: glare peak; z: glare radius; w: unused.
    @location(2) @interpolate(flat) shape: vec4<f32>,
}

const CORNERS: array<vec2<f32>, 6> = array<vec2<f32>, 6>(
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
);

@vertex
fn vs_main(@builtin(vertex_index) index: u32, instance: Instance) -> VertexOutput {
    var out: VertexOutput;
    out.colour = instance.colour;
    out.shape = vec4<f32>(instance.direction_core.w, instance.glare.x, instance.glare.y, 0.0);
    let clip = stars.clip_from_view * vec4<f32>(instance.direction_core.xyz, 1.0);
    let extent = max(instance.direction_core.w, instance.glare.y);
    if clip.w <= 0.0 || extent <= 0.0 {
        // Behind the camera or nothing to draw: a point beyond the far depth, clipped.
        out.position = vec4<f32>(0.0, 0.0, 2.0, 1.0);
        out.centre_px = vec2<f32>(0.0, 0.0);
        return out;
    }
    let ndc = clip.xy / clip.w;
    out.centre_px = vec2<f32>(
        (ndc.x + 1.0) * 0.5 * stars.viewport.x,
        (1.0 - ndc.y) * 0.5 * stars.viewport.y,
    );
    // The quad's half side is `extent` pixels, scaled by w to survive the divide.
    let offset = CORNERS[index] * extent * 2.0 / stars.viewport.xy * clip.w;
    out.position = vec4<f32>(clip.xy + offset, clip.zw);
    return out;
}

// (1 - (r/R)^2)^2 inside R, 0 from R on: `core_profile` in src/view/starlight/mod.rs.
fn core_profile(r: f32, radius: f32) -> f32 {
    if r >= radius {
        return 0.0;
    }
    let t = r / radius;
    let s = 1.0 - t * t;
    return s * s;
}

// (1 - r/R)^3 inside R, 0 from R on: `glare_profile` in src/view/starlight/mod.rs.
fn glare_profile(r: f32, radius: f32) -> f32 {
    if r >= radius {
        return 0.0;
    }
    let s = 1.0 - r / radius;
    return s * s * s;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    let r = distance(in.position.xy, in.centre_px);
    var light = in.colour.a * core_profile(r, in.shape.x);
    if in.shape.z > 0.0 {
        light += in.shape.y * glare_profile(r, in.shape.z);
    }
    return vec4<f32>(in.colour.rgb * light, 1.0);
}
