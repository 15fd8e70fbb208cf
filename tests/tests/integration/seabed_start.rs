//! Starts with one-sided constraints: the initial velocities of a line partly lying on the
//! bed (or with slack links) whose fairlead starts moving are those of least kinetic energy
//! under every constraint active at the start, the bed's and the links' one-sided: a
//! resting node keeps zero vertical velocity unless the start lifts it, and a link the start
//! would push goes slack. Checked against an independent solution of that problem (a dense
//! active-set solve of the quadratic program with nalgebra, written here), on
//! `scenes/mooring_seabed.toml` (the fairlead heaving at 1.2 m/s) and on the same line with
//! the fairlead starting sideways.

use crate::common;

use chain_core::initial::initial_state;
use common::scene;
use nalgebra::{DMatrix, DVector};

/// A one-sided row of the start's problem.
#[derive(Clone, Copy, Debug, PartialEq)]
enum OneSided {
    /// A node on the bed: held, vy = 0 with the bed's impulse >= 0; released, vy >= 0.
    Bed(usize),
    /// A link at its length with slack links on: held, its rate zero with its tension
    /// impulse >= 0; released, it may only shorten.
    Link(usize),
}

/// min 1/2 v^T M v over the node velocities v (x, y interleaved), M the consistent mass
/// (link l: R_l/6 [[2, 1], [1, 2]] per coordinate), subject to the ends' velocities, the
/// links' rates d_l . (v_{l+1} - v_l) = 0 (those in `one_sided` only while held), and the
/// one-sided rows. Active set: every one-sided row held first; the most negative impulse
/// (relative to the largest) is released and the problem solved again, and a released row
/// that the solution violates is held again, until neither happens. Returns the velocities
/// and the rows released.
fn least_energy_start(
    nodes: &[[f64; 2]],
    masses: &[f64],
    ends: [[f64; 2]; 2],
    one_sided: &[OneSided],
) -> (Vec<[f64; 2]>, Vec<OneSided>) {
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
    let link_row = |l: usize| {
        let d = [nodes[l + 1][0] - nodes[l][0], nodes[l + 1][1] - nodes[l][1]];
        vec![
            (2 * l, -d[0]),
            (2 * l + 1, -d[1]),
            (2 * (l + 1), d[0]),
            (2 * (l + 1) + 1, d[1]),
        ]
    };
    let row_of = |c: OneSided| match c {
        OneSided::Bed(k) => vec![(2 * k + 1, 1.0)],
        OneSided::Link(l) => link_row(l),
    };
    // The row's value at v, signed so that a released row must keep it >= 0.
    let value = |c: OneSided, v: &[f64]| -> f64 {
        let r: f64 = row_of(c).iter().map(|&(i, a)| a * v[i]).sum();
        match c {
            OneSided::Bed(_) => r,
            OneSided::Link(_) => -r,
        }
    };
    let mut held = vec![true; one_sided.len()];
    for _round in 0..4 * n + 4 {
        let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
        for l in 0..n {
            if !one_sided.contains(&OneSided::Link(l)) {
                rows.push((link_row(l), 0.0));
            }
        }
        for (end, node) in ends.iter().zip([0, n]) {
            for (p, value) in end.iter().enumerate() {
                rows.push((vec![(2 * node + p, 1.0)], *value));
            }
        }
        let first = rows.len();
        let active: Vec<OneSided> = one_sided
            .iter()
            .zip(&held)
            .filter(|(_, h)| **h)
            .map(|(c, _)| *c)
            .collect();
        for &c in &active {
            rows.push((row_of(c), 0.0));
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
        // M v - J^T lambda = 0: a bed row's lambda is the bed's impulse on the node (up); a
        // link row's -lambda is its tension impulse (pulling its nodes together).
        let sol = kkt.lu().solve(&rhs).expect("a regular KKT matrix");
        let v: Vec<f64> = sol.iter().take(nz).copied().collect();
        let impulses: Vec<f64> = active
            .iter()
            .enumerate()
            .map(|(i, c)| match c {
                OneSided::Bed(_) => sol[nz + first + i],
                OneSided::Link(_) => -sol[nz + first + i],
            })
            .collect();
        let scale = impulses.iter().fold(0.0f64, |s, i| s.max(i.abs()));
        let worst = impulses
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.partial_cmp(b.1).unwrap());
        if let Some((i, &imp)) = worst
            && imp < -1e-9 * scale
        {
            let idx = one_sided.iter().position(|c| *c == active[i]).unwrap();
            held[idx] = false;
            continue;
        }
        let vmax = v.iter().fold(0.0f64, |s, q| s.max(q.abs()));
        let back = (0..one_sided.len())
            .filter(|&i| !held[i] && value(one_sided[i], &v) < -1e-9 * vmax)
            .min_by(|&a, &b| {
                value(one_sided[a], &v)
                    .partial_cmp(&value(one_sided[b], &v))
                    .unwrap()
            });
        match back {
            Some(i) => held[i] = true,
            None => {
                let velocities = (0..=n).map(|k| [v[2 * k], v[2 * k + 1]]).collect();
                let released = one_sided
                    .iter()
                    .zip(&held)
                    .filter(|(_, h)| !**h)
                    .map(|(c, _)| *c)
                    .collect();
                return (velocities, released);
            }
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

/// Checks one start: the solver's initial velocities against the least-energy solution,
/// with the nodes on the bed (and, with slack links, every link) one-sided. Bound: 1e-9 of
/// the largest velocity component (both are direct solves of the same linear problems;
/// measured about 1e-13). Also: no node on the bed moves into it, the resting ones are
/// exactly still vertically, and no link lengthens. Returns the released rows.
fn check_start(text: &str, fairlead_velocity: [f64; 2]) -> Vec<OneSided> {
    let s = scene(text);
    let init = initial_state(&s.model, &s.initial).unwrap();
    let n = s.model.chain.links;
    let a = s.model.chain.link_length();
    let r = s.model.chain.mass_per_length * a;
    let nodes = &init.state.nodes;
    let on_bed: Vec<usize> = match s.model.physics.seabed {
        Some(b) => (1..n)
            .filter(|&k| nodes[k][1] <= b.height + 1e-9 * a)
            .collect(),
        None => Vec::new(),
    };
    let mut one_sided: Vec<OneSided> = on_bed.iter().map(|&k| OneSided::Bed(k)).collect();
    if s.model.physics.slack.is_some() {
        one_sided.extend((0..n).map(OneSided::Link));
    }
    let (want, released) = least_energy_start(
        nodes,
        &vec![r; n],
        [[0.0; 2], fairlead_velocity],
        &one_sided,
    );
    let got = &init.state.velocities;
    let vmax = want
        .iter()
        .fold(0.0f64, |s, q| s.max(q[0].abs()).max(q[1].abs()));
    let diff = got.iter().zip(&want).fold(0.0f64, |s, (p, q)| {
        s.max((p[0] - q[0]).abs()).max((p[1] - q[1]).abs())
    });
    println!(
        "{} nodes on the bed; released by the start: {released:?}; velocities within {:e} of {vmax} m/s",
        on_bed.len(),
        diff
    );
    for &k in &on_bed {
        assert!(
            got[k][1] >= 0.0,
            "node {} moves into the bed at {} m/s",
            k + 1,
            got[k][1]
        );
        if !released.contains(&OneSided::Bed(k)) {
            assert_eq!(got[k][1], 0.0, "resting node {} moves vertically", k + 1);
        }
    }
    for l in 0..n {
        let d = [nodes[l + 1][0] - nodes[l][0], nodes[l + 1][1] - nodes[l][1]];
        let dv = [got[l + 1][0] - got[l][0], got[l + 1][1] - got[l][1]];
        let rate = (d[0] * dv[0] + d[1] * dv[1]) / a;
        assert!(
            rate <= 1e-9 * vmax,
            "link {} lengthens at {rate} m/s",
            l + 1
        );
    }
    assert!(diff <= 1e-9 * vmax, "{diff} of {vmax}");
    released
}

/// The shipped mooring line: the fairlead heaves up at 1.2 m/s at t = 0.
#[test]
fn heaving_fairlead_starts_with_the_least_energy_velocities() {
    let released = check_start(&mooring("400", "200 + 2*sin(0.6*t)"), [0.0, 1.2]);
    assert!(!released.is_empty(), "the heave lifts the touchdown node");
}

/// The same line with the fairlead starting sideways at 1.2 m/s, away from the anchor and
/// towards it.
#[test]
fn sideways_fairlead_starts_with_the_least_energy_velocities() {
    check_start(&mooring("400 + 2*sin(0.6*t)", "200"), [1.2, 0.0]);
    check_start(&mooring("400 - 2*sin(0.6*t)", "200"), [-1.2, 0.0]);
}

/// Slack links: the seed's example 1 with slack links, its right end starting towards the
/// anchor at 2 m/s (x = 35 - 2 sin t): the links the start would push go slack (the
/// least-energy start does not drag the whole chain along), and with the end starting
/// away from the anchor none does.
#[test]
fn slack_links_start_one_sided() {
    let text = |x: &str| {
        format!(
            "[chain]\nlinks = 10\nlength = 47.0\nweight = 50.0\n[left]\nx = \"0\"\ny = \"0\"\n[right]\nx = \"{x}\"\ny = \"23\"\n[slack]\n[solver]\ntolerance = 1e-9\n[output]\nduration = 1.0\ninterval = 0.1\n"
        )
    };
    let pushed = check_start(&text("35 - 2*sin(t)"), [-2.0, 0.0]);
    assert!(!pushed.is_empty(), "a link goes slack");
    let pulled = check_start(&text("35 + 2*sin(t)"), [2.0, 0.0]);
    assert!(pulled.is_empty(), "{pulled:?}");
}
