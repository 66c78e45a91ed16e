//! Prints what the fault-aware IK detects in a scenario (a debugging aid).
use ftc_core::controller::*;
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::Scenario;
use std::sync::Arc;
fn main() {
    let scen = std::env::args().nth(1).unwrap_or("permanent".into());
    let mut env = DrawerEnv::shipped().unwrap();
    let cfg = env.config().clone();
    env.set_fault_plan(FaultPlan::Scenario(
        Scenario::load_named(&scen, &cfg.joint_names()).unwrap(),
    ));
    let mut c = IkBaseline::new(
        IkMode::FaultAware,
        IkBaselineConfig::shipped().unwrap(),
        Arc::clone(&cfg),
    )
    .unwrap();
    env.reset(0);
    let s = run_episode(&mut env, &mut c, false);
    println!(
        "{scen}: success {} detected {:?}",
        s.success,
        (0..7)
            .map(|i| c.detector().detected_at_step(i))
            .collect::<Vec<_>>()
    );
}
