//! `scene.multibody_dynamics_update`: the shipped
//! `mass_matrix_once_per_step` against rapier's default of a mass matrix at
//! every substep. The same commands must move the arm, the drawer and a limp
//! joint the same way, to within fractions of a millimetre, or the speed it
//! buys is not worth having.
//!
//! Measured when written (2026-12-18): a closed-loop IK episode (reach,
//! grasp, pull; 598 physics steps) replayed command for command differs by
//! at most 0.27 mrad in a joint and 0.07 mm in the drawer; a limp
//! panda_joint2 that sags 0.69 rad in 2 s differs by 0.18 mrad.

use std::sync::Arc;

use ftc_core::config::{MultibodyDynamicsUpdate, TaskConfig};
use ftc_core::controller::{run_episode_observed, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::{DrawerEnv, PhysicsSample};
use ftc_core::fault::{FaultModel, FaultSchedule, JointFault};
use ftc_core::physics::NUM_JOINTS;

fn env_with(update: MultibodyDynamicsUpdate) -> DrawerEnv {
    let mut cfg = TaskConfig::shipped().unwrap();
    cfg.scene.multibody_dynamics_update = update;
    let mut env = DrawerEnv::new(Arc::new(cfg)).unwrap();
    env.set_physics_trace(true);
    env
}

/// Largest difference of the arm's joints (rad) and of the drawer (m)
/// between two physics traces of the same commands.
fn largest_differences(a: &[PhysicsSample], b: &[PhysicsSample]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let (mut joint, mut drawer) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        for j in 0..7 {
            joint = joint.max((x.position[j] - y.position[j]).abs());
        }
        drawer = drawer.max((x.drawer_position - y.drawer_position).abs());
    }
    (joint, drawer)
}

/// The reference episode (every substep) and its commands, once per test run.
fn reference_episode() -> (Vec<[f64; NUM_JOINTS]>, Vec<PhysicsSample>) {
    let cfg = Arc::new(TaskConfig::shipped().unwrap());
    let mut reference = env_with(MultibodyDynamicsUpdate::EverySubstep);
    reference.reset(3);
    let mut ik = IkBaseline::new(
        IkMode::ClosedLoop,
        IkBaselineConfig::shipped().unwrap(),
        Arc::clone(&cfg),
    )
    .unwrap();
    let mut commands: Vec<[f64; NUM_JOINTS]> = Vec::new();
    let mut trace: Vec<PhysicsSample> = Vec::new();
    let stats = run_episode_observed(&mut reference, &mut ik, false, |env, _| {
        commands.push(*env.targets());
        trace.extend_from_slice(env.physics_samples());
    });
    assert!(stats.success, "the reference episode must open the drawer");
    (commands, trace)
}

fn replay(update: MultibodyDynamicsUpdate, commands: &[[f64; NUM_JOINTS]]) -> Vec<PhysicsSample> {
    let mut env = env_with(update);
    env.reset(3);
    let mut trace = Vec::new();
    for c in commands {
        env.step_targets(c).unwrap();
        trace.extend_from_slice(env.physics_samples());
    }
    trace
}

/// A limp panda_joint2 sagging under gravity for 2 s while the rest holds.
fn sag(update: MultibodyDynamicsUpdate) -> (Vec<PhysicsSample>, usize) {
    let mut env = env_with(update);
    env.reset(0);
    let j2 = env.joint_index("panda_joint2").unwrap();
    env.set_fault(
        j2,
        Some(JointFault {
            model: FaultModel::Limp,
            schedule: FaultSchedule::Always,
        }),
    )
    .unwrap();
    let mut trace = Vec::new();
    for _ in 0..120 {
        env.step_hold();
        trace.extend_from_slice(env.physics_samples());
        if env.reflex().is_some() {
            break;
        }
    }
    (trace, j2)
}

#[test]
fn a_grasp_and_pull_moves_the_same_with_the_dynamics_once_per_step() {
    let (commands, trace) = reference_episode();
    let grasped = |t: &[PhysicsSample]| t.iter().filter(|s| s.grasping).count();
    {
        let update = MultibodyDynamicsUpdate::MassMatrixOncePerStep;
        let other = replay(update, &commands);
        let (joint, drawer) = largest_differences(&trace, &other);
        eprintln!("{update:?}: joints within {joint:.2e} rad, drawer within {drawer:.2e} m");
        assert!(joint < 1.0e-3, "{update:?}: joints differ by {joint} rad");
        assert!(drawer < 1.0e-3, "{update:?}: drawer differs by {drawer} m");
        assert!(joint > 0.0, "{update:?} changed nothing");
        let (g_ref, g_other) = (grasped(&trace), grasped(&other));
        assert!(
            g_ref.abs_diff(g_other) <= 2,
            "{update:?}: grasped steps {g_ref} against {g_other}"
        );
    }
}

#[test]
fn a_limp_shoulder_sags_the_same_with_the_dynamics_once_per_step() {
    let (reference, j2) = sag(MultibodyDynamicsUpdate::EverySubstep);
    let moved = (reference.last().unwrap().position[j2] - reference[0].position[j2]).abs();
    assert!(moved > 0.05, "the limp joint must sag (moved {moved} rad)");
    {
        let (update, bound) = (MultibodyDynamicsUpdate::MassMatrixOncePerStep, 2.0e-3);
        let (other, _) = sag(update);
        let (joint, _) = largest_differences(&reference, &other);
        eprintln!("{update:?}: the limp sag ({moved:.3} rad) within {joint:.2e} rad");
        assert!(joint < bound, "{update:?}: joints differ by {joint} rad");
    }
}
