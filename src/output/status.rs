//! `cellflow status`: where each run folder below some folders stands, read
//! from its manifest.json and summary.json alone (nothing is run or locked,
//! so it is safe beside running processes).
//!
//! A run folder is a folder holding `manifest.json`. `summary.json` is
//! rewritten as the run goes, so a run killed without a chance to write its
//! end (SIGKILL, a session's end) still says `running` there; its
//! `run.lock` names a process that is gone, and the status says
//! `running, no process`.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use super::summary::Manifest;

/// One run folder's state.
#[derive(Clone, Debug)]
pub struct RunStatus {
    pub dir: PathBuf,
    pub scenario: String,
    /// summary.json's status (`running`, `done`, `interrupted`, or
    /// `stopped: …` / `failed: …` with the first clause of the reason),
    /// `started` before its first write, `running, no process` when no live
    /// process holds the folder's `run.lock`.
    pub status: String,
    pub steps: u64,
    /// \[s\]
    pub time: f64,
    /// The scenario's stop time \[s\], if any.
    pub stop: Option<f64>,
    /// Wall time spent stepping, over all of the run's processes \[s\].
    pub wall_time: f64,
    pub steps_per_second: f64,
    /// Seconds since summary.json (or manifest.json) was last written.
    pub age: f64,
    /// The builds that ran it: the start's, then each resume's that differs.
    pub builds: Vec<String>,
}

/// Every run folder at or below `roots`, sorted by path.
pub fn find_runs(roots: &[PathBuf]) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        if dir.join("manifest.json").is_file() {
            out.push(dir.to_path_buf());
        }
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        let mut subs: Vec<PathBuf> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.is_dir())
            .collect();
        subs.sort();
        for s in subs {
            walk(&s, out);
        }
    }
    let mut out = Vec::new();
    for r in roots {
        walk(r, &mut out);
    }
    out.sort();
    out.dedup();
    out
}

fn age_of(path: &Path, now: SystemTime) -> Option<f64> {
    let modified = std::fs::metadata(path).ok()?.modified().ok()?;
    Some(
        now.duration_since(modified)
            .map_or(0.0, |d| d.as_secs_f64()),
    )
}

/// Reads one run folder (an error names the file and what is wrong).
pub fn read(dir: &Path, now: SystemTime) -> Result<RunStatus, String> {
    let manifest = Manifest::read(dir).map_err(|e| e.to_string())?;
    let mut builds = vec![if manifest.build.is_empty() {
        "?".to_string()
    } else {
        manifest.build.clone()
    }];
    for r in &manifest.resumed {
        let b = r.rsplit_once(", build ").map_or("?", |(_, b)| b);
        if builds.last().map(String::as_str) != Some(b) {
            builds.push(b.to_string());
        }
    }
    let summary_path = dir.join("summary.json");
    let mut s = RunStatus {
        dir: dir.to_path_buf(),
        scenario: manifest.scenario.clone(),
        status: "started".into(),
        steps: 0,
        time: 0.0,
        stop: None,
        wall_time: 0.0,
        steps_per_second: 0.0,
        age: age_of(&dir.join("manifest.json"), now).unwrap_or(0.0),
        builds,
    };
    if let Ok(text) = std::fs::read(&summary_path) {
        let v: serde_json::Value = serde_json::from_slice(&text)
            .map_err(|e| format!("{}: {e}", summary_path.display()))?;
        s.status = match &v["status"] {
            serde_json::Value::String(x) => x.to_lowercase(),
            serde_json::Value::Object(m) => m
                .iter()
                .next()
                .map(|(k, why)| {
                    // the reason's first clause ("steady", "NaN in …")
                    let why = why.as_str().unwrap_or("");
                    let short = why.split_once(':').map_or(why, |(head, _)| head);
                    format!("{}: {short}", k.to_lowercase())
                })
                .unwrap_or_default(),
            _ => "?".into(),
        };
        s.scenario = v["scenario"].as_str().unwrap_or(&s.scenario).to_string();
        s.steps = v["steps"].as_u64().unwrap_or(0);
        s.time = v["simulated_time"].as_f64().unwrap_or(0.0);
        s.stop = v["setup"]["time"]["stop"].as_f64();
        s.wall_time = v["wall_time"].as_f64().unwrap_or(0.0);
        s.steps_per_second = v["steps_per_second"].as_f64().unwrap_or(0.0);
        s.age = age_of(&summary_path, now).unwrap_or(s.age);
    }
    if s.status == "running" && super::lock::holder(dir).is_none() {
        // killed before it could write its end (SIGKILL, a machine gone)
        s.status = "running, no process".into();
    }
    Ok(s)
}

fn duration(seconds: f64) -> String {
    if seconds < 120.0 {
        format!("{seconds:.0} s")
    } else if seconds < 7200.0 {
        format!("{:.0} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

/// A Markdown table of `runs`, paths shown relative to `base` where they
/// are below it.
pub fn table(runs: &[RunStatus], base: &Path) -> String {
    let mut out = String::from(
        "| run | scenario | status | steps | t / stop | wall | steps/s | last write | build |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let dir = r.dir.strip_prefix(base).unwrap_or(&r.dir);
        let progress = match r.stop {
            Some(stop) if stop > 0.0 => {
                format!(
                    "{:.4e} / {stop:.4e} s ({:.1} %)",
                    r.time,
                    100.0 * r.time / stop
                )
            }
            _ => format!("{:.4e} s", r.time),
        };
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.1} | {} ago | {} |\n",
            dir.display(),
            r.scenario,
            r.status,
            r.steps,
            progress,
            duration(r.wall_time),
            r.steps_per_second,
            duration(r.age),
            r.builds.join(" → "),
        ));
    }
    out
}
