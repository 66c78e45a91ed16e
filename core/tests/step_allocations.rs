//! Heap allocations per step, counted by a global allocator: the env layer
//! around the physics (drivers, rate limiter, reward, contact report,
//! observation) allocates nothing per step, and rapier's own per-step
//! allocations are counted (a regression guard on the vendored rapier's
//! allocation-free multibody update, third_party/README.md).

#[path = "../../nodes/tests/common/counting_alloc.rs"]
mod counting_alloc;

use std::sync::Arc;

use ftc_core::config::TaskConfig;
use ftc_core::controller::{Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::driver::{Actuation, DriveGains};
use ftc_core::env::DrawerEnv;
use ftc_core::physics::PandaScene;
use ftc_core::physics::NUM_JOINTS;

#[global_allocator]
static ALLOC: counting_alloc::Counting = counting_alloc::Counting;

/// Allocations made by `f`, counted on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    counting_alloc::start();
    f();
    counting_alloc::stop().0
}

/// The shipped drives toward `q`, gravity compensated.
fn hold(cfg: &TaskConfig, scene: &PandaScene, q: &[f64; NUM_JOINTS]) -> [Actuation; NUM_JOINTS] {
    let lim = scene.joint_limits();
    let a = &cfg.actuators;
    std::array::from_fn(|i| Actuation::Drive {
        target: q[i],
        gains: if i < 7 {
            DriveGains {
                stiffness: a.arm.stiffness,
                damping: a.arm.damping,
            }
        } else {
            DriveGains {
                stiffness: a.fingers.stiffness,
                damping: a.fingers.damping,
            }
        },
        max_effort: lim[i].max_effort,
        gravity_compensation: i < 7,
    })
}

#[test]
fn the_env_layer_allocates_nothing_per_step() {
    // Holding in free space, rapier's work per substep is the same every
    // substep: an env control step (two substeps) must then allocate exactly
    // what two bare-scene substeps do.
    let mut env = DrawerEnv::shipped().unwrap();
    env.reset(0);
    for _ in 0..60 {
        env.step_hold();
    }
    let n = 50;
    let env_allocs = allocations(|| {
        for _ in 0..n {
            env.step_hold();
        }
    });

    let cfg = Arc::clone(env.config());
    let mut scene = PandaScene::new(&cfg).unwrap();
    let q = env.state().position;
    scene.reset(&q, 0.0);
    let act = hold(&cfg, &scene, &q);
    for _ in 0..120 {
        scene.substep(&act);
    }
    let substeps = 2 * n;
    let scene_allocs = allocations(|| {
        for _ in 0..substeps {
            scene.substep(&act);
        }
    });
    println!(
        "holding: {:.1} allocations per env step, {:.1} per bare substep",
        env_allocs as f64 / n as f64,
        scene_allocs as f64 / substeps as f64
    );
    assert_eq!(
        env_allocs,
        scene_allocs,
        "the env layer allocated {} times in {n} steps beyond its physics",
        env_allocs as i64 - scene_allocs as i64
    );
}

#[test]
fn rapier_allocations_per_step_stay_counted() {
    // A whole closed-loop IK episode (reach, grasp, pull): allocations per
    // control step in free space and while grasping. Bounds: what the
    // vendored rapier measured (docs/benchmarks.md), with a little slack.
    let cfg = Arc::new(TaskConfig::shipped().unwrap());
    let mut env = DrawerEnv::new(Arc::clone(&cfg)).unwrap();
    let mut ik = IkBaseline::new(
        IkMode::ClosedLoop,
        IkBaselineConfig::shipped().unwrap(),
        Arc::clone(&cfg),
    )
    .unwrap();
    env.reset(0);
    ik.reset(&env.state().position);
    let mut out = [0.0; NUM_JOINTS];
    let (mut free, mut free_steps, mut grasp, mut grasp_steps) = (0, 0, 0, 0);
    loop {
        let state = *env.state();
        let input = ControllerInput::measured(&env, &state, None);
        ik.update(&input, &mut out);
        let mut r = None;
        let a = allocations(|| r = Some(env.step_targets(&out).unwrap()));
        let r = r.unwrap();
        if r.grasping {
            grasp += a;
            grasp_steps += 1;
        } else {
            free += a;
            free_steps += 1;
        }
        if r.done {
            break;
        }
    }
    assert!(
        grasp_steps > 50,
        "the IK episode grasped in {grasp_steps} steps"
    );
    let per_free = free as f64 / free_steps as f64;
    let per_grasp = grasp as f64 / grasp_steps as f64;
    println!(
        "IK episode: {per_free:.1} allocations per control step not grasping ({free_steps} steps), \
         {per_grasp:.1} grasping ({grasp_steps} steps)"
    );
    assert!(per_free <= 10.0, "{per_free} allocations per step");
    assert!(per_grasp <= 10.0, "{per_grasp} allocations per step");
}

/// A residual policy's base cycle (the IK's update and the correction) in
/// the control path allocates nothing, fault detection included, and
/// neither does its reset.
#[test]
fn the_residual_base_allocates_nothing_per_cycle() {
    use ftc_core::controller::ResidualBase;
    use ftc_core::task::{ActionInterface, ACTION_DIM};

    let mut env = DrawerEnv::shipped().unwrap();
    env.reset(2);
    let cfg = Arc::clone(env.config());
    let ActionInterface::Residual(r) =
        ActionInterface::parse("residual:ik-fault-aware:0.05:0.005").unwrap()
    else {
        unreachable!()
    };
    let mut base = ResidualBase::shipped(r, Arc::clone(&cfg)).unwrap();
    // A hot swap resets the new policy's base on the control thread.
    let start = env.state().position;
    let on_reset = allocations(|| base.reset(&start));
    assert_eq!(on_reset, 0, "the base's reset allocated {on_reset} times");
    let limits = *env.limits();
    let action = [0.1f32; ACTION_DIM];
    let mut total = 0;
    for _ in 0..200 {
        let st = *env.state();
        let input = ControllerInput {
            step: env.step_index(),
            time_s: env.time(),
            position: &st.position,
            velocity: &st.velocity,
            drawer_position: st.drawer_position,
            drawer_velocity: st.drawer_velocity,
            oracle_faults: None,
        };
        let mut out = [0.0; NUM_JOINTS];
        total += allocations(|| {
            base.targets(&input, &action, &limits, &cfg, &mut out);
        });
        env.step_targets(&out).unwrap();
    }
    assert_eq!(total, 0, "{total} allocations in 200 residual base cycles");
}
