//! What a node takes from its environment and command line: the DDS domain
//! (`ROS_DOMAIN_ID`) and the `--ros-args` section ROS tools pass to nodes.

use std::path::{Path, PathBuf};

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
/// launch files pass it: `--ros-args [-r [NODE:]FROM:=TO]...
/// [-p NAME:=VALUE]... [--params-file FILE]... [--log-level LEVEL] [--]`.
///
/// Supported: node name and namespace remapping (`__node`, `__ns`), topic
/// and service remapping (applied by [`RosNode`](crate::RosNode) when it
/// resolves a name), parameter overrides, ROS 2 parameter files, and the log
/// level ([`init_logging`](crate::init_logging)). Anything else (`--enclave`, `-e`, ...) is
/// refused with an error rather than silently ignored.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __node:=NAME`: the node's name instead of the built-in one.
    pub node_name: Option<String>,
    /// `-r __ns:=/NS`: the node's namespace instead of the built-in one.
    pub namespace: Option<String>,
    /// Parameter overrides, in the order they apply (a later one wins):
    /// those of the parameter files for this node (after
    /// [`resolve_params_files`](Self::resolve_params_files)), then the `-p`
    /// ones, as rcl orders them.
    pub parameters: Vec<(String, ParameterValue)>,
    /// `--log-level LEVEL`, if given (checked: debug, info, warn, error, fatal).
    pub log_level: Option<String>,
    /// `-r FROM:=TO` rules for topic and service names, in order (the first
    /// that matches a name applies).
    pub remaps: Vec<Remap>,
    /// `--params-file FILE`s, in order, parsed.
    pub params_files: Vec<ParamsFile>,
}

/// One `-r [NODE:]FROM:=TO` rule for a topic or service name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    /// `NODE:` prefix: the rule applies to that node only.
    pub node: Option<String>,
    /// The name to replace, as written (resolved against the node).
    pub from: String,
    /// Its replacement, as written (resolved against the node).
    pub to: String,
}

/// A ROS 2 parameter file: `NODE_PATTERN: { ros__parameters: { ... } }`
/// entries, nested maps flattened with `.`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamsFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// `(node pattern, parameter, value)`, in file order. Patterns are node
    /// names (`panda_sim`), fully qualified names (`/robot/panda_sim`) or
    /// wildcards (`/**`, `/**/panda_sim`, `/robot/*`).
    pub entries: Vec<(String, String, ParameterValue)>,
}

impl ParamsFile {
    /// Reads and parses `path`; errors name the file and what is wrong.
    pub fn read(path: &Path) -> Result<Self, RosError> {
        let bad = |reason: String| RosError::BadRosArg {
            arg: format!("--params-file {}", path.display()),
            reason,
        };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        Self::parse(path, &text).map_err(bad)
    }

    /// Parses the text of a parameter file read from `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Self, String> {
        let doc: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|e| format!("not YAML: {e}"))?;
        let serde_yaml::Value::Mapping(nodes) = doc else {
            return Err("the top level must map node names to { ros__parameters: ... }".into());
        };
        let mut entries = Vec::new();
        for (node, body) in nodes {
            let Some(node) = node.as_str() else {
                return Err(format!("node key {node:?} is not a string"));
            };
            let params = body
                .get("ros__parameters")
                .ok_or_else(|| format!("{node}: no ros__parameters key"))?;
            flatten(node, "", params, &mut entries)?;
        }
        Ok(Self {
            path: path.to_owned(),
            entries,
        })
    }
}

/// Appends the parameters of `value` (a mapping under `prefix`) to `out`.
fn flatten(
    node: &str,
    prefix: &str,
    value: &serde_yaml::Value,
    out: &mut Vec<(String, String, ParameterValue)>,
) -> Result<(), String> {
    let serde_yaml::Value::Mapping(map) = value else {
        return Err(format!("{node}: ros__parameters{prefix} is not a mapping"));
    };
    for (key, v) in map {
        let Some(key) = key.as_str() else {
            return Err(format!("{node}: parameter name {key:?} is not a string"));
        };
        let name = if prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", &prefix[1..])
        };
        match v {
            serde_yaml::Value::Mapping(_) => flatten(node, &format!(".{name}"), v, out)?,
            _ => {
                let value = yaml_value(v)
                    .ok_or_else(|| format!("{node}: {name}: {v:?} is not a ROS parameter value"))?;
                out.push((node.to_owned(), name, value));
            }
        }
    }
    Ok(())
}

/// A YAML scalar or sequence of one type as a parameter value.
fn yaml_value(v: &serde_yaml::Value) -> Option<ParameterValue> {
    use serde_yaml::Value as Y;
    use ParameterValue as V;
    Some(match v {
        Y::Bool(b) => V::Boolean(*b),
        Y::Number(n) if n.is_i64() => V::Integer(n.as_i64()?),
        Y::Number(n) => V::Double(n.as_f64()?),
        Y::String(s) => V::String(s.clone()),
        Y::Sequence(items) => array_value(items.iter().map(yaml_value).collect::<Option<_>>()?)?,
        _ => return None,
    })
}

/// Whether the node pattern `pattern` of a parameter file matches the node
/// `fqn` (`/ns/name`): `*` matches one name token, `**` any number; a
/// pattern without a leading `/` is relative to the root.
pub fn node_pattern_matches(pattern: &str, fqn: &str) -> bool {
    fn go(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => go(&p[1..], n) || (!n.is_empty() && go(p, &n[1..])),
            (Some(&"*"), Some(_)) => go(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => go(&p[1..], &n[1..]),
            _ => false,
        }
    }
    let tokens = |s: &str| -> Vec<String> {
        s.trim_start_matches('/')
            .split('/')
            .filter(|t| !t.is_empty())
            .map(str::to_owned)
            .collect()
    };
    let (p, n) = (tokens(pattern), tokens(fqn));
    let p: Vec<&str> = p.iter().map(String::as_str).collect();
    let n: Vec<&str> = n.iter().map(String::as_str).collect();
    go(&p, &n)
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
                        let level = it.next().ok_or_else(|| missing(&arg))?;
                        // `NAME:=LEVEL` (a logger of its own) is a level for
                        // the whole process here: the nodes have one logger.
                        let l = level.rsplit(":=").next().unwrap_or(&level).to_owned();
                        if !crate::logging::LOG_LEVELS
                            .iter()
                            .any(|(ros, _)| *ros == l.to_ascii_lowercase())
                        {
                            return Err(RosError::BadRosArg {
                                arg: format!("--log-level {level}"),
                                reason: "levels are debug, info, warn, error, fatal".into(),
                            });
                        }
                        ros.log_level = Some(l);
                    }
                    "--params-file" => {
                        let file = it.next().ok_or_else(|| missing(&arg))?;
                        ros.params_files.push(ParamsFile::read(Path::new(&file))?);
                    }
                    _ => {
                        return Err(RosError::BadRosArg {
                            arg,
                            reason: "not supported (supported: -r, -p, --params-file, --log-level)"
                                .into(),
                        })
                    }
                }
            }
        }
        Ok((own, ros))
    }

    /// The `--ros-args` of this process's command line, and its own
    /// arguments, with the parameter files resolved for the node
    /// `default_node` (or its `-r __node:=` name): see
    /// [`resolve_params_files`](Self::resolve_params_files).
    pub fn from_process(default_node: &str) -> Result<(Vec<String>, RosArgs), RosError> {
        let (own, mut ros) = Self::split(std::env::args())?;
        ros.resolve_params_files(&[default_node]);
        Ok((own, ros))
    }

    /// Puts the parameters the parameter files give the nodes `default_nodes`
    /// (renamed by `-r __node:=` if given; in the `-r __ns:=` namespace) in
    /// front of the `-p` overrides, in file order, so that a `-p` wins as in
    /// rcl. Call it once.
    pub fn resolve_params_files(&mut self, default_nodes: &[&str]) {
        let ns = self
            .namespace
            .as_deref()
            .unwrap_or("/")
            .trim_end_matches('/');
        let fqns: Vec<String> = default_nodes
            .iter()
            .map(|n| format!("{ns}/{}", self.node_name.as_deref().unwrap_or(n)))
            .collect();
        let from_files: Vec<(String, ParameterValue)> = self
            .params_files
            .iter()
            .flat_map(|f| &f.entries)
            .filter(|(pattern, _, _)| fqns.iter().any(|fqn| node_pattern_matches(pattern, fqn)))
            .map(|(_, name, value)| (name.clone(), value.clone()))
            .collect();
        self.parameters.splice(0..0, from_files);
    }

    /// The remap rules that apply to the node `node_name` (its plain name).
    pub fn remaps_for<'a>(&'a self, node_name: &'a str) -> impl Iterator<Item = &'a Remap> + 'a {
        self.remaps
            .iter()
            .filter(move |r| r.node.as_deref().is_none_or(|n| n == node_name))
    }

    fn remap(&mut self, rule: &str) -> Result<(), RosError> {
        let bad = |reason: &str| RosError::BadRosArg {
            arg: rule.to_owned(),
            reason: reason.to_owned(),
        };
        let (lhs, to) = rule
            .split_once(":=")
            .ok_or_else(|| bad("a remap rule is [NODE:]FROM:=TO"))?;
        let (node, from) = match lhs.split_once(':') {
            Some((node, from)) => (Some(node.to_owned()), from),
            None => (None, lhs),
        };
        match from {
            "__node" | "__name" => self.node_name = Some(to.to_owned()),
            "__ns" => self.namespace = Some(to.to_owned()),
            _ => {
                // Checked now, so that a typo fails at start-up.
                for name in [from, to] {
                    crate::resolve_name("/", "/node", name).map_err(|e| {
                        bad(&format!("{name:?} is not a topic or service name: {e}"))
                    })?;
                }
                self.remaps.push(Remap {
                    node,
                    from: from.to_owned(),
                    to: to.to_owned(),
                });
            }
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
            vec!["p", "--ros-args", "-r", "/chatter:=bad name"],
            vec!["p", "--ros-args", "--params-file", "/no/such/params.yaml"],
            vec!["p", "--ros-args", "--log-level", "loud"],
            vec!["p", "--ros-args", "-p"],
            vec!["p", "--ros-args", "-p", "novalue"],
            vec!["p", "--ros-args", "--enclave", "/x"],
        ] {
            assert!(RosArgs::split(args.clone()).is_err(), "{args:?}");
        }
    }

    #[test]
    fn topic_remaps_are_kept_in_order_with_their_node() {
        let (_, ros) = RosArgs::split([
            "p",
            "--ros-args",
            "-r",
            "/joint_states:=/robot/joint_states",
            "-r",
            "panda_sim:~/commands:=/cmd",
        ])
        .unwrap();
        assert_eq!(
            ros.remaps,
            [
                Remap {
                    node: None,
                    from: "/joint_states".into(),
                    to: "/robot/joint_states".into()
                },
                Remap {
                    node: Some("panda_sim".into()),
                    from: "~/commands".into(),
                    to: "/cmd".into()
                },
            ]
        );
        assert_eq!(ros.remaps_for("panda_sim").count(), 2);
        assert_eq!(ros.remaps_for("ik_baseline").count(), 1);
    }

    #[test]
    fn params_files_apply_to_their_nodes_before_the_overrides() {
        let yaml = "
/**:
  ros__parameters:
    use_sim_time: false
panda_sim:
  ros__parameters:
    seed: 7
    control_rate_hz: 120.0
    nested:
      gain: [1, 2]
/robot/other:
  ros__parameters:
    seed: 9
";
        let file = ParamsFile::parse(Path::new("p.yaml"), yaml).unwrap();
        let mut ros = RosArgs {
            parameters: vec![("seed".into(), ParameterValue::Integer(3))],
            params_files: vec![file],
            ..RosArgs::default()
        };
        ros.resolve_params_files(&["panda_sim"]);
        use ParameterValue as V;
        assert_eq!(
            ros.parameters,
            [
                ("use_sim_time".to_owned(), V::Boolean(false)),
                ("seed".to_owned(), V::Integer(7)),
                ("control_rate_hz".to_owned(), V::Double(120.0)),
                ("nested.gain".to_owned(), V::IntegerArray(vec![1, 2])),
                // The -p override last: it wins.
                ("seed".to_owned(), V::Integer(3)),
            ]
        );
        let err = ParamsFile::parse(Path::new("p.yaml"), "panda_sim: {seed: 1}").unwrap_err();
        assert!(err.contains("ros__parameters"), "{err}");
    }

    #[test]
    fn node_patterns_match_as_rcl_does() {
        for (pattern, fqn, matches) in [
            ("/**", "/panda_sim", true),
            ("/**", "/robot/panda_sim", true),
            ("panda_sim", "/panda_sim", true),
            ("/panda_sim", "/robot/panda_sim", false),
            ("/**/panda_sim", "/robot/panda_sim", true),
            ("/robot/*", "/robot/panda_sim", true),
            ("/robot/*", "/panda_sim", false),
            ("ik_baseline", "/panda_sim", false),
        ] {
            assert_eq!(
                node_pattern_matches(pattern, fqn),
                matches,
                "{pattern} {fqn}"
            );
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
