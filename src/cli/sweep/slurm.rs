//! `--slurm`: a sweep as a Slurm job array. `sweep.sbatch` is the array, one
//! task per point; task k runs `cellflow sweep SWEEP.ron --point k`, which
//! runs (or continues, or skips) point k alone. `collect.sbatch` runs
//! `cellflow collect` once every task has succeeded (`afterok`). Resources
//! come from the sweep file's `slurm` field. A task nearing its time limit
//! gets SIGTERM five minutes before it (`--signal=B:TERM@300`; the task's
//! shell is cellflow itself, by `exec`), stops after its step with a
//! checkpoint, and the resubmitted array continues it. The scripts name the binary,
//! the sweep file and the folder by absolute path, so they run from any
//! working folder on the cluster's shared file system.

use std::path::Path;

use super::Sweep;

/// A path as one shell word, single-quoted.
fn quoted(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// The absolute form of `p` (it need not exist).
fn absolute(p: &Path) -> Result<std::path::PathBuf, String> {
    std::path::absolute(p).map_err(|e| format!("{}: {e}", p.display()))
}

/// Writes `dir/sweep.sbatch` and `dir/collect.sbatch` for `sweep` read from
/// `file`, run by the binary `exe`; returns the command that submits both.
pub fn write(sweep: &Sweep, file: &Path, dir: &Path, exe: &Path) -> Result<String, String> {
    let (file, dir, exe) = (absolute(file)?, absolute(dir)?, absolute(exe)?);
    let logs = dir.join("slurm");
    std::fs::create_dir_all(&logs).map_err(|e| format!("{}: {e}", logs.display()))?;
    let s = &sweep.slurm;
    let mut head = format!("#!/bin/bash\n#SBATCH --job-name=cellflow-{}\n", sweep.name);
    if let Some(p) = &s.partition {
        head.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    for line in &s.extra {
        head.push_str(&format!("#SBATCH {line}\n"));
    }
    let array = format!(
        "{head}#SBATCH --array=0-{}\n#SBATCH --cpus-per-task={}\n#SBATCH --mem={}\n#SBATCH --time={}\n#SBATCH --output={}/point-%a.out\n\
         # SIGTERM 5 minutes before the time limit: the point stops after its step with a checkpoint\n\
         #SBATCH --signal=B:TERM@300\n\
         # one point of the sweep: run, continued from its checkpoint, or skipped if it has ended\n\
         exec {} sweep {} --out {} --point \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        sweep.points.len() - 1,
        s.cpus,
        s.memory,
        s.time,
        logs.display(),
        quoted(&exe),
        quoted(&file),
        quoted(&dir),
    );
    let collect = format!(
        "{head}#SBATCH --cpus-per-task=1\n#SBATCH --mem=1G\n#SBATCH --time=00:30:00\n#SBATCH --output={}/collect.out\n\
         # the table and plot of every point (after the array: --dependency=afterok)\n\
         exec {} collect {}\n",
        logs.display(),
        quoted(&exe),
        quoted(&dir),
    );
    let (a, c) = (dir.join("sweep.sbatch"), dir.join("collect.sbatch"));
    for (path, text) in [(&a, array), (&c, collect)] {
        crate::output::write_atomic(path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    // `--parsable` prints `jobid` or `jobid;cluster`
    Ok(format!(
        "jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:\"${{jid%%;*}}\" {}",
        quoted(&a),
        quoted(&c)
    ))
}
