//! Starts on the seabed: the initial velocities of a line partly lying on the bed whose
//! fairlead starts moving are those of least kinetic energy under every constraint active
//! at the start, the bed's one-sided: a resting node keeps zero vertical velocity unless the
//! start lifts it. Checked against an independent solution of that problem (a dense
//! active-set solve of the quadratic program with nalgebra, written here), on
//! `scenes/mooring_seabed.toml` (the fairlead heaving at 1.2 m/s) and on the same line with
//! the fairlead starting sideways.

mod common;

use chain_core::initial::initial_state;
use common::scene;
use nalgebra::{DMatrix, DVector};

/// min 1/2 v^T M v over the node velocities v (x, y interleaved), M the consistent mass
/// (link l: R_l/6 [[2, 1], [1, 2]] per coordinate), subject to the links' rates
/// d_l . (v_{l+1} - v_l) = 0, the ends' velocities, and vy_k >= 0 at the moving nodes on the
/// bed. Active set: every bed row held first; the most negative bed impulse is released
/// and the problem solved again, and a released node moving into the bed is held again,
/// until neither happens. Returns the velocities and the released nodes.
fn least_energy_start(
    nodes: &[[f64; 2]],
    masses: &[f64],
    ends: [[f64; 2]; 2],
    bed: f64,
) -> (Vec<[f64; 2]>, Vec<usize>) {
    let n = masses.len();
    let nz = 2 * (n + 1);
    let mut mass = DMatrix::<f64>::zeros(nz, nz);
    for (l, r) in masses.iter().enumerate() {
        for p in 0..2 {
            let (i, j) = (2 * l + p, 2 * (l + 1) + p);
            mass[(i, i)] += r / 3.0;
            mass[(j, j)] += r / 3.0;
            mass[(i, j)] += r / 6.0;
            mass[(j, i)] += r / 6.0;
        }
    }
    let on_bed: Vec<usize> = (1..n).filter(|&k| nodes[k][1] <= bed + 1e-9).collect();
    let mut held: Vec<bool> = vec![true; on_bed.len()];
    let mut released = Vec::new();
    for _round in 0..4 * n {
        // Rows: links, the two ends (x, y), the held bed nodes.
        let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
        for l in 0..n {
            let d = [nodes[l + 1][0] - nodes[l][0], nodes[l + 1][1] - nodes[l][1]];
            rows.push((
                vec![
                    (2 * l, -d[0]),
                    (2 * l + 1, -d[1]),
                    (2 * (l + 1), d[0]),
                    (2 * (l + 1) + 1, d[1]),
                ],
                0.0,
            ));
        }
        for (end, node) in ends.iter().zip([0, n]) {
            for (p, value) in end.iter().enumerate() {
                rows.push((vec![(2 * node + p, 1.0)], *value));
            }
        }
        let first_bed = rows.len();
        let held_nodes: Vec<usize> = on_bed
            .iter()
            .zip(&held)
            .filter(|(_, h)| **h)
            .map(|(k, _)| *k)
            .collect();
        for &k in &held_nodes {
            rows.push((vec![(2 * k + 1, 1.0)], 0.0));
        }
        let m = rows.len();
        let mut kkt = DMatrix::<f64>::zeros(nz + m, nz + m);
        kkt.view_mut((0, 0), (nz, nz)).copy_from(&mass);
        let mut rhs = DVector::<f64>::zeros(nz + m);
        for (i, (row, b)) in rows.iter().enumerate() {
            for &(c, v) in row {
                kkt[(nz + i, c)] = v;
                kkt[(c, nz + i)] = -v;
            }
            rhs[nz + i] = *b;
        }
        // M v - J^T lambda = 0: lambda of a bed row is the bed's impulse on the node (up).
        let sol = kkt.lu().solve(&rhs).expect("a regular KKT matrix");
        let v: Vec<[f64; 2]> = (0..=n).map(|k| [sol[2 * k], sol[2 * k + 1]]).collect();
        let impulses: Vec<f64> = (0..held_nodes.len())
            .map(|i| sol[nz + first_bed + i])
            .collect();
        let scale = impulses.iter().fold(0.0f64, |s, i| s.max(i.abs()));
        let worst = impulses
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.partial_cmp(b.1).unwrap());
        if let Some((i, &imp)) = worst
            && imp < -1e-9 * scale
        {
            let k = held_nodes[i];
            let idx = on_bed.iter().position(|&j| j == k).unwrap();
            held[idx] = false;
            released.push(k);
            continue;
        }
        // A released node moving into the bed is held again.
        let vmax = v
            .iter()
            .fold(0.0f64, |s, q| s.max(q[0].abs()).max(q[1].abs()));
        let back = on_bed
            .iter()
            .zip(&held)
            .filter(|(k, h)| !**h && v[**k][1] < -1e-9 * vmax)
            .map(|(k, _)| *k)
            .next();
        match back {
            Some(k) => {
                let idx = on_bed.iter().position(|&j| j == k).unwrap();
                held[idx] = true;
                released.retain(|&j| j != k);
            }
            None => return (v, released),
        }
    }
    panic!("the active set did not settle");
}

/// `scenes/mooring_seabed.toml` with the fairlead's motion replaced.
fn mooring(x: &str, y: &str) -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/mooring_seabed.toml"
    ))
    .unwrap()
    .replace("x = \"400\"", &format!("x = \"{x}\""))
    .replace("y = \"200 + 2*sin(0.6*t)\"", &format!("y = \"{y}\""))
}

/// Checks one start: the solver's initial velocities against the least-energy solution.
/// Bound: 1e-9 of the largest velocity component (both are direct solves of the same
/// linear problems; measured about 1e-13). Also: no node on the bed moves into it, and the
/// resting ones are exactly still vertically.
fn check_start(text: &str, fairlead_velocity: [f64; 2]) -> (usize, f64) {
    let s = scene(text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let n = s.model.chain.links;
    let a = s.model.chain.link_length();
    let r = s.model.chain.mass_per_length * a;
    let nodes = &init.state.nodes;
    let (want, released) =
        least_energy_start(nodes, &vec![r; n], [[0.0; 2], fairlead_velocity], 0.0);
    let got = &init.state.velocities;
    let vmax = want
        .iter()
        .fold(0.0f64, |s, q| s.max(q[0].abs()).max(q[1].abs()));
    let diff = got.iter().zip(&want).fold(0.0f64, |s, (p, q)| {
        s.max((p[0] - q[0]).abs()).max((p[1] - q[1]).abs())
    });
    let on_bed: Vec<usize> = (1..n).filter(|&k| nodes[k][1] <= 1e-9 * a).collect();
    println!(
        "{} nodes on the bed, {} lifted by the start ({released:?}), velocities within {:e} of {vmax} m/s",
        on_bed.len(),
        released.len(),
        diff
    );
    assert!(!on_bed.is_empty(), "the line lies on the bed");
    for &k in &on_bed {
        assert!(
            got[k][1] >= 0.0,
            "node {} moves into the bed at {} m/s",
            k + 1,
            got[k][1]
        );
        if !released.contains(&k) {
            assert_eq!(got[k][1], 0.0, "resting node {} moves vertically", k + 1);
        }
    }
    assert!(diff <= 1e-9 * vmax, "{diff} of {vmax}");
    (released.len(), diff)
}

/// The shipped mooring line: the fairlead heaves up at 1.2 m/s at t = 0.
#[test]
fn heaving_fairlead_starts_with_the_least_energy_velocities() {
    check_start(&mooring("400", "200 + 2*sin(0.6*t)"), [0.0, 1.2]);
}

/// The same line with the fairlead starting sideways at 1.2 m/s, away from the anchor and
/// towards it.
#[test]
fn sideways_fairlead_starts_with_the_least_energy_velocities() {
    check_start(&mooring("400 + 2*sin(0.6*t)", "200"), [1.2, 0.0]);
    check_start(&mooring("400 - 2*sin(0.6*t)", "200"), [-1.2, 0.0]);
}
