//! The Jacobian pseudo-inverse IK baseline in its three modes.

use std::path::Path;

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::TaskConfig;
use crate::error::{CoreError, Result};
use crate::kinematics::{ArmKinematics, IkParams, JointVector};
use crate::physics::NUM_JOINTS;

use super::{
    search_grasp, Controller, ControllerInput, DifferentialIkQp, DrawerTrajectory, FaultDetector,
    FrozenJointRule, GraspGoal, GraspPlan, IkQpConfig, Phase, QpIkTask, MAX_FROZEN_AVERAGE_STEPS,
    MAX_FROZEN_WINDOW_STEPS,
};

/// How far a failed joint may move from the angle a reach plan was made
/// with before the QP modes plan again, rad (a stuck drive still travelling
/// to its value; a limp joint sagging).
const REPLAN_DRIFT_RAD: f64 = 0.05;
/// The posture task's weight (per rad) and gain while the QP modes follow a
/// planned joint-space reach to the pre-grasp: the hand's pose target is the
/// same path's, so the two tasks agree and the posture picks the IK branch.
const REACH_POSTURE: (f64, f64) = (0.3, 1.0);
/// How near the measured hand must be to the pre-grasp and to the grasp
/// (m, across the bar and along the approach; along the bar within the
/// grasp set) before the QP modes' trajectory moves on.
const PREGRASP_GATE_M: f64 = 0.01;
const GRASP_GATE_M: f64 = 0.005;
/// The longest the QP modes wait at those gates in one episode, s.
const GATE_MAX_WAIT_S: f64 = 1.0;

/// Control steps a joint must work, after its last failure, before the QP
/// modes move it again (1 s at 60 Hz).
const FAILED_HOLD_STEPS: u32 = 60;
/// Speed below which a failed joint counts as at rest, rad/s: the QP
/// fault-aware modes plan their reach only then.
const FAILED_SETTLED_RAD_S: f64 = 0.2;
/// Trajectory restarts a QP fault-aware mode may make in one episode.
const MAX_REACH_RESTARTS: u32 = 3;
/// How far off the bar (m, beyond the grasp set's slack along it) the
/// measured hand may be while the fingers close, or in a pull that has not
/// moved the drawer, before the reach restarts.
const CLOSE_OFF_BAR_M: f64 = 0.02;
/// Drawer opening (m) below which the bar is taken to be where the
/// trajectory planned it (the off-bar restart in the pull).
const SHUT_DRAWER_M: f64 = 0.01;
/// Seed of the reach planner's IK restarts: plans are deterministic.
const REACH_PLAN_SEED: u64 = 0x5eed;
/// Gain of the failed joints' angle estimate on the measured angle, per
/// control cycle (the rest follows the measured velocity): noise on the
/// measured angle reaches the estimate at √(g/(2−g)) ≈ 0.23 of its σ.
const FAILED_ANGLE_GAIN: f64 = 0.1;

/// The grasp frame's orientation (base frame): x along the bar.
fn grasp_frame_of(traj: &DrawerTrajectory) -> nalgebra::UnitQuaternion<f64> {
    traj.key_poses().1.rotation
}

/// A QP fault-aware mode's plan around its failed joints: a grasp the usable
/// joints reach and pull from ([`search_grasp`]), and the joint-space path
/// to its pre-grasp, from where the arm was when planned.
#[derive(Clone, Copy, Debug)]
struct ReachPlan {
    /// The joints usable when planned.
    usable: [bool; 7],
    /// The arm when planned (rad; failed joints as measured).
    from: JointVector,
    /// When it was planned, s.
    from_s: f64,
    /// The grasp and its pre-grasp.
    grasp: GraspPlan,
    /// The pre-grasp configuration (rad).
    pregrasp: JointVector,
}

/// Settings of the IK baseline (`assets/controllers/ik_baseline.yaml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkBaselineConfig {
    /// Pre-grasp point distance in front of the handle, m.
    pub pregrasp_back_m: f64,
    /// How far the hand pulls the drawer, m.
    pub pull_m: f64,
    /// Duration of the move to the pre-grasp pose, s.
    pub to_pregrasp_s: f64,
    /// Duration of the approach to the handle, s.
    pub approach_s: f64,
    /// Duration of the finger closing, s.
    pub close_s: f64,
    /// Duration of the pull, s.
    pub pull_s: f64,
    /// Finger opening while approaching, m.
    pub finger_open_m: f64,
    /// Finger target when closed on the handle, m.
    pub finger_closed_m: f64,
    /// Step of the paper's IK iteration (dimensionless).
    pub plan_step: f64,
    /// Tolerance of the paper's IK iteration (m and rad).
    pub plan_tolerance: f64,
    /// Iteration cap per planned waypoint.
    pub plan_max_iterations: usize,
    /// Damping λ of the closed-loop DLS step (m).
    pub closed_loop_damping: f64,
    /// Tracking error beyond which a joint is suspect, rad.
    pub detect_threshold_rad: f64,
    /// Consecutive suspect steps before a joint is declared failed.
    pub detect_window_steps: u32,
    /// The most joints declared failed in one episode.
    pub detect_max_failed: u32,
    /// Declares a joint that does not move while commanded to at once
    /// ([`FrozenJointRule`]); absent: only the tracking-error window.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detect_frozen: Option<FrozenJointRule>,
    /// The QP IK modes' settings.
    pub ik_qp: IkQpConfig,
}

impl IkBaselineConfig {
    /// Loads the settings from a YAML file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| CoreError::Io {
            path: path.into(),
            source,
        })?;
        let cfg: Self = serde_yaml::from_str(&text).map_err(|e| CoreError::yaml(path, &e))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Refuses detector settings that would silently switch detection off:
    /// a window of no steps, or no joint ever allowed to be declared failed;
    /// and a frozen-joint rule outside its ranges.
    pub fn validate(&self) -> Result<()> {
        let refuse = |field: &str, value: u32, reason: &str| CoreError::InvalidValue {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        };
        if self.detect_window_steps == 0 {
            return Err(refuse(
                "detect_window_steps",
                0,
                "expected at least 1 control step",
            ));
        }
        if !(1..=7).contains(&self.detect_max_failed) {
            return Err(refuse(
                "detect_max_failed",
                self.detect_max_failed,
                "expected 1 to 7 arm joints",
            ));
        }
        if let Some(rule) = &self.detect_frozen {
            if !(1..=MAX_FROZEN_WINDOW_STEPS).contains(&rule.window_steps) {
                return Err(refuse(
                    "detect_frozen.window_steps",
                    rule.window_steps,
                    &format!("expected 1 to {MAX_FROZEN_WINDOW_STEPS} control steps"),
                ));
            }
            if !(1..=MAX_FROZEN_AVERAGE_STEPS).contains(&rule.average_steps) {
                return Err(refuse(
                    "detect_frozen.average_steps",
                    rule.average_steps,
                    &format!("expected 1 to {MAX_FROZEN_AVERAGE_STEPS} samples"),
                ));
            }
            let bad = |field: &str, value: f64, reason: &str| CoreError::InvalidValue {
                field: field.into(),
                value: value.to_string(),
                reason: reason.into(),
            };
            if !(rule.min_command_rad.is_finite() && rule.min_command_rad > 0.0) {
                return Err(bad(
                    "detect_frozen.min_command_rad",
                    rule.min_command_rad,
                    "expected a positive angle (rad)",
                ));
            }
            if !(0.0..1.0).contains(&rule.max_motion_share) {
                return Err(bad(
                    "detect_frozen.max_motion_share",
                    rule.max_motion_share,
                    "expected a share in [0, 1)",
                ));
            }
        }
        Ok(())
    }

    /// The shipped settings.
    pub fn shipped() -> Result<Self> {
        Self::from_file(&crate::assets::asset("controllers/ik_baseline.yaml"))
    }
}

/// Which IK controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum IkMode {
    /// The paper's method: the joint trajectory is solved once with the
    /// nominal model, then played open loop.
    Planned,
    /// Resolved-rate control from the measured joints every cycle.
    ClosedLoop,
    /// Closed loop; detects a failed joint from commanded vs measured motion
    /// and drops its Jacobian column.
    FaultAware,
    /// Closed loop with the failed joints read from `/diagnostics`: an
    /// analysis yardstick, not a controller a robot would have.
    FaultAwareOracle,
    /// QP differential IK ([`DifferentialIkQp`]) on a smooth joint
    /// reference, blind to faults.
    Qp,
    /// QP differential IK on a smooth reference; a failed joint, detected as
    /// `ik-fault-aware` does, becomes exogenous (moved as measured).
    QpFaultAware,
    /// QP differential IK with the failed joints read from `/diagnostics`:
    /// the report's yardstick, not a controller a robot would have.
    QpFaultAwareOracle,
}

impl IkMode {
    /// The CLI/ROS name of the mode.
    pub const fn name(self) -> &'static str {
        match self {
            IkMode::Planned => "ik",
            IkMode::ClosedLoop => "ik-closed-loop",
            IkMode::FaultAware => "ik-fault-aware",
            IkMode::FaultAwareOracle => "ik-fault-aware-oracle",
            IkMode::Qp => "ik-qp",
            IkMode::QpFaultAware => "ik-qp-fault-aware",
            IkMode::QpFaultAwareOracle => "ik-qp-fault-aware-oracle",
        }
    }

    /// Every mode, in the order the CLI lists them.
    pub const ALL: [IkMode; 7] = [
        IkMode::Planned,
        IkMode::ClosedLoop,
        IkMode::FaultAware,
        IkMode::FaultAwareOracle,
        IkMode::Qp,
        IkMode::QpFaultAware,
        IkMode::QpFaultAwareOracle,
    ];

    /// The names of [`ALL`](Self::ALL), in that order: what the CLI's
    /// `--controller` and the `ik_baseline` node's `mode` parameter accept.
    pub const NAMES: [&'static str; 7] = {
        let mut names = [""; 7];
        let mut i = 0;
        while i < names.len() {
            names[i] = Self::ALL[i].name();
            i += 1;
        }
        names
    };

    /// Whether the mode reads the true fault state (an analysis yardstick).
    pub const fn is_oracle(self) -> bool {
        matches!(self, IkMode::FaultAwareOracle | IkMode::QpFaultAwareOracle)
    }

    /// Whether the mode runs its own fault detector.
    pub fn detects_faults(self) -> bool {
        matches!(self, IkMode::FaultAware | IkMode::QpFaultAware)
    }

    /// Whether the mode is one of the QP modes.
    pub fn is_qp(self) -> bool {
        matches!(
            self,
            IkMode::Qp | IkMode::QpFaultAware | IkMode::QpFaultAwareOracle
        )
    }

    /// The names of every mode, comma separated (for messages).
    pub fn names() -> String {
        Self::NAMES.join(", ")
    }

    /// Parses a CLI/ROS name.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| CoreError::InvalidValue {
                field: "IK mode".into(),
                value: name.into(),
                reason: format!("expected one of {}", Self::names()),
            })
    }
}

/// The IK baseline controller.
pub struct IkBaseline {
    mode: IkMode,
    cfg: IkBaselineConfig,
    task: std::sync::Arc<TaskConfig>,
    kin: ArmKinematics,
    /// The closed drawer's grasp point, world frame, m (read once: a reset
    /// on the control thread reads no file).
    handle_world: nalgebra::Vector3<f64>,
    trajectory: Option<DrawerTrajectory>,
    plan: Vec<[f64; NUM_JOINTS]>,
    detector: FaultDetector,
    /// The fault-aware modes' joint reference (rad).
    reference: Option<JointVector>,
    max_velocity: [f64; 7],
    dt: f64,
    /// The QP modes' solver, posture target and last displacement (rad).
    qp: Option<DifferentialIkQp>,
    posture: JointVector,
    previous_step: JointVector,
    held_free_axes: Option<[f64; 2]>,
    /// The QP fault-aware modes' reach around the failed joints, once planned.
    reach: Option<ReachPlan>,
    /// The failed set and the arm (rad) of the last reach search.
    reach_attempt: Option<([bool; 7], JointVector)>,
    /// The failed set and the arm (rad) of the last search that found no
    /// grasp, kept while a failed joint moves (unlike `reach_attempt`).
    no_grasp: Option<([bool; 7], JointVector)>,
    /// Grasp-set searches run this episode.
    grasp_searches: u32,
    /// Episode time at which the trajectory's clock started, s (moved on by
    /// a reach restart).
    trajectory_start_s: f64,
    /// Reach restarts this episode.
    reach_restarts: u32,
    /// Time the trajectory's clock has waited at its gates this episode, s.
    gate_waited_s: f64,
    /// The QP modes' last control step with each joint failed.
    last_failed_step: [Option<u32>; 7],
    /// Each failed joint's angle estimate (rad) and the velocity it was
    /// measured with (rad/s), while it is failed (QP fault-aware modes).
    failed_angle: [Option<(f64, f64)>; 7],
}

impl IkBaseline {
    /// A controller of `mode` for the task `task`.
    pub fn new(
        mode: IkMode,
        cfg: IkBaselineConfig,
        task: std::sync::Arc<TaskConfig>,
    ) -> Result<Self> {
        let robot = crate::urdf::load(&task.robot_urdf_path())?;
        let kin = ArmKinematics::from_urdf(&robot, &task.robot.base_link, &task.robot.tcp_link)?;
        let max_velocity = std::array::from_fn(|i| kin.limits()[i].max_velocity);
        let handle_world = super::trajectory::drawer_grasp_world(&task)?;
        let qp = if mode.is_qp() {
            Some(DifferentialIkQp::new(
                cfg.ik_qp.clone(),
                &task.arm_motion_limits()?,
                &task.limits.cartesian,
                task.timing.control_dt_s(),
            )?)
        } else {
            None
        };
        Ok(Self {
            qp,
            posture: JointVector::zeros(),
            held_free_axes: None,
            reach: None,
            reach_attempt: None,
            no_grasp: None,
            grasp_searches: 0,
            trajectory_start_s: 0.0,
            reach_restarts: 0,
            gate_waited_s: 0.0,
            last_failed_step: [None; 7],
            failed_angle: [None; 7],
            previous_step: JointVector::zeros(),
            max_velocity,
            detector: FaultDetector::new(
                cfg.detect_threshold_rad,
                cfg.detect_window_steps,
                cfg.detect_max_failed,
            )
            .with_frozen_rule(cfg.detect_frozen),
            dt: task.timing.control_dt_s(),
            mode,
            cfg,
            task,
            kin,
            handle_world,
            trajectory: None,
            plan: Vec::new(),
            reference: None,
        })
    }

    /// The mode.
    pub fn mode(&self) -> IkMode {
        self.mode
    }

    /// The planned trajectory, once reset.
    pub fn trajectory(&self) -> Option<&DrawerTrajectory> {
        self.trajectory.as_ref()
    }

    /// The `ik` mode's planned joint targets, one row per control step.
    pub fn plan(&self) -> &[[f64; NUM_JOINTS]] {
        &self.plan
    }

    /// How many grasp-set searches (tens of IK solves each) the QP
    /// fault-aware modes have run this episode.
    pub fn grasp_searches(&self) -> u32 {
        self.grasp_searches
    }

    /// The QP modes' solver (its last solve's info and failure count).
    pub fn qp(&self) -> Option<&DifferentialIkQp> {
        self.qp.as_ref()
    }

    /// The fault detector's verdicts.
    pub fn detector(&self) -> &FaultDetector {
        &self.detector
    }

    /// The arm's kinematics.
    pub fn kinematics(&self) -> &ArmKinematics {
        &self.kin
    }

    /// The paper's offline plan: each control step's waypoint solved with
    /// the nominal model from the previous solution (step 0.01, tol 1e-4).
    fn make_plan(&mut self, start: &JointVector) {
        let traj = self.trajectory.as_ref().expect("trajectory");
        let params = IkParams {
            step: self.cfg.plan_step,
            damping: 0.0,
            adaptive_damping: false,
            position_tolerance_m: self.cfg.plan_tolerance,
            orientation_tolerance_rad: self.cfg.plan_tolerance,
            max_iterations: self.cfg.plan_max_iterations,
            random_restarts: false,
            timeout: None,
            ..IkParams::default()
        };
        self.plan.clear();
        let mut q = *start;
        for k in 0..=self.task.timing.episode_steps {
            let (pose, fingers) = traj.sample((k + 1) as f64 * self.dt);
            q = self.kin.solve(&q, &pose, &params).q;
            let mut row = [fingers; NUM_JOINTS];
            row[..7].copy_from_slice(q.as_slice());
            self.plan.push(row);
        }
    }

    fn closed_loop(
        &self,
        q: &JointVector,
        target: &Isometry3<f64>,
        usable: &[bool; 7],
    ) -> JointVector {
        let params = IkParams {
            step: 1.0,
            damping: self.cfg.closed_loop_damping,
            adaptive_damping: false,
            ..IkParams::default()
        };
        // Two DLS iterations per cycle: enough to land on the path each step.
        let q1 = self.kin.ik_step_masked(q, target, &params, usable);
        self.kin.ik_step_masked(&q1, target, &params, usable)
    }
}

impl IkBaseline {
    /// The joints the controller may move: all but the failed ones, as
    /// detected, or as read from `/diagnostics` by an oracle mode.
    fn usable(&self, input: &ControllerInput) -> [bool; 7] {
        if self.mode.is_oracle() {
            input
                .oracle_faults
                .map(|f| f.map(|x| !x))
                .unwrap_or([true; 7])
        } else {
            self.detector.failed().map(|f| !f)
        }
    }

    /// One cycle of a QP mode: each step starts from the controller's own
    /// smooth joint reference (the limits hold on what it commands); in the
    /// fault-aware modes a failed joint is taken where it is, moving as
    /// measured. `ik-qp` never declares a joint failed.
    fn update_qp(
        &mut self,
        input: &ControllerInput,
        measured: &[f64; 7],
        out: &mut [f64; NUM_JOINTS],
    ) {
        let q_m = JointVector::from_column_slice(measured);
        let reference = *self.reference.get_or_insert(q_m);
        if self.mode.detects_faults() {
            let mut cmd = [0.0; 7];
            cmd.copy_from_slice(reference.as_slice());
            self.detector.update(input.step, &cmd, measured);
        }
        let mut usable = if self.mode == IkMode::Qp {
            [true; 7]
        } else {
            self.usable(input)
        };
        // A joint that failed stays failed for the QP until it has worked
        // for a while: an intermittent drive (the authors' pattern flickers
        // step by step near its switches) would otherwise flip the plan, and
        // the arm's branch, every cycle. The detector's verdicts already last.
        for (ok, last) in usable.iter_mut().zip(&mut self.last_failed_step) {
            if !*ok {
                *last = Some(input.step);
            } else if last.is_some_and(|s| input.step.saturating_sub(s) < FAILED_HOLD_STEPS) {
                *ok = false;
            }
        }
        // A failed joint is taken where it is. At rest, where its measured
        // angle and velocity say, filtered, because the QP moves the other
        // joints to make up for every bit of it: noise of σ 0.005 rad on the
        // measured angle of a stuck panda_joint3 shook the hand by
        // millimetres each cycle while it squeezed the bar, past the 40 N
        // reflex threshold (84 % strict on `permanent`). Moving (a stuck
        // drive travelling), as measured: the filter's lag there cost two
        // `fault_mid_motion` episodes of the oracle.
        let mut base = reference;
        for i in 0..7 {
            self.failed_angle[i] = (!usable[i]).then(|| {
                let v = input.velocity[i];
                let settled = v.abs() <= FAILED_SETTLED_RAD_S;
                let filtered = self.failed_angle[i].filter(|_| settled);
                let angle = filtered.map_or(measured[i], |(angle, v_last)| {
                    let predicted = angle + 0.5 * (v + v_last) * self.dt;
                    predicted + FAILED_ANGLE_GAIN * (measured[i] - predicted)
                });
                (angle, v)
            });
            if let Some((angle, _)) = self.failed_angle[i] {
                base[i] = angle;
            }
        }
        let exogenous: [Option<f64>; 7] =
            std::array::from_fn(|i| (!usable[i]).then(|| input.velocity[i] * self.dt));
        // The posture keeps a failed joint's angle as the arm's new rest:
        // once the joint recovers, nothing drags it back to its start angle
        // under load.
        for i in 0..7 {
            if !usable[i] {
                self.posture[i] = base[i];
            }
        }
        // The trajectory's own clock: restarted when a fault before the
        // grasp made the arm plan a new reach.
        let mut t = input.time_s + self.dt - self.trajectory_start_s;
        let reaching = self
            .trajectory
            .as_ref()
            .is_some_and(|tr| match tr.phase(t) {
                Phase::ToPregrasp | Phase::Approach => true,
                // A fault while the fingers close can throw the hand off the bar
                // (a stuck drive travelling to its value): they would close on
                // air, and the pull drag nothing. Reach again from where the
                // hand is, as during the reach; in the pull too, while the
                // drawer is still shut (the detector may name the joint only
                // then), so the bar is where the trajectory put it.
                Phase::Close | Phase::Pull => {
                    usable.iter().any(|u| !u)
                        && input.drawer_position < SHUT_DRAWER_M
                        && self.hand_off_bar(tr, &q_m) > CLOSE_OFF_BAR_M
                }
                _ => false,
            });
        let failed_moving =
            (0..7).any(|i| !usable[i] && input.velocity[i].abs() > FAILED_SETTLED_RAD_S);
        if self.mode != IkMode::Qp
            && reaching
            && self.update_reach(&usable, &base, failed_moving, t - self.dt)
        {
            t = self.dt;
        }
        let Some(traj) = self.trajectory.as_ref() else {
            out.copy_from_slice(input.position);
            return;
        };
        // The clock waits at the pre-grasp and at the grasp until the
        // measured hand is there: a hand that lags its reference (a reach
        // restarted late, joints catching up) must not close its fingers,
        // or start the approach, early.
        let gates = [
            (self.cfg.to_pregrasp_s, PREGRASP_GATE_M),
            (self.cfg.to_pregrasp_s + self.cfg.approach_s, GRASP_GATE_M),
        ];
        for (gate_s, tolerance) in gates {
            if t > gate_s && t - self.dt <= gate_s && self.gate_waited_s < GATE_MAX_WAIT_S {
                let (at, _) = traj.sample(gate_s);
                let hand = self.kin.forward(&JointVector::from_column_slice(measured));
                let rgt = grasp_frame_of(traj)
                    .to_rotation_matrix()
                    .into_inner()
                    .transpose();
                let e = rgt * (hand.translation.vector - at.translation.vector);
                let along = super::differential_ik_qp::dead_band(e.x, self.cfg.ik_qp.bar_slack_m);
                if (along * along + e.y * e.y + e.z * e.z).sqrt() > tolerance {
                    self.trajectory_start_s += self.dt;
                    self.gate_waited_s += self.dt;
                    t -= self.dt;
                }
            }
        }
        let phase = traj.phase(t);
        // Holding the bar (closing on it, pulling): the free axes stay where
        // the grasp took them.
        let holding = matches!(phase, Phase::Close | Phase::Pull | Phase::Hold);
        let (mut target, fingers) = traj.sample(t);
        let grasp_frame = grasp_frame_of(traj);
        let grasp_point = traj.key_poses().1.translation.vector;
        out[7] = fingers;
        out[8] = fingers;
        let mut posture_override = None;
        if let Some(reach) = self.reach.filter(|r| r.usable == usable) {
            if phase == Phase::ToPregrasp {
                // The planned branch, in joint space: the hand's target is
                // where that path puts it.
                let span = (self.cfg.to_pregrasp_s - reach.from_s).max(self.dt);
                let x = ((t - reach.from_s) / span).clamp(0.0, 1.0);
                let s = x * x * (3.0 - 2.0 * x);
                let mut path = reach.from + (reach.pregrasp - reach.from) * s;
                for i in 0..7 {
                    if !usable[i] {
                        path[i] = base[i];
                    }
                }
                self.posture = path;
                target = self.kin.forward(&path);
                posture_override = Some(REACH_POSTURE);
            } else {
                self.posture = reach.grasp.grasp;
                for i in 0..7 {
                    if !usable[i] {
                        self.posture[i] = base[i];
                    }
                }
            }
        }
        if !holding {
            self.held_free_axes = None;
        } else if self.held_free_axes.is_none() {
            self.held_free_axes = Some(DifferentialIkQp::free_axes_error(
                &self.kin,
                &base,
                &target,
                &grasp_frame,
            ));
        }
        let qp = self.qp.as_mut().expect("a QP mode has its QP");
        let x = qp.solve(
            &self.kin,
            &QpIkTask {
                q: &base,
                target: &target,
                grasp_frame: &grasp_frame,
                posture: Some(&self.posture),
                previous: &self.previous_step,
                exogenous: &exogenous,
                held_free_axes: self.held_free_axes,
                posture_override,
                approach_stop: Some((grasp_point, grasp_frame * Vector3::z())),
            },
        );
        self.previous_step = x;
        let next = base + x;
        for i in 0..7 {
            // A failed joint is not fought: it is commanded where it is.
            out[i] = if usable[i] { next[i] } else { base[i] };
        }
        self.reference = Some(next);
    }
}

/// Whether a failed joint (not `usable`) is more than [`REPLAN_DRIFT_RAD`]
/// from where `from` held it, with the arm at `q` (rad).
fn failed_drifted(usable: &[bool; 7], from: &JointVector, q: &JointVector) -> bool {
    (0..7).any(|i| !usable[i] && (from[i] - q[i]).abs() > REPLAN_DRIFT_RAD)
}

impl IkBaseline {
    /// Plans the reach around the failed joints (QP fault-aware modes, before
    /// the grasp): when the failed set changes, or a failed joint has moved
    /// [`REPLAN_DRIFT_RAD`] from where the plan held it. Each plan is one
    /// grasp-set search (tens of IK solves): an event at a fault, not a
    /// per-cycle cost. Without a grasp to pull from, no plan: the QP follows
    /// the Cartesian path as before.
    ///
    /// While a failed joint still moves faster than [`FAILED_SETTLED_RAD_S`]
    /// (`failed_moving`), nothing is planned and the trajectory restarts
    /// every cycle from the hand: it holds where it is. A plan for a new set
    /// of failed joints restarts the trajectory from where the hand is then
    /// (at most [`MAX_REACH_RESTARTS`] times an episode): a fault during the
    /// reach throws the hand off a path that runs on the clock. Returns
    /// whether it restarted.
    fn update_reach(
        &mut self,
        usable: &[bool; 7],
        base: &JointVector,
        failed_moving: bool,
        time_s: f64,
    ) -> bool {
        if usable.iter().all(|u| *u) {
            self.reach = None;
            self.reach_attempt = None;
            return false;
        }
        if failed_moving {
            // A stuck drive still travelling (or a joint still sagging)
            // moves the hand whatever the others do: hold where the hand is,
            // and plan once the failed joint has come to rest.
            self.reach = None;
            self.reach_attempt = None;
            self.restart_trajectory(base, time_s);
            return true;
        }
        // Against the last attempt, found or not: a search that found no
        // grasp is not repeated every cycle.
        let new_failures = self.reach_attempt.is_none_or(|(mask, _)| mask != *usable);
        let drifted = self
            .reach_attempt
            .is_some_and(|(_, from)| failed_drifted(usable, &from, base));
        if !(new_failures || drifted) {
            return false;
        }
        self.reach_attempt = Some((*usable, *base));
        let restart = new_failures && time_s > 0.0 && self.reach_restarts < MAX_REACH_RESTARTS;
        let mut from_s = time_s;
        if restart {
            self.reach_restarts += 1;
            from_s = 0.0;
            self.restart_trajectory(base, time_s);
        }
        let Some(traj) = self.trajectory.as_ref() else {
            return restart;
        };
        // Whether a grasp exists is a question of where the failed joints
        // are held, so a search that found none is not run again until they
        // have drifted: a limp wrist that sags and settles by turns (it
        // clears `reach_attempt` each time it moves) repeated a fruitless
        // 30 ms search every other cycle, 34 times an episode.
        if self
            .no_grasp
            .is_some_and(|(mask, at)| mask == *usable && !failed_drifted(usable, &at, base))
        {
            self.reach = None;
            return restart;
        }
        let (_, grasp, pulled) = traj.key_poses();
        self.grasp_searches += 1;
        let search = search_grasp(
            &self.kin,
            &self.cfg.ik_qp,
            base,
            usable,
            &GraspGoal {
                grasp: &grasp,
                pull: pulled.translation.vector - grasp.translation.vector,
                pregrasp_back_m: self.cfg.pregrasp_back_m,
            },
            REACH_PLAN_SEED,
        );
        if search.plan.is_none() {
            self.no_grasp = Some((*usable, *base));
        }
        self.reach = search.plan.and_then(|g| {
            g.pregrasp.map(|pregrasp| ReachPlan {
                usable: *usable,
                from: *base,
                from_s,
                grasp: g,
                pregrasp,
            })
        });
        restart
    }

    /// How far (m) the hand at `q` (rad) is from the grasp set of `traj`'s
    /// bar: its distance from the bar's axis, or along it beyond the grasp
    /// set's slack, whichever is larger.
    fn hand_off_bar(&self, traj: &DrawerTrajectory, q: &JointVector) -> f64 {
        let (_, grasp, _) = traj.key_poses();
        let rel = grasp.inverse_transform_point(&self.kin.forward(q).translation.vector.into());
        let along = rel.x.abs() - self.cfg.ik_qp.bar_slack_m;
        rel.coords.yz().norm().max(along)
    }

    /// Starts the drawer trajectory again from the hand at `base` (rad),
    /// `time_s` (s) into the current one: no file read, no allocation.
    fn restart_trajectory(&mut self, base: &JointVector, time_s: f64) {
        self.trajectory_start_s += time_s;
        self.trajectory = Some(DrawerTrajectory::with_handle(
            &self.task,
            &self.cfg,
            self.kin.forward(base),
            self.handle_world,
        ));
    }
}

impl Controller for IkBaseline {
    fn name(&self) -> &str {
        self.mode.name()
    }

    fn reset(&mut self, start: &[f64; NUM_JOINTS]) {
        let q0 = JointVector::from_column_slice(&start[..7]);
        let start_pose = self.kin.forward(&q0);
        self.trajectory = Some(DrawerTrajectory::with_handle(
            &self.task,
            &self.cfg,
            start_pose,
            self.handle_world,
        ));
        self.detector.reset();
        self.reference = None;
        self.posture = q0;
        self.held_free_axes = None;
        self.reach = None;
        self.reach_attempt = None;
        self.no_grasp = None;
        self.grasp_searches = 0;
        self.trajectory_start_s = 0.0;
        self.reach_restarts = 0;
        self.gate_waited_s = 0.0;
        self.last_failed_step = [None; 7];
        self.failed_angle = [None; 7];
        self.previous_step = JointVector::zeros();
        if self.mode == IkMode::Planned && self.trajectory.is_some() {
            self.make_plan(&q0);
        }
    }

    fn update(&mut self, input: &ControllerInput, out: &mut [f64; NUM_JOINTS]) {
        let Some(traj) = &self.trajectory else {
            out.copy_from_slice(input.position);
            return;
        };
        if self.mode == IkMode::Planned {
            let k = (input.step as usize).min(self.plan.len().saturating_sub(1));
            out.copy_from_slice(&self.plan[k]);
            return;
        }
        let mut measured = [0.0; 7];
        measured.copy_from_slice(&input.position[..7]);
        if self.mode.is_qp() {
            self.update_qp(input, &measured, out);
            return;
        }
        let (pose, fingers) = traj.sample(input.time_s + self.dt);
        let q_m = JointVector::from_column_slice(&measured);
        out[7] = fingers;
        out[8] = fingers;
        if self.mode == IkMode::ClosedLoop {
            // Resolved rate from the measured joints, never faster than a joint can move.
            let q_next = self.closed_loop(&q_m, &pose, &[true; 7]);
            for i in 0..7 {
                let max_step = self.max_velocity[i] * self.dt;
                out[i] = measured[i] + (q_next[i] - measured[i]).clamp(-max_step, max_step);
            }
            return;
        }
        // Fault-aware: a smooth joint reference re-solved each cycle from the
        // previous reference, with every failed joint taken where it really
        // is, so the healthy joints compensate for it.
        let reference = *self.reference.get_or_insert(q_m);
        if self.mode.detects_faults() {
            let mut cmd = [0.0; 7];
            cmd.copy_from_slice(reference.as_slice());
            self.detector.update(input.step, &cmd, &measured);
        }
        let usable = self.usable(input);
        let mut base = reference;
        for i in 0..7 {
            if !usable[i] {
                base[i] = measured[i];
            }
        }
        let q_next = self.closed_loop(&base, &pose, &usable);
        let mut next = base;
        for i in 0..7 {
            // Half the joint's speed limit: a reference a healthy joint can follow closely.
            let max_step = 0.5 * self.max_velocity[i] * self.dt;
            next[i] = base[i] + (q_next[i] - base[i]).clamp(-max_step, max_step);
            // A failed joint is not fought: it is commanded where it is.
            out[i] = if usable[i] { next[i] } else { measured[i] };
        }
        self.reference = Some(next);
    }
}
