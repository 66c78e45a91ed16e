//! [`Perturbation`]: a world that differs from the one a controller was made
//! for, with the same interface (`ftc eval --perturb NAME=VALUE,...`).
//!
//! A perturbation changes the simulated world, the sensors or the command
//! path, never the task a policy was trained on: the policy's contract is
//! checked against the unperturbed task, and a perturbed task has no task
//! version ([`crate::task::task_version`] refuses it), so it cannot pass as
//! a training task. Results carry the perturbation's text.
//!
//! | name | value | what changes |
//! |---|---|---|
//! | `drawer_friction` | factor | the drawer runner's Coulomb friction (cabinet URDF) |
//! | `drawer_damping` | factor | the runner's viscous damping (cabinet URDF) |
//! | `drawer_spring` | factor | the drawer's closing spring (`drawer.closing_stiffness`) |
//! | `link_mass` | factor | every arm link's mass and inertia in the physics (the drives' model keeps the URDF's) |
//! | `model_mass` | factor | the masses of the drives' model (gravity compensation, inertial feed-forward) |
//! | `arm_gains` | factor | the arm drives' stiffness and damping |
//! | `obs_noise` | rad | σ of Gaussian noise on the arm joint positions every controller measures |
//! | `action_delay` | control steps | the controller's targets reach the drives this many steps late (0–5) |

use std::collections::VecDeque;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::config::TaskConfig;
use crate::error::{CoreError, Result};
use crate::physics::NUM_JOINTS;

/// Longest action delay, control steps.
pub const MAX_ACTION_DELAY: u32 = 5;

/// Changes of the simulated world the task file does not describe: read by
/// [`crate::physics::PandaScene::new`]. All 1.0 in a task as trained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldChanges {
    /// × the drawer runner's Coulomb friction.
    pub drawer_friction: f64,
    /// × the drawer runner's viscous damping.
    pub drawer_damping: f64,
    /// × every arm link's mass and inertia in the physics.
    pub link_mass: f64,
    /// × the masses of the drives' model.
    pub model_mass: f64,
}

impl Default for WorldChanges {
    fn default() -> Self {
        Self {
            drawer_friction: 1.0,
            drawer_damping: 1.0,
            link_mass: 1.0,
            model_mass: 1.0,
        }
    }
}

impl WorldChanges {
    /// Whether nothing changes.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }
}

/// A perturbation of the world, the sensors and the command path.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Perturbation {
    /// The text it was parsed from (`NAME=VALUE,...`), as results show it.
    pub text: String,
    /// Physics changes.
    pub world: WorldChanges,
    /// × `drawer.closing_stiffness`.
    pub drawer_spring: f64,
    /// × the arm drives' stiffness and damping.
    pub arm_gains: f64,
    /// σ of the noise on measured arm joint positions, rad.
    pub obs_noise_rad: f64,
    /// Control steps between a controller's targets and the drives.
    pub action_delay_steps: u32,
}

impl Perturbation {
    /// The names [`Perturbation::parse`] takes.
    pub const NAMES: &'static [&'static str] = &[
        "drawer_friction",
        "drawer_damping",
        "drawer_spring",
        "link_mass",
        "model_mass",
        "arm_gains",
        "obs_noise",
        "action_delay",
    ];

    /// No change.
    pub fn none() -> Self {
        Self {
            text: String::new(),
            world: WorldChanges::default(),
            drawer_spring: 1.0,
            arm_gains: 1.0,
            obs_noise_rad: 0.0,
            action_delay_steps: 0,
        }
    }

    /// Parses `NAME=VALUE,...` ([`Perturbation::NAMES`]); each name at most once.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = |value: &str, reason: String| CoreError::InvalidValue {
            field: "perturbation".into(),
            value: value.into(),
            reason,
        };
        let mut p = Self::none();
        p.text = text.trim().to_owned();
        let mut seen = Vec::new();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let Some((name, value)) = item.split_once('=') else {
                return Err(bad(item, "expected NAME=VALUE".into()));
            };
            let name = name.trim();
            if !Self::NAMES.contains(&name) {
                return Err(bad(
                    item,
                    format!(
                        "unknown perturbation `{name}` (one of {})",
                        Self::NAMES.join(", ")
                    ),
                ));
            }
            if seen.contains(&name) {
                return Err(bad(item, format!("`{name}` is given twice")));
            }
            seen.push(name);
            let x: f64 = value
                .trim()
                .parse()
                .map_err(|_| bad(item, format!("`{}` is not a number", value.trim())))?;
            if !x.is_finite() {
                return Err(bad(item, "must be finite".into()));
            }
            let factor = |x: f64| {
                if x > 0.0 {
                    Ok(x)
                } else {
                    Err(bad(item, "a factor must be > 0".into()))
                }
            };
            match name {
                "drawer_friction" => p.world.drawer_friction = factor(x)?,
                "drawer_damping" => p.world.drawer_damping = factor(x)?,
                "drawer_spring" => p.drawer_spring = factor(x)?,
                "link_mass" => p.world.link_mass = factor(x)?,
                "model_mass" => p.world.model_mass = factor(x)?,
                "arm_gains" => p.arm_gains = factor(x)?,
                "obs_noise" if x >= 0.0 => p.obs_noise_rad = x,
                "obs_noise" => return Err(bad(item, "a noise σ must be ≥ 0".into())),
                "action_delay"
                    if x.fract() == 0.0 && (0.0..=f64::from(MAX_ACTION_DELAY)).contains(&x) =>
                {
                    p.action_delay_steps = x as u32
                }
                _ => {
                    return Err(bad(
                        item,
                        format!(
                            "a delay is a whole number of control steps, 0 to {MAX_ACTION_DELAY}"
                        ),
                    ))
                }
            }
        }
        Ok(p)
    }

    /// Whether nothing changes.
    pub fn is_none(&self) -> bool {
        self.world.is_none()
            && self.drawer_spring == 1.0
            && self.arm_gains == 1.0
            && self.obs_noise_rad == 0.0
            && self.action_delay_steps == 0
    }

    /// The task `cfg` in the perturbed world (it has no task version).
    pub fn apply(&self, cfg: &TaskConfig) -> TaskConfig {
        let mut c = cfg.clone();
        c.drawer.closing_stiffness *= self.drawer_spring;
        c.actuators.arm.stiffness *= self.arm_gains;
        c.actuators.arm.damping *= self.arm_gains;
        c.world_changes = self.world;
        if !self.is_none() {
            c.perturbed = true;
        }
        c
    }

    /// The sensor and command-path changes for one episode seeded `seed`.
    pub fn episode(&self, seed: u64) -> EpisodePerturbation {
        EpisodePerturbation {
            noise: (self.obs_noise_rad > 0.0)
                .then(|| Normal::new(0.0, self.obs_noise_rad).expect("σ ≥ 0 and finite")),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6f62_735f_6e6f_6973),
            delay: self.action_delay_steps as usize,
            queue: VecDeque::with_capacity(MAX_ACTION_DELAY as usize + 1),
        }
    }
}

/// [`Perturbation`]'s sensor noise and command delay over one episode.
pub struct EpisodePerturbation {
    noise: Option<Normal<f64>>,
    rng: ChaCha8Rng,
    delay: usize,
    queue: VecDeque<[f64; NUM_JOINTS]>,
}

impl EpisodePerturbation {
    /// The arm joint positions a controller measures this step (in place).
    pub fn measure(&mut self, position: &mut [f64; NUM_JOINTS]) {
        if let Some(n) = &self.noise {
            for q in position.iter_mut().take(7) {
                *q += n.sample(&mut self.rng);
            }
        }
    }

    /// The targets that reach the drives this step, given the controller's
    /// `targets` now and the arm's `start` (what the drives hold before the
    /// first delayed targets arrive).
    pub fn command(
        &mut self,
        targets: &[f64; NUM_JOINTS],
        start: &[f64; NUM_JOINTS],
    ) -> [f64; NUM_JOINTS] {
        if self.delay == 0 {
            return *targets;
        }
        self.queue.push_back(*targets);
        if self.queue.len() > self.delay {
            self.queue.pop_front().expect("non-empty")
        } else {
            *start
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_issue_s_magnitudes_parse() {
        let p = Perturbation::parse(
            "drawer_friction=2, drawer_spring=2,link_mass=1.1,model_mass=0.9,obs_noise=0.005,action_delay=1",
        )
        .unwrap();
        assert_eq!(p.world.drawer_friction, 2.0);
        assert_eq!(p.drawer_spring, 2.0);
        assert_eq!(p.world.link_mass, 1.1);
        assert_eq!(p.world.model_mass, 0.9);
        assert_eq!(p.obs_noise_rad, 0.005);
        assert_eq!(p.action_delay_steps, 1);
        assert!(!p.is_none());
        assert!(Perturbation::parse("").unwrap().is_none());
    }

    #[test]
    fn bad_perturbations_are_refused_with_the_reason() {
        for (text, says) in [
            ("drawer_spring", "NAME=VALUE"),
            ("gravity=2", "unknown perturbation"),
            ("link_mass=0", "> 0"),
            ("obs_noise=-1", "≥ 0"),
            ("action_delay=1.5", "whole number"),
            ("action_delay=9", "0 to 5"),
            ("arm_gains=x", "not a number"),
            ("arm_gains=nan", "finite"),
            ("arm_gains=2,arm_gains=3", "twice"),
        ] {
            let e = Perturbation::parse(text).unwrap_err().to_string();
            assert!(e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn a_delay_holds_the_start_then_replays_the_targets_late() {
        let p = Perturbation::parse("action_delay=2").unwrap();
        let mut e = p.episode(0);
        let start = [0.0; NUM_JOINTS];
        let t = |x: f64| [x; NUM_JOINTS];
        assert_eq!(e.command(&t(1.0), &start), start);
        assert_eq!(e.command(&t(2.0), &start), start);
        assert_eq!(e.command(&t(3.0), &start), t(1.0));
        assert_eq!(e.command(&t(4.0), &start), t(2.0));
    }

    #[test]
    fn noise_is_on_the_arm_only_and_repeats_with_the_seed() {
        let p = Perturbation::parse("obs_noise=0.01").unwrap();
        let draw = |seed| {
            let mut q = [0.0; NUM_JOINTS];
            p.episode(seed).measure(&mut q);
            q
        };
        let a = draw(3);
        assert_eq!(a, draw(3));
        assert_ne!(a, draw(4));
        assert!(a[..7].iter().all(|&x| x != 0.0 && x.abs() < 0.1));
        assert_eq!(a[7..], [0.0, 0.0]);
    }
}
