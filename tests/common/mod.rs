//! Shared helpers for the integration tests: one headless GPU context for all GPU tests
//! (the CPU adapter, validation on), analytic volumes built here independently of the
//! generator, image comparison with the project-wide tolerances, and goldens; the test
//! data in the repository (`tests/data/`, `catalogs/`), and a cache folder of each test's
//! own, so that no test reads or writes the user's `~/.cache/nebulon`.

#![allow(dead_code, reason = "each test binary uses a different subset")]

pub mod controls;
pub mod fits;
pub mod hipparcos;
pub mod x11;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{DQuat, DVec3};
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::volume_texture::Upload;
use nebulon::gpu::{AdapterPreference, Draw, FrameRenderer, GpuContext, GpuVolume};
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, render_rgba8};
use nebulon::view::{Camera, NebulaPlacement, RenderSettings};

/// The repository's test data (`tests/data/`, see its README for sources and credits).
pub fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// The bundled catalogs (`catalogs/`), which hold Celestia's files byte for byte.
pub fn catalogs(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("catalogs")
        .join(rel)
}

/// Celestia's files as its data folder lays them out (`galaxies.dsc`, `globulars.dsc`,
/// `openclusters.dsc`, `stars/` with `starnames.dat` and the `.stc` files, and the community
/// add-on in `community/`), copied into `dir/celestia/` from `catalogs/` (the same bytes)
/// and `tests/data/celestia/`: for tests that load the folder as a whole.
pub fn celestia_tree(dir: &TestDir) -> PathBuf {
    let root = dir.join("celestia");
    let copy = |from: &Path, to: &Path| {
        std::fs::create_dir_all(to.parent().expect("a parent")).expect("a folder");
        std::fs::copy(from, to).unwrap_or_else(|e| panic!("{}: {e}", from.display()));
    };
    for file in std::fs::read_dir(catalogs(""))
        .expect("catalogs/")
        .flatten()
    {
        let name = file.file_name().to_string_lossy().into_owned();
        // Celestia's star files; `stars-nebulae.stc` is Nebulon's own (issue 28).
        let celestias_stc = name.ends_with(".stc") && name != "stars-nebulae.stc";
        if celestias_stc || name == "starnames.dat" {
            copy(&file.path(), &root.join("stars").join(&name));
        } else if ["galaxies.dsc", "globulars.dsc", "openclusters.dsc"].contains(&name.as_str()) {
            copy(&file.path(), &root.join(&name));
        }
    }
    let community = "celestia/community/LukeCEL-spritestest";
    for rel in [
        "nebulae.dsc",
        "models/abell39.cmod",
        "models/hltau.cmod",
        "textures/medres/27px.png",
    ] {
        copy(
            &data(&format!("{community}/{rel}")),
            &dir.join(format!("{community}/{rel}")),
        );
    }
    root
}

/// A fresh, empty folder of one test's own under the system's temp folder, removed when
/// dropped: unique per process and per call, so tests running at once never share one.
pub struct TestDir(PathBuf);

impl TestDir {
    pub fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("nebulon-test-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a temp folder");
        TestDir(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    pub fn join(&self, rel: impl AsRef<Path>) -> PathBuf {
        self.0.join(rel)
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `nebulon` as a child process whose cache folder is `cache` (a folder of the calling
/// test's own, e.g. inside its [`TestDir`]), never the user's.
pub fn nebulon_with_cache(cache: &Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_nebulon"));
    cmd.env("NEBULON_CACHE_DIR", cache);
    cmd
}

/// The cache folder of this test binary's in-process work (the bundled universe written
/// out, demo volumes, coarse levels), fixed for the process through
/// `nebulon::cache::use_for_process` (no environment is changed under other threads).
/// Every test that caches in-process calls this first; the GPU context calls it too. It
/// lives in cargo's `target/tmp/` and is named by the process; the folders of processes
/// that have ended are removed here (on Linux, where `/proc` says which are alive).
pub fn in_process_cache() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
        for entry in std::fs::read_dir(tmp).into_iter().flatten().flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Some(pid) = name.strip_prefix("cache-")
                && Path::new("/proc/self").exists()
                && !Path::new("/proc").join(pid).exists()
            {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
        let dir = tmp.join(format!("cache-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temp folder");
        nebulon::cache::use_for_process(&dir).expect("set before anything is cached");
        dir
    })
}

/// The one GPU context of this test binary: prefers llvmpipe, validation on, adapter logged.
pub fn gpu() -> &'static GpuContext {
    static CTX: OnceLock<GpuContext> = OnceLock::new();
    in_process_cache();
    CTX.get_or_init(|| {
        let _ = env_logger::builder().is_test(true).try_init();
        let ctx = GpuContext::new_headless_with(
            AdapterPreference::Cpu,
            wgpu::InstanceFlags::VALIDATION | wgpu::InstanceFlags::DEBUG,
        )
        .expect("a GPU adapter: install mesa-vulkan-drivers libvulkan1 (see README)");
        eprintln!(
            "GPU tests run on: {} ({:?})",
            ctx.adapter_info.name, ctx.adapter_info.backend
        );
        ctx.device.on_uncaptured_error(std::sync::Arc::new(|e| {
            panic!("wgpu validation error: {e}");
        }));
        ctx
    })
}

/// Builds an RGB volume from a function of the voxel index.
pub fn volume_from(dims: [u32; 3], f: impl Fn(u32, u32, u32) -> [u8; 3]) -> Vec<u8> {
    let mut v = Vec::with_capacity(3 * (dims[0] * dims[1] * dims[2]) as usize);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                v.extend(f(i, j, k));
            }
        }
    }
    v
}

/// Per-channel absolute difference statistics between two images, in byte units.
#[derive(Debug, Clone, Copy)]
pub struct Diff {
    pub max: u8,
    pub mean: f64,
}

pub fn diff(a: &image::RgbaImage, b: &image::RgbaImage) -> Diff {
    assert_eq!(a.dimensions(), b.dimensions(), "image sizes differ");
    let mut max = 0u8;
    let mut sum = 0u64;
    let mut n = 0u64;
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        for c in 0..3 {
            let d = pa[c].abs_diff(pb[c]);
            max = max.max(d);
            sum += d as u64;
            n += 1;
        }
    }
    Diff {
        max,
        mean: sum as f64 / n.max(1) as f64,
    }
}

/// The project-wide GPU-vs-reference tolerance (issue 4): max ≤ 2/255, mean ≤ 0.5/255.
pub fn assert_close(what: &str, gpu: &image::RgbaImage, reference: &image::RgbaImage) {
    let d = diff(gpu, reference);
    if d.max > 2 || d.mean > 0.5 {
        let dir = out_dir();
        let g = dir.join(format!("{what}.gpu.png"));
        let r = dir.join(format!("{what}.ref.png"));
        let _ = gpu.save(&g);
        let _ = reference.save(&r);
        panic!(
            "{what}: GPU differs from the reference: max {} / 255, mean {:.3} / 255 (saved {} and {})",
            d.max,
            d.mean,
            g.display(),
            r.display()
        );
    }
}

/// Where failing tests leave their images (git-ignored).
pub fn out_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-out");
    std::fs::create_dir_all(&dir).expect("creating target/test-out");
    dir
}

/// Mean brightness of an image (all channels), in byte units.
pub fn mean_brightness(img: &image::RgbaImage) -> f64 {
    let s: u64 = img
        .pixels()
        .map(|p| p[0] as u64 + p[1] as u64 + p[2] as u64)
        .sum();
    s as f64 / (3 * img.width() * img.height()).max(1) as f64
}

/// The shared frame renderer of this test binary.
pub fn renderer() -> &'static FrameRenderer {
    static R: OnceLock<FrameRenderer> = OnceLock::new();
    R.get_or_init(|| FrameRenderer::new(gpu()))
}

/// A camera at `eye` looking at the origin, y up, 45° field of view.
pub fn cam(eye: [f64; 3]) -> Camera {
    Camera::look_at(
        DVec3::from_array(eye),
        DVec3::ZERO,
        DVec3::Y,
        45f64.to_radians(),
    )
}

/// A unit-radius box at the origin, axis-aligned.
pub fn unit_box() -> NebulaPlacement {
    NebulaPlacement {
        center_ly: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
        radius_ly: 1.0,
    }
}

pub fn upload(dims: [u32; 3], voxels: &[u8]) -> GpuVolume {
    GpuVolume::upload(
        gpu(),
        &renderer().volumes,
        Upload::new("test", dims, voxels),
    )
    .expect("upload")
    .expect("not cancelled")
}

/// The GPU image of one volume from one camera.
pub fn render_gpu(
    size: [u32; 2],
    dims: [u32; 3],
    voxels: &[u8],
    camera: &Camera,
    placement: &NebulaPlacement,
    settings: &RenderSettings,
) -> image::RgbaImage {
    let vol = upload(dims, voxels);
    let view = NebulaView::new(camera, size, placement, vol.dims, settings);
    OffscreenTarget::new(gpu(), size)
        .expect("a frame target")
        .render(gpu(), renderer(), &[Draw { volume: &vol, view }])
        .expect("render")
}

/// GPU and CPU-reference images of one volume from one camera.
pub fn render_both(
    size: [u32; 2],
    dims: [u32; 3],
    voxels: &[u8],
    camera: &Camera,
    placement: &NebulaPlacement,
    settings: &RenderSettings,
) -> (image::RgbaImage, image::RgbaImage) {
    let vol = upload(dims, voxels);
    let view = NebulaView::new(camera, size, placement, vol.dims, settings);
    let target = OffscreenTarget::new(gpu(), size).expect("a frame target");
    let g = target
        .render(gpu(), renderer(), &[Draw { volume: &vol, view }])
        .expect("render");
    let (cpu_dims, cpu_voxels) = nebulon::volume::reduce::reduce_rgb(dims, voxels, vol.reduction);
    let cpu = CpuVolume::new(cpu_dims, cpu_voxels);
    let c = render_rgba8(size, &[(view, &cpu)]);
    (g, c)
}

/// Golden tolerance, project-wide: a golden is a reviewed image of this renderer on
/// lavapipe, so any difference beyond rounding is a change to look at.
pub const GOLDEN_MAX_DIFF: u8 = 2;
pub const GOLDEN_MEAN_DIFF: f64 = 0.25;

/// Compares `img` with `tests/goldens/{name}.png`. `NEBULON_UPDATE_GOLDENS=1` rewrites the
/// golden instead; a missing golden fails. On failure `{name}.new.png` and
/// `{name}.diff.png` (git-ignored) are written next to it. Returns the failure, if any, so
/// a test can check every golden before failing.
pub fn check_golden(name: &str, img: &image::RgbaImage) -> Result<(), String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/goldens");
    let path = dir.join(format!("{name}.png"));
    if std::env::var("NEBULON_UPDATE_GOLDENS").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(&dir).expect("goldens folder");
        img.save(&path).expect("writing golden");
        return Ok(());
    }
    let Ok(golden) = image::open(&path) else {
        let new = dir.join(format!("{name}.new.png"));
        let _ = img.save(&new);
        return Err(format!(
            "{name}: no golden at {} (wrote {}; review it, then run with NEBULON_UPDATE_GOLDENS=1)",
            path.display(),
            new.display()
        ));
    };
    let golden = golden.to_rgba8();
    if golden.dimensions() != img.dimensions() {
        return Err(format!(
            "{name}: golden is {:?}, image is {:?}",
            golden.dimensions(),
            img.dimensions()
        ));
    }
    let d = diff(img, &golden);
    if d.max <= GOLDEN_MAX_DIFF && d.mean <= GOLDEN_MEAN_DIFF {
        return Ok(());
    }
    let _ = img.save(dir.join(format!("{name}.new.png")));
    let mut delta = image::RgbaImage::new(img.width(), img.height());
    for ((a, b), o) in img.pixels().zip(golden.pixels()).zip(delta.pixels_mut()) {
        let e = |c: usize| (a[c].abs_diff(b[c]) as u32 * 16).min(255) as u8;
        *o = image::Rgba([e(0), e(1), e(2), 255]);
    }
    let _ = delta.save(dir.join(format!("{name}.diff.png")));
    Err(format!(
        "{name}: differs from its golden by max {} / 255, mean {:.3} / 255 (see {name}.new.png, {name}.diff.png)",
        d.max, d.mean
    ))
}

/// Dust optics, validated as the catalog's keys are (`dust::phase::Optics::new`).
pub fn optics(albedo: f64, g: f64) -> nebulon::dust::phase::Optics {
    let at = nebulon::dust::phase::KeyLocation {
        path: "test.dsc".into(),
        line: 1,
        col: 1,
        name: "test".into(),
    };
    nebulon::dust::phase::Optics::new(albedo, g, &at).expect("valid optics")
}

/// The dust tests' own trilinear κ in f64 (clamp-to-edge, 0 outside the box), written from
/// SPEC §2's texture coordinates, not from the crate's code: the independent reference of
/// the optical-depth pass and of the dusty march.
pub fn kappa_f64(f: &nebulon::dust::DustField, p: DVec3) -> f64 {
    let dims = DVec3::new(f.dims[0] as f64, f.dims[1] as f64, f.dims[2] as f64);
    let vpu = f.voxels_per_unit as f64;
    let h = dims / vpu * 0.5;
    if p.x.abs() > h.x || p.y.abs() > h.y || p.z.abs() > h.z {
        return 0.0;
    }
    let g = (p * vpu + 0.5 * (dims - DVec3::ONE)).clamp(DVec3::ZERO, dims - DVec3::ONE);
    let b = g.floor();
    let w = g - b;
    let at = |x: f64, y: f64, z: f64| {
        let i = x.min(dims.x - 1.0) as usize;
        let j = y.min(dims.y - 1.0) as usize;
        let k = z.min(dims.z - 1.0) as usize;
        f.kappa[i + f.dims[0] as usize * (j + f.dims[1] as usize * k)] as f64
    };
    let mut sum = 0.0;
    for c in 0..8 {
        let (dx, dy, dz) = ((c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64);
        let weight = (if dx > 0.0 { w.x } else { 1.0 - w.x })
            * (if dy > 0.0 { w.y } else { 1.0 - w.y })
            * (if dz > 0.0 { w.z } else { 1.0 - w.z });
        sum += weight * at(b.x + dx, b.y + dy, b.z + dz);
    }
    sum
}

/// The parameters `[t0, t1]` of the part of the segment `a → b` inside the box `[-h, h]`
/// (slab test), if any.
pub fn span_inside(a: DVec3, b: DVec3, h: DVec3) -> Option<(f64, f64)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        if d[k] == 0.0 {
            if a[k].abs() > h[k] {
                return None;
            }
            continue;
        }
        let (u, v) = ((-h[k] - a[k]) / d[k], (h[k] - a[k]) / d[k]);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
    }
    (t1 > t0).then_some((t0, t1))
}

/// τ from `a` to `b` by the midpoint rule in f64 with `steps` steps over the part inside
/// the box (κ is 0 outside it, and its jump at a face would cost the rule a step's error).
pub fn tau_f64(f: &nebulon::dust::DustField, a: DVec3, b: DVec3, steps: u32) -> f64 {
    let Some((t0, t1)) = span_inside(a, b, f.half_extent().as_dvec3()) else {
        return 0.0;
    };
    let (a, b) = (a.lerp(b, t0), a.lerp(b, t1));
    let ds = a.distance(b) / steps as f64;
    (0..steps)
        .map(|k| kappa_f64(f, a.lerp(b, (k as f64 + 0.5) / steps as f64)) * ds)
        .sum()
}

/// `--camera=…`, `--target=…` and `--up=…` for `nebulon shot` (ly, universe frame; f64's
/// shortest round-trip form, so the pose is exact).
pub fn pose_args(eye: DVec3, target: DVec3, up: DVec3) -> [String; 3] {
    let xyz = |v: DVec3| format!("{},{},{}", v.x, v.y, v.z);
    [
        format!("--camera={}", xyz(eye)),
        format!("--target={}", xyz(target)),
        format!("--up={}", xyz(up)),
    ]
}

/// Runs a prepared `nebulon shot` command that writes `out` (with a quiet log), asserts
/// that it succeeded, and reads the image.
pub fn run_shot(cmd: &mut Command, out: &Path) -> image::RgbaImage {
    let status = cmd
        .arg("--out")
        .arg(out)
        .env("RUST_LOG", "error")
        .status()
        .expect("run nebulon shot");
    assert!(status.success(), "nebulon shot failed: {status}");
    image::open(out).expect("the shot").to_rgba8()
}
