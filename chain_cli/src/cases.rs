//! A batch's table, as data: the columns of `cases.csv` and one case's row, which the
//! batch writes and the report reads (neither depends on the other for them).

/// The results columns of `cases.csv`, after id, name, status, error, wall_time_s and the
/// overridden keys. Tensions are the pin forces' magnitudes at the right end (the
/// fairlead, node N + 1) and the left end (the anchor, node 1) over the output rows (N).
pub const RESULT_COLUMNS: &[&str] = &[
    "fairlead_tension_max",
    "fairlead_tension_min",
    "fairlead_tension_mean",
    "fairlead_tension_std",
    "anchor_tension_max",
    "anchor_tension_min",
    "anchor_tension_mean",
    "anchor_tension_std",
    "largest_snap_impulse",
    "landings",
    "lift_offs",
    "slacks",
    "snaps",
    "lying_length_min",
    "lying_length_max",
    "largest_elastic_peak",
];

/// One case's row of `cases.csv`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CaseRow {
    pub id: String,
    pub name: String,
    /// `completed` or `failed`.
    pub status: String,
    pub error: Option<String>,
    pub wall_time_s: f64,
    /// The overridden keys' values ([`chain_core::batch::value_text`]).
    pub overrides: Vec<(String, String)>,
    /// [`RESULT_COLUMNS`]' values (None where the run has none: no slack, no bed).
    pub results: Vec<Option<f64>>,
}
