//! GPU residency of nebula volumes (SPEC §5, thesis 5.2). Each frame [`Residency::update`]
//! takes the camera position and the nebulae near it (the octree's within-distance query)
//! and decides: load within `load_radius_ly` of a centre, unload beyond
//! `load_radius_ly · (1 + hysteresis)`, evict the least recently visible volume when the
//! GPU byte budget is exceeded. Loads run on one named worker thread that streams the
//! memory-mapped file into a texture; a frame never waits for the disk, a load that is no
//! longer wanted is cancelled, and a volume is never loaded twice at once.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use glam::DVec3;

use super::VolumeLocation;
use super::format::VolumeFile;
use crate::render::volume_texture::Upload;
use crate::render::{FrameRenderer, GpuContext, GpuVolume};

/// Residency tuning (all settings).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ResidencySettings {
    pub load_radius_ly: f64,
    pub hysteresis: f64,
    pub budget_bytes: u64,
}

impl Default for ResidencySettings {
    fn default() -> Self {
        Self {
            load_radius_ly: 250.0,
            hysteresis: 0.1,
            budget_bytes: 2 << 30,
        }
    }
}

impl ResidencySettings {
    pub fn unload_radius_ly(&self) -> f64 {
        self.load_radius_ly * (1.0 + self.hysteresis)
    }
}

/// A nebula the manager may load, identified by `id` (its catalog index).
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeSource {
    pub id: usize,
    pub name: String,
    pub center_ly: DVec3,
    pub location: VolumeLocation,
}

/// A nebula's state, for the HUD, logs and tests.
#[derive(Clone, Debug, PartialEq)]
pub enum SlotState {
    Loading {
        progress: f32,
    },
    Resident {
        bytes: u64,
        dims: [u32; 3],
    },
    /// Evicted for the budget while still in range; reloaded when it is visible again.
    Evicted,
    Failed {
        error: String,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct SlotStatus {
    pub id: usize,
    pub name: String,
    pub state: SlotState,
}

/// Counters over the manager's life (tests check them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResidencyCounters {
    pub loads_started: u64,
    pub loads_completed: u64,
    pub loads_cancelled: u64,
    pub loads_failed: u64,
    pub unloads: u64,
    pub evictions: u64,
    /// Times a load was requested for a volume that already had one in flight: always 0.
    pub duplicate_loads: u64,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResidencyStatus {
    pub slots: Vec<SlotStatus>,
    pub resident_bytes: u64,
    pub budget_bytes: u64,
    pub counters: ResidencyCounters,
}

impl ResidencyStatus {
    pub fn resident_count(&self) -> usize {
        self.slots
            .iter()
            .filter(|s| matches!(s.state, SlotState::Resident { .. }))
            .count()
    }
    pub fn loading_count(&self) -> usize {
        self.slots
            .iter()
            .filter(|s| matches!(s.state, SlotState::Loading { .. }))
            .count()
    }
}

enum Slot {
    Loading {
        job: Arc<JobControl>,
    },
    Resident {
        volume: Box<GpuVolume>,
        last_visible: u64,
    },
    Evicted,
    Failed {
        error: String,
    },
}

struct SlotEntry {
    source: VolumeSource,
    slot: Slot,
}

/// Shared between the manager and the worker for one load.
struct JobControl {
    cancel: AtomicBool,
    /// Progress 0–1 as f32 bits.
    progress: AtomicU32,
}

struct Job {
    id: usize,
    source: VolumeSource,
    control: Arc<JobControl>,
    budget_bytes: u64,
}

enum JobResult {
    Loaded { id: usize, volume: Box<GpuVolume> },
    Failed { id: usize, error: String },
    Cancelled { id: usize },
}

/// Keeps the volumes near the camera on the GPU.
pub struct Residency {
    settings: ResidencySettings,
    jobs: Option<Sender<Job>>,
    results: Receiver<JobResult>,
    worker: Option<JoinHandle<()>>,
    slots: HashMap<usize, SlotEntry>,
    frame: u64,
    counters: ResidencyCounters,
    /// Ids with a job on the worker, to prove no volume is ever loaded twice at once.
    in_flight: Arc<Mutex<Vec<usize>>>,
}

impl std::fmt::Debug for Residency {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Residency")
            .field("settings", &self.settings)
            .field("slots", &self.slots.len())
            .field("counters", &self.counters)
            .finish()
    }
}

impl Residency {
    pub fn new(
        ctx: &GpuContext,
        renderer: Arc<FrameRenderer>,
        settings: ResidencySettings,
    ) -> Self {
        let (job_tx, job_rx) = channel::<Job>();
        let (res_tx, res_rx) = channel::<JobResult>();
        let ctx = ctx.clone();
        let in_flight = Arc::new(Mutex::new(Vec::new()));
        let worker_in_flight = in_flight.clone();
        let worker = std::thread::Builder::new()
            .name("nebulon-volume-loader".into())
            .spawn(move || {
                for job in job_rx {
                    let id = job.id;
                    let result = run_job(&ctx, &renderer, job);
                    if let Ok(mut v) = worker_in_flight.lock() {
                        v.retain(|&x| x != id);
                    }
                    if res_tx.send(result).is_err() {
                        break;
                    }
                }
            })
            .expect("spawning the volume loader thread");
        Self {
            settings,
            jobs: Some(job_tx),
            results: res_rx,
            worker: Some(worker),
            slots: HashMap::new(),
            frame: 0,
            counters: ResidencyCounters::default(),
            in_flight,
        }
    }

    pub fn settings(&self) -> &ResidencySettings {
        &self.settings
    }

    pub fn set_settings(&mut self, settings: ResidencySettings) {
        self.settings = settings;
    }

    /// One frame's decisions. `nearby` are the nebulae the octree found within the unload
    /// radius (more are fine: distances are checked here); `visible(id)` says whether a
    /// nebula is in the view frustum this frame. Never blocks on I/O.
    pub fn update(
        &mut self,
        camera_ly: DVec3,
        nearby: impl IntoIterator<Item = VolumeSource>,
        visible: impl Fn(usize) -> bool,
    ) {
        self.frame += 1;
        self.drain_results();
        let load_r = self.settings.load_radius_ly;
        let unload_r = self.settings.unload_radius_ly();

        for source in nearby {
            let d = source.center_ly.distance(camera_ly);
            let id = source.id;
            match self.slots.get(&id).map(|e| &e.slot) {
                None if d <= load_r => self.start_load(source),
                // An evicted volume comes back when it is in view again.
                Some(Slot::Evicted) if visible(id) => {
                    self.slots.remove(&id);
                    self.start_load(source);
                }
                _ => {}
            }
        }

        // Unload or cancel whatever is now beyond the unload radius.
        let far: Vec<usize> = self
            .slots
            .iter()
            .filter(|(_, e)| e.source.center_ly.distance(camera_ly) > unload_r)
            .map(|(&id, _)| id)
            .collect();
        for id in far {
            if let Some(entry) = self.slots.remove(&id) {
                match entry.slot {
                    Slot::Loading { job } => {
                        job.cancel.store(true, Ordering::Relaxed);
                        // Keep a placeholder until the worker answers, so a quick return
                        // cannot start a second load of the same volume.
                        self.slots.insert(
                            id,
                            SlotEntry {
                                source: entry.source,
                                slot: Slot::Loading { job },
                            },
                        );
                    }
                    Slot::Resident { .. } => {
                        self.counters.unloads += 1;
                        log::info!(
                            "unloaded volume of {} (beyond {unload_r} ly)",
                            entry.source.name
                        );
                    }
                    Slot::Evicted | Slot::Failed { .. } => {}
                }
            }
        }

        for (id, entry) in &mut self.slots {
            if let Slot::Resident { last_visible, .. } = &mut entry.slot
                && visible(*id)
            {
                *last_visible = self.frame;
            }
        }
        self.enforce_budget();
    }

    fn start_load(&mut self, source: VolumeSource) {
        let id = source.id;
        if let Ok(mut v) = self.in_flight.lock() {
            if v.contains(&id) {
                self.counters.duplicate_loads += 1;
                return;
            }
            v.push(id);
        }
        let control = Arc::new(JobControl {
            cancel: AtomicBool::new(false),
            progress: AtomicU32::new(0f32.to_bits()),
        });
        log::info!(
            "loading volume of {} from {}",
            source.name,
            source.location.path().display()
        );
        self.counters.loads_started += 1;
        let job = Job {
            id,
            source: source.clone(),
            control: control.clone(),
            budget_bytes: self.settings.budget_bytes,
        };
        if let Some(tx) = &self.jobs
            && tx.send(job).is_ok()
        {
            self.slots.insert(
                id,
                SlotEntry {
                    source,
                    slot: Slot::Loading { job: control },
                },
            );
        }
    }

    fn drain_results(&mut self) {
        while let Ok(result) = self.results.try_recv() {
            self.handle(result);
        }
    }

    fn handle(&mut self, result: JobResult) {
        {
            match result {
                JobResult::Loaded { id, volume } => {
                    let Some(entry) = self.slots.get_mut(&id) else {
                        return;
                    };
                    let cancelled = match &entry.slot {
                        Slot::Loading { job } => job.cancel.load(Ordering::Relaxed),
                        _ => true,
                    };
                    if cancelled {
                        self.counters.loads_cancelled += 1;
                        self.slots.remove(&id);
                        return;
                    }
                    self.counters.loads_completed += 1;
                    log::info!(
                        "volume of {} resident: {}x{}x{}, {:.1} MiB",
                        entry.source.name,
                        volume.dims[0],
                        volume.dims[1],
                        volume.dims[2],
                        volume.bytes as f64 / (1 << 20) as f64
                    );
                    entry.slot = Slot::Resident {
                        volume,
                        last_visible: self.frame,
                    };
                }
                JobResult::Failed { id, error } => {
                    self.counters.loads_failed += 1;
                    if let Some(entry) = self.slots.get_mut(&id) {
                        let cancelled = matches!(&entry.slot, Slot::Loading { job } if job.cancel.load(Ordering::Relaxed));
                        if cancelled {
                            self.slots.remove(&id);
                        } else {
                            log::warn!("cannot load the volume of {}: {error}", entry.source.name);
                            entry.slot = Slot::Failed { error };
                        }
                    }
                }
                JobResult::Cancelled { id } => {
                    self.counters.loads_cancelled += 1;
                    self.slots.remove(&id);
                }
            }
        }
    }

    fn enforce_budget(&mut self) {
        loop {
            let total = self.resident_bytes();
            if total <= self.settings.budget_bytes {
                return;
            }
            // Least recently visible first; never the only resident volume.
            let victim = self
                .slots
                .iter()
                .filter_map(|(&id, e)| match e.slot {
                    Slot::Resident { last_visible, .. } => Some((last_visible, id)),
                    _ => None,
                })
                .min();
            let resident = self
                .slots
                .values()
                .filter(|e| matches!(e.slot, Slot::Resident { .. }))
                .count();
            match victim {
                Some((_, id)) if resident > 1 => {
                    if let Some(e) = self.slots.get_mut(&id) {
                        log::info!(
                            "evicted volume of {} (over the {} MiB budget)",
                            e.source.name,
                            self.settings.budget_bytes >> 20
                        );
                        e.slot = Slot::Evicted;
                        self.counters.evictions += 1;
                    }
                }
                _ => return,
            }
        }
    }

    /// Blocks until no load is in flight (headless use only: `nebulon shot`, tests).
    pub fn wait_idle(&mut self) {
        while self
            .slots
            .values()
            .any(|e| matches!(e.slot, Slot::Loading { .. }))
        {
            match self
                .results
                .recv_timeout(std::time::Duration::from_millis(50))
            {
                Ok(r) => self.handle(r),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return,
            }
        }
    }

    /// The resident volume of nebula `id`, if any.
    pub fn volume(&self, id: usize) -> Option<&GpuVolume> {
        match &self.slots.get(&id)?.slot {
            Slot::Resident { volume, .. } => Some(volume),
            _ => None,
        }
    }

    /// Every resident volume with its id.
    pub fn resident(&self) -> impl Iterator<Item = (usize, &GpuVolume)> {
        self.slots.iter().filter_map(|(&id, e)| match &e.slot {
            Slot::Resident { volume, .. } => Some((id, &**volume)),
            _ => None,
        })
    }

    pub fn resident_bytes(&self) -> u64 {
        self.resident().map(|(_, v)| v.bytes).sum()
    }

    pub fn status(&self) -> ResidencyStatus {
        let mut slots: Vec<SlotStatus> = self
            .slots
            .iter()
            .map(|(&id, e)| SlotStatus {
                id,
                name: e.source.name.clone(),
                state: match &e.slot {
                    Slot::Loading { job } => SlotState::Loading {
                        progress: f32::from_bits(job.progress.load(Ordering::Relaxed)),
                    },
                    Slot::Resident { volume, .. } => SlotState::Resident {
                        bytes: volume.bytes,
                        dims: volume.dims,
                    },
                    Slot::Evicted => SlotState::Evicted,
                    Slot::Failed { error } => SlotState::Failed {
                        error: error.clone(),
                    },
                },
            })
            .collect();
        slots.sort_by_key(|s| s.id);
        ResidencyStatus {
            slots,
            resident_bytes: self.resident_bytes(),
            budget_bytes: self.settings.budget_bytes,
            counters: self.counters,
        }
    }
}

impl Drop for Residency {
    fn drop(&mut self) {
        for e in self.slots.values() {
            if let Slot::Loading { job } = &e.slot {
                job.cancel.store(true, Ordering::Relaxed);
            }
        }
        self.jobs = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

fn run_job(ctx: &GpuContext, renderer: &FrameRenderer, job: Job) -> JobResult {
    let id = job.id;
    if job.control.cancel.load(Ordering::Relaxed) {
        return JobResult::Cancelled { id };
    }
    let started = Instant::now();
    if let Err(error) = job.source.location.materialize() {
        return JobResult::Failed { id, error };
    }
    let file = match VolumeFile::open(job.source.location.path()) {
        Ok(f) => f,
        Err(e) => {
            return JobResult::Failed {
                id,
                error: e.to_string(),
            };
        }
    };
    let control = job.control.clone();
    // The HUD reads the fraction; headless runs see a log line per quarter of a large load.
    let large = file.file_bytes() > 64 << 20;
    let name = job.source.name.clone();
    let quarter = AtomicU32::new(0);
    let progress = move |p: f32| {
        control.progress.store(p.to_bits(), Ordering::Relaxed);
        let q = (p * 4.0) as u32;
        if large && q > quarter.fetch_max(q, Ordering::Relaxed) && q < 4 {
            log::info!("loading the volume of {name}: {} %", q * 25);
        }
    };
    let upload = Upload {
        label: &job.source.name,
        dims: file.dims(),
        voxels: file.voxels(),
        budget_bytes: job.budget_bytes,
        progress: &progress,
        cancel: &job.control.cancel,
    };
    match GpuVolume::upload(ctx, &renderer.volumes, upload) {
        Ok(Some(volume)) => {
            let volume = Box::new(volume);
            let secs = started.elapsed().as_secs_f64();
            log::info!(
                "loaded {} ({:.1} MiB) in {:.2} s",
                file.path().display(),
                file.file_bytes() as f64 / (1 << 20) as f64,
                secs
            );
            JobResult::Loaded { id, volume }
        }
        Ok(None) => JobResult::Cancelled { id },
        Err(e) => JobResult::Failed {
            id,
            error: format!("{e}: {}", file.path().display()),
        },
    }
}
