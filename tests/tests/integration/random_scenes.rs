//! Random scenes against the reference integrator: N, length, weight, gravity, both ends
//! moving (sinusoids of random amplitude, frequency and phase). With M = 8 and T = 0.005 s
//! positions must agree to 1e-8 m and end forces to 1e-6 of the run's largest end force,
//! the bounds the solver promises with tight settings.

use crate::common;

use chain_tests::reference::{EndKinematics, ReferenceChain};
use common::*;
use proptest::prelude::*;

/// x(t) = c + a sin(w t + phase), with its derivatives.
#[derive(Clone, Copy, Debug)]
struct Wave {
    c: f64,
    a: f64,
    w: f64,
    phase: f64,
}

impl Wave {
    fn text(&self) -> String {
        format!(
            "{:?} + {:?}*sin({:?}*t + {:?})",
            self.c, self.a, self.w, self.phase
        )
    }
    fn at(&self, t: f64) -> [f64; 3] {
        let arg = self.w * t + self.phase;
        [
            self.c + self.a * arg.sin(),
            self.a * self.w * arg.cos(),
            -self.a * self.w * self.w * arg.sin(),
        ]
    }
}

fn end(x: Wave, y: Wave) -> Box<dyn Fn(f64) -> EndKinematics> {
    Box::new(move |t| {
        let (px, py) = (x.at(t), y.at(t));
        EndKinematics {
            pos: [px[0], py[0]],
            vel: [px[1], py[1]],
            acc: [px[2], py[2]],
        }
    })
}

fn wave(c: f64, amp: f64) -> impl Strategy<Value = Wave> {
    (-1.0..1.0f64, 0.2..2.0f64, 0.0..6.3f64).prop_map(move |(a, w, phase)| Wave {
        c,
        a: a * amp,
        w,
        phase,
    })
}

#[derive(Clone, Debug)]
struct Case {
    links: usize,
    length: f64,
    weight: f64,
    gravity: f64,
    ends: [Wave; 4],
}

fn case() -> impl Strategy<Value = Case> {
    (
        2usize..=12,
        5.0..200.0f64,
        1.0..1000.0f64,
        1.0..20.0f64,
        0.4..0.85f64,
        -1.0..1.0f64,
    )
        .prop_flat_map(|(links, length, weight, gravity, reach, angle)| {
            // The right end's mean position: a chord of `reach` L at up to 60 degrees; the
            // four motions add at most 0.1 L, so the ends never come closer than 0.05 L to taut.
            let theta = angle * std::f64::consts::FRAC_PI_3;
            let (cx, cy) = (reach * length * theta.cos(), reach * length * theta.sin());
            let amp = 0.025 * length;
            (wave(0.0, amp), wave(0.0, amp), wave(cx, amp), wave(cy, amp)).prop_map(
                move |(lx, ly, rx, ry)| Case {
                    links,
                    length,
                    weight,
                    gravity,
                    ends: [lx, ly, rx, ry],
                },
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(20261214), ..ProptestConfig::default() })]
    #[test]
    fn random_scene_matches_reference(c in case()) {
        let [lx, ly, rx, ry] = c.ends;
        let text = format!(
            "[chain]\nlinks = {}\nlength = {:?}\nweight = {:?}\ngravity = {:?}\n[left]\nx = \"{}\"\ny = \"{}\"\n[right]\nx = \"{}\"\ny = \"{}\"\n[solver]\nterms = 8\nstep = 0.005\n[output]\nduration = 2.0\ninterval = 0.05\n",
            c.links, c.length, c.weight, c.gravity, lx.text(), ly.text(), rx.text(), ry.text()
        );
        let s = scene(&text);
        // Few long links between close ends may have no hanging shape in tension (the
        // catenary's documented error); such draws are not dynamic tests.
        let initial = chain_core::initial::initial_state(&s.model, &s.initial);
        prop_assume!(!matches!(&initial, Err(e) if e.message.contains("tension")));
        let (init, report, rows) = solve(&s, None, None);
        prop_assert!(report.completed, "{:?}", report.error);
        let reference = ReferenceChain {
            links: c.links,
            length: c.length,
            mass_per_length: c.weight / c.gravity,
            gravity: c.gravity,
            q: Box::new(|_| 0.0),
            p: Box::new(|_| 0.0),
            left: end(lx, ly),
            right: end(rx, ry),
        };
        // The initial velocities are the minimum-kinetic-energy ones.
        let v0 = reference.min_kinetic_energy_velocities(0.0, &init.state.nodes);
        let vscale = 1.0 + v0.iter().map(|v| v[0].abs().max(v[1].abs())).fold(0.0, f64::max);
        prop_assert!(max_position_diff(&v0, &init.state.velocities) < 1e-11 * vscale);
        let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
        let samples = reference.integrate(0.0, &init.state.nodes, &init.state.velocities, 5e-4, &times);
        let scale = end_force_scale(&rows);
        for (r, smp) in rows.iter().zip(&samples) {
            let dp = max_position_diff(&r.nodes, &smp.nodes);
            let df = max_end_force_diff(&r.forces, &smp.pin_forces) / scale;
            prop_assert!(dp < 1e-8, "t = {}: positions differ by {} m", r.t, dp);
            prop_assert!(df < 1e-6, "t = {}: end forces differ by {} of {} N", r.t, df, scale);
        }
    }
}
