//! Batch-1 inference latency of a policy network with tract: the paper's
//! actor, a 23→512→256→9 ReLU MLP with tanh output (docs/facts.md §2), random
//! weights from a fixed seed, exported like the trainer's (torch.onnx,
//! TorchScript exporter, opset 17, symbolic batch).
//!
//! The file is made by `policy/tests/fixtures/make_fixtures.py --bench DIR`;
//! `policy/benches/run.sh` makes it, runs this and the onnxruntime anchor
//! (`onnxruntime_anchor.py`) on the same file in one session.
//!
//! Besides criterion's mean, prints p50/p99/p99.9 over individually timed
//! calls (what a 60 Hz control loop cares about is the tail).
//!
//!     FTC_BENCH_POLICY=path/to/mlp.onnx cargo bench -p ftc-policy --bench inference
//!
//! Any policy file of the shipped task runs here (`policies/default.onnx`
//! too): the inputs have the policy's own length (23, or its history's
//! `frames × 32`). Only the network is timed, not a residual policy's base.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use ftc_core::config::TaskConfig;
use ftc_core::task::ACTION_DIM;
use ftc_policy::{task_version_of_file, OnnxPolicy};

fn policy_path() -> PathBuf {
    std::env::var_os("FTC_BENCH_POLICY")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../target/policy-bench/mlp_512_256.onnx")
        })
}

/// Fixed-seed inputs of `dim` values in the observation's range (a small
/// LCG, so the bench needs no RNG crate).
fn observations(n: usize, dim: usize) -> Vec<Vec<f32>> {
    let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
    (0..n)
        .map(|_| {
            (0..dim)
                .map(|_| {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
                })
                .collect()
        })
        .collect()
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn bench(c: &mut Criterion) {
    let path = policy_path();
    if !path.exists() {
        eprintln!(
            "{} is missing: run policy/benches/run.sh (or make_fixtures.py --bench DIR and set FTC_BENCH_POLICY)",
            path.display()
        );
        return;
    }
    let task_file = ftc_core::assets::asset("task.yaml");
    let cfg = TaskConfig::from_file(&task_file).expect("shipped task");
    let version = task_version_of_file(&task_file).expect("task version");
    let t = Instant::now();
    let mut policy = OnnxPolicy::load(&path, &cfg, &version).expect("bench policy loads");
    println!(
        "tract load+check+optimise+probe: {:.2} ms (sha256 {})",
        t.elapsed().as_secs_f64() * 1e3,
        &policy.sha256()[..16]
    );
    let obs = observations(1024, policy.input_dim());
    let mut out = [0.0f32; ACTION_DIM];

    // Individually timed calls for the tail.
    for o in obs.iter().take(1000) {
        policy.act(o, &mut out).unwrap();
    }
    let n = 20_000;
    let mut lat = Vec::with_capacity(n);
    for i in 0..n {
        let o = &obs[i % obs.len()];
        let t = Instant::now();
        policy.act(black_box(o), &mut out).unwrap();
        lat.push(t.elapsed().as_secs_f64() * 1e6);
        black_box(&out);
    }
    lat.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "tract act() batch 1, {n} calls: p50 {:.2} µs, p99 {:.2} µs, p99.9 {:.2} µs, max {:.2} µs",
        percentile(&lat, 0.5),
        percentile(&lat, 0.99),
        percentile(&lat, 0.999),
        lat[n - 1]
    );

    let mut i = 0;
    c.bench_function("tract_act_batch1", |b| {
        b.iter(|| {
            i = (i + 1) % obs.len();
            policy.act(black_box(&obs[i]), &mut out).unwrap();
            black_box(&out);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
