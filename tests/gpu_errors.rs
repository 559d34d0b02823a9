//! Issue 29: every GPU failure is a message. A wgpu validation error inside one of the
//! project's checked operations is that operation's `Err`; one outside every scope is
//! recorded (wgpu's default handler would panic) and returned by the next check; a lost
//! device fails every frame after it; a frame beyond the device's limits is refused up
//! front, naming the limit; a panic in a real volume load fails that nebula. Each test
//! makes its own context: the shared one of the other GPU tests panics on purpose.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::volume_texture::Upload;
use nebulon::gpu::{AdapterPreference, Draw, FrameRenderer, GpuContext, GpuVolume, RenderError};
use nebulon::raymarch::NebulaView;
use nebulon::view::RenderSettings;
use nebulon::volume::format::write;

use common::{cam, unit_box, volume_from};

/// A context of its own (lavapipe, validation on), with the project's error handling.
fn own_gpu() -> GpuContext {
    let _ = env_logger::builder().is_test(true).try_init();
    GpuContext::new_headless_with(
        AdapterPreference::Cpu,
        wgpu::InstanceFlags::VALIDATION | wgpu::InstanceFlags::DEBUG,
    )
    .expect("a GPU adapter: install mesa-vulkan-drivers libvulkan1 (see README)")
}

/// A buffer that WebGPU forbids: mappable for reading and a storage buffer at once
/// (without the MAPPABLE_PRIMARY_BUFFERS feature, which the project does not ask for).
fn bad_buffer(ctx: &GpuContext) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("issue_29::bad_buffer"),
        size: 256,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    })
}

/// A small frame of a small volume on `ctx`.
fn frame(ctx: &GpuContext) -> Result<image::RgbaImage, RenderError> {
    let renderer = FrameRenderer::new(ctx);
    let dims = [4, 4, 4];
    let voxels = volume_from(dims, |i, j, k| [40 * i as u8, 40 * j as u8, 40 * k as u8]);
    let volume = GpuVolume::upload(ctx, &renderer.volumes, Upload::new("test", dims, &voxels))?
        .expect("never cancelled");
    let size = [16, 12];
    let view = NebulaView::new(
        &cam([0.0, 0.0, 3.0]),
        size,
        &unit_box(),
        volume.dims,
        &RenderSettings::default(),
    );
    OffscreenTarget::new(ctx, size)?.render(
        ctx,
        &renderer,
        &[Draw {
            volume: &volume,
            view,
        }],
    )
}

#[test]
fn issue_29_a_validation_error_in_a_checked_operation_is_its_err() {
    let ctx = own_gpu();
    let result = ctx.scoped("making a bad buffer", || {
        bad_buffer(&ctx);
        Ok::<_, RenderError>(())
    });
    match result {
        Err(RenderError::Gpu { during, message }) => {
            assert_eq!(during, "making a bad buffer");
            // wgpu names the call and the object's label.
            assert!(message.contains("create_buffer"), "{message}");
            assert!(message.contains("issue_29::bad_buffer"), "{message}");
        }
        other => panic!("expected a GPU error, got {other:?}"),
    }
    // The scope took the error: nothing is left over, and the device still draws.
    ctx.check().expect("nothing left for the next check");
    let img = frame(&ctx).expect("a good frame after a bad buffer");
    assert!(img.pixels().any(|p| p[0] > 0), "the volume is drawn");
}

#[test]
fn issue_29_an_error_outside_every_scope_is_recorded_not_a_panic() {
    let ctx = own_gpu();
    // wgpu's default handler would panic right here.
    bad_buffer(&ctx);
    let e = ctx.check().expect_err("the error is recorded");
    let text = e.to_string();
    assert!(
        text.contains("outside a checked operation") && text.contains("issue_29::bad_buffer"),
        "{text}"
    );
    // Returned once; the next frame is clean.
    ctx.check().expect("returned once");
    frame(&ctx).expect("a good frame");
    // An error no scope caught fails the next checked operation, not silently nothing.
    bad_buffer(&ctx);
    let e = frame(&ctx).expect_err("the frame after it fails");
    assert!(e.to_string().contains("issue_29::bad_buffer"), "{e}");
}

#[test]
fn issue_29_a_draw_with_another_devices_volume_is_an_err() {
    // A volume uploaded on one device and drawn on another of the same instance: wgpu
    // refuses the bind group in the frame, which the frame's scope turns into its error.
    let a = own_gpu();
    let b = GpuContext::with_instance(a.instance.clone(), AdapterPreference::Cpu, None)
        .expect("a second device");
    let renderer_a = FrameRenderer::new(&a);
    let renderer_b = FrameRenderer::new(&b);
    let dims = [2, 2, 2];
    let voxels = vec![200u8; 3 * 8];
    let volume = GpuVolume::upload(&a, &renderer_a.volumes, Upload::new("a", dims, &voxels))
        .expect("upload")
        .expect("never cancelled");
    let size = [8, 8];
    let view = NebulaView::new(
        &cam([0.0, 0.0, 3.0]),
        size,
        &unit_box(),
        dims,
        &RenderSettings::default(),
    );
    let target = OffscreenTarget::new(&b, size).expect("a frame target");
    let e = target
        .render(
            &b,
            &renderer_b,
            &[Draw {
                volume: &volume,
                view,
            }],
        )
        .expect_err("another device's volume");
    assert!(
        matches!(&e, RenderError::Gpu { during, .. } if during == "drawing a headless frame"),
        "{e:?}"
    );
    // wgpu's words, with the labels of the objects involved.
    let text = e.to_string();
    assert!(
        text.contains("doesn't match") && text.contains("VolumeRenderer::nebula_uniforms"),
        "{text}"
    );
}

#[test]
fn issue_29_a_lost_device_fails_every_frame_with_the_reason() {
    let ctx = own_gpu();
    frame(&ctx).expect("a frame before");
    ctx.device.destroy();
    for _ in 0..2 {
        match frame(&ctx) {
            Err(RenderError::DeviceLost(why)) => {
                assert!(why.contains("Destroyed"), "{why}");
            }
            other => panic!("expected a lost device, got {other:?}"),
        }
    }
    assert!(ctx.lost_reason().is_some());
}

#[test]
fn issue_29_a_frame_beyond_the_2d_limit_is_refused_naming_it() {
    let ctx = own_gpu();
    let max = ctx.device.limits().max_texture_dimension_2d;
    for size in [[max + 1, 10], [10, max + 1]] {
        match OffscreenTarget::new(&ctx, size) {
            Err(e @ RenderError::BeyondLimit { .. }) => {
                let text = e.to_string();
                assert!(text.contains("max_texture_dimension_2d"), "{text}");
                assert!(text.contains(&max.to_string()), "{text}");
                assert!(text.contains(&format!("{}x{}", size[0], size[1])), "{text}");
            }
            other => panic!("{size:?}: expected a refusal, got {other:?}"),
        }
    }
    // The limit itself is a valid frame (a thin one: lavapipe draws it quickly).
    OffscreenTarget::new(&ctx, [max, 1]).expect("a frame at the limit");
    ctx.check().expect("nothing was created beyond the limit");
}

fn temp_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("nebulon-gpu-errors-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn nebulon(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_nebulon"));
    c.current_dir(dir)
        .env("RUST_LOG", "warn")
        .env("NEBULON_CACHE_DIR", dir.join("cache"));
    c
}

fn small_vol(dir: &Path) -> PathBuf {
    let path = dir.join("small.vol");
    let dims = [4, 4, 4];
    write(
        &path,
        dims,
        &volume_from(dims, |i, _, _| [60 * i as u8, 0, 0]),
    )
    .expect("write");
    path
}

/// The number after `limit` in `text` ("… max_texture_dimension_2d of 16384").
fn limit_value(text: &str, limit: &str) -> Option<u64> {
    let rest = &text[text.find(limit)? + limit.len()..];
    let digits: String = rest
        .trim_start_matches(" of ")
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().ok()
}

/// `nebulon shot --vol vol --out dir/x.png` with `args` before `--vol`: its exit and stderr.
fn shot_vol(dir: &Path, vol: &Path, args: &[&str]) -> (Option<i32>, String) {
    let out = nebulon(dir)
        .arg("shot")
        .args(args)
        .arg("--vol")
        .arg(vol)
        .arg("--out")
        .arg(dir.join("x.png"))
        .output()
        .expect("run nebulon shot");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn issue_29_shot_beyond_the_devices_size_limit_exits_1_naming_it() {
    let dir = temp_dir("size");
    let vol = small_vol(&dir);
    let (code, stderr) = shot_vol(&dir, &vol, &["--size", "100000x10"]);
    assert_eq!(code, Some(1), "{stderr}");
    let value = limit_value(&stderr, "max_texture_dimension_2d")
        .unwrap_or_else(|| panic!("the message names the limit and its value: {stderr}"));
    assert!(value < 100_000, "{stderr}");
    assert!(stderr.contains("100000x10"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!dir.join("x.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shot_cpu_beyond_its_size_limit_exits_1_naming_it_before_drawing() {
    let dir = temp_dir("cpu-size");
    let vol = small_vol(&dir);
    for size in ["100000x10", "10000x10000"] {
        let (code, stderr) = shot_vol(&dir, &vol, &["--cpu", "--size", size]);
        assert_eq!(code, Some(1), "{size}: {stderr}");
        assert!(stderr.contains(size), "{stderr}");
        assert!(
            stderr.contains("16384") && stderr.contains("67108864"),
            "{stderr}"
        );
        assert!(!dir.join("x.png").exists());
    }
    // Within the limits it draws.
    let (code, stderr) = shot_vol(&dir, &vol, &["--cpu", "--size", "16x12"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(dir.join("x.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_29_shot_exits_1_when_the_real_loader_panics() {
    let dir = temp_dir("panic");
    small_vol(&dir);
    let catalog = dir.join("c.dsc");
    std::fs::write(
        &catalog,
        "Nebula \"Boom\" { Mesh \"small.vol\" RA 1 Dec 2 Distance 100 Radius 1 }\n",
    )
    .expect("write");
    let out = nebulon(&dir)
        .args(["shot", "--goto", "Boom", "--size", "32x24", "--catalog"])
        .arg(&catalog)
        .arg("--out")
        .arg(dir.join("x.png"))
        .env(nebulon::residency::loader::INJECT_PANIC_ENV, "Boom")
        .output()
        .expect("run nebulon shot");
    let stderr = String::from_utf8_lossy(&out.stderr);
    // The panic fails the nebula (a message naming it), and the frame fails with it
    // instead of showing the sky without it; the process itself does not panic (101).
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("cannot load the volume of Boom") && stderr.contains("loader panicked"),
        "{stderr}"
    );
    assert!(!dir.join("x.png").exists(), "no image of something else");
    let _ = std::fs::remove_dir_all(&dir);
}
