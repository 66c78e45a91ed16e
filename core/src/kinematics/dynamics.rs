//! The arm's joint-space mass matrix M(q) from the URDF inertials, for the
//! simulated joint controller's inertial feed-forward (a Franka's joint
//! controller follows a commanded trajectory with its model's M(q)·q̈, not
//! with its gains alone).

use nalgebra::{SMatrix, Vector3};

use super::chain::{ArmKinematics, JointVector, DOF};

/// A 7×7 joint-space matrix (kg·m² for revolute joints).
pub type JointMatrix = SMatrix<f64, DOF, DOF>;

impl ArmKinematics {
    /// The mass matrix M(q) (kg·m²) at `q` (rad): the kinetic energy is
    /// ½ q̇ᵀ M q̇. Every link below each joint counts, the hand and fingers
    /// included (as rigid at their set positions). For a body with origin
    /// velocity v and angular velocity ω, first moment h = m·c about its
    /// origin and inertia I about it, T = ½ m v·v + v·(ω × h) + ½ ωᵀ I ω.
    pub fn mass_matrix(&self, q: &JointVector) -> JointMatrix {
        let frames = self.chain_frames(q);
        let axes: [Vector3<f64>; DOF] =
            std::array::from_fn(|k| frames[k].rotation * self.axes[k].into_inner());
        let mut m = JointMatrix::zeros();
        for (k, frame) in frames.iter().enumerate() {
            let mass = self.tree.frame_mass[k + 1];
            let r = frame.rotation.to_rotation_matrix().into_inner();
            let h = r * self.tree.frame_moment[k + 1];
            let inertia = r * self.tree.frame_inertia[k + 1] * r.transpose();
            let o = frame.translation.vector;
            // Joint j's contribution to the body's origin and angular velocity.
            let v: [Vector3<f64>; DOF] = std::array::from_fn(|j| {
                if j <= k {
                    axes[j].cross(&(o - frames[j].translation.vector))
                } else {
                    Vector3::zeros()
                }
            });
            for i in 0..=k {
                for j in 0..=i {
                    let (wi, wj) = (&axes[i], &axes[j]);
                    let e = mass * v[i].dot(&v[j])
                        + v[i].dot(&wj.cross(&h))
                        + v[j].dot(&wi.cross(&h))
                        + wi.dot(&(inertia * wj));
                    m[(i, j)] += e;
                    if i != j {
                        m[(j, i)] += e;
                    }
                }
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::test_util::{panda, rng};

    #[test]
    fn mass_matrix_is_symmetric_positive_definite_everywhere() {
        let kin = panda();
        let mut r = rng(3);
        for _ in 0..50 {
            let q = kin.random_configuration(&mut r);
            let m = kin.mass_matrix(&q);
            assert!((m - m.transpose()).norm() < 1e-12);
            let eig = m.symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "{eig}");
        }
    }

    /// The kinetic energy ½ q̇ᵀ M q̇ equals the sum over bodies computed from
    /// finite differences of their poses (an independent route: positions
    /// only, no Jacobians).
    #[test]
    fn kinetic_energy_matches_finite_differences_of_the_link_poses() {
        let kin = panda();
        let mut r = rng(5);
        for _ in 0..10 {
            let q = kin.random_configuration(&mut r);
            let qd = kin.random_configuration(&mut r) - kin.mid_configuration();
            let dt = 1e-6;
            let (f0, f1) = (kin.chain_frames(&q), kin.chain_frames(&(q + qd * dt)));
            let mut t = 0.0;
            for k in 0..DOF {
                let mass = kin.tree.frame_mass[k + 1];
                let r0 = f0[k].rotation.to_rotation_matrix().into_inner();
                let v = (f1[k].translation.vector - f0[k].translation.vector) / dt;
                let w =
                    crate::kinematics::rotation_log(&(f1[k].rotation * f0[k].rotation.inverse()))
                        / dt;
                let h = r0 * kin.tree.frame_moment[k + 1];
                let inertia = r0 * kin.tree.frame_inertia[k + 1] * r0.transpose();
                t += 0.5 * mass * v.dot(&v) + v.dot(&w.cross(&h)) + 0.5 * w.dot(&(inertia * w));
            }
            let expected = 0.5 * (qd.transpose() * kin.mass_matrix(&q) * qd)[(0, 0)];
            assert!(
                (t - expected).abs() <= 1e-4 * expected.abs().max(1e-3),
                "{t} vs {expected}"
            );
        }
    }
}
