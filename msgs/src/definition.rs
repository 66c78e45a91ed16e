//! The ROS `.msg` definitions of the message types, as rosbag2 stores them.
//!
//! A rosbag2 MCAP file gives each topic a schema of encoding `ros2msg`: the
//! `.msg` text of the topic's type, followed by the text of every type it
//! uses, each after a separator line and a `MSG: package/Type` line (the
//! layout `ros2 bag record` writes and `ros2 bag play`, Foxglove and the
//! `rosbags` package read). [`message_definition`] gives one type's text,
//! [`full_definition`] the whole schema.
//!
//! The standard types' files are copies of the ROS 2 Jazzy ones
//! (`msgs/definitions/`), the project's own are the files of the
//! `ftc_interfaces` package; both are compiled in, so writing a bag needs no
//! ROS install.

use crate::TypeName;

/// The line between two definitions in a rosbag2 schema.
pub const SEPARATOR: &str =
    "================================================================================";

macro_rules! definitions {
    ($(($package:literal, $name:literal, $path:literal)),* $(,)?) => {
        /// Every type whose definition is compiled in.
        pub const KNOWN_TYPES: &[TypeName] = &[$(TypeName::new($package, $name)),*];

        /// The `.msg` text of one message type, if it is compiled in.
        pub fn message_definition(t: TypeName) -> Option<&'static str> {
            match (t.package, t.name) {
                $(($package, $name) => Some(include_str!($path)),)*
                _ => None,
            }
        }
    };
}

definitions![
    (
        "builtin_interfaces",
        "Time",
        "../definitions/builtin_interfaces/msg/Time.msg"
    ),
    (
        "builtin_interfaces",
        "Duration",
        "../definitions/builtin_interfaces/msg/Duration.msg"
    ),
    (
        "std_msgs",
        "Header",
        "../definitions/std_msgs/msg/Header.msg"
    ),
    (
        "std_msgs",
        "String",
        "../definitions/std_msgs/msg/String.msg"
    ),
    (
        "std_msgs",
        "MultiArrayDimension",
        "../definitions/std_msgs/msg/MultiArrayDimension.msg"
    ),
    (
        "std_msgs",
        "MultiArrayLayout",
        "../definitions/std_msgs/msg/MultiArrayLayout.msg"
    ),
    (
        "std_msgs",
        "Float64MultiArray",
        "../definitions/std_msgs/msg/Float64MultiArray.msg"
    ),
    (
        "sensor_msgs",
        "JointState",
        "../definitions/sensor_msgs/msg/JointState.msg"
    ),
    (
        "diagnostic_msgs",
        "KeyValue",
        "../definitions/diagnostic_msgs/msg/KeyValue.msg"
    ),
    (
        "diagnostic_msgs",
        "DiagnosticStatus",
        "../definitions/diagnostic_msgs/msg/DiagnosticStatus.msg"
    ),
    (
        "diagnostic_msgs",
        "DiagnosticArray",
        "../definitions/diagnostic_msgs/msg/DiagnosticArray.msg"
    ),
    (
        "geometry_msgs",
        "Vector3",
        "../definitions/geometry_msgs/msg/Vector3.msg"
    ),
    (
        "geometry_msgs",
        "Quaternion",
        "../definitions/geometry_msgs/msg/Quaternion.msg"
    ),
    (
        "geometry_msgs",
        "Transform",
        "../definitions/geometry_msgs/msg/Transform.msg"
    ),
    (
        "geometry_msgs",
        "TransformStamped",
        "../definitions/geometry_msgs/msg/TransformStamped.msg"
    ),
    (
        "tf2_msgs",
        "TFMessage",
        "../definitions/tf2_msgs/msg/TFMessage.msg"
    ),
    (
        "rosgraph_msgs",
        "Clock",
        "../definitions/rosgraph_msgs/msg/Clock.msg"
    ),
    (
        "ftc_interfaces",
        "FaultStatus",
        "../ftc_interfaces/msg/FaultStatus.msg"
    ),
    (
        "ftc_interfaces",
        "EpisodeStatus",
        "../ftc_interfaces/msg/EpisodeStatus.msg"
    ),
    (
        "ftc_interfaces",
        "ActivePolicy",
        "../ftc_interfaces/msg/ActivePolicy.msg"
    ),
    (
        "ftc_interfaces",
        "TrainingProgress",
        "../ftc_interfaces/msg/TrainingProgress.msg"
    ),
];

/// A type a definition refers to that is not compiled in.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("no message definition of {missing} (needed by {needed_by})")]
pub struct UnknownType {
    /// The type without a definition, `package/Type`.
    pub missing: String,
    /// The type whose definition names it.
    pub needed_by: String,
}

/// The built-in field types of `.msg` files (those that name no message).
const PRIMITIVES: [&str; 17] = [
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring", "float", "double",
];

/// The message types the fields of `text` (a `.msg` of `package`) use, in
/// order of first use: `pkg/Type`, or `Type` of the same package.
pub fn field_types(package: &str, text: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = line.split_whitespace().next() else {
            continue;
        };
        // `name=value` after the type makes a constant, which is always primitive.
        let base = ty.split('[').next().unwrap_or(ty);
        let base = base.split("<=").next().unwrap_or(base);
        if PRIMITIVES.contains(&base) {
            continue;
        }
        let (pkg, name) = match base.split_once('/') {
            Some((p, n)) => (p.to_owned(), n.rsplit('/').next().unwrap_or(n).to_owned()),
            None => (package.to_owned(), base.to_owned()),
        };
        if !out.iter().any(|(p, n)| *p == pkg && *n == name) {
            out.push((pkg, name));
        }
    }
    out
}

/// The rosbag2 schema of `t`: its `.msg` text, then each type it uses
/// (transitively, each once, depth first) after [`SEPARATOR`] and
/// `MSG: package/Type`.
pub fn full_definition(t: TypeName) -> Result<String, UnknownType> {
    let root = message_definition(t).ok_or_else(|| UnknownType {
        missing: t.to_string(),
        needed_by: t.to_string(),
    })?;
    let mut out = String::from(root);
    let mut seen = vec![(t.package.to_owned(), t.name.to_owned())];
    let mut stack: Vec<(String, String, String)> = field_types(t.package, root)
        .into_iter()
        .rev()
        .map(|(p, n)| (p, n, t.to_string()))
        .collect();
    while let Some((pkg, name, needed_by)) = stack.pop() {
        if seen.iter().any(|(p, n)| *p == pkg && *n == name) {
            continue;
        }
        let text = KNOWN_TYPES
            .iter()
            .find(|k| k.package == pkg && k.name == name)
            .and_then(|k| message_definition(*k))
            .ok_or_else(|| UnknownType {
                missing: format!("{pkg}/{name}"),
                needed_by: needed_by.clone(),
            })?;
        if !out.ends_with('\n') {
            out.push('\n');
        }
        out.push_str(SEPARATOR);
        out.push_str("\nMSG: ");
        out.push_str(&pkg);
        out.push('/');
        out.push_str(&name);
        out.push('\n');
        out.push_str(text);
        let here = format!("{pkg}/{name}");
        for (p, n) in field_types(&pkg, text).into_iter().rev() {
            stack.push((p, n, here.clone()));
        }
        seen.push((pkg, name));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_compiled_in_definition_resolves_all_its_types() {
        for t in KNOWN_TYPES {
            full_definition(*t).unwrap_or_else(|e| panic!("{t}: {e}"));
        }
    }

    #[test]
    fn a_joint_state_schema_is_laid_out_as_rosbag2_writes_it() {
        let s = full_definition(TypeName::new("sensor_msgs", "JointState")).unwrap();
        let msgs: Vec<&str> = s.lines().filter(|l| l.starts_with("MSG: ")).collect();
        assert_eq!(
            msgs,
            ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
        );
        assert!(
            s.starts_with(message_definition(TypeName::new("sensor_msgs", "JointState")).unwrap())
        );
        assert_eq!(s.matches(SEPARATOR).count(), 2);
    }

    #[test]
    fn same_package_names_and_arrays_resolve() {
        let s = full_definition(TypeName::new("diagnostic_msgs", "DiagnosticArray")).unwrap();
        for t in [
            "MSG: std_msgs/Header",
            "MSG: builtin_interfaces/Time",
            "MSG: diagnostic_msgs/DiagnosticStatus",
            "MSG: diagnostic_msgs/KeyValue",
        ] {
            assert!(s.lines().any(|l| l == t), "{t} missing in\n{s}");
        }
        let s = full_definition(TypeName::new("ftc_interfaces", "EpisodeStatus")).unwrap();
        assert!(s.lines().any(|l| l == "MSG: ftc_interfaces/FaultStatus"));
    }

    #[test]
    fn an_unknown_type_is_named_with_who_needs_it() {
        assert_eq!(
            field_types(
                "p",
                "uint8 X=1\nfloat64[<=3] a\nstring<=5 s\nOther[] o # c\nq/R r"
            ),
            [("p".into(), "Other".into()), ("q".into(), "R".into())]
        );
        let e = full_definition(TypeName::new("nav_msgs", "Odometry")).unwrap_err();
        assert_eq!(e.missing, "nav_msgs/Odometry");
    }
}
