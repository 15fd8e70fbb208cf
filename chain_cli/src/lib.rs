//! The `chain` command's work: scene file in, streamed CSV files, summary.json and SVG
//! plots out.
//!
//! Output interface (kept stable; later versions only add):
//! * `nodes.csv`: `t,x1,y1,...,x{N+1},y{N+1}` (s, m), one row per output time;
//! * `forces.csv`: `t,H1,V1,...,H{N+1},V{N+1}` (s, N), pin forces in the seed's convention:
//!   the right support pushes the chain with (H{N+1}, V{N+1}), the left with (-H1, -V1);
//! * `summary.json`: the scene as understood, run statistics, warnings, status
//!   ([`Summary`]);
//! * with a `[seabed]`: `seabed.csv`, `t,touchdown_node,touchdown_x,touchdown_y,lying_length,resting_nodes`
//!   (the end of the run of nodes resting on the bed from the anchor: the left end if it
//!   rests there, else the right; empty fields when neither does; the length of the links
//!   with both nodes on the bed, m) and `reactions.csv`, `t,R1,...,R{N+1}` (the bed's
//!   upward reaction on each node, N);
//! * with `[slack]`: `tensions.csv`, `t,T1,...,TN` (each link's mean tension, N) and
//!   `slack.csv`, `t,slack_links,s1,...,sN` (1 for a slack link);
//! * with either: `events.csv`,
//!   `t,kind,index,impulse,energy_loss,end_work,left_impulse_h,left_impulse_v,right_impulse_h,right_impulse_v,elastic_peak`
//!   (landing, lift_off, slack, snap; the node or link number; the impact's impulse, N s;
//!   the energy it dissipated and the work of the ends' impulses, J; those impulses of
//!   (H1, V1) and (H{N+1}, V{N+1}), N s; with `chain.axial_stiffness`, an impact's elastic
//!   peak tension, N, [`chain_core::snap_load`], else empty), written as the events happen;
//! * `initial_shape.svg`, `right_end_trajectory.svg`, `snapshots.svg`, `end_forces.svg`,
//!   `node_displacement.svg`: the seed's Figs. 3 to 8 for the scene;
//! * `report.html` (unless `--no-report`): the page of [`report`], written last.
//!
//! Numbers are written with Rust's `{}` formatting of f64, which round-trips exactly.

mod cases;
mod error;
mod output;
mod plots;
mod plots_space;
mod run;

pub mod batch;
pub mod report;
pub mod summary;

pub use error::CliError;
pub use output::{Table, read_output};
pub use plots::PlotData;
pub use run::{
    Engine, Imported, Outcome, RunArgs, RunReport, import_moordyn, load_scene, run, run_scene,
};
pub use summary::Summary;
