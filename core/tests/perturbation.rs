//! `ftc eval --perturb`: a perturbed world changes what happens and is never
//! a task; no perturbation is the plain evaluation, episode for episode.

use std::ops::Range;
use std::sync::Arc;

use ftc_core::config::TaskConfig;
use ftc_core::controller::{Controller, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::eval::{evaluate_episodes, evaluate_episodes_perturbed, EpisodeOutcome};
use ftc_core::fault::Scenario;
use ftc_core::perturb::Perturbation;
use ftc_core::task::task_version;

/// Makes an IK controller of `mode` for each evaluation thread.
fn ik_maker(
    cfg: &Arc<TaskConfig>,
    mode: IkMode,
) -> impl Fn() -> ftc_core::error::Result<Box<dyn Controller>> + Sync {
    let cfg = Arc::clone(cfg);
    move || -> ftc_core::error::Result<Box<dyn Controller>> {
        Ok(Box::new(IkBaseline::new(
            mode,
            IkBaselineConfig::shipped()?,
            Arc::clone(&cfg),
        )?))
    }
}

fn run(p: Option<&str>) -> Vec<EpisodeOutcome> {
    let cfg = Arc::new(TaskConfig::shipped().unwrap());
    let names = cfg.joint_names();
    let sc = Scenario::load_named("no_fault", &names).unwrap();
    let make = ik_maker(&cfg, IkMode::FaultAware);
    let plan: Vec<(&Scenario, Range<usize>)> = vec![(&sc, 0..4)];
    let mut out = match p {
        None => evaluate_episodes(&cfg, &make, false, &plan, 9).unwrap(),
        Some(text) => evaluate_episodes_perturbed(
            &cfg,
            &make,
            false,
            &plan,
            9,
            &Perturbation::parse(text).unwrap(),
        )
        .unwrap(),
    };
    out.remove(0)
}

#[test]
fn no_perturbation_is_the_plain_evaluation() {
    assert_eq!(run(None), run(Some("")));
}

#[test]
fn a_stiff_drawer_spring_keeps_the_drawer_shut() {
    let plain = run(None);
    assert!(plain.iter().all(|o| o.success_strict));
    // 200 × 10 N/m: 740 N at 0.37 m, far beyond the 2 × 70 N grip.
    let stiff = run(Some("drawer_spring=200"));
    assert!(stiff.iter().all(|o| !o.success), "{stiff:?}");
}

#[test]
fn sensor_noise_and_delay_change_the_episodes() {
    let plain = run(None);
    for p in [
        "obs_noise=0.01",
        "action_delay=3",
        "link_mass=1.3",
        "drawer_friction=10",
    ] {
        assert_ne!(run(Some(p)), plain, "{p} changed nothing");
    }
}

#[test]
fn a_perturbed_world_has_no_task_version() {
    let cfg = TaskConfig::shipped().unwrap();
    assert!(task_version(&cfg).is_ok());
    let p = Perturbation::parse("drawer_spring=2").unwrap();
    let e = task_version(&p.apply(&cfg)).unwrap_err().to_string();
    assert!(e.contains("perturbed"), "{e}");
}

#[test]
fn a_noisy_angle_of_a_stuck_joint_does_not_shake_the_hand_into_a_reflex() {
    // The `permanent` episodes (seed 0) that `ik-qp-fault-aware` lost to a
    // cartesian reflex under `obs_noise=0.005` (84 % strict on the row): it
    // took the stuck panda_joint3 at its noisy measured angle each cycle, and
    // moved the other joints to make up for the noise, shaking the hand while
    // it squeezed the bar. The failed joint's angle is now filtered with its
    // measured velocity: `ftc eval` measures 100 % on the row.
    let cfg = Arc::new(TaskConfig::shipped().unwrap());
    let names = cfg.joint_names();
    let sc = Scenario::load_named("permanent", &names).unwrap();
    let make = ik_maker(&cfg, IkMode::QpFaultAware);
    let lost = [20, 24, 30, 32, 37, 38, 42, 46];
    let plan: Vec<(&Scenario, Range<usize>)> = lost.iter().map(|&i| (&sc, i..i + 1)).collect();
    let noisy = Perturbation::parse("obs_noise=0.005").unwrap();
    let out = evaluate_episodes_perturbed(&cfg, &make, false, &plan, 0, &noisy).unwrap();
    let strict = out.iter().flatten().filter(|o| o.success_strict).count();
    assert!(
        strict >= 7,
        "{strict} of {} strict successes: {out:?}",
        lost.len()
    );
}
