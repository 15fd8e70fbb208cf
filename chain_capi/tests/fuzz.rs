//! Random input across the C ABI: random byte buffers (and corrupted, truncated copies of a
//! real state) to `chain_deserialize`, random kinematics and steps to `chain_step`. Each
//! call must return a documented code, never `CHAIN_ERR_INTERNAL` (a panic caught at the
//! boundary), and a good step afterwards must still succeed: the system survives.

use std::ffi::CString;
use std::path::Path;

mod common;

use chain_capi::*;
use proptest::prelude::*;

/// Example 1's chain in 6 links with its right end coupled.
fn scene() -> String {
    common::coupled_example1(6, Some(5), 1e-9)
}

/// A system of the scene above, initialised with the coupled point at (30, 0, 20) at rest,
/// after two steps (t = 0.1 s), and its saved state.
fn system() -> (*mut ChainSystem, Vec<u8>) {
    // One file per call: the tests run in parallel threads.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("scene{call}.toml"));
    std::fs::write(&path, scene()).unwrap();
    let c = CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a NUL-terminated path; pointers to live arrays below.
    unsafe {
        let sys = chain_create(c.as_ptr());
        assert!(!sys.is_null());
        let (x, xd) = ([30.0, 0.0, 20.0], [0.0; 3]);
        assert_eq!(chain_init(sys, x.as_ptr(), xd.as_ptr()), CHAIN_OK);
        let mut t = 0.0;
        good_step(sys, &mut t);
        good_step(sys, &mut t);
        assert_eq!(t, 0.1);
        let mut size = 0usize;
        assert_eq!(
            chain_serialize(sys, &mut size, std::ptr::null_mut()),
            CHAIN_OK
        );
        let mut state = vec![0u8; size];
        assert_eq!(
            chain_serialize(sys, &mut size, state.as_mut_ptr()),
            CHAIN_OK
        );
        (sys, state)
    }
}

/// A step of 0.05 s from `*t` with the coupled point held at (30, 0, 20); must succeed.
///
/// # Safety
/// `sys` from chain_create.
unsafe fn good_step(sys: *mut ChainSystem, t: &mut f64) {
    let (x, xd, mut f) = ([30.0, 0.0, 20.0], [0.0; 3], [0.0; 3]);
    let mut dt = 0.05;
    // SAFETY: live arrays and scalars.
    let rc = unsafe { chain_step(sys, x.as_ptr(), xd.as_ptr(), f.as_mut_ptr(), t, &mut dt) };
    assert_eq!(rc, CHAIN_OK, "a good step");
}

const CODES: [i32; 8] = [
    CHAIN_OK,
    CHAIN_ERR_FILE,
    CHAIN_ERR_ARGUMENT,
    CHAIN_ERR_NOT_INITIALISED,
    CHAIN_ERR_BEYOND_REACH,
    CHAIN_ERR_SINGULAR,
    CHAIN_ERR_NON_FINITE,
    CHAIN_ERR_STATE,
];

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Random buffers, and a real state cut or with bytes changed: a documented code each
    /// time; a buffer that is refused leaves the system able to step.
    #[test]
    fn random_states_are_refused_or_taken(
        noise in proptest::collection::vec(any::<u8>(), 0..600),
        cut in 0usize..2000,
        flips in proptest::collection::vec((0usize..2000, any::<u8>()), 0..4),
    ) {
        let (sys, state) = system();
        let mut corrupt = state.clone();
        for (at, b) in flips {
            let i = at % corrupt.len();
            corrupt[i] ^= b;
        }
        corrupt.truncate(cut.min(corrupt.len()));
        for buffer in [&noise, &corrupt] {
            // SAFETY: a live buffer of its length.
            let rc = unsafe { chain_deserialize(sys, buffer.as_ptr(), buffer.len()) };
            prop_assert!(CODES.contains(&rc), "code {rc}");
            // Whatever it took, the real state goes back in and the system steps on.
            // SAFETY: from chain_create; a live buffer.
            unsafe {
                prop_assert_eq!(chain_deserialize(sys, state.as_ptr(), state.len()), CHAIN_OK);
                let mut t = 0.1;
                good_step(sys, &mut t);
            }
        }
        // SAFETY: from chain_create, closed once.
        unsafe { chain_close(sys) };
    }

    /// Random kinematics and steps (non-finite, huge, negative): a documented code each
    /// time, and the system unchanged by those refused.
    #[test]
    fn random_kinematics_get_codes(
        x in proptest::array::uniform3(prop_oneof![any::<f64>(), -100.0..100.0f64]),
        xd in proptest::array::uniform3(prop_oneof![any::<f64>(), -10.0..10.0f64]),
        dt in prop_oneof![any::<f64>(), 0.0..0.5f64],
    ) {
        let (sys, state) = system();
        let mut f = [0.0; 3];
        let mut t = 0.1;
        let mut h = dt;
        // SAFETY: live arrays and scalars; sys from chain_create.
        let rc = unsafe { chain_step(sys, x.as_ptr(), xd.as_ptr(), f.as_mut_ptr(), &mut t, &mut h) };
        prop_assert!(CODES.contains(&rc), "code {rc}");
        if rc != CHAIN_OK {
            prop_assert_eq!(t, 0.1);
            let mut size = 0usize;
            // SAFETY: as above.
            unsafe { chain_serialize(sys, &mut size, std::ptr::null_mut()) };
            let mut now = vec![0u8; size];
            unsafe { chain_serialize(sys, &mut size, now.as_mut_ptr()) };
            prop_assert_eq!(now, state, "a refused step changed the state");
            // SAFETY: from chain_create.
            unsafe { good_step(sys, &mut t) };
        }
        // SAFETY: from chain_create, closed once.
        unsafe { chain_close(sys) };
    }
}
