//! Checkpoint files: the whole state of a run, so that a run stopped (even killed)
//! continues with `cellflow run --resume DIR` and its outputs come out byte
//! for byte as an uninterrupted run's.
//!
//! `checkpoint.bin` in the run folder, replaced atomically each time:
//!
//! ```text
//! cellflow-checkpoint 2\n          magic and format version
//! {JSON header}\n                  scenario hash, step, the output writers'
//!                                  positions, the table of sections and
//!                                  each section's checksum
//! 0123456789abcdef\n               the header's checksum
//! f64 values, little-endian        each section's, in table order
//! ```
//!
//! The checksums (FNV-1a 64) are checked on reading: a damaged file (a bit
//! flipped on disk or in transit) is refused naming the header or the
//! section, instead of resuming with wrong numbers. A file of another format
//! version is refused naming both versions.
//!
//! Every float is in the binary part (exact); the JSON holds only integers
//! and strings, so the file reads the same on any machine. What is saved:
//! the clock, the window, the fluid's velocity, pressure and force, every
//! membrane's nodes, every particle's pose, velocity and loads, the counters
//! and timings, and each system's carried state ([`crate::System::save_state`]:
//! the pressure history of the solvers, the multipliers' warm start). User
//! resources in `Resources::user` are not saved.

use std::io;
use std::path::Path;

use crate::state::State;
use serde::{Deserialize, Serialize};

/// The format this build writes and reads (2: with checksums).
pub const FORMAT: u32 = 2;
const MAGIC: &str = "cellflow-checkpoint";
/// The file name inside a run folder.
pub const FILE: &str = "checkpoint.bin";

/// The JSON header.
#[derive(Debug, Serialize, Deserialize)]
pub struct Header {
    pub format: u32,
    pub cellflow_version: String,
    /// FNV-1a 64 of the resolved scenario text (as in manifest.json).
    pub scenario_hash: String,
    /// The step the state is at (after its outputs were written).
    pub step: u64,
    /// The output writers' positions (file lengths, frame counters).
    pub outputs: serde_json::Value,
    /// (name, number of f64) in file order.
    pub sections: Vec<(String, usize)>,
    /// FNV-1a 64 of each section's bytes, in hex, in file order.
    pub checksums: Vec<String>,
}

/// The checksum of `bytes`, as written in the file.
fn checksum(bytes: &[u8]) -> String {
    super::fingerprint(bytes)
}

/// Writes `state` with `header` (whose `sections` and `checksums` are
/// filled in here) to `dir/checkpoint.bin`, atomically.
pub fn write(dir: &Path, header: Header, state: &State) -> io::Result<()> {
    super::write_atomic(&dir.join(FILE), &encode(header, state)?)
}

/// The bytes of a checkpoint file holding `state` with `header` (whose
/// `sections` and `checksums` are filled in here).
pub fn encode(mut header: Header, state: &State) -> io::Result<Vec<u8>> {
    let data: Vec<Vec<u8>> = state
        .sections()
        .map(|(_, v)| v.iter().flat_map(|x| x.to_le_bytes()).collect())
        .collect();
    header.sections = state
        .sections()
        .map(|(k, v)| (k.to_string(), v.len()))
        .collect();
    header.checksums = data.iter().map(|d| checksum(d)).collect();
    let json = serde_json::to_string(&header).map_err(io::Error::other)?;
    let total: usize = data.iter().map(Vec::len).sum();
    let mut bytes = Vec::with_capacity(json.len() + 96 + total);
    bytes.extend_from_slice(format!("{MAGIC} {FORMAT}\n").as_bytes());
    bytes.extend_from_slice(json.as_bytes());
    bytes.push(b'\n');
    bytes.extend_from_slice(checksum(json.as_bytes()).as_bytes());
    bytes.push(b'\n');
    for d in &data {
        bytes.extend_from_slice(d);
    }
    Ok(bytes)
}

/// Reads `dir/checkpoint.bin`. Errors say what is wrong with the file.
pub fn read(dir: &Path) -> Result<(Header, State), String> {
    let path = dir.join(FILE);
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    decode(&bytes, &path)
}

/// The header and state in the bytes of checkpoint file `path` (named in
/// the errors, which say what is wrong with it).
pub fn decode(bytes: &[u8], path: &Path) -> Result<(Header, State), String> {
    let bad = |m: &str| format!("{}: {m}", path.display());
    let line_end = |from: usize| {
        bytes[from..]
            .iter()
            .position(|b| *b == b'\n')
            .map(|k| from + k)
    };
    let first = line_end(0).ok_or_else(|| bad("not a cellflow checkpoint"))?;
    let magic = std::str::from_utf8(&bytes[..first]).unwrap_or("");
    let version = magic
        .strip_prefix(MAGIC)
        .map(str::trim)
        .ok_or_else(|| bad("not a cellflow checkpoint"))?;
    if version != FORMAT.to_string() {
        return Err(bad(&format!(
            "checkpoint format {version}, this build reads format {FORMAT}"
        )));
    }
    let second = line_end(first + 1).ok_or_else(|| bad("truncated header"))?;
    let third = line_end(second + 1).ok_or_else(|| bad("truncated header"))?;
    let json = &bytes[first + 1..second];
    if bytes[second + 1..third] != *checksum(json).as_bytes() {
        return Err(bad("the header fails its checksum (the file is damaged)"));
    }
    let header: Header = serde_json::from_slice(json).map_err(|e| bad(&format!("header: {e}")))?;
    if header.checksums.len() != header.sections.len() {
        return Err(bad("the header's checksums do not match its sections"));
    }
    let mut at = third + 1;
    let mut state = State::new();
    for ((name, n), sum) in header.sections.iter().zip(&header.checksums) {
        let end = n
            .checked_mul(8)
            .and_then(|b| b.checked_add(at))
            .filter(|end| *end <= bytes.len())
            .ok_or_else(|| bad(&format!("truncated at section `{name}`")))?;
        if checksum(&bytes[at..end]) != *sum {
            return Err(bad(&format!(
                "section `{name}` fails its checksum (the file is damaged)"
            )));
        }
        let v = bytes[at..end]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        state.put(name.clone(), v);
        at = end;
    }
    if at != bytes.len() {
        return Err(bad("trailing bytes after the last section"));
    }
    Ok((header, state))
}

/// The section that marks a checkpoint whose grid fields were left out
/// (zeroed): an ended run's copy kept for its tables
/// (`validate --keep`), which [`restore`] reads and [`resume`] refuses.
pub const FIELDS_LEFT_OUT: &str = "kept.fields_left_out";

/// The simulation of run folder `dir`, rebuilt from `dir/scenario.ron` and
/// put back in the state of its checkpoint, with the checkpoint's header.
pub fn restore(
    dir: &Path,
    registry: &crate::registry::Registry,
) -> Result<(crate::Simulation, Header), String> {
    restore_state(dir, registry).map(|(sim, header, _)| (sim, header))
}

fn restore_state(
    dir: &Path,
    registry: &crate::registry::Registry,
) -> Result<(crate::Simulation, Header, State), String> {
    let file = dir.join("scenario.ron");
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
    let loaded =
        crate::scenario::load_str(&file, &text, &[], registry).map_err(|e| e.to_string())?;
    let mut sim = crate::Simulation::new(loaded).map_err(|e| e.to_string())?;
    let (header, state) = read(dir)?;
    let hash = crate::output::scenario_hash(&sim.setup);
    if header.scenario_hash != hash {
        return Err(format!(
            "{FILE} was written for scenario {} but scenario.ron is now {hash}",
            header.scenario_hash
        ));
    }
    sim.restore(&state).map_err(|m| format!("{FILE}: {m}"))?;
    if sim.res.clock.step != header.step {
        return Err(format!("{FILE}: inconsistent step"));
    }
    Ok((sim, header, state))
}

/// [`restore`], and the folder's outputs reopened to continue the run: its
/// time series cut back to their length at the checkpoint.
pub fn resume(
    dir: &Path,
    threads: usize,
    registry: &crate::registry::Registry,
) -> Result<(crate::Simulation, crate::output::Outputs), String> {
    let (sim, header, state) = restore_state(dir, registry)?;
    if state.get(FIELDS_LEFT_OUT).is_ok() {
        return Err(format!(
            "{}: the kept copy of an ended run, its fluid fields left out: it is tabulated, not continued (run the scenario afresh to go further)",
            dir.join(FILE).display()
        ));
    }
    let outputs = crate::output::Outputs::resume(dir, &sim, threads, &header.outputs)
        .map_err(|e| e.to_string())?;
    Ok((sim, outputs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn sections_round_trip_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("cellflow-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = State::new();
        s.put("a", vec![0.1, -0.0, f64::MIN_POSITIVE, 1e300]);
        s.put_vec2("b/c", &[DVec2::new(1.0 / 3.0, 2.0)]);
        let mut inner = State::new();
        inner.put("x", vec![7.0]);
        s.nest("sys", inner.clone());
        let header = Header {
            format: FORMAT,
            cellflow_version: "test".into(),
            scenario_hash: "0".into(),
            step: 5,
            outputs: serde_json::Value::Null,
            sections: Vec::new(),
            checksums: Vec::new(),
        };
        write(&dir, header, &s).unwrap();
        let (h, back) = read(&dir).unwrap();
        assert_eq!(h.step, 5);
        let bits = |s: &State| -> Vec<u64> {
            s.sections()
                .flat_map(|(_, v)| v.iter().map(|x| x.to_bits()))
                .collect()
        };
        assert_eq!(bits(&back), bits(&s));
        assert_eq!(back.sub("sys"), inner);
        // a truncated file is refused with a message, not a panic
        let path = dir.join(FILE);
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 3]).unwrap();
        assert!(read(&dir).unwrap_err().contains("truncated"));
        // every byte matters: each of its bits flipped, the file is refused
        // (before checksums, a flip in the data resumed with wrong numbers)
        for k in 0..bytes.len() {
            for bit in [0, 3, 7] {
                let mut b = bytes.clone();
                b[k] ^= 1 << bit;
                std::fs::write(&path, &b).unwrap();
                assert!(read(&dir).is_err(), "byte {k} bit {bit} flipped was read");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
