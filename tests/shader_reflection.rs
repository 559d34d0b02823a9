//! Issue 10: the uniform blocks and shared constants of the shaders, read out of the WGSL
//! with naga's reflection and compared with their Rust mirrors: the member names in order,
//! their offsets, the struct sizes and every constant's value. Changing a member or a
//! constant on one side alone fails here, before any image test has to find out.

use std::mem::{offset_of, size_of};

use naga::{Expression, Literal, Module, TypeInner};
use nebulon::dust::scatter;
use nebulon::gpu::dust_march as dm;
use nebulon::gpu::points::{PointInstance, PointsUniforms};
use nebulon::raymarch::gpu_data::{self as gd, NebulaUniforms, OccupiedUniforms};

fn parse(source: &str) -> Module {
    naga::front::wgsl::parse_str(source).unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)))
}

/// (member name, offset) in declaration order, and the struct's size.
fn wgsl_struct(module: &Module, name: &str) -> (Vec<(String, u32)>, u32) {
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name} in the WGSL"))
        .1;
    match &ty.inner {
        TypeInner::Struct { members, span } => (
            members
                .iter()
                .map(|m| (m.name.clone().expect("named member"), m.offset))
                .collect(),
            *span,
        ),
        other => panic!("{name} is not a struct: {other:?}"),
    }
}

#[derive(Debug, PartialEq)]
enum Value {
    U32(u32),
    F32(f32),
}

/// Every scalar constant of the module by name (arrays such as the cube's indices are
/// data, not shared constants).
fn wgsl_constants(module: &Module) -> Vec<(String, Value)> {
    let mut out: Vec<(String, Value)> = module
        .constants
        .iter()
        .filter_map(|(_, c)| {
            let value = match module.global_expressions[c.init] {
                Expression::Literal(Literal::U32(v)) => Value::U32(v),
                Expression::Literal(Literal::F32(v)) => Value::F32(v),
                _ => return None,
            };
            Some((c.name.clone().expect("named constant"), value))
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

macro_rules! rust_offsets {
    ($ty:ty; $($field:ident),* $(,)?) => {
        vec![$((stringify!($field).to_owned(), offset_of!($ty, $field) as u32)),*]
    };
}

#[test]
fn issue_10_nebula_uniforms_match_the_wgsl_struct() {
    let module = parse(nebulon::raymarch::SHADER_SOURCE);
    let (members, size) = wgsl_struct(&module, "Nebula");
    let rust = rust_offsets!(NebulaUniforms;
        clip_from_box, box_from_view, camera_box, voxels_per_unit, half_extent, step,
        viewport_px, tan_half_fov, aspect, dims, max_samples, intensity, method, flags, brick);
    assert_eq!(members, rust, "WGSL `Nebula` against `NebulaUniforms`");
    assert_eq!(size as usize, size_of::<NebulaUniforms>());
}

#[test]
fn issue_13_occupied_box_matches_the_wgsl_struct() {
    let module = parse(nebulon::raymarch::SHADER_SOURCE);
    let (members, size) = wgsl_struct(&module, "Occupied");
    assert_eq!(members, rust_offsets!(OccupiedUniforms; lo, hi));
    assert_eq!(size as usize, size_of::<OccupiedUniforms>());
}

#[test]
fn issue_28_dust_uniforms_match_the_wgsl_structs() {
    let module = parse(nebulon::raymarch::SHADER_SOURCE);
    let (members, size) = wgsl_struct(&module, "Dust");
    let rust = rust_offsets!(dm::DustUniforms;
        stars, dims, star_count, lattice, factor, half_extent, voxels_per_unit, occupied_lo,
        albedo, occupied_hi, anisotropy);
    assert_eq!(members, rust, "WGSL `Dust` against `DustUniforms`");
    assert_eq!(size as usize, size_of::<dm::DustUniforms>());
    let (members, size) = wgsl_struct(&module, "DustStar");
    assert_eq!(
        members,
        rust_offsets!(dm::DustStarUniform; pos_box, _pad0, power, _pad1)
    );
    assert_eq!(size as usize, size_of::<dm::DustStarUniform>());
}

#[test]
fn issue_10_raymarch_constants_match_rust() {
    let module = parse(nebulon::raymarch::SHADER_SOURCE);
    let mut rust = vec![
        ("BIG".to_owned(), Value::F32(gd::BIG)),
        ("BOX_VERTICES".to_owned(), Value::U32(gd::BOX_VERTICES)),
        (
            "FLAG_EARLY_EXIT".to_owned(),
            Value::U32(gd::FLAG_EARLY_EXIT),
        ),
        (
            "FLAG_SKIP_EMPTY".to_owned(),
            Value::U32(gd::FLAG_SKIP_EMPTY),
        ),
        ("METHOD_EXACT".to_owned(), Value::U32(gd::METHOD_EXACT)),
        (
            "METHOD_MIDPOINT".to_owned(),
            Value::U32(gd::METHOD_MIDPOINT),
        ),
        ("METHOD_RIEMANN".to_owned(), Value::U32(gd::METHOD_RIEMANN)),
        (
            "METHOD_RIEMANN_LAST".to_owned(),
            Value::U32(gd::METHOD_RIEMANN_LAST),
        ),
        ("PARALLEL_EPS".to_owned(), Value::F32(gd::PARALLEL_EPS)),
        ("RASTER_INFLATE".to_owned(), Value::F32(gd::RASTER_INFLATE)),
        // The dusty march (issue 28).
        ("DUST_OPAQUE".to_owned(), Value::F32(dm::DUST_OPAQUE)),
        (
            "MAX_DUST_STARS".to_owned(),
            Value::U32(dm::MAX_DUST_STARS as u32),
        ),
        (
            "MAX_DUST_SAMPLES".to_owned(),
            Value::U32(scatter::MAX_DUST_SAMPLES),
        ),
        ("PI".to_owned(), Value::F32(std::f32::consts::PI)),
        ("THIN_STEP".to_owned(), Value::F32(scatter::THIN_STEP)),
        // The dusty `exact` step's rule.
        (
            "GAUSS_HALF_GAP".to_owned(),
            Value::F32(scatter::GAUSS_HALF_GAP),
        ),
        ("SQRT_3".to_owned(), Value::F32(scatter::SQRT_3)),
        (
            "TWO_BY_SQRT_3".to_owned(),
            Value::F32(scatter::TWO_BY_SQRT_3),
        ),
        ("HALF_SQRT_3".to_owned(), Value::F32(scatter::HALF_SQRT_3)),
        ("THIN_MOMENT".to_owned(), Value::F32(scatter::THIN_MOMENT)),
        ("ONE_6TH".to_owned(), Value::F32(scatter::ONE_6TH)),
        ("ONE_12TH".to_owned(), Value::F32(scatter::ONE_12TH)),
        ("ONE_40TH".to_owned(), Value::F32(scatter::ONE_40TH)),
        ("ONE_180TH".to_owned(), Value::F32(scatter::ONE_180TH)),
        ("ONE_480TH".to_owned(), Value::F32(scatter::ONE_480TH)),
    ];
    rust.sort_by(|a, b| a.0.cmp(&b.0));
    assert_eq!(wgsl_constants(&module), rust);
}

#[test]
fn issue_10_point_uniforms_match_the_wgsl_structs() {
    let module = parse(nebulon::gpu::points::SHADER_SOURCE);
    let (members, size) = wgsl_struct(&module, "Points");
    assert_eq!(
        members,
        rust_offsets!(PointsUniforms; clip_from_view, viewport)
    );
    assert_eq!(size as usize, size_of::<PointsUniforms>());
    let (members, size) = wgsl_struct(&module, "Instance");
    assert_eq!(
        members,
        rust_offsets!(PointInstance; position_radius, colour)
    );
    assert_eq!(size as usize, size_of::<PointInstance>());
}

#[test]
fn issue_14_composite_uniforms_match_the_wgsl_struct() {
    use nebulon::gpu::layer::CompositeUniforms;
    let module = parse(nebulon::gpu::layer::SHADER_SOURCE);
    let (members, size) = wgsl_struct(&module, "Composite");
    assert_eq!(
        members,
        rust_offsets!(CompositeUniforms; frame_size, src_size, tile, tiles_x, refined, _pad)
    );
    assert_eq!(size as usize, size_of::<CompositeUniforms>());
}

#[test]
fn issue_22_star_uniforms_match_the_wgsl_structs() {
    use nebulon::view::starlight::{StarInstance, StarsUniforms};
    let module = parse(nebulon::gpu::stars::SHADER_SOURCE);
    let (members, size) = wgsl_struct(&module, "Stars");
    assert_eq!(
        members,
        rust_offsets!(StarsUniforms; clip_from_view, viewport)
    );
    assert_eq!(size as usize, size_of::<StarsUniforms>());
    let (members, size) = wgsl_struct(&module, "Instance");
    assert_eq!(
        members,
        rust_offsets!(StarInstance; direction_core, colour, glare)
    );
    assert_eq!(size as usize, size_of::<StarInstance>());
}

#[test]
fn issue_27_galaxy_uniforms_match_the_wgsl_structs() {
    use nebulon::gpu::galaxy::{BackgroundUniforms, GalaxyUniforms, SHADER_SOURCE};
    let module = parse(SHADER_SOURCE);
    let (members, size) = wgsl_struct(&module, "Galaxy");
    assert_eq!(
        members,
        rust_offsets!(GalaxyUniforms; origin_pc, gc_row_x, gc_row_y, gc_row_z, pop, colour,
            bulge, bar, bar_misc, hole_arms, arms, arm_dust, dust, extinction, switches, march,
            table, face, bounds)
    );
    assert_eq!(size as usize, size_of::<GalaxyUniforms>());
    let (members, size) = wgsl_struct(&module, "Background");
    assert_eq!(
        members,
        rust_offsets!(BackgroundUniforms; view_x, view_y, view_z, viewport, scale, colour_r,
            colour_g, colour_b)
    );
    assert_eq!(size as usize, size_of::<BackgroundUniforms>());
}
