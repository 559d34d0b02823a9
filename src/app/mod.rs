//! The desktop fly-through: a winit window with a wgpu surface drawn by the same
//! [`FrameRenderer`] as `nebulon shot` (a non-sRGB surface format, so the window shows the
//! same bytes), egui for the HUD on top in the same encoder, Celestia-like controls
//! ([`controller`], [`input`]), persistence ([`settings`]) and scripted input for tests
//! ([`script`]).

pub mod controller;
pub mod hud;
pub mod input;
pub mod script;
pub mod settings;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context as _, anyhow};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use crate::catalog::ObjectType;
use crate::render::raymarch::{INTENSITY_MAX, INTENSITY_MIN, STEP_MAX, STEP_MIN, default_step};
use crate::render::target::{OffscreenTarget, Readback};
use crate::render::{
    AdapterPreference, Camera, FrameRenderer, GpuContext, RenderSettings, Sprites,
};
use crate::tour::{Timeline, TourSettings};
use crate::universe::{DEMO_START, Universe};
use crate::volume::residency::{Residency, SlotState};
use controller::{Controller, Target};
use hud::{HudModel, Search, SelectionInfo};
use input::{Action, HeldActions, Repeater, action_for};
use script::{Command, Script};
use settings::Settings;

/// How `nebulon fly` starts.
#[derive(Clone, Debug, Default)]
pub struct FlyOptions {
    pub catalogs: Vec<PathBuf>,
    pub goto: Option<String>,
    pub demo_size: Option<u32>,
    pub script: Option<PathBuf>,
    /// Window size in physical pixels (overrides the saved one).
    pub size: Option<[u32; 2]>,
    /// Where settings live (default: the user's config folder).
    pub settings_path: Option<PathBuf>,
    /// A tour to run (Space pauses, Esc aborts).
    pub tour: Option<PathBuf>,
}

/// A screenshot asked for this frame.
enum Capture {
    /// F10: the scene alone, rendered offscreen through the same renderer, so the file is
    /// byte for byte what `nebulon shot` writes at this pose (no HUD).
    Scene(PathBuf),
    /// A script's `capture`: the window's own presented pixels, HUD included if shown.
    Window(PathBuf),
}

/// A tour running in the window.
struct TourRun {
    timeline: Timeline,
    elapsed_secs: f64,
    paused: bool,
    /// The tour's settings this frame (its intensity is a factor on each nebula's own).
    settings: TourSettings,
}

/// The tuning step factor of Shift/Ctrl and PageUp/PageDown.
pub const TUNE_FACTOR: f32 = 1.25;

pub fn run(options: FlyOptions) -> anyhow::Result<()> {
    let universe = Universe::load(&options.catalogs, options.demo_size)?;
    let script = options.script.as_deref().map(Script::load).transpose()?;
    let settings_path = options
        .settings_path
        .clone()
        .unwrap_or_else(Settings::default_path);
    let settings = Settings::load(&settings_path);
    let event_loop = EventLoop::new().context("cannot open a window (is there a display?)")?;
    let mut app = App {
        options,
        universe,
        settings,
        settings_path,
        script,
        running: None,
        error: None,
    };
    event_loop.run_app(&mut app).context("window event loop")?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct App {
    options: FlyOptions,
    universe: Universe,
    settings: Settings,
    settings_path: PathBuf,
    script: Option<Script>,
    running: Option<Running>,
    error: Option<anyhow::Error>,
}

/// Everything that exists once the window does.
struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    ctx: GpuContext,
    renderer: Arc<FrameRenderer>,
    residency: Residency,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    controller: Controller,
    selection: Option<usize>,
    held: HeldActions,
    repeaters: HashMap<Action, Repeater>,
    /// The clock of key presses and repeats.
    started: Instant,
    last_frame: Instant,
    frame_ms: f64,
    search: Search,
    show_help: bool,
    show_hud: bool,
    message: Option<(String, Instant)>,
    cursor: [f64; 2],
    drag: Option<(MouseButton, [f64; 2], f64)>,
    capture_supported: bool,
    pending_capture: Option<Capture>,
    last_hud: HudModel,
    tour: Option<TourRun>,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() {
            return;
        }
        match self.start(event_loop) {
            Ok(r) => self.running = Some(r),
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let consumed = match self.running.as_mut() {
            Some(r) => r.egui_state.on_window_event(&r.window, &event).consumed,
            None => return,
        };
        match event {
            WindowEvent::CloseRequested => {
                self.save_settings();
                event_loop.exit();
            }
            WindowEvent::Resized(size) => {
                if let Some(r) = self.running.as_mut()
                    && size.width > 0
                    && size.height > 0
                {
                    r.config.width = size.width;
                    r.config.height = size.height;
                    r.surface.configure(&r.ctx.device, &r.config);
                }
            }
            WindowEvent::KeyboardInput { event, .. } => {
                let pressed = event.state == ElementState::Pressed;
                self.key(&event.logical_key, pressed, event.repeat);
            }
            WindowEvent::CursorMoved { position, .. } => {
                let Some(r) = self.running.as_mut() else {
                    return;
                };
                let p = [position.x, position.y];
                let (dx, dy) = (p[0] - r.cursor[0], p[1] - r.cursor[1]);
                r.cursor = p;
                if let Some((button, _, moved)) = r.drag.as_mut() {
                    *moved += dx.abs() + dy.abs();
                    let h = r.config.height as f64;
                    match button {
                        MouseButton::Left => r.controller.look(dx, dy, h),
                        MouseButton::Right => {
                            if let Some(t) = target_of(&self.universe, r.selection) {
                                r.controller.orbit_drag(&t, dx, dy, h);
                            }
                        }
                        _ => {}
                    }
                }
            }
            WindowEvent::MouseInput { state, button, .. } if !consumed => {
                let Some(r) = self.running.as_mut() else {
                    return;
                };
                match state {
                    ElementState::Pressed => r.drag = Some((button, r.cursor, 0.0)),
                    ElementState::Released => {
                        if let Some((MouseButton::Left, at, moved)) = r.drag.take()
                            && moved < 3.0
                        {
                            self.pick(at);
                        }
                    }
                }
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let notches = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                if let Some(r) = self.running.as_mut()
                    && let Some(t) = target_of(&self.universe, r.selection)
                {
                    r.controller.dolly(&t, notches);
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.frame(event_loop) {
                    self.error = Some(e);
                    event_loop.exit();
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(r) = &self.running {
            r.window.request_redraw();
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.save_settings();
    }
}

fn target_of(universe: &Universe, selection: Option<usize>) -> Option<Target> {
    let o = universe.catalog.get(selection?)?;
    Some(Target {
        center_ly: o.position_ly,
        radius_ly: o.bounding_radius_ly(),
    })
}

impl App {
    fn start(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<Running> {
        let size = self.options.size.unwrap_or(self.settings.window_size);
        let window = Arc::new(
            event_loop.create_window(
                Window::default_attributes()
                    .with_title("Nebulon")
                    .with_inner_size(PhysicalSize::new(size[0], size[1])),
            )?,
        );
        let mut desc = wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(
            event_loop.owned_display_handle(),
        ));
        if desc.backends.is_empty() {
            desc.backends = wgpu::Backends::PRIMARY;
        }
        let instance = wgpu::Instance::new(desc);
        let surface = instance.create_surface(window.clone())?;
        let ctx = GpuContext::with_instance(
            instance,
            AdapterPreference::HighPerformance,
            Some(&surface),
        )?;
        let caps = surface.get_capabilities(&ctx.adapter);
        // A linear 8-bit format, so the window shows the bytes a screenshot writes.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| {
                matches!(
                    f,
                    wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm
                )
            })
            .or_else(|| caps.formats.iter().copied().find(|f| !f.is_srgb()))
            .ok_or_else(|| {
                anyhow!(
                    "the window surface offers no linear format: {:?}",
                    caps.formats
                )
            })?;
        let inner = window.inner_size();
        let mut config = surface
            .get_default_config(&ctx.adapter, inner.width.max(1), inner.height.max(1))
            .ok_or_else(|| anyhow!("the adapter cannot present to this window"))?;
        config.format = format;
        config.present_mode = wgpu::PresentMode::AutoVsync;
        let capture_supported = caps.usages.contains(wgpu::TextureUsages::COPY_SRC);
        if capture_supported {
            config.usage |= wgpu::TextureUsages::COPY_SRC;
        }
        surface.configure(&ctx.device, &config);

        let renderer = Arc::new(FrameRenderer::new(&ctx));
        let residency = Residency::new(&ctx, renderer.clone(), self.settings.residency);
        let egui_ctx = egui::Context::default();
        egui_ctx.set_fonts(hud::fonts());
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(ctx.device.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&ctx.device, format, egui_wgpu::RendererOptions::default());

        // Where to start: the saved pose, else the demo's M2-9 from a few radii.
        let fov = 45f64.to_radians();
        let start_name = self
            .settings
            .last_selection
            .clone()
            .unwrap_or_else(|| DEMO_START.to_owned());
        let mut selection = self.universe.catalog.find(&start_name);
        let camera = match self.settings.last_pose() {
            Some((position_ly, orientation)) => Camera {
                position_ly,
                orientation,
                fov_y_rad: fov,
            },
            None => self.universe.start_camera(&start_name, fov),
        };
        let mut controller = Controller::new(camera);
        if let Some(name) = &self.options.goto {
            selection = Some(
                self.universe
                    .catalog
                    .find(name)
                    .ok_or_else(|| anyhow!("--goto: no object named {name:?}"))?,
            );
            if let Some(t) = target_of(&self.universe, selection) {
                controller.goto(&t);
            }
        }
        let tour = match &self.options.tour {
            None => None,
            Some(path) => {
                let start_settings = TourSettings {
                    intensity: 1.0,
                    step: self.settings.step,
                    method: self.settings.method,
                };
                let (tour, timeline) = self
                    .universe
                    .compile_tour(path, controller.camera, start_settings)
                    .map_err(|errors| {
                        let text: Vec<String> = errors.iter().map(ToString::to_string).collect();
                        anyhow!("the tour has errors:\n{}", text.join("\n"))
                    })?;
                for w in tour.warnings().iter().chain(timeline.warnings()) {
                    log::warn!("{w}");
                }
                Some(TourRun {
                    timeline,
                    elapsed_secs: 0.0,
                    paused: false,
                    settings: start_settings,
                })
            }
        };
        log::info!(
            "window {}x{} on {} ({format:?})",
            config.width,
            config.height,
            ctx.adapter_info.name
        );
        Ok(Running {
            window,
            surface,
            config,
            ctx,
            renderer,
            residency,
            egui_ctx,
            egui_state,
            egui_renderer,
            controller,
            selection,
            held: HeldActions::default(),
            repeaters: HashMap::new(),
            started: Instant::now(),
            last_frame: Instant::now(),
            frame_ms: 0.0,
            search: Search::default(),
            show_help: false,
            show_hud: true,
            message: None,
            cursor: [0.0; 2],
            drag: None,
            capture_supported,
            pending_capture: None,
            last_hud: HudModel::default(),
            tour,
        })
    }

    fn save_settings(&mut self) {
        let Some(r) = &self.running else {
            return;
        };
        let c = r.controller.camera;
        self.settings.last_position_ly = Some(c.position_ly.to_array());
        self.settings.last_orientation = Some(c.orientation.to_array());
        self.settings.last_selection = r
            .selection
            .and_then(|id| self.universe.catalog.get(id))
            .map(|o| o.name().to_owned());
        if !r.window.is_minimized().unwrap_or(false) {
            let s = r.window.inner_size();
            self.settings.window_size = [s.width, s.height];
        }
        if let Err(e) = self.settings.save(&self.settings_path) {
            log::warn!(
                "cannot save settings ({e}): {}",
                self.settings_path.display()
            );
        }
    }

    fn selected_name(&self) -> Option<String> {
        let r = self.running.as_ref()?;
        Some(self.universe.catalog.get(r.selection?)?.name().to_owned())
    }

    /// Shift / Ctrl: tune the selected nebula's intensity (and remember it).
    fn tune_intensity(&mut self, factor: f32) {
        let Some(r) = self.running.as_mut() else {
            return;
        };
        let Some(id) = r.selection else {
            r.message = Some((
                "select a nebula to tune its intensity".into(),
                Instant::now(),
            ));
            return;
        };
        let Some(name) = self.universe.catalog.get(id).map(|o| o.name().to_owned()) else {
            return;
        };
        let v = (own_intensity(&self.settings, &self.universe, id) * factor)
            .clamp(INTENSITY_MIN, INTENSITY_MAX);
        self.settings.intensity.insert(name, v);
    }

    /// The step now in effect for the selection's volume (its default when unset).
    fn current_step(&self) -> f32 {
        if let Some(s) = self.settings.step {
            return s;
        }
        let dims = self
            .running
            .as_ref()
            .and_then(|r| r.selection)
            .and_then(|id| self.running.as_ref()?.residency.volume(id).map(|v| v.dims))
            .unwrap_or([128, 128, 128]);
        default_step(dims)
    }

    fn key(&mut self, key: &Key, pressed: bool, os_repeat: bool) {
        let Some(r) = self.running.as_mut() else {
            return;
        };
        if r.search.open {
            if pressed {
                match key {
                    Key::Named(NamedKey::Escape) => r.search.open = false,
                    Key::Named(NamedKey::Tab) if !r.search.completions.is_empty() => {
                        r.search.cursor = (r.search.cursor + 1) % r.search.completions.len().min(8);
                    }
                    Key::Named(NamedKey::Enter) => {
                        let pick = r
                            .search
                            .completions
                            .get(r.search.cursor)
                            .cloned()
                            .unwrap_or_else(|| r.search.text.clone());
                        r.search.open = false;
                        match self.universe.catalog.find(&pick) {
                            Some(id) => {
                                r.selection = Some(id);
                                r.message = Some((format!("selected {pick}"), Instant::now()));
                            }
                            None => {
                                r.message =
                                    Some((format!("no object named {pick:?}"), Instant::now()))
                            }
                        }
                    }
                    _ => {}
                }
            }
            return;
        }
        let Some(action) = action_for(key) else {
            return;
        };
        if action.is_continuous() {
            r.held.set(action, pressed);
            return;
        }
        if action.repeats() {
            // Our own repeat timing, the same on every platform (OS repeats are ignored).
            // The press acts now: a tap shorter than a frame must count.
            let now = r.started.elapsed().as_secs_f64();
            let rep = r.repeaters.entry(action).or_default();
            if pressed {
                if rep.press(now) {
                    self.act(action);
                }
            } else {
                rep.release();
            }
            return;
        }
        if !pressed || os_repeat {
            return;
        }
        self.act(action);
    }

    fn act(&mut self, action: Action) {
        let target = target_of(
            &self.universe,
            self.running.as_ref().and_then(|r| r.selection),
        );
        let step_now = self.current_step();
        let Some(r) = self.running.as_mut() else {
            return;
        };
        match action {
            Action::Stop => r.controller.stop(),
            Action::Reverse => r.controller.reverse(),
            Action::Goto => match target {
                Some(t) => r.controller.goto(&t),
                None => r.message = Some(("nothing selected".into(), Instant::now())),
            },
            Action::Center => {
                if let Some(t) = target {
                    r.controller.center(&t);
                }
            }
            Action::Search => {
                r.search = Search {
                    open: true,
                    ..Search::default()
                };
            }
            Action::Cancel => {
                r.show_help = false;
                if r.tour.take().is_some() {
                    r.message = Some(("tour aborted".into(), Instant::now()));
                }
                r.controller.cancel_motion();
            }
            Action::PauseTour => {
                if let Some(t) = r.tour.as_mut() {
                    t.paused = !t.paused;
                }
            }
            Action::Screenshot => r.pending_capture = Some(Capture::Scene(screenshot_path())),
            Action::NextMethod => {
                self.settings.method = self.settings.method.next();
            }
            Action::Help => r.show_help = !r.show_help,
            Action::ToggleHud => r.show_hud = !r.show_hud,
            Action::IntensityUp => self.tune_intensity(TUNE_FACTOR),
            Action::IntensityDown => self.tune_intensity(1.0 / TUNE_FACTOR),
            Action::StepUp => {
                self.settings.step = Some((step_now * TUNE_FACTOR).clamp(STEP_MIN, STEP_MAX))
            }
            Action::StepDown => {
                self.settings.step = Some((step_now / TUNE_FACTOR).clamp(STEP_MIN, STEP_MAX))
            }
            _ => {}
        }
    }

    fn pick(&mut self, at: [f64; 2]) {
        let Some(r) = self.running.as_mut() else {
            return;
        };
        let size = [r.config.width, r.config.height];
        let dir = r
            .controller
            .camera
            .pixel_dir(size, at[0] - 0.5, at[1] - 0.5);
        let catalog = &self.universe.catalog;
        let hit = self
            .universe
            .octree
            .pick(r.controller.camera.position_ly, dir, |i| {
                catalog
                    .get(i as usize)
                    .is_some_and(|o| o.clickable && o.object_type() != ObjectType::OpenCluster)
            });
        if let Some((i, _)) = hit {
            r.selection = Some(i as usize);
        }
    }

    fn frame(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        if let Some(why) = self.running.as_ref().and_then(|r| r.ctx.lost_reason()) {
            self.save_settings();
            return Err(anyhow!(
                "the GPU device was lost ({why}); Nebulon cannot draw any more, please restart it"
            ));
        }
        // Script commands for this frame.
        let loads_idle = self.running.as_ref().is_some_and(|r| {
            let s = r.residency.status();
            s.loading_count() == 0 && s.resident_count() > 0
        });
        let commands = self
            .script
            .as_mut()
            .map(|s| s.due(loads_idle))
            .unwrap_or_default();
        let mut dumps = Vec::new();
        let mut quit = false;
        for c in commands {
            match c {
                Command::Key(k) => {
                    self.key(&k, true, false);
                    self.key(&k, false, false);
                }
                Command::Press(k) => self.key(&k, true, false),
                Command::Release(k) => self.key(&k, false, false),
                Command::Type(text) => {
                    if let Some(r) = self.running.as_mut() {
                        r.search.text.push_str(&text);
                    }
                }
                Command::Hud(on) => {
                    if let Some(r) = self.running.as_mut() {
                        r.show_hud = on;
                    }
                }
                Command::Capture(path) => {
                    if let Some(r) = self.running.as_mut() {
                        r.pending_capture = Some(Capture::Window(path));
                    }
                }
                Command::Dump(path) => dumps.push(path),
                Command::Quit => quit = true,
                Command::Wait(_) | Command::WaitLoaded => {}
            }
        }

        let now = Instant::now();
        let dt = {
            let r = self
                .running
                .as_mut()
                .expect("frame only runs with a window");
            let dt = now.duration_since(r.last_frame).as_secs_f64();
            r.last_frame = now;
            r.frame_ms = 0.9 * r.frame_ms + 0.1 * dt * 1e3;
            dt
        };
        self.tick_repeaters();

        let step_now = self.current_step();
        let selection_name = self.selected_name();
        let r = self
            .running
            .as_mut()
            .expect("frame only runs with a window");
        // Taken every frame, so a tap during a tour does not act after it.
        let keys = r.held.for_frame();
        match r.tour.as_mut() {
            Some(tour) => {
                if !tour.paused {
                    tour.elapsed_secs += dt;
                }
                let f = tour.timeline.at(tour.elapsed_secs);
                r.controller.camera = f.camera;
                tour.settings = f.settings;
                if let Some(name) = &f.selection {
                    r.selection = self.universe.catalog.find(name).or(r.selection);
                }
                if tour.elapsed_secs >= tour.timeline.duration_secs() {
                    r.tour = None;
                    r.message = Some(("tour finished".into(), Instant::now()));
                }
            }
            None => r.controller.update(dt, keys),
        }
        let tour_settings = r.tour.as_ref().map(|t| t.settings);
        let size = [r.config.width, r.config.height];
        if size[0] == 0 || size[1] == 0 || r.window.is_minimized().unwrap_or(false) {
            if quit {
                self.save_settings();
                event_loop.exit();
            }
            return Ok(());
        }
        let camera = r.controller.camera;
        self.universe
            .update_residency(&mut r.residency, &camera, size);

        // Search completions follow the text (a scan over every name: only when it changes).
        if r.search.open && r.search.completed_for.as_deref() != Some(r.search.text.as_str()) {
            r.search.completions = self.universe.catalog.completions(&r.search.text, 8);
            r.search.cursor = 0;
            r.search.completed_for = Some(r.search.text.clone());
        }

        // One frustum query for the sprites and the labels.
        let in_view = self.universe.in_view(&camera, size);

        // The HUD model.
        let status = r.residency.status();
        let selection = r.selection.and_then(|id| {
            let o = self.universe.catalog.get(id)?;
            Some(SelectionInfo {
                name: o.name().to_owned(),
                kind: o.object_type().to_string(),
                distance_ly: o.position_ly.distance(camera.position_ly),
                radius_ly: o.radius_ly,
                resident: self
                    .universe
                    .volumes
                    .contains_key(&id)
                    .then(|| r.residency.volume(id).is_some()),
            })
        });
        let intensity = r
            .selection
            .map_or(1.0, |id| own_intensity(&self.settings, &self.universe, id));
        if r.message
            .as_ref()
            .is_some_and(|(_, t)| t.elapsed().as_secs_f64() > 4.0)
        {
            r.message = None;
        }
        let model = HudModel {
            selection,
            speed_ly_s: r.controller.speed_ly_s,
            frame_ms: r.frame_ms,
            resident_volumes: status.resident_count(),
            resident_mib: status.resident_bytes as f64 / (1 << 20) as f64,
            budget_mib: status.budget_bytes as f64 / (1 << 20) as f64,
            loads: status
                .slots
                .iter()
                .filter_map(|s| match s.state {
                    SlotState::Loading { progress } => Some((s.name.clone(), progress)),
                    _ => None,
                })
                .collect(),
            step: step_now,
            step_is_default: self.settings.step.is_none(),
            intensity,
            method: self.settings.method.to_string(),
            labels: labels(
                &self.universe,
                &camera,
                size,
                r.window.scale_factor(),
                &in_view,
            ),
            message: r.message.as_ref().map(|(m, _)| m.clone()),
            adapter: r.ctx.adapter_info.name.clone(),
        };

        // egui.
        let raw = r.egui_state.take_egui_input(&r.window);
        let (show_hud, show_help) = (r.show_hud, r.show_help);
        let search = &mut r.search;
        let full = r.egui_ctx.run_pass(raw, |ctx| {
            hud::draw(ctx, &model, show_hud, show_help, search)
        });
        r.egui_state
            .handle_platform_output(&r.window, full.platform_output);
        let jobs = r.egui_ctx.tessellate(full.shapes, full.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: size,
            pixels_per_point: full.pixels_per_point,
        };
        r.last_hud = model;

        // Acquire the frame; a lost or outdated surface is reconfigured and the frame skipped.
        let frame = match r.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                r.surface.configure(&r.ctx.device, &r.config);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(anyhow!("the window surface failed validation"));
            }
        };
        let view = frame.texture.create_view(&Default::default());

        // A tour sets step, method and an intensity factor; otherwise the saved settings do.
        let session = tour_settings.unwrap_or(TourSettings {
            intensity: 1.0,
            step: self.settings.step,
            method: self.settings.method,
        });
        let per_nebula: HashMap<usize, RenderSettings> = r
            .residency
            .resident()
            .map(|(id, _)| {
                let own = own_intensity(&self.settings, &self.universe, id);
                (id, session.render_settings(own))
            })
            .collect();
        let draws = self
            .universe
            .frame_draws(&r.residency, &camera, size, |id| {
                per_nebula.get(&id).copied().unwrap_or_default()
            });
        let sprites = self
            .universe
            .frame_sprites(&r.residency, &camera, size, &in_view);
        let mut encoder = r
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("Window::encoder"),
            });
        r.renderer.render(
            &r.ctx,
            &mut encoder,
            &view,
            r.config.format,
            &draws,
            Some(Sprites {
                camera: &camera,
                size,
                instances: &sprites,
            }),
        );
        for (id, deltas) in &full.textures_delta.set {
            for delta in deltas {
                r.egui_renderer
                    .update_texture(&r.ctx.device, &r.ctx.queue, *id, delta);
            }
        }
        let extra = r.egui_renderer.update_buffers(
            &r.ctx.device,
            &r.ctx.queue,
            &mut encoder,
            &jobs,
            &screen,
        );
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("Window::egui_pass"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Load,
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            r.egui_renderer.render(&mut pass, &jobs, &screen);
        }
        for id in &full.textures_delta.free {
            r.egui_renderer.free_texture(id);
        }

        // F10 and script captures.
        let capture = r.pending_capture.take();
        let readback = match &capture {
            Some(Capture::Window(_)) if r.capture_supported => {
                let rb = Readback::new(&r.ctx, size);
                rb.record(&mut encoder, &frame.texture);
                Some(rb)
            }
            _ => None,
        };
        r.ctx
            .queue
            .submit(extra.into_iter().chain([encoder.finish()]));
        if let Some(capture) = capture {
            let (img, path) = match (readback, capture) {
                (Some(rb), Capture::Window(path)) => (rb.finish(&r.ctx, r.config.format)?, path),
                // F10, or a surface that cannot be copied from: the scene offscreen.
                (_, Capture::Scene(path) | Capture::Window(path)) => {
                    let target = OffscreenTarget::new(&r.ctx, size);
                    let img = target.render_with_sprites(
                        &r.ctx,
                        &r.renderer,
                        &draws,
                        Some(Sprites {
                            camera: &camera,
                            size,
                            instances: &sprites,
                        }),
                    )?;
                    (img, path)
                }
            };
            if let Some(dir) = path.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            img.save(&path)
                .with_context(|| format!("writing {}", path.display()))?;
            log::info!("screenshot {}", path.display());
            r.message = Some((format!("saved {}", path.display()), Instant::now()));
        }
        r.window.pre_present_notify();
        r.ctx.queue.present(frame);

        for path in dumps {
            let c = camera;
            let dump = serde_json::json!({
                "hud": r.last_hud,
                "hud_lines": r.last_hud.lines(),
                "camera": {
                    "position_ly": c.position_ly.to_array(),
                    "orientation": c.orientation.to_array(),
                    "forward": c.forward().to_array(),
                    "up": c.up().to_array(),
                    "fov_deg": c.fov_y_rad.to_degrees(),
                },
                "size": size,
                "selection": selection_name,
                "intensity": intensity,
                "step": self.settings.step,
                "method": self.settings.method,
            });
            std::fs::write(&path, serde_json::to_string_pretty(&dump)?)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        if quit || self.script.as_ref().is_some_and(Script::finished) {
            self.save_settings();
            event_loop.exit();
        }
        Ok(())
    }

    fn tick_repeaters(&mut self) {
        let Some(r) = self.running.as_mut() else {
            return;
        };
        let now = r.started.elapsed().as_secs_f64();
        let fired: Vec<(Action, u32)> = r
            .repeaters
            .iter_mut()
            .map(|(a, rep)| (*a, rep.tick(now)))
            .collect();
        for (action, n) in fired {
            for _ in 0..n {
                self.act(action);
            }
        }
    }
}

/// Nebula `id`'s own intensity: as tuned in the window (saved per name), else its catalog's.
fn own_intensity(settings: &Settings, universe: &Universe, id: usize) -> f32 {
    let name = universe.catalog.get(id).map_or("", |o| o.name());
    settings.intensity_for(name, universe.catalog_intensity(id))
}

/// Labels for the objects that look largest from here (up to 24), in points.
fn labels(
    universe: &Universe,
    camera: &Camera,
    size: [u32; 2],
    scale: f64,
    in_view: &[u32],
) -> Vec<([f32; 2], String)> {
    let mut scored: Vec<(f64, usize)> = in_view
        .iter()
        .filter_map(|&i| {
            let o = universe.catalog.get(i as usize)?;
            let d = o.position_ly.distance(camera.position_ly).max(1e-9);
            Some((o.radius_ly / d, i as usize))
        })
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let view_from_world = camera.orientation.inverse();
    let t = (camera.fov_y_rad * 0.5).tan();
    let (w, h) = (size[0] as f64, size[1] as f64);
    scored
        .into_iter()
        .take(24)
        .filter_map(|(_, id)| {
            let o = universe.catalog.get(id)?;
            let v = view_from_world * (o.position_ly - camera.position_ly);
            if v.z >= 0.0 {
                return None;
            }
            let x = (v.x / -v.z / (t * w / h) + 1.0) * 0.5 * w;
            let y = (1.0 - v.y / -v.z / t) * 0.5 * h;
            Some((
                [(x / scale) as f32, (y / scale) as f32],
                o.name().to_owned(),
            ))
        })
        .collect()
}

fn screenshot_path() -> PathBuf {
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    PathBuf::from(format!("nebulon-{stamp}.png"))
}
