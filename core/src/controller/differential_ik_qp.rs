//! QP-based differential IK: every control cycle one small convex QP,
//! solved by Clarabel (a maintained interior-point solver), gives the joint
//! displacement for the next cycle, in the manner of mink and Pink.
//!
//! Decision variable: x = Δq, the seven arm joints' displacement over one
//! control cycle (rad). Cost, all terms quadratic:
//! - the hand's pose task, expressed in the grasp frame G (x along the handle
//!   bar, y the fingers' closing direction, z into the cabinet). Its along-bar
//!   position and its rotation about the bar are free within a dead band
//!   (`bar_slack_m`, `bar_rotation_tolerance_rad`): a pinch grasp holds the bar
//!   anywhere between its standoffs and at any roll about it;
//! - a low-weight posture task toward the start configuration, on the way
//!   to the bar only (once it holds the bar, no null-space motion);
//! - damping ‖x‖².
//!
//! Constraints (rows of A x ≤ b, nonnegative cone):
//! - each joint's position range less a margin, with the braking distance at
//!   the acceleration limit folded in (a joint can still stop before it);
//! - each joint's velocity and acceleration limit (a share of the Franka's,
//!   `assets/franka_limits.yaml`), against the previous cycle's displacement;
//! - the TCP's translation speed and acceleration (each axis within the
//!   Cartesian limit / √3, so the norm is within it);
//! - a failed joint is exogenous: its displacement is fixed to what it was
//!   measured to move (locked: 0, stuck: toward its value, limp: as it falls).
//!
//! The problem's sparsity never changes, so the solver is built once and its
//! data overwritten in place each cycle (Clarabel's data updates): a solve
//! allocates nothing of ours.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{Isometry3, SMatrix, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};
use crate::kinematics::{orientation_error, ArmKinematics, JointVector};
use crate::motion::{CartesianLimits, JointMotionLimits};

const N: usize = 7;
/// Rows: x ≤ u (7), −x ≤ −l (7), ±J_p x speed (6), ±J_p x acceleration (6),
/// the approach stop (1).
const M: usize = 27;
const ROW_SPEED: usize = 14;
const ROW_ACCEL: usize = 20;
const ROW_STOP: usize = 26;
/// How far past the approach stop's plane the TCP may go, m.
const STOP_MARGIN_M: f64 = 0.005;
/// The deceleration the approach stop plans with, m/s²: well within what
/// the arm's joints give at a Panda's reach (the TCP's limit is 13 m/s²).
const STOP_BRAKE_MPS2: f64 = 1.0;
/// Half-width of an exogenous joint's displacement box, rad: an equality for
/// the solver's purposes that keeps its interior non-empty.
const EXOGENOUS_BAND_RAD: f64 = 1e-7;
/// The Cartesian rows' right-hand side when they are dropped, m.
const UNBOUNDED_M: f64 = 1e3;

/// Settings of the QP IK (`ik_qp:` in `assets/controllers/ik_baseline.yaml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkQpConfig {
    /// Along-bar freedom each side of the handle bar's centre, m: the fingers
    /// stay clear of the bar's standoffs.
    pub bar_slack_m: f64,
    /// Roll freedom about the bar's axis, rad (the bar is a cylinder).
    pub bar_rotation_tolerance_rad: f64,
    /// Weight of the hand's position error (per m).
    pub position_weight: f64,
    /// Weight of the hand's orientation error (per rad).
    pub orientation_weight: f64,
    /// Weight, relative to its task's, of motion along a free axis inside its
    /// dead band (dimensionless, small: free but not drifting).
    pub free_axis_weight: f64,
    /// Share of the pose error closed per cycle (dimensionless, (0, 1]).
    pub task_gain: f64,
    /// Weight of the posture task toward the start configuration (per rad).
    pub posture_weight: f64,
    /// Share of the posture error closed per cycle (dimensionless).
    pub posture_gain: f64,
    /// Damping weight on ‖Δq‖² (per rad).
    pub damping: f64,
    /// Share of each joint's velocity limit the QP may command (0, 1].
    pub velocity_share: f64,
    /// Share of each joint's acceleration limit the QP may command (0, 1].
    pub acceleration_share: f64,
    /// Share of the Cartesian translation speed and acceleration limits (0, 1].
    pub cartesian_share: f64,
    /// Distance kept from each joint's position limit, rad.
    pub position_margin_rad: f64,
}

impl IkQpConfig {
    fn validate(&self) -> Result<()> {
        let share = |name: &str, v: f64| {
            if v > 0.0 && v <= 1.0 {
                Ok(())
            } else {
                Err(CoreError::InvalidValue {
                    field: format!("ik_qp.{name}"),
                    value: v.to_string(),
                    reason: "must be in (0, 1]".into(),
                })
            }
        };
        share("task_gain", self.task_gain)?;
        share("velocity_share", self.velocity_share)?;
        share("acceleration_share", self.acceleration_share)?;
        share("cartesian_share", self.cartesian_share)?;
        for (name, v) in [
            ("bar_slack_m", self.bar_slack_m),
            (
                "bar_rotation_tolerance_rad",
                self.bar_rotation_tolerance_rad,
            ),
            ("position_weight", self.position_weight),
            ("orientation_weight", self.orientation_weight),
            ("free_axis_weight", self.free_axis_weight),
            ("posture_weight", self.posture_weight),
            ("posture_gain", self.posture_gain),
            ("damping", self.damping),
            ("position_margin_rad", self.position_margin_rad),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CoreError::InvalidValue {
                    field: format!("ik_qp.{name}"),
                    value: v.to_string(),
                    reason: "must be finite and ≥ 0".into(),
                });
            }
        }
        if self.damping <= 0.0 {
            return Err(CoreError::InvalidValue {
                field: "ik_qp.damping".into(),
                value: self.damping.to_string(),
                reason: "must be > 0 (the QP must be strictly convex)".into(),
            });
        }
        Ok(())
    }
}

/// One cycle's problem.
#[derive(Clone, Copy, Debug)]
pub struct QpIkTask<'a> {
    /// The joint configuration the step starts from (rad).
    pub q: &'a JointVector,
    /// The hand's target pose for the end of the cycle (base frame).
    pub target: &'a Isometry3<f64>,
    /// The grasp frame's orientation (base frame): x along the bar.
    pub grasp_frame: &'a UnitQuaternion<f64>,
    /// Posture target (rad); `None` leaves the null space to the damping
    /// alone (while holding the bar: no null-space motion under load).
    pub posture: Option<&'a JointVector>,
    /// The posture task's weight (per rad) and gain (share of its error
    /// closed per cycle) for this cycle, in place of the configured ones: a
    /// joint-space reach along a planned path; `None` keeps the settings'.
    pub posture_override: Option<(f64, f64)>,
    /// Last cycle's displacement (rad), for the acceleration limits.
    pub previous: &'a JointVector,
    /// Failed joints' measured displacement per cycle (rad); `None` for a
    /// joint the controller moves.
    pub exogenous: &'a [Option<f64>; N],
    /// While holding the bar: the along-bar position error (m) and the roll
    /// error about the bar (rad) the grasp was taken at, to be kept; `None`
    /// leaves both free within their bands.
    pub held_free_axes: Option<[f64; 2]>,
    /// A plane the TCP must not pass by more than a few millimetres: a
    /// point on it and its normal, pointing to the forbidden side (base
    /// frame, m). The grasp point and the direction into the cabinet: the
    /// hand never pushes past the bar toward the front panel, however the
    /// weighted tasks trade position for orientation near a joint limit.
    pub approach_stop: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl DifferentialIkQp {
    /// The along-bar position error (m) and the roll error about the bar
    /// (rad) of the pose at `q` against `target`, in the grasp frame: the
    /// values [`QpIkTask::held_free_axes`] keeps.
    pub fn free_axes_error(
        kin: &ArmKinematics,
        q: &JointVector,
        target: &Isometry3<f64>,
        grasp_frame: &UnitQuaternion<f64>,
    ) -> [f64; 2] {
        let pose = kin.forward(q);
        let rgt = grasp_frame.to_rotation_matrix().into_inner().transpose();
        let ep = rgt * (target.translation.vector - pose.translation.vector);
        let eo = rgt * orientation_error(&target.rotation, &pose.rotation);
        [ep.x, eo.x]
    }
}

/// What the last solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QpSolveInfo {
    /// Interior-point iterations.
    pub iterations: u32,
    /// Whether the solver reported the problem solved (or almost).
    pub solved: bool,
    /// Whether the Cartesian rows had to be dropped to make it feasible.
    pub cartesian_dropped: bool,
}

/// The QP, built once, updated and solved every cycle.
pub struct DifferentialIkQp {
    cfg: IkQpConfig,
    solver: DefaultSolver<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    lower: [f64; N],
    upper: [f64; N],
    max_step: [f64; N],
    max_accel_step: [f64; N],
    max_accel: [f64; N],
    cartesian_step: f64,
    cartesian_accel_step: f64,
    dt: f64,
    info: QpSolveInfo,
    failures: u64,
}

/// Index of (row, col) in the upper triangle of P, column-major.
fn p_index(row: usize, col: usize) -> usize {
    col * (col + 1) / 2 + row
}

/// Nonzeros of A per column: +I, −I, then the 13 Cartesian rows.
const A_COL_NNZ: usize = 15;

impl DifferentialIkQp {
    /// A QP for joints with `limits` (arm order) and the Cartesian `cartesian`
    /// limits, at a control period `dt` (s).
    pub fn new(
        cfg: IkQpConfig,
        limits: &[JointMotionLimits; N],
        cartesian: &CartesianLimits,
        dt: f64,
    ) -> Result<Self> {
        cfg.validate()?;
        let colptr_p: Vec<usize> = (0..=N).map(|c| c * (c + 1) / 2).collect();
        let rowval_p: Vec<usize> = (0..N).flat_map(|c| 0..=c).collect();
        let mut p = vec![0.0; N * (N + 1) / 2];
        for i in 0..N {
            p[p_index(i, i)] = 1.0;
        }
        let p_mat = CscMatrix::new(N, N, colptr_p, rowval_p, p.clone());
        let colptr_a: Vec<usize> = (0..=N).map(|c| c * A_COL_NNZ).collect();
        let mut rowval_a = Vec::with_capacity(N * A_COL_NNZ);
        let mut a = Vec::with_capacity(N * A_COL_NNZ);
        for c in 0..N {
            rowval_a.push(c);
            a.push(1.0);
            rowval_a.push(N + c);
            a.push(-1.0);
            for r in ROW_SPEED..M {
                rowval_a.push(r);
                // A structural nonzero; its value is set every cycle.
                a.push(if (r - ROW_SPEED) % 6 < 3 { 1.0 } else { -1.0 });
            }
        }
        let a_mat = CscMatrix::new(M, N, colptr_a, rowval_a, a.clone());
        let q = vec![0.0; N];
        let b = vec![1.0; M];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .equilibrate_enable(false)
            .max_iter(50)
            // A displacement to 1e-6 rad is far below what a joint resolves
            // (1e-7 took one interior-point iteration more a cycle, ~7 µs).
            .tol_gap_abs(1e-6)
            .tol_gap_rel(1e-6)
            .tol_feas(1e-6)
            .iterative_refinement_enable(false)
            .build()
            .map_err(|e| CoreError::InvalidValue {
                field: "ik_qp solver settings".into(),
                value: format!("{e:?}"),
                reason: "Clarabel refused them".into(),
            })?;
        let cones = [SupportedConeT::NonnegativeConeT(M)];
        let solver = DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings).map_err(|e| {
            CoreError::InvalidValue {
                field: "ik_qp".into(),
                value: e.to_string(),
                reason: "Clarabel could not set the QP up".into(),
            }
        })?;
        let lower = std::array::from_fn(|i| limits[i].position[0] + cfg.position_margin_rad);
        let upper = std::array::from_fn(|i| limits[i].position[1] - cfg.position_margin_rad);
        let max_step = std::array::from_fn(|i| cfg.velocity_share * limits[i].velocity * dt);
        let max_accel = std::array::from_fn(|i| cfg.acceleration_share * limits[i].acceleration);
        let max_accel_step = std::array::from_fn(|i| max_accel[i] * dt * dt);
        let per_axis = cfg.cartesian_share / 3f64.sqrt();
        Ok(Self {
            cartesian_step: per_axis * cartesian.translation.velocity * dt,
            cartesian_accel_step: per_axis * cartesian.translation.acceleration * dt * dt,
            cfg,
            solver,
            p,
            q,
            a,
            b,
            lower,
            upper,
            max_step,
            max_accel_step,
            max_accel,
            dt,
            info: QpSolveInfo::default(),
            failures: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &IkQpConfig {
        &self.cfg
    }

    /// What the last [`DifferentialIkQp::solve`] did.
    pub fn info(&self) -> QpSolveInfo {
        self.info
    }

    /// Solves that failed even with the Cartesian rows dropped (the step
    /// then brakes at the acceleration limit instead).
    pub fn failures(&self) -> u64 {
        self.failures
    }

    /// The joint displacement for the next cycle (rad). Never outside the
    /// joint boxes: a failed solve brakes toward rest within them.
    pub fn solve(&mut self, kin: &ArmKinematics, task: &QpIkTask) -> JointVector {
        let (pose, jac) = kin.forward_and_jacobian(task.q);
        let rg = task.grasp_frame.to_rotation_matrix().into_inner();
        let rgt = rg.transpose();
        // Pose error and Jacobian in the grasp frame.
        let ep: Vector3<f64> = rgt * (task.target.translation.vector - pose.translation.vector);
        let eo: Vector3<f64> = rgt * orientation_error(&task.target.rotation, &pose.rotation);
        let jp = jac.fixed_rows::<3>(0).into_owned();
        let jo = jac.fixed_rows::<3>(3).into_owned();
        let mut jg = SMatrix::<f64, 6, N>::zeros();
        jg.fixed_rows_mut::<3>(0).copy_from(&(rgt * jp));
        jg.fixed_rows_mut::<3>(3).copy_from(&(rgt * jo));
        let (wp, wo) = (self.cfg.position_weight, self.cfg.orientation_weight);
        let mut e = Vector6::new(ep.x, ep.y, ep.z, eo.x, eo.y, eo.z) * self.cfg.task_gain;
        let mut w = Vector6::new(wp, wp, wp, wo, wo, wo);
        // The free axes: along the bar (G x) and the roll about it: free
        // within their bands while reaching for the bar, held where the
        // grasp took them while holding it (pads sliding along a bar they
        // squeeze at 40 N, or twisting it, push the hand).
        let (along, roll) = match task.held_free_axes {
            None => (
                dead_band(ep.x, self.cfg.bar_slack_m),
                dead_band(eo.x, self.cfg.bar_rotation_tolerance_rad),
            ),
            Some([a, r]) => (ep.x - a, eo.x - r),
        };
        e[0] = along * self.cfg.task_gain;
        e[3] = roll * self.cfg.task_gain;
        if task.held_free_axes.is_none() && along == 0.0 {
            w[0] *= self.cfg.free_axis_weight;
        }
        if task.held_free_axes.is_none() && roll == 0.0 {
            w[3] *= self.cfg.free_axis_weight;
        }
        // P = Jᵀ W² J + (posture + damping) I; q = −Jᵀ W² e − posture·x_post.
        let mut wj = jg;
        for r in 0..6 {
            let s = w[r] * w[r];
            for c in 0..N {
                wj[(r, c)] *= s;
            }
        }
        let h = jg.transpose() * wj;
        let g = -(wj.transpose() * e);
        let (posture_weight, posture_gain) = match (task.posture, task.posture_override) {
            (None, _) => (0.0, 0.0),
            (Some(_), Some(wg)) => wg,
            (Some(_), None) => (self.cfg.posture_weight, self.cfg.posture_gain),
        };
        let reg = posture_weight + self.cfg.damping;
        for c in 0..N {
            for r in 0..=c {
                self.p[p_index(r, c)] = h[(r, c)] + if r == c { reg } else { 0.0 };
            }
            let x_post = task
                .posture
                .map_or(0.0, |p| posture_gain * (p[c] - task.q[c]));
            self.q[c] = g[c] - posture_weight * x_post;
        }
        // Joint boxes.
        let mut lo = [0.0; N];
        let mut hi = [0.0; N];
        for i in 0..N {
            if let Some(x) = task.exogenous[i] {
                lo[i] = x - EXOGENOUS_BAND_RAD;
                hi[i] = x + EXOGENOUS_BAND_RAD;
                continue;
            }
            let prev = task.previous[i];
            let (vmax, amax) = (self.max_step[i], self.max_accel_step[i]);
            // Room to the limit, with the braking distance at amax: v ≤ √(2 a d).
            let room = |d: f64| {
                let d = d.max(0.0);
                d.min((2.0 * self.max_accel[i] * d).sqrt() * self.dt)
            };
            let up = room(self.upper[i] - task.q[i]);
            let down = room(task.q[i] - self.lower[i]);
            lo[i] = (-vmax).max(prev - amax).max(-down);
            hi[i] = vmax.min(prev + amax).min(up);
            if lo[i] > hi[i] {
                // Limits disagree (a joint pushed past its margin): the
                // acceleration limit wins, as near the others as it allows.
                let other = prev.clamp((-vmax).max(-down), vmax.min(up).max((-vmax).max(-down)));
                let x = other.clamp(prev - amax, prev + amax);
                lo[i] = x - EXOGENOUS_BAND_RAD;
                hi[i] = x + EXOGENOUS_BAND_RAD;
            }
        }
        for i in 0..N {
            self.b[i] = hi[i];
            self.b[N + i] = -lo[i];
        }
        // Cartesian rows: TCP translation per axis (base frame).
        let prev_tcp = jp * task.previous;
        for c in 0..N {
            let col = &mut self.a[c * A_COL_NNZ + 2..(c + 1) * A_COL_NNZ];
            for k in 0..3 {
                col[k] = jp[(k, c)];
                col[3 + k] = -jp[(k, c)];
                col[6 + k] = jp[(k, c)];
                col[9 + k] = -jp[(k, c)];
            }
            col[12] = task
                .approach_stop
                .map_or(0.0, |(_, n)| n.dot(&jp.column(c)));
        }
        // Toward the plane no faster than the hand can still stop before it
        // at STOP_BRAKE_MPS2 (v ≤ √(2 a d)), as the joint rows do at their
        // limits: a one-cycle QP otherwise arrives at full speed and the
        // acceleration limits carry it past.
        self.b[ROW_STOP] = task.approach_stop.map_or(UNBOUNDED_M, |(point, n)| {
            let d = (n.dot(&(point - pose.translation.vector)) + STOP_MARGIN_M).max(0.0);
            d.min((2.0 * STOP_BRAKE_MPS2 * d).sqrt() * self.dt)
        });
        for k in 0..3 {
            self.b[ROW_SPEED + k] = self.cartesian_step;
            self.b[ROW_SPEED + 3 + k] = self.cartesian_step;
            self.b[ROW_ACCEL + k] = prev_tcp[k] + self.cartesian_accel_step;
            self.b[ROW_ACCEL + 3 + k] = -prev_tcp[k] + self.cartesian_accel_step;
        }
        let mut cartesian_dropped = false;
        let mut solved = self.run();
        if !solved {
            // A fault's own motion can leave no displacement within the TCP's
            // limits: keep the joint limits and the approach stop, drop the
            // TCP's speed and acceleration rows; then the stop too.
            for r in ROW_SPEED..ROW_STOP {
                self.b[r] = UNBOUNDED_M;
            }
            cartesian_dropped = true;
            solved = self.run();
            if !solved {
                self.b[ROW_STOP] = UNBOUNDED_M;
                solved = self.run();
            }
        }
        let mut x = JointVector::zeros();
        if solved {
            for i in 0..N {
                x[i] = self.solver.solution.x[i].clamp(lo[i], hi[i]);
            }
        } else {
            self.failures += 1;
            for i in 0..N {
                x[i] = task.exogenous[i].unwrap_or_else(|| {
                    let prev = task.previous[i];
                    (prev - prev.signum() * self.max_accel_step[i].min(prev.abs()))
                        .clamp(lo[i], hi[i])
                });
            }
        }
        self.info = QpSolveInfo {
            iterations: self.solver.info.iterations,
            solved,
            cartesian_dropped,
        };
        x
    }

    fn run(&mut self) -> bool {
        // Every vector here has the length of the problem built in `new`, so
        // an update cannot fail.
        let ok = self.solver.update_P(&self.p).is_ok()
            && self.solver.update_q(&self.q).is_ok()
            && self.solver.update_A(&self.a).is_ok()
            && self.solver.update_b(&self.b).is_ok();
        if !ok {
            return false;
        }
        self.solver.solve();
        matches!(
            self.solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) && self.solver.solution.x.iter().all(|v| v.is_finite())
    }
}

/// The part of `e` outside [−band, band].
pub(super) fn dead_band(e: f64, band: f64) -> f64 {
    e - e.clamp(-band, band)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TaskConfig;
    use crate::kinematics::test_util::panda;

    fn qp() -> (DifferentialIkQp, ArmKinematics) {
        let task = TaskConfig::shipped().unwrap();
        let cfg = crate::controller::IkBaselineConfig::shipped()
            .unwrap()
            .ik_qp;
        let limits = task.arm_motion_limits().unwrap();
        let qp = DifferentialIkQp::new(
            cfg,
            &limits,
            &task.limits.cartesian,
            task.timing.control_dt_s(),
        )
        .unwrap();
        (qp, panda())
    }

    fn ready() -> JointVector {
        JointVector::from_column_slice(&[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    }

    #[test]
    fn converges_to_a_reachable_pose_within_the_joint_boxes() {
        let (mut qp, kin) = qp();
        let q0 = ready();
        let mut q_goal = q0;
        q_goal[0] += 0.3;
        q_goal[3] += 0.2;
        let target = kin.forward(&q_goal);
        let frame = target.rotation;
        let mut q = q0;
        let mut prev = JointVector::zeros();
        for _ in 0..600 {
            let x = qp.solve(
                &kin,
                &QpIkTask {
                    q: &q,
                    target: &target,
                    grasp_frame: &frame,
                    posture: Some(&q0),
                    previous: &prev,
                    exogenous: &[None; 7],
                    held_free_axes: None,
                    posture_override: None,
                    approach_stop: None,
                },
            );
            assert!(qp.info().solved);
            for i in 0..7 {
                assert!(x[i].abs() <= qp.max_step[i] + 1e-9);
                assert!((x[i] - prev[i]).abs() <= qp.max_accel_step[i] + 1e-9);
            }
            q += x;
            prev = x;
        }
        let reached = kin.forward(&q);
        let ep = rg_err(
            &frame,
            &(target.translation.vector - reached.translation.vector),
        );
        // Along the bar (grasp x) the hand may rest anywhere within the slack.
        assert!(ep.x.abs() <= qp.cfg.bar_slack_m + 1e-3, "{ep}");
        assert!(ep.y.abs() < 2e-3 && ep.z.abs() < 2e-3, "{ep}");
    }

    #[test]
    fn the_hand_stops_at_the_approach_stop_however_far_past_it_the_target_lies() {
        // The bug: a one-cycle QP tracking a target beyond the bar arrived
        // at full speed, and its acceleration limits carried the hand 3.7 cm
        // past the bar into the front panel (a cartesian_reflex).
        let (mut qp, kin) = qp();
        let q0 = ready();
        let start = kin.forward(&q0);
        let frame = start.rotation;
        let into = frame * Vector3::z();
        // The stop 8 cm ahead of the hand, the target 20 cm ahead.
        let stop = start.translation.vector + into * 0.08;
        let target = Isometry3::from_parts(
            (start.translation.vector + into * 0.2).into(),
            start.rotation,
        );
        let mut q = q0;
        let mut prev = JointVector::zeros();
        let mut deepest = f64::NEG_INFINITY;
        for _ in 0..240 {
            let x = qp.solve(
                &kin,
                &QpIkTask {
                    q: &q,
                    target: &target,
                    grasp_frame: &frame,
                    posture: None,
                    previous: &prev,
                    exogenous: &[None; 7],
                    held_free_axes: None,
                    posture_override: None,
                    approach_stop: Some((stop, into)),
                },
            );
            assert!(qp.info().solved && !qp.info().cartesian_dropped);
            q += x;
            prev = x;
            deepest = deepest.max(into.dot(&(kin.forward(&q).translation.vector - stop)));
        }
        // Within the margin up to a fraction of a millimetre: the row holds
        // the linearised motion to the solver's 1e-6 feasibility a cycle.
        assert!(deepest <= STOP_MARGIN_M + 5e-4, "{deepest} m past the stop");
        // And it got there: within the margin, not held back far before it.
        assert!(deepest > -0.01, "stopped {deepest} m short");
    }

    fn rg_err(frame: &UnitQuaternion<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        frame.to_rotation_matrix().into_inner().transpose() * v
    }

    #[test]
    fn an_exogenous_joint_moves_exactly_as_measured() {
        let (mut qp, kin) = qp();
        let q = ready();
        let mut goal = q;
        goal[1] += 0.2;
        let target = kin.forward(&goal);
        let mut exo = [None; 7];
        exo[2] = Some(0.0);
        exo[4] = Some(-0.004);
        let x = qp.solve(
            &kin,
            &QpIkTask {
                q: &q,
                target: &target,
                grasp_frame: &target.rotation,
                posture: Some(&q),
                previous: &JointVector::zeros(),
                exogenous: &exo,
                held_free_axes: None,
                posture_override: None,
                approach_stop: None,
            },
        );
        assert!(qp.info().solved);
        assert!(x[2].abs() <= 1e-6, "{x}");
        assert!((x[4] + 0.004).abs() <= 1e-6, "{x}");
    }

    #[test]
    fn a_joint_at_its_limit_is_not_pushed_past_it() {
        let (mut qp, kin) = qp();
        let mut q = ready();
        q[3] = qp.upper[3];
        // A target that pulls joint 4 further up.
        let mut goal = q;
        goal[3] += 0.3;
        let target = kin.forward(&goal);
        let x = qp.solve(
            &kin,
            &QpIkTask {
                q: &q,
                target: &target,
                grasp_frame: &target.rotation,
                posture: Some(&q),
                previous: &JointVector::zeros(),
                exogenous: &[None; 7],
                held_free_axes: None,
                posture_override: None,
                approach_stop: None,
            },
        );
        assert!(x[3] <= 1e-9, "{x}");
    }

    #[test]
    fn refuses_a_share_outside_its_range() {
        let task = TaskConfig::shipped().unwrap();
        let mut cfg = crate::controller::IkBaselineConfig::shipped()
            .unwrap()
            .ik_qp;
        cfg.velocity_share = 1.5;
        let err = DifferentialIkQp::new(
            cfg,
            &task.arm_motion_limits().unwrap(),
            &task.limits.cartesian,
            0.01,
        )
        .err()
        .expect("refused");
        assert!(err.to_string().contains("velocity_share"), "{err}");
    }
}
