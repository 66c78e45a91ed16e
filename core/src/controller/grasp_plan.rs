//! Where to grasp the handle bar with some joints failed: a search of the
//! grasp set with IK for the joints that still work, kept only when the
//! whole pull is reachable from it. The feasibility bound
//! (`report::feasibility`) asks it whether any such grasp exists; the QP
//! IK's fault-aware modes ask it where to reach for, so their arm takes an
//! IK branch that ends at a grasp it can pull from instead of following the
//! Cartesian path into a joint limit.
//!
//! The grasp set is the QP IK's free axes (`assets/controllers/ik_baseline.yaml`):
//! the bar's centre ± `bar_slack_m` along the bar and rolls within
//! ± `bar_rotation_tolerance_rad` about it. Each sample is solved for the
//! usable joints (restarts from seeded random configurations, no wall-clock
//! timeout: deterministic), then the pull is followed in 1 cm steps, each
//! solved from the last, within the joint limits.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::kinematics::{ArmKinematics, IkParams, JointVector};

use super::IkQpConfig;

/// Grasp samples along the bar (the centre, then each side) and in roll, as
/// shares of the free axes' bands.
const ALONG_SAMPLES: [f64; 5] = [0.0, -0.5, 0.5, -1.0, 1.0];
const ROLL_SAMPLES: [f64; 3] = [0.0, -1.0, 1.0];
/// Step of the pull path, m.
const PULL_STEP_M: f64 = 0.01;
/// Position and orientation tolerance of a pose counted as reached (m, rad).
const TOLERANCE: f64 = 1e-4;

/// A grasp the usable joints reach and pull from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspPlan {
    /// The arm at the grasp (rad); failed joints at their held angles.
    pub grasp: JointVector,
    /// The arm at the pre-grasp in front of that grasp (rad), solved from
    /// it; `None` where IK found none (the grasp still counts as feasible).
    pub pregrasp: Option<JointVector>,
    /// The grasp pose (base frame): the bar's grasp pose moved within the
    /// grasp set.
    pub pose: Isometry3<f64>,
}

/// What a search found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspSearch {
    /// A grasp pose within the grasp set is reachable within the limits.
    pub grasp_reachable: bool,
    /// A grasp from which the whole pull is reachable too.
    pub plan: Option<GraspPlan>,
}

/// The bar and the motion a grasp must allow.
#[derive(Clone, Copy, Debug)]
pub struct GraspGoal<'a> {
    /// The bar's grasp pose (base frame): x along the bar, z into the cabinet.
    pub grasp: &'a Isometry3<f64>,
    /// The pull: the hand's travel from the grasp, m (base frame).
    pub pull: Vector3<f64>,
    /// How far in front of the grasp the pre-grasp lies, m.
    pub pregrasp_back_m: f64,
}

/// Searches the grasp set for `goal` from the arm at `q0` (rad), moving only
/// the joints marked `usable` (the others keep their angles of `q0`).
/// `seed` seeds the IK restarts; the result depends on nothing else.
pub fn search_grasp(
    kin: &ArmKinematics,
    qp: &IkQpConfig,
    q0: &JointVector,
    usable: &[bool; 7],
    goal: &GraspGoal,
    seed: u64,
) -> GraspSearch {
    let params = IkParams {
        position_tolerance_m: TOLERANCE,
        orientation_tolerance_rad: TOLERANCE,
        max_iterations: 4000,
        timeout: None,
        seed,
        ..IkParams::default()
    };
    let follow = IkParams {
        random_restarts: false,
        max_iterations: 200,
        ..params.clone()
    };
    let mut grasp_reachable = false;
    for pose in grasp_set_samples(goal.grasp, qp) {
        let sol = kin.solve_masked(q0, &pose, &params, usable);
        if !sol.converged {
            continue;
        }
        grasp_reachable = true;
        let mut q = sol.q;
        let pulled_out = pull_path(&pose, goal.pull).all(|(_, t)| {
            let s = kin.solve_masked(&q, &t, &follow, usable);
            q = s.q;
            s.converged
        });
        if !pulled_out {
            continue;
        }
        let pre = kin.solve_masked(&sol.q, &pregrasp_pose(&pose, goal), &follow, usable);
        return GraspSearch {
            grasp_reachable,
            plan: Some(GraspPlan {
                grasp: sol.q,
                pregrasp: pre.converged.then_some(pre.q),
                pose,
            }),
        };
    }
    GraspSearch {
        grasp_reachable,
        plan: None,
    }
}

/// The grasp set's samples for the bar's grasp pose `grasp` (base frame),
/// in the order they are tried: the centre first, then along the bar and in
/// roll within the QP IK's free axes.
pub(crate) fn grasp_set_samples(
    grasp: &Isometry3<f64>,
    qp: &IkQpConfig,
) -> impl Iterator<Item = Isometry3<f64>> {
    let grasp = *grasp;
    let (slack_m, roll_rad) = (qp.bar_slack_m, qp.bar_rotation_tolerance_rad);
    ALONG_SAMPLES.iter().flat_map(move |&a| {
        ROLL_SAMPLES.iter().map(move |&r| {
            grasp
                * Isometry3::from_parts(
                    Translation3::new(a * slack_m, 0.0, 0.0),
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), r * roll_rad),
                )
        })
    })
}

/// The hand's poses along the pull `pull` (m, base frame) from the grasp
/// pose `pose`, every 1 cm and the end, orientation kept, each with the
/// distance pulled (m).
pub(crate) fn pull_path(
    pose: &Isometry3<f64>,
    pull: Vector3<f64>,
) -> impl Iterator<Item = (f64, Isometry3<f64>)> {
    let pose = *pose;
    let pull_len = pull.norm();
    let pull_dir = pull / pull_len.max(f64::EPSILON);
    let steps = (pull_len / PULL_STEP_M).ceil() as usize;
    (1..=steps).map(move |k| {
        let d = (k as f64 * PULL_STEP_M).min(pull_len);
        let at = Isometry3::from_parts(
            Translation3::from(pose.translation.vector + pull_dir * d),
            pose.rotation,
        );
        (d, at)
    })
}

/// The pre-grasp in front of the grasp pose `pose`: back along the bar's
/// approach axis (the trajectory's), not the rolled one, so the approach
/// starts where this path ends.
fn pregrasp_pose(pose: &Isometry3<f64>, goal: &GraspGoal) -> Isometry3<f64> {
    let into_cabinet = goal.grasp.rotation * Vector3::z();
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector - into_cabinet * goal.pregrasp_back_m),
        pose.rotation,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TaskConfig;
    use crate::controller::{DrawerTrajectory, IkBaselineConfig};

    #[test]
    fn a_plan_with_a_joint_held_keeps_it_and_puts_the_hand_on_the_grasp_set_and_its_pregrasp_in_front(
    ) {
        let task = TaskConfig::shipped().unwrap();
        let ik = IkBaselineConfig::shipped().unwrap();
        let robot = crate::urdf::load(&task.robot_urdf_path()).unwrap();
        let kin =
            ArmKinematics::from_urdf(&robot, &task.robot.base_link, &task.robot.tcp_link).unwrap();
        // The paper's fault: panda_joint3 at 0 rad.
        let q0 =
            JointVector::from_column_slice(&[1.157, -1.066, 0.0, -2.239, -1.841, 1.003, 0.469]);
        let traj = DrawerTrajectory::new(&task, &ik, kin.forward(&q0)).unwrap();
        let (_, grasp, pulled) = traj.key_poses();
        let mut usable = [true; 7];
        usable[2] = false;
        let goal = GraspGoal {
            grasp: &grasp,
            pull: pulled.translation.vector - grasp.translation.vector,
            pregrasp_back_m: ik.pregrasp_back_m,
        };
        let search = search_grasp(&kin, &ik.ik_qp, &q0, &usable, &goal, 0);
        assert!(search.grasp_reachable);
        let plan = search.plan.expect("a grasp to pull from");
        let pre = plan.pregrasp.expect("a pre-grasp");
        assert_eq!(plan.grasp[2], 0.0);
        assert_eq!(pre[2], 0.0);
        // The hand on the grasp pose, which lies in the grasp set.
        let at = kin.forward(&plan.grasp);
        assert!((at.translation.vector - plan.pose.translation.vector).norm() < 1e-3);
        let rel = grasp.inverse() * plan.pose;
        assert!(rel.translation.vector.x.abs() <= ik.ik_qp.bar_slack_m + 1e-9);
        assert!(rel.translation.vector.yz().norm() < 1e-9);
        assert!(rel.rotation.angle() <= ik.ik_qp.bar_rotation_tolerance_rad + 1e-9);
        // The pre-grasp: the same hand, `pregrasp_back_m` out of the cabinet.
        let back = plan.pose.translation.vector - kin.forward(&pre).translation.vector;
        let into = grasp.rotation * Vector3::z();
        assert!((back - into * ik.pregrasp_back_m).norm() < 1e-3, "{back:?}");
        // The search depends on nothing but its inputs.
        assert_eq!(
            search_grasp(&kin, &ik.ik_qp, &q0, &usable, &goal, 0),
            search
        );
    }
}
