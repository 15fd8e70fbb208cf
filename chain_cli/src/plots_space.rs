//! The figures of a run in space (plotters, SVG backend): an elevation in the vertical
//! plane through the ends at t = 0 and a plan view, of the initial shape, the snapshots
//! and the right end's path; the end forces' three components and the plotted node's
//! three displacements against time. The elevation and the plan are the planar figures
//! ([`crate::plots`]) of the rows projected onto those planes.

use std::path::Path;

use chain_core::run::Row;
use plotters::prelude::*;

use crate::plots::{
    PLANE_AXES, PlotData, initial_shape_with, right_end_panel, snapshots_with, time_panel,
};

type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// The axes of the elevation: s along the horizontal of the ends' vertical plane, z up.
const ELEVATION_AXES: [&str; 2] = ["s (m), along the vertical plane of the ends", "z (m)"];

/// A bounded sample of a run in space for the figures (as [`PlotData`] for the plane).
#[derive(Clone, Debug)]
pub struct SpacePlots {
    /// The elevation's origin (the left end's x, y at t = 0) and horizontal direction u:
    /// s = (p_h - origin) . u.
    origin: [f64; 2],
    direction: [f64; 2],
    /// The rows projected onto the elevation (s, z) and the plan (x, y).
    pub elevation: PlotData,
    pub plan: PlotData,
    /// t, right end (x, y, z), left pin force F_1 (x, y, z), right F_{N+1}, plotted node.
    pub series: Vec<[f64; 13]>,
    initial: Vec<[f64; 3]>,
    node: usize,
    /// Reused buffers of the projections of one row.
    elevation_nodes: Vec<[f64; 2]>,
    plan_nodes: Vec<[f64; 2]>,
    no_forces: Vec<[f64; 2]>,
}

impl SpacePlots {
    /// The figures' samples of a run from the nodes `initial`, plotting node `node`, with
    /// room for `series` samples and `snapshots` snapshots. The elevation's plane is the
    /// one through the ends at t = 0 (the x-z plane when they lie on one vertical).
    pub fn with_capacity(
        initial: &[[f64; 3]],
        node: usize,
        series: usize,
        snapshots: usize,
    ) -> Self {
        let (first, last) = (initial[0], initial[initial.len() - 1]);
        let (dx, dy) = (last[0] - first[0], last[1] - first[1]);
        let span = dx.hypot(dy);
        let direction = if span > 0.0 {
            [dx / span, dy / span]
        } else {
            [1.0, 0.0]
        };
        let mut p = Self {
            origin: [first[0], first[1]],
            direction,
            elevation: PlotData::with_capacity(&[], node, series, snapshots),
            plan: PlotData::with_capacity(&[], node, series, snapshots),
            series: Vec::with_capacity(series),
            initial: initial.to_vec(),
            node,
            elevation_nodes: vec![[0.0; 2]; initial.len()],
            plan_nodes: vec![[0.0; 2]; initial.len()],
            no_forces: vec![[0.0; 2]; initial.len()],
        };
        p.project(initial);
        p.elevation.initial = p.elevation_nodes.clone();
        p.plan.initial = p.plan_nodes.clone();
        p
    }

    /// The nodes `nodes` in the elevation's and the plan's coordinates, into the buffers.
    fn project(&mut self, nodes: &[[f64; 3]]) {
        let ([ox, oy], [ux, uy]) = (self.origin, self.direction);
        for (k, p) in nodes.iter().enumerate() {
            self.elevation_nodes[k] = [(p[0] - ox) * ux + (p[1] - oy) * uy, p[2]];
            self.plan_nodes[k] = [p[0], p[1]];
        }
    }

    /// Hands `each` the row projected onto the elevation and onto the plan.
    fn with_projections(&mut self, row: &Row<'_, 3>, each: impl Fn(&mut PlotData, &Row<'_>)) {
        self.project(row.nodes);
        let planar = |nodes| Row {
            t: row.t,
            nodes,
            forces: &self.no_forces,
            reactions: &[],
            tensions: &[],
            contact: &[],
            slack: &[],
        };
        each(&mut self.elevation, &planar(&self.elevation_nodes));
        each(&mut self.plan, &planar(&self.plan_nodes));
    }

    /// Samples one row for the curves.
    pub fn record(&mut self, row: &Row<'_, 3>) {
        let n = row.nodes.len() - 1;
        let (r, f0, fr, nd) = (
            row.nodes[n],
            row.forces[0],
            row.forces[n],
            row.nodes[self.node],
        );
        let mut s = [0.0; 13];
        s[0] = row.t;
        for (at, v) in [(1, r), (4, f0), (7, fr), (10, nd)] {
            s[at..at + 3].copy_from_slice(&v);
        }
        self.series.push(s);
        self.with_projections(row, |p, r| p.record(r));
    }

    /// Keeps one row as a snapshot of the chain.
    pub fn snapshot(&mut self, row: &Row<'_, 3>) {
        self.with_projections(row, |p, r| p.snapshot(r));
    }

    /// Keeps the latest row (buffers reused).
    pub fn remember(&mut self, row: &Row<'_, 3>) {
        self.with_projections(row, |p, r| p.remember(r));
    }

    /// Appends the last row to the snapshots if it is not the last one already.
    pub fn finish(&mut self) {
        self.elevation.finish();
        self.plan.finish();
    }
}

/// Writes every figure of a run in space into `dir`.
pub fn draw_all(data: &SpacePlots, dir: &Path) -> PlotResult {
    initial_shape_with(
        &data.elevation,
        &dir.join("initial_shape.svg"),
        "Initial configuration, in the vertical plane through the ends",
        ELEVATION_AXES,
    )?;
    snapshots_with(
        &data.elevation,
        &dir.join("snapshots.svg"),
        "Chain motion, elevation in the vertical plane of the ends",
        ELEVATION_AXES,
    )?;
    snapshots_with(
        &data.plan,
        &dir.join("plan_view.svg"),
        "Chain motion, plan view",
        PLANE_AXES,
    )?;
    right_end(data, &dir.join("right_end_trajectory.svg"))?;
    end_forces(data, &dir.join("end_forces.svg"))?;
    node_displacement(data, &dir.join("node_displacement.svg"))?;
    Ok(())
}

/// The right end's path in elevation (left) and in plan (right).
fn right_end(data: &SpacePlots, path: &Path) -> PlotResult {
    let root = SVGBackend::new(path, (1400, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 2));
    right_end_panel(
        &panels[0],
        &data.elevation,
        "Right end, elevation (prescribed)",
        ELEVATION_AXES,
        (600.0, 480.0),
    )?;
    right_end_panel(
        &panels[1],
        &data.plan,
        "Right end, plan (prescribed)",
        PLANE_AXES,
        (600.0, 480.0),
    )?;
    root.present()?;
    Ok(())
}

/// The end forces' x, y and z components against time (right end above, left below).
fn end_forces(data: &SpacePlots, path: &Path) -> PlotResult {
    let root = SVGBackend::new(path, (900, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let last = data.initial.len();
    let names = ["x", "y", "z"].map(|c| format!("F{c}{last}"));
    time_panel(
        &panels[0],
        &format!("Right end: the support pushes the chain with F{last}"),
        "force (N)",
        &data.series,
        &[
            (7, names[0].as_str(), BLUE),
            (8, names[1].as_str(), GREEN),
            (9, names[2].as_str(), RED),
        ],
    )?;
    time_panel(
        &panels[1],
        "Left end: the support pushes the chain with -F1",
        "force (N)",
        &data.series,
        &[(4, "Fx1", BLUE), (5, "Fy1", GREEN), (6, "Fz1", RED)],
    )?;
    root.present()?;
    Ok(())
}

/// The plotted node's displacements along x, y and z against time.
fn node_displacement(data: &SpacePlots, path: &Path) -> PlotResult {
    let root = SVGBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let start = data.initial[data.node];
    let shifted: Vec<[f64; 13]> = data
        .series
        .iter()
        .map(|r| {
            let mut r = *r;
            for i in 0..3 {
                r[10 + i] -= start[i];
            }
            r
        })
        .collect();
    time_panel(
        &root,
        &format!("Displacements of node {}", data.node + 1),
        "displacement (m)",
        &shifted,
        &[(10, "x", BLUE), (11, "y", GREEN), (12, "z", RED)],
    )?;
    root.present()?;
    Ok(())
}
