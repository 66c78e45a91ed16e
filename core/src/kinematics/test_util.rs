//! Helpers shared by the kinematics tests: the Panda, seeded randomness,
//! and the Craig modified-DH reference of docs/facts.md §3.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{ArmKinematics, JointVector};

/// The Panda of `assets/panda.urdf`, base `panda_link0`, tip `panda_hand_tcp`.
pub fn panda() -> ArmKinematics {
    ArmKinematics::panda().expect("assets/panda.urdf loads")
}

/// The text of `assets/panda.urdf`.
pub fn panda_urdf_text() -> String {
    std::fs::read_to_string(crate::assets::asset("panda.urdf")).expect("panda.urdf readable")
}

/// A reproducible generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// The flange (`panda_link8`) pose from the Franka modified-DH (Craig) table:
/// Tᵢ = RotX(αᵢ) · TransX(aᵢ) · RotZ(θᵢ) · TransZ(dᵢ), θᵢ = qᵢ, then the
/// flange row (a 0, d 0.107 m, α 0, θ 0).
pub fn panda_flange_from_dh(q: &JointVector) -> Isometry3<f64> {
    use std::f64::consts::FRAC_PI_2;
    let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088, 0.0];
    let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0, 0.107];
    let alpha = [
        0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, 0.0,
    ];
    let mut t = Isometry3::identity();
    for i in 0..8 {
        let theta = if i < 7 { q[i] } else { 0.0 };
        t = t
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha[i])
            * Translation3::new(a[i], 0.0, 0.0)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta)
            * Translation3::new(0.0, 0.0, d[i]);
    }
    t
}
