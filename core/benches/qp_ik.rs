//! The QP differential IK's cost per control cycle, against the damped
//! pseudo-inverse step of `ik-fault-aware` in the same run: criterion timings
//! of one controller update on recorded episode states, then, over whole
//! in-process episodes (no fault and the paper's permanent fault, 10 seeds
//! each), the distribution of one cycle's time (p50/p99/max) and the QP's
//! interior-point iteration counts, printed. The goal is a 1 kHz loop:
//! p99 ≤ 100 µs.
//!
//! `cargo bench -p ftc-core --bench qp_ik -- --quick`

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use criterion::{criterion_group, Criterion};
use ftc_core::config::TaskConfig;
use ftc_core::controller::{Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::Scenario;
use ftc_core::physics::NUM_JOINTS;

/// One episode's controller inputs as (step, time, position, velocity, faults).
type Recorded = (u32, f64, [f64; NUM_JOINTS], [f64; NUM_JOINTS], [bool; 7]);

fn controller(cfg: &Arc<TaskConfig>, mode: IkMode) -> IkBaseline {
    IkBaseline::new(
        mode,
        IkBaselineConfig::shipped().expect("ik settings"),
        Arc::clone(cfg),
    )
    .expect("controller")
}

fn env(cfg: &Arc<TaskConfig>, scenario: Option<&str>) -> DrawerEnv {
    let mut env = DrawerEnv::new(Arc::clone(cfg)).expect("env");
    if let Some(name) = scenario {
        let sc = Scenario::load_named(name, &cfg.joint_names()).expect("scenario");
        env.set_fault_plan(FaultPlan::Scenario(sc));
    }
    env
}

/// Runs `mode` for one episode, timing each update (ns) and recording the
/// QP's iterations; returns the inputs it saw.
fn episode(
    cfg: &Arc<TaskConfig>,
    mode: IkMode,
    scenario: Option<&str>,
    seed: u64,
    times_ns: &mut Vec<u64>,
    iterations: &mut Vec<u32>,
) -> Vec<Recorded> {
    let mut env = env(cfg, scenario);
    env.reset(seed);
    let mut c = controller(cfg, mode);
    c.reset(&env.state().position);
    let mut out = [0.0; NUM_JOINTS];
    let mut recorded = Vec::new();
    loop {
        let faults: [bool; 7] = std::array::from_fn(|i| {
            matches!(env.health(i), ftc_core::driver::DriverHealth::Fault(_))
        });
        let s = *env.state();
        let input = ControllerInput {
            step: env.step_index(),
            time_s: env.time(),
            position: &s.position,
            velocity: &s.velocity,
            drawer_position: s.drawer_position,
            drawer_velocity: s.drawer_velocity,
            oracle_faults: mode.is_oracle().then_some(&faults),
        };
        let t = Instant::now();
        c.update(&input, &mut out);
        times_ns.push(t.elapsed().as_nanos() as u64);
        if let Some(qp) = c.qp() {
            iterations.push(qp.info().iterations);
        }
        recorded.push((input.step, input.time_s, s.position, s.velocity, faults));
        match env.step_targets(&out) {
            Ok(r) if !r.done => {}
            _ => break,
        }
    }
    recorded
}

fn percentile(sorted: &[u64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize] as f64 / 1e3
}

fn distribution() {
    let cfg = Arc::new(TaskConfig::shipped().expect("task"));
    for mode in [IkMode::QpFaultAwareOracle, IkMode::FaultAwareOracle] {
        for scenario in [None, Some("permanent")] {
            let (mut t, mut it) = (Vec::new(), Vec::new());
            for seed in 0..10 {
                episode(&cfg, mode, scenario, seed, &mut t, &mut it);
            }
            t.sort_unstable();
            it.sort_unstable();
            let iters = if it.is_empty() {
                "-".to_string()
            } else {
                format!(
                    "iterations p50 {} p99 {} max {}",
                    it[it.len() / 2],
                    it[((it.len() - 1) as f64 * 0.99) as usize],
                    it[it.len() - 1]
                )
            };
            println!(
                "{:<26} {:<10} cycles {:>5}: p50 {:>6.1} µs  p99 {:>6.1} µs  max {:>6.1} µs  {iters}",
                mode.name(),
                scenario.unwrap_or("no_fault"),
                t.len(),
                percentile(&t, 0.5),
                percentile(&t, 0.99),
                percentile(&t, 1.0),
            );
        }
    }
}

fn update_cost(c: &mut Criterion) {
    let cfg = Arc::new(TaskConfig::shipped().expect("task"));
    for mode in [IkMode::QpFaultAwareOracle, IkMode::FaultAwareOracle] {
        let recorded = episode(
            &cfg,
            mode,
            Some("permanent"),
            0,
            &mut Vec::new(),
            &mut Vec::new(),
        );
        let mut ctl = controller(&cfg, mode);
        ctl.reset(&recorded[0].2);
        let mut out = [0.0; NUM_JOINTS];
        let mut k = 0;
        c.bench_function(&format!("controller_update/{}", mode.name()), |b| {
            b.iter(|| {
                // Replays the episode's states in order, over and over.
                if k == recorded.len() {
                    k = 0;
                    ctl.reset(&recorded[0].2);
                }
                let (step, time_s, position, velocity, faults) = &recorded[k];
                k += 1;
                ctl.update(
                    &ControllerInput {
                        step: *step,
                        time_s: *time_s,
                        position,
                        velocity,
                        drawer_position: 0.0,
                        drawer_velocity: 0.0,
                        oracle_faults: Some(faults),
                    },
                    black_box(&mut out),
                );
            })
        });
    }
}

criterion_group!(benches, update_cost);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    distribution();
}
