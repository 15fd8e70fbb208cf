//! SVG plots reproducing the seed's figures for a scene (plotters, SVG backend).

use std::path::Path;

use chain_core::run::Row;
use plotters::prelude::*;

/// A bounded sample of a run for the plots: every row up to a stride chosen from the
/// planned number of rows, so memory stays bounded whatever the duration.
#[derive(Clone, Debug)]
pub struct PlotData {
    pub initial: Vec<[f64; 2]>,
    pub node: usize,
    /// t, right end (x, y), left (H1, V1), right (H, V), plotted node (x, y).
    pub series: Vec<[f64; 9]>,
    pub snapshots: Vec<(f64, Vec<[f64; 2]>)>,
    /// The last row seen, so the snapshots end at the end of the run.
    pub last: Option<(f64, Vec<[f64; 2]>)>,
}

impl PlotData {
    pub fn new(initial: &[[f64; 2]], node: usize) -> Self {
        Self {
            initial: initial.to_vec(),
            node,
            series: Vec::new(),
            snapshots: Vec::new(),
            last: None,
        }
    }
    /// Like [`PlotData::new`], with room for `series` samples and `snapshots` snapshots.
    pub fn with_capacity(
        initial: &[[f64; 2]],
        node: usize,
        series: usize,
        snapshots: usize,
    ) -> Self {
        let mut p = Self::new(initial, node);
        p.series.reserve_exact(series);
        p.snapshots.reserve_exact(snapshots + 1);
        p
    }
    pub fn record(&mut self, row: &Row) {
        let n = row.nodes.len() - 1;
        let (r, f0, fr, nd) = (
            row.nodes[n],
            row.forces[0],
            row.forces[n],
            row.nodes[self.node],
        );
        self.series
            .push([row.t, r[0], r[1], f0[0], f0[1], fr[0], fr[1], nd[0], nd[1]]);
    }
    pub fn snapshot(&mut self, row: &Row) {
        self.snapshots.push((row.t, row.nodes.to_vec()));
    }
    /// Keeps the latest row (buffer reused: no allocation per row).
    pub fn remember(&mut self, row: &Row) {
        match &mut self.last {
            Some((t, nodes)) => {
                *t = row.t;
                nodes.copy_from_slice(row.nodes);
            }
            None => self.last = Some((row.t, row.nodes.to_vec())),
        }
    }
    /// Appends the last row to the snapshots if it is not the last one already.
    pub fn finish(&mut self) {
        if let Some((t, nodes)) = self.last.take()
            && self.snapshots.last().is_none_or(|s| s.0 < t)
        {
            self.snapshots.push((t, nodes));
        }
    }
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;

pub(crate) fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 * (1.0 + lo.abs().max(hi.abs())));
    (lo - pad, hi + pad)
}

/// Equal-scale x and y ranges around a set of points, for a figure of aspect w:h.
pub(crate) fn equal_bounds(
    points: impl Iterator<Item = [f64; 2]> + Clone,
    w: f64,
    h: f64,
) -> ((f64, f64), (f64, f64)) {
    let (x0, x1) = bounds(points.clone().map(|p| p[0]));
    let (y0, y1) = bounds(points.map(|p| p[1]));
    let scale = ((x1 - x0) / w).max((y1 - y0) / h);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        (cx - scale * w / 2.0, cx + scale * w / 2.0),
        (cy - scale * h / 2.0, cy + scale * h / 2.0),
    )
}

const ORANGE: RGBColor = RGBColor(255, 140, 0);

/// Blue at s = 0 to orange at s = 1 (the seed's Fig. 5 colouring).
fn blue_to_orange(s: f64) -> RGBColor {
    let s = s.clamp(0.0, 1.0);
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * s).round() as u8;
    RGBColor(mix(0, ORANGE.0), mix(0, ORANGE.1), mix(255, ORANGE.2))
}

/// Writes every plot into `dir`.
pub fn draw_all(data: &PlotData, dir: &Path) -> PlotResult {
    initial_shape(data, &dir.join("initial_shape.svg"))?;
    right_end(data, &dir.join("right_end_trajectory.svg"))?;
    snapshots(data, &dir.join("snapshots.svg"))?;
    end_forces(data, &dir.join("end_forces.svg"))?;
    node_displacement(data, &dir.join("node_displacement.svg"))?;
    Ok(())
}

/// Fig. 3: the initial configuration.
fn initial_shape(data: &PlotData, path: &Path) -> PlotResult {
    initial_shape_with(data, path, "Initial configuration", PLANE_AXES)
}

/// The axes' descriptions of a figure of positions: x and y of the plane.
pub(crate) const PLANE_AXES: [&str; 2] = ["x (m)", "y (m)"];

/// The initial configuration of `data` under `caption`, its axes described by `axes`.
pub(crate) fn initial_shape_with(
    data: &PlotData,
    path: &Path,
    caption: &str,
    axes: [&str; 2],
) -> PlotResult {
    let (w, h) = (800u32, 600u32);
    let root = SVGBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let (xr, yr) = equal_bounds(data.initial.iter().copied(), 700.0, 480.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    chart
        .configure_mesh()
        .x_desc(axes[0])
        .y_desc(axes[1])
        .draw()?;
    let pts: Vec<(f64, f64)> = data.initial.iter().map(|p| (p[0], p[1])).collect();
    chart.draw_series(LineSeries::new(pts.clone(), &BLUE))?;
    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))?;
    root.present()?;
    Ok(())
}

/// Fig. 4: trajectory of the right end.
fn right_end(data: &PlotData, path: &Path) -> PlotResult {
    let root = SVGBackend::new(path, (800, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    right_end_panel(
        &root,
        data,
        "Right-end trajectory (prescribed)",
        PLANE_AXES,
        (700.0, 480.0),
    )?;
    root.present()?;
    Ok(())
}

/// The right end's path of `data` on `area`, equal scales for a plot of `size`.
pub(crate) fn right_end_panel(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    data: &PlotData,
    caption: &str,
    axes: [&str; 2],
    size: (f64, f64),
) -> PlotResult {
    let (xr, yr) = equal_bounds(data.series.iter().map(|r| [r[1], r[2]]), size.0, size.1);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    chart
        .configure_mesh()
        .x_desc(axes[0])
        .y_desc(axes[1])
        .draw()?;
    let pts: Vec<(f64, f64)> = data.series.iter().map(|r| (r[1], r[2])).collect();
    chart.draw_series(LineSeries::new(pts.clone(), &BLUE))?;
    let every = (pts.len() / 60).max(1);
    chart.draw_series(pts.iter().step_by(every).map(|&p| Circle::new(p, 3, BLUE)))?;
    Ok(())
}

/// Fig. 5: the chain at successive times, blue at the start to orange at the end.
fn snapshots(data: &PlotData, path: &Path) -> PlotResult {
    snapshots_with(data, path, "Chain motion", PLANE_AXES)
}

/// The snapshots of `data` with the right end's path, under `caption` (the times and
/// colours follow it), axes described by `axes`.
pub(crate) fn snapshots_with(
    data: &PlotData,
    path: &Path,
    caption: &str,
    axes: [&str; 2],
) -> PlotResult {
    let root = SVGBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let all = data
        .snapshots
        .iter()
        .flat_map(|(_, s)| s.iter().copied())
        .chain(data.initial.iter().copied());
    let (xr, yr) = equal_bounds(all, 800.0, 530.0);
    let t_end = data
        .snapshots
        .last()
        .map_or(1.0, |s| s.0)
        .max(f64::MIN_POSITIVE);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{caption}, t = 0 to {t_end} s (blue to orange)"),
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    chart
        .configure_mesh()
        .x_desc(axes[0])
        .y_desc(axes[1])
        .draw()?;
    for (t, nodes) in &data.snapshots {
        let color = blue_to_orange(t / t_end);
        chart.draw_series(LineSeries::new(nodes.iter().map(|p| (p[0], p[1])), &color))?;
    }
    let right: Vec<(f64, f64)> = data.series.iter().map(|r| (r[1], r[2])).collect();
    let every = (right.len() / 60).max(1);
    chart.draw_series(
        right
            .iter()
            .step_by(every)
            .map(|&p| Circle::new(p, 2, BLUE)),
    )?;
    root.present()?;
    Ok(())
}

/// Curves of columns of `series` (column 0: t) against time on `area`.
pub(crate) fn time_panel<R: AsRef<[f64]>>(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    caption: &str,
    y_desc: &str,
    series: &[R],
    curves: &[(usize, &str, RGBColor)],
) -> PlotResult {
    let (t0, t1) = bounds(series.iter().map(|r| r.as_ref()[0]));
    let (y0, y1) = bounds(
        series
            .iter()
            .flat_map(|r| curves.iter().map(move |c| r.as_ref()[c.0])),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(y_desc)
        .draw()?;
    for &(col, label, color) in curves {
        chart
            .draw_series(LineSeries::new(
                series.iter().map(|r| (r.as_ref()[0], r.as_ref()[col])),
                &color,
            ))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Figs. 6 and 8: end forces against time (right end above, left end below).
fn end_forces(data: &PlotData, path: &Path) -> PlotResult {
    let root = SVGBackend::new(path, (900, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let last = data.initial.len();
    let (h, v) = (format!("H{last}"), format!("V{last}"));
    time_panel(
        &panels[0],
        &format!("Right end: the support pushes the chain with ({h}, {v})"),
        "force (N)",
        &data.series,
        &[(5, h.as_str(), BLUE), (6, v.as_str(), RED)],
    )?;
    time_panel(
        &panels[1],
        "Left end: the support pushes the chain with (-H1, -V1)",
        "force (N)",
        &data.series,
        &[(3, "H1", BLUE), (4, "V1", RED)],
    )?;
    root.present()?;
    Ok(())
}

/// Fig. 7: horizontal and vertical displacements of the chosen node.
fn node_displacement(data: &PlotData, path: &Path) -> PlotResult {
    let root = SVGBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let k = data.node;
    let start = data.initial[k];
    let shifted = PlotData {
        initial: data.initial.clone(),
        node: k,
        series: data
            .series
            .iter()
            .map(|r| {
                let mut r = *r;
                r[7] -= start[0];
                r[8] -= start[1];
                r
            })
            .collect(),
        snapshots: Vec::new(),
        last: None,
    };
    time_panel(
        &root,
        &format!("Displacements of node {}", k + 1),
        "displacement (m)",
        &shifted.series,
        &[(7, "horizontal", BLUE), (8, "vertical", RED)],
    )?;
    root.present()?;
    Ok(())
}
