//! Benchmarks of the drawer environment, fixed seeds. One control step is
//! `timing.decimation` (2) physics steps of 1/120 s.
//!
//! Printed first, as control steps per second, median of `FTC_BENCH_REPEATS`
//! timed runs (default 9), each both by the wall clock and by the CPU time of
//! the measuring thread (the latter leaves out the time the thread waited
//! for a core, so it holds up better on a loaded machine):
//! - `free_hold`: one env, zero actions (the arm holds its start pose);
//! - `free_sine`: one env, the arm joints tracking small sines (±0.15 rad,
//!   2 s period) around the start pose, in free space;
//! - `contact_replay`: one env replaying the joint targets of one closed-loop
//!   IK episode (recorded once, seed 0): reach, grasp and pull the drawer
//!   open; `_grasping` / `_not_grasping` split its steps by whether both
//!   fingers hold the handle;
//! - `contact_live_ik`: that episode with the controller running live, and
//!   `ik_controller_update`, the controller's own µs per step in it;
//! - `physics_*`: the same motions on a bare `PandaScene` (the drives'
//!   commands, 2 × `substep`, the state read), without drivers, reward,
//!   task frames or contact report;
//! - `batch64_pool*`: `BatchedEnv` with 64 envs and uniform random actions
//!   in [-1, 1] (auto-reset included), on rayon's global pool (all cores)
//!   and on a 1-thread pool: env steps per second in all; its CPU figure is
//!   the whole process's CPU time;
//! - `reset_in_place` (`DrawerEnv::reset`) and `rebuild` (`DrawerEnv::new`
//!   from the URDFs), µs per call.
//!
//! Then the same cases under criterion.
//!
//! `cargo bench -p ftc-core --bench env -- --quick`
//!
//! With `FTC_BENCH_JSON=path` the figures and the recorded episode (start
//! configuration, joint targets, drawer opening and grasp flag per step) are
//! also written to `path`, for `scripts/bench_mujoco.py`. With
//! `FTC_BENCH_SKIP_CRITERION=1` only the printed table runs.

use std::fmt::Write as _;
use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use criterion::{criterion_group, Criterion};
use ftc_core::batch::{BatchStep, BatchedEnv};
use ftc_core::config::TaskConfig;
use ftc_core::controller::{Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::driver::{Actuation, DriveGains};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::physics::{PandaScene, NUM_JOINTS};
use ftc_core::task::ACTION_DIM;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SEED: u64 = 0;
const FREE_STEPS: usize = 1000;
const BATCH_N: usize = 64;
const BATCH_STEPS: usize = 100;
const SINE_AMPLITUDE_RAD: f64 = 0.15;
const SINE_PERIOD_S: f64 = 2.0;

fn task() -> Arc<TaskConfig> {
    Arc::new(TaskConfig::shipped().expect("assets/task.yaml"))
}

/// CPU clocks (`clock_gettime` through rustix).
mod cpu {
    use rustix::time::{clock_gettime, ClockId};

    fn seconds(id: ClockId) -> f64 {
        let ts = clock_gettime(id);
        ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
    }

    /// CPU time of the calling thread, s.
    pub fn thread() -> f64 {
        seconds(ClockId::ThreadCPUTime)
    }

    /// CPU time of the whole process (all threads), s.
    pub fn process() -> f64 {
        seconds(ClockId::ProcessCPUTime)
    }
}

/// One closed-loop IK episode: start configuration and per-step targets.
struct Episode {
    start: [f64; NUM_JOINTS],
    targets: Vec<[f64; NUM_JOINTS]>,
    drawer: Vec<f64>,
    grasping: Vec<bool>,
    success: bool,
}

fn ik_controller(cfg: &Arc<TaskConfig>) -> IkBaseline {
    let ik = IkBaselineConfig::shipped().expect("assets/controllers/ik_baseline.yaml");
    IkBaseline::new(IkMode::ClosedLoop, ik, Arc::clone(cfg)).expect("IK baseline")
}

/// A controller that records what the one it wraps commands, and the CPU
/// time that one spends.
struct Recorder<'a> {
    inner: &'a mut IkBaseline,
    targets: Vec<[f64; NUM_JOINTS]>,
    cpu_s: f64,
}

impl Controller for Recorder<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn reset(&mut self, start: &[f64; NUM_JOINTS]) {
        self.inner.reset(start);
    }

    fn update(&mut self, input: &ControllerInput, out: &mut [f64; NUM_JOINTS]) {
        let t0 = cpu::thread();
        self.inner.update(input, out);
        self.cpu_s += cpu::thread() - t0;
        self.targets.push(*out);
    }
}

/// Runs the controller for one episode on `env` from seed [`SEED`]
/// (`controller::run_episode`), recording what it commanded, then replays
/// that once for the drawer opening and grasp flag of each step.
fn record_episode(env: &mut DrawerEnv, c: &mut IkBaseline) -> Episode {
    env.reset(SEED);
    let start = env.state().position;
    let mut rec = Recorder {
        inner: c,
        targets: Vec::new(),
        cpu_s: 0.0,
    };
    let stats = ftc_core::controller::run_episode(env, &mut rec, false);
    let mut ep = Episode {
        start,
        targets: rec.targets,
        drawer: Vec::new(),
        grasping: Vec::new(),
        success: stats.success,
    };
    env.reset(SEED);
    for t in &ep.targets {
        let r = env.step_targets(t).expect("finite targets");
        ep.drawer.push(env.state().drawer_position);
        ep.grasping.push(r.grasping);
    }
    ep
}

/// Runs the controller live for one episode from seed [`SEED`]: (steps, controller CPU s).
fn live_episode(env: &mut DrawerEnv, c: &mut IkBaseline) -> (usize, f64) {
    env.reset(SEED);
    let mut rec = Recorder {
        inner: c,
        targets: Vec::with_capacity(512),
        cpu_s: 0.0,
    };
    ftc_core::controller::run_episode(env, &mut rec, false);
    (rec.targets.len(), rec.cpu_s)
}

/// The sine targets of step `k` around `start`.
fn sine_targets(start: &[f64; NUM_JOINTS], k: usize, dt: f64) -> [f64; NUM_JOINTS] {
    let mut t = *start;
    let w = std::f64::consts::TAU / SINE_PERIOD_S;
    for (i, ti) in t.iter_mut().enumerate().take(7) {
        *ti += SINE_AMPLITUDE_RAD * (w * k as f64 * dt + i as f64).sin();
    }
    t
}

/// What the healthy drivers ask of the scene for given targets (as
/// `SimulatedDriver` does: clamp into the limits, PD gains, gravity
/// compensation, effort limit).
struct Drives {
    gains: [DriveGains; NUM_JOINTS],
    effort: [f64; NUM_JOINTS],
    lower: [f64; NUM_JOINTS],
    upper: [f64; NUM_JOINTS],
}

impl Drives {
    fn new(cfg: &TaskConfig, scene: &PandaScene) -> Self {
        let a = &cfg.actuators;
        let lim = scene.joint_limits();
        Self {
            gains: std::array::from_fn(|i| {
                let (stiffness, damping) = if i < 7 {
                    (a.arm.stiffness, a.arm.damping)
                } else {
                    (a.fingers.stiffness, a.fingers.damping)
                };
                DriveGains { stiffness, damping }
            }),
            effort: lim.map(|l| l.max_effort),
            lower: lim.map(|l| l.lower),
            upper: lim.map(|l| l.upper),
        }
    }

    fn actuation(&self, targets: &[f64; NUM_JOINTS]) -> [Actuation; NUM_JOINTS] {
        std::array::from_fn(|i| Actuation::Drive {
            target: targets[i].clamp(self.lower[i], self.upper[i]),
            gains: self.gains[i],
            max_effort: self.effort[i],
            gravity_compensation: true,
        })
    }
}

/// One control step of the bare scene: the drives' commands, `decimation`
/// substeps, the state read. Returns the drawer opening.
fn physics_step(
    scene: &mut PandaScene,
    drives: &Drives,
    targets: &[f64; NUM_JOINTS],
    decimation: u32,
) -> f64 {
    let act = drives.actuation(targets);
    for _ in 0..decimation {
        scene.substep(&act);
    }
    scene.state().drawer_position
}

/// Median, lowest and highest of some samples.
#[derive(Clone, Copy, Debug)]
struct Stat {
    median: f64,
    min: f64,
    max: f64,
}

impl Stat {
    fn of(v: &[f64]) -> Self {
        let mut v = v.to_vec();
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Self {
            median,
            min: v[0],
            max: v[n - 1],
        }
    }
}

/// A rate (per second) by the wall clock and by CPU time.
#[derive(Clone, Copy, Debug)]
struct Rate {
    wall: Stat,
    cpu: Stat,
}

/// Which CPU clock a measurement reads.
#[derive(Clone, Copy)]
enum CpuClock {
    Thread,
    Process,
}

impl CpuClock {
    fn now(self) -> f64 {
        match self {
            CpuClock::Thread => cpu::thread(),
            CpuClock::Process => cpu::process(),
        }
    }
}

/// Times `run` (which returns how many steps it took) `repeats` times after
/// one warm-up run: steps per second.
fn rate(repeats: usize, clock: CpuClock, mut run: impl FnMut() -> usize) -> Rate {
    run();
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        let (t, c) = (Instant::now(), clock.now());
        let n = run() as f64;
        cpu.push(n / (clock.now() - c));
        wall.push(n / t.elapsed().as_secs_f64());
    }
    Rate {
        wall: Stat::of(&wall),
        cpu: Stat::of(&cpu),
    }
}

/// The printed figures, in print order.
struct Table {
    /// (name, unit, rate): unit "steps_per_s" or "us" (µs per call, from the inverted rate).
    rows: Vec<(String, &'static str, Rate)>,
}

impl Table {
    fn steps(&mut self, name: &str, r: Rate) {
        println!(
            "{name:28} {:>8.0} steps/s wall [{:>6.0}–{:>6.0}]  {:>8.0} steps/s CPU = {:>7.2} µs/step",
            r.wall.median,
            r.wall.min,
            r.wall.max,
            r.cpu.median,
            1e6 / r.cpu.median
        );
        self.rows.push((name.into(), "steps_per_s", r));
    }

    /// A per-call cost from a calls-per-second rate, in µs.
    fn micros(&mut self, name: &str, r: Rate) {
        let us = |s: Stat| Stat {
            median: 1e6 / s.median,
            min: 1e6 / s.max,
            max: 1e6 / s.min,
        };
        let r = Rate {
            wall: us(r.wall),
            cpu: us(r.cpu),
        };
        println!(
            "{name:28} {:>8.2} µs wall    [{:>6.2}–{:>6.2}]  {:>8.2} µs CPU",
            r.wall.median, r.wall.min, r.wall.max, r.cpu.median
        );
        self.rows.push((name.into(), "us", r));
    }
}

fn repeats() -> usize {
    std::env::var("FTC_BENCH_REPEATS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(9)
        .max(1)
}

/// The printed table (and the JSON for the MuJoCo comparison).
fn steps_table() {
    let cfg = task();
    let dec = cfg.timing.decimation;
    let dt = cfg.timing.control_dt_s();
    let reps = repeats();
    let mut table = Table { rows: Vec::new() };
    println!(
        "ftc env bench: {dec} physics steps of {:.5} s per control step; {} threads in rayon's pool; \
         median of {reps} runs [lowest–highest]",
        cfg.timing.physics_dt_s,
        rayon::current_num_threads()
    );

    let mut env = DrawerEnv::new(Arc::clone(&cfg)).expect("env");
    let mut ik = ik_controller(&cfg);
    let ep = record_episode(&mut env, &mut ik);
    let n_grasp = ep.grasping.iter().filter(|g| **g).count();
    println!(
        "recorded closed-loop IK episode (seed {SEED}): {} steps, success {}, drawer {:.3} m, {} steps grasping",
        ep.targets.len(),
        ep.success,
        ep.drawer.last().copied().unwrap_or(0.0),
        n_grasp
    );
    let t = CpuClock::Thread;

    // (a) Free space.
    env.reset(SEED);
    let start = env.state().position;
    let zero = [0.0f32; ACTION_DIM];
    let r = rate(reps, t, || {
        env.reset(SEED);
        for _ in 0..FREE_STEPS {
            black_box(env.step_action(&zero));
        }
        FREE_STEPS
    });
    table.steps("free_hold", r);
    let (mut min_tcp_x, mut grasps) = (f64::INFINITY, 0);
    let r = rate(reps, t, || {
        env.reset(SEED);
        for k in 0..FREE_STEPS {
            let r = env
                .step_targets(&sine_targets(&start, k, dt))
                .expect("finite");
            grasps += usize::from(r.grasping);
            min_tcp_x = min_tcp_x.min(env.scene().tcp_pose().translation.x);
        }
        FREE_STEPS
    });
    table.steps("free_sine", r);
    println!("  (free_sine: TCP x ≥ {min_tcp_x:.3} m, the closed drawer's handle is at x 0.352 m; {grasps} grasping steps)");

    // (b) Contact: replay the recorded targets.
    let mut replay_drawer = 0.0;
    let r = rate(reps, t, || {
        env.reset(SEED);
        for t in &ep.targets {
            black_box(env.step_targets(t).expect("finite"));
        }
        replay_drawer = env.state().drawer_position;
        ep.targets.len()
    });
    table.steps("contact_replay", r);
    // The same replay with each step timed, split by whether both fingers held the handle.
    let (mut grasp, mut free) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
    for _ in 0..reps {
        env.reset(SEED);
        let (mut g, mut f) = ([0.0; 3], [0.0; 3]);
        for target in &ep.targets {
            let (w0, c0) = (Instant::now(), cpu::thread());
            let r = env.step_targets(target).expect("finite");
            let (c, w) = (cpu::thread() - c0, w0.elapsed().as_secs_f64());
            let b = if r.grasping { &mut g } else { &mut f };
            b[0] += w;
            b[1] += c;
            b[2] += 1.0;
        }
        for (acc, (wall, cpu)) in [(g, &mut grasp), (f, &mut free)] {
            if acc[2] > 0.0 {
                wall.push(acc[2] / acc[0]);
                cpu.push(acc[2] / acc[1]);
            }
        }
    }
    for (name, (wall, cpu)) in [
        ("contact_replay_grasping", grasp),
        ("contact_replay_not_grasping", free),
    ] {
        if !wall.is_empty() {
            table.steps(
                name,
                Rate {
                    wall: Stat::of(&wall),
                    cpu: Stat::of(&cpu),
                },
            );
        }
    }
    println!(
        "  (the replay ends with the drawer at {replay_drawer:.3} m; recorded {:.3} m)",
        ep.drawer.last().copied().unwrap_or(0.0)
    );
    let mut ctrl = Vec::new();
    let r = rate(reps, t, || {
        let (n, cpu_s) = live_episode(&mut env, &mut ik);
        ctrl.push(n as f64 / cpu_s);
        n
    });
    table.steps("contact_live_ik", r);
    let ctrl = Stat::of(&ctrl[1..]);
    table.micros(
        "ik_controller_update",
        Rate {
            wall: ctrl,
            cpu: ctrl,
        },
    );

    // Physics only: a bare scene, the same motions.
    let mut scene = PandaScene::new(&cfg).expect("scene");
    let drives = Drives::new(&cfg, &scene);
    let r = rate(reps, t, || {
        scene.reset(&start, 0.0);
        for _ in 0..FREE_STEPS {
            black_box(physics_step(&mut scene, &drives, &start, dec));
        }
        FREE_STEPS
    });
    table.steps("physics_hold", r);
    let r = rate(reps, t, || {
        scene.reset(&start, 0.0);
        for k in 0..FREE_STEPS {
            black_box(physics_step(
                &mut scene,
                &drives,
                &sine_targets(&start, k, dt),
                dec,
            ));
        }
        FREE_STEPS
    });
    table.steps("physics_sine", r);
    let mut physics_drawer = 0.0;
    let r = rate(reps, t, || {
        scene.reset(&ep.start, 0.0);
        for target in &ep.targets {
            physics_drawer = physics_step(&mut scene, &drives, target, dec);
        }
        ep.targets.len()
    });
    table.steps("physics_contact_replay", r);
    println!("  (the bare-scene replay ends with the drawer at {physics_drawer:.3} m)");

    // (c) 64 envs.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let actions: Vec<Vec<f32>> = (0..BATCH_STEPS)
        .map(|_| {
            (0..BATCH_N * ACTION_DIM)
                .map(|_| rng.random_range(-1.0f32..=1.0))
                .collect()
        })
        .collect();
    let mut batch =
        BatchedEnv::new(Arc::clone(&cfg), BATCH_N, FaultPlan::None, SEED).expect("batch");
    let mut out = BatchStep::default();
    let run_batch = |batch: &mut BatchedEnv, out: &mut BatchStep| {
        batch.reset_all(SEED);
        for a in &actions {
            batch.step(a, out).expect("step");
        }
        BATCH_N * BATCH_STEPS
    };
    let p = CpuClock::Process;
    let r = rate(reps, p, || run_batch(&mut batch, &mut out));
    table.steps(
        &format!("batch{BATCH_N}_pool{}", rayon::current_num_threads()),
        r,
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let r = one.install(|| rate(reps, p, || run_batch(&mut batch, &mut out)));
    table.steps(&format!("batch{BATCH_N}_pool1"), r);

    // (d) Resets.
    let n_resets = 2000;
    let r = rate(reps, t, || {
        for s in 0..n_resets {
            env.reset(black_box(s as u64));
        }
        n_resets
    });
    table.micros("reset_in_place", r);
    let n_builds = 20;
    let r = rate(reps, t, || {
        for _ in 0..n_builds {
            black_box(DrawerEnv::new(Arc::clone(&cfg)).expect("env"));
        }
        n_builds
    });
    table.micros("rebuild", r);

    if let Ok(path) = std::env::var("FTC_BENCH_JSON") {
        write_json(&path, &cfg, &ep, &table).expect("writing FTC_BENCH_JSON");
        println!("wrote {path}");
    }
}

fn list(v: impl IntoIterator<Item = String>) -> String {
    format!("[{}]", v.into_iter().collect::<Vec<_>>().join(","))
}

fn write_json(path: &str, cfg: &TaskConfig, ep: &Episode, table: &Table) -> std::io::Result<()> {
    let f = |x: f64| format!("{x:.9e}");
    let row = |r: &[f64; NUM_JOINTS]| list(r.iter().map(|x| f(*x)));
    let stat = |s: &Stat| {
        format!(
            "{{\"median\": {}, \"min\": {}, \"max\": {}}}",
            f(s.median),
            f(s.min),
            f(s.max)
        )
    };
    let mut s = String::from("{\n");
    let _ = writeln!(s, "  \"seed\": {SEED},");
    let _ = writeln!(s, "  \"physics_dt_s\": {},", f(cfg.timing.physics_dt_s));
    let _ = writeln!(s, "  \"decimation\": {},", cfg.timing.decimation);
    let _ = writeln!(s, "  \"rayon_threads\": {},", rayon::current_num_threads());
    let names = cfg.joint_names().map(|n| format!("\"{n}\""));
    let _ = writeln!(s, "  \"joint_names\": {},", list(names));
    let _ = writeln!(s, "  \"start\": {},", row(&ep.start));
    let _ = writeln!(s, "  \"targets\": {},", list(ep.targets.iter().map(row)));
    let _ = writeln!(
        s,
        "  \"drawer\": {},",
        list(ep.drawer.iter().map(|x| f(*x)))
    );
    let _ = writeln!(
        s,
        "  \"grasping\": {},",
        list(ep.grasping.iter().map(|g| u8::from(*g).to_string()))
    );
    let _ = writeln!(s, "  \"success\": {},", ep.success);
    let results = table.rows.iter().map(|(name, unit, r)| {
        format!(
            "\"{name}\": {{\"unit\": \"{unit}\", \"wall\": {}, \"cpu\": {}}}",
            stat(&r.wall),
            stat(&r.cpu)
        )
    });
    let _ = writeln!(
        s,
        "  \"results\": {{{}}}",
        results.collect::<Vec<_>>().join(",\n    ")
    );
    s.push_str("}\n");
    std::fs::write(path, s)
}

fn env_benches(c: &mut Criterion) {
    let cfg = task();
    let dec = cfg.timing.decimation;
    let dt = cfg.timing.control_dt_s();
    let mut env = DrawerEnv::new(Arc::clone(&cfg)).expect("env");
    let mut ik = ik_controller(&cfg);
    let ep = record_episode(&mut env, &mut ik);
    env.reset(SEED);
    let start = env.state().position;

    let zero = [0.0f32; ACTION_DIM];
    let mut k = 0;
    c.bench_function("env_step_free_hold", |b| {
        b.iter(|| {
            k += 1;
            if k % 500 == 0 {
                env.reset(SEED);
            }
            env.step_action(black_box(&zero))
        })
    });
    let mut k = 0;
    env.reset(SEED);
    c.bench_function("env_step_free_sine", |b| {
        b.iter(|| {
            k = (k + 1) % 500;
            if k == 0 {
                env.reset(SEED);
            }
            env.step_targets(&sine_targets(&start, k, dt))
                .expect("finite")
        })
    });
    let mut k = 0;
    env.reset(SEED);
    c.bench_function("env_step_contact_replay", |b| {
        b.iter(|| {
            if k == ep.targets.len() {
                k = 0;
                env.reset(SEED);
            }
            k += 1;
            env.step_targets(&ep.targets[k - 1]).expect("finite")
        })
    });

    let mut scene = PandaScene::new(&cfg).expect("scene");
    let drives = Drives::new(&cfg, &scene);
    scene.reset(&start, 0.0);
    c.bench_function("physics_step_hold", |b| {
        b.iter(|| physics_step(&mut scene, &drives, black_box(&start), dec))
    });
    let mut k = 0;
    scene.reset(&ep.start, 0.0);
    c.bench_function("physics_step_contact_replay", |b| {
        b.iter(|| {
            if k == ep.targets.len() {
                k = 0;
                scene.reset(&ep.start, 0.0);
            }
            k += 1;
            physics_step(&mut scene, &drives, &ep.targets[k - 1], dec)
        })
    });

    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let actions: Vec<f32> = (0..BATCH_N * ACTION_DIM)
        .map(|_| rng.random_range(-1.0f32..=1.0))
        .collect();
    let mut batch =
        BatchedEnv::new(Arc::clone(&cfg), BATCH_N, FaultPlan::None, SEED).expect("batch");
    let mut out = BatchStep::default();
    c.bench_function("batch64_step", |b| {
        b.iter(|| batch.step(black_box(&actions), &mut out).expect("step"))
    });

    // A residual policy's step: the base IK's cycle, the correction, the physics.
    let mut residual = DrawerEnv::new(Arc::clone(&cfg)).expect("env");
    residual
        .set_action_interface(
            ftc_core::task::ActionInterface::parse("residual:ik-fault-aware:0.05:0.005")
                .expect("interface"),
        )
        .expect("base");
    residual.reset(SEED);
    c.bench_function("env_step_residual_ik_fault_aware", |b| {
        b.iter(|| {
            if residual.step_action(black_box(&zero)).done {
                residual.reset(SEED);
            }
        })
    });

    let mut s = 0u64;
    c.bench_function("env_reset_in_place", |b| {
        b.iter(|| {
            s += 1;
            env.reset(black_box(s))
        })
    });
}

criterion_group!(benches, env_benches);

fn main() {
    steps_table();
    if std::env::var_os("FTC_BENCH_SKIP_CRITERION").is_none() {
        benches();
        Criterion::default().configure_from_args().final_summary();
    }
}
