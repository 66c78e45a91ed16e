//! What a node takes from its environment and command line: the DDS domain
//! (`ROS_DOMAIN_ID`) and the `--ros-args` section ROS tools pass to nodes.

use ros2_client::ParameterValue;

use crate::RosError;

/// Highest `ROS_DOMAIN_ID` accepted. ROS allows 0–232 in principle, but on
/// Linux the ports of domains above 101 collide with the ephemeral port range
/// (ROS docs, "The ROS_DOMAIN_ID").
pub const DOMAIN_ID_MAX: u16 = 101;

/// Environment variable naming the DDS domain.
pub const DOMAIN_ID_VAR: &str = "ROS_DOMAIN_ID";

/// Parses a `ROS_DOMAIN_ID` value: unset or empty means domain 0, as in ROS;
/// otherwise a decimal number in `0..=DOMAIN_ID_MAX`.
pub fn parse_domain_id(value: Option<&str>) -> Result<u16, RosError> {
    let Some(raw) = value else { return Ok(0) };
    let text = raw.trim();
    if text.is_empty() {
        return Ok(0);
    }
    let invalid = |reason: String| RosError::InvalidDomainId {
        value: raw.to_owned(),
        reason,
    };
    let id: u64 = text.parse().map_err(|_| {
        invalid(format!(
            "not a non-negative integer; use 0..={DOMAIN_ID_MAX}"
        ))
    })?;
    if id > u64::from(DOMAIN_ID_MAX) {
        return Err(invalid(format!(
            "out of range; use 0..={DOMAIN_ID_MAX} (higher domains collide with Linux's ephemeral ports)"
        )));
    }
    Ok(id as u16)
}

/// The DDS domain from `ROS_DOMAIN_ID` (0 when unset or empty).
///
/// ros2-client's `Context::new()` always uses domain 0; contexts made by
/// [`RosNode`](crate::RosNode) use this instead.
pub fn domain_id_from_env() -> Result<u16, RosError> {
    match std::env::var(DOMAIN_ID_VAR) {
        Ok(v) => parse_domain_id(Some(&v)),
        Err(std::env::VarError::NotPresent) => parse_domain_id(None),
        Err(std::env::VarError::NotUnicode(v)) => Err(RosError::InvalidDomainId {
            value: v.to_string_lossy().into_owned(),
            reason: "not valid UTF-8".into(),
        }),
    }
}

/// The `--ros-args` section of a node's command line, as `ros2 run` and
/// launch files pass it: `--ros-args [-r __node:=NAME] [-r __ns:=/NS]
/// [-p NAME:=VALUE]... [--]`.
///
/// Supported: node name and namespace remapping, parameter overrides, and
/// `--log-level LEVEL` (accepted, left to the logger). Topic remapping and
/// `--params-file` are refused with an error rather than silently ignored.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __node:=NAME`: the node's name instead of the built-in one.
    pub node_name: Option<String>,
    /// `-r __ns:=/NS`: the node's namespace instead of the built-in one.
    pub namespace: Option<String>,
    /// `-p NAME:=VALUE` overrides, in order of appearance.
    pub parameters: Vec<(String, ParameterValue)>,
    /// `--log-level LEVEL`, if given.
    pub log_level: Option<String>,
}

impl RosArgs {
    /// Splits a command line into the program's own arguments (the first
    /// element, the program name, included) and its `--ros-args` sections.
    /// Feed the first part to clap.
    pub fn split<I, S>(args: I) -> Result<(Vec<String>, RosArgs), RosError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut own = Vec::new();
        let mut ros = RosArgs::default();
        let mut it = args.into_iter().map(Into::into);
        while let Some(arg) = it.next() {
            if arg != "--ros-args" {
                own.push(arg);
                continue;
            }
            // A ROS section runs to "--" or the end.
            while let Some(arg) = it.next() {
                match arg.as_str() {
                    "--" => break,
                    "--ros-args" => {}
                    "-r" | "--remap" => {
                        let value = it.next().ok_or_else(|| missing(&arg))?;
                        ros.remap(&value)?;
                    }
                    "-p" | "--param" => {
                        let value = it.next().ok_or_else(|| missing(&arg))?;
                        let (name, value) = parse_param_override(&value)?;
                        ros.parameters.push((name, value));
                    }
                    "--log-level" => {
                        ros.log_level = Some(it.next().ok_or_else(|| missing(&arg))?);
                    }
                    "--params-file" => {
                        return Err(RosError::BadRosArg {
                            arg,
                            reason: "parameter files are not supported yet; use -p NAME:=VALUE"
                                .into(),
                        })
                    }
                    _ => {
                        return Err(RosError::BadRosArg {
                            arg,
                            reason:
                                "not supported (supported: -r __node:=, -r __ns:=, -p, --log-level)"
                                    .into(),
                        })
                    }
                }
            }
        }
        Ok((own, ros))
    }

    /// The `--ros-args` of this process's command line, and its own arguments.
    pub fn from_process() -> Result<(Vec<String>, RosArgs), RosError> {
        Self::split(std::env::args())
    }

    fn remap(&mut self, rule: &str) -> Result<(), RosError> {
        let bad = |reason: &str| RosError::BadRosArg {
            arg: rule.to_owned(),
            reason: reason.to_owned(),
        };
        let (from, to) = rule
            .split_once(":=")
            .ok_or_else(|| bad("a remap rule is FROM:=TO"))?;
        match from {
            "__node" | "__name" => self.node_name = Some(to.to_owned()),
            "__ns" => self.namespace = Some(to.to_owned()),
            _ => return Err(bad("only __node and __ns can be remapped")),
        }
        Ok(())
    }
}

fn missing(flag: &str) -> RosError {
    RosError::BadRosArg {
        arg: flag.to_owned(),
        reason: "needs a value after it".into(),
    }
}

/// Parses `NAME:=VALUE` the way ROS reads a `-p` override (a YAML scalar or
/// flow sequence): `true`/`false`, integers, floats, `[a, b]` arrays of one
/// type, quoted or bare strings.
pub fn parse_param_override(arg: &str) -> Result<(String, ParameterValue), RosError> {
    let (name, value) = arg.split_once(":=").ok_or_else(|| RosError::BadRosArg {
        arg: arg.to_owned(),
        reason: "a parameter override is NAME:=VALUE".into(),
    })?;
    if name.is_empty() {
        return Err(RosError::BadRosArg {
            arg: arg.to_owned(),
            reason: "empty parameter name".into(),
        });
    }
    Ok((name.to_owned(), parse_param_value(value)))
}

/// Parses one parameter value written as YAML (see [`parse_param_override`]).
pub fn parse_param_value(text: &str) -> ParameterValue {
    let t = text.trim();
    if let Some(inner) = t.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
        let items: Vec<ParameterValue> = if inner.trim().is_empty() {
            Vec::new()
        } else {
            inner.split(',').map(parse_scalar).collect()
        };
        return array_value(items).unwrap_or_else(|| ParameterValue::String(t.to_owned()));
    }
    parse_scalar(t)
}

fn parse_scalar(text: &str) -> ParameterValue {
    let t = text.trim();
    for q in ['"', '\''] {
        if let Some(s) = t.strip_prefix(q).and_then(|s| s.strip_suffix(q)) {
            return ParameterValue::String(s.to_owned());
        }
    }
    match t {
        "true" | "True" | "TRUE" => return ParameterValue::Boolean(true),
        "false" | "False" | "FALSE" => return ParameterValue::Boolean(false),
        _ => {}
    }
    if let Ok(i) = t.parse::<i64>() {
        return ParameterValue::Integer(i);
    }
    let looks_numeric = t.starts_with(|c: char| c.is_ascii_digit() || "+-.".contains(c));
    if looks_numeric {
        if let Ok(f) = t.parse::<f64>() {
            return ParameterValue::Double(f);
        }
    }
    ParameterValue::String(t.to_owned())
}

/// An array parameter from parsed items, if they share one type (integers
/// mixed with floats become floats).
fn array_value(items: Vec<ParameterValue>) -> Option<ParameterValue> {
    use ParameterValue as V;
    if items.is_empty() {
        return Some(V::StringArray(Vec::new()));
    }
    if items.iter().all(|v| matches!(v, V::Boolean(_))) {
        return Some(V::BooleanArray(
            items
                .into_iter()
                .map(|v| matches!(v, V::Boolean(true)))
                .collect(),
        ));
    }
    if items.iter().all(|v| matches!(v, V::Integer(_))) {
        return Some(V::IntegerArray(
            items
                .into_iter()
                .map(|v| if let V::Integer(i) = v { i } else { 0 })
                .collect(),
        ));
    }
    if items
        .iter()
        .all(|v| matches!(v, V::Integer(_) | V::Double(_)))
    {
        return Some(V::DoubleArray(
            items
                .into_iter()
                .map(|v| match v {
                    V::Integer(i) => i as f64,
                    V::Double(d) => d,
                    _ => 0.0,
                })
                .collect(),
        ));
    }
    if items.iter().all(|v| matches!(v, V::String(_))) {
        return Some(V::StringArray(
            items
                .into_iter()
                .map(|v| {
                    if let V::String(s) = v {
                        s
                    } else {
                        String::new()
                    }
                })
                .collect(),
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domain_id_defaults_to_zero_when_unset_or_empty() {
        assert_eq!(parse_domain_id(None).unwrap(), 0);
        assert_eq!(parse_domain_id(Some("")).unwrap(), 0);
        assert_eq!(parse_domain_id(Some("  ")).unwrap(), 0);
    }

    #[test]
    fn domain_id_accepts_the_safe_range() {
        assert_eq!(parse_domain_id(Some("0")).unwrap(), 0);
        assert_eq!(parse_domain_id(Some(" 42 ")).unwrap(), 42);
        assert_eq!(parse_domain_id(Some("101")).unwrap(), 101);
    }

    #[test]
    fn domain_id_refuses_garbage_and_out_of_range_with_the_value() {
        for bad in ["102", "232", "-1", "abc", "4.5", "99999999999999999999"] {
            let err = parse_domain_id(Some(bad)).unwrap_err().to_string();
            assert!(err.contains(bad), "{err}");
            assert!(err.contains("0..=101"), "{err}");
        }
    }

    #[test]
    fn ros_args_are_split_from_the_program_arguments() {
        let (own, ros) = RosArgs::split([
            "prog",
            "--verbose",
            "--ros-args",
            "-r",
            "__node:=sim2",
            "-r",
            "__ns:=/robot",
            "-p",
            "control_rate_hz:=120.0",
            "-p",
            "stepping_mode:=lockstep",
            "--log-level",
            "debug",
            "--",
            "extra",
        ])
        .unwrap();
        assert_eq!(own, ["prog", "--verbose", "extra"]);
        assert_eq!(ros.node_name.as_deref(), Some("sim2"));
        assert_eq!(ros.namespace.as_deref(), Some("/robot"));
        assert_eq!(
            ros.parameters,
            [
                ("control_rate_hz".to_owned(), ParameterValue::Double(120.0)),
                (
                    "stepping_mode".to_owned(),
                    ParameterValue::String("lockstep".into())
                ),
            ]
        );
        assert_eq!(ros.log_level.as_deref(), Some("debug"));
    }

    #[test]
    fn unsupported_ros_args_are_refused_not_ignored() {
        for args in [
            vec!["p", "--ros-args", "-r", "/chatter:=/other"],
            vec!["p", "--ros-args", "--params-file", "x.yaml"],
            vec!["p", "--ros-args", "-p"],
            vec!["p", "--ros-args", "-p", "novalue"],
            vec!["p", "--ros-args", "--enclave", "/x"],
        ] {
            assert!(RosArgs::split(args.clone()).is_err(), "{args:?}");
        }
    }

    #[test]
    fn parameter_values_parse_like_yaml() {
        use ParameterValue as V;
        assert_eq!(parse_param_value("true"), V::Boolean(true));
        assert_eq!(parse_param_value("42"), V::Integer(42));
        assert_eq!(parse_param_value("-0.5"), V::Double(-0.5));
        assert_eq!(parse_param_value("1e3"), V::Double(1000.0));
        assert_eq!(parse_param_value("realtime"), V::String("realtime".into()));
        assert_eq!(parse_param_value("'42'"), V::String("42".into()));
        assert_eq!(parse_param_value("inf"), V::String("inf".into()));
        assert_eq!(parse_param_value("[1, 2]"), V::IntegerArray(vec![1, 2]));
        assert_eq!(
            parse_param_value("[1, 2.5]"),
            V::DoubleArray(vec![1.0, 2.5])
        );
        assert_eq!(
            parse_param_value("[a, b]"),
            V::StringArray(vec!["a".into(), "b".into()])
        );
    }
}
