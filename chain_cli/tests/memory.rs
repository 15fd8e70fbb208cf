//! Memory does not grow with the duration of a run: the `chain run` path (streaming CSV
//! writers, plot samples capped at 4000 rows and 41 snapshots) peaks at the same heap for
//! 10 s (40 subintervals) and for 1e5 s (400 000 subintervals). Both write 10 001 rows,
//! more than the plot cap, so what is compared is what grows with the steps and the time.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use chain_cli::{Engine, RunArgs, run};

/// Tracks the bytes in use and their peak.
struct Peak;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(by: usize) {
    let now = IN_USE.fetch_add(by, Ordering::Relaxed) + by;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grew(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() {
            grew(new_size - layout.size());
        } else {
            IN_USE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Peak = Peak;

/// A slowly swaying chain (N = 4, M = 6), fixed T = 0.25 s, a row every 10 s.
const SCENE: &str = r#"
[chain]
links = 4
length = 12.0
weight = 20.0
[left]
x = "0"
y = "0"
[right]
x = "9 + 0.2*sin(0.05*t)"
y = "2"
[solver]
terms = 6
step = 0.25
[output]
duration = 10.0
interval = 10.0
"#;

/// Peak heap in use during one run, above what was in use before it.
fn peak_of(dir: &Path, duration: f64, interval: f64) -> usize {
    let scene = dir.join(format!("scene_{duration}.toml"));
    std::fs::write(
        &scene,
        SCENE.replace("interval = 10.0", &format!("interval = {interval}")),
    )
    .unwrap();
    let args = RunArgs {
        scene,
        out: dir.join(format!("out_{duration}")),
        duration: Some(duration),
        progress: false,
        engine: Engine::Generic,
        report: false,
    };
    let base = IN_USE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let outcome = run(&args).unwrap();
    assert!(outcome.completed, "{:?}", outcome.error);
    assert_eq!(outcome.report.output_rows(), 10_001);
    assert_eq!(outcome.report.subintervals(), (duration / 0.25) as u64);
    PEAK.load(Ordering::Relaxed) - base
}

/// 400 000 subintervals peak within 4 KiB of 40 (the summary's text differs by a few
/// digits; everything per row or per step is streamed, capped or reused).
#[test]
fn peak_memory_does_not_grow_with_duration() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("memory");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let short = peak_of(&dir, 10.0, 0.001);
    let long = peak_of(&dir, 1e5, 10.0);
    eprintln!("peak heap: 10 s {short} B, 1e5 s {long} B");
    assert!(long <= short + 4096, "10 s: {short} B, 1e5 s: {long} B");
}
