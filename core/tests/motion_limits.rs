//! The Franka's limits as the simulator enforces them, checked from outside
//! its monitor: finite differences of the joint positions at the physics
//! rate (`DrawerEnv::physics_samples`), never a velocity the code wrote.

use std::sync::Arc;

use ftc_core::config::{CommandFilter, TaskConfig};
use ftc_core::env::DrawerEnv;
use ftc_core::motion::ReflexKind;
use rand::{Rng, SeedableRng};

fn env_with(filter: CommandFilter) -> DrawerEnv {
    let mut cfg = TaskConfig::shipped().unwrap();
    cfg.motion.command_filter = filter;
    let mut env = DrawerEnv::new(Arc::new(cfg)).unwrap();
    env.set_physics_trace(true);
    env
}

/// Finite differences of the arm's traced positions over one episode of
/// `actions`: per physics step, each arm joint's speed and acceleration, and
/// whether a reflex had stopped the arm.
struct Measured {
    speed_ratio: Vec<[f64; 7]>,
    acceleration_ratio: Vec<[f64; 7]>,
    reflexed: Vec<bool>,
    reflex: Option<ReflexKind>,
}

fn measure(env: &mut DrawerEnv, mut action: impl FnMut(u32) -> [f32; 9]) -> Measured {
    let cfg = Arc::clone(env.config());
    let limits = cfg.arm_motion_limits().unwrap();
    let dt = cfg.timing.physics_dt_s;
    let mut q = env.state().position;
    let mut v = [0.0; 7];
    let mut m = Measured {
        speed_ratio: Vec::new(),
        acceleration_ratio: Vec::new(),
        reflexed: Vec::new(),
        reflex: None,
    };
    for k in 0..cfg.timing.episode_steps {
        let out = env.step_action(&action(k));
        for p in env.physics_samples() {
            let mut sr = [0.0; 7];
            let mut ar = [0.0; 7];
            for j in 0..7 {
                let vj = (p.position[j] - q[j]) / dt;
                sr[j] = vj.abs() / limits[j].velocity;
                ar[j] = ((vj - v[j]) / dt).abs() / limits[j].acceleration;
                v[j] = vj;
            }
            q = p.position;
            m.speed_ratio.push(sr);
            m.acceleration_ratio.push(ar);
            m.reflexed.push(p.reflex);
        }
        if out.done {
            m.reflex = out.reflex.map(|r| r.kind);
            break;
        }
    }
    m
}

#[test]
fn under_random_actions_a_speed_beyond_the_limit_is_always_a_reflex() {
    for seed in 0..6u64 {
        for filter in [CommandFilter::LimitRate, CommandFilter::None] {
            let mut env = env_with(filter);
            env.reset(seed);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let bang = seed % 2 == 0;
            let m = measure(&mut env, |_| {
                std::array::from_fn(|_| {
                    if bang {
                        if rng.random_bool(0.5) {
                            1.0
                        } else {
                            -1.0
                        }
                    } else {
                        rng.random_range(-1.0..1.0)
                    }
                })
            });
            for (k, (sr, reflexed)) in m.speed_ratio.iter().zip(&m.reflexed).enumerate() {
                let worst = sr.iter().cloned().fold(0.0, f64::max);
                assert!(
                    worst <= 1.0 + 1e-6 || *reflexed,
                    "seed {seed} {filter:?}: physics step {k} at {worst:.3}× the speed limit, no reflex"
                );
            }
            if filter == CommandFilter::None {
                assert!(
                    m.reflex.is_some_and(|r| r != ReflexKind::JointVelocityViolation
                        || m.speed_ratio.iter().any(|s| s.iter().any(|&x| x > 1.0))),
                    "seed {seed}: unfiltered random commands at 60 Hz must trip a motion generator reflex, got {:?}",
                    m.reflex
                );
            }
        }
    }
}

#[test]
/// The simulated joint controller (PD with velocity and inertial M(q)·q̈
/// feed-forward and model-based gravity compensation) follows the filtered
/// command (85 % of each limit) closely enough that what moves stays within
/// every acceleration limit (measured: ≤ 0.985×; without the inertial
/// feed-forward it was 1.25×), and speeds within theirs (no reflex).
fn with_the_filter_on_and_no_fault_or_contact_measured_accelerations_stay_within_their_limits() {
    // Random speeds around the start pose, each 30-step move undone by the
    // next (≤ 0.19 rad away, at most 0.75 rad/s: a third of the speed limits): the hand stays in free space, away from the
    // joints' ranges.
    for seed in 0..4u64 {
        let mut env = env_with(CommandFilter::LimitRate);
        env.reset(seed);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + seed);
        let mut a = [0.0f32; 9];
        let m = measure(&mut env, |k| {
            if k % 60 == 0 {
                a = std::array::from_fn(|j| {
                    if j < 7 {
                        rng.random_range(-0.1..0.1)
                    } else {
                        0.0
                    }
                });
            } else if k % 30 == 0 {
                a = a.map(|x| -x);
            }
            if k >= 120 {
                [0.0; 9]
            } else {
                a
            }
        });
        assert_eq!(m.reflex, None, "seed {seed}: {:?}", env.reflex());
        let worst = m
            .acceleration_ratio
            .iter()
            .flat_map(|r| r.iter().copied())
            .fold(0.0, f64::max);
        eprintln!("seed {seed}: worst measured acceleration {worst:.3}× its limit");
        assert!(
            worst <= 1.0,
            "seed {seed}: {worst:.3}× the acceleration limit"
        );
    }
}

#[test]
fn a_reflex_brakes_and_holds_the_arm() {
    let mut env = env_with(CommandFilter::None);
    env.reset(3);
    let out = env.step_action(&[1.0; 9]);
    let reflex = out.reflex.expect("a 0.125 rad step at 120 Hz is a reflex");
    assert_eq!(
        reflex.kind,
        ReflexKind::JointMotionGeneratorVelocityLimitsViolation
    );
    assert!(out.done && !out.success);
    let names = env.config().joint_names();
    assert!(env.reflex().unwrap().describe(&names).starts_with(
        "reflex: joint_motion_generator_velocity_limits_violation panda_joint1 at 0.01 s"
    ));
    // Let the brake take the arm's momentum, then it must not move.
    for _ in 0..10 {
        env.step_action(&[-1.0; 9]);
    }
    let held = env.state().position;
    for _ in 0..60 {
        let out = env.step_action(&[-1.0; 9]);
        assert_eq!(
            out.reflex,
            Some(reflex),
            "the first reflex stays the episode's"
        );
    }
    for (j, (now, then)) in env.state().position.iter().zip(&held).take(7).enumerate() {
        assert!(
            (now - then).abs() < 1e-3,
            "joint {j} moved {} rad while held",
            now - then
        );
    }
}

#[test]
fn the_filtered_command_never_breaks_a_motion_generator_limit() {
    let mut env = env_with(CommandFilter::LimitRate);
    env.reset(5);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let a: [f32; 9] = std::array::from_fn(|_| if rng.random_bool(0.5) { 1.0 } else { -1.0 });
        let out = env.step_action(&a);
        if let Some(r) = out.reflex {
            assert!(
                !r.kind.name().starts_with("joint_motion_generator"),
                "the rate limiter let a command through that the FCI refuses: {r:?}"
            );
            break;
        }
    }
}
