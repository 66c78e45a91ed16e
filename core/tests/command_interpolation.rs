//! A 60 Hz target reaches the drives spread over the control step's physics
//! steps (`motion.command_interpolation: linear`), not as a staircase.
//!
//! The bug: the filter (libfranka's `limitRate` at 120 Hz) took each new
//! target at once, so a joint moving at constant speed was commanded 0.6 then
//! 0.2 mrad in the two physics steps of a control step, and the hand holding
//! the bar in a pull shook at 60 Hz by ±6 N (up to 19 N in a fault-free
//! episode, against the 40 N collision threshold).

use std::sync::Arc;

use ftc_core::config::{CommandInterpolation, TaskConfig};
use ftc_core::controller::{run_episode_observed, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::DrawerEnv;

fn env_with(interpolation: CommandInterpolation) -> DrawerEnv {
    let mut cfg = TaskConfig::shipped().unwrap();
    cfg.motion.command_interpolation = interpolation;
    let mut env = DrawerEnv::new(Arc::new(cfg)).unwrap();
    env.set_physics_trace(true);
    env
}

/// panda_joint4's filtered command per physics step while its target ramps at
/// 0.3 rad/s (0.005 rad a control step), from the 30th control step on (the
/// filter has caught up with the ramp by then).
fn ramp_increments(interpolation: CommandInterpolation) -> Vec<f64> {
    let mut env = env_with(interpolation);
    env.reset(0);
    let mut targets = env.state().position;
    let mut last = targets[3];
    let mut increments = Vec::new();
    for k in 0..60 {
        targets[3] += 0.005;
        let r = env.step_targets(&targets).unwrap();
        assert!(r.reflex.is_none(), "{interpolation:?}: {:?}", r.reflex);
        for p in env.physics_samples() {
            if k >= 30 {
                increments.push(p.command[3] - last);
            }
            last = p.command[3];
        }
    }
    increments
}

#[test]
fn a_joint_ramped_at_60_hz_is_commanded_evenly_over_the_physics_steps_not_in_a_staircase() {
    let even = ramp_increments(CommandInterpolation::Linear);
    let stairs = ramp_increments(CommandInterpolation::Hold);
    let spread = |v: &[f64]| {
        let max = v.iter().copied().fold(f64::MIN, f64::max);
        let min = v.iter().copied().fold(f64::MAX, f64::min);
        (min, max)
    };
    let (lo, hi) = spread(&even);
    println!(
        "linear: {:.3}–{:.3} mrad a physics step",
        lo * 1e3,
        hi * 1e3
    );
    // 0.005 rad over two physics steps: 2.5 mrad each.
    assert!(
        (lo - 0.0025).abs() < 1e-5 && (hi - 0.0025).abs() < 1e-5,
        "{lo} {hi}"
    );
    let (lo, hi) = spread(&stairs);
    println!("hold: {:.3}–{:.3} mrad a physics step", lo * 1e3, hi * 1e3);
    assert!(
        hi > 1.2 * lo,
        "the held target is no staircase here: {lo} {hi}"
    );
}

/// The world's force on the hand (N) at each physics step while grasping,
/// over one fault-free episode of the closed-loop IK.
fn hand_forces_while_grasping(interpolation: CommandInterpolation) -> Vec<f64> {
    let mut env = env_with(interpolation);
    let mut ik = IkBaseline::new(
        IkMode::ClosedLoop,
        IkBaselineConfig::shipped().unwrap(),
        Arc::clone(env.config()),
    )
    .unwrap();
    env.reset(0);
    let mut forces = Vec::new();
    let stats = run_episode_observed(&mut env, &mut ik, false, |env, _| {
        for p in env.physics_samples().iter().filter(|p| p.grasping) {
            forces.push(nalgebra::Vector3::from(p.contacts.hand_force_n).norm());
        }
    });
    assert!(
        stats.success,
        "{interpolation:?}: the IK did not open the drawer"
    );
    forces
}

#[test]
fn the_hand_pulling_the_bar_does_not_shake_at_the_control_rate() {
    // Mean change of the hand force from one physics step to the next.
    let shake = |interpolation| {
        let f = hand_forces_while_grasping(interpolation);
        assert!(
            f.len() > 100,
            "{interpolation:?}: {} grasped physics steps",
            f.len()
        );
        let shake = f.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>() / (f.len() - 1) as f64;
        println!("{interpolation:?}: the hand force changes by {shake:.2} N a physics step");
        shake
    };
    let linear = shake(CommandInterpolation::Linear);
    assert!(
        linear < 1.0,
        "interpolated, the hand force changes by {linear:.2} N a physics step"
    );
    let hold = shake(CommandInterpolation::Hold);
    assert!(
        hold > 4.0,
        "the staircase no longer shakes the hand here ({hold:.2} N): the test shows nothing"
    );
}
