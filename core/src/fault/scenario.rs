//! Fault scenario files: which joints fail, how and when, for one evaluation run.
//!
//! ```yaml
//! name: permanent
//! description: panda_joint3 stuck at 0 rad for the whole episode (the authors' fault)
//! faults:
//!   - joint: panda_joint3
//!     model: { stuck_at: 0.0 }      # or: locked | limp | { weak: 0.3 }
//!     schedule: always              # or first_half | second_half | intermittent | onset | { window: { start: 100, end: 200 } } ...
//! ```
//!
//! `faults` may be empty or absent (no fault) and may name several joints, each
//! at most once. The shipped scenarios live in `assets/scenarios/`; the paper's
//! five are [`PAPER_SCENARIOS`], and [`EVAL_SCENARIOS`] adds `fault_mid_motion`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{FaultModel, FaultSchedule, JointFault};
use crate::error::Result;
use crate::CoreError;

/// The paper's evaluation scenarios, in the order of its results table; each
/// is `assets/scenarios/<name>.yaml`, `stuck_at: 0.0` on `panda_joint3`:
///
/// - `no_fault`: no fault;
/// - `permanent`: active at every step;
/// - `intermittent`: the authors' random pattern ([`FaultSchedule::Intermittent`]);
/// - `works_first_half`: the joint works for steps < 255, the fault is active
///   from step 255 on ([`FaultSchedule::SecondHalf`]);
/// - `works_second_half`: the fault is active for steps < 255, the joint works
///   from step 255 on ([`FaultSchedule::FirstHalf`]).
pub const PAPER_SCENARIOS: [&str; 5] = [
    "no_fault",
    "permanent",
    "intermittent",
    "works_first_half",
    "works_second_half",
];

/// The evaluation's default set (`--scenarios all`): the paper's five
/// ([`PAPER_SCENARIOS`], in its order) and `fault_mid_motion`, the authors'
/// fault (`stuck_at: 0.0` on `panda_joint3`) striking during the motion at
/// a step drawn from 10 to 150 ([`FaultSchedule::Onset`]) and staying. The
/// paper's half-episode switch at step 255 comes after a fast controller
/// has finished; this one does not.
pub const EVAL_SCENARIOS: [&str; 6] = [
    "no_fault",
    "permanent",
    "intermittent",
    "works_first_half",
    "works_second_half",
    "fault_mid_motion",
];

/// The shipped scenario names a scenario-set name stands for: `paper` (the
/// paper's five, [`PAPER_SCENARIOS`]) or `all` ([`EVAL_SCENARIOS`]); `None`
/// for anything else (a list of names or files).
pub fn scenario_set(name: &str) -> Option<&'static [&'static str]> {
    match name.trim() {
        "paper" => Some(&PAPER_SCENARIOS),
        "all" => Some(&EVAL_SCENARIOS),
        _ => None,
    }
}

/// A fault scenario: a name, a description and the faults of some joints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (by convention the file's stem), e.g. `permanent`.
    pub name: String,
    /// One line for humans.
    #[serde(default)]
    pub description: String,
    /// The faulty joints; empty for no fault.
    #[serde(default)]
    pub faults: Vec<ScenarioFault>,
}

/// One entry of [`Scenario::faults`]: a joint and its fault.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFault {
    /// The joint's name, e.g. `panda_joint3`.
    pub joint: String,
    /// How the joint misbehaves while the fault is active.
    pub model: FaultModel,
    /// When the fault is active (control steps of the episode).
    pub schedule: FaultSchedule,
}

impl ScenarioFault {
    /// The fault, for [`crate::fault::FaultyDriver::set_fault`].
    pub fn fault(&self) -> JointFault {
        JointFault {
            model: self.model,
            schedule: self.schedule,
        }
    }
}

impl Scenario {
    /// A scenario without faults.
    pub fn no_fault() -> Self {
        Self {
            name: "no_fault".to_owned(),
            description: "no fault".to_owned(),
            faults: Vec::new(),
        }
    }

    /// Parses scenario YAML `text`; errors are [`CoreError::Yaml`] naming
    /// `path_for_errors` with the line and column of the problem. Does not
    /// check joint names or parameters: see [`Scenario::validate`].
    pub fn from_yaml_str(text: &str, path_for_errors: impl AsRef<Path>) -> Result<Self> {
        serde_yaml::from_str(text).map_err(|e| CoreError::yaml(path_for_errors.as_ref(), &e))
    }

    /// Reads and parses the scenario file `path` (not validated).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_yaml_str(&read(path)?, path)
    }

    /// Checks every fault's joint against `joint_names` (an unknown one gives
    /// [`CoreError::UnknownJoint`] listing the known ones), that no joint has
    /// two faults, and the parameters ([`JointFault::validate`]; errors are
    /// [`CoreError::InvalidValue`] with the field as `faults[i].model.weak`...).
    pub fn validate(&self, joint_names: &[&str]) -> Result<()> {
        self.check(joint_names).map_err(|(_, e)| e)
    }

    /// Parses `text` and validates it against `joint_names`. Every error names
    /// `path_for_errors` and a line: parse errors as in
    /// [`Scenario::from_yaml_str`], and validation errors as
    /// [`CoreError::Yaml`] at the offending entry (the line of the bad field
    /// within the fault, or of its `joint:` key; line 0 when the text's layout
    /// hides it), the message being that of the [`Scenario::validate`] error.
    pub fn load_str(
        text: &str,
        path_for_errors: impl AsRef<Path>,
        joint_names: &[&str],
    ) -> Result<Self> {
        let path = path_for_errors.as_ref();
        let scenario = Self::from_yaml_str(text, path)?;
        scenario.check(joint_names).map_err(|(index, err)| {
            let (line, column) = locate(text, scenario.faults.len(), index, &err);
            CoreError::Yaml {
                path: path.to_owned(),
                line,
                column,
                message: err.to_string(),
            }
        })?;
        Ok(scenario)
    }

    /// Reads, parses and validates the scenario file `path`, as
    /// [`Scenario::load_str`].
    pub fn load(path: impl AsRef<Path>, joint_names: &[&str]) -> Result<Self> {
        let path = path.as_ref();
        Self::load_str(&read(path)?, path, joint_names)
    }

    /// Loads and validates the shipped scenario `name`, i.e.
    /// [`crate::assets::asset`]`("scenarios/<name>.yaml")`, e.g. one of
    /// [`PAPER_SCENARIOS`]. A name with a path separator or `..` is refused.
    pub fn load_named(name: &str, joint_names: &[&str]) -> Result<Self> {
        if name.is_empty() || name.contains(['/', '\\']) || name.contains("..") {
            return Err(CoreError::InvalidValue {
                field: "scenario name".to_owned(),
                value: format!("{name:?}"),
                reason: "must be a plain file stem in assets/scenarios/".to_owned(),
            });
        }
        Self::load(
            crate::assets::asset(&format!("scenarios/{name}.yaml")),
            joint_names,
        )
    }

    /// Whether a scenario spec names a file (it has a path separator or ends
    /// in `.yaml` / `.yml`) rather than a shipped scenario. The one rule every
    /// layer (CLI, nodes, launcher) uses; surrounding blanks are ignored.
    pub fn is_file_spec(spec: &str) -> bool {
        let spec = spec.trim();
        spec.contains(['/', '\\']) || spec.ends_with(".yaml") || spec.ends_with(".yml")
    }

    /// A scenario by spec: a file ([`Scenario::is_file_spec`], loaded with
    /// [`Scenario::load`]) or a shipped scenario's name ([`Scenario::load_named`]).
    pub fn resolve(spec: &str, joint_names: &[&str]) -> Result<Self> {
        let spec = spec.trim();
        if Self::is_file_spec(spec) {
            Self::load(spec, joint_names)
        } else {
            Self::load_named(spec, joint_names)
        }
    }

    /// The fault of joint `joint`, if the scenario has one.
    pub fn fault_for(&self, joint: &str) -> Option<JointFault> {
        self.faults
            .iter()
            .find(|f| f.joint == joint)
            .map(ScenarioFault::fault)
    }

    /// Validation, with the index of the offending fault.
    fn check(&self, joint_names: &[&str]) -> std::result::Result<(), (usize, CoreError)> {
        for (i, f) in self.faults.iter().enumerate() {
            if !joint_names.contains(&f.joint.as_str()) {
                return Err((
                    i,
                    CoreError::UnknownJoint {
                        name: f.joint.clone(),
                        known: joint_names.join(", "),
                    },
                ));
            }
            if let Some(j) = self.faults[..i].iter().position(|g| g.joint == f.joint) {
                return Err((
                    i,
                    CoreError::InvalidValue {
                        field: format!("faults[{i}].joint"),
                        value: f.joint.clone(),
                        reason: format!("the joint already has a fault (faults[{j}])"),
                    },
                ));
            }
            f.fault().validate().map_err(|e| match e {
                CoreError::InvalidValue {
                    field,
                    value,
                    reason,
                } => (
                    i,
                    CoreError::InvalidValue {
                        field: format!("faults[{i}].{field}"),
                        value,
                        reason,
                    },
                ),
                other => (i, other),
            })?;
        }
        Ok(())
    }
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| CoreError::Io {
        path: path.to_owned(),
        source,
    })
}

/// 1-based (line, column) of the error `err` in fault `index` of `text`, or
/// (0, 0). Fault entries are found by their `joint:` keys; within the entry,
/// the last component of the error's field that appears as a key wins
/// (`faults[0].model.weak` → the `weak:` key), else the `joint:` key.
fn locate(text: &str, n_faults: usize, index: usize, err: &CoreError) -> (usize, usize) {
    let starts = key_positions(text, "joint");
    if starts.len() != n_faults || index >= n_faults {
        return (0, 0);
    }
    let begin = starts[index];
    let end = starts.get(index + 1).copied().unwrap_or((usize::MAX, 0));
    let field = match err {
        CoreError::InvalidValue { field, .. } => field.as_str(),
        _ => "joint",
    };
    let within = |key: &str| {
        key_positions(text, key)
            .into_iter()
            .find(|&p| p >= begin && p < end)
    };
    let (line, byte) = field
        .rsplit('.')
        .filter(|k| !k.contains('['))
        .find_map(within)
        .unwrap_or(begin);
    let column = text
        .lines()
        .nth(line - 1)
        .map_or(0, |l| l[..byte].chars().count() + 1);
    (line, column)
}

/// (1-based line, byte offset in the line) of every `key:` mapping key in
/// `text`, ignoring comments; a key must start the line's content or follow
/// a space, `{`, `,` or `-`.
fn key_positions(text: &str, key: &str) -> Vec<(usize, usize)> {
    let mut found = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let code = strip_comment(line);
        for (at, _) in code.match_indices(key) {
            let before_ok = code[..at]
                .chars()
                .next_back()
                .is_none_or(|c| " \t{,-".contains(c));
            let after_ok = code[at + key.len()..].trim_start().starts_with(':');
            if before_ok && after_ok {
                found.push((n + 1, at));
            }
        }
    }
    found
}

/// `line` without its `# comment` (a `#` at the start or after whitespace).
fn strip_comment(line: &str) -> &str {
    let bytes = line.as_bytes();
    let cut = (0..bytes.len())
        .find(|&i| bytes[i] == b'#' && (i == 0 || bytes[i - 1].is_ascii_whitespace()));
    &line[..cut.unwrap_or(line.len())]
}

#[cfg(test)]
mod tests {

    #[test]
    fn a_scenario_spec_is_a_file_or_a_name_by_one_rule() {
        for file in ["a.yaml", "b.yml", "dir/permanent", " x.yaml "] {
            assert!(Scenario::is_file_spec(file), "{file}");
        }
        for name in ["permanent", " no_fault ", "works_first_half"] {
            assert!(!Scenario::is_file_spec(name), "{name}");
        }
        let by_name = Scenario::resolve(" permanent ", &PANDA).unwrap();
        let path = crate::assets::asset("scenarios/permanent.yaml");
        let by_path = Scenario::resolve(path.to_str().unwrap(), &PANDA).unwrap();
        assert_eq!(by_name, by_path);
        assert!(Scenario::resolve("no_such.yml", &PANDA).is_err());
    }

    use super::*;

    const PANDA: [&str; 9] = [
        "panda_joint1",
        "panda_joint2",
        "panda_joint3",
        "panda_joint4",
        "panda_joint5",
        "panda_joint6",
        "panda_joint7",
        "panda_finger_joint1",
        "panda_finger_joint2",
    ];

    fn load_err(text: &str) -> String {
        Scenario::load_str(text, "scenarios/bad.yaml", &PANDA)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn paper_scenarios_load_and_validate() {
        let expected = [
            None,
            Some(FaultSchedule::Always),
            Some(FaultSchedule::Intermittent),
            Some(FaultSchedule::SecondHalf { switch: 255 }),
            Some(FaultSchedule::FirstHalf { switch: 255 }),
        ];
        for (name, schedule) in PAPER_SCENARIOS.iter().zip(expected) {
            let s = Scenario::load_named(name, &PANDA).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.name, *name);
            assert!(!s.description.is_empty());
            assert_eq!(
                s.fault_for("panda_joint3"),
                schedule.map(JointFault::authors),
                "{name}"
            );
            assert_eq!(s.faults.len(), usize::from(schedule.is_some()));
        }
    }

    #[test]
    fn eval_scenarios_are_the_paper_five_then_fault_mid_motion() {
        assert_eq!(EVAL_SCENARIOS[..5], PAPER_SCENARIOS);
        let s = Scenario::load_named("fault_mid_motion", &PANDA).unwrap();
        assert_eq!(s.name, "fault_mid_motion");
        assert_eq!(
            s.fault_for("panda_joint3"),
            Some(JointFault::authors(FaultSchedule::Onset {
                min_step: 10,
                max_step: 150
            }))
        );
        assert_eq!(s.faults.len(), 1);
        assert_eq!(scenario_set("paper"), Some(&PAPER_SCENARIOS[..]));
        assert_eq!(scenario_set(" all "), Some(&EVAL_SCENARIOS[..]));
        assert_eq!(scenario_set("permanent,no_fault"), None);
    }

    #[test]
    fn onset_schedules_parse_in_scenarios_and_bad_bounds_name_the_line() {
        let text =
            "name: x\nfaults:\n  - joint: panda_joint2\n    model: locked\n    schedule: onset\n";
        let s = Scenario::load_str(text, "x.yaml", &PANDA).unwrap();
        assert_eq!(s.faults[0].schedule, FaultSchedule::onset());
        let e = load_err("name: x\nfaults:\n  - joint: panda_joint2\n    model: locked\n    schedule:\n      onset: { min_step: 80, max_step: 20 }\n");
        assert!(
            e.contains("faults[0].schedule.onset.max_step") && e.contains("bad.yaml:6"),
            "{e}"
        );
    }

    #[test]
    fn example_of_the_module_docs_parses() {
        let text = "name: permanent\ndescription: d\nfaults:\n  - joint: panda_joint3\n    model: { stuck_at: 0.0 }      # or: locked\n    schedule: always\n";
        let s = Scenario::load_str(text, "x.yaml", &PANDA).unwrap();
        assert_eq!(
            s.faults[0].fault(),
            JointFault::authors(FaultSchedule::Always)
        );
    }

    #[test]
    fn several_joints_and_no_faults_key() {
        let text = "name: two\nfaults:\n  - { joint: panda_joint1, model: locked, schedule: { window: { start: 10, end: 20 } } }\n  - { joint: panda_joint5, model: limp, schedule: first_half }\n";
        let s = Scenario::load_str(text, "two.yaml", &PANDA).unwrap();
        assert_eq!(
            s.fault_for("panda_joint1").unwrap().model,
            FaultModel::Locked
        );
        assert_eq!(
            s.fault_for("panda_joint5").unwrap().schedule,
            FaultSchedule::first_half()
        );
        assert_eq!(s.fault_for("panda_joint3"), None);
        let s = Scenario::load_str("name: none\n", "none.yaml", &PANDA).unwrap();
        assert!(s.faults.is_empty());
    }

    #[test]
    fn yaml_round_trip() {
        let s = Scenario::load_named("intermittent", &PANDA).unwrap();
        let text = serde_yaml::to_string(&s).unwrap();
        assert_eq!(Scenario::load_str(&text, "rt.yaml", &PANDA).unwrap(), s);
    }

    /// Regression: a syntax error (here a tab in the indentation, or a flow
    /// map left open) must name the file and the line.
    #[test]
    fn bad_yaml_names_file_and_line() {
        let e = load_err("name: x\nfaults:\n  - joint: panda_joint3\n    model: { stuck_at: 0.0\n    schedule: always\n");
        assert!(e.starts_with("scenarios/bad.yaml:"), "{e}");
        assert!(!e.starts_with("scenarios/bad.yaml:0:"), "{e}");
        let e = load_err("name: x\nfaults:\n  - joint: panda_joint3\n\tmodel: limp\n");
        assert!(e.starts_with("scenarios/bad.yaml:4:"), "{e}");
    }

    /// Regression: a misspelt field must not be ignored silently.
    #[test]
    fn unknown_field_names_file_and_line() {
        let e = load_err("name: x\nfaults:\n  - joint: panda_joint3\n    model: limp\n    schedule: always\n    colour: red\n");
        assert!(e.starts_with("scenarios/bad.yaml:6:"), "{e}");
        assert!(e.contains("colour"), "{e}");
        let e = load_err("name: x\ndescripton: typo\n");
        assert!(e.starts_with("scenarios/bad.yaml:2:"), "{e}");
    }

    /// Regression: an unknown fault model names the file, its line and the known models.
    #[test]
    fn unknown_model_names_file_and_line() {
        let e = load_err("name: x\nfaults:\n  - joint: panda_joint3\n    model: { frozen: 1.0 }\n    schedule: always\n");
        assert!(e.starts_with("scenarios/bad.yaml:4:"), "{e}");
        assert!(e.contains("frozen") && e.contains("stuck_at"), "{e}");
    }

    /// Regression: an unknown schedule names the file and its line.
    #[test]
    fn unknown_schedule_names_file_and_line() {
        let e = load_err(
            "name: x\nfaults:\n  - joint: panda_joint3\n    model: limp\n    schedule: sometimes\n",
        );
        assert!(e.starts_with("scenarios/bad.yaml:5:"), "{e}");
        assert!(e.contains("sometimes"), "{e}");
    }

    /// Regression: an unknown joint is found after parsing; the error still
    /// names the file and the line of the entry, and lists the known joints.
    #[test]
    fn unknown_joint_names_file_line_and_known_joints() {
        let text = "name: x\nfaults:\n  - joint: panda_joint3\n    model: limp\n    schedule: always\n  - joint: panda_joint8\n    model: limp\n    schedule: always\n";
        let e = load_err(text);
        assert!(e.starts_with("scenarios/bad.yaml:6:5:"), "{e}");
        assert!(
            e.contains("panda_joint8") && e.contains("panda_finger_joint2"),
            "{e}"
        );
        let s = Scenario::from_yaml_str(text, "bad.yaml").unwrap();
        assert!(
            matches!(s.validate(&PANDA), Err(CoreError::UnknownJoint { name, .. }) if name == "panda_joint8")
        );
    }

    /// Regression: `weak: 2.0` parses but is refused, at the line of `weak`.
    #[test]
    fn weak_scale_above_one_names_file_line_field_and_value() {
        let text = "name: x\nfaults:\n  - joint: panda_joint3\n    schedule: always\n    model:\n      weak: 2.0\n";
        let e = load_err(text);
        assert!(e.starts_with("scenarios/bad.yaml:6:7:"), "{e}");
        assert!(
            e.contains("faults[0].model.weak") && e.contains(": 2 "),
            "{e}"
        );
        let s = Scenario::from_yaml_str(text, "bad.yaml").unwrap();
        assert!(
            matches!(s.validate(&PANDA), Err(CoreError::InvalidValue { field, .. }) if field == "faults[0].model.weak")
        );
    }

    /// Regression: an empty window in the second of two flow-style entries.
    #[test]
    fn empty_window_is_located_in_its_entry() {
        let text = "name: x\nfaults:\n  - { joint: panda_joint1, model: limp, schedule: { window: { start: 1, end: 9 } } }\n  - { joint: panda_joint2, model: limp, schedule: { window: { start: 9, end: 9 } } }\n";
        let e = load_err(text);
        assert!(e.starts_with("scenarios/bad.yaml:4:"), "{e}");
        assert!(e.contains("faults[1].schedule.window.end"), "{e}");
    }

    /// Regression: a joint with two faults is ambiguous and refused.
    #[test]
    fn duplicate_joint_is_refused() {
        let text = "name: x\nfaults:\n  - { joint: panda_joint3, model: limp, schedule: always }\n  # joint: not a key\n  - { joint: panda_joint3, model: locked, schedule: always }\n";
        let e = load_err(text);
        assert!(e.starts_with("scenarios/bad.yaml:5:7:"), "{e}");
        assert!(
            e.contains("faults[1].joint") && e.contains("faults[0]"),
            "{e}"
        );
    }

    #[test]
    fn bad_file_on_disk_names_the_file() {
        let path =
            std::env::temp_dir().join(format!("ftc_bad_scenario_{}.yaml", std::process::id()));
        std::fs::write(&path, "name: x\nfaults:\n  - joint: panda_joint3\n    model: { weak: 2.0 }\n    schedule: always\n").unwrap();
        let e = Scenario::load(&path, &PANDA).unwrap_err().to_string();
        std::fs::remove_file(&path).ok();
        assert!(e.starts_with(&format!("{}:4:", path.display())), "{e}");
    }

    #[test]
    fn missing_file_and_odd_names_are_refused() {
        assert!(matches!(
            Scenario::load("/nonexistent/x.yaml", &PANDA),
            Err(CoreError::Io { .. })
        ));
        assert!(matches!(
            Scenario::load_named("../panda", &PANDA),
            Err(CoreError::InvalidValue { .. })
        ));
        assert!(matches!(
            Scenario::load_named("no_such_scenario", &PANDA),
            Err(CoreError::Io { .. })
        ));
    }
}
