//! The policy as a controller: targets start at the measured configuration,
//! move by at most one action step per update, hold on a refused
//! observation, and a whole episode runs in the simulated scene.

use std::path::Path;
use std::sync::Arc;

use ftc_core::config::TaskConfig;
use ftc_core::controller::{run_episode, Controller, ControllerInput};
use ftc_core::env::DrawerEnv;
use ftc_policy::{OnnxPolicy, PolicyController, PolicyError, StepOutcome};

const FIXTURE_TASK_VERSION: &str = "task-fnv1a64:f1x7ure0f1x7ure0";

fn controller() -> (PolicyController, Arc<TaskConfig>) {
    let cfg = Arc::new(TaskConfig::shipped().unwrap());
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/valid.onnx");
    let policy = OnnxPolicy::load(path, &cfg, FIXTURE_TASK_VERSION).unwrap();
    (
        PolicyController::new(policy, Arc::clone(&cfg)).unwrap(),
        cfg,
    )
}

fn input<'a>(q: &'a [f64; 9], v: &'a [f64; 9]) -> ControllerInput<'a> {
    ControllerInput {
        step: 0,
        time_s: 0.0,
        position: q,
        velocity: v,
        drawer_position: 0.0,
        drawer_velocity: 0.0,
        oracle_faults: None,
    }
}

#[test]
fn targets_start_at_the_measurement_and_move_one_action_step() {
    let (mut c, cfg) = controller();
    assert_eq!(c.name(), "policy:valid.onnx");
    let q = cfg.robot.default_pose;
    let v = [0.0; 9];
    c.reset(&q);
    assert_eq!(c.targets(), &q);
    let mut out = [0.0; 9];
    c.update(&input(&q, &v), &mut out);
    assert!(matches!(c.last_outcome(), StepOutcome::Applied));
    let limits = *ftc_core::task::ObservationModel::new(&cfg)
        .unwrap()
        .limits();
    let dt = cfg.timing.control_dt_s();
    for i in 0..9 {
        let speed = if i < 7 {
            cfg.action.arm_speed_scale
        } else {
            cfg.action.finger_speed_scale
        };
        let a = c.last_action()[i] as f64;
        assert!(a.abs() <= 1.0);
        let expected = (q[i] + speed * dt * a * cfg.action.action_scale)
            .clamp(limits[i].lower, limits[i].upper);
        assert!(
            (out[i] - expected).abs() < 1e-12,
            "joint {i}: {} vs {expected}",
            out[i]
        );
    }
    assert_eq!(&out, c.targets());
}

#[test]
fn a_nan_measurement_holds_the_targets() {
    let (mut c, cfg) = controller();
    let q = cfg.robot.default_pose;
    let v = [0.0; 9];
    c.reset(&q);
    let mut out = [0.0; 9];
    c.update(&input(&q, &v), &mut out);
    let held = out;
    let mut bad = v;
    bad[4] = f64::NAN;
    let mut out2 = [0.0; 9];
    c.update(&input(&q, &bad), &mut out2);
    assert_eq!(out2, held);
    assert_eq!(c.refused_steps(), 1);
    match c.last_outcome() {
        StepOutcome::Held(e) => {
            assert!(
                matches!(**e, PolicyError::ObservationNotFinite { index: 13, .. }),
                "{e}"
            )
        }
        other => panic!("{other:?}"),
    }
    // A NaN drawer reading too (it enters the observation's last two values
    // and the grasp-point vector).
    let mut i = input(&q, &v);
    i.drawer_velocity = f64::NAN;
    c.update(&i, &mut out2);
    assert_eq!(out2, held);
    assert_eq!(c.refused_steps(), 2);
}

#[test]
fn an_episode_runs_in_the_scene_and_repeats() {
    let (c, cfg) = controller();
    let mut stats = Vec::new();
    for _ in 0..2 {
        let mut env = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
        env.reset(3);
        let mut c = PolicyController::new(c.policy().clone(), Arc::clone(&cfg)).unwrap();
        stats.push(run_episode(&mut env, &mut c, false));
        assert_eq!(c.refused_steps(), 0);
    }
    // The fixture policy never opens the drawer: the episode runs out of
    // time, or ends early in the reflex its motion trips.
    assert!(
        stats[0].steps == cfg.timing.episode_steps || stats[0].reflex.is_some(),
        "{:?}",
        stats[0]
    );
    assert_eq!(stats[0], stats[1], "same seed, same policy: same episode");
}

/// A residual policy whose correction is 0 drives the arm exactly as its
/// base IK (`ik-fault-aware`): same outcome, same final joint positions,
/// with the stuck joint of the paper's fault.
#[test]
fn a_zero_residual_policy_is_its_base_ik_in_the_scene() {
    use ftc_core::controller::{IkBaseline, IkBaselineConfig, IkMode};
    use ftc_core::env::FaultPlan;
    use ftc_core::fault::Scenario;
    use ftc_core::task::ActionInterface;

    let cfg = Arc::new(TaskConfig::shipped().unwrap());
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/residual_zero.onnx");
    let policy = OnnxPolicy::load(path, &cfg, FIXTURE_TASK_VERSION).unwrap();
    assert!(matches!(
        policy.contract().action_interface,
        ActionInterface::Residual(r) if r.base == IkMode::FaultAware
    ));
    let mut c = PolicyController::new(policy, Arc::clone(&cfg)).unwrap();
    assert!(c.residual_base().is_some());
    let names = cfg.joint_names();
    let plan = FaultPlan::Scenario(Scenario::load_named("permanent", &names).unwrap());
    let mut runs = Vec::new();
    for ik in [false, true] {
        let mut env = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
        env.set_fault_plan(plan.clone());
        env.reset(4);
        let stats = if ik {
            let mut b = IkBaseline::new(
                IkMode::FaultAware,
                IkBaselineConfig::shipped().unwrap(),
                Arc::clone(&cfg),
            )
            .unwrap();
            run_episode(&mut env, &mut b, false)
        } else {
            run_episode(&mut env, &mut c, false)
        };
        runs.push((stats, env.state().position));
    }
    assert_eq!(c.refused_steps(), 0);
    assert_eq!(runs[0].0.steps, runs[1].0.steps);
    assert_eq!(runs[0].0.success_strict(), runs[1].0.success_strict());
    assert_eq!(
        runs[0].1, runs[1].1,
        "the residual policy left its base's path"
    );
}

/// A policy with memory sees, step by step, the input the trainer's
/// environment builds (`DrawerEnv::observe_policy_input`, the same
/// `ObservationHistory`), and its targets follow the environment's; a reset
/// forgets the past on both sides.
#[test]
fn a_policy_with_memory_sees_what_the_trainer_env_gives_it() {
    use ftc_core::env::FaultPlan;
    use ftc_core::fault::Scenario;

    let cfg = Arc::new(TaskConfig::shipped().unwrap());
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/memory.onnx");
    let policy = OnnxPolicy::load(path, &cfg, FIXTURE_TASK_VERSION).unwrap();
    assert_eq!(policy.contract().history_frames, 4);
    assert_eq!(policy.input_dim(), 128);
    let mut c = PolicyController::new(policy, Arc::clone(&cfg)).unwrap();
    let mut env = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
    let names = cfg.joint_names();
    env.set_fault_plan(FaultPlan::Scenario(
        Scenario::load_named("permanent", &names).unwrap(),
    ));
    env.set_history_frames(4).unwrap();
    let mut trainer_input = vec![0.0f32; env.policy_input_dim()];
    for seed in [3, 8] {
        env.reset(seed);
        c.reset(&env.state().position);
        for step in 0..40 {
            env.observe_policy_input(&mut trainer_input);
            let s = *env.state();
            let input = ControllerInput::measured(&env, &s, None);
            let mut targets = [0.0; 9];
            c.update(&input, &mut targets);
            assert_eq!(
                c.last_input(),
                &trainer_input[..],
                "seed {seed} step {step}"
            );
            let action = *c.last_action();
            if step > 0 {
                assert_ne!(action, [0.0; 9], "the fixture acts");
            }
            env.step_action(&action);
            assert_eq!(env.targets(), c.targets(), "seed {seed} step {step}");
        }
    }
    assert_eq!(c.refused_steps(), 0);
}
