//! The physics refuses what a real Panda refuses: its fingers stay within
//! their travel under contact, its links do not pass through each other, and
//! it does not reach through the floor.

use ftc_core::config::TaskConfig;
use ftc_core::controller::{DrawerTrajectory, IkBaselineConfig, Phase};
use ftc_core::driver::{Actuation, DriveGains};
use ftc_core::kinematics::{IkParams, JointVector};
use ftc_core::physics::{PandaScene, NUM_JOINTS};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Finger positions must stay within [lower − this, upper + this], m.
const FINGER_SLACK_M: f64 = 0.001;

fn scene() -> (TaskConfig, PandaScene) {
    let cfg = TaskConfig::shipped().unwrap();
    let mut scene = PandaScene::new(&cfg).unwrap();
    scene.reset(&cfg.robot.default_pose, 0.0);
    (cfg, scene)
}

/// The task's drives toward `q`, the arm's stiffness and damping scaled by
/// `arm_gain` (a large gain saturates every joint at its effort limit).
fn drive(
    cfg: &TaskConfig,
    scene: &PandaScene,
    q: &[f64; NUM_JOINTS],
    arm_gain: f64,
) -> [Actuation; NUM_JOINTS] {
    let lim = scene.joint_limits();
    let a = &cfg.actuators;
    std::array::from_fn(|i| {
        let gains = if i < 7 {
            DriveGains {
                stiffness: a.arm.stiffness * arm_gain,
                damping: a.arm.damping * arm_gain,
            }
        } else {
            DriveGains {
                stiffness: a.fingers.stiffness,
                damping: a.fingers.damping,
            }
        };
        Actuation::Drive {
            target: q[i].clamp(lim[i].lower, lim[i].upper),
            gains,
            max_effort: lim[i].max_effort,
            gravity_compensation: i < 7,
        }
    })
}

fn ik_params() -> IkParams {
    IkParams {
        timeout: None,
        random_restarts: false,
        max_iterations: 500,
        ..IkParams::default()
    }
}

fn arm(q: &[f64; NUM_JOINTS]) -> JointVector {
    JointVector::from_column_slice(&q[..7])
}

fn with_fingers(q: &JointVector, fingers: f64) -> [f64; NUM_JOINTS] {
    let mut out = [fingers; NUM_JOINTS];
    out[..7].copy_from_slice(q.as_slice());
    out
}

/// Asserts both fingers are within their limits (± [`FINGER_SLACK_M`]).
fn assert_fingers_within_limits(scene: &PandaScene, what: &str, step: usize) {
    let lim = scene.joint_limits();
    let p = scene.state().position;
    for i in 7..9 {
        let past = (lim[i].lower - p[i]).max(p[i] - lim[i].upper);
        if past > 0.5 * FINGER_SLACK_M {
            eprintln!(
                "{what}, substep {step}: finger {} {:.2} mm past a limit",
                i - 7,
                1e3 * past
            );
        }
        assert!(
            p[i] >= lim[i].lower - FINGER_SLACK_M && p[i] <= lim[i].upper + FINGER_SLACK_M,
            "{what}, substep {step}: finger {} at {:.4} m, limits [{}, {}]",
            i - 7,
            p[i],
            lim[i].lower,
            lim[i].upper
        );
    }
}

#[test]
fn fingers_cannot_be_pushed_past_their_limits() {
    let (cfg, scene) = scene();
    let mut pressed = false;
    push_open_fingers_around_the_bar(cfg, scene, &mut |scene, what, step| {
        let c = scene.contacts();
        pressed |= what != "approach" && (c.left_on_handle || c.right_on_handle);
        assert_fingers_within_limits(scene, what, step)
    });
    assert!(pressed, "the bar never pressed on a finger");
}

/// Straddles the handle bar with open fingers, as the scripted grasp does,
/// then shoves the hand up, down and into the cabinet with the arm's full
/// effort (the bar presses on the inside of one finger, then the other,
/// pushing it open; the front panel on the fingertips), calling `check`
/// after every substep.
fn push_open_fingers_around_the_bar(
    cfg: TaskConfig,
    mut scene: PandaScene,
    check: &mut dyn FnMut(&PandaScene, &str, usize),
) {
    let kin = scene.kinematics().clone();
    let open = cfg.robot.default_pose[7].max(0.04);
    let q0 = arm(&cfg.robot.default_pose);
    let traj = DrawerTrajectory::new(
        &cfg,
        &IkBaselineConfig::shipped().unwrap(),
        kin.forward(&q0),
    )
    .unwrap();
    let dt = cfg.timing.control_dt_s();
    let mut q = q0;
    let mut step = 0;
    let mut k = 0;
    while matches!(
        traj.phase(k as f64 * dt),
        Phase::ToPregrasp | Phase::Approach
    ) {
        let (pose, _) = traj.sample((k + 1) as f64 * dt);
        q = kin.solve(&q, &pose, &ik_params()).q;
        let act = drive(&cfg, &scene, &with_fingers(&q, open), 1.0);
        for _ in 0..cfg.timing.decimation {
            scene.substep(&act);
            step += 1;
            check(&scene, "approach", step);
        }
        k += 1;
    }
    let grasp = kin.forward(&q);
    for (what, shift) in [
        ("up", Vector3::new(0.0, 0.0, 0.1)),
        ("down", Vector3::new(0.0, 0.0, -0.1)),
        ("into the cabinet", Vector3::new(0.15, 0.0, 0.0)),
    ] {
        let target = Isometry3::from_parts(Translation3::from(shift), Default::default()) * grasp;
        let q_push = kin.solve(&q, &target, &ik_params()).q;
        let act = drive(&cfg, &scene, &with_fingers(&q_push, open), 20.0);
        for _ in 0..120 {
            scene.substep(&act);
            step += 1;
            check(&scene, what, step);
        }
    }
    assert!(!scene.went_non_finite());
}

/// A configuration (rad) folding the hand back into the arm's base.
fn folded(cfg: &TaskConfig) -> [f64; NUM_JOINTS] {
    let mut q = cfg.robot.default_pose;
    q[..7].copy_from_slice(&FOLDED);
    q
}

const FOLDED: [f64; 7] = [0.78, 0.43, -0.29, -3.06, 1.42, 2.06, 0.65];

#[test]
fn the_default_pose_has_no_self_contact() {
    let (cfg, mut scene) = scene();
    let near = scene.self_contacts(0.005);
    assert!(near.is_empty(), "default pose: {near:?}");
    // Nor do the poses an episode starts from (the default ± reset noise).
    let noise = cfg.robot.reset_noise_rad;
    for corner in 0..(1 << 7) {
        let mut q = cfg.robot.default_pose;
        for (i, v) in q.iter_mut().take(7).enumerate() {
            *v += if corner & (1 << i) != 0 {
                noise
            } else {
                -noise
            };
        }
        scene.reset(&q, 0.0);
        let c = scene.self_contacts(0.0);
        assert!(c.is_empty(), "default pose + noise {q:?}: {c:?}");
    }
}

#[test]
fn folding_the_hand_into_the_base_makes_contact_and_stops_short() {
    let (cfg, mut scene) = scene();
    let q_fold = folded(&cfg);
    scene.reset(&q_fold, 0.0);
    let c = scene.self_contacts(0.0);
    assert!(
        c.iter().any(|c| c.distance < -0.01),
        "the folded pose interpenetrates: {c:?}"
    );
    // Driven there from the default pose with full effort, the arm stops
    // when its links meet instead of passing through.
    scene.reset(&cfg.robot.default_pose, 0.0);
    let act = drive(&cfg, &scene, &q_fold, 20.0);
    let mut touched = false;
    let mut deepest = 0.0_f64;
    for step in 0..600 {
        scene.substep(&act);
        let c = scene.self_contacts(0.0);
        touched |= !c.is_empty();
        let worst = c.iter().map(|c| c.distance).fold(0.0, f64::min);
        deepest = deepest.min(worst);
        // Contacts are soft: a few mm of give under full effort, not a pass-through.
        assert!(
            worst > -0.005,
            "substep {step}: links interpenetrate: {c:?}"
        );
    }
    eprintln!("deepest self-contact: {:.2} mm", -1e3 * deepest);
    assert!(touched, "the arm never met itself on its way to {q_fold:?}");
    assert!(!scene.went_non_finite());
}

#[test]
fn the_arm_driven_into_the_floor_stops_on_it() {
    let (cfg, mut scene) = scene();
    let kin = scene.kinematics().clone();
    // Hand pointing down, beside the robot (away from the cabinet), 15 cm
    // under the floor (base frame = world frame turned about z).
    let target = Isometry3::from_parts(
        Translation3::new(0.0, 0.5, -0.15),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    let params = IkParams {
        timeout: None,
        max_iterations: 5000,
        ..IkParams::default()
    };
    let q0 = arm(&cfg.robot.default_pose);
    let sol = kin.solve(&q0, &target, &params);
    assert!(sol.position_error_m < 0.01, "IK: {sol:?}");
    let act = drive(&cfg, &scene, &with_fingers(&sol.q, 0.04), 1.0);
    let floor = cfg.scene.floor.top_z_m;
    let mut lowest = f64::INFINITY;
    for step in 0..600 {
        scene.substep(&act);
        let z = scene.tcp_pose().translation.z;
        lowest = lowest.min(z);
        // The fingertips reach 5 mm past the TCP; allow 3 mm of contact give.
        assert!(z > floor + 0.002, "substep {step}: TCP at z = {z:.4} m");
    }
    eprintln!(
        "lowest TCP: {:.2} mm above the floor",
        1e3 * (lowest - floor)
    );
    assert!(scene.touches_floor(), "the hand rests on the floor");
    assert!(
        lowest < floor + 0.03,
        "the hand got down to the floor: {lowest}"
    );
    assert!(!scene.went_non_finite());
}
