//! The same seed and the same actions give bit-identical observations,
//! also when an environment is reused after other episodes (in-place reset).

use ftc_core::env::{DrawerEnv, FaultPlan};
use ftc_core::fault::FaultRandomization;
use ftc_core::task::OBS_DIM;
use rand::{Rng, SeedableRng};

fn rollout(env: &mut DrawerEnv, seed: u64, steps: usize) -> Vec<[f32; OBS_DIM]> {
    env.reset(seed);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xA5);
    let mut out = Vec::new();
    let mut obs = [0.0; OBS_DIM];
    for _ in 0..steps {
        let a: [f32; 9] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        env.step_action(&a);
        env.observe(&mut obs);
        out.push(obs);
    }
    out
}

#[test]
fn same_seed_same_actions_bit_identical_observations() {
    let mut a = DrawerEnv::shipped().unwrap();
    let mut b = DrawerEnv::shipped().unwrap();
    a.set_fault_plan(FaultPlan::Random(FaultRandomization::default()));
    b.set_fault_plan(FaultPlan::Random(FaultRandomization::default()));
    let ra = rollout(&mut a, 7, 200);
    let rb = rollout(&mut b, 7, 200);
    assert_eq!(ra, rb);
}

#[test]
fn in_place_reset_forgets_the_previous_episode() {
    let mut fresh = DrawerEnv::shipped().unwrap();
    let mut used = DrawerEnv::shipped().unwrap();
    rollout(&mut used, 3, 300);
    assert_eq!(rollout(&mut fresh, 11, 150), rollout(&mut used, 11, 150));
}

#[test]
fn different_seeds_start_differently() {
    let mut env = DrawerEnv::shipped().unwrap();
    let (mut o1, mut o2) = ([0.0; OBS_DIM], [0.0; OBS_DIM]);
    env.reset(1);
    env.observe(&mut o1);
    env.reset(2);
    env.observe(&mut o2);
    assert_ne!(o1, o2);
}

/// An in-place reset after an episode that grasped and opened the drawer
/// gives the episode a new environment gives. Regression: rapier's contact
/// graph and BVH survived a reset that only moved the joints back, and the
/// next episode differed in the last bits (the simulator node then rebuilt
/// its scene per episode to reproduce `ftc eval`).
#[test]
fn in_place_reset_after_a_contact_episode_is_a_new_environment() {
    use ftc_core::controller::{run_episode, IkBaseline, IkBaselineConfig, IkMode};
    use std::sync::Arc;
    let cfg = Arc::new(ftc_core::config::TaskConfig::shipped().unwrap());
    let ik = || {
        IkBaseline::new(
            IkMode::ClosedLoop,
            IkBaselineConfig::shipped().unwrap(),
            Arc::clone(&cfg),
        )
        .unwrap()
    };
    let mut used = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
    used.reset(5);
    let first = run_episode(&mut used, &mut ik(), false);
    assert!(first.success, "the warm-up episode must touch the handle");
    used.reset(9);
    let again = run_episode(&mut used, &mut ik(), false);
    let mut fresh = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
    fresh.reset(9);
    let want = run_episode(&mut fresh, &mut ik(), false);
    assert_eq!(again.success, want.success);
    assert_eq!(again.completion_time_s, want.completion_time_s);
    assert_eq!(again.peak_ee_speed_mps, want.peak_ee_speed_mps);
    let (mut oa, mut ow) = ([0.0; OBS_DIM], [0.0; OBS_DIM]);
    used.observe(&mut oa);
    fresh.observe(&mut ow);
    assert_eq!(oa, ow, "the last observations differ");
}
