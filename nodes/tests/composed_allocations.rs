//! What the composed mode adds to the control path allocates nothing once
//! warm: the hand-over of [`ComposedLoop`] (the state handed to the
//! closed-loop IK, its command validated, taken and timed) neither allocates
//! nor frees, during the episode and after it ends (the simulator then holds
//! the arm while the controller goes on answering). The physics step is the
//! simulator's own and is only reported.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ftc_core::config::TaskConfig;
use ftc_nodes::composed::ComposedLoop;
use ftc_nodes::sim::SimSettings;

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

#[global_allocator]
static A: counting_alloc::Counting = counting_alloc::Counting;

#[test]
fn a_warm_composed_cycle_neither_allocates_nor_frees() {
    // 1 kHz; the watchdog outlasts the ticks running ahead of the wall clock.
    let mut lp = ComposedLoop::start(
        &Arc::new(TaskConfig::shipped().unwrap()),
        &SimSettings {
            watchdog_timeout: Duration::from_millis(500),
            control_rate_hz: 1000.0,
            ..SimSettings::default()
        },
        "ik-closed-loop",
    )
    .unwrap();
    lp.hand_over();
    let period = Duration::from_millis(1);
    let t0 = Instant::now();
    let tick = |k: u32| t0 + period * k;
    for k in 0..20 {
        lp.cycle(tick(k), tick(k), period);
    }
    // The physics step itself (ftc-core's DrawerEnv on rapier) allocates
    // inside rapier; that is the simulator's, the same in the standalone
    // node. Counted here is what the composed mode adds to each cycle: the
    // hand-over of the state, the controller, the command taken and timed.
    let mut handed = (0, 0);
    let mut stepped = (0, 0);
    for k in 20..700 {
        counting_alloc::start();
        lp.sim_mut().step_realtime(tick(k));
        let s = counting_alloc::stop();
        stepped = (stepped.0 + s.0, stepped.1 + s.1);
        counting_alloc::start();
        lp.hand_over();
        let h = counting_alloc::stop();
        handed = (handed.0 + h.0, handed.1 + h.1);
    }
    eprintln!("680 physics steps: {stepped:?} allocations, frees (rapier, not asserted)");
    assert!(lp.sim().is_over(), "the episode should have ended");
    assert_eq!(handed, (0, 0), "allocations, frees in 680 hand-overs");
    assert_eq!(lp.sim().latency_histogram().count(), 701);
}
