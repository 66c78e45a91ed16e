//! One damped least-squares (DLS) inverse-kinematics step,
//! dθ = s · Jᵀ (J Jᵀ + λ² I)⁻¹ e, with masks for the task dimensions that
//! count and for the joints that may move.

use std::time::Duration;

use nalgebra::{Isometry3, Matrix6, Vector6};

use super::chain::{ArmKinematics, Jacobian, JointVector, DOF};
use super::rotation::orientation_error;

/// Which of the six task dimensions an IK step and the solver's tolerance
/// count: [x, y, z, rx, ry, rz] (position in m, orientation in rad).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TaskMask(pub [bool; 6]);

impl TaskMask {
    /// Full pose: position and orientation.
    pub const POSE: TaskMask = TaskMask([true; 6]);
    /// Position only (m); the target's orientation is ignored.
    pub const POSITION: TaskMask = TaskMask([true, true, true, false, false, false]);

    /// Whether any position dimension counts.
    pub fn has_position(&self) -> bool {
        self.0[..3].iter().any(|&b| b)
    }

    /// Whether any orientation dimension counts.
    pub fn has_orientation(&self) -> bool {
        self.0[3..].iter().any(|&b| b)
    }
}

impl Default for TaskMask {
    fn default() -> Self {
        Self::POSE
    }
}

/// Parameters of [`ArmKinematics::ik_step`] and [`ArmKinematics::solve`].
///
/// [`IkParams::default`] is the fast solver: full steps with adaptive
/// (Levenberg–Marquardt) damping, tolerance 1e-5 (m and rad), random
/// restarts within 5 ms — TRAC-IK's benchmark protocol.
/// [`IkParams::paper`] is the paper's controller: plain pseudo-inverse,
/// step 0.01, tolerance 1e-4, no restarts.
#[derive(Clone, Debug, PartialEq)]
pub struct IkParams {
    /// Fraction s of the DLS step applied per iteration (dimensionless,
    /// > 0). Default 1.0; the paper uses 0.01.
    pub step: f64,
    /// Constant damping λ (m, read as rad for the orientation rows) of the
    /// DLS step. 0 with `adaptive_damping` off is the plain pseudo-inverse
    /// J⁺ (through an SVD, singular values below 1e-9 dropped). Default 1e-3.
    pub damping: f64,
    /// Adds ½‖e‖² (m² / rad²) to λ² each step (Sugihara's
    /// Levenberg–Marquardt damping): long, safe steps far from the target and
    /// vanishing damping, hence fast convergence, near it. Default true.
    pub adaptive_damping: bool,
    /// Which task dimensions count, in the step and in the tolerance.
    /// Default [`TaskMask::POSE`].
    pub task_mask: TaskMask,
    /// Converged when the position error (counted dimensions) is at most
    /// this, m. Default 1e-5.
    pub position_tolerance_m: f64,
    /// Converged when the orientation error (counted dimensions) is at most
    /// this, rad. Default 1e-5.
    pub orientation_tolerance_rad: f64,
    /// Most DLS iterations of one [`ArmKinematics::solve`], all restarts
    /// together. Default 20,000.
    pub max_iterations: usize,
    /// Whether the solver restarts from a random configuration within the
    /// limits when an attempt stalls. Default true.
    pub random_restarts: bool,
    /// An attempt is abandoned for a restart after this many iterations
    /// without convergence. Default 40.
    pub restart_after: usize,
    /// An attempt is also abandoned when its error has not fallen below
    /// `stall_ratio` times its best value of `stall_window` iterations
    /// earlier (dimensionless). Default 0.5.
    pub stall_ratio: f64,
    /// Window of the stall test (iterations). Default 8.
    pub stall_window: usize,
    /// Wall-clock budget of one [`ArmKinematics::solve`]; `None` for none.
    /// Default 5 ms.
    pub timeout: Option<Duration>,
    /// Seed of the random restarts (the solver is deterministic given the
    /// seed, up to the timeout). Default 0.
    pub seed: u64,
}

impl Default for IkParams {
    fn default() -> Self {
        Self {
            step: 1.0,
            damping: 1e-3,
            adaptive_damping: true,
            task_mask: TaskMask::POSE,
            position_tolerance_m: 1e-5,
            orientation_tolerance_rad: 1e-5,
            max_iterations: 20_000,
            random_restarts: true,
            restart_after: 40,
            stall_ratio: 0.5,
            stall_window: 8,
            timeout: Some(Duration::from_millis(5)),
            seed: 0,
        }
    }
}

impl IkParams {
    /// The paper's IK: dθ = 0.01 · J⁺ e (no damping), tolerance 1e-4 (m and
    /// rad), at most 5,000 iterations, no restarts, no timeout.
    pub fn paper() -> Self {
        Self {
            step: 0.01,
            damping: 0.0,
            adaptive_damping: false,
            position_tolerance_m: 1e-4,
            orientation_tolerance_rad: 1e-4,
            max_iterations: 5_000,
            random_restarts: false,
            timeout: None,
            ..Self::default()
        }
    }

    /// These parameters with only the position counted.
    pub fn position_only(self) -> Self {
        Self {
            task_mask: TaskMask::POSITION,
            ..self
        }
    }
}

/// The task error e (counted dimensions only, others 0) from `pose` to
/// `target`: [position (m); orientation as a rotation vector (rad)].
pub(crate) fn task_error(
    pose: &Isometry3<f64>,
    target: &Isometry3<f64>,
    mask: &TaskMask,
) -> Vector6<f64> {
    let mut e = Vector6::zeros();
    if mask.has_position() {
        let dp = target.translation.vector - pose.translation.vector;
        e.fixed_rows_mut::<3>(0).copy_from(&dp);
    }
    if mask.has_orientation() {
        let dr = orientation_error(&target.rotation, &pose.rotation);
        e.fixed_rows_mut::<3>(3).copy_from(&dr);
    }
    for (ei, &on) in e.iter_mut().zip(&mask.0) {
        if !on {
            *ei = 0.0;
        }
    }
    e
}

impl ArmKinematics {
    /// The DLS direction Jᵀ (J Jᵀ + λ² I)⁻¹ e (rad, before the step size)
    /// with the columns of unusable joints and the rows of uncounted task
    /// dimensions removed from `jac`; `e` must already be masked.
    pub(crate) fn dls_direction(
        jac: &Jacobian,
        e: &Vector6<f64>,
        params: &IkParams,
        usable: &[bool; DOF],
    ) -> JointVector {
        let mut j = *jac;
        for (c, &ok) in usable.iter().enumerate() {
            if !ok {
                j.column_mut(c).fill(0.0);
            }
        }
        let mask = &params.task_mask.0;
        for (r, &on) in mask.iter().enumerate() {
            if !on {
                j.row_mut(r).fill(0.0);
            }
        }
        let mut lambda2 = params.damping * params.damping;
        if params.adaptive_damping {
            lambda2 += 0.5 * e.norm_squared();
        }
        if lambda2 > 0.0 {
            let mut a: Matrix6<f64> = j * j.transpose();
            for (i, &on) in mask.iter().enumerate() {
                a[(i, i)] += if on { lambda2 } else { 1.0 };
            }
            if let Some(chol) = a.cholesky() {
                return j.transpose() * chol.solve(e);
            }
        }
        j.svd(true, true)
            .solve(e, 1e-9)
            .unwrap_or_else(|_| JointVector::zeros())
    }

    /// `q` (rad) moved by `step` · `dq` (rad), the usable joints clamped into
    /// their limits, the others left exactly as they were.
    pub(crate) fn apply_step(
        &self,
        q: &JointVector,
        dq: &JointVector,
        step: f64,
        usable: &[bool; DOF],
    ) -> JointVector {
        let mut out = *q;
        for i in 0..DOF {
            if usable[i] {
                let l = &self.limits[i];
                out[i] = (q[i] + step * dq[i]).clamp(l.lower, l.upper);
            }
        }
        out
    }

    /// One DLS step from `q` (rad) toward the tip pose `target` (base frame,
    /// m): dθ = s · Jᵀ (J Jᵀ + λ² I)⁻¹ e with e = [p_target − p; log(R_target
    /// Rᵀ)] over the dimensions in `params.task_mask`, s = `params.step`,
    /// λ from `params.damping` and `params.adaptive_damping`. Returns the new
    /// configuration (rad), clamped into the joint limits.
    pub fn ik_step(
        &self,
        q: &JointVector,
        target: &Isometry3<f64>,
        params: &IkParams,
    ) -> JointVector {
        self.ik_step_masked(q, target, params, &[true; DOF])
    }

    /// [`ArmKinematics::ik_step`] with only the joints marked `true` in
    /// `usable` moving (a failed joint's Jacobian column is removed); the
    /// others are returned exactly as given, not even clamped.
    pub fn ik_step_masked(
        &self,
        q: &JointVector,
        target: &Isometry3<f64>,
        params: &IkParams,
        usable: &[bool; DOF],
    ) -> JointVector {
        let (pose, jac) = self.forward_and_jacobian(q);
        let e = task_error(&pose, target, &params.task_mask);
        let dq = Self::dls_direction(&jac, &e, params, usable);
        self.apply_step(q, &dq, params.step, usable)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::test_util::{panda, rng};
    use nalgebra::Translation3;

    fn pose_error(
        k: &ArmKinematics,
        q: &JointVector,
        target: &Isometry3<f64>,
        mask: &TaskMask,
    ) -> f64 {
        task_error(&k.forward(q), target, mask).norm()
    }

    #[test]
    fn ik_step_reduces_the_error() {
        let k = panda();
        let mut rng = rng(31);
        for params in [
            IkParams::default(),
            IkParams::paper(),
            IkParams::default().position_only(),
        ] {
            for _ in 0..100 {
                let q = k.random_configuration(&mut rng);
                let goal =
                    k.clamp_to_limits(&(q + JointVector::from_fn(|i, _| 0.05 * (i as f64 - 3.0))));
                let target = k.forward(&goal);
                let before = pose_error(&k, &q, &target, &params.task_mask);
                let after = pose_error(
                    &k,
                    &k.ik_step(&q, &target, &params),
                    &target,
                    &params.task_mask,
                );
                assert!(after < before, "{params:?}: {before} → {after}");
            }
        }
    }

    #[test]
    fn paper_step_moves_one_hundredth_of_the_way() {
        // With step 0.01 and no damping, one step removes ~1 % of a small error.
        let k = panda();
        let q = k.mid_configuration();
        let target = Translation3::new(0.0, 0.0, 0.001) * k.forward(&q);
        let params = IkParams::paper();
        let before = pose_error(&k, &q, &target, &TaskMask::POSE);
        let after = pose_error(
            &k,
            &k.ik_step(&q, &target, &params),
            &target,
            &TaskMask::POSE,
        );
        assert!((after / before - 0.99).abs() < 1e-3, "{}", after / before);
    }

    #[test]
    fn masked_step_never_moves_a_masked_joint() {
        let k = panda();
        let mut rng = rng(32);
        let params = IkParams::default();
        for broken in 0..DOF {
            let mut usable = [true; DOF];
            usable[broken] = false;
            for _ in 0..50 {
                let mut q = k.random_configuration(&mut rng);
                // Even outside its limits the broken joint stays put.
                if broken == 3 {
                    q[3] = 0.5;
                }
                let target = k.forward(&k.random_configuration(&mut rng));
                let next = k.ik_step_masked(&q, &target, &params, &usable);
                assert_eq!(next[broken].to_bits(), q[broken].to_bits());
                assert!(next != q);
            }
        }
    }

    #[test]
    fn position_only_step_ignores_orientation() {
        let k = panda();
        let q = k.mid_configuration();
        let here = k.forward(&q);
        let turned = Isometry3::from_parts(
            here.translation,
            here.rotation * nalgebra::UnitQuaternion::from_euler_angles(1.0, 0.0, 0.0),
        );
        let params = IkParams::default().position_only();
        assert_eq!(k.ik_step(&q, &turned, &params), q);
    }

    #[test]
    fn pure_pseudo_inverse_survives_rank_loss() {
        // Two joints removed: J is 6×5 effectively, J Jᵀ singular; the SVD
        // path must still give a finite step that reduces the error.
        let k = panda();
        let q = k.mid_configuration();
        let target = Translation3::new(0.02, -0.01, 0.03) * k.forward(&q);
        let mut usable = [true; DOF];
        usable[2] = false;
        usable[4] = false;
        let params = IkParams {
            step: 1.0,
            ..IkParams::paper()
        };
        let next = k.ik_step_masked(&q, &target, &params, &usable);
        assert!(next.iter().all(|v| v.is_finite()));
        assert!(
            pose_error(&k, &next, &target, &TaskMask::POSE)
                < pose_error(&k, &q, &target, &TaskMask::POSE)
        );
    }
}
