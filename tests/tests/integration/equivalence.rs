//! Generated kernels against the generic path: every order's coefficients and the pin
//! forces agree to 1e-13 relative (both evaluate the same operations in the same order,
//! so in practice they agree to the last bit), on random consistent configurations and end
//! motions.

use chain_core::kernel::{GenericKernel, Kernel, LinkConstants, Series};
use proptest::prelude::*;

/// A random subinterval: link angles, velocities and end coefficients of every order.
fn random_series(
    links: usize,
    terms: usize,
    loads: bool,
    weight: bool,
    seed: &[f64],
) -> (Series, LinkConstants) {
    let mut it = seed.iter().copied().cycle();
    let mut next = move || it.next().unwrap_or(0.3);
    let a = 0.5 + 4.0 * next().abs();
    let mut s = Series::new(links, terms, loads);
    s.step = 0.005 + 0.05 * next().abs();
    let pl = terms + 3;
    // Positions: a random walk of links of length a (Eq. 15 holds exactly up to rounding).
    let (mut x, mut y) = (0.0, 0.0);
    for k in 0..=links {
        s.pos[0][k * pl] = x;
        s.pos[1][k * pl] = y;
        let angle = -1.2 + 2.4 * next().abs() + 0.5 * next();
        x += a * angle.cos();
        y += a * angle.sin();
    }
    // Velocities of interior nodes (times T) and every order of the ends.
    for k in 0..=links {
        s.pos[0][k * pl + 1] = 0.1 * next();
        s.pos[1][k * pl + 1] = 0.1 * next();
        if k == 0 || k == links {
            for j in 2..pl {
                s.pos[0][k * pl + j] = 0.05 * next() / j as f64;
                s.pos[1][k * pl + j] = 0.05 * next() / j as f64;
            }
        }
    }
    if loads {
        for v in s.load.iter_mut().flatten() {
            *v = 10.0 * next();
        }
    }
    // Without the weight effect the kernel contains no gravity terms: the runtime passes
    // g = 0 then (the self-weight effect is on exactly when g != 0).
    let c = LinkConstants {
        link_length: a,
        mass_per_length: 0.5 + 20.0 * next().abs(),
        gravity: if weight { 9.81 } else { 0.0 },
    };
    (s, c)
}

fn pl_of(terms: usize) -> usize {
    terms + 3
}

fn relative_max_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = a
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

/// Compares the two kernels on one subinterval; returns the largest difference of any
/// coefficient, relative to the largest coefficient of its kind and order.
fn compare<K: Kernel>(generated: &mut K, weight: bool, loads: bool, seed: &[f64]) -> f64 {
    let (links, terms) = (generated.links(), generated.terms());
    let (mut s1, c) = random_series(links, terms, loads, weight, seed);
    let mut s2 = s1.clone();
    if let Err(e) = GenericKernel::new(links, terms).solve(&c, s1.view()) {
        let pl = terms + 3;
        let dirs: Vec<(f64, f64)> = (0..links)
            .map(|l| {
                (
                    s1.pos[0][(l + 1) * pl] - s1.pos[0][l * pl],
                    s1.pos[1][(l + 1) * pl] - s1.pos[1][l * pl],
                )
            })
            .collect();
        panic!("{e}: N = {links}, links {dirs:?}, c = {c:?}");
    }
    generated.solve(&c, s2.view()).unwrap();
    // Guard against a vacuous comparison: the solve produced forces and accelerations.
    assert!(s1.force[0].iter().any(|v| v.abs() > 1e-6) && s1.pos[0][pl_of(terms) + 2] != 0.0);
    let mut worst: f64 = 0.0;
    let (pl, fl) = (terms + 3, terms + 1);
    for j in 0..pl {
        let pick = |v: &[f64]| (0..=links).map(|k| v[k * pl + j]).collect::<Vec<_>>();
        worst = worst
            .max(relative_max_diff(&pick(&s1.pos[0]), &pick(&s2.pos[0])))
            .max(relative_max_diff(&pick(&s1.pos[1]), &pick(&s2.pos[1])));
    }
    for j in 0..fl {
        let pick = |v: &[f64]| (0..=links).map(|k| v[k * fl + j]).collect::<Vec<_>>();
        worst = worst
            .max(relative_max_diff(&pick(&s1.force[0]), &pick(&s2.force[0])))
            .max(relative_max_diff(&pick(&s1.force[1]), &pick(&s2.force[1])));
    }
    worst
}

// Kernels expanded by the proc-macro in this crate: other sizes and effect sets than the
// shipped ones.
chain_macros::chain_solver!(links = 4, terms = 3, effects = [weight, loads]);
chain_macros::chain_solver!(links = 7, terms = 8, effects = []);
chain_macros::chain_solver!(links = 2, terms = 1, effects = [weight]);

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(5), ..ProptestConfig::default() })]

    #[test]
    fn shipped_kernels_match_generic(seed in proptest::collection::vec(-1.0..1.0f64, 64)) {
        for &(links, terms, weight, loads) in generated::KERNELS {
            let mut k = generated::kernel_for(links, terms, weight, loads).unwrap();
            let d = compare(&mut k, weight, loads, &seed);
            prop_assert!(d <= 1e-13, "N = {}, M = {}: coefficients differ by {:e}", links, terms, d);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(6), ..ProptestConfig::default() })]

    #[test]
    fn macro_kernels_match_generic(seed in proptest::collection::vec(-1.0..1.0f64, 64)) {
        let d = compare(&mut KernelN4M3WeightLoads::new(), true, true, &seed);
        prop_assert!(d <= 1e-13, "N = 4, M = 3 with loads: {:e}", d);
        let d = compare(&mut KernelN7M8::new(), false, false, &seed);
        prop_assert!(d <= 1e-13, "N = 7, M = 8 without weight: {:e}", d);
        let d = compare(&mut KernelN2M1Weight::new(), true, false, &seed);
        prop_assert!(d <= 1e-13, "N = 2, M = 1: {:e}", d);
    }
}

/// A kernel refuses buffers of another size instead of reading out of bounds.
#[test]
fn wrong_sizes_are_an_error() {
    let (mut s, c) = random_series(5, 3, false, true, &[0.2, -0.4, 0.7]);
    let err = KernelN4M3WeightLoads::new()
        .solve(&c, s.view())
        .unwrap_err();
    assert_eq!(
        err,
        chain_core::kernel::KernelError::Shape { links: 4, terms: 3 }
    );
}

// A kernel of a real line's size, expanded by the proc-macro here: its loops over the
// links and nodes run 48 times (the interior nodes but the last).
chain_macros::chain_solver!(links = 50, terms = 8, effects = [weight]);

/// Example 1's scene (its chain's length and weight, its ends' motion) with `links` links,
/// `terms` orders, tolerance-driven steps to 1e-9 and `duration` seconds, plus `extra`.
fn example1_with(links: usize, terms: usize, duration: f64, extra: &str) -> String {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/example1.toml"
    ))
    .unwrap();
    let overrides = [
        ("chain.links", toml::Value::Integer(links as i64)),
        ("solver.terms", toml::Value::Integer(terms as i64)),
        ("solver.tolerance", toml::Value::Float(1e-9)),
        ("output.duration", toml::Value::Float(duration)),
    ]
    .map(|(k, v)| (k.to_string(), v));
    chain_core::scene::with_overrides(&text, &overrides).unwrap() + extra
}

/// Runs `text` with the generic kernel and with `generated` side by side, their series
/// compared with `==` after every subinterval (which does not tell the sign of a zero
/// apart); returns the number of subintervals, or where they first differ.
fn lockstep<K: Kernel>(text: &str, generated: K) -> Result<u64, String> {
    use chain_core::initial::initial_state;
    use chain_core::stepper::Stepper;
    let s = chain_core::scene::parse_scene(text).unwrap();
    let init = initial_state(&s.model, &s.initial).unwrap();
    let (n, m) = (generated.links(), generated.terms());
    let mut a = Stepper::with_settings(&s.model, GenericKernel::new(n, m), &init.state, &s.solver);
    let mut b = Stepper::with_settings(&s.model, generated, &init.state, &s.solver);
    let mut steps = 0u64;
    while a.next_start() < s.output.duration {
        a.advance().unwrap();
        b.advance().unwrap();
        steps += 1;
        let (p, q) = (a.series(), b.series());
        if p.pos[0] != q.pos[0]
            || p.pos[1] != q.pos[1]
            || p.force[0] != q.force[0]
            || p.force[1] != q.force[1]
            || a.next_start() != b.next_start()
        {
            return Err(format!(
                "N = {n}, M = {m}: the series differ after subinterval {steps} (t = {})",
                a.next_start()
            ));
        }
    }
    Ok(steps)
}

/// The N = 50, M = 8 kernel expanded by `chain_solver!` against the generic kernel over
/// 5 s of example 1's motion with 50 links, tolerance-driven (so a difference in any bit
/// would also change the steps taken). Bound: bitwise equal after every subinterval, since
/// the generated code performs the generic kernel's operations in the same order (less
/// those on exact zeros, which change at most the sign of a zero).
#[test]
fn macro_kernel_of_fifty_links_matches_over_a_whole_run() {
    let steps = lockstep(&example1_with(50, 8, 5.0, ""), KernelN50M8Weight::new()).unwrap();
    // Guard against a vacuous run: 5 s at N = 50 take a few hundred subintervals.
    assert!(steps > 100, "{steps} subintervals");
}

/// Every shipped kernel of the seed's effects (N up to 200, M up to 12) against the
/// generic kernel over 2 s of example 1's motion with its N and M. Bound: bitwise equal
/// after every subinterval (as above).
#[test]
fn shipped_kernels_match_over_whole_runs() {
    for &(links, terms, weight, loads) in generated::KERNELS {
        if !weight || loads {
            continue;
        }
        let k = generated::kernel_for(links, terms, weight, loads).unwrap();
        let steps = lockstep(&example1_with(links, terms, 2.0, ""), k).unwrap();
        // Guard against a vacuous run: the calm start takes the longest steps, still more
        // than 10 in 2 s at N = 10, M = 12.
        assert!(steps > 10, "N = {links}, M = {terms}: {steps} subintervals");
    }
}

/// The kernel with distributed loads (expanded above, N = 4, M = 3) over a whole run with
/// loads on two links. Bound: bitwise equal after every subinterval.
#[test]
fn macro_kernel_with_loads_matches_over_a_whole_run() {
    let loads = "[[loads]]\nlinks = [2, 3]\nq = \"30*sin(t)\"\np = \"20 + 5*t\"\n";
    let steps = lockstep(
        &example1_with(4, 3, 2.0, loads),
        KernelN4M3WeightLoads::new(),
    )
    .unwrap();
    assert!(steps > 10, "{steps} subintervals");
}
