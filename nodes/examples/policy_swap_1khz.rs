//! Benchmark (not a test): a 1 kHz control loop running `/ppo_policy`'s
//! control-loop code in-process (ftc-nodes' `ControlLoop<Switchable>` with
//! the shipped policy, and its `SwapWorker`), once with no swaps and once
//! with a policy swap requested every 50 ms; prints missed cycles and cycle
//! times for both.
//!
//! Each cycle, as the node does between two joint states: take a prepared
//! policy if the worker has one (install = pointer move, the old one sent
//! back to the worker to be dropped), then the episode status and joint
//! state of the step through `ControlLoop::on_status` / `on_joint_state`
//! (observation, tract inference, action mapping). The measured state is
//! the task's start pose with a small per-step wobble (no physics: the
//! figure is the controller's). Every 50 ms (swap phase) the loop asks the
//! worker for `policies/default.onnx` again: a full load, contract and probe
//! check and warm-up on the worker thread each time.
//!
//! A cycle is missed when its work ends after the next cycle's deadline
//! (1 ms after its own). Cycle time = wake-up to work done (wall clock,
//! preemption included); cycle CPU = the control thread's CPU time for the
//! same span (`CLOCK_THREAD_CPUTIME_ID`: the work alone, what a loaded
//! machine does not inflate); install = taking a prepared policy and putting
//! it in (the swap itself); lateness = deadline to wake-up (the timer: sleep
//! to 100 µs before, then spin).
//!
//! ```text
//! cargo run --release -p ftc-nodes --example policy_swap_1khz -- [SECONDS]   # default 60 per phase
//! ```

use std::sync::Arc;
use std::time::{Duration, Instant};

use ftc_core::config::TaskConfig;
use ftc_core::controller::IkBaselineConfig;
use ftc_core::physics::NUM_JOINTS;
use ftc_nodes::control::{
    swap::load_policy, ArmSample, ControlLoop, Decision, StatusSample, SwapWorker, Switchable,
};
use ftc_nodes::msgs::builtin_interfaces::Time;

const PERIOD: Duration = Duration::from_millis(1);

/// CPU time of the calling thread, µs.
fn thread_cpu_us() -> f64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as f64 * 1e6 + t.tv_nsec as f64 * 1e-3
}
const SWAP_EVERY: u64 = 50; // cycles

#[derive(Default)]
struct Phase {
    cycles: u64,
    missed: u64,
    times_us: Vec<f64>,
    cpu_us: Vec<f64>,
    worst_install_us: f64,
    worst_late_us: f64,
    swaps_requested: u64,
    swaps_installed: u64,
    swaps_refused: u64,
}

fn pct(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn run(seconds: f64, swaps: bool, task: &Arc<TaskConfig>, version: &str) -> Phase {
    let policy_file = ftc_core::assets::assets_dir().join("../policies/default.onnx");
    let policy = load_policy(&policy_file, task, version).expect("the shipped policy loads");
    let ik = IkBaselineConfig::shipped().expect("IK settings");
    let controller = Switchable::new(Box::new(policy), task, &ik).expect("controllers");
    let mut lp = ControlLoop::new(controller, false);
    let worker = SwapWorker::<u64>::spawn(Arc::clone(task), version.to_owned()).expect("worker");
    let path = policy_file.display().to_string();

    let n = (seconds * 1e3) as u64;
    let mut ph = Phase {
        times_us: Vec::with_capacity(n as usize),
        cpu_us: Vec::with_capacity(n as usize),
        ..Phase::default()
    };
    let start_pose = task.robot.default_pose;
    let start = Instant::now() + Duration::from_millis(10);
    for k in 0..n {
        let deadline = start + PERIOD * k as u32;
        // Sleep to 100 µs before the deadline, then spin: a 1 kHz timer.
        if let Some(d) = deadline
            .checked_duration_since(Instant::now())
            .and_then(|d| d.checked_sub(Duration::from_micros(100)))
        {
            std::thread::sleep(d);
        }
        while Instant::now() < deadline {
            std::hint::spin_loop();
        }
        let woke = Instant::now();
        let cpu0 = thread_cpu_us();
        ph.worst_late_us = ph.worst_late_us.max((woke - deadline).as_secs_f64() * 1e6);

        // --- the cycle: as the node's loop does it ---
        if let Some(p) = worker.try_take() {
            match p.controller {
                Some(new) => {
                    let old = lp.controller_mut().replace_policy(new);
                    worker.retire(old);
                    ph.swaps_installed += 1;
                }
                None => ph.swaps_refused += 1,
            }
            // The prepared messages go with the node's publish; here, now.
            drop((p.response, p.active));
            ph.worst_install_us = ph.worst_install_us.max(woke.elapsed().as_secs_f64() * 1e6);
        }
        if swaps && k % SWAP_EVERY == 0 && k > 0 {
            // The request itself (a path String) is made where the service
            // request arrives; here too, outside the timed control work.
            if worker.request(k, path.clone()).is_ok() {
                ph.swaps_requested += 1;
            }
        }
        let stamp = Time::from_nanos(k as i64 * 1_000_000);
        let step = (k % 500) as u32;
        lp.on_status(StatusSample {
            stamp,
            episode: (k / 500) as u32,
            step,
            time_s: f64::from(step) / 60.0,
            faults_active: [false; 7],
        });
        let wobble = 0.01 * (k as f64 * 0.01).sin();
        let position: [f64; NUM_JOINTS] = std::array::from_fn(|i| start_pose[i] + wobble);
        let arm = ArmSample {
            stamp,
            position,
            velocity: [wobble; NUM_JOINTS],
        };
        let d = lp.on_joint_state(&arm, false);
        assert!(matches!(d, Decision::Command(_)), "{d:?}");
        // ---

        let done = Instant::now();
        ph.cpu_us.push(thread_cpu_us() - cpu0);
        ph.cycles += 1;
        ph.times_us.push((done - woke).as_secs_f64() * 1e6);
        if done > deadline + PERIOD {
            ph.missed += 1;
        }
    }
    // Let the last loads come back, so every request is accounted for.
    let until = Instant::now() + Duration::from_secs(2);
    while ph.swaps_installed + ph.swaps_refused < ph.swaps_requested && Instant::now() < until {
        if let Some(p) = worker.try_take() {
            if let Some(new) = p.controller {
                worker.retire(lp.controller_mut().replace_policy(new));
            }
            ph.swaps_installed += 1;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    ph
}

fn report(name: &str, ph: &mut Phase) {
    ph.times_us.sort_by(f64::total_cmp);
    ph.cpu_us.sort_by(f64::total_cmp);
    let (t, c) = (&ph.times_us, &ph.cpu_us);
    println!(
        "| {name} | {} | {} ({:.3} %) | {:.1} / {:.1} / {:.1} / {:.1} | {:.1} / {:.1} / {:.1} | {:.1} | {:.0} | {} / {} |",
        ph.cycles,
        ph.missed,
        100.0 * ph.missed as f64 / ph.cycles as f64,
        pct(t, 0.5),
        pct(t, 0.99),
        pct(t, 0.999),
        t[t.len() - 1],
        pct(c, 0.5),
        pct(c, 0.999),
        c[c.len() - 1],
        ph.worst_install_us,
        ph.worst_late_us,
        ph.swaps_installed,
        ph.swaps_requested,
    );
}

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("SECONDS is a number"))
        .unwrap_or(60.0);
    let task_file = ftc_core::assets::asset("task.yaml");
    let task = Arc::new(TaskConfig::from_file(&task_file).expect("the task"));
    let version = ftc_policy::task_version_of_file(&task_file).expect("the task version");
    println!("1 kHz control loop (period {PERIOD:?}), {seconds} s per phase, shipped policy\n");
    let mut quiet = run(seconds, false, &task, &version);
    let mut swapping = run(seconds, true, &task, &version);
    println!("| phase | cycles | missed | cycle wall µs p50 / p99 / p99.9 / worst | cycle CPU µs p50 / p99.9 / worst | worst install µs | worst wake-up lateness µs | swaps installed / requested |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    report("no swaps", &mut quiet);
    report("swap every 50 ms", &mut swapping);
}
