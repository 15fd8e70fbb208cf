//! A C host built against `include/chain.h` and the library with the system's C compiler
//! (`cc`), run on a coupled scene: its forces must be the Rust API's to the last bit (the
//! same calls through the ABI), its restored state must continue to the same forces, and
//! its bad calls must return their codes (the host checks them and exits non-zero if not).

mod common;

use std::path::Path;

use chain_core::coupling::CoupledLine;
use chain_core::kernel::GenericKernel;

/// Example 1's chain with its right end coupled (tolerance-driven steps).
fn scene() -> String {
    common::coupled_example1(10, Some(5), 1e-10)
}

#[test]
fn a_c_host_gets_the_rust_numbers() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("c_host");
    std::fs::create_dir_all(&out).expect("a folder for the host");
    let scene = out.join("coupled.toml");
    std::fs::write(&scene, self::scene()).expect("the scene");
    let host = common::build_host("host", &out);
    let ran = common::host_command(&host)
        .arg(&scene)
        .output()
        .expect("the host runs");
    let stdout = String::from_utf8_lossy(&ran.stdout);
    assert!(
        ran.status.success(),
        "the host failed:\n{}\n{stdout}",
        String::from_utf8_lossy(&ran.stderr)
    );
    let rows = |tag: &str| common::rows(&stdout, tag);
    let steps = rows("step ");
    let again = rows("again ");
    assert_eq!(steps.len(), 40);
    assert_eq!(again.len(), 20);
    assert_eq!(
        &steps[20..],
        &again[..],
        "the restored state continues bitwise"
    );

    // The same steps through the Rust API.
    let s = chain_core::scene::parse_scene(&self::scene()).expect("the scene");
    let mut line =
        CoupledLine::new(&s.model, &s.solver, GenericKernel::new(10, 5)).expect("coupled");
    let motion = |t: f64| {
        (
            [30.0 + 0.3 * t * t - 0.05 * t * t * t, 20.0 - 0.2 * t * t],
            [0.6 * t - 0.15 * t * t, -0.4 * t],
        )
    };
    let (x0, v0) = motion(0.0);
    line.init(x0, v0).expect("init");
    let (mut t, dt) = (0.0, 0.05);
    for row in &steps {
        let (x, xd) = motion(t + dt);
        let f = line.step(t, dt, x, xd, None).expect("step").force;
        t += dt;
        assert_eq!(row[0], t);
        assert_eq!([row[1], row[2], row[3]], [f[0], 0.0, f[1]], "at t = {t}");
    }
    // The tensions' magnitudes and the fairlead's position at the end.
    let tens = rows("tens ")[0];
    let last = steps[39];
    assert_eq!(tens[0], last[1].abs());
    assert_eq!(tens[1], last[3].abs());
    let fairlead: Vec<f64> = stdout
        .lines()
        .find_map(|l| l.strip_prefix("fairlead "))
        .expect("the fairlead's position")
        .split_whitespace()
        .map(|w| w.parse().expect("a number"))
        .collect();
    let (x, _) = motion(2.0);
    assert!(
        (fairlead[0] - x[0]).abs() < 1e-12
            && fairlead[1] == 0.0
            && (fairlead[2] - x[1]).abs() < 1e-12
    );
}
