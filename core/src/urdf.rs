//! URDF loading shared by the kinematics and the physics, and the conversion
//! of URDF poses to `nalgebra` isometries.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::{CoreError, Result};

pub use urdf_rs::Robot;

/// Reads and parses a URDF file.
pub fn load(path: &Path) -> Result<Robot> {
    let text = std::fs::read_to_string(path).map_err(|source| CoreError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// Parses URDF text; `path` only names the source in errors.
pub fn parse(text: &str, path: &Path) -> Result<Robot> {
    urdf_rs::read_from_string(text).map_err(|e| CoreError::Urdf {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// A URDF `<origin xyz rpy>` as an isometry (rpy is fixed-axis roll, pitch, yaw).
pub fn pose_to_isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [r, p, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

/// A URDF axis as a unit vector (URDF allows non-normalised axes).
pub fn axis_to_unit(axis: &urdf_rs::Axis) -> Vector3<f64> {
    let [x, y, z] = axis.xyz.0;
    Vector3::new(x, y, z).normalize()
}
