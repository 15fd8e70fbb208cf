//! The static catenary (initial condition of the seed's examples, its Table 1).

use chain_core::model::Chain;
use chain_core::statics::{StaticsError, catenary};
use chain_tests::reference::static_catenary;

const X_NOTES: [f64; 11] = [
    0.0, 4.448089, 9.135111, 13.750506, 18.021763, 21.825156, 25.160546, 28.082886, 30.658472,
    32.947552, 35.0,
];
const Y_NOTES: [f64; 11] = [
    0.0, -1.518061, -1.867091, -0.979324, 0.981891, 3.743086, 7.054457, 10.735480, 14.666937,
    18.771826, 23.0,
];
const X_TABLE1: [f64; 11] = [
    0.0, 4.45, 9.13, 13.72, 18.02, 21.82, 25.14, 28.08, 30.66, 32.95, 35.0,
];
const Y_TABLE1: [f64; 11] = [
    0.0, -1.52, -1.87, -0.98, 0.98, 3.74, 7.05, 10.73, 14.67, 18.77, 23.0,
];

fn example1_chain() -> Chain {
    Chain {
        links: 10,
        length: 47.0,
        mass_per_length: 50.0 / 9.81,
        gravity: 9.81,
    }
}

/// Example 1's catenary against docs/physics.md (printed to 1e-6 m, so 1e-6 m bound) and
/// the seed's Table 1 (printed to 0.01 m, with known print errors up to 0.03 m: 0.05 m
/// bound); pin forces against the notes' H and V_1 (printed to 1e-6 N on ~1e3 N, so 1e-6
/// relative bounds the rounding by two orders).
#[test]
fn example1_catenary_matches_published_values() {
    let c = catenary(&example1_chain(), [0.0, 0.0], [35.0, 23.0]).unwrap();
    for k in 0..11 {
        assert!(
            (c.nodes[k][0] - X_NOTES[k]).abs() < 1e-6,
            "x{} = {}",
            k + 1,
            c.nodes[k][0]
        );
        assert!(
            (c.nodes[k][1] - Y_NOTES[k]).abs() < 1e-6,
            "y{} = {}",
            k + 1,
            c.nodes[k][1]
        );
        assert!((c.nodes[k][0] - X_TABLE1[k]).abs() < 0.05);
        assert!((c.nodes[k][1] - Y_TABLE1[k]).abs() < 0.05);
    }
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(
        rel(c.pin_forces[0][0], 880.755165) < 1e-6,
        "H = {}",
        c.pin_forces[0][0]
    );
    assert!(
        rel(c.pin_forces[0][1], -418.087498) < 1e-6,
        "V1 = {}",
        c.pin_forces[0][1]
    );
    assert!(
        rel(c.pin_forces[10][1], 1931.912502) < 1e-6,
        "V11 = {}",
        c.pin_forces[10][1]
    );
    // Every pin carries the same H, and V grows by one link weight per link.
    let p = 50.0 * 4.7;
    for k in 0..11 {
        assert!((c.pin_forces[k][0] - c.pin_forces[0][0]).abs() < 1e-9);
        assert!((c.pin_forces[k][1] - (c.pin_forces[0][1] + k as f64 * p)).abs() < 1e-9);
    }
}

/// Other sizes and geometries against the test crate's own static solution (an
/// independent implementation): both converge to 1e-13 L, so nodes agree to 1e-9 m and
/// forces to 1e-9 relative with margin; link lengths are a to 1e-12 m.
#[test]
fn catenary_matches_independent_solution() {
    for &(n, length, w, right) in &[
        (2usize, 10.0, 30.0, [6.0, 1.0]),
        (3, 12.0, 5.0, [4.0, -7.0]),
        (7, 30.0, 80.0, [20.0, 8.0]),
        (25, 100.0, 1.0, [99.0, 0.0]),
        (200, 60.0, 400.0, [10.0, 40.0]),
    ] {
        let chain = Chain {
            links: n,
            length,
            mass_per_length: w / 9.81,
            gravity: 9.81,
        };
        let ours = catenary(&chain, [0.0, 0.0], right).unwrap();
        let theirs = static_catenary(n, length, w, [0.0, 0.0], right);
        for k in 0..=n {
            let d = (ours.nodes[k][0] - theirs.nodes[k][0])
                .abs()
                .max((ours.nodes[k][1] - theirs.nodes[k][1]).abs());
            assert!(d < 1e-9, "N = {n}, node {}: {d}", k + 1);
            let scale = theirs.h.abs().max(theirs.v[k].abs());
            assert!(
                (ours.pin_forces[k][0] - theirs.h).abs() < 1e-9 * scale,
                "N = {n}: H"
            );
            assert!(
                (ours.pin_forces[k][1] - theirs.v[k]).abs() < 1e-9 * scale,
                "N = {n}: V{}",
                k + 1
            );
        }
        let a = length / n as f64;
        for wdw in ours.nodes.windows(2) {
            let len = (wdw[1][0] - wdw[0][0]).hypot(wdw[1][1] - wdw[0][1]);
            assert!(
                (len - a).abs() < 1e-12 * length,
                "N = {n}: link length {len}"
            );
        }
    }
}

/// A chain whose right end is left of its left end mirrors: H changes sign, V does not.
#[test]
fn mirrored_ends_flip_h() {
    let chain = example1_chain();
    let a = catenary(&chain, [0.0, 0.0], [35.0, 23.0]).unwrap();
    let b = catenary(&chain, [0.0, 0.0], [-35.0, 23.0]).unwrap();
    for k in 0..11 {
        assert!(
            (a.nodes[k][0] + b.nodes[k][0]).abs() < 1e-12
                && (a.nodes[k][1] - b.nodes[k][1]).abs() < 1e-12
        );
        assert!((a.pin_forces[k][0] + b.pin_forces[k][0]).abs() < 1e-9);
        assert!((a.pin_forces[k][1] - b.pin_forces[k][1]).abs() < 1e-9);
    }
}

#[test]
fn impossible_catenaries_are_errors() {
    let chain = example1_chain();
    assert!(matches!(
        catenary(&chain, [0.0, 0.0], [40.0, 30.0]),
        Err(StaticsError::ChordTooLong { .. })
    ));
    assert!(matches!(
        catenary(&chain, [0.0, 0.0], [0.0, 20.0]),
        Err(StaticsError::VerticallyAligned)
    ));
    let weightless = Chain {
        gravity: 0.0,
        ..chain
    };
    assert!(matches!(
        catenary(&weightless, [0.0, 0.0], [30.0, 0.0]),
        Err(StaticsError::NoGravity)
    ));
}
