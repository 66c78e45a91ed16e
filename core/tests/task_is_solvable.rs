//! Proof that the task can be solved in this physics: a scripted controller
//! built on the kinematics (approach, grasp, pull) opens the drawer past the
//! success threshold by grasping the handle, with no fault.

use std::sync::Arc;

use ftc_core::controller::{run_episode, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::env::DrawerEnv;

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

#[test]
fn scripted_closed_loop_ik_opens_the_drawer_by_grasping() {
    for seed in 0..3 {
        let s = episode(IkMode::ClosedLoop, seed);
        assert!(s.success, "seed {seed}: {s:?}");
        assert!(
            s.opened_by_grasp(),
            "seed {seed}: grasped only {:.2} of the travel",
            s.grasp_travel_fraction()
        );
        assert!(s.peak_joint_speed_ratio <= 1.0 + 1e-6, "seed {seed}: {s:?}");
    }
}

#[test]
fn the_papers_planned_ik_opens_the_drawer_without_faults() {
    let s = episode(IkMode::Planned, 0);
    assert!(s.success, "{s:?}");
}
