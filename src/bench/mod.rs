//! The measurements behind `nebulon bench …`: each runs its variants side by side in one
//! process and reports ratios, as a table on stderr and as JSON on stdout with `--json`.
//! Speed targets live here, never in timed tests.

use std::path::PathBuf;

use crate::volume::Preset;
use crate::volume::generate::{GENERATOR_VERSION, generate_to_file};

pub mod accuracy;
pub mod load;
pub mod octree;
pub mod render;

/// A preset volume of `size`, generated once into the cache (`bench-v{VERSION}-{size}/`)
/// and reused by every later benchmark run.
pub fn preset_volume(preset: Preset, size: u32) -> std::io::Result<PathBuf> {
    let dir = crate::volume::cache_dir().join(format!("bench-v{}-{size}", GENERATOR_VERSION));
    let path = dir.join(format!("{}.vol", preset.name()));
    if !path.exists() {
        std::fs::create_dir_all(&dir)?;
        log::info!(
            "generating {} at {size} voxels into {}",
            preset.name(),
            path.display()
        );
        generate_to_file(preset, size, &path, true)?;
    }
    Ok(path)
}

/// Median of a set of samples (empty: 0).
pub fn median(samples: &mut [f64]) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    samples.sort_by(|a, b| a.total_cmp(b));
    let n = samples.len();
    if n % 2 == 1 {
        samples[n / 2]
    } else {
        0.5 * (samples[n / 2 - 1] + samples[n / 2])
    }
}

/// This process's resident anonymous memory in KiB (`RssAnon` in /proc/self/status), or
/// `None` where that file does not exist.
pub fn rss_anon_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("RssAnon:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}
