//! [`Switchable`]: the trained policy and the IK modes behind one
//! [`Controller`], so a node can switch between them between two control
//! steps (ros2_control's controller switch: the newcomer is reset from the
//! measured state, see [`ControlLoop::switched`](super::ControlLoop::switched))
//! and swap the policy for another one with a pointer move.

use std::sync::Arc;

use ftc_core::config::TaskConfig;
use ftc_core::controller::{Controller, ControllerInput, IkBaseline, IkBaselineConfig, IkMode};
use ftc_core::physics::NUM_JOINTS;
use ftc_policy::PolicyController;

/// The IK modes a policy node can fall back to: [`IkMode::ALL`] but the
/// oracles (they need the simulator's fault flags).
const IK_MODES: [IkMode; 5] = {
    let mut modes = [IkMode::Planned; 5];
    let (mut n, mut i) = (0, 0);
    while i < IkMode::ALL.len() {
        if !IkMode::ALL[i].is_oracle() {
            modes[n] = IkMode::ALL[i];
            n += 1;
        }
        i += 1;
    }
    assert!(n == modes.len(), "every non-oracle IK mode, once");
    modes
};

/// The `controller` values a policy node accepts: `policy`, then the names
/// of the IK modes it can fall back to.
pub const CONTROLLER_CHOICES: &[&str] = &{
    let mut names = ["policy"; IK_MODES.len() + 1];
    let mut i = 0;
    while i < IK_MODES.len() {
        names[i + 1] = IK_MODES[i].name();
        i += 1;
    }
    names
};

/// Which controller drives the arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Active {
    /// The trained policy.
    Policy,
    /// An IK mode (not the oracle).
    Ik(IkMode),
}

impl Active {
    /// `policy`, or the IK mode's name.
    pub fn name(self) -> &'static str {
        match self {
            Active::Policy => "policy",
            Active::Ik(m) => m.name(),
        }
    }

    /// One of [`CONTROLLER_CHOICES`].
    pub fn parse(name: &str) -> Option<Self> {
        if name == "policy" {
            return Some(Active::Policy);
        }
        IK_MODES
            .iter()
            .find(|m| m.name() == name)
            .map(|m| Active::Ik(*m))
    }
}

/// The policy and the IK controllers, all built up front, one of them active.
pub struct Switchable {
    policy: Box<PolicyController>,
    ik: [Box<IkBaseline>; IK_MODES.len()],
    active: Active,
}

impl Switchable {
    /// `policy` active, the IK modes ready beside it.
    pub fn new(
        policy: Box<PolicyController>,
        task: &Arc<TaskConfig>,
        ik: &IkBaselineConfig,
    ) -> ftc_core::error::Result<Self> {
        let make = |m| IkBaseline::new(m, ik.clone(), Arc::clone(task)).map(Box::new);
        let mut built = Vec::with_capacity(IK_MODES.len());
        for m in IK_MODES {
            built.push(make(m)?);
        }
        let ik = built
            .try_into()
            .unwrap_or_else(|_| unreachable!("one controller per IK mode"));
        Ok(Self {
            policy,
            ik,
            active: Active::Policy,
        })
    }

    /// Which controller is active.
    pub fn active(&self) -> Active {
        self.active
    }

    /// The policy (active or not).
    pub fn policy(&self) -> &PolicyController {
        &self.policy
    }

    /// Makes `which` active; `true` if that changed anything (then call
    /// [`ControlLoop::switched`](super::ControlLoop::switched) so the
    /// newcomer is reset from the measured state).
    pub fn select(&mut self, which: Active) -> bool {
        let changed = self.active != which;
        self.active = which;
        changed
    }

    /// Puts `new` in the policy's place and returns the old one (to be
    /// dropped off the control thread). If the policy is active, the new
    /// one continues from the old one's joint targets, so the command does
    /// not jump; no allocation, a pointer move.
    pub fn replace_policy(&mut self, mut new: Box<PolicyController>) -> Box<PolicyController> {
        if self.active == Active::Policy {
            new.reset(self.policy.targets());
        }
        std::mem::replace(&mut self.policy, new)
    }

    /// Puts `new` (an IK controller already reset off the control thread,
    /// e.g. the `ik` mode whose plan takes ~0.3 s) in its mode's place and
    /// returns the one it replaces; a pointer move. Select it and call
    /// [`ControlLoop::switched_prepared`](super::ControlLoop::switched_prepared).
    pub fn install_ik(&mut self, new: Box<IkBaseline>) -> Box<IkBaseline> {
        let i = IK_MODES.iter().position(|m| *m == new.mode()).unwrap_or(0);
        std::mem::replace(&mut self.ik[i], new)
    }

    fn current(&mut self) -> &mut dyn Controller {
        match self.active {
            Active::Policy => self.policy.as_mut(),
            Active::Ik(m) => {
                let i = IK_MODES.iter().position(|x| *x == m).unwrap_or(0);
                self.ik[i].as_mut()
            }
        }
    }
}

impl Controller for Switchable {
    fn name(&self) -> &str {
        self.active.name()
    }

    fn reset(&mut self, start: &[f64; NUM_JOINTS]) {
        self.current().reset(start);
    }

    fn update(&mut self, input: &ControllerInput, out: &mut [f64; NUM_JOINTS]) {
        self.current().update(input, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_choices_are_the_policy_and_every_ik_mode_but_the_oracles() {
        assert_eq!(
            CONTROLLER_CHOICES,
            [
                "policy",
                "ik",
                "ik-closed-loop",
                "ik-fault-aware",
                "ik-qp",
                "ik-qp-fault-aware"
            ]
        );
    }

    #[test]
    fn every_choice_parses_and_names_itself() {
        for c in CONTROLLER_CHOICES {
            assert_eq!(Active::parse(c).unwrap().name(), *c);
        }
        assert!(Active::parse("ik-fault-aware-oracle").is_none());
        assert!(Active::parse("hold").is_none());
    }

    /// The IK controllers were a fixed array of three: selecting a fourth
    /// mode (`ik-qp`) indexed past it, and the `/ppo_policy` node never
    /// switched to it.
    #[test]
    fn every_ik_choice_is_built_and_drives_the_arm() {
        let task = Arc::new(TaskConfig::shipped().unwrap());
        let file = ftc_core::assets::asset("task.yaml");
        let version = ftc_policy::task_version_of_file(&file).unwrap();
        let policy = crate::control::swap::load_policy(
            &ftc_core::assets::assets_dir().join("../policies/default.onnx"),
            &task,
            &version,
        )
        .unwrap();
        let mut s = Switchable::new(
            Box::new(policy),
            &task,
            &IkBaselineConfig::shipped().unwrap(),
        )
        .unwrap();
        let start = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.035, 0.035];
        for c in CONTROLLER_CHOICES {
            let a = Active::parse(c).unwrap();
            s.select(a);
            s.reset(&start);
            let mut out = [f64::NAN; NUM_JOINTS];
            s.update(
                &ControllerInput {
                    step: 0,
                    time_s: 0.0,
                    position: &start,
                    velocity: &[0.0; NUM_JOINTS],
                    drawer_position: 0.0,
                    drawer_velocity: 0.0,
                    oracle_faults: None,
                },
                &mut out,
            );
            assert_eq!(s.name(), *c);
            assert!(out.iter().all(|x| x.is_finite()), "{c}: {out:?}");
        }
    }
}
