//! The Rust structs and the ROS `.msg` / `.srv` files must agree.
//!
//! CDR is positional: a field added to a `.msg` file but not to the struct, or
//! two fields swapped, makes every message garbage on the wire without any
//! error. This test parses each interface file and checks the struct of the
//! same type field by field (name, order, type) and constant by constant.
//!
//! The project's own `ftc_interfaces` files are always checked. The standard
//! types are checked against the `.msg` files the ROS 2 wheels install
//! (`<venv>/share/<package>/msg`), found through `FTC_ROS_SHARE` or the
//! workspace's `.venv`; without them that part is skipped with a note, and
//! under `CI=true` that is a failure.

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
};

use ftc_msgs::{
    builtin_interfaces, diagnostic_msgs, ftc_interfaces as ftc,
    schema::{fields_of, Field, Shape},
    sensor_msgs, std_msgs, std_srvs, type_description_interfaces as tdi, RosMessage, RosService,
};

/// A parsed interface file: its fields (type, name) and constants (name, value).
#[derive(Debug, Default)]
struct Definition {
    fields: Vec<(String, String)>,
    constants: BTreeMap<String, String>,
}

fn parse_definition(text: &str) -> Definition {
    let mut def = Definition::default();
    for raw in text.lines() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (ty, rest) = line.split_once(char::is_whitespace).expect("type and name");
        let rest = rest.trim();
        let name_end = rest.find(|c: char| c.is_whitespace() || c == '=' || c == '#');
        let name = &rest[..name_end.unwrap_or(rest.len())];
        let after = rest[name.len()..].trim_start();
        if let Some(value) = after.strip_prefix('=') {
            let value = value.trim();
            let value = if let Some(quoted) = value.strip_prefix('"') {
                quoted[..quoted.find('"').expect("closing quote")].to_owned()
            } else {
                value.split('#').next().unwrap().trim().to_owned()
            };
            def.constants.insert(name.to_owned(), value);
        } else {
            def.fields.push((ty.to_owned(), name.to_owned()));
        }
    }
    def
}

fn parse_service(text: &str) -> (Definition, Definition) {
    let lines: Vec<&str> = text.lines().collect();
    let split = lines
        .iter()
        .position(|l| l.trim() == "---")
        .expect("a .srv needs a --- line");
    (
        parse_definition(&lines[..split].join("\n")),
        parse_definition(&lines[split + 1..].join("\n")),
    )
}

/// Whether this is a CI run (`CI` set to `true` or `1`), where every build
/// product and the venv are expected (tests/build_products.py says the same
/// for the Python tests).
fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v.eq_ignore_ascii_case("true") || v == "1")
}

/// Where the interface files are found.
struct Files {
    own: PathBuf,
    standard: Option<PathBuf>,
}

impl Files {
    fn locate() -> Self {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let installed = std::env::var_os("FTC_ROS_SHARE")
            .map(PathBuf::from)
            .or_else(|| Some(root.join("../.venv/share")))
            .filter(|p| p.join("std_msgs/msg/Header.msg").is_file());
        assert!(
            installed.is_some() || !in_ci(),
            "no ROS 2 share dir (FTC_ROS_SHARE or .venv/share) under CI=true: \
             run scripts/setup-python.sh before the Rust tests"
        );
        // Without a venv: the copies compiled into the crate (which the
        // next test compares with the installed files when there are some).
        let standard = installed.or_else(|| Some(root.join("definitions")));
        Files {
            own: root.join("ftc_interfaces"),
            standard,
        }
    }

    fn path(&self, package: &str, kind: &str, name: &str) -> Option<PathBuf> {
        let dir = if package == "ftc_interfaces" {
            Some(self.own.clone())
        } else {
            self.standard.as_ref().map(|s| s.join(package))
        };
        let path = dir?.join(kind).join(format!("{name}.{kind}"));
        assert!(
            path.is_file() || package != "ftc_interfaces",
            "{} is missing",
            path.display()
        );
        path.is_file().then_some(path)
    }

    fn read(&self, package: &str, kind: &str, name: &str) -> Option<String> {
        self.path(package, kind, name)
            .map(|p| std::fs::read_to_string(p).unwrap())
    }
}

const PLACEHOLDER: &str = "structure_needs_at_least_one_member";

/// Checks the Rust fields against a parsed definition of `package/type_name`.
fn check_fields(files: &Files, package: &str, what: &str, def: &Definition, fields: &[Field]) {
    if def.fields.is_empty() {
        assert!(
            fields.len() == 1 && fields[0].name == PLACEHOLDER && fields[0].shape == Shape::U8,
            "{what}: an empty ROS message needs exactly one `{PLACEHOLDER}: u8` in Rust, found {fields:?}"
        );
        return;
    }
    let ros: Vec<&str> = def.fields.iter().map(|(_, n)| n.as_str()).collect();
    let rust: Vec<&str> = fields.iter().map(|f| f.name).collect();
    assert_eq!(
        rust, ros,
        "{what}: field names or order differ (Rust left, .msg right)"
    );
    for ((ty, name), field) in def.fields.iter().zip(fields) {
        check_type(files, package, &format!("{what}.{name}"), ty, &field.shape);
    }
}

fn check_type(files: &Files, package: &str, what: &str, ty: &str, shape: &Shape) {
    if let Some(open) = ty.find('[') {
        let element = &ty[..open];
        let bound = &ty[open + 1..ty.len() - 1];
        match (bound, shape) {
            ("", Shape::Sequence(el)) => {
                if let Some(el) = el {
                    check_type(files, package, what, element, el);
                }
            }
            (b, Shape::Sequence(el)) if b.starts_with("<=") => {
                if let Some(el) = el {
                    check_type(files, package, what, element, el);
                }
            }
            (n, Shape::Array(len, el)) if n.parse::<usize>().ok() == Some(*len) => {
                if let Some(el) = el {
                    check_type(files, package, what, element, el);
                }
            }
            _ => panic!("{what}: .msg type {ty} but Rust layout {shape:?}"),
        }
        return;
    }
    let expected = match ty {
        "bool" => Some(Shape::Bool),
        "byte" | "char" | "uint8" => Some(Shape::U8),
        "int8" => Some(Shape::I8),
        "int16" => Some(Shape::I16),
        "uint16" => Some(Shape::U16),
        "int32" => Some(Shape::I32),
        "uint32" => Some(Shape::U32),
        "int64" => Some(Shape::I64),
        "uint64" => Some(Shape::U64),
        "float32" => Some(Shape::F32),
        "float64" => Some(Shape::F64),
        t if t == "string" || t.starts_with("string<=") => Some(Shape::String),
        _ => None,
    };
    if let Some(expected) = expected {
        assert_eq!(*shape, expected, "{what}: .msg type {ty}");
        return;
    }
    // A nested message: same name, and (where its file is at hand) same fields.
    let (pkg, name) = ty.split_once('/').unwrap_or((package, ty));
    let Shape::Struct {
        name: rust_name,
        fields,
    } = shape
    else {
        panic!("{what}: .msg type {ty} is a message but Rust layout is {shape:?}");
    };
    assert_eq!(*rust_name, name, "{what}: nested type");
    if let Some(text) = files.read(pkg, "msg", name) {
        check_fields(
            files,
            pkg,
            &format!("{what} ({pkg}/{name})"),
            &parse_definition(&text),
            fields,
        );
    }
}

fn check_constants(what: &str, def: &Definition, rust: &[(&str, String)]) {
    let rust: BTreeMap<String, String> = rust
        .iter()
        .map(|(n, v)| (n.to_string(), v.clone()))
        .collect();
    assert_eq!(
        rust, def.constants,
        "{what}: constants differ (Rust left, file right)"
    );
}

fn check_message<T: RosMessage>(files: &Files, constants: &[(&str, String)]) -> bool {
    check_message_fields::<T>(files, Some(constants))
}

/// The fields of `T` against its file, and its constants unless `constants` is
/// `None` (a type whose constants are not mirrored in Rust).
fn check_message_fields<T: RosMessage>(
    files: &Files,
    constants: Option<&[(&str, String)]>,
) -> bool {
    let tn = T::TYPE_NAME;
    let Some(text) = files.read(tn.package, "msg", tn.name) else {
        return false;
    };
    let def = parse_definition(&text);
    check_fields(
        files,
        tn.package,
        &tn.to_string(),
        &def,
        &fields_of::<T>().unwrap(),
    );
    if let Some(constants) = constants {
        check_constants(&tn.to_string(), &def, constants);
    }
    true
}

fn check_service<S: RosService>(files: &Files, request_constants: &[(&str, String)]) -> bool {
    let tn = S::TYPE_NAME;
    let Some(text) = files.read(tn.package, "srv", tn.name) else {
        return false;
    };
    let (req, resp) = parse_service(&text);
    assert_eq!(
        <S::Request as RosMessage>::TYPE_NAME.name,
        format!("{}_Request", tn.name)
    );
    assert_eq!(
        <S::Response as RosMessage>::TYPE_NAME.name,
        format!("{}_Response", tn.name)
    );
    check_fields(
        files,
        tn.package,
        &format!("{tn} request"),
        &req,
        &fields_of::<S::Request>().unwrap(),
    );
    check_fields(
        files,
        tn.package,
        &format!("{tn} response"),
        &resp,
        &fields_of::<S::Response>().unwrap(),
    );
    check_constants(&format!("{tn} request"), &req, request_constants);
    check_constants(&format!("{tn} response"), &resp, &[]);
    true
}

fn s(v: &str) -> String {
    v.to_owned()
}

#[test]
fn own_interfaces_match_their_files() {
    let files = Files::locate();
    let all_checked = [
        check_message::<ftc::FaultStatus>(&files, &[]),
        check_message::<ftc::EpisodeStatus>(&files, &[]),
        check_message::<ftc::ActivePolicy>(&files, &[]),
        check_message::<ftc::TrainingProgress>(&files, &[]),
        check_service::<ftc::InjectFault>(
            &files,
            &[
                ("MODEL_LOCKED", s(ftc::InjectFaultRequest::MODEL_LOCKED)),
                ("MODEL_STUCK_AT", s(ftc::InjectFaultRequest::MODEL_STUCK_AT)),
                ("MODEL_LIMP", s(ftc::InjectFaultRequest::MODEL_LIMP)),
                ("MODEL_WEAK", s(ftc::InjectFaultRequest::MODEL_WEAK)),
                (
                    "SCHEDULE_ALWAYS",
                    s(ftc::InjectFaultRequest::SCHEDULE_ALWAYS),
                ),
                (
                    "SCHEDULE_FIRST_HALF",
                    s(ftc::InjectFaultRequest::SCHEDULE_FIRST_HALF),
                ),
                (
                    "SCHEDULE_SECOND_HALF",
                    s(ftc::InjectFaultRequest::SCHEDULE_SECOND_HALF),
                ),
                (
                    "SCHEDULE_INTERMITTENT",
                    s(ftc::InjectFaultRequest::SCHEDULE_INTERMITTENT),
                ),
                (
                    "SCHEDULE_INTERMITTENT_DWELL",
                    s(ftc::InjectFaultRequest::SCHEDULE_INTERMITTENT_DWELL),
                ),
                (
                    "SCHEDULE_WINDOW",
                    s(ftc::InjectFaultRequest::SCHEDULE_WINDOW),
                ),
                ("SCHEDULE_ONSET", s(ftc::InjectFaultRequest::SCHEDULE_ONSET)),
                (
                    "DEFAULT_SWITCH_STEP",
                    ftc::InjectFaultRequest::DEFAULT_SWITCH_STEP.to_string(),
                ),
            ],
        ),
        check_service::<ftc::ResetEpisode>(&files, &[]),
        check_service::<ftc::LoadScenario>(&files, &[]),
        check_service::<ftc::SwapPolicy>(&files, &[]),
    ];
    assert!(all_checked.iter().all(|&c| c));
}

#[test]
fn every_own_interface_file_has_a_struct() {
    // A new .msg/.srv file without a Rust struct (or a struct for a deleted
    // file) must fail here.
    let files = Files::locate();
    let mut found = Vec::new();
    for kind in ["msg", "srv"] {
        for entry in std::fs::read_dir(files.own.join(kind)).unwrap() {
            let name = entry.unwrap().file_name().into_string().unwrap();
            if let Some(stem) = name.strip_suffix(&format!(".{kind}")) {
                found.push(format!("{kind}/{stem}"));
            }
        }
    }
    found.sort();
    let rust = [
        "msg/ActivePolicy",
        "msg/EpisodeStatus",
        "msg/FaultStatus",
        "msg/TrainingProgress",
        "srv/InjectFault",
        "srv/LoadScenario",
        "srv/ResetEpisode",
        "srv/SwapPolicy",
    ];
    assert_eq!(found, rust);
    // ... and CMakeLists.txt generates each of them.
    let cmake = std::fs::read_to_string(files.own.join("CMakeLists.txt")).unwrap();
    for f in rust {
        let kind = &f[..3];
        assert!(
            cmake.contains(&format!("\"{f}.{kind}\"")),
            "CMakeLists.txt does not list {f}.{kind}"
        );
    }
}

#[test]
fn standard_types_match_the_installed_files() {
    let files = Files::locate();
    if files.standard.is_none() {
        eprintln!("note: no ROS 2 share dir (set FTC_ROS_SHARE or create .venv); standard types not checked");
        return;
    }
    let checked = [
        check_message::<builtin_interfaces::Time>(&files, &[]),
        check_message::<builtin_interfaces::Duration>(&files, &[]),
        check_message::<std_msgs::Header>(&files, &[]),
        check_message::<std_msgs::StringMsg>(&files, &[]),
        check_message::<std_msgs::MultiArrayDimension>(&files, &[]),
        check_message::<std_msgs::MultiArrayLayout>(&files, &[]),
        check_message::<std_msgs::Float64MultiArray>(&files, &[]),
        check_message::<sensor_msgs::JointState>(&files, &[]),
        check_message::<diagnostic_msgs::KeyValue>(&files, &[]),
        check_message::<diagnostic_msgs::DiagnosticStatus>(
            &files,
            &[
                ("OK", diagnostic_msgs::DiagnosticStatus::OK.to_string()),
                ("WARN", diagnostic_msgs::DiagnosticStatus::WARN.to_string()),
                (
                    "ERROR",
                    diagnostic_msgs::DiagnosticStatus::ERROR.to_string(),
                ),
                (
                    "STALE",
                    diagnostic_msgs::DiagnosticStatus::STALE.to_string(),
                ),
            ],
        ),
        check_message::<diagnostic_msgs::DiagnosticArray>(&files, &[]),
        check_message::<ftc_msgs::rosgraph_msgs::Clock>(&files, &[]),
        check_message::<ftc_msgs::geometry_msgs::Vector3>(&files, &[]),
        check_message::<ftc_msgs::geometry_msgs::Quaternion>(&files, &[]),
        check_message::<ftc_msgs::geometry_msgs::Transform>(&files, &[]),
        check_message::<ftc_msgs::geometry_msgs::TransformStamped>(&files, &[]),
        // tf2_msgs is not among the wheels: the package msgs/tf2_msgs, built
        // into the venv by scripts/build-interfaces.sh.
        check_message::<ftc_msgs::tf2_msgs::TFMessage>(&files, &[]),
        check_service::<std_srvs::Trigger>(&files, &[]),
        check_service::<std_srvs::SetBool>(&files, &[]),
        // FieldType's 70 FIELD_TYPE_* ids are not mirrored in Rust: the
        // descriptions carry them as data from rosidl's JSON.
        check_message_fields::<tdi::FieldType>(&files, None),
        check_message::<tdi::Field>(&files, &[]),
        check_message::<tdi::IndividualTypeDescription>(&files, &[]),
        check_message::<tdi::TypeDescription>(&files, &[]),
        check_message::<tdi::TypeSource>(&files, &[]),
        check_message::<tdi::KeyValue>(&files, &[]),
        check_service::<tdi::GetTypeDescription>(&files, &[]),
    ];
    assert!(
        checked.iter().all(|&c| c),
        "some standard .msg files are missing: {checked:?}"
    );
}

/// The copies in `msgs/definitions` (what `ftc_msgs::definition` compiles in
/// and recordings carry) are the installed ROS 2 files, byte for byte.
#[test]
fn compiled_in_definitions_are_the_installed_files() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let Some(share) = std::env::var_os("FTC_ROS_SHARE")
        .map(PathBuf::from)
        .or_else(|| Some(root.join("../.venv/share")))
        .filter(|p| p.join("std_msgs/msg/Header.msg").is_file())
    else {
        // Under CI the venv exists (scripts/test.sh makes it before the Rust
        // tests): a missing share dir there is a broken setup, not a skip.
        assert!(
            !in_ci(),
            "no ROS 2 share dir (FTC_ROS_SHARE or .venv/share) under CI=true: \
             run scripts/setup-python.sh before the Rust tests"
        );
        eprintln!("note: no ROS 2 share dir; compiled-in definitions not compared");
        return;
    };
    for t in ftc_msgs::definition::KNOWN_TYPES {
        if t.package == "ftc_interfaces" {
            continue;
        }
        let installed = share
            .join(t.package)
            .join("msg")
            .join(format!("{}.msg", t.name));
        let installed = std::fs::read_to_string(&installed)
            .unwrap_or_else(|e| panic!("{}: {e}", installed.display()));
        assert_eq!(
            ftc_msgs::definition::message_definition(*t),
            Some(installed.as_str()),
            "{t}"
        );
    }
}

#[test]
fn parser_reads_constants_defaults_and_comments() {
    let def = parse_definition(
        "# comment\nstring A=\"x # not a comment\"\nbyte B=3 # comment\nint32 count 5\nfloat64[3] v # c\n",
    );
    assert_eq!(def.constants["A"], "x # not a comment");
    assert_eq!(def.constants["B"], "3");
    assert_eq!(
        def.fields,
        [(s("int32"), s("count")), (s("float64[3]"), s("v"))]
    );
}
