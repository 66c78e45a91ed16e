//! The short fault campaign (CI): random multi-joint fault schedules under
//! random actions never break the physics, the limits or the episode end.
//! The full campaign (10,000 episodes) is `ftc campaign --episodes 10000`.

use std::sync::Arc;

use ftc_core::campaign::run_campaign;
use ftc_core::config::TaskConfig;

#[test]
fn forty_random_fault_episodes_keep_every_invariant() {
    let cfg = Arc::new(TaskConfig::shipped().unwrap());
    let r = run_campaign(&cfg, 40, 1).unwrap();
    assert_eq!(r.episodes, 40);
    assert!(r.passed(), "{r:?}");
}
