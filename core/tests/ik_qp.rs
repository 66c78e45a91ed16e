//! The QP differential IK modes: what they command stays within the shares
//! of the Franka's limits they were given, a failed joint is commanded where
//! it is, and the fault-aware modes cope with the paper's fault on most start
//! poses, also when it strikes during the reach (thresholds with margin
//! below what `ftc eval` measures, not results chosen in advance).

use std::sync::Arc;

use ftc_core::controller::{
    run_episode, Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode,
};
use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::{derive_seed, FaultModel, Scenario};
use ftc_core::physics::NUM_JOINTS;
use ftc_core::report::retarget;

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
                            // Commanded where it is, not fought: at rest its
                            // filtered angle, which integrates the sampled
                            // velocity (1 mrad off here while a stuck drive
                            // creeps to its value).
                            let off = (out[i] - st.position[i]).abs();
                            assert!(off < 3e-3, "{mode:?} joint {i}: commanded {off} rad off");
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
    // `ftc eval` measures 100 % on this row (84 % before the reach was
    // planned around the failed joint); the pseudo-inverse oracle 34 %.
    assert!(strict >= 10, "{strict} of {n} strict successes");
}

/// Strict successes of `mode` over `n` episodes of `scenario` (its faults
/// moved to `joint` when given), start poses from `seed`.
fn strict_successes(scenario: &str, joint: Option<&str>, mode: IkMode, seed: u64, n: u64) -> usize {
    strict_successes_with(scenario, joint, None, mode, seed, n)
}

/// Whether each of `episodes` of `scenario` (start poses from `seed`) was a
/// strict success of `mode`.
fn strict_episodes(scenario: &str, mode: IkMode, seed: u64, episodes: &[u64]) -> Vec<bool> {
    let mut env = DrawerEnv::shipped().unwrap();
    let names = env.config().joint_names();
    let loaded = Scenario::load_named(scenario, &names).unwrap();
    env.set_fault_plan(FaultPlan::Scenario(loaded));
    let mut c = controller(&env, mode);
    episodes
        .iter()
        .map(|&i| {
            env.reset(derive_seed(seed, i));
            run_episode(&mut env, &mut c, true).success_strict()
        })
        .collect()
}

#[test]
fn the_qp_with_its_own_detector_plans_around_the_stuck_joint_it_found() {
    // Before the reach was planned around the detected joint, the detector
    // named it while the hand followed the Cartesian path into a joint
    // limit: 39 % on this row. `ftc eval` now measures 100 %.
    let strict = strict_successes("permanent", None, IkMode::QpFaultAware, 12, 12);
    assert!(strict >= 10, "{strict} of 12 strict successes");
}

#[test]
fn a_fault_during_the_reach_restarts_it_from_where_the_hand_is() {
    // A stuck drive striking mid-reach throws the hand tens of centimetres
    // off a path that runs on the clock; without a restart the oracle QP
    // closed its fingers in the air (15 % strict on `fault_mid_motion`).
    // `ftc eval` now measures 98 % (the restart while the fingers close too).
    let strict = strict_successes("fault_mid_motion", None, IkMode::QpFaultAwareOracle, 13, 10);
    assert!(strict >= 7, "{strict} of 10 strict successes");
}

#[test]
fn an_intermittent_drive_does_not_flip_the_reach_every_cycle() {
    // The authors' intermittent pattern flickers step by step near its
    // switches; read as it came, the failed set (and the IK branch the QP
    // planned for it) flipped every cycle, and the hand lagged its path:
    // 60-63 % strict. A joint that failed now stays failed for the QP until
    // it has worked for a second: `ftc eval` measures 100 %.
    let strict = strict_successes("intermittent", None, IkMode::QpFaultAwareOracle, 14, 12);
    assert!(strict >= 10, "{strict} of 12 strict successes");
}

#[test]
fn a_stuck_drive_still_travelling_is_waited_for_before_the_reach_is_planned() {
    // panda_joint5 stuck at 0 travels about 2 rad from its start angle. The
    // reach was planned again every 0.05 rad of that travel and ran out of
    // time (30 % strict on this cell); the hand now holds until the joint is
    // at rest, then plans once. `ftc eval` measures 100 %.
    let strict = strict_successes(
        "intermittent",
        Some("panda_joint5"),
        IkMode::QpFaultAwareOracle,
        15,
        10,
    );
    assert!(strict >= 8, "{strict} of 10 strict successes");
}

#[test]
fn a_fault_while_the_fingers_close_reaches_again_instead_of_closing_on_air() {
    // Episodes of `fault_mid_motion` (seed 0) the oracle QP lost: the stuck
    // drive struck while the fingers closed at the bar and threw the hand
    // 0.3 m off it; the restart applied only before the grasp phase, so the
    // fingers closed on air and the pull dragged nothing (92 % on the row).
    // The reach now restarts when a fault moves the hand off the bar while
    // the fingers close (or in a pull that has not moved the drawer):
    // `ftc eval` measures 98 %.
    let lost = [18, 25, 49, 65, 76, 82, 98];
    let strict = strict_episodes("fault_mid_motion", IkMode::QpFaultAwareOracle, 0, &lost);
    let strict = strict.iter().filter(|s| **s).count();
    assert!(strict >= 5, "{strict} of {} strict successes", lost.len());
}

#[test]
fn a_fault_the_detector_names_only_in_the_pull_still_reaches_again() {
    // Episodes of `fault_mid_motion` (seed 0) that `ik-qp-fault-aware` lost
    // after the close-phase restart existed: its detector named the stuck
    // joint only once the pull had begun, with the hand already thrown off
    // the bar, so nothing restarted (79 % then 98 % on the row). The
    // restart now also runs in a pull that has not moved the drawer:
    // `ftc eval` measures 99 %.
    // Episode 25 is the one the close-phase restart alone still lost; the
    // others were lost before either restart.
    let lost = [25, 4, 16, 23, 27, 29, 37, 60];
    let strict = strict_episodes("fault_mid_motion", IkMode::QpFaultAware, 0, &lost);
    assert!(strict[0], "episode 25 lost: {strict:?}");
    let n = strict.iter().filter(|s| **s).count();
    assert!(n >= 6, "{n} of {} strict successes", lost.len());
}

#[test]
fn a_limp_wrist_that_settles_by_turns_does_not_repeat_a_fruitless_grasp_search() {
    // A limp panda_joint6 sags and settles by turns; each time it moved the
    // mode forgot its last search, and each time it settled it searched the
    // grasp set again: 34 searches of 30 ms in one episode, none finding a
    // grasp, 61 % of `ftc eval`'s time over the limp matrix. A search that
    // found nothing now stands until the failed joint has drifted 0.05 rad:
    // 9 searches in each of these episodes, the joint settling 0.02 to
    // 0.7 rad from where it last settled.
    let mut env = DrawerEnv::shipped().unwrap();
    let names = env.config().joint_names();
    let loaded = Scenario::load_named("permanent", &names).unwrap();
    env.set_fault_plan(FaultPlan::Scenario(retarget(
        &loaded,
        Some("panda_joint6"),
        Some(&FaultModel::Limp),
    )));
    let mut c = controller(&env, IkMode::QpFaultAware);
    for i in 0..2 {
        env.reset(derive_seed(0, i));
        run_episode(&mut env, &mut c, true);
        let searches = c.grasp_searches();
        assert!(
            (1..=15).contains(&searches),
            "episode {i}: {searches} grasp searches"
        );
    }
}

#[test]
fn a_locked_wrist_whose_command_moves_slowly_away_from_it_is_detected() {
    // A panda_joint5 locked where it starts: the reach moves its command
    // away from it slowly, and at a threshold of 0.15 rad the detector named
    // it late or never, so the QP led the hand with a joint that did not
    // move (11 of these 20 episodes). At 0.12 rad, with at most one joint
    // declared failed (the healthy joints a failing one jerks lag for a
    // moment too), `ftc eval` measures 17 of 20.
    let strict = strict_successes_with(
        "permanent",
        Some("panda_joint5"),
        Some(&FaultModel::Locked),
        IkMode::QpFaultAware,
        17,
        20,
    );
    assert!(strict >= 15, "{strict} of 20 strict successes");
}

#[test]
fn a_wrist_locked_mid_pull_is_declared_before_the_bar_pushes_the_hand_past_the_collision_threshold()
{
    // The bug: panda_joint5 locked while the hand pulled the bar. Its command
    // ran away from it at the pull's ~0.4 rad/s, the tracking error needed
    // 0.3 s to reach 0.12 rad, and the bar pushed the hand past 40 N first:
    // every one of these 20 episodes ended in a `cartesian_reflex`. The
    // shipped frozen-joint rule names it within 0.15 s: 15 of these 20 are
    // strict successes (`ftc eval ... --seed 0`; 37 of 40 at seed 9300).
    let shipped = IkBaselineConfig::shipped().unwrap();
    assert!(
        shipped.detect_frozen.is_some(),
        "the shipped settings no longer freeze: update this test"
    );
    let mut without_rule = shipped.clone();
    without_rule.detect_frozen = None;
    let without = strict_successes_of(
        without_rule,
        "works_first_half",
        Some("panda_joint5"),
        Some(&FaultModel::Locked),
        IkMode::QpFaultAware,
        0,
        20,
    );
    let strict = strict_successes_of(
        shipped,
        "works_first_half",
        Some("panda_joint5"),
        Some(&FaultModel::Locked),
        IkMode::QpFaultAware,
        0,
        20,
    );
    assert!(strict >= 13, "{strict} of 20 strict successes");
    assert!(
        without <= 2,
        "{without} of 20 without the rule: the test shows nothing"
    );
}

/// Strict successes of `mode` over `n` episodes of `scenario`, its faults
/// moved to `joint` and given `model` when those are given.
fn strict_successes_with(
    scenario: &str,
    joint: Option<&str>,
    model: Option<&FaultModel>,
    mode: IkMode,
    seed: u64,
    n: u64,
) -> usize {
    let shipped = IkBaselineConfig::shipped().unwrap();
    strict_successes_of(shipped, scenario, joint, model, mode, seed, n)
}

/// [`strict_successes_with`] with these IK settings.
fn strict_successes_of(
    settings: IkBaselineConfig,
    scenario: &str,
    joint: Option<&str>,
    model: Option<&FaultModel>,
    mode: IkMode,
    seed: u64,
    n: u64,
) -> usize {
    let mut env = DrawerEnv::shipped().unwrap();
    let names = env.config().joint_names();
    let loaded = Scenario::load_named(scenario, &names).unwrap();
    env.set_fault_plan(FaultPlan::Scenario(retarget(&loaded, joint, model)));
    let mut c = IkBaseline::new(mode, settings, Arc::clone(env.config())).unwrap();
    (0..n)
        .filter(|&i| {
            env.reset(derive_seed(seed, i));
            run_episode(&mut env, &mut c, true).success_strict()
        })
        .count()
}

#[test]
fn detector_settings_that_would_switch_detection_off_are_refused() {
    let shipped =
        std::fs::read_to_string(ftc_core::assets::asset("controllers/ik_baseline.yaml")).unwrap();
    let dir = std::env::temp_dir().join(format!("ftc-ik-settings-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (from, to, field) in [
        (
            "detect_max_failed: 1",
            "detect_max_failed: 0",
            "detect_max_failed",
        ),
        (
            "detect_window_steps: 15",
            "detect_window_steps: 0",
            "detect_window_steps",
        ),
    ] {
        assert!(shipped.contains(from), "{from} not in the shipped settings");
        let path = dir.join(format!("{field}.yaml"));
        std::fs::write(&path, shipped.replace(from, to)).unwrap();
        let err = IkBaselineConfig::from_file(&path).unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
    // A frozen-joint rule outside its ranges, in place of the shipped one.
    let shipped: String = shipped
        .lines()
        .filter(|l| !l.starts_with("detect_frozen:"))
        .map(|l| format!("{l}\n"))
        .collect();
    let rule = |w: u32, c: f64, m: f64| {
        format!(
            "detect_frozen: {{ window_steps: {w}, min_command_rad: {c}, max_motion_share: {m} }}\n"
        )
    };
    let path = dir.join("detect_frozen.yaml");
    std::fs::write(&path, format!("{shipped}{}", rule(6, 0.02, 0.2))).unwrap();
    assert!(IkBaselineConfig::from_file(&path)
        .unwrap()
        .detect_frozen
        .is_some());
    for (text, field) in [
        (rule(32, 0.02, 0.2), "detect_frozen.window_steps"),
        (rule(6, 0.0, 0.2), "detect_frozen.min_command_rad"),
        (rule(6, 0.02, 1.0), "detect_frozen.max_motion_share"),
        (
            rule(6, 0.02, 0.2).replace(" }", ", average_steps: 0 }"),
            "detect_frozen.average_steps",
        ),
        (
            rule(6, 0.02, 0.2).replace(" }", ", average_steps: 9 }"),
            "detect_frozen.average_steps",
        ),
    ] {
        std::fs::write(&path, format!("{shipped}{text}")).unwrap();
        let err = IkBaselineConfig::from_file(&path).unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
