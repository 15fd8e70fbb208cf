//! The kernel in space (`chain_core::space::SpaceKernel`) against the independent 3D
//! reference (`chain_tests::reference3d`): order 0 at random states, vertical links
//! included, and the least-kinetic-energy velocities.

use chain_core::kernel::{Kernel, LinkConstants, Series};
use chain_core::space::SpaceKernel;
use chain_tests::reference3d::{Chain3, End3, V3};

/// A small generator of numbers in [-1, 1) for reproducible states.
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn unit(seed: &mut u64) -> V3 {
    loop {
        let v = [lcg(seed), lcg(seed), lcg(seed)];
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if r > 0.2 && r < 1.0 {
            return [v[0] / r, v[1] / r, v[2] / r];
        }
    }
}

/// A chain whose links have length `a`, random directions, with the links in
/// `vertical` straight up or down (exactly, as links often are at a fairlead).
fn random_nodes(n: usize, a: f64, vertical: &[usize], seed: &mut u64) -> Vec<V3> {
    let mut nodes = vec![[0.3, -0.2, 1.0]];
    for l in 0..n {
        let e = if vertical.contains(&l) {
            [0.0, 0.0, if lcg(seed) < 0.0 { -1.0 } else { 1.0 }]
        } else {
            unit(seed)
        };
        let p = nodes[l];
        nodes.push([p[0] + a * e[0], p[1] + a * e[1], p[2] + a * e[2]]);
    }
    nodes
}

const MU: f64 = 7.5;
const G: f64 = 9.81;

fn chain3(n: usize, a: f64, ends: [End3; 2], load: V3) -> Chain3 {
    let [l, r] = ends;
    Chain3 {
        links: n,
        length: n as f64 * a,
        mass_per_length: MU,
        gravity: G,
        load: Box::new(move |_| load),
        left: Box::new(move |_| l),
        right: Box::new(move |_| r),
    }
}

/// The series of one subinterval of length `t` at the state (nodes, velocities), the
/// ends accelerating at `acc` (orders 2 of their paths), the load `load` on every link.
fn series_at(nodes: &[V3], vel: &[V3], acc: [V3; 2], load: V3, t: f64, m: usize) -> Series<3> {
    let n = nodes.len() - 1;
    let mut s = Series::<3>::new(n, m, true);
    s.step = t;
    let pl = m + 3;
    for k in 0..=n {
        for i in 0..3 {
            s.pos[i][k * pl] = nodes[k][i];
            s.pos[i][k * pl + 1] = t * vel[k][i];
        }
    }
    for (k, a) in [(0, acc[0]), (n, acc[1])] {
        for i in 0..3 {
            s.pos[i][k * pl + 2] = 0.5 * t * t * a[i];
        }
    }
    for l in 0..n {
        for i in 0..3 {
            // The series' vertical load is positive downwards (the seed's p).
            s.load[i][l * (m + 1)] = if i == 2 { -load[i] } else { load[i] };
        }
    }
    s
}

fn largest(a: &[V3], b: &[V3]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |i| (p[i] - q[i]).abs()))
        .fold(0.0, f64::max)
}

/// At random states in space, two links of each exactly vertical, the kernel's order 0
/// (the accelerations 2 A_{k2} / T^2 and the end pin forces R F / T^2) equals the
/// reference's dense KKT solve: accelerations within 1e-11 of g, end forces within 1e-11
/// of the largest. Both solve the same linear equations directly (banded LU with pivoting
/// against a dense LU), so only round-off separates them (measured: printed).
#[test]
fn order_zero_at_random_states_with_vertical_links() {
    let mut seed = 7u64;
    let (mut acc_err, mut force_err) = (0.0f64, 0.0f64);
    for (n, vertical) in [
        (2usize, vec![0]),
        (3, vec![0, 2]),
        (5, vec![1, 4]),
        (12, vec![0, 11]),
        (30, vec![3, 4]),
    ] {
        let a = 1.7;
        let t = 0.05;
        let nodes = random_nodes(n, a, &vertical, &mut seed);
        let end_vel = [unit(&mut seed), unit(&mut seed)];
        let end_acc = [unit(&mut seed), unit(&mut seed)];
        let load = [
            3.0 * lcg(&mut seed),
            2.0 * lcg(&mut seed),
            4.0 * lcg(&mut seed),
        ];
        let ends = [0, 1].map(|s| End3 {
            pos: nodes[s * n],
            vel: end_vel[s],
            acc: end_acc[s],
        });
        let c = chain3(n, a, ends, load);
        let guess: Vec<V3> = (0..=n).map(|_| unit(&mut seed)).collect();
        let vel = c.consistent_velocities(0.0, &nodes, &guess);
        let reference = &c.integrate(0.0, &nodes, &vel, 1.0, &[0.0])[0];

        let mut s = series_at(&nodes, &vel, end_acc, load, t, 4);
        let mut kernel = SpaceKernel::new(n, 4);
        let constants = LinkConstants {
            link_length: a,
            mass_per_length: MU,
            gravity: G,
        };
        kernel
            .solve(&constants, s.view())
            .expect("a random state solves");
        let pl = 4 + 3;
        let acc: Vec<V3> = (0..=n)
            .map(|k| std::array::from_fn(|i| 2.0 * s.pos[i][k * pl + 2] / (t * t)))
            .collect();
        let r = MU * a;
        let force =
            |k: usize| -> V3 { std::array::from_fn(|i| r * s.node_force(i, k)[0] / (t * t)) };
        let scale = reference
            .left_force
            .iter()
            .chain(&reference.right_force)
            .fold(0.0f64, |m, f| m.max(f.abs()));
        acc_err = acc_err.max(largest(&acc, &reference.accelerations) / G);
        force_err = force_err.max(
            largest(
                &[force(0), force(n)],
                &[reference.left_force, reference.right_force],
            ) / scale,
        );
    }
    eprintln!(
        "order 0: accelerations {acc_err:.1e} of g, end forces {force_err:.1e} of the largest"
    );
    assert!(acc_err < 1e-11, "accelerations {acc_err} of g apart");
    assert!(force_err < 1e-11, "end forces {force_err} apart");
}

/// The kernel's least-kinetic-energy velocities (one substitution with the subinterval's
/// matrix) equal the reference's constrained minimisation (a dense KKT solve in the mass
/// metric) within 1e-12 of the ends' speeds, at random states with vertical links.
#[test]
fn least_energy_velocities_are_the_references() {
    let mut seed = 99u64;
    let mut worst = 0.0f64;
    for (n, vertical) in [(2usize, vec![1]), (7, vec![0, 6]), (25, vec![10])] {
        let a = 0.9;
        let nodes = random_nodes(n, a, &vertical, &mut seed);
        let ends = [0, 1].map(|s| End3 {
            pos: nodes[s * n],
            vel: unit(&mut seed),
            acc: [0.0; 3],
        });
        let c = chain3(n, a, ends, [0.0; 3]);
        let reference = c.min_kinetic_energy_velocities(0.0, &nodes);
        let mut kernel = SpaceKernel::new(n, 2);
        let v = kernel
            .impulse_velocities(&nodes, ends[0].vel, ends[1].vel)
            .expect("a random state solves");
        worst = worst.max(largest(&v, &reference));
    }
    eprintln!("least-energy velocities: {worst:.1e} m/s apart");
    assert!(worst < 1e-12, "{worst} m/s apart");
}
