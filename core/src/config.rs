//! The drawer task declared as data: [`TaskConfig`], loaded from
//! `assets/task.yaml`. Every threshold, weight, gain and timing of the task
//! lives in that file; the code reads it from here.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};
use crate::motion::{FrankaLimits, JointMotionLimits};

/// A pose in a parent frame: position in m, fixed-axis roll-pitch-yaw in rad.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseConfig {
    /// Position in m.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw in rad.
    pub rpy: [f64; 3],
}

impl PoseConfig {
    /// The pose as an isometry (rpy as in URDF: fixed-axis roll, pitch, yaw).
    pub fn isometry(&self) -> nalgebra::Isometry3<f64> {
        let [x, y, z] = self.xyz;
        let [r, p, yaw] = self.rpy;
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(x, y, z),
            nalgebra::UnitQuaternion::from_euler_angles(r, p, yaw),
        )
    }
}

/// The floor: a static box under the world origin whose top face is the
/// ground. The robot's links collide with it; the cabinet stands on it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorConfig {
    /// Height of the top face in the world, m.
    pub top_z_m: f64,
    /// Size of the box along world x, y and z (its thickness), m.
    pub size_m: [f64; 3],
}

/// Where things are and how the world behaves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    /// Robot URDF, relative to the task file's folder.
    pub robot_urdf: PathBuf,
    /// Cabinet URDF, relative to the task file's folder.
    pub cabinet_urdf: PathBuf,
    /// Pose of the robot's base link in the world.
    pub robot_base: PoseConfig,
    /// Pose of the cabinet's root link in the world.
    pub cabinet_base: PoseConfig,
    /// Gravity in m/s², world frame.
    pub gravity: [f64; 3],
    /// Sweeps over the constraints per solver iteration. Rapier solves
    /// every joint constraint (limits included) before the contacts in a
    /// sweep, so a contact has the last word; more sweeps let a finger's
    /// limit hold against a hand pressed into the bar.
    pub solver_pgs_iterations: usize,
    /// The ground the robot and the cabinet stand on.
    pub floor: FloorConfig,
    /// Pairs of robot links whose colliders may touch each other. A link
    /// named in no pair moves with its parent link and shares its pairs (the
    /// hand and fingers with `panda_link7`); every other pair of robot links
    /// never meets or always touches at a joint, and does not collide.
    pub self_collision: Vec<[String; 2]>,
    /// Contact friction coefficient (dimensionless).
    pub friction: f64,
    /// Contact restitution (dimensionless).
    pub restitution: f64,
    /// Solver iterations per physics step.
    pub solver_iterations: usize,
    /// What of the multibodies' dynamics is rebuilt at each substep
    /// (docs/benchmarks.md, session 18: the cost and the accuracy of each).
    pub multibody_dynamics_update: MultibodyDynamicsUpdate,
    /// rapier's contact prediction distance, m: contacts are generated this
    /// far ahead of touching (for stability), but only touching ones count
    /// as a grasp (`robot.grasp_contact_distance_m`).
    pub contact_prediction_m: f64,
    /// Penetration a contact may keep without the solver pushing it apart,
    /// m (rapier's `normalized_allowed_linear_error`, whose default is
    /// 0.005): beyond it the contact is corrected. The honest-physics
    /// refusals (links folded into each other, a hand driven into the
    /// floor) bound what it may be.
    #[serde(default = "default_contact_allowed_penetration_m")]
    pub contact_allowed_penetration_m: f64,
}

/// rapier's default allowed penetration, m.
fn default_contact_allowed_penetration_m() -> f64 {
    0.005
}

/// What of the arm's and the drawer's dynamics rapier rebuilds at each of a
/// physics step's substeps (`scene.solver_iterations`); rapier's
/// `MultibodyDynamicsUpdate`. Poses, velocities and the free accelerations
/// (gravity, Coriolis forces) move at every substep whatever the choice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MultibodyDynamicsUpdate {
    /// The mass matrix and its factorisations at every substep: rapier's
    /// default.
    EverySubstep,
    /// The mass matrix and its factorisations once per physics step, as
    /// MuJoCo builds its mass matrix once per time step.
    MassMatrixOncePerStep,
}

impl MultibodyDynamicsUpdate {
    /// rapier's name of the same choice.
    pub fn to_rapier(self) -> rapier3d::dynamics::MultibodyDynamicsUpdate {
        use rapier3d::dynamics::MultibodyDynamicsUpdate as R;
        match self {
            Self::EverySubstep => R::EverySubstep,
            Self::MassMatrixOncePerStep => R::MassMatrixOncePerStep,
        }
    }
}

/// Timing of the task.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingConfig {
    /// Physics step in s.
    pub physics_dt_s: f64,
    /// Physics steps per control step.
    pub decimation: u32,
    /// Control steps per episode.
    pub episode_steps: u32,
}

impl TimingConfig {
    /// Control period in s.
    pub fn control_dt_s(&self) -> f64 {
        self.physics_dt_s * self.decimation as f64
    }
}

/// The robot's joints, frames and reset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// The seven arm joints, in order.
    pub arm_joints: [String; 7],
    /// The two finger joints (left, right).
    pub finger_joints: [String; 2],
    /// The robot's root link.
    pub base_link: String,
    /// The hand link.
    pub hand_link: String,
    /// The tool centre point link.
    pub tcp_link: String,
    /// Left finger link (it moves along the hand's +y).
    pub left_finger_link: String,
    /// Right finger link.
    pub right_finger_link: String,
    /// Offset of the robot grasp point from the fingers' midpoint, in the hand frame, m.
    pub grasp_offset_in_hand: [f64; 3],
    /// Default joint positions (7 arm in rad, 2 fingers in m).
    pub default_pose: [f64; 9],
    /// Half-width of the uniform reset noise on the arm joints, rad.
    pub reset_noise_rad: f64,
    /// A finger pad counts as holding the handle bar only when its contact
    /// normal force is at least this, N.
    pub grasp_min_pad_force_n: f64,
    /// A contact point counts as touching only within this distance (positive
    /// = a gap, as rapier's predictive contacts have), m.
    pub grasp_contact_distance_m: f64,
}

/// Gains of one actuator group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmActuatorConfig {
    /// Stiffness in N·m/rad.
    pub stiffness: f64,
    /// Damping in N·m·s/rad.
    pub damping: f64,
    /// Effort limit per joint in N·m.
    pub effort: [f64; 7],
}

/// Gains of the finger actuators.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerActuatorConfig {
    /// Stiffness in N/m.
    pub stiffness: f64,
    /// Damping in N·s/m.
    pub damping: f64,
    /// Effort limit in N (per finger; the lower of this and the URDF's
    /// limit applies).
    pub effort: f64,
    /// Speed limit of each finger in m/s, where lower than the URDF's
    /// (absent: the URDF's alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
}

/// The simulated drives.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// Arm joints.
    pub arm: ArmActuatorConfig,
    /// Fingers.
    pub fingers: FingerActuatorConfig,
    /// Reflected rotor inertia of each arm joint, kg·m².
    pub arm_armature: f64,
    /// Reflected rotor inertia of each finger, kg.
    pub finger_armature: f64,
    /// A brake holds with this multiple of the joint's effort limit.
    pub brake_effort_factor: f64,
    /// Stiffness of a brake's hold, N·m/rad.
    pub brake_stiffness: f64,
    /// Damping of a brake's hold, N·m·s/rad.
    pub brake_damping: f64,
}

/// How the simulated Franka takes its joint position commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandFilter {
    /// libfranka's `limitRate` at the physics rate (the default): the
    /// commanded signal stays within the velocity, acceleration and jerk limits.
    LimitRate,
    /// The command as sent: a signal beyond a motion generator's limits is a reflex.
    None,
}

/// How a control step's target becomes the command of each physics step
/// within it (the command filter then takes that command).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandInterpolation {
    /// The new target at once, held through the control step: a staircase
    /// at the control rate (what an absent key means, for older task files).
    #[default]
    Hold,
    /// From the last control step's target to the new one in equal parts
    /// over the control step's physics steps (a first-order hold), as a
    /// 1 kHz motion generator follows a slower command stream.
    Linear,
}

/// The robot's motion limits and command interface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionConfig {
    /// The limits file (`FrankaLimits`), relative to the task file's folder.
    pub limits: PathBuf,
    /// The command filter.
    pub command_filter: CommandFilter,
    /// How a control step's target is spread over its physics steps.
    #[serde(default)]
    pub command_interpolation: CommandInterpolation,
    /// Share of each velocity and acceleration limit the filter commands
    /// (after libfranka's margin): headroom for the simulated joint
    /// controller's tracking error, so that what moves stays within the
    /// limits when the command does. In (0, 1].
    pub command_limit_share: f64,
}

/// The drawer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrawerConfig {
    /// The drawer's prismatic joint in the cabinet URDF.
    pub joint: String,
    /// The drawer's link.
    pub link: String,
    /// The handle bar's link (its colliders are what the fingers must hold).
    pub handle_link: String,
    /// Drawer grasp point in the drawer link's frame, m.
    pub grasp_offset: [f64; 3],
    /// Closing spring toward 0 m, N/m.
    pub closing_stiffness: f64,
    /// Damping of the closing drive, N·s/m (added to the URDF runner damping).
    pub closing_damping: f64,
}

/// The observation's scales.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationConfig {
    /// Joint velocities are multiplied by this.
    pub velocity_scale: f64,
    /// Every observation value is clamped to ±clip.
    pub clip: f64,
}

/// The action mapping.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionConfig {
    /// Actions are clamped to ±clip.
    pub clip: f64,
    /// target += speed_scale · dt · a · action_scale.
    pub action_scale: f64,
    /// Speed scale of the arm joints.
    pub arm_speed_scale: f64,
    /// Speed scale of the fingers.
    pub finger_speed_scale: f64,
}

/// A bonus for opening the drawer past a threshold.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenBonus {
    /// Threshold in m.
    pub above_m: f64,
    /// A fixed bonus.
    #[serde(default)]
    pub value: f64,
    /// A bonus of this multiple of the handle reward.
    #[serde(default)]
    pub handle_factor: f64,
}

/// Which reward to train with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardVariant {
    /// The paper's reward.
    Paper,
    /// Opening pays only while grasping: the paper's reach terms, pre-grasp
    /// finger shaping, a grasp bonus, the paper's open terms times the grasp
    /// indicator, and an end-effector speed penalty (see `task::reward`).
    Grasp,
}

/// Reward weights and thresholds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    /// Which reward.
    pub variant: RewardVariant,
    /// Weight of the distance term.
    pub dist_weight: f64,
    /// Weight of the rotation term.
    pub rot_weight: f64,
    /// Weight of the open term.
    pub open_weight: f64,
    /// Radius within which the distance reward doubles, m.
    pub dist_bonus_radius_m: f64,
    /// First opening bonus.
    pub open_bonus_1: OpenBonus,
    /// Second opening bonus.
    pub open_bonus_2: OpenBonus,
    /// Third opening bonus.
    pub open_bonus_3: OpenBonus,
    /// `grasp` variant: reward per step while both fingers hold the handle.
    pub grasp_weight: f64,
    /// `grasp` variant: end-effector speed above which the penalty starts, m/s.
    pub ee_speed_comfort_mps: f64,
    /// `grasp` variant: penalty per m/s above the comfort speed.
    pub ee_speed_penalty: f64,
    /// `grasp` variant: distance between the grasp points within which
    /// closing the straddling fingers is rewarded, m (0: no pre-grasp shaping).
    #[serde(default)]
    pub pregrasp_radius_m: f64,
    /// `grasp` variant: weight of the finger-closure reward near the handle.
    #[serde(default)]
    pub closure_weight: f64,
    /// `grasp` variant: weight of the open-fingers reward away from the handle.
    #[serde(default)]
    pub open_fingers_weight: f64,
    /// `grasp` variant: weight of the sharp reach term `1 − tanh(d / reach_scale_m)`
    /// (the paper's `1/(1+d²)` is flat at the centimetre scale of a grasp).
    #[serde(default)]
    pub reach_weight: f64,
    /// `grasp` variant: length scale of the sharp reach term, m.
    #[serde(default = "default_reach_scale_m")]
    pub reach_scale_m: f64,
    /// `grasp` variant: weight of the straddle term (left finger above and right
    /// finger below the bar, times the sharp reach term).
    #[serde(default)]
    pub straddle_weight: f64,
    /// `grasp` variant: reward per m/s of drawer opening speed while grasping.
    #[serde(default)]
    pub grasped_pull_weight: f64,
    /// `grasp` variant: penalty per m/s of drawer opening speed while not grasping
    /// (hooking the bar and yanking costs).
    #[serde(default)]
    pub ungrasped_pull_penalty: f64,
    /// `grasp` variant: finger opening counted as fully open, m.
    #[serde(default = "default_finger_open_m")]
    pub finger_open_m: f64,
}

fn default_finger_open_m() -> f64 {
    0.04
}

fn default_reach_scale_m() -> f64 {
    0.05
}

/// When the task is solved.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuccessConfig {
    /// Success when the drawer is open more than this, m.
    pub drawer_open_m: f64,
}

/// The whole task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// Scene.
    pub scene: SceneConfig,
    /// Timing.
    pub timing: TimingConfig,
    /// Robot.
    pub robot: RobotConfig,
    /// Drives.
    pub actuators: ActuatorConfig,
    /// Motion limits and the command filter.
    pub motion: MotionConfig,
    /// Drawer.
    pub drawer: DrawerConfig,
    /// Observation.
    pub observation: ObservationConfig,
    /// Action.
    pub action: ActionConfig,
    /// Reward.
    pub reward: RewardConfig,
    /// Success.
    pub success: SuccessConfig,
    /// The limits loaded from `motion.limits` (part of the task version).
    #[serde(skip_deserializing, default)]
    pub limits: FrankaLimits,
    /// Folder the URDF paths are relative to (the task file's folder).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Physics changes of a perturbed world ([`crate::perturb`]); none in a task file.
    #[serde(skip)]
    pub world_changes: crate::perturb::WorldChanges,
    /// Whether this is a perturbed world ([`crate::perturb::Perturbation::apply`]):
    /// it then has no task version.
    #[serde(skip)]
    pub perturbed: bool,
}

impl TaskConfig {
    /// Loads a task file; URDF paths are resolved relative to its folder.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| CoreError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut cfg: TaskConfig =
            serde_yaml::from_str(&text).map_err(|e| CoreError::yaml(path, &e))?;
        cfg.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let in_task = |e: CoreError| CoreError::InvalidValue {
            field: format!("{}: motion.limits", path.display()),
            value: cfg.motion.limits.display().to_string(),
            reason: e.to_string(),
        };
        cfg.limits =
            FrankaLimits::from_file(&cfg.base_dir.join(&cfg.motion.limits)).map_err(in_task)?;
        cfg.arm_motion_limits().map_err(in_task)?;
        cfg.validate(path)?;
        Ok(cfg)
    }

    /// The shipped task, `assets/task.yaml`.
    pub fn shipped() -> Result<Self> {
        Self::from_file(&crate::assets::asset("task.yaml"))
    }

    /// The robot URDF's path.
    pub fn robot_urdf_path(&self) -> PathBuf {
        self.base_dir.join(&self.scene.robot_urdf)
    }

    /// The cabinet URDF's path.
    pub fn cabinet_urdf_path(&self) -> PathBuf {
        self.base_dir.join(&self.scene.cabinet_urdf)
    }

    /// All nine actuated joint names: 7 arm then 2 fingers.
    pub fn joint_names(&self) -> [&str; 9] {
        let r = &self.robot;
        [
            &r.arm_joints[0],
            &r.arm_joints[1],
            &r.arm_joints[2],
            &r.arm_joints[3],
            &r.arm_joints[4],
            &r.arm_joints[5],
            &r.arm_joints[6],
            &r.finger_joints[0],
            &r.finger_joints[1],
        ]
    }

    /// The motion limits of the seven arm joints, in arm order.
    pub fn arm_motion_limits(&self) -> Result<[JointMotionLimits; 7]> {
        let names: Vec<&str> = self.robot.arm_joints.iter().map(String::as_str).collect();
        let v = self
            .limits
            .for_joints(&names, &self.base_dir.join(&self.motion.limits))?;
        Ok(v.try_into().expect("seven arm joints"))
    }

    fn validate(&self, path: &Path) -> Result<()> {
        let bad = |field: &str, value: f64, reason: &str| CoreError::InvalidValue {
            field: format!("{}: {field}", path.display()),
            value: value.to_string(),
            reason: reason.into(),
        };
        let t = &self.timing;
        if !(t.physics_dt_s > 0.0 && t.physics_dt_s.is_finite()) {
            return Err(bad("timing.physics_dt_s", t.physics_dt_s, "must be > 0"));
        }
        if t.decimation == 0 {
            return Err(bad("timing.decimation", 0.0, "must be ≥ 1"));
        }
        if t.episode_steps == 0 {
            return Err(bad("timing.episode_steps", 0.0, "must be ≥ 1"));
        }
        if self.observation.clip.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(bad(
                "observation.clip",
                self.observation.clip,
                "must be > 0",
            ));
        }
        if self.action.clip.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(bad("action.clip", self.action.clip, "must be > 0"));
        }
        if self.success.drawer_open_m.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(bad(
                "success.drawer_open_m",
                self.success.drawer_open_m,
                "must be > 0",
            ));
        }
        let share = self.motion.command_limit_share;
        if !(share > 0.0 && share <= 1.0) {
            return Err(bad(
                "motion.command_limit_share",
                share,
                "must be in (0, 1]",
            ));
        }
        let r = &self.robot;
        if !(r.grasp_min_pad_force_n >= 0.0 && r.grasp_contact_distance_m >= 0.0) {
            return Err(bad(
                "robot.grasp_min_pad_force_n / grasp_contact_distance_m",
                r.grasp_min_pad_force_n,
                "must be ≥ 0",
            ));
        }
        let slop = self.scene.contact_allowed_penetration_m;
        if !(slop.is_finite() && slop >= 0.0) {
            return Err(bad(
                "scene.contact_allowed_penetration_m",
                slop,
                "must be finite and ≥ 0",
            ));
        }
        if self.scene.contact_prediction_m.is_nan() || self.scene.contact_prediction_m < 0.0 {
            return Err(bad(
                "scene.contact_prediction_m",
                self.scene.contact_prediction_m,
                "must be ≥ 0",
            ));
        }
        if let Some(v) = self.actuators.fingers.max_speed {
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad("actuators.fingers.max_speed", v, "must be > 0"));
            }
        }
        if self.robot.default_pose.iter().any(|v| !v.is_finite()) {
            return Err(bad("robot.default_pose", f64::NAN, "must be finite"));
        }
        let f = &self.scene.floor;
        if !f.top_z_m.is_finite() {
            return Err(bad("scene.floor.top_z_m", f.top_z_m, "must be finite"));
        }
        if let Some(&v) = f.size_m.iter().find(|v| !(**v > 0.0 && v.is_finite())) {
            return Err(bad("scene.floor.size_m", v, "must be > 0"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_task_loads_with_the_authors_timing() {
        let cfg = TaskConfig::shipped().unwrap();
        assert_eq!(cfg.timing.decimation, 2);
        assert_eq!(cfg.timing.episode_steps, 500);
        assert!((cfg.timing.control_dt_s() - 1.0 / 60.0).abs() < 1e-12);
        assert!(cfg.robot_urdf_path().exists());
        assert!(cfg.cabinet_urdf_path().exists());
    }

    /// The Franka Hand's datasheet figures (docs/franka_limits.md): 70 N
    /// continuous grasp force per finger, 50 mm/s per finger; in the scene
    /// the lower of these and the URDF's limits.
    #[test]
    fn fingers_have_the_franka_hand_datasheet_limits() {
        let cfg = TaskConfig::shipped().unwrap();
        assert_eq!(cfg.actuators.fingers.effort, 70.0);
        assert_eq!(cfg.actuators.fingers.max_speed, Some(0.05));
        let scene = crate::physics::PandaScene::new(&cfg).unwrap();
        let limits = scene.joint_limits();
        for l in &limits[7..] {
            assert_eq!(l.max_effort, 70.0);
            assert_eq!(l.max_velocity, 0.05);
            assert_eq!((l.lower, l.upper), (0.0, 0.04));
        }
        // The arm keeps the URDF's speed limits.
        assert_eq!(limits[0].max_velocity, 2.175);
    }

    /// Where a test writes a variant of the shipped task file (`dir`, under
    /// the temp folder, with the limits file it names beside it), and the
    /// shipped file's text.
    fn shipped_task_copy(dir: &str) -> (std::path::PathBuf, String) {
        let dir = std::env::temp_dir().join(dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(
            crate::assets::asset("franka_limits.yaml"),
            dir.join("franka_limits.yaml"),
        )
        .unwrap();
        let text = std::fs::read_to_string(crate::assets::asset("task.yaml")).unwrap();
        (dir.join("task.yaml"), text)
    }

    #[test]
    fn finger_speed_limit_must_be_positive() {
        let (path, text) = shipped_task_copy("ftc_cfg_test_finger_speed");
        let bad = text.replace("max_speed: 0.05", "max_speed: 0.0");
        assert_ne!(bad, text);
        std::fs::write(&path, bad).unwrap();
        let e = TaskConfig::from_file(&path).unwrap_err().to_string();
        assert!(e.contains("actuators.fingers.max_speed"), "{e}");
        // Absent: the URDF's limit alone (older task files have no such key).
        let old = text.replace(", max_speed: 0.05", "");
        std::fs::write(&path, old).unwrap();
        let cfg = TaskConfig::from_file(&path).unwrap();
        assert_eq!(cfg.actuators.fingers.max_speed, None);
    }

    #[test]
    fn a_negative_allowed_penetration_is_refused_and_an_absent_one_is_rapiers_default() {
        let (path, text) = shipped_task_copy("ftc_cfg_test_allowed_penetration");
        let shipped = "contact_allowed_penetration_m: 0.001";
        assert!(text.contains(shipped));
        std::fs::write(
            &path,
            text.replace(shipped, "contact_allowed_penetration_m: -0.001"),
        )
        .unwrap();
        let e = TaskConfig::from_file(&path).unwrap_err().to_string();
        assert!(e.contains("scene.contact_allowed_penetration_m"), "{e}");
        // Absent (task files written before the key): rapier's 5 mm.
        std::fs::write(&path, text.replace(shipped, "")).unwrap();
        let cfg = TaskConfig::from_file(&path).unwrap();
        assert_eq!(cfg.scene.contact_allowed_penetration_m, 0.005);
    }

    #[test]
    fn unknown_field_names_file_and_line() {
        let dir = std::env::temp_dir().join("ftc_cfg_test");
        std::fs::create_dir_all(&dir).unwrap();
        let text = std::fs::read_to_string(crate::assets::asset("task.yaml")).unwrap();
        let bad = text.replace("decimation: 2", "decimation: 2\n  decimations: 3");
        let p = dir.join("bad_task.yaml");
        std::fs::write(&p, bad).unwrap();
        let err = TaskConfig::from_file(&p).unwrap_err().to_string();
        assert!(err.contains("bad_task.yaml:"), "{err}");
        assert!(err.contains("decimations"), "{err}");
    }
}
