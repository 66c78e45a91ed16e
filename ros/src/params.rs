//! Node parameters that `ros2 param list/get/set` see, declared as a table
//! with validation rules.
//!
//! A [`ParamTable`] lists each parameter with its default, a description and
//! its rules (range, allowed values, read-only, a custom check). It installs
//! itself into ros2-client's `NodeOptions` as the declared parameters, the
//! validator and the set action, so a remote `ros2 param set` is refused with
//! the rule's reason (rclpy sees `successful=False, reason=...`), and accepted
//! changes land in a shared [`Params`] store the node's loop reads without
//! touching DDS.
//!
//! ros2-client itself refuses changes of type (an integer for a double
//! parameter) and undeclared names, and answers `describe_parameters` without
//! the descriptions (they are shown by [`ParamTable::help`] instead).

use std::{
    borrow::Cow,
    collections::BTreeMap,
    fmt::Write as _,
    sync::{Arc, Mutex},
};

use ros2_client::{NodeOptions, NumericRange, ParameterDescriptor, ParameterValue};

use crate::RosError;

/// One rule a parameter's value must satisfy.
#[derive(Clone, Debug)]
enum Rule {
    /// Integer in `min..=max`.
    IntRange(i64, i64),
    /// Finite double in `min..=max`.
    DoubleRange(f64, f64),
    /// String among these.
    OneOf(&'static [&'static str]),
    /// Custom check, returning the reason for a refusal.
    Custom(fn(&ParameterValue) -> Result<(), String>),
}

/// Declaration of one parameter.
#[derive(Clone, Debug)]
pub struct ParamSpec {
    name: &'static str,
    default: ParameterValue,
    description: Cow<'static, str>,
    rules: Vec<Rule>,
    read_only: bool,
}

impl ParamSpec {
    fn new(name: &'static str, default: ParameterValue) -> Self {
        Self {
            name,
            default,
            description: Cow::Borrowed(""),
            rules: Vec::new(),
            read_only: false,
        }
    }

    /// A double parameter; any finite value unless [`range`](Self::range) narrows it.
    pub fn double(name: &'static str, default: f64) -> Self {
        Self::new(name, ParameterValue::Double(default))
    }

    /// An integer parameter.
    pub fn integer(name: &'static str, default: i64) -> Self {
        Self::new(name, ParameterValue::Integer(default))
    }

    /// A boolean parameter.
    pub fn boolean(name: &'static str, default: bool) -> Self {
        Self::new(name, ParameterValue::Boolean(default))
    }

    /// A string parameter.
    pub fn string(name: &'static str, default: &str) -> Self {
        Self::new(name, ParameterValue::String(default.to_owned()))
    }

    /// What the parameter means, with its unit ("control loop rate, in Hz").
    pub fn describe(mut self, description: impl Into<Cow<'static, str>>) -> Self {
        self.description = description.into();
        self
    }

    /// Inclusive range of a double parameter.
    ///
    /// # Panics
    /// If the parameter is not a double.
    pub fn range(mut self, min: f64, max: f64) -> Self {
        assert!(
            matches!(self.default, ParameterValue::Double(_)),
            "{}: range() is for doubles",
            self.name
        );
        self.rules.push(Rule::DoubleRange(min, max));
        self
    }

    /// Inclusive range of an integer parameter.
    ///
    /// # Panics
    /// If the parameter is not an integer.
    pub fn int_range(mut self, min: i64, max: i64) -> Self {
        assert!(
            matches!(self.default, ParameterValue::Integer(_)),
            "{}: int_range() is for integers",
            self.name
        );
        self.rules.push(Rule::IntRange(min, max));
        self
    }

    /// Allowed values of a string parameter.
    ///
    /// # Panics
    /// If the parameter is not a string.
    pub fn one_of(mut self, choices: &'static [&'static str]) -> Self {
        assert!(
            matches!(self.default, ParameterValue::String(_)),
            "{}: one_of() is for strings",
            self.name
        );
        self.rules.push(Rule::OneOf(choices));
        self
    }

    /// A further check; `Err` holds the reason shown to whoever set the value.
    pub fn check_with(mut self, check: fn(&ParameterValue) -> Result<(), String>) -> Self {
        self.rules.push(Rule::Custom(check));
        self
    }

    /// The value may be given at start-up (`-p`) but not changed afterwards.
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }

    /// What `ros2 param describe` shows: the description, read-only flag,
    /// numeric range, and the other rules in words (`additional_constraints`).
    pub fn descriptor(&self) -> ParameterDescriptor {
        let mut range = NumericRange::NotSpecified;
        let mut constraints = Vec::new();
        for rule in &self.rules {
            match *rule {
                Rule::IntRange(from_value, to_value) => {
                    range = NumericRange::IntegerRange {
                        from_value,
                        to_value,
                        step: 0,
                    }
                }
                Rule::DoubleRange(from_value, to_value) => {
                    range = NumericRange::FloatingPointRange {
                        from_value,
                        to_value,
                        step: 0.0,
                    }
                }
                Rule::OneOf(choices) => constraints.push(format!("one of: {}", choices.join(", "))),
                Rule::Custom(_) => {
                    constraints.push("checked by the node; a refusal says why".into())
                }
            }
        }
        ParameterDescriptor {
            name: self.name.to_owned(),
            param_type: self.default.to_parameter_type(),
            description: self.description.to_string(),
            additional_constraints: constraints.join("; "),
            read_only: self.read_only,
            dynamic_typing: false,
            range,
        }
    }

    /// Parameter name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Default value.
    pub fn default_value(&self) -> &ParameterValue {
        &self.default
    }

    /// Checks type and rules (not read-only-ness, which depends on the
    /// current value). `Err` is the reason, naming the parameter and value.
    pub fn check(&self, value: &ParameterValue) -> Result<(), String> {
        let name = self.name;
        if std::mem::discriminant(value) != std::mem::discriminant(&self.default) {
            return Err(format!(
                "parameter '{name}' is of type {}, not {}",
                type_name(&self.default),
                type_name(value)
            ));
        }
        if let ParameterValue::Double(v) = value {
            if !v.is_finite() {
                return Err(format!("parameter '{name}' must be finite, got {v}"));
            }
        }
        for rule in &self.rules {
            match (rule, value) {
                (Rule::DoubleRange(lo, hi), ParameterValue::Double(v))
                    if !(lo..=hi).contains(&v) =>
                {
                    return Err(format!(
                        "parameter '{name}' must be in [{lo}, {hi}], got {v}"
                    ));
                }
                (Rule::IntRange(lo, hi), ParameterValue::Integer(v)) if !(lo..=hi).contains(&v) => {
                    return Err(format!(
                        "parameter '{name}' must be in [{lo}, {hi}], got {v}"
                    ));
                }
                (Rule::OneOf(choices), ParameterValue::String(s))
                    if !choices.contains(&s.as_str()) =>
                {
                    return Err(format!(
                        "parameter '{name}' must be one of {choices:?}, got {s:?}"
                    ));
                }
                (Rule::Custom(check), v) => {
                    check(v).map_err(|reason| format!("parameter '{name}': {reason}"))?
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Coerces a start-up override to this parameter's type where ROS users
    /// would expect it (`-p rate:=60` for a double parameter).
    fn coerce(&self, value: ParameterValue) -> ParameterValue {
        match (&self.default, value) {
            (ParameterValue::Double(_), ParameterValue::Integer(i)) => {
                ParameterValue::Double(i as f64)
            }
            (ParameterValue::String(_), ParameterValue::Integer(i)) => {
                ParameterValue::String(i.to_string())
            }
            (ParameterValue::String(_), ParameterValue::Double(d)) => {
                ParameterValue::String(d.to_string())
            }
            (ParameterValue::String(_), ParameterValue::Boolean(b)) => {
                ParameterValue::String(b.to_string())
            }
            (_, v) => v,
        }
    }
}

fn type_name(v: &ParameterValue) -> &'static str {
    match v {
        ParameterValue::NotSet => "not set",
        ParameterValue::Boolean(_) => "bool",
        ParameterValue::Integer(_) => "integer",
        ParameterValue::Double(_) => "double",
        ParameterValue::String(_) => "string",
        ParameterValue::ByteArray(_) => "byte array",
        ParameterValue::BooleanArray(_) => "bool array",
        ParameterValue::IntegerArray(_) => "integer array",
        ParameterValue::DoubleArray(_) => "double array",
        ParameterValue::StringArray(_) => "string array",
    }
}

/// The parameters of one node.
#[derive(Clone, Debug)]
pub struct ParamTable {
    specs: Arc<Vec<ParamSpec>>,
}

impl ParamTable {
    /// A table of parameters; refuses duplicate names, names ROS would
    /// refuse, and defaults that break their own rules.
    pub fn new(specs: Vec<ParamSpec>) -> Result<Self, RosError> {
        for (i, spec) in specs.iter().enumerate() {
            let bad = |reason: String| RosError::BadParameter {
                name: spec.name.to_owned(),
                reason,
            };
            if specs[..i].iter().any(|s| s.name == spec.name) {
                return Err(bad("declared twice".into()));
            }
            if spec.name == "use_sim_time" {
                return Err(bad("built into every node; do not declare it".into()));
            }
            let valid_name = !spec.name.is_empty()
                && spec
                    .name
                    .starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
                && spec
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.');
            if !valid_name {
                return Err(bad(
                    "names are letters, digits, '_' and '.', starting with a letter or '_'".into(),
                ));
            }
            spec.check(&spec.default)
                .map_err(|r| bad(format!("default refused: {r}")))?;
        }
        Ok(Self {
            specs: Arc::new(specs),
        })
    }

    /// The declaration of `name`.
    pub fn spec(&self, name: &str) -> Option<&ParamSpec> {
        self.specs.iter().find(|s| s.name == name)
    }

    /// Every declaration, in table order.
    pub fn specs(&self) -> &[ParamSpec] {
        &self.specs
    }

    /// Checks a change of `name` to `value`, given its current value.
    /// `Err` is the reason ROS clients are told.
    pub fn check(
        &self,
        name: &str,
        value: &ParameterValue,
        current: Option<&ParameterValue>,
    ) -> Result<(), String> {
        let spec = self
            .spec(name)
            .ok_or_else(|| format!("no parameter '{name}' on this node"))?;
        if matches!(value, ParameterValue::NotSet) {
            return Err(format!("parameter '{name}' cannot be deleted"));
        }
        spec.check(value)?;
        if spec.read_only && current.is_some_and(|c| c != value) {
            return Err(format!(
                "parameter '{name}' is read-only; give it at start-up with -p {name}:=VALUE"
            ));
        }
        Ok(())
    }

    /// Declares the parameters on `options`, with start-up `overrides`
    /// (e.g. [`RosArgs::parameters`](crate::RosArgs)) applied and checked,
    /// and installs the validator and set action. Returns the options to
    /// create the node with and the store its loop reads.
    pub fn install(
        &self,
        mut options: NodeOptions,
        overrides: &[(String, ParameterValue)],
    ) -> Result<(NodeOptions, Params), RosError> {
        let mut values: BTreeMap<String, ParameterValue> = self
            .specs
            .iter()
            .map(|s| (s.name.to_owned(), s.default.clone()))
            .collect();
        for (name, value) in overrides {
            if name == "use_sim_time" {
                continue; // taken by ros2-client itself below
            }
            let spec = self.spec(name).ok_or_else(|| RosError::BadParameter {
                name: name.clone(),
                reason: format!(
                    "no such parameter; this node has {:?}",
                    self.specs.iter().map(|s| s.name).collect::<Vec<_>>()
                ),
            })?;
            let value = spec.coerce(value.clone());
            spec.check(&value)
                .map_err(|reason| RosError::BadParameter {
                    name: name.clone(),
                    reason,
                })?;
            values.insert(name.clone(), value);
        }
        for (name, value) in &values {
            options = options.declare_parameter(name, value.clone());
        }
        for spec in self.specs.iter() {
            options = options.describe_parameter(spec.descriptor());
        }
        if let Some((_, ParameterValue::Boolean(b))) =
            overrides.iter().rev().find(|(n, _)| n == "use_sim_time")
        {
            options = options.declare_parameter("use_sim_time", ParameterValue::Boolean(*b));
        }
        let params = Params {
            inner: Arc::new(ParamsInner {
                values: Mutex::new(values),
                changes: Mutex::new(Vec::new()),
            }),
        };

        let table = self.clone();
        let store = params.clone();
        let validator = move |name: &str, value: &ParameterValue| {
            let current = store.get(name);
            table.check(name, value, current.as_ref())
        };
        let store = params.clone();
        let set_action = move |name: &str, value: &ParameterValue| {
            store.record(name, value);
            Ok(())
        };
        options = options
            .parameter_validator(Box::new(validator))
            .parameter_set_action(Box::new(set_action));
        Ok((options, params))
    }

    /// A human-readable list of the parameters with defaults, rules and
    /// descriptions, for `--help`.
    pub fn help(&self) -> String {
        let mut out = String::new();
        for s in self.specs.iter() {
            let _ = write!(
                out,
                "  {} ({}, default {})",
                s.name,
                type_name(&s.default),
                show(&s.default)
            );
            for rule in &s.rules {
                let _ = match rule {
                    Rule::DoubleRange(lo, hi) => write!(out, ", in [{lo}, {hi}]"),
                    Rule::IntRange(lo, hi) => write!(out, ", in [{lo}, {hi}]"),
                    Rule::OneOf(c) => write!(out, ", one of {c:?}"),
                    Rule::Custom(_) => Ok(()),
                };
            }
            if s.read_only {
                out.push_str(", read-only");
            }
            let _ = writeln!(out, "\n      {}", s.description);
        }
        out
    }
}

fn show(v: &ParameterValue) -> String {
    match v {
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(d) => d.to_string(),
        ParameterValue::String(s) => format!("{s:?}"),
        other => format!("{other:?}"),
    }
}

#[derive(Debug)]
struct ParamsInner {
    values: Mutex<BTreeMap<String, ParameterValue>>,
    changes: Mutex<Vec<(String, ParameterValue)>>,
}

/// The current values of a node's parameters, shared between the DDS side
/// (which records accepted changes) and the node's loop (which reads them).
/// Cheap to clone.
#[derive(Clone, Debug)]
pub struct Params {
    inner: Arc<ParamsInner>,
}

impl Params {
    /// Records an accepted value (what the set action does; tests call it
    /// to stand for a `ros2 param set`).
    pub fn record(&self, name: &str, value: &ParameterValue) {
        let mut values = self.inner.values.lock().unwrap();
        if values.get(name) != Some(value) {
            values.insert(name.to_owned(), value.clone());
            self.inner
                .changes
                .lock()
                .unwrap()
                .push((name.to_owned(), value.clone()));
        }
    }

    /// Current value of `name`.
    pub fn get(&self, name: &str) -> Option<ParameterValue> {
        self.inner.values.lock().unwrap().get(name).cloned()
    }

    /// Current value of a double parameter (`None` if there is no such double).
    pub fn f64(&self, name: &str) -> Option<f64> {
        match self.get(name)? {
            ParameterValue::Double(d) => Some(d),
            _ => None,
        }
    }

    /// Current value of an integer parameter.
    pub fn i64(&self, name: &str) -> Option<i64> {
        match self.get(name)? {
            ParameterValue::Integer(i) => Some(i),
            _ => None,
        }
    }

    /// Current value of a boolean parameter.
    pub fn bool(&self, name: &str) -> Option<bool> {
        match self.get(name)? {
            ParameterValue::Boolean(b) => Some(b),
            _ => None,
        }
    }

    /// Current value of a string parameter.
    pub fn string(&self, name: &str) -> Option<String> {
        match self.get(name)? {
            ParameterValue::String(s) => Some(s),
            _ => None,
        }
    }

    /// The changes accepted since the last call, oldest first. A node's loop
    /// calls this once per cycle and applies them.
    pub fn take_changes(&self) -> Vec<(String, ParameterValue)> {
        std::mem::take(&mut *self.inner.changes.lock().unwrap())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODES: &[&str] = &["realtime", "lockstep"];

    fn table() -> ParamTable {
        ParamTable::new(vec![
            ParamSpec::double("control_rate_hz", 60.0)
                .range(1.0, 1000.0)
                .describe("control loop rate, in Hz"),
            ParamSpec::string("stepping_mode", "realtime").one_of(MODES),
            ParamSpec::integer("seed", 0)
                .int_range(0, i64::MAX)
                .read_only(),
            ParamSpec::boolean("verbose", false),
        ])
        .unwrap()
    }

    #[test]
    fn values_outside_the_rules_are_refused_with_a_reason() {
        let t = table();
        let err = t
            .check("control_rate_hz", &ParameterValue::Double(0.0), None)
            .unwrap_err();
        assert!(
            err.contains("[1, 1000]") && err.contains("control_rate_hz"),
            "{err}"
        );
        let err = t
            .check("control_rate_hz", &ParameterValue::Double(f64::NAN), None)
            .unwrap_err();
        assert!(err.contains("finite"), "{err}");
        let err = t
            .check(
                "stepping_mode",
                &ParameterValue::String("fast".into()),
                None,
            )
            .unwrap_err();
        assert!(err.contains("lockstep") && err.contains("fast"), "{err}");
        let err = t
            .check("control_rate_hz", &ParameterValue::Integer(60), None)
            .unwrap_err();
        assert!(err.contains("double"), "{err}");
        assert!(t.check("nope", &ParameterValue::Integer(1), None).is_err());
        assert!(t
            .check("verbose", &ParameterValue::NotSet, None)
            .unwrap_err()
            .contains("deleted"));
    }

    #[test]
    fn values_inside_the_rules_are_accepted() {
        let t = table();
        assert!(t
            .check("control_rate_hz", &ParameterValue::Double(120.0), None)
            .is_ok());
        assert!(t
            .check(
                "stepping_mode",
                &ParameterValue::String("lockstep".into()),
                None
            )
            .is_ok());
    }

    #[test]
    fn descriptors_carry_the_description_range_choices_and_read_only() {
        let t = table();
        let rate = t.spec("control_rate_hz").unwrap().descriptor();
        assert_eq!(rate.description, "control loop rate, in Hz");
        assert_eq!(
            rate.range,
            NumericRange::FloatingPointRange {
                from_value: 1.0,
                to_value: 1000.0,
                step: 0.0
            }
        );
        assert!(!rate.read_only);
        let mode = t.spec("stepping_mode").unwrap().descriptor();
        assert_eq!(mode.additional_constraints, "one of: realtime, lockstep");
        let seed = t.spec("seed").unwrap().descriptor();
        assert!(seed.read_only);
        assert!(matches!(
            seed.range,
            NumericRange::IntegerRange { from_value: 0, .. }
        ));
    }

    #[test]
    fn read_only_parameters_keep_their_start_up_value() {
        let t = table();
        let current = ParameterValue::Integer(7);
        assert!(t.check("seed", &current, Some(&current)).is_ok());
        let err = t
            .check("seed", &ParameterValue::Integer(8), Some(&current))
            .unwrap_err();
        assert!(err.contains("read-only"), "{err}");
    }

    #[test]
    fn bad_tables_are_refused() {
        assert!(ParamTable::new(vec![
            ParamSpec::boolean("a", true),
            ParamSpec::boolean("a", false)
        ])
        .is_err());
        assert!(ParamTable::new(vec![ParamSpec::double("rate", 0.0).range(1.0, 2.0)]).is_err());
        assert!(ParamTable::new(vec![ParamSpec::boolean("9lives", true)]).is_err());
        assert!(ParamTable::new(vec![ParamSpec::boolean("use_sim_time", true)]).is_err());
    }

    #[test]
    fn overrides_are_coerced_checked_and_stored() {
        let t = table();
        let overrides = [
            ("control_rate_hz".to_owned(), ParameterValue::Integer(120)),
            ("seed".to_owned(), ParameterValue::Integer(5)),
        ];
        let (_options, params) = t.install(NodeOptions::new(), &overrides).unwrap();
        assert_eq!(params.f64("control_rate_hz"), Some(120.0));
        assert_eq!(params.i64("seed"), Some(5));
        assert_eq!(params.string("stepping_mode").as_deref(), Some("realtime"));
        assert!(params.take_changes().is_empty());

        let bad = [("control_rate_hz".to_owned(), ParameterValue::Double(-1.0))];
        let err = t
            .install(NodeOptions::new(), &bad)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("control_rate_hz"), "{err}");
        let unknown = [("rate".to_owned(), ParameterValue::Double(1.0))];
        let err = t
            .install(NodeOptions::new(), &unknown)
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("no such parameter") && err.contains("control_rate_hz"),
            "{err}"
        );
    }

    #[test]
    fn accepted_changes_are_queued_once() {
        let (_, params) = table().install(NodeOptions::new(), &[]).unwrap();
        params.record("control_rate_hz", &ParameterValue::Double(60.0)); // unchanged
        params.record("control_rate_hz", &ParameterValue::Double(30.0));
        assert_eq!(
            params.take_changes(),
            [("control_rate_hz".to_owned(), ParameterValue::Double(30.0))]
        );
        assert!(params.take_changes().is_empty());
        assert_eq!(params.f64("control_rate_hz"), Some(30.0));
    }

    #[test]
    fn help_lists_rules_and_descriptions() {
        let h = table().help();
        assert!(
            h.contains("control_rate_hz (double, default 60), in [1, 1000]"),
            "{h}"
        );
        assert!(h.contains("control loop rate, in Hz"), "{h}");
        assert!(h.contains("read-only"), "{h}");
    }
}
