//! The reports' building blocks, shared by `validate` and `collect`: a
//! Markdown and CSV table built together, CSV columns read back, and the
//! plots' canvas, chart, legend and palette, each written atomically.

use std::path::Path;

/// The columns `cols` (by header name) of the rows of CSV file `path`, as
/// numbers: every row, or with `filter = Some((key, value))` those whose
/// column `key` reads `value` (e.g. the rows of cell 0).
pub fn read_columns(
    path: &Path,
    filter: Option<(&str, &str)>,
    cols: &[&str],
) -> Result<Vec<Vec<f64>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let index = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column `{name}`", path.display()))
    };
    let key = filter.map(|(k, v)| index(k).map(|i| (i, v))).transpose()?;
    let idx: Vec<usize> = cols.iter().map(|c| index(c)).collect::<Result<_, _>>()?;
    let mut out = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != header.len() || key.is_some_and(|(k, v)| f[k] != v) {
            continue;
        }
        let row = idx
            .iter()
            .map(|i| {
                f[*i]
                    .parse::<f64>()
                    .map_err(|e| format!("{}: {e} in `{line}`", path.display()))
            })
            .collect::<Result<Vec<f64>, String>>()?;
        out.push(row);
    }
    Ok(out)
}

/// A Markdown and a CSV table built together, so their columns cannot
/// drift apart: a column is (Markdown header, CSV header) and a cell
/// (Markdown text, CSV text); an empty header leaves the column out of that
/// format.
pub struct Table {
    pub md: String,
    pub csv: String,
    columns: Vec<(bool, bool)>,
}

/// A table cell: `md` shown in the Markdown table, `csv` written to the CSV.
pub fn cell(md: impl std::fmt::Display, csv: impl std::fmt::Display) -> (String, String) {
    (md.to_string(), csv.to_string())
}

impl Table {
    /// A table under the Markdown `preamble` (title and notes).
    pub fn new(preamble: &str, columns: &[(&str, &str)]) -> Self {
        let md_cols: Vec<&str> = columns
            .iter()
            .map(|c| c.0)
            .filter(|h| !h.is_empty())
            .collect();
        let csv_cols: Vec<&str> = columns
            .iter()
            .map(|c| c.1)
            .filter(|h| !h.is_empty())
            .collect();
        Table {
            md: format!(
                "{preamble}| {} |\n|{}\n",
                md_cols.join(" | "),
                "---|".repeat(md_cols.len())
            ),
            csv: format!("{}\n", csv_cols.join(",")),
            columns: columns
                .iter()
                .map(|c| (!c.0.is_empty(), !c.1.is_empty()))
                .collect(),
        }
    }

    pub fn row(&mut self, cells: &[(String, String)]) {
        let pick = |md: bool| -> Vec<&str> {
            cells
                .iter()
                .zip(&self.columns)
                .filter(|(_, c)| if md { c.0 } else { c.1 })
                .map(|(v, _)| if md { v.0.as_str() } else { v.1.as_str() })
                .collect()
        };
        let (m, c) = (pick(true).join(" | "), pick(false).join(","));
        self.md.push_str(&format!("| {m} |\n"));
        self.csv.push_str(&format!("{c}\n"));
    }

    /// `dir/name.md` and `dir/name.csv`, atomically.
    pub fn write(&self, dir: &Path, name: &str) -> Result<(), String> {
        for (ext, text) in [("md", &self.md), ("csv", &self.csv)] {
            let path = dir.join(format!("{name}.{ext}"));
            crate::output::write_atomic(&path, text.as_bytes())
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
        Ok(())
    }
}

/// Draws a plot into `path` atomically ([`crate::output::replace_atomic`]):
/// `draw` renders into the file it is given. Errors name `path`.
pub fn save_plot(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), String> {
    crate::output::replace_atomic(path, |tmp| draw(tmp).map_err(std::io::Error::other))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The mean, smallest and largest of `values` (NaN for none).
pub fn stats(values: impl Iterator<Item = f64>) -> (f64, f64, f64) {
    let (sum, n, lo, hi) = values.fold(
        (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY),
        |(s, n, lo, hi), x| (s + x, n + 1, lo.min(x), hi.max(x)),
    );
    if n == 0 {
        (f64::NAN, f64::NAN, f64::NAN)
    } else {
        (sum / n as f64, lo, hi)
    }
}

/// Line colours of the plots' history panels.
pub const PALETTE: [plotters::style::RGBColor; 8] = [
    plotters::style::RED,
    plotters::style::BLUE,
    plotters::style::GREEN,
    plotters::style::MAGENTA,
    plotters::style::CYAN,
    plotters::style::BLACK,
    plotters::style::RGBColor(255, 128, 0),
    plotters::style::RGBColor(128, 0, 255),
];

/// A panel of time histories on `area`: one line per (label, points), from
/// t = 0 to the longest, colours from [`PALETTE`], legend lower right.
pub fn histories<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    y: std::ops::Range<f64>,
    axes: (&str, &str),
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let groups: Vec<(String, Vec<&[(f64, f64)]>)> = series
        .iter()
        .map(|(label, points)| (label.clone(), vec![points.as_slice()]))
        .collect();
    grouped_histories(area, caption, y, axes, &groups)
}

/// [`histories`] of groups of lines: each group's lines in one colour under
/// one legend entry (runs that lie on one line, told apart in the table).
pub fn grouped_histories<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    y: std::ops::Range<f64>,
    axes: (&str, &str),
    groups: &[(String, Vec<&[(f64, f64)]>)],
) -> Result<(), String> {
    use plotters::prelude::*;
    let end = groups
        .iter()
        .flat_map(|g| g.1.iter().filter_map(|l| l.last().map(|p| p.0)))
        .fold(1.0_f64, f64::max);
    let mut chart = chart(area, caption, 0.0..end, y, axes)?;
    for (k, (label, lines)) in groups.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        for (n, points) in lines.iter().enumerate() {
            let drawn = chart
                .draw_series(LineSeries::new(points.iter().copied(), c))
                .map_err(|e| e.to_string())?;
            if n == 0 {
                drawn
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
            }
        }
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

/// One labelled line per (label, points) on `chart`, colours from
/// [`PALETTE`], with a dot at each point when `dots`.
pub fn lines<'a, DB: plotters::prelude::DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    series: &[(String, Vec<(f64, f64)>)],
    dots: bool,
) -> Result<(), String> {
    use plotters::prelude::*;
    for (k, (label, points)) in series.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(points.iter().copied(), c))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        if dots {
            chart
                .draw_series(points.iter().map(|&q| Circle::new(q, 4, c.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// A white PNG canvas of `size` pixels at `path`, fonts registered.
pub fn canvas(
    path: &Path,
    size: (u32, u32),
) -> Result<
    plotters::prelude::DrawingArea<plotters::prelude::BitMapBackend<'_>, plotters::coord::Shift>,
    String,
> {
    use plotters::prelude::*;
    crate::output::png::register_font();
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    Ok(root)
}

/// The plots' chart: caption, margins, axes `x` × `y` with their labels, grid.
pub fn chart<'a, DB: plotters::prelude::DrawingBackend + 'a>(
    area: &'a plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    (x_desc, y_desc): (&str, &str),
) -> Result<Chart<'a, DB>, String> {
    use plotters::prelude::*;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// A chart of f64 against f64, as the reports draw them.
pub type Chart<'a, DB> = plotters::prelude::ChartContext<
    'a,
    DB,
    plotters::prelude::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// The legend box of `chart` at `position`.
pub fn legend<'a, DB: plotters::prelude::DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: plotters::prelude::SeriesLabelPosition,
) -> Result<(), String> {
    use plotters::prelude::*;
    chart
        .configure_series_labels()
        .background_style(WHITE)
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A column with one empty header appears in the other format only.
    #[test]
    fn table_keeps_markdown_and_csv_columns_apart() {
        let mut t = Table::new("# t\n\n", &[("a", "a"), ("", "b_raw"), ("c", "")]);
        t.row(&[cell("1.0", 1.0), cell("", 2.5), cell("+3 %", "")]);
        assert_eq!(t.md, "# t\n\n| a | c |\n|---|---|\n| 1.0 | +3 % |\n");
        assert_eq!(t.csv, "a,b_raw\n1,2.5\n");
    }
}
