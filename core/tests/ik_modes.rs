//! The mechanics of the IK baseline's modes (not results chosen in advance).

use std::sync::Arc;

use ftc_core::controller::{Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::Scenario;
use ftc_core::kinematics::JointVector;

fn env_with(scenario: &str) -> DrawerEnv {
    let mut env = DrawerEnv::shipped().unwrap();
    let names = env.config().joint_names();
    env.set_fault_plan(FaultPlan::Scenario(
        Scenario::load_named(scenario, &names).unwrap(),
    ));
    env.reset(0);
    env
}

fn step(env: &mut DrawerEnv, c: &mut IkBaseline) {
    let st = *env.state();
    let input = ControllerInput {
        step: env.step_index(),
        time_s: env.time(),
        position: &st.position,
        velocity: &st.velocity,
        drawer_position: st.drawer_position,
        drawer_velocity: st.drawer_velocity,
        oracle_faults: None,
    };
    let mut out = [0.0; 9];
    c.update(&input, &mut out);
    env.step_targets(&out).unwrap();
}

/// The paper's finding: with panda_joint3 stuck, the open-loop `ik` hand
/// leaves its planned path, by exactly what forward kinematics of the
/// measured joints predicts.
#[test]
fn planned_ik_hand_leaves_the_plan_as_forward_kinematics_predicts() {
    let mut env = env_with("permanent");
    let cfg = Arc::clone(env.config());
    let mut c =
        IkBaseline::new(IkMode::Planned, IkBaselineConfig::shipped().unwrap(), cfg).unwrap();
    c.reset(&env.state().position);
    for _ in 0..150 {
        step(&mut env, &mut c);
    }
    let k = c.kinematics();
    let q = env.state().position;
    let measured_tcp = k.forward(&JointVector::from_column_slice(&q[..7]));
    let planned = c.plan()[149];
    let planned_tcp = k.forward(&JointVector::from_column_slice(&planned[..7]));
    let deviation = (measured_tcp.translation.vector - planned_tcp.translation.vector).norm();
    assert!(
        deviation > 0.02,
        "the hand stays on the plan ({deviation} m) although joint 3 is stuck"
    );
    // The physics' hand is where FK of the measured joints says.
    let base = env.scene().tcp_pose();
    let robot_base = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(1.0, 0.0, 0.0),
        nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::PI),
    );
    let fk_world = robot_base * measured_tcp;
    assert!((base.translation.vector - fk_world.translation.vector).norm() < 1e-3);
}

/// An environment of `scenario`, reset, and a fault-aware IK controller reset to its start.
fn fault_aware_in(scenario: &str) -> (DrawerEnv, IkBaseline) {
    let env = env_with(scenario);
    let mut c = IkBaseline::new(
        IkMode::FaultAware,
        IkBaselineConfig::shipped().unwrap(),
        Arc::clone(env.config()),
    )
    .unwrap();
    c.reset(&env.state().position);
    (env, c)
}

#[test]
fn fault_aware_ik_names_the_stuck_joint_within_a_second_and_no_other() {
    let (mut env, mut c) = fault_aware_in("permanent");
    for _ in 0..120 {
        step(&mut env, &mut c);
    }
    let detected: Vec<usize> = (0..7).filter(|&i| c.detector().failed()[i]).collect();
    assert_eq!(detected, vec![2], "detected {detected:?}");
    assert!(c.detector().detected_at_step(2).unwrap() <= 60);
}

#[test]
fn fault_aware_ik_declares_nothing_without_a_fault() {
    let (mut env, mut c) = fault_aware_in("no_fault");
    for _ in 0..500 {
        step(&mut env, &mut c);
    }
    assert!(
        c.detector().failed().iter().all(|f| !f),
        "{:?}",
        c.detector().failed()
    );
}
