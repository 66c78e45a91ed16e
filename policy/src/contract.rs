//! [`PolicyContract`]: what a policy file promises about the task it was
//! trained on (ONNX `metadata_props`, written by `training/ppo.py`'s
//! `policy_contract`), and its check against the task in use.
//!
//! Deployment stacks fail most often on exactly these (docs/facts.md §6): joint
//! order, action scale, control period, observation scaling. Each mismatch is
//! its own [`PolicyError`] variant carrying both values.

use std::path::{Path, PathBuf};

use ftc_core::config::TaskConfig;
use ftc_core::controller::{ik_config_version, IkBaselineConfig};
use ftc_core::driver::JointLimits;
use ftc_core::physics::NUM_JOINTS;
use ftc_core::task::{
    policy_input_dim, ActionInterface, ACTION_DIM, HISTORY_LAYOUT, MAX_HISTORY_FRAMES,
};
use serde::{Deserialize, Serialize};

use crate::error::{PolicyError, Result};

/// The contract version this crate reads (`contract_version` in the metadata).
pub const CONTRACT_VERSION: &str = "ftc-policy/1";

/// The observation terms of ftc-core's observation, in order, with their
/// offsets and sizes: [`ftc_core::task::OBS_TERMS`], the one layout.
pub use ftc_core::task::OBS_TERMS;

/// How the trainer maps an action onto the joint targets (the contract's
/// `action_mapping`, in words) with the `increment` interface.
pub const ACTION_MAPPING: &str =
    "target += speed_scale * control_period_s * clamp(a, -clip, clip) * action_scale";

/// The contract's `action_mapping` with the `residual` interface.
pub const RESIDUAL_ACTION_MAPPING: &str =
    "target = base_target + c, c += smoothing * (residual_scale * clamp(a, -clip, clip) - c) each step, c = 0 at reset (arm rad, fingers m; smoothing 1 unless the interface names it)";

/// The `action_mapping` text of `interface`.
pub fn action_mapping(interface: &ActionInterface) -> &'static str {
    match interface {
        ActionInterface::Increment => ACTION_MAPPING,
        ActionInterface::Residual(_) => RESIDUAL_ACTION_MAPPING,
    }
}

/// What the trainer bakes into the graph in front of the actor (the
/// contract's `obs_normalization`, in words).
pub const OBS_NORMALIZATION: &str = "baked into the graph (running mean/std, clipped)";

/// The version of the task file at `path` ([`ftc_core::task::task_version`]:
/// the parsed task config and both URDFs, so comments do not count), as the
/// trainer stamps it into a policy's `task_version`.
pub fn task_version_of_file(path: &Path) -> Result<String> {
    Ok(ftc_core::task::task_version_of_file(path)?)
}

/// One term of the observation layout, as the trainer describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsTerm {
    /// Term name (`joint_pos`, ...).
    pub name: String,
    /// Number of values.
    pub size: usize,
    /// Its scale: a number, or a formula as text (`2*(q-lower)/(upper-lower)-1`).
    #[serde(default)]
    pub scale: serde_json::Value,
    /// Lower joint limits used for the scaling (`joint_pos` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<Vec<f64>>,
    /// Upper joint limits used for the scaling (`joint_pos` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<Vec<f64>>,
    /// What the values mean, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub meaning: Option<String>,
}

/// The observation layout (`obs_layout`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsLayout {
    /// Every value is clamped to ±clip.
    pub clip: f64,
    /// The terms, in order.
    pub terms: Vec<ObsTerm>,
}

/// The deployment contract of a policy file: its ONNX `metadata_props`, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyContract {
    /// The file it was read from.
    pub file: PathBuf,
    /// `contract_version` (`ftc-policy/1`).
    pub contract_version: String,
    /// `task_version`: see [`task_version_of_file`].
    pub task_version: String,
    /// `obs_dim`: the length of the policy's input (the observation, or its history).
    pub obs_dim: usize,
    /// `history_frames`: frames of memory the input holds
    /// ([`ftc_core::task::ObservationHistory`]); absent: 0, the observation
    /// alone (every policy written before memory).
    pub history_frames: usize,
    /// `action_dim`.
    pub action_dim: usize,
    /// `joint_names`, in action order.
    pub joint_names: Vec<String>,
    /// `obs_layout`.
    pub obs_layout: ObsLayout,
    /// `action_scale`.
    pub action_scale: f64,
    /// `control_period_s`, s.
    pub control_period_s: f64,
    /// `action_clip`, when stated.
    pub action_clip: Option<f64>,
    /// `speed_scales` (one per joint), when stated.
    pub speed_scales: Option<Vec<f64>>,
    /// `action_interface` (absent: `increment`, the interface of every
    /// policy written before it was stated).
    pub action_interface: ActionInterface,
    /// `residual_base_config`: the version of the IK settings a residual
    /// policy's base ran with ([`ik_config_version`]).
    pub residual_base_config: Option<String>,
    /// `trained_with`: how it was trained (reward, faults, steps, seed, ...); not checked.
    pub trained_with: serde_json::Value,
    /// Every metadata entry as stored, the keys above included.
    pub raw: Vec<(String, String)>,
}

/// The observation layout of task `cfg` as a policy's contract states it:
/// the terms of [`OBS_TERMS`], each with its scale, the joint limits
/// (`limits`) the positions are scaled over, and what the others mean.
pub fn obs_layout(cfg: &TaskConfig, limits: &[JointLimits; NUM_JOINTS]) -> ObsLayout {
    let terms = OBS_TERMS
        .iter()
        .map(|t| {
            let (scale, meaning) = match t.name {
                "joint_pos" => (serde_json::json!("2*(q-lower)/(upper-lower)-1"), None),
                "joint_vel" => (serde_json::json!(cfg.observation.velocity_scale), None),
                "to_target" => (
                    serde_json::json!(1.0),
                    Some("drawer grasp point - robot grasp point, world frame, m"),
                ),
                "drawer_pos" => (serde_json::json!(1.0), Some("drawer joint position, m")),
                "drawer_vel" => (serde_json::json!(1.0), Some("drawer joint velocity, m/s")),
                other => unreachable!("observation term {other} has no contract entry"),
            };
            let joint_pos = t.name == "joint_pos";
            ObsTerm {
                name: t.name.to_owned(),
                size: t.size,
                scale,
                lower: joint_pos.then(|| limits.iter().map(|l| l.lower).collect()),
                upper: joint_pos.then(|| limits.iter().map(|l| l.upper).collect()),
                meaning: meaning.map(str::to_owned),
            }
        })
        .collect();
    ObsLayout {
        clip: cfg.observation.clip,
        terms,
    }
}

/// The contract a trainer writes into the `metadata_props` of a policy it
/// exports for task `cfg` (task file version `task_version`, robot joint
/// `limits`), acting through `interface` on an input of `history_frames`
/// frames (0: the observation alone), with `trained_with` (how it was
/// trained: a JSON object) as given. Every value is a string; [`PolicyContract::from_metadata`] reads
/// them back and [`PolicyContract::check_against`] accepts them for this task.
pub fn contract_metadata(
    cfg: &TaskConfig,
    limits: &[JointLimits; NUM_JOINTS],
    task_version: &str,
    interface: &ActionInterface,
    history_frames: usize,
    trained_with: &serde_json::Value,
) -> Result<Vec<(String, String)>> {
    let a = &cfg.action;
    let n_arm = cfg.robot.arm_joints.len();
    let speed: Vec<f64> = (0..NUM_JOINTS)
        .map(|i| {
            if i < n_arm {
                a.arm_speed_scale
            } else {
                a.finger_speed_scale
            }
        })
        .collect();
    let mut entries = vec![
        ("contract_version", CONTRACT_VERSION.to_owned()),
        ("task_version", task_version.to_owned()),
        ("obs_dim", policy_input_dim(history_frames).to_string()),
        ("action_dim", ACTION_DIM.to_string()),
        ("joint_names", json_text(&cfg.joint_names().to_vec())),
        ("obs_layout", json_text(&obs_layout(cfg, limits))),
        ("obs_normalization", OBS_NORMALIZATION.to_owned()),
        ("action_scale", float_text(a.action_scale)),
        ("action_clip", float_text(a.clip)),
        ("speed_scales", json_text(&speed)),
        ("action_mapping", action_mapping(interface).to_owned()),
        ("action_interface", interface.spec()),
        ("control_period_s", float_text(cfg.timing.control_dt_s())),
        ("trained_with", trained_with.to_string()),
    ];
    if history_frames > 0 {
        entries.push(("history_frames", history_frames.to_string()));
        entries.push(("history_layout", HISTORY_LAYOUT.to_owned()));
    }
    if let ActionInterface::Residual(_) = interface {
        let ik = IkBaselineConfig::shipped()?;
        entries.push(("residual_base_config", ik_config_version(&ik)));
    }
    Ok(entries
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect())
}

/// A float as the shortest text that reads back exactly, with a `.0` on
/// whole numbers (as Python's `repr`, which the trainer used to write).
fn float_text(x: f64) -> String {
    format!("{x:?}")
}

/// A contract value as JSON text.
fn json_text<T: Serialize>(value: &T) -> String {
    serde_json::to_string(value).expect("contract values serialise")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

impl PolicyContract {
    /// Parses the contract from metadata entries `(key, value)` of the file `file`.
    pub fn from_metadata<K, V>(
        file: &Path,
        entries: impl IntoIterator<Item = (K, V)>,
    ) -> Result<Self>
    where
        K: Into<String>,
        V: Into<String>,
    {
        let raw: Vec<(String, String)> = entries
            .into_iter()
            .map(|(k, v)| (k.into(), v.into()))
            .collect();
        let get = |key: &'static str| -> Result<&str> {
            raw.iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str())
                .ok_or_else(|| PolicyError::MissingMetadata {
                    path: file.to_path_buf(),
                    key,
                    present: if raw.is_empty() {
                        "none".into()
                    } else {
                        raw.iter()
                            .map(|(k, _)| k.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    },
                })
        };
        let opt = |key: &'static str| raw.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        let bad = |key: &'static str, value: &str, reason: String| PolicyError::BadMetadata {
            path: file.to_path_buf(),
            key,
            value: value.to_string(),
            reason,
        };
        let int = |key: &'static str| -> Result<usize> {
            let v = get(key)?;
            v.trim()
                .parse()
                .map_err(|e: std::num::ParseIntError| bad(key, v, e.to_string()))
        };
        let float_of = |key: &'static str, v: &str| -> Result<f64> {
            let x: f64 = v
                .trim()
                .parse()
                .map_err(|e: std::num::ParseFloatError| bad(key, v, e.to_string()))?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(bad(key, v, "must be finite".into()))
            }
        };
        fn json<T: serde::de::DeserializeOwned>(
            key: &'static str,
            v: &str,
            bad: &dyn Fn(&'static str, &str, String) -> PolicyError,
        ) -> Result<T> {
            serde_json::from_str(v).map_err(|e| bad(key, v, e.to_string()))
        }

        let speed_scales: Option<Vec<f64>> = opt("speed_scales")
            .map(|v| json("speed_scales", v, &bad))
            .transpose()?;
        let action_interface = match opt("action_interface") {
            None => ActionInterface::Increment,
            Some(v) => {
                ActionInterface::parse(v).map_err(|e| bad("action_interface", v, e.to_string()))?
            }
        };
        let residual_base_config = opt("residual_base_config").map(str::to_owned);
        if matches!(action_interface, ActionInterface::Residual(_))
            && residual_base_config.is_none()
        {
            return Err(PolicyError::MissingMetadata {
                path: file.to_path_buf(),
                key: "residual_base_config",
                present: raw
                    .iter()
                    .map(|(k, _)| k.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        Ok(Self {
            file: file.to_path_buf(),
            contract_version: get("contract_version")?.to_string(),
            task_version: get("task_version")?.to_string(),
            obs_dim: int("obs_dim")?,
            history_frames: match opt("history_frames") {
                None => 0,
                Some(v) => match v.trim().parse::<usize>() {
                    Ok(k) if (1..=MAX_HISTORY_FRAMES).contains(&k) => k,
                    _ => {
                        return Err(bad(
                            "history_frames",
                            v,
                            format!("expected 1 to {MAX_HISTORY_FRAMES} frames"),
                        ))
                    }
                },
            },
            action_dim: int("action_dim")?,
            joint_names: json("joint_names", get("joint_names")?, &bad)?,
            obs_layout: json("obs_layout", get("obs_layout")?, &bad)?,
            action_scale: float_of("action_scale", get("action_scale")?)?,
            control_period_s: float_of("control_period_s", get("control_period_s")?)?,
            action_clip: opt("action_clip")
                .map(|v| float_of("action_clip", v))
                .transpose()?,
            speed_scales,
            action_interface,
            residual_base_config,
            trained_with: json("trained_with", get("trained_with")?, &bad)?,
            raw,
        })
    }

    /// Checks the contract against the task `cfg` whose task file has version
    /// `task_version` (see [`task_version_of_file`]): contract version, task
    /// version, observation and action lengths, joint names and order, action
    /// scale, control period, and (when the policy states them) action clip,
    /// speed scales and the observation layout's terms, clip and velocity
    /// scale. Returns the first mismatch.
    pub fn check_against(&self, cfg: &TaskConfig, task_version: &str) -> Result<()> {
        let path = || self.file.clone();
        if self.contract_version != CONTRACT_VERSION {
            return Err(PolicyError::ContractVersion {
                path: path(),
                policy: self.contract_version.clone(),
                runtime: CONTRACT_VERSION.into(),
            });
        }
        if self.task_version != task_version {
            return Err(PolicyError::TaskVersion {
                path: path(),
                policy: self.task_version.clone(),
                task: task_version.into(),
            });
        }
        if self.obs_dim != self.input_dim() {
            return Err(PolicyError::ObsDim {
                path: path(),
                policy: self.obs_dim,
                task: self.input_dim(),
            });
        }
        if self.action_dim != ACTION_DIM {
            return Err(PolicyError::ActionDim {
                path: path(),
                policy: self.action_dim,
                task: ACTION_DIM,
            });
        }
        let task_joints: Vec<String> = cfg.joint_names().iter().map(|s| s.to_string()).collect();
        if self.joint_names != task_joints {
            let n = self.joint_names.len().max(task_joints.len());
            let index = (0..n)
                .find(|&i| self.joint_names.get(i) != task_joints.get(i))
                .unwrap_or(0);
            return Err(PolicyError::JointNames {
                path: path(),
                index,
                policy: self.joint_names.clone(),
                task: task_joints,
            });
        }
        if !close(self.action_scale, cfg.action.action_scale) {
            return Err(PolicyError::ActionScale {
                path: path(),
                policy: self.action_scale,
                task: cfg.action.action_scale,
            });
        }
        let dt = cfg.timing.control_dt_s();
        if !close(self.control_period_s, dt) {
            return Err(PolicyError::ControlPeriod {
                path: path(),
                policy: self.control_period_s,
                task: dt,
            });
        }
        if let Some(clip) = self.action_clip {
            if !close(clip, cfg.action.clip) {
                return Err(PolicyError::ActionClip {
                    path: path(),
                    policy: clip,
                    task: cfg.action.clip,
                });
            }
        }
        if let Some(speeds) = &self.speed_scales {
            let task: [f64; NUM_JOINTS] = std::array::from_fn(|i| {
                if i < 7 {
                    cfg.action.arm_speed_scale
                } else {
                    cfg.action.finger_speed_scale
                }
            });
            if speeds.len() != NUM_JOINTS {
                return Err(PolicyError::BadMetadata {
                    path: path(),
                    key: "speed_scales",
                    value: format!("{speeds:?}"),
                    reason: format!("expected {NUM_JOINTS} values"),
                });
            }
            if let Some(i) = (0..NUM_JOINTS).find(|&i| !close(speeds[i], task[i])) {
                return Err(PolicyError::SpeedScale {
                    path: path(),
                    index: i,
                    policy: speeds[i],
                    task: task[i],
                });
            }
        }
        self.check_residual_base()?;
        self.check_layout(cfg)
    }

    /// The length of the input this task gives a policy with the contract's
    /// `history_frames` ([`policy_input_dim`]).
    pub fn input_dim(&self) -> usize {
        policy_input_dim(self.history_frames)
    }

    /// A residual policy's base must run with the IK settings it was
    /// trained with: they are not in the task version.
    fn check_residual_base(&self) -> Result<()> {
        let Some(policy) = &self.residual_base_config else {
            return Ok(());
        };
        let here = ik_config_version(&IkBaselineConfig::shipped()?);
        if *policy != here {
            return Err(PolicyError::ResidualBaseConfig {
                path: self.file.clone(),
                policy: policy.clone(),
                here,
            });
        }
        Ok(())
    }

    fn check_layout(&self, cfg: &TaskConfig) -> Result<()> {
        let l = &self.obs_layout;
        let mismatch = |field: String, policy: String, task: String| PolicyError::ObsLayout {
            path: self.file.clone(),
            field,
            policy,
            task,
        };
        if !close(l.clip, cfg.observation.clip) {
            return Err(mismatch(
                "clip".into(),
                l.clip.to_string(),
                cfg.observation.clip.to_string(),
            ));
        }
        let names = |terms: &mut dyn Iterator<Item = (&str, usize)>| {
            terms
                .map(|(n, s)| format!("{n}[{s}]"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let policy_terms = names(&mut l.terms.iter().map(|t| (t.name.as_str(), t.size)));
        let task_terms = names(&mut OBS_TERMS.iter().map(|t| (t.name, t.size)));
        if policy_terms != task_terms {
            return Err(mismatch("terms".into(), policy_terms, task_terms));
        }
        let vel = &l.terms[1];
        let vs = cfg.observation.velocity_scale;
        match vel.scale.as_f64() {
            Some(s) if close(s, vs) => Ok(()),
            _ => Err(mismatch(
                "terms[1].scale (joint_vel)".into(),
                vel.scale.to_string(),
                vs.to_string(),
            )),
        }
    }

    /// Checks the joint limits the policy's `joint_pos` term was scaled with
    /// (when it states them) against the robot's `limits` (the URDF's; the
    /// task file's version does not cover the URDF).
    pub fn check_joint_limits(
        &self,
        joint_names: &[&str; NUM_JOINTS],
        limits: &[JointLimits; NUM_JOINTS],
    ) -> Result<()> {
        let Some(term) = self.obs_layout.terms.first() else {
            return Ok(());
        };
        let (Some(lo), Some(hi)) = (&term.lower, &term.upper) else {
            return Ok(());
        };
        if lo.len() != NUM_JOINTS || hi.len() != NUM_JOINTS {
            return Err(PolicyError::ObsLayout {
                path: self.file.clone(),
                field: "terms[0].lower/upper".into(),
                policy: format!("{} / {} values", lo.len(), hi.len()),
                task: format!("{NUM_JOINTS} values"),
            });
        }
        // The trainer exports f64 limits of the same URDF; a float32 round
        // trip on the way must not count as a change.
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-6;
        for i in 0..NUM_JOINTS {
            if !near(lo[i], limits[i].lower) || !near(hi[i], limits[i].upper) {
                return Err(PolicyError::JointLimits {
                    path: self.file.clone(),
                    joint: joint_names[i].to_string(),
                    policy_lower: lo[i],
                    policy_upper: hi[i],
                    lower: limits[i].lower,
                    upper: limits[i].upper,
                });
            }
        }
        Ok(())
    }

    /// The value of metadata key `key` as stored, if present.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.raw
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftc_core::task::OBS_DIM;

    /// The metadata a trainer writes for the shipped task ([`contract_metadata`],
    /// which `training/ppo.py` gets through the binding).
    pub(crate) fn good_entries(cfg: &TaskConfig, version: &str) -> Vec<(String, String)> {
        entries_for(cfg, version, &ActionInterface::Increment, 0)
    }

    /// The same for a policy acting through `interface` on `frames` frames of memory.
    fn entries_for(
        cfg: &TaskConfig,
        version: &str,
        interface: &ActionInterface,
        frames: usize,
    ) -> Vec<(String, String)> {
        let limits = *ftc_core::task::ObservationModel::new(cfg).unwrap().limits();
        let trained_with = serde_json::json!({"seed": 1});
        contract_metadata(cfg, &limits, version, interface, frames, &trained_with).unwrap()
    }

    #[test]
    fn a_residual_contract_names_its_base_and_refuses_other_ik_settings() {
        let cfg = TaskConfig::shipped().unwrap();
        let interface = ActionInterface::parse("residual:ik-fault-aware:0.1:0.01").unwrap();
        let meta = entries_for(&cfg, "task-v", &interface, 0);
        let c = PolicyContract::from_metadata(Path::new("p.onnx"), meta.clone()).unwrap();
        assert_eq!(c.action_interface, interface);
        assert_eq!(c.get("action_mapping"), Some(RESIDUAL_ACTION_MAPPING));
        c.check_against(&cfg, "task-v").unwrap();
        let e = check(with(&meta, "residual_base_config", "ik-config-fnv1a64:0")).unwrap_err();
        assert!(matches!(e, PolicyError::ResidualBaseConfig { .. }), "{e}");
        let without: Vec<_> = meta
            .iter()
            .filter(|(k, _)| k != "residual_base_config")
            .cloned()
            .collect();
        let e = PolicyContract::from_metadata(Path::new("p.onnx"), without).unwrap_err();
        assert!(e.to_string().contains("residual_base_config"), "{e}");
        // A policy written before the key existed is an increment policy.
        let old: Vec<_> = good_entries(&cfg, "task-v")
            .into_iter()
            .filter(|(k, _)| k != "action_interface")
            .collect();
        let c = PolicyContract::from_metadata(Path::new("p.onnx"), old).unwrap();
        assert_eq!(c.action_interface, ActionInterface::Increment);
    }

    #[test]
    fn a_policy_with_memory_states_its_frames_and_takes_their_length() {
        let cfg = TaskConfig::shipped().unwrap();
        let meta = entries_for(&cfg, "task-v", &ActionInterface::Increment, 8);
        let c = PolicyContract::from_metadata(Path::new("p.onnx"), meta.clone()).unwrap();
        assert_eq!((c.history_frames, c.obs_dim, c.input_dim()), (8, 256, 256));
        assert_eq!(c.get("history_layout"), Some(HISTORY_LAYOUT));
        c.check_against(&cfg, "task-v").unwrap();
        // The input length must be the frames', and the frames in range.
        let e = check(with(&meta, "obs_dim", &OBS_DIM.to_string())).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::ObsDim {
                    policy: 23,
                    task: 256,
                    ..
                }
            ),
            "{e}"
        );
        for bad in ["0", "65", "eight"] {
            let e = PolicyContract::from_metadata(
                Path::new("p.onnx"),
                with(&meta, "history_frames", bad),
            )
            .unwrap_err();
            assert!(e.to_string().contains("history_frames"), "{bad}: {e}");
        }
        // A policy without the key sees the observation alone.
        let c =
            PolicyContract::from_metadata(Path::new("p.onnx"), good_entries(&cfg, "t")).unwrap();
        assert_eq!((c.history_frames, c.input_dim()), (0, OBS_DIM));
    }

    #[test]
    fn the_written_layout_is_the_cores_with_its_scales_and_limits() {
        let cfg = TaskConfig::shipped().unwrap();
        let limits = *ftc_core::task::ObservationModel::new(&cfg)
            .unwrap()
            .limits();
        let layout = obs_layout(&cfg, &limits);
        let terms: Vec<(&str, usize)> = layout
            .terms
            .iter()
            .map(|t| (t.name.as_str(), t.size))
            .collect();
        let core: Vec<(&str, usize)> = OBS_TERMS.iter().map(|t| (t.name, t.size)).collect();
        assert_eq!(terms, core);
        assert_eq!(layout.terms[0].lower.as_ref().unwrap()[3], limits[3].lower);
        assert_eq!(
            layout.terms[1].scale.as_f64(),
            Some(cfg.observation.velocity_scale)
        );
        let meta = good_entries(&cfg, "task-v");
        let get = |k: &str| meta.iter().find(|(key, _)| key == k).unwrap().1.clone();
        assert_eq!(get("contract_version"), CONTRACT_VERSION);
        assert_eq!(get("obs_dim"), "23");
        assert_eq!(
            get("control_period_s").parse::<f64>().unwrap(),
            cfg.timing.control_dt_s()
        );
        let c = PolicyContract::from_metadata(Path::new("p.onnx"), meta).unwrap();
        c.check_joint_limits(&cfg.joint_names(), &limits).unwrap();
    }

    fn with(entries: &[(String, String)], key: &str, value: &str) -> Vec<(String, String)> {
        entries
            .iter()
            .map(|(k, v)| {
                (
                    k.clone(),
                    if k == key {
                        value.to_string()
                    } else {
                        v.clone()
                    },
                )
            })
            .collect()
    }

    fn check(entries: Vec<(String, String)>) -> Result<()> {
        let cfg = TaskConfig::shipped().unwrap();
        PolicyContract::from_metadata(Path::new("p.onnx"), entries)?.check_against(&cfg, "task-v")
    }

    #[test]
    fn the_trainers_metadata_passes() {
        let cfg = TaskConfig::shipped().unwrap();
        check(good_entries(&cfg, "task-v")).unwrap();
    }

    #[test]
    fn each_mismatch_is_its_own_error_with_both_values() {
        let cfg = TaskConfig::shipped().unwrap();
        let good = good_entries(&cfg, "task-v");
        let e = check(with(&good, "contract_version", "ftc-policy/0")).unwrap_err();
        assert!(
            matches!(e, PolicyError::ContractVersion { ref policy, .. } if policy == "ftc-policy/0"),
            "{e}"
        );
        let e = check(with(&good, "task_version", "task-w")).unwrap_err();
        assert!(
            matches!(e, PolicyError::TaskVersion { ref policy, ref task, .. } if policy == "task-w" && task == "task-v"),
            "{e}"
        );
        let e = check(with(&good, "obs_dim", "24")).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::ObsDim {
                    policy: 24,
                    task: 23,
                    ..
                }
            ),
            "{e}"
        );
        let e = check(with(&good, "action_dim", "8")).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::ActionDim {
                    policy: 8,
                    task: 9,
                    ..
                }
            ),
            "{e}"
        );
        let mut names: Vec<&str> = cfg.joint_names().to_vec();
        names.swap(2, 3);
        let e = check(with(
            &good,
            "joint_names",
            &serde_json::to_string(&names).unwrap(),
        ))
        .unwrap_err();
        assert!(matches!(e, PolicyError::JointNames { index: 2, .. }), "{e}");
        assert!(e.to_string().contains("panda_joint4"), "{e}");
        let e = check(with(&good, "action_scale", "5.0")).unwrap_err();
        assert!(
            matches!(e, PolicyError::ActionScale { policy, .. } if policy == 5.0),
            "{e}"
        );
        let e = check(with(&good, "control_period_s", "0.02")).unwrap_err();
        assert!(
            matches!(e, PolicyError::ControlPeriod { policy, .. } if policy == 0.02),
            "{e}"
        );
        let e = check(with(&good, "action_clip", "2.0")).unwrap_err();
        assert!(matches!(e, PolicyError::ActionClip { .. }), "{e}");
        let e = check(with(&good, "speed_scales", "[1,1,1,1,1,1,1,0.1,1]")).unwrap_err();
        assert!(matches!(e, PolicyError::SpeedScale { index: 8, .. }), "{e}");
        let layout = r#"{"clip": 5.0, "terms": [{"name": "joint_vel", "size": 9}, {"name": "joint_pos", "size": 9},
            {"name": "to_target", "size": 3}, {"name": "drawer_pos", "size": 1}, {"name": "drawer_vel", "size": 1}]}"#;
        let e = check(with(&good, "obs_layout", layout)).unwrap_err();
        assert!(
            matches!(e, PolicyError::ObsLayout { ref field, .. } if field == "terms"),
            "{e}"
        );
    }

    #[test]
    fn missing_and_malformed_keys_are_named() {
        let cfg = TaskConfig::shipped().unwrap();
        let good = good_entries(&cfg, "task-v");
        let without: Vec<_> = good
            .iter()
            .filter(|(k, _)| k != "joint_names")
            .cloned()
            .collect();
        let e = check(without).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::MissingMetadata {
                    key: "joint_names",
                    ..
                }
            ),
            "{e}"
        );
        let e = check(with(&good, "action_scale", "nan")).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::BadMetadata {
                    key: "action_scale",
                    ..
                }
            ),
            "{e}"
        );
        let e = check(with(&good, "joint_names", "panda_joint1")).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::BadMetadata {
                    key: "joint_names",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn joint_limits_of_the_scaling_are_checked() {
        let cfg = TaskConfig::shipped().unwrap();
        let good = good_entries(&cfg, "task-v");
        let lim = JointLimits {
            lower: -1.0,
            upper: 1.0,
            max_velocity: 1.0,
            max_effort: 1.0,
        };
        let limits = [lim; NUM_JOINTS];
        let mut lo = vec![-1.0; NUM_JOINTS];
        let layout = |lo: &[f64]| {
            serde_json::json!({"clip": 5.0, "terms": [
                {"name": "joint_pos", "size": 9, "lower": lo, "upper": vec![1.0; 9]},
                {"name": "joint_vel", "size": 9, "scale": 0.1},
                {"name": "to_target", "size": 3}, {"name": "drawer_pos", "size": 1}, {"name": "drawer_vel", "size": 1}]})
            .to_string()
        };
        let names = cfg.joint_names();
        let c = PolicyContract::from_metadata(
            Path::new("p.onnx"),
            with(&good, "obs_layout", &layout(&lo)),
        )
        .unwrap();
        c.check_joint_limits(&names, &limits).unwrap();
        lo[3] = -2.0;
        let c = PolicyContract::from_metadata(
            Path::new("p.onnx"),
            with(&good, "obs_layout", &layout(&lo)),
        )
        .unwrap();
        let e = c.check_joint_limits(&names, &limits).unwrap_err();
        assert!(
            matches!(e, PolicyError::JointLimits { ref joint, .. } if joint == "panda_joint4"),
            "{e}"
        );
    }
}
