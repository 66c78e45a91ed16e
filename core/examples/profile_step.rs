//! Runs one kind of environment step in a loop, for a profiler:
//!
//! ```text
//! cargo build --release -p ftc-core --example profile_step
//! perf record -g target/release/examples/profile_step hold 20000
//! perf record -g target/release/examples/profile_step episode 20000
//! perf report --no-children --sort symbol
//! ```
//!
//! `hold`: the shipped env holding its start pose in free space
//! (`DrawerEnv::step_hold`). `episode`: one closed-loop IK episode (reach,
//! grasp, pull the drawer open; seed 0) recorded once, then its joint targets
//! replayed from an exact reset again and again (`DrawerEnv::step_targets`):
//! about half of its steps hold the handle. The last argument is the number
//! of control steps; the rate is printed at the end.

use std::sync::Arc;
use std::time::Instant;

use ftc_core::config::TaskConfig;
use ftc_core::controller::ControllerInput;
use ftc_core::controller::{
    run_episode_observed, Controller, IkBaseline, IkBaselineConfig, IkMode,
};
use ftc_core::env::DrawerEnv;
use ftc_core::physics::NUM_JOINTS;

/// Records the targets a controller commands.
struct Recorder<'a> {
    inner: &'a mut IkBaseline,
    targets: Vec<[f64; NUM_JOINTS]>,
}

impl Controller for Recorder<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn reset(&mut self, start: &[f64; NUM_JOINTS]) {
        self.inner.reset(start);
    }
    fn update(&mut self, input: &ControllerInput, out: &mut [f64; NUM_JOINTS]) {
        self.inner.update(input, out);
        self.targets.push(*out);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: profile_step hold|episode STEPS";
    let case = args.get(1).map(String::as_str).ok_or(usage)?;
    let steps: usize = args.get(2).ok_or(usage)?.parse()?;
    let cfg = Arc::new(TaskConfig::shipped()?);
    let mut env = DrawerEnv::new(Arc::clone(&cfg))?;
    env.reset(0);
    let t0;
    match case {
        "hold" => {
            t0 = Instant::now();
            for _ in 0..steps {
                env.step_hold();
            }
        }
        "episode" => {
            let mut ik = IkBaseline::new(
                IkMode::ClosedLoop,
                IkBaselineConfig::shipped()?,
                Arc::clone(&cfg),
            )?;
            let mut rec = Recorder {
                inner: &mut ik,
                targets: Vec::new(),
            };
            let stats = run_episode_observed(&mut env, &mut rec, false, |_, _| {});
            if !stats.success {
                return Err("the recorded IK episode failed".into());
            }
            let targets = rec.targets;
            t0 = Instant::now();
            let mut done = 0;
            while done < steps {
                env.reset(0);
                for t in targets.iter().take(steps - done) {
                    env.step_targets(t)?;
                    done += 1;
                }
            }
        }
        other => return Err(format!("unknown case {other:?}; {usage}").into()),
    }
    let s = t0.elapsed().as_secs_f64();
    println!(
        "{case}: {steps} control steps in {s:.2} s = {:.0} steps/s ({:.1} µs/step)",
        steps as f64 / s,
        1e6 * s / steps as f64
    );
    Ok(())
}
