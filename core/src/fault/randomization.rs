//! Per-episode fault randomization for training, and the critic's privileged
//! fault features.
//!
//! The authors draw, uniformly per episode, one of four modes on
//! `panda_joint3` with their `stuck_at: 0.0` fault: `working` (no fault),
//! `not_working` (always broken), `half_time` (broken from step 255 on) and
//! `random` (the intermittent pattern). [`FaultRandomization`] reproduces
//! that by default and generalises the joint and the fault model.

use rand::Rng;
use serde::de::{self, Deserializer};
use serde::{Deserialize, Serialize, Serializer};

use super::tagged::{self, Params, Tagged};

use super::{FaultModel, FaultSchedule, JointFault, DEFAULT_SWITCH_STEP};
use crate::error::Result;
use crate::CoreError;

/// Number of arm joints of the Panda (`panda_joint1..7`).
pub const ARM_JOINTS: usize = 7;

/// Length of [`privileged_features`]: a one-hot of the faulted arm joint (7)
/// and an is-active flag (1).
pub const PRIVILEGED_FEATURES: usize = ARM_JOINTS + 1;

/// A training episode's fault mode (the authors' names in brackets).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultMode {
    /// No fault (`working`).
    Working,
    /// Fault active at every step (`not_working`).
    Always,
    /// Fault active from the switch step on (`half_time`).
    SecondHalf,
    /// The authors' intermittent pattern (`random`).
    Intermittent,
    /// Fault active until the switch step, then the joint works (the paper's
    /// "works second half"; not in the authors' training mix).
    FirstHalf,
    /// A fault that strikes during the motion and stays
    /// ([`FaultSchedule::onset`]; not in the authors' training mix).
    Onset,
}

impl FaultMode {
    /// The schedule of this mode, `switch` (control steps) being the first
    /// faulty step of [`FaultMode::SecondHalf`]; `None` for
    /// [`FaultMode::Working`].
    pub fn schedule(self, switch: u32) -> Option<FaultSchedule> {
        match self {
            FaultMode::Working => None,
            FaultMode::Always => Some(FaultSchedule::Always),
            FaultMode::SecondHalf => Some(FaultSchedule::SecondHalf { switch }),
            FaultMode::Intermittent => Some(FaultSchedule::Intermittent),
            FaultMode::FirstHalf => Some(FaultSchedule::FirstHalf { switch }),
            FaultMode::Onset => Some(FaultSchedule::onset()),
        }
    }
}

/// Relative weights of the [`FaultMode`]s (any non-negative numbers; each
/// mode is drawn with probability weight / sum). Default: 1 each (uniform,
/// as the authors).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModeWeights {
    /// Weight of [`FaultMode::Working`].
    pub working: f64,
    /// Weight of [`FaultMode::Always`].
    pub always: f64,
    /// Weight of [`FaultMode::SecondHalf`].
    pub second_half: f64,
    /// Weight of [`FaultMode::Intermittent`].
    pub intermittent: f64,
    /// Weight of [`FaultMode::FirstHalf`] (default 0: not the authors').
    pub first_half: f64,
    /// Weight of [`FaultMode::Onset`] (default 0: not the authors').
    pub onset: f64,
}

impl Default for ModeWeights {
    fn default() -> Self {
        Self {
            working: 1.0,
            always: 1.0,
            second_half: 1.0,
            intermittent: 1.0,
            first_half: 0.0,
            onset: 0.0,
        }
    }
}

impl ModeWeights {
    /// Every schedule of the evaluation and no fault, each equally likely.
    pub const EVERY_SCHEDULE: Self = Self {
        working: 1.0,
        always: 1.0,
        second_half: 1.0,
        intermittent: 1.0,
        first_half: 1.0,
        onset: 1.0,
    };

    // The authors' four first, so that their default draws are unchanged.
    fn pairs(&self) -> [(FaultMode, f64, &'static str); 6] {
        [
            (FaultMode::Working, self.working, "working"),
            (FaultMode::Always, self.always, "always"),
            (FaultMode::SecondHalf, self.second_half, "second_half"),
            (FaultMode::Intermittent, self.intermittent, "intermittent"),
            (FaultMode::FirstHalf, self.first_half, "first_half"),
            (FaultMode::Onset, self.onset, "onset"),
        ]
    }
}

/// A fault model to draw from. In YAML: `{ stuck_at: 0.0 }`, `locked`,
/// `limp`, `{ weak: { min: 0.0, max: 0.5 } }`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModelChoice {
    /// [`FaultModel::StuckAt`] at this position (rad).
    StuckAt(f64),
    /// [`FaultModel::Locked`].
    Locked,
    /// [`FaultModel::Limp`].
    Limp,
    /// [`FaultModel::Weak`] with the effort scale drawn uniformly in `[min, max]`.
    Weak {
        /// Lowest effort scale, in [0, 1].
        min: f64,
        /// Highest effort scale, in [`min`, 1].
        max: f64,
    },
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WeakRange {
    min: f64,
    max: f64,
}

impl Tagged for ModelChoice {
    const WHAT: &'static str = "a fault model choice";
    const NAMES: &'static [&'static str] = FaultModel::NAMES;

    fn from_parts<'de, P: Params<'de>>(
        name: &str,
        params: P,
    ) -> std::result::Result<Self, P::Error> {
        Ok(match name {
            "locked" => params.none().map(|()| ModelChoice::Locked)?,
            "limp" => params.none().map(|()| ModelChoice::Limp)?,
            "stuck_at" => ModelChoice::StuckAt(params.read()?),
            "weak" => {
                let WeakRange { min, max } = params.read()?;
                ModelChoice::Weak { min, max }
            }
            other => return Err(de::Error::unknown_variant(other, FaultModel::NAMES)),
        })
    }
}

impl<'de> Deserialize<'de> for ModelChoice {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        tagged::deserialize(deserializer)
    }
}

impl Serialize for ModelChoice {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match *self {
            ModelChoice::Locked => tagged::serialize::<_, ()>(s, "locked", None),
            ModelChoice::Limp => tagged::serialize::<_, ()>(s, "limp", None),
            ModelChoice::StuckAt(v) => tagged::serialize(s, "stuck_at", Some(&v)),
            ModelChoice::Weak { min, max } => {
                tagged::serialize(s, "weak", Some(&WeakRange { min, max }))
            }
        }
    }
}

impl ModelChoice {
    /// Draws the fault model.
    pub fn sample(&self, rng: &mut impl Rng) -> FaultModel {
        match *self {
            ModelChoice::StuckAt(v) => FaultModel::StuckAt(v),
            ModelChoice::Locked => FaultModel::Locked,
            ModelChoice::Limp => FaultModel::Limp,
            ModelChoice::Weak { min, max } if max > min => {
                FaultModel::Weak(rng.random_range(min..=max))
            }
            ModelChoice::Weak { min, .. } => FaultModel::Weak(min),
        }
    }
}

/// How training draws each episode's fault.
///
/// ```yaml
/// weights: { working: 1, always: 1, second_half: 1, intermittent: 1 }
/// joints: [0, 1, 2, 3, 4, 5, 6]          # arm-joint indices, 0 = panda_joint1
/// models: [ { stuck_at: 0.0 }, locked, limp, { weak: { min: 0.0, max: 0.5 } } ]
/// switch_step: 255
/// ```
///
/// Every field has a default; the defaults are the authors' setup.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaultRandomization {
    /// Relative weights of the modes (default uniform).
    pub weights: ModeWeights,
    /// Arm-joint indices (0-based, 0 = `panda_joint1`, < 7) the faulty joint
    /// is drawn from, uniformly (default `[2]`, `panda_joint3`).
    pub joints: Vec<usize>,
    /// Fault models drawn from, uniformly (default `[{ stuck_at: 0.0 }]`).
    pub models: Vec<ModelChoice>,
    /// First faulty step of [`FaultMode::SecondHalf`], in control steps (default 255).
    pub switch_step: u32,
}

impl Default for FaultRandomization {
    fn default() -> Self {
        Self {
            weights: ModeWeights::default(),
            joints: vec![2],
            models: vec![ModelChoice::StuckAt(0.0)],
            switch_step: DEFAULT_SWITCH_STEP,
        }
    }
}

fn invalid(field: impl Into<String>, value: impl ToString, reason: &str) -> CoreError {
    CoreError::InvalidValue {
        field: field.into(),
        value: value.to_string(),
        reason: reason.to_owned(),
    }
}

impl FaultRandomization {
    /// The authors' setup generalised to every arm joint, the four models
    /// (`stuck_at: 0.0`, `locked`, `limp`, `weak` in [0, 0.5]) and every
    /// schedule of the evaluation (the paper's four, `first_half` and
    /// `onset`) besides no fault, each mode equally likely.
    pub fn all_joints_all_models() -> Self {
        Self {
            weights: ModeWeights::EVERY_SCHEDULE,
            joints: (0..ARM_JOINTS).collect(),
            models: vec![
                ModelChoice::StuckAt(0.0),
                ModelChoice::Locked,
                ModelChoice::Limp,
                ModelChoice::Weak { min: 0.0, max: 0.5 },
            ],
            ..Self::default()
        }
    }

    /// Checks the config: weights finite, non-negative and not all zero;
    /// `joints` and `models` non-empty; joint indices < 7; `stuck_at`
    /// finite; `weak` bounds with `0 ≤ min ≤ max ≤ 1`. Errors are
    /// [`CoreError::InvalidValue`] naming the field (`weights.always`,
    /// `joints[1]`, `models[0].weak.max`, ...).
    pub fn validate(&self) -> Result<()> {
        let pairs = self.weights.pairs();
        for (_, w, name) in pairs {
            if !(w.is_finite() && w >= 0.0) {
                return Err(invalid(
                    format!("weights.{name}"),
                    w,
                    "must be finite and non-negative",
                ));
            }
        }
        if pairs.iter().map(|p| p.1).sum::<f64>() <= 0.0 {
            return Err(invalid(
                "weights",
                "all 0",
                "at least one mode needs a positive weight",
            ));
        }
        if self.joints.is_empty() {
            return Err(invalid(
                "joints",
                "[]",
                "needs at least one arm-joint index",
            ));
        }
        if let Some((i, j)) = self
            .joints
            .iter()
            .enumerate()
            .find(|(_, &j)| j >= ARM_JOINTS)
        {
            return Err(invalid(
                format!("joints[{i}]"),
                j,
                "arm-joint indices are 0..=6",
            ));
        }
        if self.models.is_empty() {
            return Err(invalid("models", "[]", "needs at least one fault model"));
        }
        for (i, m) in self.models.iter().enumerate() {
            match *m {
                ModelChoice::StuckAt(v) if !v.is_finite() => {
                    return Err(invalid(
                        format!("models[{i}].stuck_at"),
                        v,
                        "must be finite",
                    ));
                }
                ModelChoice::Weak { min, .. } if !(0.0..=1.0).contains(&min) => {
                    return Err(invalid(
                        format!("models[{i}].weak.min"),
                        min,
                        "must be within [0, 1]",
                    ));
                }
                ModelChoice::Weak { min, max } if !(min..=1.0).contains(&max) => {
                    return Err(invalid(
                        format!("models[{i}].weak.max"),
                        max,
                        "must be within [min, 1]",
                    ));
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Draws an episode's mode by the weights (all-zero or invalid weights
    /// give [`FaultMode::Working`]).
    pub fn sample_mode(&self, rng: &mut impl Rng) -> FaultMode {
        let pairs = self
            .weights
            .pairs()
            .map(|(m, w, _)| (m, if w > 0.0 && w.is_finite() { w } else { 0.0 }));
        let total: f64 = pairs.iter().map(|p| p.1).sum();
        if total <= 0.0 {
            return FaultMode::Working;
        }
        let mut u = rng.random::<f64>() * total;
        for (mode, w) in pairs {
            if u < w {
                return mode;
            }
            u -= w;
        }
        // Rounding: the last mode with a positive weight.
        pairs
            .iter()
            .rev()
            .find(|p| p.1 > 0.0)
            .map_or(FaultMode::Working, |p| p.0)
    }

    /// Draws an episode's fault: `None` for a working episode, else the
    /// arm-joint index (0-based, 0 = `panda_joint1`) and its fault. Draws the
    /// mode, then the joint, then the model, each from `rng`. An empty
    /// `joints` or `models` list gives `None` (see [`FaultRandomization::validate`]).
    pub fn sample(&self, rng: &mut impl Rng) -> Option<(usize, JointFault)> {
        let schedule = self.sample_mode(rng).schedule(self.switch_step)?;
        if self.joints.is_empty() || self.models.is_empty() {
            return None;
        }
        let joint = self.joints[rng.random_range(0..self.joints.len())];
        let model = self.models[rng.random_range(0..self.models.len())].sample(rng);
        Some((joint, JointFault { model, schedule }))
    }
}

/// The critic's privileged fault input (the actor never sees it: the fault is
/// hidden from the policy), [`PRIVILEGED_FEATURES`] values:
///
/// - `[0..7]`: one-hot of the arm joint carrying this episode's fault
///   (`faulted_joint`, 0 = `panda_joint1`), all 0 in a working episode or
///   for an index ≥ 7;
/// - `[7]`: 1 while that fault is active at this step
///   ([`crate::fault::FaultyDriver::is_fault_active`]), else 0.
///
/// ```
/// use ftc_core::fault::privileged_features;
/// assert_eq!(privileged_features(Some(2), true), [0., 0., 1., 0., 0., 0., 0., 1.]);
/// assert_eq!(privileged_features(None, false), [0.; 8]);
/// ```
pub fn privileged_features(
    faulted_joint: Option<usize>,
    active: bool,
) -> [f32; PRIVILEGED_FEATURES] {
    let mut f = [0.0; PRIVILEGED_FEATURES];
    if let Some(j) = faulted_joint.filter(|&j| j < ARM_JOINTS) {
        f[j] = 1.0;
        f[ARM_JOINTS] = if active { 1.0 } else { 0.0 };
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn default_is_the_authors_setup() {
        let r = FaultRandomization::default();
        r.validate().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let n = 8000;
        let mut counts = [0usize; 4];
        for _ in 0..n {
            match r.sample(&mut rng) {
                None => counts[0] += 1,
                Some((joint, fault)) => {
                    assert_eq!(joint, 2);
                    assert_eq!(fault.model, FaultModel::StuckAt(0.0));
                    counts[match fault.schedule {
                        FaultSchedule::Always => 1,
                        FaultSchedule::SecondHalf { switch: 255 } => 2,
                        FaultSchedule::Intermittent => 3,
                        other => panic!("{other:?}"),
                    }] += 1;
                }
            }
        }
        for c in counts {
            let p = c as f64 / n as f64;
            assert!((p - 0.25).abs() < 0.025, "{counts:?}");
        }
    }

    #[test]
    fn weights_select_modes() {
        let r = FaultRandomization {
            weights: ModeWeights {
                working: 0.0,
                always: 0.0,
                second_half: 0.0,
                intermittent: 2.0,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..100 {
            assert_eq!(
                r.sample(&mut rng).unwrap().1.schedule,
                FaultSchedule::Intermittent
            );
        }
    }

    #[test]
    fn all_joints_all_models_draws_everything_within_bounds() {
        let r = FaultRandomization::all_joints_all_models();
        r.validate().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut joints = [false; ARM_JOINTS];
        let mut kinds = [false; 4];
        let mut schedules = std::collections::BTreeSet::new();
        for _ in 0..2000 {
            if let Some((j, f)) = r.sample(&mut rng) {
                joints[j] = true;
                f.validate().unwrap();
                schedules.insert(f.schedule.name());
                kinds[match f.model {
                    FaultModel::StuckAt(v) => {
                        assert_eq!(v, 0.0);
                        0
                    }
                    FaultModel::Locked => 1,
                    FaultModel::Limp => 2,
                    FaultModel::Weak(s) => {
                        assert!((0.0..=0.5).contains(&s));
                        3
                    }
                }] = true;
            }
        }
        assert!(joints.iter().all(|&x| x) && kinds.iter().all(|&x| x));
        let want: std::collections::BTreeSet<_> = [
            "always",
            "first_half",
            "second_half",
            "intermittent",
            "onset",
        ]
        .into();
        assert_eq!(schedules, want);
    }

    #[test]
    fn sampling_is_deterministic_for_a_seed() {
        let r = FaultRandomization::all_joints_all_models();
        let draw = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..50).map(|_| r.sample(&mut rng)).collect::<Vec<_>>()
        };
        assert_eq!(draw(5), draw(5));
    }

    #[test]
    fn yaml_config_parses_with_defaults() {
        let r: FaultRandomization = serde_yaml::from_str(
            "weights: { first_half: 1, onset: 1 }\njoints: [0, 1, 2, 3, 4, 5, 6]\nmodels: [ { stuck_at: 0.0 }, locked, limp, { weak: { min: 0.0, max: 0.5 } } ]\n",
        )
        .unwrap();
        assert_eq!(r, FaultRandomization::all_joints_all_models());
        let r: FaultRandomization = serde_yaml::from_str("weights: { working: 3 }\n").unwrap();
        assert_eq!(r.weights.working, 3.0);
        assert_eq!(r.weights.always, 1.0);
        assert!(serde_yaml::from_str::<FaultRandomization>("joint: [1]\n").is_err());
        let text = serde_yaml::to_string(&FaultRandomization::all_joints_all_models()).unwrap();
        assert_eq!(
            serde_yaml::from_str::<FaultRandomization>(&text).unwrap(),
            FaultRandomization::all_joints_all_models()
        );
    }

    #[test]
    fn validate_names_the_bad_field_and_value() {
        let field = |r: FaultRandomization| match r.validate() {
            Err(CoreError::InvalidValue { field, value, .. }) => format!("{field}={value}"),
            other => panic!("{other:?}"),
        };
        let base = FaultRandomization::default;
        assert_eq!(
            field(FaultRandomization {
                joints: vec![2, 7],
                ..base()
            }),
            "joints[1]=7"
        );
        assert_eq!(
            field(FaultRandomization {
                joints: vec![],
                ..base()
            }),
            "joints=[]"
        );
        assert_eq!(
            field(FaultRandomization {
                models: vec![],
                ..base()
            }),
            "models=[]"
        );
        assert_eq!(
            field(FaultRandomization {
                models: vec![ModelChoice::Weak { min: 0.4, max: 0.2 }],
                ..base()
            }),
            "models[0].weak.max=0.2"
        );
        assert_eq!(
            field(FaultRandomization {
                weights: ModeWeights {
                    always: -1.0,
                    ..Default::default()
                },
                ..base()
            }),
            "weights.always=-1"
        );
        let zero = ModeWeights {
            working: 0.0,
            always: 0.0,
            second_half: 0.0,
            intermittent: 0.0,
            first_half: 0.0,
            onset: 0.0,
        };
        assert_eq!(
            field(FaultRandomization {
                weights: zero,
                ..base()
            }),
            "weights=all 0"
        );
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert_eq!(
            FaultRandomization {
                weights: zero,
                ..base()
            }
            .sample(&mut rng),
            None
        );
    }

    #[test]
    fn privileged_features_are_a_one_hot_and_a_flag() {
        assert_eq!(
            privileged_features(Some(0), false),
            [1., 0., 0., 0., 0., 0., 0., 0.]
        );
        assert_eq!(
            privileged_features(Some(6), true),
            [0., 0., 0., 0., 0., 0., 1., 1.]
        );
        assert_eq!(
            privileged_features(Some(8), true),
            [0.; PRIVILEGED_FEATURES]
        );
        assert_eq!(privileged_features(None, true), [0.; PRIVILEGED_FEATURES]);
    }
}
