//! One run in its own folder, continued rather than repeated: the unit of a
//! sweep (and of `validate`, whose run lists are sweeps). A folder that
//! holds the same scenario (by the fingerprint of its resolved text) and
//! has ended is left as it is; one with a checkpoint is continued from it;
//! one without (a run killed before its first checkpoint) starts over.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use crate::output::{Existing, Outputs, scenario_hash};
use crate::prelude::*;
use crate::scenario::Loaded;
use crate::sim::{Observer, Status};

/// Where a run folder stands against the scenario it is to hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Folder {
    /// It holds this scenario's run, ended (done, or stopped by a system).
    Ended,
    /// It holds this scenario's run with a checkpoint: continue it.
    Resumable,
    /// Nothing to continue: no run, or this scenario's without a checkpoint.
    Fresh,
    /// It holds a run of another scenario.
    Other,
}

/// Whether a summary.json status has ended the run (`done`, `stopped`).
pub fn has_ended(summary: &serde_json::Value) -> bool {
    summary["status"] == "done" || summary["status"].get("stopped").is_some()
}

/// The fingerprint of the scenario run folder `dir` holds (its
/// scenario.ron), if it holds one.
pub fn held_scenario(dir: &Path) -> Option<String> {
    std::fs::read(dir.join("scenario.ron"))
        .ok()
        .map(|t| crate::output::fingerprint(&t))
}

/// How run folder `dir` stands against `loaded`.
pub fn folder_state(dir: &Path, loaded: &Loaded) -> Folder {
    let Some(held) = held_scenario(dir) else {
        return Folder::Fresh;
    };
    if held != scenario_hash(&loaded.setup) {
        return Folder::Other;
    }
    if !dir.join(crate::output::checkpoint::FILE).exists() {
        return Folder::Fresh;
    }
    let ended = std::fs::read(dir.join("summary.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .is_some_and(|v| has_ended(&v));
    if ended {
        Folder::Ended
    } else {
        Folder::Resumable
    }
}

/// Runs `loaded` in folder `dir` (standing as `state`, not `Ended`): from
/// its checkpoint when `Resumable`, else from the start, clearing what the
/// folder held. Ends after `steps` steps in all when given, else at the
/// scenario's stop; `interrupt` stops it after a step, with a checkpoint.
/// The threads are the current rayon pool's.
pub fn run_in_folder(
    dir: &Path,
    loaded: Loaded,
    state: Folder,
    steps: Option<u64>,
    interrupt: &AtomicBool,
    observer: &mut dyn Observer,
    registry: &Registry,
) -> Result<(Simulation, Status), String> {
    let threads = rayon::current_num_threads();
    let (mut sim, mut outputs) = if state == Folder::Resumable {
        crate::output::checkpoint::resume(dir, threads, registry)?
    } else {
        let sim = Simulation::new(loaded).map_err(|e| e.to_string())?;
        let o =
            Outputs::create(dir, &sim, threads, Existing::Overwrite).map_err(|e| e.to_string())?;
        (sim, o)
    };
    let total = steps.unwrap_or_else(|| sim.setup.time.total_steps());
    let status = sim
        .run(total, Some(&mut outputs), interrupt, observer)
        .map_err(|e| e.to_string())?;
    Ok((sim, status))
}
