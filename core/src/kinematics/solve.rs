//! The iterative IK solver: DLS steps until the tolerance, clamped into the
//! joint limits, with random restarts when an attempt stalls.

use std::time::Instant;

use nalgebra::Isometry3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::chain::{ArmKinematics, JointVector, DOF};
use super::ik::{task_error, IkParams};

/// The outcome of [`ArmKinematics::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    /// The configuration reached (rad), within the joint limits; when not
    /// converged, the best one seen (smallest error).
    pub q: JointVector,
    /// DLS iterations taken, all attempts together.
    pub iterations: usize,
    /// Random restarts taken.
    pub restarts: usize,
    /// Position error ‖p_target − p‖ at `q` over the counted dimensions, m.
    pub position_error_m: f64,
    /// Orientation error (rotation angle from the tip to the target) at `q`
    /// over the counted dimensions, rad.
    pub orientation_error_rad: f64,
    /// Whether both errors are within the tolerances of the parameters.
    pub converged: bool,
}

impl ArmKinematics {
    /// Solves for joint positions (rad) putting the tip at `target` (base
    /// frame, m), starting from `q0` (rad, clamped into the limits first).
    ///
    /// Iterates the DLS step of [`ArmKinematics::ik_step`] until the position
    /// and orientation errors are within `params.position_tolerance_m` and
    /// `params.orientation_tolerance_rad`, clamping into the joint limits
    /// each iteration. With `params.random_restarts`, an attempt that has
    /// run `params.restart_after` iterations or stalled (see
    /// [`IkParams::stall_ratio`]) restarts from a random configuration; the
    /// whole solve stops at `params.max_iterations` or `params.timeout`.
    pub fn solve(
        &self,
        q0: &JointVector,
        target: &Isometry3<f64>,
        params: &IkParams,
    ) -> IkSolution {
        self.solve_masked(q0, target, params, &[true; DOF])
    }

    /// [`ArmKinematics::solve`] moving only the joints marked `true` in
    /// `usable`; the others keep their values of `q0` exactly, in every
    /// attempt and in the result.
    pub fn solve_masked(
        &self,
        q0: &JointVector,
        target: &Isometry3<f64>,
        params: &IkParams,
        usable: &[bool; DOF],
    ) -> IkSolution {
        let start = params.timeout.map(|t| (Instant::now(), t));
        let mut rng: Option<ChaCha8Rng> = None;
        let mut q = self.apply_step(q0, &JointVector::zeros(), 0.0, usable);
        let mut best = (f64::INFINITY, q, f64::INFINITY, f64::INFINITY);
        let (mut iterations, mut restarts) = (0, 0);
        let mut attempt = Attempt::new();
        let mask = &params.task_mask;
        loop {
            let (pose, jac) = self.forward_and_jacobian(&q);
            let e = task_error(&pose, target, mask);
            let pe = e.fixed_rows::<3>(0).norm();
            let oe = e.fixed_rows::<3>(3).norm();
            let err2 = e.norm_squared();
            if err2 < best.0 {
                best = (err2, q, pe, oe);
            }
            if pe <= params.position_tolerance_m && oe <= params.orientation_tolerance_rad {
                return IkSolution {
                    q,
                    iterations,
                    restarts,
                    position_error_m: pe,
                    orientation_error_rad: oe,
                    converged: true,
                };
            }
            if iterations >= params.max_iterations {
                break;
            }
            if let Some((t0, budget)) = start {
                // The clock is read every 8th iteration (~25 ns a read).
                if iterations & 7 == 0 && t0.elapsed() >= budget {
                    break;
                }
            }
            if attempt.stalled(err2, params) && params.random_restarts {
                let rng = rng.get_or_insert_with(|| ChaCha8Rng::seed_from_u64(params.seed));
                let fresh = self.random_configuration(rng);
                for i in 0..DOF {
                    if usable[i] {
                        q[i] = fresh[i];
                    }
                }
                restarts += 1;
                attempt = Attempt::new();
                continue;
            }
            let dq = Self::dls_direction(&jac, &e, params, usable);
            q = self.apply_step(&q, &dq, params.step, usable);
            iterations += 1;
            attempt.iterations += 1;
        }
        IkSolution {
            q: best.1,
            iterations,
            restarts,
            position_error_m: best.2,
            orientation_error_rad: best.3,
            converged: false,
        }
    }
}

/// Progress of one attempt (from `q0` or from one random restart).
struct Attempt {
    /// Iterations taken in this attempt.
    iterations: usize,
    /// Smallest squared task error seen (m² and rad² summed).
    best: f64,
    /// `best` at the start of the current stall window.
    window_start: f64,
    /// Iteration count at which the current stall window ends.
    window_end: usize,
}

impl Attempt {
    fn new() -> Self {
        Self {
            iterations: 0,
            best: f64::INFINITY,
            window_start: f64::INFINITY,
            window_end: 0,
        }
    }

    /// Records the squared error `err2` at the start of an iteration and
    /// says whether the attempt should be given up: after
    /// `params.restart_after` iterations, or when the error norm fell by
    /// less than `params.stall_ratio` over the last `params.stall_window`
    /// iterations. Never before the attempt's first iteration.
    fn stalled(&mut self, err2: f64, params: &IkParams) -> bool {
        self.best = self.best.min(err2);
        if self.iterations == 0 {
            self.window_start = self.best;
            self.window_end = params.stall_window;
            return false;
        }
        if self.iterations >= params.restart_after {
            return true;
        }
        if params.stall_window > 0 && self.iterations >= self.window_end {
            self.window_end = self.iterations + params.stall_window;
            let stuck = self.best > params.stall_ratio * params.stall_ratio * self.window_start;
            self.window_start = self.best;
            return stuck;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::test_util::{panda, rng};
    use crate::kinematics::TaskMask;

    #[test]
    fn solve_converges_from_a_nearby_configuration() {
        let k = panda();
        let mut rng = rng(41);
        for params in [IkParams::default(), IkParams::paper()] {
            for _ in 0..20 {
                let goal = k.random_configuration(&mut rng);
                let q0 = k.clamp_to_limits(&(goal + JointVector::repeat(0.05)));
                let target = k.forward(&goal);
                let sol = k.solve(&q0, &target, &params);
                assert!(sol.converged, "{params:?}: {sol:?}");
                assert!(sol.position_error_m <= params.position_tolerance_m);
                assert!(sol.orientation_error_rad <= params.orientation_tolerance_rad);
                assert!(k.within_limits(&sol.q));
                let reached = k.forward(&sol.q);
                assert!(
                    (reached.translation.vector - target.translation.vector).norm()
                        <= params.position_tolerance_m
                );
            }
        }
    }

    #[test]
    fn solve_reaches_random_poses_from_the_mid_configuration() {
        // A small version of TRAC-IK's protocol (random reachable poses,
        // tolerance 1e-5, seed at the middle of the limits); the 10,000-pose
        // run with its timings is the `kinematics` benchmark.
        let k = panda();
        let mut rng = rng(42);
        let params = IkParams {
            timeout: None,
            max_iterations: 100_000,
            ..IkParams::default()
        };
        let q0 = k.mid_configuration();
        for _ in 0..200 {
            let target = k.forward(&k.random_configuration(&mut rng));
            let sol = k.solve(&q0, &target, &params);
            assert!(sol.converged, "{sol:?}");
        }
    }

    #[test]
    fn masked_solve_keeps_the_broken_joint() {
        let k = panda();
        let mut rng = rng(43);
        let params = IkParams {
            timeout: None,
            ..IkParams::default()
        };
        let mut usable = [true; DOF];
        usable[2] = false;
        for _ in 0..20 {
            let mut goal = k.random_configuration(&mut rng);
            goal[2] = 0.0;
            let q0 = k.clamp_to_limits(&(goal + JointVector::repeat(0.1)));
            let mut q0 = q0;
            q0[2] = 0.0;
            let sol = k.solve_masked(&q0, &k.forward(&goal), &params, &usable);
            assert_eq!(sol.q[2], 0.0);
            assert!(sol.converged, "{sol:?}");
        }
    }

    #[test]
    fn position_only_solve_ignores_orientation() {
        let k = panda();
        let mut rng = rng(44);
        let params = IkParams::default().position_only();
        assert_eq!(params.task_mask, TaskMask::POSITION);
        for _ in 0..20 {
            let goal = k.forward(&k.random_configuration(&mut rng));
            let target = Isometry3::from_parts(goal.translation, Default::default());
            let sol = k.solve(&k.mid_configuration(), &target, &params);
            assert!(sol.converged && sol.orientation_error_rad == 0.0, "{sol:?}");
        }
    }

    #[test]
    fn zero_restart_budget_still_iterates() {
        // restart_after = 0 must not restart before any step (an endless loop).
        let k = panda();
        let target = Isometry3::translation(3.0, 0.0, 0.5);
        let params = IkParams {
            restart_after: 0,
            max_iterations: 100,
            timeout: None,
            ..IkParams::default()
        };
        let sol = k.solve(&k.mid_configuration(), &target, &params);
        assert_eq!((sol.iterations, sol.restarts), (100, 99));
    }

    #[test]
    fn unreachable_target_reports_best_effort() {
        let k = panda();
        let target = Isometry3::translation(3.0, 0.0, 0.5);
        let params = IkParams {
            max_iterations: 500,
            ..IkParams::default()
        };
        let sol = k.solve(&k.mid_configuration(), &target, &params);
        assert!(!sol.converged);
        assert!(
            sol.position_error_m > 1.5 && sol.position_error_m < 3.0,
            "{sol:?}"
        );
        assert!(k.within_limits(&sol.q));
        assert!(sol.iterations <= 500);
    }
}

/// Regression: with a constant damping λ = 0.01 the solver never reached
/// 1e-5 on this pose (20,000 iterations, 1,010 restarts, best 1.4e-5 m): the
/// target's smallest singular value is 1.4e-3, so λ² = 1e-4 ≫ σ² made each
/// step remove only ~2 % of the error along that direction, every attempt
/// stalled at the same near-singular solution. The default λ = 1e-3
/// converges in ~10 iterations.
#[cfg(test)]
mod regression_damping_stalled_near_singular_pose {
    use super::*;
    use crate::kinematics::test_util::panda;

    #[test]
    fn default_damping_converges_near_singular_pose() {
        let k = panda();
        let goal = JointVector::from_column_slice(&[
            -0.823_711_132_383_803_8,
            -0.429_335_716_108_696_6,
            0.079_599_070_185_175_42,
            -0.457_277_589_342_957_04,
            -0.021_667_930_747_614_417,
            1.657_383_573_675_284_7,
            1.170_392_975_016_159_5,
        ]);
        let sigma_min = k.jacobian(&goal).svd(false, false).singular_values.min();
        assert!(sigma_min < 2e-3, "{sigma_min}");
        let params = IkParams {
            timeout: None,
            ..IkParams::default()
        };
        let sol = k.solve(&k.mid_configuration(), &k.forward(&goal), &params);
        assert!(sol.converged && sol.iterations < 50, "{sol:?}");
    }
}
