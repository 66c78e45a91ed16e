//! Proof that the task can be solved in this physics: a scripted controller
//! built on the kinematics (approach, grasp, pull) opens the drawer past the
//! success threshold by grasping the handle, with no fault.

use std::sync::Arc;

use ftc_core::controller::{run_episode, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::DrawerEnv;
use ftc_core::eval::wilson_interval;

fn episode(mode: IkMode, seed: u64) -> ftc_core::task::EpisodeStats {
    let mut env = DrawerEnv::shipped().unwrap();
    let mut c = IkBaseline::new(
        mode,
        IkBaselineConfig::shipped().unwrap(),
        Arc::clone(env.config()),
    )
    .unwrap();
    env.reset(seed);
    run_episode(&mut env, &mut c, false)
}

/// Start poses the scripted controller is tried from: seeds 0..SEEDS of the
/// env's reset noise (not a few lucky ones).
const SEEDS: u64 = 40;

#[test]
fn scripted_closed_loop_ik_opens_the_drawer_by_grasping() {
    let mut failed = Vec::new();
    for seed in 0..SEEDS {
        let s = episode(IkMode::ClosedLoop, seed);
        // Whatever the outcome, the arm stays within its speed limits.
        assert!(s.peak_joint_speed_ratio <= 1.0 + 1e-6, "seed {seed}: {s:?}");
        if !s.success {
            failed.push(seed);
            continue;
        }
        // A success is an opening by grasping, never by hooking or pushing.
        assert!(
            s.opened_by_grasp(),
            "seed {seed}: grasped only {:.2} of the travel",
            s.grasp_travel_fraction()
        );
    }
    let n = SEEDS as usize;
    let k = n - failed.len();
    let (lo, hi) = wilson_interval(k, n);
    println!(
        "closed-loop IK, no fault: {k}/{n} opened by grasping (95 % CI {:.0}-{:.0} %); failed seeds {failed:?}",
        100.0 * lo,
        100.0 * hi
    );
    // The task is solvable from most start poses: the interval's lower end
    // stays above 85 % (the evaluation measures 100 of 100 on its seeds).
    assert!(
        lo >= 0.85,
        "{k}/{n} successes, 95 % CI [{lo:.3}, {hi:.3}]; failed seeds {failed:?}"
    );
}

#[test]
fn the_papers_planned_ik_opens_the_drawer_without_faults() {
    let s = episode(IkMode::Planned, 0);
    assert!(s.success, "{s:?}");
}
