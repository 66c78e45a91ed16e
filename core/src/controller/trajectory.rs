//! The three-pose drawer trajectory p_i → p_d (grasp) → p_p (pull), timed.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::config::TaskConfig;
use crate::error::{CoreError, Result};
use crate::urdf;

use super::IkBaselineConfig;

/// The phase of the drawer trajectory at a given time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// From the start pose to the pre-grasp pose, fingers opening.
    ToPregrasp,
    /// Straight in to the handle.
    Approach,
    /// Fingers closing on the handle.
    Close,
    /// Pulling the drawer out.
    Pull,
    /// Holding the end pose.
    Hold,
}

/// The timed TCP path in the robot's base frame.
#[derive(Clone, Debug)]
pub struct DrawerTrajectory {
    start: Isometry3<f64>,
    pregrasp: Isometry3<f64>,
    grasp: Isometry3<f64>,
    pulled: Isometry3<f64>,
    t: [f64; 4],
    finger_open: f64,
    finger_closed: f64,
}

impl DrawerTrajectory {
    /// The path for the scene of `cfg`: the handle's position comes from the
    /// cabinet URDF and the scene poses; `start` is the TCP's start pose.
    pub fn new(cfg: &TaskConfig, ik: &IkBaselineConfig, start: Isometry3<f64>) -> Result<Self> {
        Ok(Self::with_handle(cfg, ik, start, drawer_grasp_world(cfg)?))
    }

    /// [`DrawerTrajectory::new`] with the drawer grasp point
    /// ([`drawer_grasp_world`], world frame, m) already known: no file read,
    /// no allocation (a controller's reset on the control thread).
    pub fn with_handle(
        cfg: &TaskConfig,
        ik: &IkBaselineConfig,
        start: Isometry3<f64>,
        handle_world: Vector3<f64>,
    ) -> Self {
        let base = cfg.scene.robot_base.isometry();
        let cabinet = cfg.scene.cabinet_base.isometry();
        let handle = base.inverse_transform_point(&handle_world.into());
        // Gripper forward (z) into the cabinet (cabinet −x), fingers closing
        // along the world vertical (y up), x completing the frame.
        let z = base.inverse_transform_vector(&(cabinet.rotation * -Vector3::x()));
        let y = base.inverse_transform_vector(&Vector3::z());
        let x = y.cross(&z);
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[x, y, z]),
        ));
        let grasp = Isometry3::from_parts(Translation3::from(handle.coords), rot);
        let back = |d: f64| Isometry3::from_parts(Translation3::from(handle.coords - z * d), rot);
        let t1 = ik.to_pregrasp_s;
        let t2 = t1 + ik.approach_s;
        let t3 = t2 + ik.close_s;
        let t4 = t3 + ik.pull_s;
        Self {
            start,
            pregrasp: back(ik.pregrasp_back_m),
            grasp,
            pulled: back(ik.pull_m),
            t: [t1, t2, t3, t4],
            finger_open: ik.finger_open_m,
            finger_closed: ik.finger_closed_m,
        }
    }

    /// The phase at time `t` (s).
    pub fn phase(&self, t: f64) -> Phase {
        match t {
            t if t < self.t[0] => Phase::ToPregrasp,
            t if t < self.t[1] => Phase::Approach,
            t if t < self.t[2] => Phase::Close,
            t if t < self.t[3] => Phase::Pull,
            _ => Phase::Hold,
        }
    }

    /// Desired TCP pose (base frame) and finger opening (m) at time `t` (s).
    pub fn sample(&self, t: f64) -> (Isometry3<f64>, f64) {
        let s = |a: f64, b: f64| smooth(((t - a) / (b - a)).clamp(0.0, 1.0));
        match self.phase(t) {
            Phase::ToPregrasp => (
                self.start.lerp_slerp(&self.pregrasp, s(0.0, self.t[0])),
                self.finger_open,
            ),
            Phase::Approach => (
                self.pregrasp
                    .lerp_slerp(&self.grasp, s(self.t[0], self.t[1])),
                self.finger_open,
            ),
            Phase::Close => {
                let f = self.finger_open
                    + (self.finger_closed - self.finger_open) * s(self.t[1], self.t[2]);
                (self.grasp, f)
            }
            Phase::Pull => (
                self.grasp.lerp_slerp(&self.pulled, s(self.t[2], self.t[3])),
                self.finger_closed,
            ),
            Phase::Hold => (self.pulled, self.finger_closed),
        }
    }

    /// The three poses of the paper, adapted: (p_i, p_d, p_p).
    pub fn key_poses(&self) -> (Isometry3<f64>, Isometry3<f64>, Isometry3<f64>) {
        (self.start, self.grasp, self.pulled)
    }
}

/// Smoothstep: zero speed at both ends of a segment.
fn smooth(x: f64) -> f64 {
    x * x * (3.0 - 2.0 * x)
}

/// The drawer grasp point of the closed drawer, in the world frame, m.
pub fn drawer_grasp_world(cfg: &TaskConfig) -> Result<Vector3<f64>> {
    let path = cfg.cabinet_urdf_path();
    let robot = urdf::load(&path)?;
    let joint = robot
        .joints
        .iter()
        .find(|j| j.name == cfg.drawer.joint)
        .ok_or_else(|| CoreError::Urdf {
            path: path.clone(),
            message: format!("no joint {:?}", cfg.drawer.joint),
        })?;
    let origin = urdf::pose_to_isometry(&joint.origin);
    let p = cfg.scene.cabinet_base.isometry()
        * origin
        * nalgebra::Point3::from(Vector3::from(cfg.drawer.grasp_offset));
    Ok(p.coords)
}
