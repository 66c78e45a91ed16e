//! The feasibility bound for a limp joint: a statics check. A limp drive
//! gives no torque at all, so no angle is "where the fault holds it": the
//! joint goes where gravity and the other joints take it. Whether a grasp
//! and the pull exist is then a question of forces, asked quasi-statically
//! (the arm moving slowly enough that inertia does not count):
//!
//! 1. **At the grasp, before the fingers close**, nothing but gravity acts on
//!    the arm, so the limp joint rests only
//!    - against one of its limits, gravity pressing it there, or
//!    - where the gravity torque about its axis vanishes, |g_j(q)| ≤
//!      [`REST_TORQUE_NM`], and the rest is stable (the torque grows against
//!      a push) or tips over too slowly to matter: its e-folding time
//!      √(M_jj / |∂g_j/∂q_j|) is at least [`GRASP_CLOSE_S`], the time the
//!      fingers take to close.
//!
//!    The check searches the grasp set (the samples
//!    [`crate::controller::search_grasp`] tries): with the joint at each
//!    limit (IK for the other six), then with all seven joints free and
//!    g_j = 0 as a seventh equation (Levenberg–Marquardt on the pose error
//!    and g_j). Seeded random restarts: deterministic.
//! 2. **During the pull**, the bar holds the hand, so the bar's reaction can
//!    hold the limp joint. At every 1 cm of the pull (the hand's pose solved
//!    with all seven joints from the last one), a wrench `w` at the grasp
//!    point must exist with
//!    - the limp joint balanced: (Jᵀw)_j = g_j(q);
//!    - its force along the drawer's axis the drawer's resistance (the
//!      closing spring at that opening and the runner's Coulomb friction,
//!      both from the cabinet's URDF and task file); across the axis, and
//!      every moment, free;
//!    - within what the grip transmits: ‖(f, m / r)‖ ≤ 2 μ F_pad, with r the
//!      bar's radius (the cabinet URDF's handle cylinder), μ the scene's
//!      friction and F_pad the squeeze a finger drive puts on the bar
//!      (min(effort, stiffness · r): a finger's target cannot pass 0);
//!    - every other joint's torque g_k(q) − (Jᵀw)_k within its effort limit.
//!
//!    A joint at a limit that gravity and the drawer press it into needs no
//!    wrench: the limit holds it.
//!
//!    The wrench taken is the smallest in that norm, so the grip condition is
//!    exact; the torque condition is checked for that wrench only.
//!
//! Not checked: whether a quasi-static path joins the start pose to the
//! grasp (the reach), and strategies that swing the limp joint dynamically.
//! The bound is a ceiling for controllers that move slowly; one that beats
//! it uses the arm's dynamics.

use nalgebra::{Isometry3, SMatrix, SVector, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::config::TaskConfig;
use crate::controller::{grasp_set_samples, pull_path, GraspGoal, IkQpConfig};
use crate::error::{CoreError, Result};
use crate::kinematics::ik::task_error;
use crate::kinematics::{ArmKinematics, IkParams, JointVector, TaskMask, DOF};

use super::feasibility::Feasibility;

/// Gravity torque about the limp joint (N·m) below which it counts as at
/// rest: it moves the arm's ~1 kg·m² by less than 5 mrad in the 0.4 s the
/// fingers take to close.
pub const REST_TORQUE_NM: f64 = 0.05;
/// The time the fingers take to close on the bar, s: 2 cm of travel at the
/// Franka Hand's 50 mm/s (`actuators.fingers.max_speed`), rounded up. A rest
/// that tips over more slowly than this still lets the grasp close.
pub const GRASP_CLOSE_S: f64 = 0.4;
/// How close to a limit (rad) the joint counts as resting on it.
const AT_LIMIT_RAD: f64 = 1e-6;
/// Pose tolerance of a solved grasp (m and rad), as the grasp-set search's.
const POSE_TOLERANCE: f64 = 1e-4;
/// N·m of the limp joint's gravity torque that weigh as 1 m (or rad) of pose
/// error in the least-squares step.
const TORQUE_SCALE_NM: f64 = 10.0;
/// Balanced-rest solves per grasp sample: from the start pose, then from
/// seeded random configurations.
const ATTEMPTS: usize = 24;
/// Levenberg–Marquardt iterations per attempt.
const ITERATIONS: usize = 100;
/// Central-difference step of the gravity torque's gradient, rad.
const GRADIENT_STEP_RAD: f64 = 1e-6;

/// What the grip and the drawer allow, set up once for the task's scene.
#[derive(Clone, Debug)]
pub struct LimpStatics {
    /// Gravity in the base frame, m/s².
    gravity_base: Vector3<f64>,
    /// Most force the grip transmits, N: 2 μ F_pad.
    grip_force_n: f64,
    /// Lever that turns a moment into the grip's force budget, m (the bar's radius).
    grip_radius_m: f64,
    /// The drawer's closing spring, N/m.
    drawer_stiffness_n_per_m: f64,
    /// The drawer runner's Coulomb friction, N.
    drawer_friction_n: f64,
    /// Each arm joint's effort limit, N·m.
    effort_nm: [f64; DOF],
    /// Each arm joint's reflected rotor inertia, kg·m².
    armature: f64,
}

impl LimpStatics {
    /// The statics of `task`'s scene: gravity, the grip on the handle bar
    /// and the drawer's resistance.
    pub fn new(task: &TaskConfig) -> Result<Self> {
        let cabinet_path = task.cabinet_urdf_path();
        let cabinet = crate::urdf::load(&cabinet_path)?;
        let urdf_err = |message: String| CoreError::Urdf {
            path: cabinet_path.clone(),
            message,
        };
        let bar = cabinet
            .links
            .iter()
            .find(|l| l.name == task.drawer.handle_link)
            .ok_or_else(|| urdf_err(format!("no link {:?}", task.drawer.handle_link)))?;
        let grip_radius_m = bar
            .collision
            .iter()
            .find_map(|c| match c.geometry {
                urdf_rs::Geometry::Cylinder { radius, .. } => Some(radius),
                _ => None,
            })
            .ok_or_else(|| urdf_err(format!("{:?} has no bar (cylinder)", bar.name)))?;
        let drawer_friction_n = cabinet
            .joints
            .iter()
            .find(|j| j.name == task.drawer.joint)
            .ok_or_else(|| urdf_err(format!("no joint {:?}", task.drawer.joint)))?
            .dynamics
            .as_ref()
            .map_or(0.0, |d| d.friction);
        let fingers = &task.actuators.fingers;
        let pad_force_n = fingers.effort.min(fingers.stiffness * grip_radius_m);
        let base = task.scene.robot_base.isometry();
        Ok(Self {
            gravity_base: base.rotation.inverse() * Vector3::from(task.scene.gravity),
            grip_force_n: 2.0 * task.scene.friction * pad_force_n,
            grip_radius_m,
            drawer_stiffness_n_per_m: task.drawer.closing_stiffness,
            drawer_friction_n,
            effort_nm: task.actuators.arm.effort,
            armature: task.actuators.arm_armature,
        })
    }

    /// The gravity torque about joint `j` at `q` (rad): what its drive would
    /// have to give to hold the arm still, N·m.
    pub fn rest_torque(&self, kin: &ArmKinematics, q: &JointVector, j: usize) -> f64 {
        kin.gravity_compensation(q, &self.gravity_base)[j]
    }

    /// Whether the bar can hold the limp joint `j` at `q` (rad) with the
    /// drawer pulled `opening_m` out along `pull_dir` (unit, base frame).
    pub fn grip_holds(
        &self,
        kin: &ArmKinematics,
        q: &JointVector,
        j: usize,
        pull_dir: &Vector3<f64>,
        opening_m: f64,
    ) -> bool {
        let gravity = kin.gravity_compensation(q, &self.gravity_base);
        let jac = kin.jacobian(q);
        // The drawer's resistance, on the hand: against the pull.
        let resist = self.drawer_stiffness_n_per_m * opening_m + self.drawer_friction_n;
        let mut w_drawer = SVector::<f64, 6>::zeros();
        w_drawer
            .fixed_rows_mut::<3>(0)
            .copy_from(&(-resist * pull_dir));
        // The free wrench in grip-normalised coordinates: two forces across
        // the pull, three moments over the bar's radius.
        let (e1, e2) = across(pull_dir);
        let mut basis = SMatrix::<f64, 6, 5>::zeros();
        basis.fixed_view_mut::<3, 1>(0, 0).copy_from(&e1);
        basis.fixed_view_mut::<3, 1>(0, 1).copy_from(&e2);
        for k in 0..3 {
            basis[(3 + k, 2 + k)] = self.grip_radius_m;
        }
        let column = jac.column(j);
        let a = basis.transpose() * column;
        let b = gravity[j] - column.dot(&w_drawer);
        if Self::on_pressed_limit(kin, q, j, b) {
            let torque = gravity - jac.transpose() * w_drawer;
            return (0..DOF).all(|k| k == j || torque[k].abs() <= self.effort_nm[k]);
        }
        let a2 = a.norm_squared();
        if a2 < 1e-18 {
            return b.abs() <= REST_TORQUE_NM;
        }
        let y = a * (b / a2);
        // The grip carries the drawer's pull too.
        if (y.norm_squared() + resist * resist).sqrt() > self.grip_force_n {
            return false;
        }
        let torque = gravity - jac.transpose() * (basis * y + w_drawer);
        (0..DOF).all(|k| k == j || torque[k].abs() <= self.effort_nm[k])
    }

    /// From `start` (rad) with joint `j` limp, whether a grasp at rest
    /// exists in the grasp set of `goal` (the QP IK's free axes `qp`) and,
    /// from it, the whole pull with the bar holding the joint. `seed` seeds
    /// the restarts; the answer depends on nothing else.
    pub fn check(
        &self,
        kin: &ArmKinematics,
        qp: &IkQpConfig,
        start: &JointVector,
        j: usize,
        goal: &GraspGoal,
        seed: u64,
    ) -> Feasibility {
        let follow = IkParams {
            position_tolerance_m: POSE_TOLERANCE,
            orientation_tolerance_rad: POSE_TOLERANCE,
            max_iterations: 200,
            random_restarts: false,
            timeout: None,
            ..IkParams::default()
        };
        let pull_len = goal.pull.norm();
        let pull_dir = goal.pull / pull_len.max(f64::EPSILON);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut grasp = false;
        let on_limit = IkParams {
            max_iterations: 4000,
            random_restarts: true,
            seed,
            ..follow.clone()
        };
        let mut usable = [true; DOF];
        usable[j] = false;
        let lim = kin.limits()[j];
        let pulls_out = |at_grasp: JointVector, pose: &Isometry3<f64>| {
            let mut q = at_grasp;
            pull_path(pose, goal.pull).all(|(opening, t)| {
                let s = kin.solve_masked(&q, &t, &follow, &[true; DOF]);
                q = s.q;
                s.converged && self.grip_holds(kin, &q, j, &pull_dir, opening)
            })
        };
        for pose in grasp_set_samples(goal.grasp, qp) {
            // Every rest found is a candidate: one whose pull runs into a
            // limit does not rule out another posture at the same grasp.
            for end in [lim.lower, lim.upper] {
                let mut q0 = *start;
                q0[j] = end;
                let sol = kin.solve_masked(&q0, &pose, &on_limit, &usable);
                let g = self.rest_torque(kin, &sol.q, j);
                if sol.converged && Self::on_pressed_limit(kin, &sol.q, j, g) {
                    grasp = true;
                    if pulls_out(sol.q, &pose) {
                        return Feasibility {
                            grasp: true,
                            pull: true,
                        };
                    }
                }
            }
            for attempt in 0..ATTEMPTS {
                let from = if attempt == 0 {
                    kin.clamp_to_limits(start)
                } else {
                    kin.random_configuration(&mut rng)
                };
                let Some(at_grasp) = self.solve_at_rest(kin, &from, &pose, j) else {
                    continue;
                };
                grasp = true;
                if pulls_out(at_grasp, &pose) {
                    return Feasibility {
                        grasp: true,
                        pull: true,
                    };
                }
            }
        }
        Feasibility { grasp, pull: false }
    }

    /// Whether joint `j`, balanced at `q` (rad) with the others held, stays
    /// there long enough for the grasp: the gravity torque grows against a
    /// push, or it tips over with an e-folding time of at least
    /// [`GRASP_CLOSE_S`].
    fn rest_is_stable(&self, kin: &ArmKinematics, q: &JointVector, j: usize) -> bool {
        let (mut up, mut down) = (*q, *q);
        up[j] += GRADIENT_STEP_RAD;
        down[j] -= GRADIENT_STEP_RAD;
        let stiffness = (self.rest_torque(kin, &up, j) - self.rest_torque(kin, &down, j))
            / (2.0 * GRADIENT_STEP_RAD);
        let inertia = kin.mass_matrix(q)[(j, j)] + self.armature;
        stiffness >= 0.0 || inertia / -stiffness >= GRASP_CLOSE_S * GRASP_CLOSE_S
    }

    /// Whether joint `j` at `q` (rad) rests on one of its limits, the torque
    /// `net` (N·m, the drive's share g_j − (Jᵀw)_j it lacks) pressing it
    /// there: at the lower limit the joint accelerates as −net.
    fn on_pressed_limit(kin: &ArmKinematics, q: &JointVector, j: usize, net: f64) -> bool {
        let lim = &kin.limits()[j];
        (q[j] <= lim.lower + AT_LIMIT_RAD && net >= 0.0)
            || (q[j] >= lim.upper - AT_LIMIT_RAD && net <= 0.0)
    }

    /// A configuration (rad) with the tip at `target` and joint `j` at rest
    /// under gravity, solved from `from` (rad); `None` if the solve did not
    /// converge or ended balanced on a ridge.
    fn solve_at_rest(
        &self,
        kin: &ArmKinematics,
        from: &JointVector,
        target: &Isometry3<f64>,
        j: usize,
    ) -> Option<JointVector> {
        let all = [true; DOF];
        let mut q = *from;
        for _ in 0..ITERATIONS {
            let (pose, jac) = kin.forward_and_jacobian(&q);
            let e6 = task_error(&pose, target, &TaskMask::POSE);
            let g = self.rest_torque(kin, &q, j);
            if e6.fixed_rows::<3>(0).norm() <= POSE_TOLERANCE
                && e6.fixed_rows::<3>(3).norm() <= POSE_TOLERANCE
                && g.abs() <= REST_TORQUE_NM
            {
                // Balanced on a ridge, the slightest push tips it over.
                return self.rest_is_stable(kin, &q, j).then_some(q);
            }
            // Rows: the pose error, then the gravity torque (scaled).
            let mut a = SMatrix::<f64, 7, DOF>::zeros();
            a.fixed_view_mut::<6, DOF>(0, 0).copy_from(&jac);
            let mut e = SVector::<f64, 7>::zeros();
            e.fixed_rows_mut::<6>(0).copy_from(&e6);
            e[6] = -g / TORQUE_SCALE_NM;
            for k in 0..DOF {
                let mut up = q;
                let mut down = q;
                up[k] += GRADIENT_STEP_RAD;
                down[k] -= GRADIENT_STEP_RAD;
                a[(6, k)] = (self.rest_torque(kin, &up, j) - self.rest_torque(kin, &down, j))
                    / (2.0 * GRADIENT_STEP_RAD * TORQUE_SCALE_NM);
            }
            // Levenberg–Marquardt damping that vanishes near the solution.
            let lambda2 = 1e-6 + 0.5 * e.norm_squared();
            let lhs = a * a.transpose() + SMatrix::<f64, 7, 7>::identity() * lambda2;
            let chol = lhs.cholesky()?;
            let dq = a.transpose() * chol.solve(&e);
            q = kin.apply_step(&q, &dq, 1.0, &all);
        }
        None
    }
}

/// Two unit vectors across `axis` (unit), with `axis` a right-handed frame.
fn across(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = axis.cross(&helper).normalize();
    (e1, axis.cross(&e1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{DrawerTrajectory, IkBaselineConfig};

    fn setup() -> (TaskConfig, IkBaselineConfig, ArmKinematics, LimpStatics) {
        let task = TaskConfig::shipped().unwrap();
        let ik = IkBaselineConfig::shipped().unwrap();
        let robot = crate::urdf::load(&task.robot_urdf_path()).unwrap();
        let kin =
            ArmKinematics::from_urdf(&robot, &task.robot.base_link, &task.robot.tcp_link).unwrap();
        let statics = LimpStatics::new(&task).unwrap();
        (task, ik, kin, statics)
    }

    /// The bar's grasp pose and the pull (m) of the trajectory from `start`.
    fn bar(
        task: &TaskConfig,
        ik: &IkBaselineConfig,
        kin: &ArmKinematics,
        start: &JointVector,
    ) -> (Isometry3<f64>, Vector3<f64>) {
        let traj = DrawerTrajectory::new(task, ik, kin.forward(start)).unwrap();
        let (_, grasp, pulled) = traj.key_poses();
        (grasp, pulled.translation.vector - grasp.translation.vector)
    }

    #[test]
    fn the_grip_and_the_drawer_come_from_the_scene_files() {
        let (_, _, _, s) = setup();
        // Pads squeeze min(70 N, 4000 N/m · 0.01 m) = 40 N each, μ = 1.
        assert!((s.grip_force_n - 80.0).abs() < 1e-9, "{s:?}");
        assert!((s.grip_radius_m - 0.01).abs() < 1e-12);
        assert!((s.drawer_friction_n - 2.0).abs() < 1e-12);
        assert!((s.drawer_stiffness_n_per_m - 10.0).abs() < 1e-12);
    }

    #[test]
    fn a_limp_joint_at_a_grasp_found_at_rest_feels_no_gravity_torque() {
        let (task, ik, kin, s) = setup();
        let start = JointVector::from_column_slice(&task.robot.default_pose[..7]);
        let (grasp, _) = bar(&task, &ik, &kin, &start);
        // panda_joint1's axis is vertical: gravity never turns it.
        assert!(s.rest_torque(&kin, &start, 0).abs() < 1e-9);
        // panda_joint4 (the elbow) carries the forearm's weight at the start.
        assert!(s.rest_torque(&kin, &start, 3).abs() > 1.0);
        for j in [0, 4] {
            let q = s
                .solve_at_rest(&kin, &start, &grasp, j)
                .expect("a grasp at rest");
            assert!(s.rest_torque(&kin, &q, j).abs() <= REST_TORQUE_NM);
            let at = kin.forward(&q);
            assert!((at.translation.vector - grasp.translation.vector).norm() <= 1e-4);
            assert!(kin.within_limits(&q));
        }
    }

    #[test]
    fn a_limp_elbow_rests_nowhere_on_the_grasp_set() {
        // Every controller scores 0 % with panda_joint4 limp: the forearm
        // folds under its weight. No grasp pose leaves it balanced, and at
        // its limits gravity pulls it away.
        let (task, ik, kin, s) = setup();
        let start = JointVector::from_column_slice(&task.robot.default_pose[..7]);
        let (grasp, pull) = bar(&task, &ik, &kin, &start);
        let goal = GraspGoal {
            grasp: &grasp,
            pull,
            pregrasp_back_m: ik.pregrasp_back_m,
        };
        let f = s.check(&kin, &ik.ik_qp, &start, 3, &goal, 0);
        assert!(!f.grasp && !f.pull, "{f:?}");
        // With panda_joint1 limp the arm still grasps and pulls: gravity
        // never turns a vertical axis.
        let f = s.check(&kin, &ik.ik_qp, &start, 0, &goal, 0);
        assert!(f.grasp && f.pull, "{f:?}");
    }

    #[test]
    fn the_bar_holds_a_limp_shoulder_with_most_of_the_grip_and_not_with_half() {
        let (task, ik, kin, s) = setup();
        let start = JointVector::from_column_slice(&task.robot.default_pose[..7]);
        let (grasp, pull) = bar(&task, &ik, &kin, &start);
        let goal = GraspGoal {
            grasp: &grasp,
            pull,
            pregrasp_back_m: ik.pregrasp_back_m,
        };
        let healthy =
            crate::controller::search_grasp(&kin, &ik.ik_qp, &start, &[true; DOF], &goal, 0)
                .plan
                .expect("the healthy arm grasps");
        let dir = goal.pull.normalize();
        // panda_joint2 carries the arm beyond it: ~25 N·m at this grasp,
        // ~60 N at the hand's lever across the pull.
        let g2 = s.rest_torque(&kin, &healthy.grasp, 1).abs();
        assert!(g2 > 20.0, "{g2}");
        assert!(s.grip_holds(&kin, &healthy.grasp, 1, &dir, 0.0));
        let half = LimpStatics {
            grip_force_n: 0.5 * s.grip_force_n,
            ..s.clone()
        };
        assert!(!half.grip_holds(&kin, &healthy.grasp, 1, &dir, 0.0));
        // panda_joint7 turns the hand about its own axis: the bar's moment
        // capacity holds it even with half the grip.
        assert!(half.grip_holds(&kin, &healthy.grasp, 6, &dir, 0.0));
        // The torque limits count: with no effort to spare on panda_joint4,
        // the shoulder's reaction cannot be carried.
        let mut effort_nm = s.effort_nm;
        effort_nm[3] = 0.0;
        let weak_elbow = LimpStatics {
            effort_nm,
            ..s.clone()
        };
        assert!(!weak_elbow.grip_holds(&kin, &healthy.grasp, 1, &dir, 0.0));
        // The check depends on nothing but its inputs.
        let a = s.check(&kin, &ik.ik_qp, &start, 1, &goal, 3);
        assert_eq!(a, s.check(&kin, &ik.ik_qp, &start, 1, &goal, 3));
        assert!(a.grasp && a.pull, "{a:?}");
    }
}
