//! The sweep file: its typed fields, and its expansion into points, each
//! a list of `--set` overrides of the base scenario, checked at load (every
//! point's scenario is resolved before anything runs).
//!
//! Errors are [`ScenarioError`]s naming the sweep file, the line and column
//! of the value at fault, its field path (`axes[1].values[2]`) and what was
//! expected; a point whose scenario does not resolve is named by the axis
//! value that made it.

use std::path::{Path, PathBuf};

use ron::value::RawValue;
use serde::{Deserialize, Serialize};

use crate::error::{Location, ScenarioError};
use crate::registry::{Registry, ron_options};
use crate::scenario::doc::{self, Doc, FieldPath};

/// A sweep file as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    /// The base scenario, relative to the sweep file.
    scenario: String,
    /// Overrides of every point, before the axes'.
    #[serde(default)]
    sets: Vec<String>,
    axes: Vec<AxisFile>,
    #[serde(default)]
    combine: Combine,
    #[serde(default)]
    metrics: Vec<Metric>,
    /// The plot of `collect`: a metric against an axis.
    #[serde(default)]
    plot: Option<PlotSpec>,
    #[serde(default)]
    slurm: Slurm,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
enum AxisFile {
    /// One scenario path over a list of values (RON values in the
    /// scenario's units, written as in the scenario: `0.7`, `DoNothing`,
    /// `(20.0, 7.0)`).
    Set {
        path: String,
        values: Vec<Box<RawValue>>,
        /// The column and folder label [default: the path's last field].
        #[serde(default)]
        name: Option<String>,
    },
    /// Named levels, each a list of overrides (`("III", ["fluid.left=DoNothing"])`).
    Levels {
        name: String,
        levels: Vec<(String, Vec<String>)>,
    },
}

/// How the axes combine into points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub enum Combine {
    /// Every combination, the last axis varying fastest.
    #[default]
    Product,
    /// The k-th value of every axis together (axes of one length).
    Zip,
}

/// A number collected from each point's run folder.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub enum Metric {
    /// A field of summary.json by its path (`steps`, `wall_time`,
    /// `cells[0].angle`, `counters.OverlapCheck.min_wall_gap.last`).
    Summary { name: String, field: String },
    /// The last value of a CSV column (of the rows whose column `filter.0`
    /// reads `filter.1`, when given), times `scale` (a unit, a sign).
    Last {
        name: String,
        file: String,
        column: String,
        #[serde(default)]
        filter: Option<(String, String)>,
        #[serde(default = "one")]
        scale: f64,
    },
    /// The mean of a CSV column over the rows of the last fraction `last`
    /// of the run's simulated time (by the `t` column), times `scale`.
    Mean {
        name: String,
        file: String,
        column: String,
        last: f64,
        #[serde(default)]
        filter: Option<(String, String)>,
        #[serde(default = "one")]
        scale: f64,
    },
}

fn one() -> f64 {
    1.0
}

impl Metric {
    pub fn name(&self) -> &str {
        match self {
            Metric::Summary { name, .. }
            | Metric::Last { name, .. }
            | Metric::Mean { name, .. } => name,
        }
    }
}

/// `collect`'s plot: metric `y` against axis `x` (a line per combination
/// of the other axes).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    pub x: String,
    pub y: String,
}

/// The job array's resources (`--slurm`).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Slurm {
    /// `--partition` [default: the cluster's].
    pub partition: Option<String>,
    /// `--time` per point, `HH:MM:SS` or `D-HH:MM:SS`.
    pub time: String,
    /// `--mem` per point (`4G`).
    pub memory: String,
    /// `--cpus-per-task`: the threads of each point.
    pub cpus: u32,
    /// More `#SBATCH` lines, as written (`--account=abc`).
    pub extra: Vec<String>,
}

impl Default for Slurm {
    fn default() -> Self {
        Slurm {
            partition: None,
            time: "01:00:00".into(),
            memory: "2G".into(),
            cpus: 1,
            extra: Vec::new(),
        }
    }
}

/// An axis, resolved: its levels' labels and overrides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    pub name: String,
    /// Where its levels are written: `values` or `levels`.
    #[serde(skip)]
    pub field: &'static str,
    pub labels: Vec<String>,
    /// The `--set` arguments of each level.
    pub sets: Vec<Vec<String>>,
}

/// One run of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub index: usize,
    /// Its run folder, under the sweep's folder.
    pub folder: String,
    /// Its level of each axis (labels, in axis order).
    pub labels: Vec<String>,
    /// Every override: the sweep's `sets`, then each axis's.
    pub sets: Vec<String>,
    /// The fingerprint of its resolved scenario (what its folder's
    /// scenario.ron must hash to; empty: not known).
    #[serde(default)]
    pub scenario_hash: String,
    /// Its run's estimated memory \[bytes\] ([`crate::sim::Loaded::memory_estimate`]).
    #[serde(default)]
    pub memory: u64,
}

/// A sweep file, checked and expanded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    /// The sweep file's stem: the default output folder's name.
    pub name: String,
    /// The base scenario (as found from the working folder).
    pub scenario: PathBuf,
    pub axes: Vec<Axis>,
    pub combine: Combine,
    pub points: Vec<Point>,
    pub metrics: Vec<Metric>,
    pub plot: Option<PlotSpec>,
    pub slurm: Slurm,
    /// The base scenario's text.
    #[serde(skip)]
    pub base_text: String,
}

/// Where a sweep's base scenario is read from.
#[derive(Clone, Copy)]
pub enum Base {
    /// The file, relative to the sweep file.
    Disk,
    /// The text this finds for the path (the scenarios shipped in the
    /// binary, for `validate`'s sweeps, which then run from any folder).
    Shipped(fn(&Path) -> Option<&'static str>),
}

/// The summary.json fields a metric can start from.
const SUMMARY_FIELDS: &[&str] = &[
    "scenario",
    "status",
    "steps",
    "simulated_time",
    "wall_time",
    "steps_per_second",
    "timing",
    "counters",
    "cells",
    "particles",
    "setup",
];

/// The columns of the CSV files every run writes (a system's own series,
/// `interface.csv`, are checked when collected).
pub fn csv_columns(file: &str) -> Option<&'static str> {
    crate::output::csv_header(file)
}

/// Reads and expands the sweep file `file`; every point's scenario is
/// loaded (so resolved and checked) with `registry`.
pub fn load(file: &Path, registry: &Registry) -> Result<Sweep, ScenarioError> {
    let src = std::fs::read_to_string(file).map_err(|source| ScenarioError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    let base_dir = file.parent().unwrap_or(Path::new(""));
    let name = file
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    load_str(file, &src, &name, base_dir, Base::Disk, registry)
}

/// [`load`] from text already read: `file` names it in errors, `name` is
/// the sweep's name and `base_dir` the folder its scenario path is
/// relative to; the base scenario is read from `base`.
pub fn load_str(
    file: &Path,
    src: &str,
    name: &str,
    base_dir: &Path,
    base: Base,
    registry: &Registry,
) -> Result<Sweep, ScenarioError> {
    let at = |path: &FieldPath, message: String| {
        let (line, col) = Doc::parse(src).map_or((1, 1), |d| d.position_of(path));
        ScenarioError::Invalid {
            file: file.to_path_buf(),
            location: Location::File { line, col },
            path: path.to_string(),
            message,
        }
    };
    let typed: SweepFile = ron_options().from_str(src).map_err(|e| {
        let off = doc::offset_of(src, e.span.start.line, e.span.start.col);
        let path = Doc::parse(src)
            .map(|d| d.path_at(off).to_string())
            .unwrap_or_default();
        ScenarioError::Invalid {
            file: file.to_path_buf(),
            location: Location::File {
                line: e.span.start.line,
                col: e.span.start.col,
            },
            path,
            message: e.code.to_string(),
        }
    })?;
    let root = FieldPath::default();
    let axes = resolve_axes(&typed.axes, typed.combine, &at)?;
    if axes.is_empty() {
        return Err(at(
            &root.clone().key("axes"),
            "no axes: expected at least one".into(),
        ));
    }
    if typed.combine == Combine::Zip
        && let Some(k) = axes
            .iter()
            .position(|a| a.labels.len() != axes[0].labels.len())
    {
        return Err(at(
            &root.clone().key("axes").index(k),
            format!(
                "zipped axes must have one length: axes[0] `{}` has {} values, axes[{k}] `{}` has {}",
                axes[0].name,
                axes[0].labels.len(),
                axes[k].name,
                axes[k].labels.len()
            ),
        ));
    }
    check_metrics(&typed.metrics, &axes, typed.plot.as_ref(), &at)?;
    let scenario = lexical(&base_dir.join(&typed.scenario));
    let cannot = |e: String| {
        at(
            &root.clone().key("scenario"),
            format!("cannot read the scenario {}: {e}", scenario.display()),
        )
    };
    let base_text = match base {
        Base::Disk => std::fs::read_to_string(&scenario).map_err(|e| cannot(e.to_string()))?,
        Base::Shipped(find) => find(&scenario)
            .ok_or_else(|| cannot("no such scenario is shipped".into()))?
            .to_string(),
    };
    let mut points = expand(&typed.sets, &axes, typed.combine);
    check_points(
        &scenario,
        &base_text,
        &typed.sets,
        &axes,
        &mut points,
        registry,
        &at,
    )?;
    Ok(Sweep {
        name: name.to_string(),
        scenario,
        axes,
        combine: typed.combine,
        points,
        metrics: typed.metrics,
        plot: typed.plot,
        slurm: typed.slurm,
        base_text,
    })
}

/// The axes with their labels and overrides; an empty axis, a repeated
/// name or (in a product) a repeated value is an error.
fn resolve_axes(
    file_axes: &[AxisFile],
    combine: Combine,
    at: &impl Fn(&FieldPath, String) -> ScenarioError,
) -> Result<Vec<Axis>, ScenarioError> {
    let mut axes: Vec<Axis> = Vec::new();
    for (i, a) in file_axes.iter().enumerate() {
        let here = FieldPath::default().key("axes").index(i);
        let axis = match a {
            AxisFile::Set { path, values, name } => {
                let field = FieldPath::parse(path)
                    .map_err(|m| at(&here.clone().key("path"), format!("bad path: {m}")))?;
                let name = name.clone().unwrap_or_else(|| last_key(&field));
                let labels: Vec<String> = values
                    .iter()
                    .map(|v| v.get_ron().trim().to_string())
                    .collect();
                Axis {
                    name,
                    field: "values",
                    sets: labels.iter().map(|v| vec![format!("{path}={v}")]).collect(),
                    labels,
                }
            }
            AxisFile::Levels { name, levels } => Axis {
                name: name.clone(),
                field: "levels",
                labels: levels.iter().map(|l| l.0.clone()).collect(),
                sets: levels.iter().map(|l| l.1.clone()).collect(),
            },
        };
        let values = here.clone().key(axis.field);
        if axis.labels.is_empty() {
            return Err(at(
                &values,
                format!("empty axis `{}`: expected at least one value", axis.name),
            ));
        }
        // a product of an axis with a repeated value repeats points (zipped
        // axes may repeat a value: the points differ in another axis)
        if combine == Combine::Product
            && let Some(j) =
                (1..axis.labels.len()).find(|&j| axis.labels[..j].contains(&axis.labels[j]))
        {
            return Err(at(
                &values.index(j),
                format!(
                    "`{}` repeats a value of axis `{}`",
                    axis.labels[j], axis.name
                ),
            ));
        }
        if !is_label(&axis.name) {
            return Err(at(
                &here.key("name"),
                format!(
                    "`{}`: expected a name of letters, digits and `_`",
                    axis.name
                ),
            ));
        }
        if axes.iter().any(|b| b.name == axis.name) {
            return Err(at(
                &here,
                format!("a second axis named `{}`: give it a `name`", axis.name),
            ));
        }
        axes.push(axis);
    }
    Ok(axes)
}

/// `p` with `a/../` and `./` taken out (by the text, not the file system).
fn lexical(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// The last field name of a path (`bodies[0].swelling_ratio` → `swelling_ratio`).
fn last_key(path: &FieldPath) -> String {
    path.0
        .iter()
        .rev()
        .find_map(|s| match s {
            doc::Seg::Key(k) => Some(k.clone()),
            doc::Seg::Index(_) => None,
        })
        .unwrap_or_default()
}

fn is_label(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Metric names unique and apart from the axes', each source known, and
/// the plot naming an axis and a metric.
fn check_metrics(
    metrics: &[Metric],
    axes: &[Axis],
    plot: Option<&PlotSpec>,
    at: &impl Fn(&FieldPath, String) -> ScenarioError,
) -> Result<(), ScenarioError> {
    for (i, m) in metrics.iter().enumerate() {
        let here = FieldPath::default().key("metrics").index(i);
        let name = m.name();
        if !is_label(name) {
            return Err(at(
                &here.key("name"),
                format!("`{name}`: expected a name of letters, digits and `_`"),
            ));
        }
        if metrics[..i].iter().any(|n| n.name() == name) || axes.iter().any(|a| a.name == name) {
            return Err(at(
                &here.key("name"),
                format!("`{name}` names a column twice"),
            ));
        }
        match m {
            Metric::Summary { field, .. } => {
                let head = field.split(['.', '[']).next().unwrap_or("");
                if !SUMMARY_FIELDS.contains(&head) {
                    return Err(at(
                        &here.key("field"),
                        format!(
                            "unknown summary.json field `{head}`; known: {}",
                            SUMMARY_FIELDS.join(", ")
                        ),
                    ));
                }
            }
            Metric::Last {
                file,
                column,
                filter,
                ..
            }
            | Metric::Mean {
                file,
                column,
                filter,
                ..
            } => {
                check_csv(file, column, filter.as_ref(), &here, at)?;
                if let Metric::Mean { last, .. } = m
                    && !(*last > 0.0 && *last <= 1.0)
                {
                    return Err(at(
                        &here.key("last"),
                        format!(
                            "{last}: expected the fraction of the run to average over, in (0, 1]"
                        ),
                    ));
                }
            }
        }
    }
    if let Some(p) = plot {
        check_plot(axes, metrics, p)
            .map_err(|(field, m)| at(&FieldPath::default().key("plot").key(field), m))?;
    }
    Ok(())
}

/// That plot `p` names an axis (`x`) and a metric (`y`); the error is the
/// field at fault and what it could name.
pub fn check_plot(
    axes: &[Axis],
    metrics: &[Metric],
    p: &PlotSpec,
) -> Result<(), (&'static str, String)> {
    if !axes.iter().any(|a| a.name == p.x) {
        let names: Vec<&str> = axes.iter().map(|a| a.name.as_str()).collect();
        return Err((
            "x",
            format!("`{}` is not an axis; axes: {}", p.x, names.join(", ")),
        ));
    }
    if !metrics.iter().any(|m| m.name() == p.y) {
        let names: Vec<&str> = metrics.iter().map(Metric::name).collect();
        return Err((
            "y",
            format!("`{}` is not a metric; metrics: {}", p.y, names.join(", ")),
        ));
    }
    Ok(())
}

/// A CSV metric's file and columns: a file every run writes must have them.
fn check_csv(
    file: &str,
    column: &str,
    filter: Option<&(String, String)>,
    here: &FieldPath,
    at: &impl Fn(&FieldPath, String) -> ScenarioError,
) -> Result<(), ScenarioError> {
    if !file.ends_with(".csv") || file.contains(['/', '\\']) {
        return Err(at(
            &here.clone().key("file"),
            format!("`{file}`: expected a CSV file of the run folder (cells.csv, domain.csv, …)"),
        ));
    }
    let Some(header) = csv_columns(file) else {
        return Ok(());
    };
    let cols: Vec<&str> = header.split(',').collect();
    for (field, c) in [("column", column)]
        .into_iter()
        .chain(filter.map(|f| ("filter", f.0.as_str())))
    {
        if !cols.contains(&c) {
            return Err(at(
                &here.clone().key(field),
                format!(
                    "{file} has no column `{c}`; its columns: {}",
                    cols.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// The points: every combination of the axes' levels (last fastest), or
/// their k-th levels together.
fn expand(common: &[String], axes: &[Axis], combine: Combine) -> Vec<Point> {
    let picks: Vec<Vec<usize>> = match combine {
        Combine::Zip => (0..axes[0].labels.len())
            .map(|k| vec![k; axes.len()])
            .collect(),
        Combine::Product => {
            let mut picks = vec![vec![]];
            for a in axes {
                picks = picks
                    .into_iter()
                    .flat_map(|p| {
                        (0..a.labels.len()).map(move |k| {
                            let mut q = p.clone();
                            q.push(k);
                            q
                        })
                    })
                    .collect();
            }
            picks
        }
    };
    picks
        .into_iter()
        .enumerate()
        .map(|(index, pick)| {
            let labels: Vec<String> = pick
                .iter()
                .zip(axes)
                .map(|(&k, a)| a.labels[k].clone())
                .collect();
            let mut sets = common.to_vec();
            for (&k, a) in pick.iter().zip(axes) {
                sets.extend(a.sets[k].iter().cloned());
            }
            let folder = axes
                .iter()
                .zip(&labels)
                .map(|(a, l)| format!("{}={}", a.name, folder_safe(l)))
                .collect::<Vec<_>>()
                .join("_");
            Point {
                index,
                folder,
                labels,
                sets,
                scenario_hash: String::new(),
                memory: 0,
            }
        })
        .collect()
}

/// A label as a file name: letters, digits and `.+-_` kept, runs of
/// anything else one `-`.
fn folder_safe(label: &str) -> String {
    let mut out = String::new();
    for c in label.chars() {
        if c.is_ascii_alphanumeric() || ".+-_".contains(c) {
            out.push(c);
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    let out = out.trim_matches('-').to_string();
    if out.is_empty() { "-".into() } else { out }
}

/// Every point's scenario resolves (its fingerprint and memory estimate are
/// kept), and no two
/// points share a folder. A bad override is named by the sweep value that
/// made it.
fn check_points(
    scenario: &Path,
    base: &str,
    common: &[String],
    axes: &[Axis],
    points: &mut [Point],
    registry: &Registry,
    at: &impl Fn(&FieldPath, String) -> ScenarioError,
) -> Result<(), ScenarioError> {
    // where each override was written: the sweep's sets, then the axes'
    let origin = |arg: &str| -> FieldPath {
        let root = FieldPath::default();
        if let Some(k) = common.iter().position(|s| s == arg) {
            return root.key("sets").index(k);
        }
        for (i, a) in axes.iter().enumerate() {
            if let Some(k) = a.sets.iter().position(|sets| sets.iter().any(|s| s == arg)) {
                return root.key("axes").index(i).key(a.field).index(k);
            }
        }
        root
    };
    let mut folders = std::collections::BTreeMap::new();
    for p in points {
        let loaded =
            crate::scenario::load_str(scenario, base, &p.sets, registry).map_err(|e| match e {
                ScenarioError::Invalid {
                    location: Location::Set(arg),
                    path,
                    message,
                    ..
                } => at(
                    &origin(&arg),
                    format!("point {} (`{arg}`): {path}: {message}", p.index),
                ),
                other => other,
            })?;
        p.scenario_hash = crate::output::scenario_hash(&loaded.setup);
        p.memory = loaded.memory_estimate();
        if let Some(q) = folders.insert(p.folder.clone(), p.index) {
            return Err(at(
                &FieldPath::default().key("axes"),
                format!(
                    "points {q} and {} would share the folder `{}`: make their labels differ",
                    p.index, p.folder
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Folder names keep a label's letters, digits and `.+-_`; anything
    /// else is one `-`.
    #[test]
    fn labels_become_file_names() {
        assert_eq!(folder_safe("0.7"), "0.7");
        assert_eq!(folder_safe("1e-5"), "1e-5");
        assert_eq!(folder_safe("n12_h64"), "n12_h64");
        assert_eq!(folder_safe("(20.0, 7.0)"), "20.0-7.0");
        assert_eq!(folder_safe("\"a/b\""), "a-b");
        assert_eq!(folder_safe("()"), "-");
    }

    #[test]
    fn parent_steps_are_taken_out_of_paths() {
        assert_eq!(
            lexical(Path::new("scenarios/sweeps/../tank_treading.ron")),
            Path::new("scenarios/tank_treading.ron")
        );
        assert_eq!(lexical(Path::new("./a/./b")), Path::new("a/b"));
        assert_eq!(lexical(Path::new("../a")), Path::new("../a"));
    }
}
