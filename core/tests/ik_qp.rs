//! The QP differential IK modes: what they command stays within the shares
//! of the Franka's limits they were given, a failed joint is commanded where
//! it is, and the oracle mode copes with the paper's fault on most start
//! poses (a threshold with margin below what `ftc eval` measures, not a
//! result chosen in advance).

use std::sync::Arc;

use ftc_core::controller::{
    run_episode, Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode,
};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::{derive_seed, Scenario};
use ftc_core::physics::NUM_JOINTS;

fn env_with(scenario: &str) -> DrawerEnv {
    let mut env = DrawerEnv::shipped().unwrap();
    let names = env.config().joint_names();
    env.set_fault_plan(FaultPlan::Scenario(
        Scenario::load_named(scenario, &names).unwrap(),
    ));
    env
}

fn controller(env: &DrawerEnv, mode: IkMode) -> IkBaseline {
    IkBaseline::new(
        mode,
        IkBaselineConfig::shipped().unwrap(),
        Arc::clone(env.config()),
    )
    .unwrap()
}

#[test]
fn qp_commands_stay_within_their_shares_of_the_velocity_and_acceleration_limits() {
    let mut env = env_with("permanent");
    let limits = env.config().arm_motion_limits().unwrap();
    let cfg = IkBaselineConfig::shipped().unwrap().ik_qp;
    let dt = env.config().timing.control_dt_s();
    for mode in [IkMode::Qp, IkMode::QpFaultAware, IkMode::QpFaultAwareOracle] {
        for seed in 0..2 {
            env.reset(derive_seed(7, seed));
            let mut c = controller(&env, mode);
            c.reset(&env.state().position);
            let mut out = [0.0; NUM_JOINTS];
            // The reference starts at rest at the measured start.
            let mut previous: [f64; 7] = std::array::from_fn(|i| env.state().position[i]);
            let mut previous_step = [0.0; 7];
            loop {
                let st = *env.state();
                let faults: [bool; 7] = std::array::from_fn(|i| {
                    matches!(env.health(i), ftc_core::driver::DriverHealth::Fault(_))
                });
                c.update(
                    &ControllerInput {
                        step: env.step_index(),
                        time_s: env.time(),
                        position: &st.position,
                        velocity: &st.velocity,
                        drawer_position: st.drawer_position,
                        drawer_velocity: st.drawer_velocity,
                        oracle_faults: mode.is_oracle().then_some(&faults),
                    },
                    &mut out,
                );
                let failed = if mode.is_oracle() {
                    faults
                } else {
                    *c.detector().failed()
                };
                {
                    let prev = previous;
                    for i in 0..7 {
                        if failed[i] {
                            // Commanded where it is, not fought.
                            assert_eq!(out[i], st.position[i], "{mode:?} joint {i}");
                            continue;
                        }
                        // A healthy joint's command moves by the QP's step.
                        let step = out[i] - prev[i];
                        let v = step / dt;
                        let a = (step - previous_step[i]) / (dt * dt);
                        let vmax = cfg.velocity_share * limits[i].velocity;
                        let amax = cfg.acceleration_share * limits[i].acceleration;
                        assert!(
                            v.abs() <= vmax * (1.0 + 1e-6),
                            "{mode:?} joint {i}: {v} rad/s"
                        );
                        assert!(
                            a.abs() <= amax * (1.0 + 1e-6),
                            "{mode:?} joint {i} at step {}: {a} rad/s² (step {step}, last {})",
                            env.step_index(),
                            previous_step[i]
                        );
                        previous_step[i] = step;
                    }
                }
                previous.copy_from_slice(&out[..7]);
                match env.step_targets(&out) {
                    Ok(r) if !r.done => {}
                    _ => break,
                }
            }
        }
    }
}

#[test]
fn the_oracle_qp_opens_the_drawer_by_grasping_with_the_papers_fault_on_most_start_poses() {
    let mut env = env_with("permanent");
    let mut c = controller(&env, IkMode::QpFaultAwareOracle);
    let n = 12;
    let strict = (0..n)
        .filter(|&i| {
            env.reset(derive_seed(11, i));
            run_episode(&mut env, &mut c, true).success_strict()
        })
        .count();
    // `ftc eval` measures 80-90 % on this row; the old oracle IK 40 %.
    assert!(strict >= 7, "{strict} of {n} strict successes");
}
