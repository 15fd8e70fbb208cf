//! Self-tests of the general reference in space (`chain_tests::general3d`): against the
//! planar general reference in the plane y = 0, against itself turned about the vertical,
//! against the energy balance in a motion in space, against `reference3d::Chain3` without
//! effects, and against the analytic straight line of a chain in a uniform cross current.

use chain_tests::general::{self, GeneralChain};
use chain_tests::general3d::{self, GeneralChain3};
use chain_tests::reference::{EndKinematics, static_catenary};
use chain_tests::reference3d::{Chain3, End3, V3};
use chain_tests::scenes;

const G: f64 = 9.81;
const N: usize = 10;

fn lift(p: [f64; 2]) -> V3 {
    [p[0], 0.0, p[1]]
}

fn turned(p: V3, angle: f64) -> V3 {
    let (s, c) = angle.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
}

fn largest(a: &[V3], b: &[V3]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |d| (p[d] - q[d]).abs()))
        .fold(0.0, f64::max)
}

fn size(f: V3) -> f64 {
    (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()
}

/// The left end moving in the plane's x and height: (0.5 sin 0.9t, 0.4 sin 0.6t).
fn left_motion(t: f64) -> EndKinematics {
    EndKinematics {
        pos: [0.5 * (0.9 * t).sin(), 0.4 * (0.6 * t).sin()],
        vel: [0.45 * (0.9 * t).cos(), 0.24 * (0.6 * t).cos()],
        acc: [-0.405 * (0.9 * t).sin(), -0.144 * (0.6 * t).sin()],
    }
}

fn lifted_end(e: EndKinematics) -> End3 {
    End3 {
        pos: lift(e.pos),
        vel: lift(e.vel),
        acc: lift(e.acc),
    }
}

/// Which effects a planar scene has.
#[derive(Clone, Copy, Debug)]
struct Effects {
    segments_and_points: bool,
    free_end: bool,
    uplift: bool,
    added_mass: bool,
    drag: bool,
}

const NONE: Effects = Effects {
    segments_and_points: false,
    free_end: false,
    uplift: false,
    added_mass: false,
    drag: false,
};

/// The same scene for the planar reference and, in the plane y = 0, for the one in space:
/// 10 links, 47 m, the left end moving (`left_motion`), the right end moving as
/// `scenes::moving_right` or free; with the chosen effects. Returns both chains and the
/// planar start (nodes, velocity guess).
fn planar_pair(fx: Effects) -> (GeneralChain, GeneralChain3, Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let (lengths, masses) = if fx.segments_and_points {
        let lengths = vec![5.0, 5.0, 4.0, 4.0, 4.0, 5.0, 5.0, 5.0, 5.0, 5.0];
        let wpl = [60.0, 60.0, 20.0, 20.0, 20.0, 20.0, 40.0, 40.0, 60.0, 60.0];
        let masses = lengths.iter().zip(wpl).map(|(a, w)| a * w / G).collect();
        (lengths, masses)
    } else {
        (vec![4.7; N], vec![4.7 * 50.0 / G; N])
    };
    let right2 = || -> general::End {
        if fx.free_end {
            general::End::Free
        } else {
            general::End::Prescribed(Box::new(scenes::moving_right))
        }
    };
    let right3 = if fx.free_end {
        general3d::End::Free
    } else {
        general3d::End::Prescribed(Box::new(|t| lifted_end(scenes::moving_right(t))))
    };
    let mut c2 = GeneralChain::new(
        lengths.clone(),
        masses.clone(),
        G,
        general::End::Prescribed(Box::new(left_motion)),
        right2(),
    );
    let mut c3 = GeneralChain3::new(
        lengths.clone(),
        masses.clone(),
        G,
        general3d::End::Prescribed(Box::new(|t| lifted_end(left_motion(t)))),
        right3,
    );
    if fx.segments_and_points {
        for c in [&mut c2.node_masses, &mut c3.node_masses] {
            c[3] = 20.0;
            c[N] = 15.0;
        }
        c2.node_force = Box::new(|t, k| {
            if k == 6 {
                [100.0 * t.sin(), -50.0]
            } else {
                [0.0; 2]
            }
        });
        c3.node_force = Box::new(|t, k| {
            if k == 6 {
                [100.0 * t.sin(), 0.0, -50.0]
            } else {
                [0.0; 3]
            }
        });
        // A damper and a spring on node 8 (a force of the node's own state).
        c2.node_force_state = Some(Box::new(|_, k, z, v| {
            if k == 8 {
                [-30.0 * v[0] - 5.0 * z[0], -30.0 * v[1]]
            } else {
                [0.0; 2]
            }
        }));
        c3.node_force_state = Some(Box::new(|_, k, z, v| {
            if k == 8 {
                [-30.0 * v[0] - 5.0 * z[0], -30.0 * v[1], -30.0 * v[2]]
            } else {
                [0.0; 3]
            }
        }));
    }
    if fx.uplift {
        let up: Vec<f64> = masses.iter().map(|m| 0.35 * m * G).collect();
        c2.uplift = up.clone();
        c3.uplift = up;
    }
    if fx.added_mass {
        let am: Vec<f64> = masses.iter().map(|m| 0.6 * m).collect();
        c2.added_masses = am.clone();
        c3.added_masses = am;
    }
    if fx.drag {
        let all = fx.segments_and_points && fx.free_end;
        // A profile in the single-effect scene, a profile that ramps up with all effects.
        c2.drag = Some(general::Drag {
            rho_w: 1025.0,
            diameter: 0.05,
            cn: 1.2,
            ct: 0.4,
            current: if all {
                general::Current::Varying(Box::new(|y, t| {
                    (0.6 + 0.02 * y) * (1.0 - (-2.0 * t).exp())
                }))
            } else {
                general::Current::Profile(Box::new(|y| 0.6 + 0.02 * y))
            },
        });
        c3.drag = Some(general3d::Drag {
            rho_w: 1025.0,
            diameter: 0.05,
            cn: 1.2,
            ct: 0.4,
            current: if all {
                general3d::Current::Varying(Box::new(|z, t| {
                    [(0.6 + 0.02 * z) * (1.0 - (-2.0 * t).exp()), 0.0]
                }))
            } else {
                general3d::Current::Profile(Box::new(|z| [0.6 + 0.02 * z, 0.0]))
            },
        });
    }
    let (nodes, v) = if fx.free_end {
        // Hanging at link angles 0.9 .. 0, the left end at its start, a swing velocity.
        let mut z = vec![left_motion(0.0).pos];
        for l in 0..N {
            let th = 0.9 - 0.09 * l as f64;
            let p = z[l];
            z.push([
                p[0] + c2.lengths[l] * th.sin(),
                p[1] - c2.lengths[l] * th.cos(),
            ]);
        }
        let v = (0..=N)
            .map(|k| [0.3 * k as f64 / N as f64, 0.2 * k as f64 / N as f64])
            .collect();
        (z, v)
    } else {
        let cat = static_catenary(N, 47.0, 50.0, [0.0, 0.0], scenes::RIGHT);
        (cat.nodes, vec![[0.0; 2]; N + 1])
    };
    (c2, c3, nodes, v)
}

/// Check 1: In the plane y = 0 every effect on its own and all together (segments with point
/// bodies, a point force and a spring-damper on a node; a free end with a body; uplift; normal
/// added mass; drag with C_t = 0.4 in a current varying with depth, and ramping up with all
/// effects) equals the planar `GeneralChain`, both at RK4 steps of 2 ms over 3 s: the two solve the
/// same equations with the same steps and projections, and their drag quadratures split the
/// integrand at the same roots, so they differ by round-off and the Gauss rule's error on smooth
/// pieces. Bounds 1e-9 m for the nodes and 1e-9 of the largest end force for the end forces
/// (measured at most 1.1e-13 m and 2.0e-14); y-components of nodes, velocities, accelerations and
/// end forces exactly zero; with a free end the marched pin forces leave node N balanced to 1e-9 of
/// the largest end force.
#[test]
fn planar_scenes_equal_the_planar_general_reference() {
    let scenes_list = [
        (
            "segments, points",
            Effects {
                segments_and_points: true,
                ..NONE
            },
        ),
        (
            "free end",
            Effects {
                free_end: true,
                ..NONE
            },
        ),
        (
            "uplift",
            Effects {
                uplift: true,
                ..NONE
            },
        ),
        (
            "added mass",
            Effects {
                added_mass: true,
                ..NONE
            },
        ),
        ("drag", Effects { drag: true, ..NONE }),
        (
            "all, free end",
            Effects {
                segments_and_points: true,
                free_end: true,
                uplift: true,
                added_mass: true,
                drag: true,
            },
        ),
        (
            "all, both ends moving",
            Effects {
                segments_and_points: true,
                free_end: false,
                uplift: true,
                added_mass: true,
                drag: true,
            },
        ),
    ];
    let times: Vec<f64> = (1..=12).map(|i| 0.25 * i as f64).collect();
    let h = 2e-3;
    for (name, fx) in scenes_list {
        let (c2, c3, nodes, v) = planar_pair(fx);
        let s2 = c2.integrate(0.0, &nodes, &v, h, &times);
        let n3: Vec<V3> = nodes.iter().map(|p| lift(*p)).collect();
        let v3: Vec<V3> = v.iter().map(|p| lift(*p)).collect();
        let s3 = c3.integrate(0.0, &n3, &v3, h, &times);
        let mut scale: f64 = 0.0;
        for s in &s2 {
            for f in [s.left_support, s.right_support].into_iter().flatten() {
                scale = scale.max(f[0].hypot(f[1]));
            }
        }
        let (mut dx, mut df, mut off, mut moved) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for (a, b) in s2.iter().zip(&s3) {
            let lifted: Vec<V3> = a.nodes.iter().map(|p| lift(*p)).collect();
            dx = dx.max(largest(&lifted, &b.nodes));
            moved = moved.max(largest(&lifted, &n3));
            for (f2, f3) in [
                (a.left_support, b.left_force),
                (a.right_support, b.right_force),
            ] {
                assert_eq!(f2.is_some(), f3.is_some());
                if let (Some(f2), Some(f3)) = (f2, f3) {
                    df = df.max(largest(&[lift(f2)], &[f3]) / scale);
                    off = off.max(f3[1].abs());
                }
            }
            for set in [&b.nodes, &b.velocities, &b.accelerations] {
                off = off.max(set.iter().map(|p| p[1].abs()).fold(0.0, f64::max));
            }
            if fx.free_end {
                let r = c3.free_end_residual(b);
                assert!(size(r) < 1e-9 * scale, "{name}: free-end residual {r:?}");
            }
        }
        eprintln!(
            "{name}: nodes {dx:.1e} m, end forces {df:.1e} of {scale:.0} N, off the plane {off:e}, moved {moved:.2} m"
        );
        assert!(dx < 1e-9, "{name}: nodes {dx} m apart");
        assert!(df < 1e-9, "{name}: end forces {df} apart");
        assert!(off == 0.0, "{name}: left the plane by {off}");
        assert!(moved > 0.1, "{name}: the chain hardly moved");
    }
}

/// A chain in space with every effect: 10 links of 4.7 m with segments of 30 / 60 / 45 N/m,
/// point masses at nodes 3 and 10, a point force in space at node 6 and a damper at node 8,
/// uplift on links 0..4, added mass if `added`, drag (C_n 1.2, C_t 0.4, d 0.05 m) in a
/// current across the plane y = 0 ((0.1 + 0.005 z, 0.8 + 0.01 z) ramping up as
/// 1 - exp(-2t)); the left end fixed at the origin, the fairlead moving in and out of the
/// plane: (30 + 5 cos 0.5t, 6 sin 0.7t, 20 + 3 cos 1.25t). Everything turned by `angle`
/// about the vertical. Returns the chain, its catenary start (turned) and the least-energy
/// velocities there.
fn space_scene(angle: f64, added: bool) -> (GeneralChain3, Vec<V3>, Vec<V3>) {
    let a = 4.7;
    let wpl = [30.0, 30.0, 30.0, 60.0, 60.0, 60.0, 60.0, 45.0, 45.0, 45.0];
    let masses: Vec<f64> = wpl.iter().map(|w| w * a / G).collect();
    let right = move |t: f64| End3 {
        pos: turned(
            [
                30.0 + 5.0 * (0.5 * t).cos(),
                6.0 * (0.7 * t).sin(),
                20.0 + 3.0 * (1.25 * t).cos(),
            ],
            angle,
        ),
        vel: turned(
            [
                -2.5 * (0.5 * t).sin(),
                4.2 * (0.7 * t).cos(),
                -3.75 * (1.25 * t).sin(),
            ],
            angle,
        ),
        acc: turned(
            [
                -1.25 * (0.5 * t).cos(),
                -2.94 * (0.7 * t).sin(),
                -4.6875 * (1.25 * t).cos(),
            ],
            angle,
        ),
    };
    let mut c = GeneralChain3::new(
        vec![a; N],
        masses.clone(),
        G,
        general3d::End::fixed([0.0; 3]),
        general3d::End::Prescribed(Box::new(right)),
    );
    c.node_masses[3] = 20.0;
    c.node_masses[N] = 5.0;
    c.node_force = Box::new(move |t, k| {
        if k == 6 {
            turned([100.0 * t.sin(), 80.0 * (0.5 * t).cos(), -50.0], angle)
        } else {
            [0.0; 3]
        }
    });
    c.node_force_state = Some(Box::new(|_, k, _, v| {
        if k == 8 {
            v.map(|x| -40.0 * x)
        } else {
            [0.0; 3]
        }
    }));
    for (up, m) in c.uplift.iter_mut().zip(&masses).take(5) {
        *up = 0.3 * m * G;
    }
    if added {
        c.added_masses = masses.iter().map(|m| 0.6 * m).collect();
    }
    c.drag = Some(general3d::Drag {
        rho_w: 1025.0,
        diameter: 0.05,
        cn: 1.2,
        ct: 0.4,
        current: general3d::Current::Varying(Box::new(move |z, t| {
            let ramp = 1.0 - (-2.0 * t).exp();
            let u = turned([0.1 + 0.005 * z, 0.8 + 0.01 * z, 0.0], angle);
            [ramp * u[0], ramp * u[1]]
        })),
    });
    let cat = static_catenary(N, 47.0, 50.0, [0.0, 0.0], scenes::RIGHT);
    let nodes: Vec<V3> = cat.nodes.iter().map(|p| turned(lift(*p), angle)).collect();
    let v = c.min_kinetic_energy_velocities(0.0, &nodes);
    (c, nodes, v)
}

/// Check 2: The scene in space with every effect (added mass included), turned about the vertical
/// by 0.6 rad with its current, ends and point forces, gives the turned answer: the equations are
/// invariant, the arithmetic is not, so the two differ by round-off only (amplified by the motion
/// over 3 s at RK4 steps of 2 ms). Bounds 1e-9 m and 1e-9 of the largest end force (measured
/// 7.7e-14 m and 2.0e-14); the motion leaves the plane by more than 1 m (6 m).
#[test]
fn a_turned_scene_gives_the_turned_answer() {
    let angle = 0.6;
    let times: Vec<f64> = (1..=12).map(|i| 0.25 * i as f64).collect();
    let (c0, n0, v0) = space_scene(0.0, true);
    let (c1, n1, v1) = space_scene(angle, true);
    let a = c0.integrate(0.0, &n0, &v0, 2e-3, &times);
    let b = c1.integrate(0.0, &n1, &v1, 2e-3, &times);
    let scale = a
        .iter()
        .flat_map(|s| [s.left_force.unwrap(), s.right_force.unwrap()])
        .map(size)
        .fold(0.0, f64::max);
    let (mut dx, mut df, mut reach) = (0.0f64, 0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(&b) {
        let back: Vec<V3> = y.nodes.iter().map(|p| turned(*p, -angle)).collect();
        dx = dx.max(largest(&x.nodes, &back));
        reach = reach.max(x.nodes.iter().map(|p| p[1].abs()).fold(0.0, f64::max));
        for (f, g) in [
            (x.left_force.unwrap(), y.left_force.unwrap()),
            (x.right_force.unwrap(), y.right_force.unwrap()),
        ] {
            df = df.max(largest(&[f], &[turned(g, -angle)]) / scale);
        }
    }
    eprintln!(
        "turned: nodes {dx:.1e} m, end forces {df:.1e} of {scale:.0} N; out of the plane {reach:.2} m"
    );
    assert!(reach > 1.0, "the motion stayed near its plane ({reach} m)");
    assert!(dx < 1e-9 && df < 1e-9, "{dx} m, {df}");
}

/// Check 3: Energy balance in space with drag and no added mass (the scene of check 2 unturned: the
/// fairlead moving out of the plane in a current across it, point forces and a damper): E(T) - E(0)
/// = support + drag + point-force work, the works integrated by the same RK4 as the state at 2 ms
/// over 4 s. The balance is off by the RK4 error only (the drag is C^1 in time where w_t or w_n
/// vanishes, which lowers the local order there), so the bound is 1e-7 of the energy the drag takes
/// out (measured 1.1e-11 of 43.6 kJ). The instantaneous balance d(energy)/dt = the powers holds at
/// every sample to 1e-9 of the largest power (round-off; measured 2.6e-16), and the marched right
/// support force equals the direct one to 1e-9 of its size.
#[test]
fn energy_balance_in_space_with_drag() {
    let (c, nodes, v) = space_scene(0.0, false);
    let times: Vec<f64> = (1..=16).map(|i| 0.25 * i as f64).collect();
    let run = c.integrate(0.0, &nodes, &v, 2e-3, &times);
    let first = &c.integrate(0.0, &nodes, &v, 2e-3, &[0.0])[0];
    let e0 = c.energy(&first.nodes, &first.velocities);
    let last = run.last().unwrap();
    let lost = last.work.drag.abs();
    let (mut worst, mut rate_err, mut pmax, mut reach) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for s in &run {
        let e = c.energy(&s.nodes, &s.velocities);
        worst = worst.max((e - e0 - s.work.total()).abs());
        let powers = [
            c.support_power(s),
            c.drag_power(s.t, &s.nodes, &s.velocities),
            c.point_force_power(s.t, &s.nodes, &s.velocities),
        ];
        pmax = powers.iter().fold(pmax, |m, p| m.max(p.abs()));
        rate_err = rate_err.max((c.energy_rate(s) - powers.iter().sum::<f64>()).abs());
        reach = reach.max(s.nodes.iter().map(|p| p[1].abs()).fold(0.0, f64::max));
        let (rm, rd) = (s.right_force_marched.unwrap(), s.right_force.unwrap());
        assert!(
            size([rm[0] - rd[0], rm[1] - rd[1], rm[2] - rd[2]]) < 1e-9 * size(rd),
            "{rm:?} vs {rd:?}"
        );
        assert_eq!(s.work.added_mass, 0.0);
    }
    eprintln!(
        "energy: balance off by {:.1e} of the drag loss {lost:.1} J (support {:.1} J, point forces {:.1} J); rate {:.1e} of {pmax:.0} W; out of the plane {reach:.2} m",
        worst / lost,
        last.work.support,
        last.work.point_forces,
        rate_err / pmax
    );
    assert!(reach > 1.0, "the motion stayed near its plane ({reach} m)");
    assert!(lost > 1.0, "the drag took out only {lost} J");
    assert!(worst < 1e-7 * lost, "energy balance off by {worst} J");
    assert!(rate_err < 1e-9 * pmax, "power balance off by {rate_err} W");
}

/// Check 4: Without effects, a uniform chain in space (example 1's chain, the left end fixed and
/// the right end moving in and out of the plane, from its catenary at least kinetic energy) equals
/// `reference3d::Chain3`, both RK4 at 1 ms over 4 s. They differ in how they project the positions
/// (mass metric here, Euclidean there) and in their unknowns (all nodes with end rows here,
/// interior nodes there), which is of the order of the drift removed and of round-off. Bounds 1e-9
/// m and 1e-9 of the largest end force (measured 4.0e-12 m and 3.9e-12); the least-energy start
/// velocities agree to 1e-12 m/s.
#[test]
fn without_effects_equals_the_uniform_reference_in_space() {
    let right = |t: f64| End3 {
        pos: [
            30.0 + 5.0 * (0.5 * t).cos(),
            6.0 * (0.7 * t).sin(),
            20.0 + 3.0 * (1.25 * t).cos(),
        ],
        vel: [
            -2.5 * (0.5 * t).sin(),
            4.2 * (0.7 * t).cos(),
            -3.75 * (1.25 * t).sin(),
        ],
        acc: [
            -1.25 * (0.5 * t).cos(),
            -2.94 * (0.7 * t).sin(),
            -4.6875 * (1.25 * t).cos(),
        ],
    };
    let rho = 50.0 / G;
    let seed = Chain3 {
        links: N,
        length: 47.0,
        mass_per_length: rho,
        gravity: G,
        load: Box::new(|_| [0.0; 3]),
        left: Box::new(|_| End3 {
            pos: [0.0; 3],
            vel: [0.0; 3],
            acc: [0.0; 3],
        }),
        right: Box::new(right),
    };
    let ours = GeneralChain3::uniform(
        N,
        47.0,
        rho,
        G,
        general3d::End::fixed([0.0; 3]),
        general3d::End::Prescribed(Box::new(right)),
    );
    let cat = static_catenary(N, 47.0, 50.0, [0.0, 0.0], scenes::RIGHT);
    let nodes: Vec<V3> = cat.nodes.iter().map(|p| lift(*p)).collect();
    let v = ours.min_kinetic_energy_velocities(0.0, &nodes);
    let vs = seed.min_kinetic_energy_velocities(0.0, &nodes);
    assert!(largest(&v, &vs) < 1e-12, "least-energy velocities differ");
    let times: Vec<f64> = (1..=8).map(|i| 0.5 * i as f64).collect();
    let a = ours.integrate(0.0, &nodes, &v, 1e-3, &times);
    let b = seed.integrate(0.0, &nodes, &v, 1e-3, &times);
    let scale = b
        .iter()
        .flat_map(|s| [s.left_force, s.right_force])
        .map(size)
        .fold(0.0, f64::max);
    let (mut dx, mut df, mut reach) = (0.0f64, 0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(&b) {
        dx = dx.max(largest(&x.nodes, &y.nodes));
        df = df.max(largest(&[x.left_force.unwrap()], &[y.left_force]) / scale);
        df = df.max(largest(&[x.right_force.unwrap()], &[y.right_force]) / scale);
        reach = reach.max(x.nodes.iter().map(|p| p[1].abs()).fold(0.0, f64::max));
    }
    eprintln!(
        "vs Chain3: nodes {dx:.1e} m, end forces {df:.1e} of {scale:.0} N; out of the plane {reach:.2} m"
    );
    assert!(reach > 1.0);
    assert!(dx < 1e-9 && df < 1e-9, "{dx} m, {df}");
}

/// Check 5: A chain (10 links, 10 m, 50 N/m in air, uplift 0.002 m^3/m of water, d 0.05 m, C_n 1.2,
/// C_t 0.4) hung from the origin with a free end in a uniform current of 1 m/s towards the
/// horizontal direction (cos 2, sin 2) (mostly across the plane y = 0) lies on the straight line in
/// the vertical plane of the current at the angle phi below the horizontal where c_n (U sin phi)^2
/// = w' cos phi (the normal drag balances the normal part of the submerged weight on every link;
/// the tangential drag only adds tension), for any N. Checked (a) by the Newton statics in the
/// current from the vertical line: every node within 1e-9 m of the line and the support force
/// within 1e-9 of its analytic value (the weight plus the drag c_n (U sin phi)^2 n + c_t (U cos
/// phi)^2 e per metre), and (b) by the dynamics from the vertical line at rest, which the drag
/// damps onto the line (its slowest swing decays by about e^-0.18 per second): within 1e-7 m after
/// 120 s at RK4 steps of 20 ms (the line is a rest state of the discrete steps too, so the step
/// sets no floor). Measured: statics 1.3e-15 m and 1.6e-16, dynamics 1.8e-9 m at 120 s.
#[test]
fn hanging_chain_in_a_cross_current_lies_on_the_analytic_line() {
    let (u, beta, l) = (1.0, 2.0f64, 10.0);
    let (rho, dia, cn_coef, ct_coef) = (1025.0, 0.05, 1.2, 0.4);
    let mut c = GeneralChain3::uniform(
        N,
        l,
        50.0 / G,
        G,
        general3d::End::fixed([0.0; 3]),
        general3d::End::Free,
    );
    let up = rho * G * 0.002;
    c.uplift = vec![up * l / N as f64; N];
    let dir = [beta.cos(), beta.sin()];
    c.drag = Some(general3d::Drag {
        rho_w: rho,
        diameter: dia,
        cn: cn_coef,
        ct: ct_coef,
        current: general3d::Current::Uniform([u * dir[0], u * dir[1]]),
    });
    let w = 50.0 - up;
    let cn = 0.5 * rho * dia * cn_coef;
    let ct = 0.5 * rho * std::f64::consts::PI * dia * ct_coef;
    let (mut lo, mut hi) = (0.0f64, std::f64::consts::FRAC_PI_2);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if cn * u * u * m.sin().powi(2) > w * m.cos() {
            hi = m;
        } else {
            lo = m;
        }
    }
    let phi = lo;
    // The line's tangent e (downstream and down) and its normal n in the current's plane.
    let e = [phi.cos() * dir[0], phi.cos() * dir[1], -phi.sin()];
    let nv = [phi.sin() * dir[0], phi.sin() * dir[1], phi.cos()];
    let line_distance = |nodes: &[V3]| -> f64 {
        nodes
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let s = l * k as f64 / N as f64;
                size([p[0] - s * e[0], p[1] - s * e[1], p[2] - s * e[2]])
            })
            .fold(0.0, f64::max)
    };
    let vertical: Vec<V3> = (0..=N)
        .map(|k| [0.0, 0.0, -l * k as f64 / N as f64])
        .collect();
    let st = c.static_shape_in_current(0.0, &vertical);
    // At rest w = -U = -(U cos phi) e - (U sin phi) n, so the drag per metre is
    // c_n (U sin phi)^2 n + c_t (U cos phi)^2 e.
    let (un, ut) = (u * phi.sin(), u * phi.cos());
    let expected = [0, 1, 2].map(|p| l * (cn * un * un * nv[p] + ct * ut * ut * e[p]));
    let expected = [expected[0], expected[1], expected[2] - w * l];
    let f = st.left_force.unwrap();
    let df = size([f[0] - expected[0], f[1] - expected[1], f[2] - expected[2]]) / size(expected);
    let dx = line_distance(&st.nodes);
    eprintln!(
        "cross current: phi = {phi:.12} rad; statics {dx:.1e} m from the line, support force {df:.1e} of {:.2} N, free end {:.1e} N, {} iterations",
        size(expected),
        size(st.pin_forces[N]),
        st.iterations
    );
    assert!(dx < 1e-9, "statics {dx} m from the line");
    assert!(df < 1e-9, "support force {df} off");
    assert!(size(st.pin_forces[N]) < 1e-9 * size(expected));
    let rest = vec![[0.0; 3]; N + 1];
    let run = c.integrate(0.0, &vertical, &rest, 2e-2, &[40.0, 80.0, 120.0]);
    let d: Vec<f64> = run.iter().map(|s| line_distance(&s.nodes)).collect();
    eprintln!("cross current: dynamics {d:?} m from the line at 40, 80, 120 s");
    assert!(d[2] < 1e-7, "dynamics {} m from the line", d[2]);
}
