//! The orientation error used by the Jacobian tests and the IK: the rotation
//! logarithm, computed with `atan2` so it stays exact near the identity.

use nalgebra::{UnitQuaternion, Vector3};

/// The rotation vector (axis × angle, rad, angle in [0, π]) of `r`:
/// the ω with `exp([ω]×) = r`.
///
/// Uses θ = 2·atan2(‖v‖, w) on the quaternion (w, v), which keeps full
/// relative precision for tiny angles (an `acos(w)` loses half the digits).
pub fn rotation_log(r: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = r.quaternion();
    let (mut w, mut v) = (q.w, q.imag());
    if w < 0.0 {
        w = -w;
        v = -v;
    }
    let s = v.norm();
    if s < 1e-300 {
        return v * 2.0;
    }
    let theta = 2.0 * s.atan2(w);
    v * (theta / s)
}

/// The orientation error (rad) from `current` to `target`, as a rotation
/// vector in the base frame: log(target · current⁻¹). Its time derivative is
/// −ω (the tip's angular velocity) to first order, so it pairs with the
/// angular rows of the geometric Jacobian.
pub fn orientation_error(
    target: &UnitQuaternion<f64>,
    current: &UnitQuaternion<f64>,
) -> Vector3<f64> {
    rotation_log(&(target * current.inverse()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pitfall pinned: `UnitQuaternion::scaled_axis` takes the angle from
    /// `acos(w)`, which near the identity resolves angles only to ~3e-8 rad
    /// (angles below that come out as 0), so a central-difference Jacobian
    /// check with a 1e-6 rad step would see angular errors far above its
    /// 1e-6 tolerance. The atan2 form must keep full relative precision.
    #[test]
    fn rotation_log_precise_near_identity() {
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        for &angle in &[1e-12, 1e-9, 1e-7, 1e-6, 1e-3] {
            let r = UnitQuaternion::from_scaled_axis(axis * angle);
            let w = rotation_log(&r);
            assert!((w - axis * angle).norm() <= 1e-14 * angle, "{angle}: {w}");
        }
    }

    #[test]
    fn rotation_log_inverts_exp_up_to_pi() {
        let axis = Vector3::new(-0.2, 0.9, 0.4).normalize();
        for i in 0..=100 {
            let angle = std::f64::consts::PI * i as f64 / 100.0 * 0.999_999;
            let r = UnitQuaternion::from_scaled_axis(axis * angle);
            assert!((rotation_log(&r) - axis * angle).norm() < 1e-12);
            // The quaternion's sign does not matter.
            let flipped = UnitQuaternion::new_unchecked(-r.into_inner());
            assert!((rotation_log(&flipped) - axis * angle).norm() < 1e-12);
        }
    }

    #[test]
    fn orientation_error_rotates_current_onto_target() {
        let a = UnitQuaternion::from_euler_angles(0.3, -1.0, 2.0);
        let b = UnitQuaternion::from_euler_angles(-0.7, 0.2, 0.5);
        let e = orientation_error(&b, &a);
        let back = UnitQuaternion::from_scaled_axis(e) * a;
        assert!(back.angle_to(&b) < 1e-12);
    }
}
