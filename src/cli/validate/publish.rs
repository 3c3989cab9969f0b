//! `validate CASE --publish`: the case's tables and plots copied from its
//! output folder into the repository (`docs/validation/<case>/`), with the
//! provenance of every run behind them, so the results of runs that took
//! hours outlive the machine that ran them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::Options;
use crate::output::utc_timestamp;

/// Where published results go, relative to the repository's root.
pub const PUBLISHED: &str = "docs/validation";

/// Copies the `.md`, `.csv` and `.png` files at the top of `opts.out` (the
/// case's tables and plots) into `root/docs/validation/<case>/`, replacing
/// what was there, and writes `PROVENANCE.md` beside them: the command,
/// the date, this build, and each run folder's builds (start and
/// resumes), threads, steps and wall time from its manifest and summary.
/// Returns the files written.
pub fn publish(case: &str, opts: &Options, root: &Path) -> Result<Vec<PathBuf>, String> {
    check_root(root)?;
    let dest = root.join(PUBLISHED).join(case);
    std::fs::create_dir_all(&dest).map_err(|e| format!("{}: {e}", dest.display()))?;
    let mut written = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&opts.out)
        .map_err(|e| format!("{}: {e}", opts.out.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .is_some_and(|x| x == "md" || x == "csv" || x == "png")
        })
        .collect();
    entries.sort();
    if entries.is_empty() {
        return Err(format!(
            "{}: no tables or plots to publish",
            opts.out.display()
        ));
    }
    for from in &entries {
        let to = dest.join(from.file_name().unwrap_or_default());
        let bytes = std::fs::read(from).map_err(|e| format!("{}: {e}", from.display()))?;
        crate::output::write_atomic(&to, &bytes).map_err(|e| format!("{}: {e}", to.display()))?;
        written.push(to);
    }
    let to = dest.join("PROVENANCE.md");
    crate::output::write_atomic(&to, provenance(case, opts).as_bytes())
        .map_err(|e| format!("{}: {e}", to.display()))?;
    written.push(to);
    Ok(written)
}

/// That `root` is a repository's root to publish into (it has `docs/`):
/// asked before the runs, not after hours of them.
pub fn check_root(root: &Path) -> Result<(), String> {
    if root.join("docs").is_dir() {
        Ok(())
    } else {
        Err(format!(
            "--publish writes into {PUBLISHED}/ of the repository, and {} has no docs/ folder: run it from the repository's root",
            root.display()
        ))
    }
}

/// The provenance note: how and when the results were made, by which builds.
fn provenance(case: &str, opts: &Options) -> String {
    let mut s = format!(
        "# {case}: provenance\n\n\
         Published by `cellflow validate {case} --publish{}` on {} by build {} from the runs in `{}`.\n\
         `cellflow validate {case}` reruns them (their wall times are in the table and VALIDATION.md).\n\n",
        opts.solver
            .map_or(String::new(), |s| format!(" --solver {s:?}")),
        utc_timestamp(std::time::SystemTime::now()),
        crate::BUILD,
        opts.out.display()
    );
    let folders = opts.folders.borrow();
    if folders.is_empty() {
        s.push_str(
            "The case runs in memory, with no run folders: every run is of the build above.\n",
        );
        return s;
    }
    s.push_str(
        "| run folder | build (start; resumes) | threads | started | ended | steps | wall s |\n|---|---|---|---|---|---|---|\n",
    );
    for f in folders.iter() {
        let dir = opts.out.join(f);
        let read = |name: &str| -> serde_json::Value {
            std::fs::read(dir.join(name))
                .ok()
                .and_then(|b| serde_json::from_slice(&b).ok())
                .unwrap_or_default()
        };
        let (m, sum) = (read("manifest.json"), read("summary.json"));
        let text = |v: &serde_json::Value| v.as_str().unwrap_or("–").to_string();
        let mut builds = text(&m["build"]);
        // a resume is recorded as "<time>, step <n>, <threads> threads, build <b>"
        for r in m["resumed"].as_array().into_iter().flatten() {
            if let Some(b) = r.as_str().and_then(|r| r.rsplit("build ").next()) {
                builds += &format!("; {b}");
            }
        }
        let _ = writeln!(
            s,
            "| {f} | {builds} | {} | {} | {} | {} | {} |",
            m["threads"],
            text(&m["started"]),
            text(&m["ended"]),
            sum["steps"],
            sum["wall_time"]
                .as_f64()
                .map_or("–".into(), |w| format!("{w:.0}"))
        );
    }
    s
}
