//! How many heap allocations one `act` call makes (tract allocates each
//! operator's output per run; the input tensor is reused). A regression
//! guard, and the number the docs quote.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use ftc_core::config::TaskConfig;
use ftc_policy::OnnxPolicy;

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn act_allocates_only_tracts_intermediate_tensors() {
    let cfg = TaskConfig::shipped().unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/valid.onnx");
    let mut p = OnnxPolicy::load(path, &cfg, "task-fnv1a64:f1x7ure0f1x7ure0").unwrap();
    let mut out = [0.0f32; 9];
    let obs = [0.25f32; 23];
    for _ in 0..10 {
        p.act(&obs, &mut out).unwrap();
    }
    let n = 100;
    let before = ALLOCS.load(Ordering::Relaxed);
    for _ in 0..n {
        p.act(&obs, &mut out).unwrap();
    }
    let per_call = (ALLOCS.load(Ordering::Relaxed) - before) as f64 / n as f64;
    println!("allocations per act(): {per_call}");
    // Two Gemm layers with ReLU and tanh: a few output tensors and their Arcs.
    assert!(per_call <= 16.0, "{per_call} allocations per act()");
    // A refused observation allocates nothing.
    let before = ALLOCS.load(Ordering::Relaxed);
    let _ = p.act(&[f32::NAN; 23], &mut out);
    assert_eq!(ALLOCS.load(Ordering::Relaxed) - before, 0);
}
