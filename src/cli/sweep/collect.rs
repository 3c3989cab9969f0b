//! `cellflow collect DIR`: a sweep's points gathered into one table (a row
//! per point: its axis values, status, metrics and wall time), Markdown and
//! CSV, and a plot of a metric against an axis. Everything is read from the
//! folders (sweep.json, each point's summary.json and CSV files), so it runs
//! beside a sweep that is still going, or after a job array on a cluster.

use std::path::Path;

use super::Sweep;
use super::file::{Metric, PlotSpec};
use crate::cli::report::{Table, canvas, cell, legend, lines, read_columns, save_plot};

/// A metric's value at one point.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Number(f64),
    /// A summary.json field that is text.
    Text(String),
    /// Not there (yet): why.
    Missing(String),
}

/// One row of the table.
pub struct Row {
    pub status: String,
    pub metrics: Vec<Value>,
    /// Wall time spent stepping, over all of the point's processes [s].
    pub wall_time: Option<f64>,
}

/// Every point's row, in the sweep's order.
pub fn rows(sweep: &Sweep, dir: &Path) -> Vec<Row> {
    let now = std::time::SystemTime::now();
    sweep
        .points
        .iter()
        .map(|p| {
            let here = dir.join(&p.folder);
            let other = !p.scenario_hash.is_empty()
                && super::point::held_scenario(&here).is_some_and(|h| h != p.scenario_hash);
            if other {
                return Row {
                    status: "holds another scenario".into(),
                    metrics: vec![
                        Value::Missing("not this point's run".into());
                        sweep.metrics.len()
                    ],
                    wall_time: None,
                };
            }
            match crate::output::status::read(&here, now) {
                Err(_) if !here.join("manifest.json").exists() => Row {
                    status: "pending".into(),
                    metrics: vec![Value::Missing("not run".into()); sweep.metrics.len()],
                    wall_time: None,
                },
                Err(e) => Row {
                    status: format!("unreadable: {e}"),
                    metrics: vec![Value::Missing(e); sweep.metrics.len()],
                    wall_time: None,
                },
                Ok(s) => Row {
                    status: s.status,
                    metrics: sweep.metrics.iter().map(|m| metric(m, &here)).collect(),
                    wall_time: Some(s.wall_time),
                },
            }
        })
        .collect()
}

/// The value of metric `m` in run folder `dir`.
pub fn metric(m: &Metric, dir: &Path) -> Value {
    let got = match m {
        Metric::Summary { field, .. } => summary_field(dir, field),
        Metric::Last {
            file,
            column,
            filter,
            scale,
            ..
        } => columns(dir, file, filter, &[column]).and_then(|rows| {
            rows.last()
                .map(|r| Value::Number(scale * r[0]))
                .ok_or_else(|| format!("{file} has no rows yet"))
        }),
        Metric::Mean {
            file,
            column,
            filter,
            last,
            scale,
            ..
        } => columns(dir, file, filter, &["t", column]).and_then(|rows| {
            let (Some(a), Some(b)) = (rows.first(), rows.last()) else {
                return Err(format!("{file} has no rows yet"));
            };
            let from = b[0] - last * (b[0] - a[0]);
            let tail: Vec<f64> = rows.iter().filter(|r| r[0] >= from).map(|r| r[1]).collect();
            Ok(Value::Number(
                scale * tail.iter().sum::<f64>() / tail.len() as f64,
            ))
        }),
    };
    got.unwrap_or_else(Value::Missing)
}

fn columns(
    dir: &Path,
    file: &str,
    filter: &Option<(String, String)>,
    cols: &[&str],
) -> Result<Vec<Vec<f64>>, String> {
    let path = dir.join(file);
    if !path.exists() {
        return Err(format!("no {file}"));
    }
    read_columns(
        &path,
        filter.as_ref().map(|(k, v)| (k.as_str(), v.as_str())),
        cols,
    )
}

/// A summary.json field by its path: `.`-separated keys and `[k]` indices;
/// a key may itself hold dots (the counters' `System.name`), the longest
/// that matches is taken.
fn summary_field(dir: &Path, field: &str) -> Result<Value, String> {
    let path = dir.join("summary.json");
    let text = std::fs::read(&path).map_err(|_| "no summary.json yet".to_string())?;
    let root: serde_json::Value =
        serde_json::from_slice(&text).map_err(|e| format!("summary.json: {e}"))?;
    let v = lookup(&root, field).ok_or_else(|| format!("summary.json has no `{field}`"))?;
    match v {
        serde_json::Value::Number(n) => n
            .as_f64()
            .map(Value::Number)
            .ok_or_else(|| format!("`{field}` is not a number")),
        serde_json::Value::Bool(b) => Ok(Value::Number(f64::from(u8::from(*b)))),
        serde_json::Value::String(s) => Ok(Value::Text(s.clone())),
        _ => Err(format!("`{field}` is not a number or text")),
    }
}

fn lookup<'a>(v: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    if path.is_empty() {
        return Some(v);
    }
    if let Some(rest) = path.strip_prefix('[') {
        let (k, rest) = rest.split_once(']')?;
        let next = v.as_array()?.get(k.trim().parse::<usize>().ok()?)?;
        return lookup(next, rest.strip_prefix('.').unwrap_or(rest));
    }
    let map = v.as_object()?;
    // the longest key that the path starts with, up to a `.` or `[`
    let cuts = path
        .char_indices()
        .filter(|(_, c)| *c == '.' || *c == '[')
        .map(|(k, _)| k)
        .chain([path.len()]);
    let mut best = None;
    for k in cuts {
        if let Some(next) = map.get(&path[..k]) {
            best = Some((next, &path[k..]));
        }
    }
    let (next, rest) = best?;
    lookup(next, rest.strip_prefix('.').unwrap_or(rest))
}

/// A number to four significant digits for the Markdown table.
fn sig4(x: f64) -> String {
    let a = x.abs();
    if x == x.trunc() && a < 1e15 {
        format!("{x:.0}")
    } else if (1e-3..1e5).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.3e}")
    }
}

/// The table of `rows`, Markdown and CSV together.
pub fn table(sweep: &Sweep, rows: &[Row]) -> Table {
    let mut columns: Vec<(String, String)> = vec![("point".into(), "point".into())];
    columns.push((String::new(), "folder".into()));
    columns.extend(sweep.axes.iter().map(|a| (a.name.clone(), a.name.clone())));
    columns.push(("status".into(), "status".into()));
    columns.extend(
        sweep
            .metrics
            .iter()
            .map(|m| (m.name().to_string(), m.name().to_string())),
    );
    columns.push(("wall time [s]".into(), "wall_time_s".into()));
    let heads: Vec<(&str, &str)> = columns
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let preamble = format!(
        "# Sweep `{}`\n\nBase scenario `{}`, {} points ({:?} of the axes). Metrics: {}.\n\n",
        sweep.name,
        sweep.scenario.display(),
        sweep.points.len(),
        sweep.combine,
        describe_metrics(&sweep.metrics),
    );
    let mut t = Table::new(&preamble, &heads);
    for (p, r) in sweep.points.iter().zip(rows) {
        let mut cells = vec![cell(p.index, p.index), cell("", &p.folder)];
        cells.extend(p.labels.iter().map(|l| cell(l, csv_text(l))));
        cells.push(cell(&r.status, csv_text(&r.status)));
        for v in &r.metrics {
            cells.push(match v {
                Value::Number(x) => cell(sig4(*x), x),
                Value::Text(s) => cell(s, csv_text(s)),
                Value::Missing(why) => cell(format!("– ({why})"), ""),
            });
        }
        cells.push(match r.wall_time {
            Some(w) => cell(format!("{w:.1}"), w),
            None => cell("–", ""),
        });
        t.row(&cells);
    }
    t
}

/// A CSV field: quoted when it holds a comma or a quote.
fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn describe_metrics(metrics: &[Metric]) -> String {
    if metrics.is_empty() {
        return "none".into();
    }
    metrics
        .iter()
        .map(|m| match m {
            Metric::Summary { name, field } => format!("`{name}` summary.json `{field}`"),
            Metric::Last {
                name, file, column, ..
            } => format!("`{name}` last `{column}` of {file}"),
            Metric::Mean {
                name,
                file,
                column,
                last,
                ..
            } => format!(
                "`{name}` mean `{column}` of {file} over the last {:.0} % of the run",
                last * 100.0
            ),
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Writes `sweep.md`, `sweep.csv` and (with a plot) `sweep.png` into `dir`.
pub fn collect(sweep: &Sweep, dir: &Path, plot: Option<&PlotSpec>) -> Result<Vec<Row>, String> {
    let rows = rows(sweep, dir);
    table(sweep, &rows).write(dir, "sweep")?;
    if let Some(p) = plot.or(sweep.plot.as_ref()) {
        save_plot(&dir.join("sweep.png"), |path| draw(path, sweep, &rows, p))?;
    }
    Ok(rows)
}

/// Metric `p.y` against axis `p.x`: a line per combination of the other
/// axes' levels. A numeric axis is drawn to scale; any other at its
/// levels' positions, labelled.
fn draw(path: &Path, sweep: &Sweep, rows: &[Row], p: &PlotSpec) -> Result<(), String> {
    use plotters::prelude::*;
    let xa = sweep
        .axes
        .iter()
        .position(|a| a.name == p.x)
        .ok_or_else(|| format!("no axis `{}`", p.x))?;
    let ym = sweep
        .metrics
        .iter()
        .position(|m| m.name() == p.y)
        .ok_or_else(|| format!("no metric `{}`", p.y))?;
    let labels = &sweep.axes[xa].labels;
    let numeric: Option<Vec<f64>> = labels.iter().map(|l| l.parse::<f64>().ok()).collect();
    let x_of = |label: &str| -> f64 {
        let k = labels.iter().position(|l| l == label).unwrap_or(0);
        numeric.as_ref().map_or(k as f64, |v| v[k])
    };
    // the series: the points sharing the other axes' levels
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (pt, r) in sweep.points.iter().zip(rows) {
        let Value::Number(y) = r.metrics[ym] else {
            continue;
        };
        let key: Vec<String> = sweep
            .axes
            .iter()
            .zip(&pt.labels)
            .enumerate()
            .filter(|(k, _)| *k != xa)
            .map(|(_, (a, l))| format!("{}={l}", a.name))
            .collect();
        let key = if key.is_empty() {
            p.y.clone()
        } else {
            key.join(", ")
        };
        let x = x_of(&pt.labels[xa]);
        match series.iter_mut().find(|s| s.0 == key) {
            Some(s) => s.1.push((x, y)),
            None => series.push((key, vec![(x, y)])),
        }
    }
    for s in &mut series {
        s.1.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let pts = series.iter().flat_map(|s| s.1.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if x0 > x1 {
        // nothing collected yet: an empty frame over the axis's levels
        (x0, x1, y0, y1) = (x_of(&labels[0]), x_of(&labels[labels.len() - 1]), 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.08 * (b - a)
        } else {
            0.5 * a.abs().max(1.0)
        };
        (a - d)..(b + d)
    };
    let root = canvas(path, (900, 600))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{}: {} against {}", sweep.name, p.y, p.x),
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(pad(x0, x1), pad(y0, y1))
        .map_err(|e| e.to_string())?;
    let label_of = |x: &f64| match &numeric {
        // six decimals at most, no float noise (0.6000000000000001)
        Some(_) => {
            let t = format!("{x:.6}");
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        }
        None => {
            let k = x.round();
            if (x - k).abs() < 1e-9 && k >= 0.0 && (k as usize) < labels.len() {
                labels[k as usize].clone()
            } else {
                String::new()
            }
        }
    };
    chart
        .configure_mesh()
        .x_desc(&p.x)
        .y_desc(&p.y)
        .x_label_formatter(&label_of)
        .draw()
        .map_err(|e| e.to_string())?;
    lines(&mut chart, &series, true)?;
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Keys may hold dots (the counters' `System.name`): the longest key
    /// that matches is taken, and indices reach into arrays.
    #[test]
    fn summary_paths_reach_dotted_keys_and_indices() {
        let v = serde_json::json!({
            "steps": 7,
            "counters": {"OverlapCheck.min_wall_gap": {"last": 0.5}, "OverlapCheck": {"x": 1}},
            "cells": [{"angle": 0.1}, {"angle": 0.2}],
        });
        assert_eq!(lookup(&v, "steps"), Some(&serde_json::json!(7)));
        assert_eq!(
            lookup(&v, "counters.OverlapCheck.min_wall_gap.last"),
            Some(&serde_json::json!(0.5))
        );
        assert_eq!(
            lookup(&v, "counters.OverlapCheck.x"),
            Some(&serde_json::json!(1))
        );
        assert_eq!(lookup(&v, "cells[1].angle"), Some(&serde_json::json!(0.2)));
        assert_eq!(lookup(&v, "cells[2].angle"), None);
        assert_eq!(lookup(&v, "counters.Overlap"), None);
    }

    /// Integers print whole, others to four significant digits.
    #[test]
    fn table_numbers_have_four_significant_digits() {
        assert_eq!(sig4(365000.0), "365000");
        assert_eq!(sig4(17.83102861), "17.83");
        assert_eq!(sig4(0.478952757), "0.4790");
        assert_eq!(sig4(9.185e-5), "9.185e-5");
        assert_eq!(sig4(-2.5), "-2.500");
    }
}
