//! Kept runs: a case's run folders copied into the repository, under
//! `docs/validation/<case>/runs/<folder>/`, so that runs of hours outlive
//! the machine that ran them (a new machine starts with no `out/`).
//!
//! `validate CASE --keep` copies each of the case's run folders that has a
//! checkpoint, ended or not, from the output folder: its manifest.json,
//! summary.json and scenario.ron as they are, and its time-series CSVs and
//! checkpoint gzipped (`cells.csv.gz`, `checkpoint.bin.gz`; a series is
//! about a quarter of its size so). Frames (png/, vtk/)
//! and the run lock stay behind. It runs nothing, so it can be called
//! beside the processes running the folders: the checkpoint is read first
//! (it is replaced atomically), then the series, which are at least as
//! long as at the checkpoint, and a resume cuts them back to it.
//!
//! A run that is still going keeps its whole checkpoint, to continue from.
//! An ended run's kept checkpoint has its grid fields zeroed (the fluid's
//! velocity, force and pressure and every system state of their size):
//! the tables read only its clock, bodies and counters, and the fields are
//! nine tenths of a checkpoint and all but incompressible (gzipped, a
//! tank-treading checkpoint is still 0.6 of its 1.3 MB, one with 68 cells
//! 2.6 of 5 MB; without them, 11 kB). Its bodies,
//! counters and clock are the run's own, so it is tabulated as the run
//! itself; it is marked so, and `run --resume` refuses to extend it
//! ([`checkpoint::FIELDS_LEFT_OUT`]).
//!
//! `validate CASE` on a machine whose output folder lacks a run folder
//! takes the kept one in its place when it holds the same scenario (the
//! resolved text's fingerprint, as the run folders themselves are
//! matched): an ended run is tabulated without running it again, a
//! checkpointed one continues from where it was kept. A folder that has
//! been started here is never overwritten.

use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};

use crate::output::checkpoint;
use crate::scenario::Loaded;
use crate::state::State;

/// The kept copies of `case`'s run folders, under the repository `root`.
pub fn kept_dir(root: &Path, case: &str) -> PathBuf {
    root.join(super::publish::PUBLISHED).join(case).join("runs")
}

/// How a run folder's file is kept: `Some(true)` gzipped (the series and
/// the checkpoint), `Some(false)` as it is (the small JSON and the
/// scenario), `None` not (the lock, temporaries).
fn packing(name: &str) -> Option<bool> {
    if name.ends_with(".csv") || name == checkpoint::FILE {
        Some(true)
    } else if name.ends_with(".json") || name.ends_with(".ron") {
        Some(false)
    } else {
        None
    }
}

/// One folder kept: its name, the step of its checkpoint, whether it has
/// ended, and the bytes it takes in the repository.
pub struct KeptFolder {
    pub folder: String,
    pub step: u64,
    pub ended: bool,
    pub bytes: u64,
}

/// Copies each of `folders` in `out` that has a checkpoint into `kept`
/// (replacing its earlier copy). Folders with no checkpoint yet are
/// skipped; returns what was kept.
pub fn keep(out: &Path, folders: &[String], kept: &Path) -> Result<Vec<KeptFolder>, String> {
    let mut done = Vec::new();
    for folder in folders {
        let from = out.join(folder);
        let ckpt = from.join(checkpoint::FILE);
        // read first: the series are then at least as long as it needs
        let Ok(raw) = std::fs::read(&ckpt) else {
            continue;
        };
        let (header, state) = checkpoint::decode(&raw, &ckpt)?;
        let summary: serde_json::Value = std::fs::read(from.join("summary.json"))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .unwrap_or_default();
        let ended = crate::cli::sweep::point::has_ended(&summary);
        let step = header.step;
        let raw = if ended {
            checkpoint::encode(header, &without_fields(&state)).map_err(|e| e.to_string())?
        } else {
            raw
        };
        let to = kept.join(folder);
        // a copy kept before holds nothing this one does not replace
        let _ = std::fs::remove_dir_all(&to);
        std::fs::create_dir_all(&to).map_err(|e| format!("{}: {e}", to.display()))?;
        let mut bytes = 0;
        let mut put = |name: &str, data: &[u8]| -> Result<(), String> {
            let (name, data) = match packing(name) {
                Some(true) => (format!("{name}.gz"), gzip(data)?),
                _ => (name.to_string(), data.to_vec()),
            };
            let path = to.join(name);
            crate::output::write_atomic(&path, &data).map_err(|e| e.to_string())?;
            bytes += data.len() as u64;
            Ok(())
        };
        put(checkpoint::FILE, &raw)?;
        let mut names: Vec<String> = std::fs::read_dir(&from)
            .map_err(|e| format!("{}: {e}", from.display()))?
            .filter_map(|e| e.ok())
            .filter(|e| e.path().is_file())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n != checkpoint::FILE && packing(n).is_some())
            .collect();
        names.sort();
        for name in &names {
            let path = from.join(name);
            let data = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            put(name, &data)?;
        }
        done.push(KeptFolder {
            folder: folder.clone(),
            step,
            ended,
            bytes,
        });
    }
    Ok(done)
}

/// Puts the kept copy of run folder `dir` (a folder of `kept`, by its
/// name) in its place, when `dir` has never been started (it holds no
/// scenario) and the copy holds `loaded`'s scenario. Returns whether it
/// did.
pub fn restore(kept: &Path, dir: &Path, loaded: &Loaded) -> Result<bool, String> {
    let Some(name) = dir.file_name() else {
        return Ok(false);
    };
    let from = kept.join(name);
    let packed = from.join(format!("{}.gz", checkpoint::FILE));
    let held = crate::cli::sweep::point::held_scenario;
    if held(dir).is_some()
        || held(&from) != Some(crate::output::scenario_hash(&loaded.setup))
        || !packed.is_file()
    {
        return Ok(false);
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let entries = std::fs::read_dir(&from).map_err(|e| format!("{}: {e}", from.display()))?;
    for e in entries.filter_map(|e| e.ok()) {
        let path = e.path();
        let stored = e.file_name().to_string_lossy().into_owned();
        let (name, zipped) = match stored.strip_suffix(".gz") {
            Some(n) => (n.to_string(), true),
            None => (stored.clone(), false),
        };
        // the checkpoint last: a folder restored half-way holds no
        // checkpoint, and so starts over rather than resuming from a
        // partial copy
        if name == checkpoint::FILE || packing(&name) != Some(zipped) {
            continue;
        }
        let data = std::fs::read(&path).map_err(|err| format!("{}: {err}", path.display()))?;
        let data = if zipped {
            gunzip(&data).map_err(|err| format!("{}: {err}", path.display()))?
        } else {
            data
        };
        crate::output::write_atomic(&dir.join(&name), &data).map_err(|e| e.to_string())?;
    }
    let raw = gunzip(&std::fs::read(&packed).map_err(|e| format!("{}: {e}", packed.display()))?)
        .map_err(|e| format!("{}: {e}", packed.display()))?;
    // its checksums are checked here, not when it is read hours later
    checkpoint::decode(&raw, &packed)?;
    crate::output::write_atomic(&dir.join(checkpoint::FILE), &raw).map_err(|e| e.to_string())?;
    Ok(true)
}

/// `state` with its grid fields zeroed: the fluid's sections and every
/// other section of one of their lengths, but the bodies'.
fn without_fields(state: &State) -> State {
    let grid: Vec<usize> = state
        .sections()
        .filter(|(name, _)| name.starts_with("fluid."))
        .map(|(_, v)| v.len())
        .collect();
    let mut slim = State::new();
    slim.put(checkpoint::FIELDS_LEFT_OUT, vec![1.0]);
    for (name, v) in state.sections() {
        let body = name.starts_with("cell.") || name.starts_with("particle.");
        if !body && grid.contains(&v.len()) {
            slim.put(name, vec![0.0; v.len()]);
        } else {
            slim.put(name, v.to_vec());
        }
    }
    slim
}

fn gzip(raw: &[u8]) -> Result<Vec<u8>, String> {
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    z.write_all(raw).map_err(|e| e.to_string())?;
    z.finish().map_err(|e| e.to_string())
}

fn gunzip(packed: &[u8]) -> Result<Vec<u8>, String> {
    let mut raw = Vec::new();
    flate2::read::GzDecoder::new(packed)
        .read_to_end(&mut raw)
        .map_err(|e| format!("not a gzip stream: {e}"))?;
    Ok(raw)
}
