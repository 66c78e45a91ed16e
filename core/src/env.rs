//! [`DrawerEnv`]: one simulated Panda with its nine joint drivers in front of
//! the cabinet, running the drawer task. The nodes, the evaluation and the
//! trainer all step this one type.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{CommandFilter, CommandInterpolation, TaskConfig};
use crate::controller::{ControllerInput, ResidualBase};
use crate::driver::{
    Actuation, DriveGains, DriverHealth, JointDriver, JointLimits, JointMeasurement,
    SimulatedDriver, StepContext,
};
use crate::error::{CoreError, Result};
use crate::fault::{
    derive_seed, privileged_features, FaultRandomization, FaultyDriver, JointFault, Scenario,
    PRIVILEGED_FEATURES,
};
use crate::motion::{MotionMonitor, RateLimiter, Reflex, ARM_JOINTS};
use crate::physics::{ContactReport, PandaScene, SceneState, NUM_JOINTS};
use crate::task::{
    apply_action, compute_reward, ActionInterface, EpisodeStats, ObservationHistory,
    ObservationModel, RewardTerms, TaskFrames, ACTION_DIM, OBS_DIM,
};

/// A joint whose fault has ended is the fault's until it is back within this
/// distance of its command (rad): a stuck or locked joint released far from
/// where it was commanded races back, and that motion is the fault's.
const FAULT_CATCH_UP_RAD: f64 = 0.02;

/// A joint driver of the simulated arm: a healthy drive that faults can wrap.
pub type PandaDriver = FaultyDriver<SimulatedDriver>;

/// Which faults a reset puts on the arm.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum FaultPlan {
    /// No faults.
    #[default]
    None,
    /// The faults of a scenario, every episode.
    Scenario(Scenario),
    /// A fault drawn per episode (training).
    Random(FaultRandomization),
}

/// The outcome of one control step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResult {
    /// The reward terms and their weighted total.
    pub reward: RewardTerms,
    /// The episode is over (success, time-out or a physics failure).
    pub done: bool,
    /// The drawer is open past the success threshold.
    pub success: bool,
    /// The episode ran out of time.
    pub timeout: bool,
    /// The physics produced a non-finite state (the episode is void).
    pub failed: bool,
    /// Both fingers hold the handle bar from either side.
    pub grasping: bool,
    /// Joint targets that had to be clamped into the joints' limits this step.
    pub clamped_targets: u32,
    /// The reflex that stopped the arm (this step or earlier): the episode is over.
    pub reflex: Option<Reflex>,
}

/// One physics step as the simulator saw it (`ftc episode --trace-rate physics`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhysicsSample {
    /// Simulated time at the end of the physics step, s.
    pub time_s: f64,
    /// Joint positions after the step: 7 rad, 2 m.
    pub position: [f64; NUM_JOINTS],
    /// The commanded signal of the step (after the command filter): 7 rad, 2 m.
    pub command: [f64; NUM_JOINTS],
    /// The contacts after the step.
    pub contacts: ContactReport,
    /// The grasp held after the step.
    pub grasping: bool,
    /// The drawer's opening, m.
    pub drawer_position: f64,
    /// A reflex has stopped the arm.
    pub reflex: bool,
    /// Arm joints in fault motion (fault active, or released and not yet
    /// back at the command): exempt from the reflex checks.
    pub fault_motion: [bool; ARM_JOINTS],
}

/// One environment of the drawer task.
pub struct DrawerEnv {
    cfg: Arc<TaskConfig>,
    scene: PandaScene,
    observer: ObservationModel,
    drivers: [PandaDriver; NUM_JOINTS],
    limits: [JointLimits; NUM_JOINTS],
    targets: [f64; NUM_JOINTS],
    plan: FaultPlan,
    faulted_joint: Option<usize>,
    step: u32,
    seed: u64,
    state: SceneState,
    frames: TaskFrames,
    contacts: ContactReport,
    tcp_speed: f64,
    stats: EpisodeStats,
    /// The command filter of each arm joint (libfranka's `limitRate`).
    limiters: [RateLimiter; ARM_JOINTS],
    /// The arm targets of the control step before: the filter's input moves
    /// from them to the new targets over the physics steps of a control step.
    period_start_targets: [f64; ARM_JOINTS],
    monitor: MotionMonitor,
    /// The reflex that stopped the arm this episode, and where it holds it.
    reflex: Option<(Reflex, [f64; NUM_JOINTS])>,
    /// Arm joints whose fault is active, or ended and the joint has not yet
    /// caught up with its command: what they do is the fault's doing.
    fault_motion: [bool; ARM_JOINTS],
    /// Physics-rate samples of the last control step, when tracing.
    physics_trace: Option<Vec<PhysicsSample>>,
    /// The classical controller a residual policy's actions correct
    /// ([`DrawerEnv::set_action_interface`]); `None`: the authors' increments.
    residual: Option<Box<ResidualBase>>,
    /// The policy's memory ([`DrawerEnv::set_history_frames`]); `None`: the
    /// policy sees the current observation only.
    history: Option<ObservationHistory>,
}

impl DrawerEnv {
    /// Builds the scene of `cfg` and resets it with seed 0.
    pub fn new(cfg: Arc<TaskConfig>) -> Result<Self> {
        let scene = PandaScene::new(&cfg)?;
        let limits = scene.joint_limits();
        let names = cfg.joint_names();
        let a = &cfg.actuators;
        let drivers: [PandaDriver; NUM_JOINTS] = std::array::from_fn(|i| {
            let (gains, effort) = if i < 7 {
                (
                    DriveGains {
                        stiffness: a.arm.stiffness,
                        damping: a.arm.damping,
                    },
                    a.arm.effort[i],
                )
            } else {
                (
                    DriveGains {
                        stiffness: a.fingers.stiffness,
                        damping: a.fingers.damping,
                    },
                    a.fingers.effort,
                )
            };
            FaultyDriver::new(SimulatedDriver::new(names[i], limits[i], gains, effort))
        });
        let observer = ObservationModel::new(&cfg)?;
        let motion_limits = cfg.arm_motion_limits()?;
        let limiters = motion_limits.map(|l| {
            RateLimiter::new(
                &l,
                &cfg.limits.rate_limit_margin,
                cfg.motion.command_limit_share,
            )
        });
        let monitor = MotionMonitor::new(&cfg.limits, motion_limits, cfg.timing.physics_dt_s);
        let state = scene.state();
        let frames = observer.frames(&state);
        let mut env = Self {
            observer,
            targets: state.position,
            cfg,
            scene,
            drivers,
            limits,
            plan: FaultPlan::None,
            faulted_joint: None,
            step: 0,
            seed: 0,
            state,
            frames,
            contacts: ContactReport::default(),
            tcp_speed: 0.0,
            stats: EpisodeStats::default(),
            limiters,
            period_start_targets: [0.0; ARM_JOINTS],
            monitor,
            reflex: None,
            fault_motion: [false; ARM_JOINTS],
            physics_trace: None,
            residual: None,
            history: None,
        };
        env.reset(0);
        Ok(env)
    }

    /// The shipped task (`assets/task.yaml`).
    pub fn shipped() -> Result<Self> {
        Self::new(Arc::new(TaskConfig::shipped()?))
    }

    /// The task config.
    pub fn config(&self) -> &Arc<TaskConfig> {
        &self.cfg
    }

    /// Sets which faults later resets apply (the current episode keeps its faults).
    pub fn set_fault_plan(&mut self, plan: FaultPlan) {
        self.plan = plan;
    }

    /// The fault plan.
    pub fn fault_plan(&self) -> &FaultPlan {
        &self.plan
    }

    /// The control step of this episode after which its faults no longer
    /// change state: the latest step at which a faulted joint's schedule
    /// switches (the onset, or for `first_half` the recovery; 0 for
    /// `always`). An episode that succeeds within this many steps ran as if
    /// the schedule were constant, i.e. the same as without the fault or with
    /// it at every step. `None` without faults; the episode length when no
    /// fault becomes active within it.
    pub fn last_fault_change_step(&self) -> Option<u32> {
        let steps = self.cfg.timing.episode_steps;
        let mut any = false;
        let mut last = None;
        for d in &self.drivers {
            if d.fault().is_some() {
                any = true;
                last = last.max(d.fault_last_change_before(steps));
            }
        }
        any.then(|| last.unwrap_or(steps))
    }

    /// Starts a new episode: arm at the default pose plus uniform noise (from
    /// `seed`), drawer closed, targets at the start pose, faults from the plan.
    /// In place and exact: the episode is bit for bit the one a new
    /// `DrawerEnv` gives for `seed`, whatever ran before.
    pub fn reset(&mut self, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let r = &self.cfg.robot;
        let mut q = r.default_pose;
        for (i, qi) in q.iter_mut().enumerate().take(7) {
            let noise = rng.random_range(-r.reset_noise_rad..=r.reset_noise_rad);
            *qi = (*qi + noise).clamp(self.limits[i].lower, self.limits[i].upper);
        }
        self.scene.reset(&q, 0.0);
        for (i, d) in self.drivers.iter_mut().enumerate() {
            d.clear_fault();
            d.reset(derive_seed(seed, i as u64));
        }
        self.faulted_joint = None;
        match &self.plan {
            FaultPlan::None => {}
            FaultPlan::Scenario(s) => {
                for f in &s.faults {
                    if let Some(i) = self.cfg.joint_names().iter().position(|n| *n == f.joint) {
                        self.drivers[i].set_fault(Some(f.fault()));
                        self.faulted_joint.get_or_insert(i);
                    }
                }
            }
            FaultPlan::Random(rand_cfg) => {
                if let Some((i, fault)) = rand_cfg.sample(&mut rng) {
                    self.drivers[i].set_fault(Some(fault));
                    self.faulted_joint = Some(i);
                }
            }
        }
        self.seed = seed;
        self.step = 0;
        self.state = self.scene.state();
        self.targets = self.state.position;
        self.period_start_targets
            .copy_from_slice(&self.state.position[..ARM_JOINTS]);
        for (f, &q) in self.limiters.iter_mut().zip(&self.state.position) {
            f.reset(q);
        }
        self.monitor
            .reset(&self.state.position[..ARM_JOINTS], &self.scene.tcp_pose());
        self.reflex = None;
        self.fault_motion = [false; ARM_JOINTS];
        self.refresh();
        self.stats = EpisodeStats::default();
        if let Some(t) = &mut self.physics_trace {
            t.clear();
        }
        if let Some(r) = &mut self.residual {
            r.reset(&self.state.position);
        }
        self.restart_history();
    }

    /// The history starts again from the current observation.
    fn restart_history(&mut self) {
        if let Some(h) = &mut self.history {
            let mut obs = [0.0; OBS_DIM];
            self.observer.observe(&self.state, &mut obs);
            h.clear();
            h.push(&obs, &[0.0; ACTION_DIM]);
        }
    }

    /// Gives the policy a memory of its last `frames` frames
    /// ([`ObservationHistory`]; 0: none, the current observation alone),
    /// starting from the current observation. What
    /// [`DrawerEnv::observe_policy_input`] writes from then on.
    pub fn set_history_frames(&mut self, frames: usize) -> Result<()> {
        self.history = match frames {
            0 => None,
            k => Some(ObservationHistory::new(k, self.cfg.action.clip)?),
        };
        self.restart_history();
        Ok(())
    }

    /// Frames of the policy's memory (0: none).
    pub fn history_frames(&self) -> usize {
        self.history.as_ref().map_or(0, ObservationHistory::frames)
    }

    /// Length of the policy's input: [`OBS_DIM`], or the history's.
    pub fn policy_input_dim(&self) -> usize {
        crate::task::policy_input_dim(self.history_frames())
    }

    /// Writes the policy's input into `out` ([`DrawerEnv::policy_input_dim`]
    /// values): the observation, or the history ending with it.
    ///
    /// # Panics
    /// If `out` has another length.
    pub fn observe_policy_input(&self, out: &mut [f32]) {
        match &self.history {
            None => self.observe(out.try_into().expect("policy input of OBS_DIM values")),
            Some(h) => out.copy_from_slice(h.input()),
        }
    }

    /// Sets how [`DrawerEnv::step_action`] maps an action onto the targets,
    /// from the next step on (a residual base starts from the measured
    /// state). The base's IK settings are the shipped ones.
    pub fn set_action_interface(&mut self, interface: ActionInterface) -> Result<()> {
        self.residual = match interface {
            ActionInterface::Increment => None,
            ActionInterface::Residual(r) => {
                let mut base = ResidualBase::shipped(r, Arc::clone(&self.cfg))?;
                base.reset(&self.state.position);
                Some(Box::new(base))
            }
        };
        Ok(())
    }

    /// How actions map onto the targets.
    pub fn action_interface(&self) -> ActionInterface {
        self.residual
            .as_ref()
            .map_or(ActionInterface::Increment, |r| {
                ActionInterface::Residual(*r.action())
            })
    }

    /// Records every physics step of each control step (see
    /// [`DrawerEnv::physics_samples`]); off by default.
    pub fn set_physics_trace(&mut self, on: bool) {
        self.physics_trace = on.then(|| Vec::with_capacity(self.cfg.timing.decimation as usize));
    }

    /// The physics steps of the last control step, when tracing (empty otherwise).
    pub fn physics_samples(&self) -> &[PhysicsSample] {
        self.physics_trace.as_deref().unwrap_or(&[])
    }

    /// The reflex that stopped the arm this episode, if any.
    pub fn reflex(&self) -> Option<&Reflex> {
        self.reflex.as_ref().map(|(r, _)| r)
    }

    /// The commanded signal of the arm joints after the command filter, rad.
    pub fn commanded_positions(&self) -> [f64; ARM_JOINTS] {
        self.limiters.map(|f| f.position())
    }

    /// Injects (`Some`) or clears (`None`) a fault on joint `index` (0..9) now.
    /// The next reset applies the fault plan again.
    pub fn set_fault(&mut self, index: usize, fault: Option<JointFault>) -> Result<()> {
        if index >= NUM_JOINTS {
            return Err(CoreError::InvalidValue {
                field: "joint index".into(),
                value: index.to_string(),
                reason: format!("the arm has {NUM_JOINTS} joints"),
            });
        }
        if let Some(f) = &fault {
            f.validate()?;
        }
        self.drivers[index].set_fault(fault);
        Ok(())
    }

    /// Clears every joint's fault now.
    pub fn clear_faults(&mut self) {
        for d in &mut self.drivers {
            d.clear_fault();
        }
    }

    /// The index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        let names = self.cfg.joint_names();
        names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| CoreError::UnknownJoint {
                name: name.into(),
                known: names.join(", "),
            })
    }

    /// One control step driven by a policy action (9 values in [-1, 1]),
    /// mapped onto the joint targets by the action interface: the authors'
    /// increments, or a correction of the residual base's targets.
    pub fn step_action(&mut self, action: &[f32; ACTION_DIM]) -> StepResult {
        let state = self.state;
        let time_s = self.time();
        match &mut self.residual {
            None => {
                apply_action(&mut self.targets, action, &self.limits, &self.cfg);
            }
            Some(base) => {
                let input = ControllerInput {
                    step: self.step,
                    time_s,
                    position: &state.position,
                    velocity: &state.velocity,
                    drawer_position: state.drawer_position,
                    drawer_velocity: state.drawer_velocity,
                    oracle_faults: None,
                };
                base.targets(&input, action, &self.limits, &self.cfg, &mut self.targets);
            }
        }
        let result = self.advance(0);
        if let Some(h) = &mut self.history {
            let mut obs = [0.0; OBS_DIM];
            self.observer.observe(&self.state, &mut obs);
            h.push(&obs, action);
        }
        result
    }

    /// One control step toward absolute joint position targets (7 rad, 2 m),
    /// the ROS forward-command path. Refused (the previous targets hold) if a
    /// value is not finite. Targets beyond a joint's limits are clamped and
    /// counted in [`StepResult::clamped_targets`].
    pub fn step_targets(&mut self, targets: &[f64; NUM_JOINTS]) -> Result<StepResult> {
        if let Some((index, &value)) = targets.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(CoreError::NonFinite {
                what: "joint targets".into(),
                index,
                value,
            });
        }
        let mut clamped = 0;
        for ((slot, &t), l) in self.targets.iter_mut().zip(targets).zip(&self.limits) {
            *slot = t.clamp(l.lower, l.upper);
            clamped += u32::from(*slot != t);
        }
        Ok(self.advance(clamped))
    }

    /// One control step holding the current targets (what the drives do when
    /// commands stop: the watchdog's hold).
    pub fn step_hold(&mut self) -> StepResult {
        self.advance(0)
    }

    /// Sets every target to the measured position: the arm holds where it is.
    pub fn hold_position(&mut self) {
        self.targets = self.state.position;
    }

    fn advance(&mut self, clamped_targets: u32) -> StepResult {
        let dt = self.cfg.timing.control_dt_s();
        let physics_dt = self.cfg.timing.physics_dt_s;
        let ctx = StepContext {
            step: self.step,
            time: self.step as f64 * dt,
        };
        if let Some(t) = &mut self.physics_trace {
            t.clear();
        }
        let mut actuation = [Actuation::Limp; NUM_JOINTS];
        let mut command = self.targets;
        let decimation = self.cfg.timing.decimation;
        for sub in 0..decimation {
            let time = ctx.time + f64::from(sub + 1) * physics_dt;
            if self.reflex.is_none() {
                // The share of the way from the last control step's targets
                // to the new ones this physics step's command covers.
                let share = match self.cfg.motion.command_interpolation {
                    CommandInterpolation::Hold => 1.0,
                    CommandInterpolation::Linear => f64::from(sub + 1) / f64::from(decimation),
                };
                let filter = self.cfg.motion.command_filter;
                for (c, (f, (&t, &t0))) in command.iter_mut().zip(
                    self.limiters
                        .iter_mut()
                        .zip(self.targets.iter().zip(&self.period_start_targets)),
                ) {
                    let input = t0 + share * (t - t0);
                    *c = match filter {
                        CommandFilter::LimitRate => f.step(input, physics_dt),
                        CommandFilter::None => {
                            f.reset(input);
                            input
                        }
                    };
                }
                if let Some(r) = self.monitor.check_command(&command[..ARM_JOINTS], time) {
                    self.trip(r);
                }
            }
            for (i, d) in self.drivers.iter_mut().enumerate() {
                actuation[i] = match &self.reflex {
                    // The Franka's reflex: the brakes hold the arm where it
                    // stopped; the hand holds its fingers.
                    Some((_, held)) if i < ARM_JOINTS => Actuation::Brake { position: held[i] },
                    Some((_, held)) => d.actuate(held[i], &measurement(&self.state, i), &ctx),
                    None => d.actuate(command[i], &measurement(&self.state, i), &ctx),
                };
            }
            // The joint controller tracks the filtered command's velocity too;
            // a joint whose fault is active (or a stopped arm) gets none.
            // Its acceleration is an inertial feed-forward (M(q)·q̈).
            let mut feed_forward = [0.0; NUM_JOINTS];
            let mut feed_forward_acceleration = [0.0; NUM_JOINTS];
            if self.reflex.is_none() && self.cfg.motion.command_filter == CommandFilter::LimitRate {
                for (i, f) in self.limiters.iter().enumerate() {
                    if !self.drivers[i].is_fault_active() {
                        feed_forward[i] = f.velocity();
                        feed_forward_acceleration[i] = f.acceleration();
                    }
                }
            }
            self.scene
                .substep_tracking(&actuation, &feed_forward, &feed_forward_acceleration);
            self.state = self.scene.state();
            self.contacts = self.scene.contacts();
            for (i, f) in self.fault_motion.iter_mut().enumerate() {
                let caught_up = (self.state.position[i] - command[i]).abs() <= FAULT_CATCH_UP_RAD;
                *f = self.drivers[i].is_fault_active() || (*f && !caught_up);
            }
            let faulted = self.fault_motion;
            let hand_force = nalgebra::Vector3::from(self.contacts.hand_force_n);
            let reflex = self.monitor.observe(
                &self.state.position[..ARM_JOINTS],
                &self.state.velocity[..ARM_JOINTS],
                &self.scene.tcp_pose(),
                &hand_force,
                &faulted,
                time,
            );
            if let Some(r) = reflex {
                self.trip(r);
            }
            if let Some(t) = &mut self.physics_trace {
                self.frames = self.observer.frames(&self.state);
                t.push(PhysicsSample {
                    time_s: time,
                    position: self.state.position,
                    command,
                    contacts: self.contacts,
                    grasping: crate::task::is_grasping(&self.frames, &self.contacts),
                    drawer_position: self.state.drawer_position,
                    reflex: self.reflex.is_some(),
                    fault_motion: self.fault_motion,
                });
            }
        }
        self.period_start_targets
            .copy_from_slice(&self.targets[..ARM_JOINTS]);
        self.step += 1;
        let prev_drawer = self.stats_drawer_position();
        self.refresh_frames();

        let reward = compute_reward(
            &self.state,
            &self.frames,
            &self.contacts,
            self.tcp_speed,
            &self.cfg,
        );
        let grasping = crate::task::is_grasping(&self.frames, &self.contacts);
        let s = &mut self.stats;
        s.steps = self.step;
        s.return_ += reward.total;
        let travel = (self.state.drawer_position - prev_drawer).max(0.0);
        s.drawer_travel_m += travel;
        if grasping {
            s.grasped_travel_m += travel;
        }
        s.last_drawer_position_m = self.state.drawer_position;
        s.peak_ee_speed_mps = s.peak_ee_speed_mps.max(self.tcp_speed);
        s.motion = *self.monitor.stats();
        s.peak_joint_speed_ratio = s.motion.peak_joint_speed_ratio;
        let reflex = self.reflex.map(|(r, _)| r);
        s.reflex = reflex;
        let success =
            reflex.is_none() && self.state.drawer_position > self.cfg.success.drawer_open_m;
        if success && !s.success {
            s.success = true;
            s.completion_time_s = Some(self.step as f64 * dt);
        }
        let failed =
            self.scene.went_non_finite() || !self.state.position.iter().all(|q| q.is_finite());
        let timeout = self.step >= self.cfg.timing.episode_steps;
        StepResult {
            reward,
            done: success || timeout || failed || reflex.is_some(),
            success,
            timeout,
            failed,
            grasping,
            clamped_targets,
            reflex,
        }
    }

    /// The drawer's opening at the end of the last control step, m.
    fn stats_drawer_position(&self) -> f64 {
        self.stats.last_drawer_position_m
    }

    /// Stops the arm with `reflex` (the first one of the episode wins).
    fn trip(&mut self, reflex: Reflex) {
        if self.reflex.is_none() {
            self.reflex = Some((reflex, self.state.position));
        }
    }

    fn refresh(&mut self) {
        self.contacts = self.scene.contacts();
        self.refresh_frames();
    }

    fn refresh_frames(&mut self) {
        self.frames = self.observer.frames(&self.state);
        self.tcp_speed = self.scene.tcp_velocity().norm();
    }

    /// Writes the 23-value observation of the current state into `out`.
    pub fn observe(&self, out: &mut [f32; OBS_DIM]) {
        self.observer.observe(&self.state, out);
    }

    /// The critic-only privileged features: which joint carries this
    /// episode's fault and whether it is active now. Never given to the actor.
    pub fn privileged(&self) -> [f32; PRIVILEGED_FEATURES] {
        let active = self
            .faulted_joint
            .is_some_and(|j| self.drivers[j].is_fault_active());
        privileged_features(self.faulted_joint, active)
    }

    /// The measured state of the joints and the drawer.
    pub fn state(&self) -> &SceneState {
        &self.state
    }

    /// Measured state of joint `i`.
    pub fn measurement(&self, i: usize) -> JointMeasurement {
        measurement(&self.state, i)
    }

    /// The contacts of the last physics step.
    pub fn contacts(&self) -> &ContactReport {
        &self.contacts
    }

    /// The current joint targets (7 rad, 2 m).
    pub fn targets(&self) -> &[f64; NUM_JOINTS] {
        &self.targets
    }

    /// The joints' limits.
    pub fn limits(&self) -> &[JointLimits; NUM_JOINTS] {
        &self.limits
    }

    /// The task frames (grasp points, hand and drawer poses) of the current state.
    pub fn frames(&self) -> &TaskFrames {
        &self.frames
    }

    /// Health of joint `i`'s driver.
    pub fn health(&self, i: usize) -> DriverHealth {
        self.drivers[i].health()
    }

    /// The drivers (for diagnostics).
    pub fn drivers(&self) -> &[PandaDriver; NUM_JOINTS] {
        &self.drivers
    }

    /// The observation model (frames and observation from joint measurements).
    pub fn observer(&self) -> &ObservationModel {
        &self.observer
    }

    /// The scene (poses, contacts, kinematics).
    pub fn scene(&self) -> &PandaScene {
        &self.scene
    }

    /// Control steps taken in this episode.
    pub fn step_index(&self) -> u32 {
        self.step
    }

    /// Simulated time of this episode, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.cfg.timing.control_dt_s()
    }

    /// The seed of this episode's reset.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// This episode's statistics so far.
    pub fn stats(&self) -> &EpisodeStats {
        &self.stats
    }

    /// Current tool-centre-point speed, m/s.
    pub fn tcp_speed(&self) -> f64 {
        self.tcp_speed
    }
}

/// What joint `i`'s encoder and torque sensor report in `state`.
fn measurement(state: &SceneState, i: usize) -> JointMeasurement {
    JointMeasurement {
        position: state.position[i],
        velocity: state.velocity[i],
        effort: state.effort[i],
    }
}
