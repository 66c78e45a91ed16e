//! Gravity compensation from the URDF inertials (mass and centre of mass of
//! every link below the base, the hand and fingers included).

use nalgebra::Vector3;

use super::chain::{ArmKinematics, JointVector, DOF};

impl ArmKinematics {
    /// Joint torques (N·m) the motors must add to hold the arm still at `q`
    /// (rad) against gravity `gravity_base` (m/s², in the base frame, e.g.
    /// (0, 0, −9.81)): τ = −Σᵢ J_com,iᵀ mᵢ g, i.e. the gradient of the
    /// potential energy ([`ArmKinematics::potential_energy`]).
    ///
    /// Every link below each joint counts, chain or not (`panda_link8`, the
    /// hand, the fingers at the positions set by
    /// [`ArmKinematics::set_off_chain_position`]; the Panda's fingers move
    /// symmetrically, so their opening does not change the result).
    pub fn gravity_compensation(
        &self,
        q: &JointVector,
        gravity_base: &Vector3<f64>,
    ) -> JointVector {
        let frames = self.chain_frames(q);
        let mut tau = JointVector::zeros();
        let mut mass = 0.0;
        // Σ mᵢ cᵢ (kg·m, base frame) of the bodies below the current joint.
        let mut moment = Vector3::zeros();
        for k in (0..DOF).rev() {
            let frame = &frames[k];
            let m = self.tree.frame_mass[k + 1];
            let p = frame.translation.vector;
            mass += m;
            moment += frame.rotation * self.tree.frame_moment[k + 1] + p * m;
            let z = frame.rotation * self.axes[k].into_inner();
            // τₖ = −Σ mᵢ (zₖ × (cᵢ − pₖ))·g = −zₖ·((Σ mᵢcᵢ − M pₖ) × g)
            tau[k] = -z.dot(&(moment - p * mass).cross(gravity_base));
        }
        tau
    }

    /// Gravitational potential energy (J) at `q` (rad) under `gravity_base`
    /// (m/s², base frame) of every link below the base, relative to the base
    /// origin: V = Σᵢ mᵢ g·(−cᵢ). Its gradient is
    /// [`ArmKinematics::gravity_compensation`].
    pub fn potential_energy(&self, q: &JointVector, gravity_base: &Vector3<f64>) -> f64 {
        let frames = self.chain_frames(q);
        let mut v = -gravity_base.dot(&self.tree.frame_moment[0]);
        for (f, (&m, local)) in frames.iter().zip(
            self.tree.frame_mass[1..]
                .iter()
                .zip(&self.tree.frame_moment[1..]),
        ) {
            let moment = f.rotation * local + f.translation.vector * m;
            v -= gravity_base.dot(&moment);
        }
        v
    }

    /// Total mass (kg) of the links below the base that the chain moves
    /// (for the Panda, links 1..7, the hand and the fingers: 16.82 kg).
    pub fn moving_mass(&self) -> f64 {
        self.tree.frame_mass[1..].iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::test_util::{panda, panda_urdf_text, rng};
    use nalgebra::Point3;
    use std::path::Path;

    const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

    /// V computed independently: each URDF link's pose by name, its inertial
    /// origin and mass straight from the parsed URDF.
    fn energy_from_links(
        k: &ArmKinematics,
        robot: &urdf_rs::Robot,
        q: &JointVector,
        g: &Vector3<f64>,
    ) -> f64 {
        robot
            .links
            .iter()
            .map(|link| {
                let pose = k.link_pose(q, &link.name).unwrap();
                let com = pose * Point3::from(link.inertial.origin.xyz.0);
                link.inertial.mass.value * g.dot(&-com.coords)
            })
            .sum()
    }

    #[test]
    fn gravity_compensation_is_gradient_of_potential_energy() {
        let k = panda();
        let robot = crate::urdf::parse(&panda_urdf_text(), Path::new("panda.urdf")).unwrap();
        let mut rng = rng(21);
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for n in 0..100 {
            let q = k.random_configuration(&mut rng);
            // A tilted gravity now and then, to exercise every axis.
            let g = if n % 4 == 3 {
                Vector3::new(1.0, -2.0, -9.0)
            } else {
                G
            };
            let tau = k.gravity_compensation(&q, &g);
            let v = energy_from_links(&k, &robot, &q, &g);
            assert!((v - k.potential_energy(&q, &g)).abs() < 1e-12);
            for i in 0..DOF {
                let mut dq = JointVector::zeros();
                dq[i] = h;
                let grad = (energy_from_links(&k, &robot, &(q + dq), &g)
                    - energy_from_links(&k, &robot, &(q - dq), &g))
                    / (2.0 * h);
                worst = worst.max((tau[i] - grad).abs());
            }
        }
        assert!(worst < 1e-6, "largest deviation {worst} N·m");
    }

    #[test]
    fn gravity_compensation_has_motor_sign() {
        // Arm bent forward: joint 2 at +0.8 rad tips links 2.. toward +x, so
        // gravity pulls joint 2 further positive; the motor must push back.
        let k = panda();
        let mut q = JointVector::zeros();
        q[1] = 0.8;
        q[3] = -1.5;
        let tau = k.gravity_compensation(&q, &G);
        assert!(tau[1] < -5.0, "{tau}");
        // No gravity, no torque; upright arm, no torque on joint 1.
        assert_eq!(
            k.gravity_compensation(&q, &Vector3::zeros()),
            JointVector::zeros()
        );
        assert!(tau[0].abs() < 1e-12);
    }

    #[test]
    fn finger_opening_does_not_change_gravity() {
        let mut k = panda();
        let q = k.mid_configuration();
        let closed = k.gravity_compensation(&q, &G);
        k.set_off_chain_position("panda_finger_joint1", 0.035)
            .unwrap();
        k.set_off_chain_position("panda_finger_joint2", 0.035)
            .unwrap();
        let open = k.gravity_compensation(&q, &G);
        assert!((open - closed).amax() < 1e-12);
        assert!(
            (k.moving_mass() - 16.822_132).abs() < 1e-9,
            "{}",
            k.moving_mass()
        );
    }
}
