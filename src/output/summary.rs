//! summary.json and manifest.json.

use std::io;
use std::path::Path;
use std::time::SystemTime;

use serde::{Deserialize, Serialize};

use crate::components::CellDiagnostics;
use crate::pipeline::TimingRow;
use crate::resources::Counters;
use crate::scenario::Setup;
use crate::sim::{Simulation, Status};

/// What is needed to reproduce a run from its folder alone.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub cellflow_version: String,
    /// [`crate::BUILD`] of the binary that started the run.
    #[serde(default)]
    pub build: String,
    pub scenario: String,
    /// FNV-1a 64 of the resolved scenario text (`scenario.ron`).
    pub scenario_hash: String,
    pub overrides: Vec<String>,
    pub threads: usize,
    pub started: String,
    pub ended: Option<String>,
    /// When, at which step, with how many threads and by which build the
    /// run was continued from a checkpoint.
    #[serde(default)]
    pub resumed: Vec<String>,
}

impl Manifest {
    pub fn read(dir: &Path) -> io::Result<Self> {
        let path = dir.join("manifest.json");
        let text = std::fs::read(&path)?;
        serde_json::from_slice(&text)
            .map_err(|e| io::Error::other(format!("{}: {e}", path.display())))
    }

    pub fn write(&self, dir: &Path) -> io::Result<()> {
        let json = serde_json::to_vec_pretty(self).map_err(io::Error::other)?;
        super::write_atomic(&dir.join("manifest.json"), &json)
    }
}

#[derive(Serialize)]
pub struct ParticleState {
    pub particle: u32,
    pub gx: f64,
    pub gy: f64,
    pub theta: f64,
    pub vx: f64,
    pub vy: f64,
    pub omega: f64,
}

#[derive(Serialize)]
pub struct CellState {
    pub cell: u32,
    #[serde(flatten)]
    pub diagnostics: CellDiagnostics,
}

/// The run at a glance: setup, progress, timing, final state.
#[derive(Serialize)]
pub struct Summary<'a> {
    pub scenario: &'a str,
    pub status: &'a Status,
    pub steps: u64,
    /// \[s\]
    pub simulated_time: f64,
    /// Wall time spent stepping \[s\].
    pub wall_time: f64,
    pub steps_per_second: f64,
    /// The median of this process's step wall times \[s\] (a resumed run
    /// counts its own steps only).
    pub median_step_seconds: Option<f64>,
    pub timing: Vec<TimingRow>,
    pub counters: &'a Counters,
    pub cells: Vec<CellState>,
    pub particles: Vec<ParticleState>,
    pub setup: &'a Setup,
}

impl<'a> Summary<'a> {
    pub fn of(sim: &'a Simulation, status: &'a Status) -> Self {
        let mut cells = Vec::new();
        sim.for_each_cell(|id, m| {
            cells.push(CellState {
                cell: id.0,
                diagnostics: CellDiagnostics::of(m, sim.res.params.shear_rate),
            })
        });
        let mut particles = Vec::new();
        sim.for_each_particle(|id, p| {
            particles.push(ParticleState {
                particle: id.0,
                gx: p.centre.x,
                gy: p.centre.y,
                theta: p.angle,
                vx: p.velocity.x,
                vy: p.velocity.y,
                omega: p.angular_velocity,
            })
        });
        let steps = sim.res.clock.step;
        Summary {
            scenario: &sim.setup.name,
            status,
            steps,
            simulated_time: sim.res.clock.time,
            wall_time: sim.wall_seconds,
            steps_per_second: if sim.wall_seconds > 0.0 {
                steps as f64 / sim.wall_seconds
            } else {
                0.0
            },
            median_step_seconds: sim.step_times.median(),
            timing: sim.pipeline.timings(),
            counters: &sim.res.counters,
            cells,
            particles,
            setup: &sim.setup,
        }
    }
}

/// FNV-1a, 64 bit: a stable fingerprint of a scenario text.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// `YYYY-MM-DDTHH:MM:SSZ` (UTC) for a system time.
pub fn utc_timestamp(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // civil-from-days (H. Hinnant's algorithm)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn timestamps_match_known_dates() {
        let at = |s| utc_timestamp(SystemTime::UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(at(1_796_913_000), "2026-12-10T14:30:00Z");
    }
}
