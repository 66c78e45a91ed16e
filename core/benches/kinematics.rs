//! Benchmarks of `ftc_core::kinematics` on the Panda, fixed seeds: forward
//! kinematics, forward kinematics with the Jacobian, one IK step, gravity
//! compensation, the mass matrix and a full solve; then TRAC-IK's protocol (10,000 random
//! reachable poses, tolerance 1e-5, 5 ms timeout, seeded at the middle of the
//! joint limits), printed as solve rate and mean time.
//!
//! `cargo bench -p ftc-core --bench kinematics -- --quick`

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, Criterion};
use ftc_core::kinematics::{ArmKinematics, IkParams, JointVector};
use nalgebra::{Isometry3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// 1024 configurations within the limits, from a fixed seed.
fn configurations(k: &ArmKinematics, seed: u64) -> Vec<JointVector> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..1024)
        .map(|_| k.random_configuration(&mut rng))
        .collect()
}

fn kinematics(c: &mut Criterion) {
    let k = ArmKinematics::panda().expect("assets/panda.urdf");
    let qs = configurations(&k, 1);
    let targets: Vec<Isometry3<f64>> = configurations(&k, 2).iter().map(|q| k.forward(q)).collect();
    let g = Vector3::new(0.0, 0.0, -9.81);
    let mut i = 0;
    let mut next = move || {
        i = (i + 1) % 1024;
        i
    };
    c.bench_function("forward", |b| b.iter(|| k.forward(black_box(&qs[next()]))));
    c.bench_function("forward_and_jacobian", |b| {
        b.iter(|| k.forward_and_jacobian(black_box(&qs[next()])))
    });
    let params = IkParams::default();
    c.bench_function("ik_step", |b| {
        b.iter(|| {
            let n = next();
            k.ik_step(black_box(&qs[n]), black_box(&targets[n]), &params)
        })
    });
    c.bench_function("gravity_compensation", |b| {
        b.iter(|| k.gravity_compensation(black_box(&qs[next()]), &g))
    });
    // The simulated joint controller's inertial feed-forward, every physics step.
    c.bench_function("mass_matrix", |b| {
        b.iter(|| k.mass_matrix(black_box(&qs[next()])))
    });
    let q0 = k.mid_configuration();
    c.bench_function("solve_random_pose_from_mid", |b| {
        b.iter(|| k.solve(&q0, black_box(&targets[next()]), &params))
    });
}

/// TRAC-IK's benchmark protocol, printed.
fn trac_ik_protocol() {
    let k = ArmKinematics::panda().expect("assets/panda.urdf");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let targets: Vec<Isometry3<f64>> = (0..10_000)
        .map(|_| k.forward(&k.random_configuration(&mut rng)))
        .collect();
    let params = IkParams::default();
    let q0 = k.mid_configuration();
    let (mut solved, mut iterations, mut restarts) = (0usize, 0usize, 0usize);
    let mut worst = 0.0f64;
    let t0 = Instant::now();
    for target in &targets {
        let t = Instant::now();
        let sol = k.solve(&q0, target, &params);
        worst = worst.max(t.elapsed().as_secs_f64());
        solved += sol.converged as usize;
        iterations += sol.iterations;
        restarts += sol.restarts;
    }
    let total = t0.elapsed().as_secs_f64();
    let n = targets.len() as f64;
    println!(
        "TRAC-IK protocol (Panda, 10,000 random poses, tol 1e-5, 5 ms timeout): \
         solve rate {:.2} %, mean {:.1} µs, worst {:.2} ms, mean {:.1} iterations, {:.2} restarts",
        100.0 * solved as f64 / n,
        1e6 * total / n,
        1e3 * worst,
        iterations as f64 / n,
        restarts as f64 / n
    );
}

criterion_group!(benches, kinematics);

fn main() {
    trac_ik_protocol();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
