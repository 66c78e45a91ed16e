//! The residual action interface: a zero correction is its base controller,
//! step for step, and a correction moves the targets by exactly its scale.

use std::sync::Arc;

use ftc_core::controller::{run_episode, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::Scenario;
use ftc_core::task::{ActionInterface, ACTION_DIM};

fn env_with(scenario: &str) -> DrawerEnv {
    let mut env = DrawerEnv::shipped().unwrap();
    let names = env.config().joint_names();
    env.set_fault_plan(FaultPlan::Scenario(
        Scenario::load_named(scenario, &names).unwrap(),
    ));
    env
}

/// With the action at 0 the residual episode is the base IK's episode: the
/// same outcome, the same drawer travel, the same final joint positions.
#[test]
fn a_zero_residual_is_its_base_controller() {
    for (scenario, seed) in [("no_fault", 3), ("permanent", 7)] {
        let mut ik_env = env_with(scenario);
        ik_env.reset(seed);
        let cfg = Arc::clone(ik_env.config());
        let mut ik = IkBaseline::new(
            IkMode::FaultAware,
            IkBaselineConfig::shipped().unwrap(),
            Arc::clone(&cfg),
        )
        .unwrap();
        let want = run_episode(&mut ik_env, &mut ik, false);

        let mut env = env_with(scenario);
        env.set_action_interface(
            ActionInterface::parse("residual:ik-fault-aware:0.1:0.01").unwrap(),
        )
        .unwrap();
        env.reset(seed);
        let zero = [0.0f32; ACTION_DIM];
        while !env.step_action(&zero).done {}
        let got = *env.stats();
        assert_eq!(got.success_strict(), want.success_strict(), "{scenario}");
        assert_eq!(got.success, want.success, "{scenario}");
        assert_eq!(got.steps, want.steps, "{scenario}");
        assert_eq!(
            env.state().position,
            ik_env.state().position,
            "{scenario}: the episodes differ"
        );
    }
}

#[test]
fn a_full_correction_moves_each_target_by_its_scale() {
    let mut env = env_with("no_fault");
    env.set_action_interface(ActionInterface::parse("residual:ik-closed-loop:0.05:0.004").unwrap())
        .unwrap();
    env.reset(1);
    let mut base_env = env_with("no_fault");
    base_env
        .set_action_interface(ActionInterface::parse("residual:ik-closed-loop:0.05:0.004").unwrap())
        .unwrap();
    base_env.reset(1);
    base_env.step_action(&[0.0; ACTION_DIM]);
    let mut a = [1.0f32; ACTION_DIM];
    a[1] = -1.0;
    env.step_action(&a);
    for (i, &ai) in a.iter().enumerate() {
        let scale = if i < 7 { 0.05 } else { 0.004 };
        let want = base_env.targets()[i] + f64::from(ai) * scale;
        let limits = env.limits()[i];
        let want = want.clamp(limits.lower, limits.upper);
        assert!(
            (env.targets()[i] - want).abs() < 1e-12,
            "joint {i}: {} vs {want}",
            env.targets()[i]
        );
    }
    assert!(matches!(
        env.action_interface(),
        ActionInterface::Residual(_)
    ));
}
