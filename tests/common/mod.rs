//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh, empty folder under the target's test temp dir.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the `cellflow` binary.
/// `cellflow ARGS` run in the folder `dir`.
pub fn cellflow_in(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cellflow"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

pub fn cellflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cellflow"))
        .args(args)
        .output()
        .expect("the cellflow binary runs")
}

/// Writes `text` as `s.ron` in a fresh folder `name` and runs it into
/// `name/out` (quietly, with `args` added); returns the output and the run folder.
pub fn run_scenario(name: &str, text: &str, args: &[&str]) -> (Output, PathBuf) {
    let dir = temp_dir(name);
    let f = dir.join("s.ron");
    std::fs::write(&f, text).unwrap();
    let o = dir.join("out");
    let all = run_args(&f, &o, args);
    (
        cellflow(&all.iter().map(String::as_str).collect::<Vec<_>>()),
        o,
    )
}

/// `run SCENARIO --quiet --out OUT [extra]`.
fn run_args(scenario: &Path, out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "run",
        scenario.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

/// Runs `cellflow` with `args` and asserts it exits 0; returns its stdout.
pub fn ok(args: &[&str]) -> String {
    let r = cellflow(args);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{args:?}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    String::from_utf8_lossy(&r.stdout).into_owned()
}

/// `cellflow run SCENARIO --quiet --out OUT [extra]`, which must succeed.
pub fn run_into(scenario: &Path, out: &Path, extra: &[&str]) {
    let args = run_args(scenario, out, extra);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
}

/// A child process that is killed (and reaped) when dropped, so that a
/// failing test leaves nothing running.
pub struct Reaper(pub std::process::Child);

impl Drop for Reaper {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl std::ops::Deref for Reaper {
    type Target = std::process::Child;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl std::ops::DerefMut for Reaper {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.0
    }
}

/// Polls `ready` (a marker the child writes: a file, a row count) until it
/// holds; fails, rather than waiting on, a child that ends first. No clock
/// is involved: the child's own progress ends the wait.
pub fn wait_until(child: &mut std::process::Child, what: &str, mut ready: impl FnMut() -> bool) {
    while !ready() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the process ended ({status}) before {what}");
        }
        std::thread::yield_now();
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

/// Sends `signal` (`-STOP`, `-CONT`, `-INT`, …) to process `pid`.
pub fn signal(pid: u32, signal: &str) {
    let sent = Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .unwrap();
    assert!(sent.success(), "kill {signal} {pid}");
}

/// `cellflow run SCENARIO --quiet --out OUT` in the background, its
/// stderr to `stderr`.
pub fn spawn_run_with(scenario: &Path, out: &Path, stderr: std::process::Stdio) -> Reaper {
    Reaper(
        Command::new(env!("CARGO_BIN_EXE_cellflow"))
            .args([
                "run",
                scenario.to_str().unwrap(),
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ])
            .stderr(stderr)
            .spawn()
            .unwrap(),
    )
}

/// [`spawn_run_with`], its stderr dropped.
pub fn spawn_run(scenario: &Path, out: &Path) -> Reaper {
    spawn_run_with(scenario, out, std::process::Stdio::null())
}

/// [`run_scenario`], asserting exit code 0; returns the run folder.
pub fn run_dir_ok(name: &str, text: &str) -> PathBuf {
    let (r, o) = run_scenario(name, text, &[]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    o
}

/// [`run_scenario`], asserting exit code 0; returns the run's summary.json.
pub fn run_ok(name: &str, text: &str) -> serde_json::Value {
    read_json(&run_dir_ok(name, text).join("summary.json"))
}

/// The JSON file at `path`.
pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// A small valid scenario; `{BODIES}`, `{TIME}` and `{SYSTEMS}` are filled in.
pub const BASE: &str = r#"// a test scenario
Scenario(
    name: "t",
    units: (base: Seed),
    domain: (size: (20.0, 10.0), h: 0.25),
    fluid: FreeDraining(drag: 1.0),
    materials: {"rbc": ()},
    bodies: [{BODIES}],
    systems: [{SYSTEMS}],
    time: ({TIME}),
    outputs: (csv: (every: Steps(5))),
)
"#;

pub fn scenario(bodies: &str, systems: &str, time: &str) -> String {
    BASE.replace("{BODIES}", bodies)
        .replace("{SYSTEMS}", systems)
        .replace("{TIME}", time)
}

/// Three cells, two of them stretched, of 40–60 nodes.
pub const THREE_CELLS: &str = r#"Cell(material: "rbc", radius: 2.0, nodes: 50, swelling_ratio: 0.7, centre: (4.0, 5.0), angle: 0.3, stretch: (1.1, 0.9)),
    Cell(material: "rbc", radius: 2.2, nodes: 60, swelling_ratio: 0.8, centre: (10.0, 5.0), angle: -1.0),
    Cell(material: "rbc", radius: 1.8, nodes: 40, centre: (16.0, 5.0), stretch: (1.2, 0.8))"#;

pub const ONE_CELL: &str = r#"Cell(material: "rbc", radius: 2.8, nodes: 40, centre: (10.0, 5.0))"#;

/// SplitMix64: a small seeded generator for reproducible random inputs.
#[allow(unused_imports)]
pub use cellflow::scenario::SplitMix as Rng;
