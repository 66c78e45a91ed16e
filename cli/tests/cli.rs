//! `ftc` as a user runs it: argument handling, refusals and what the
//! commands write (the graph commands are tested in tests/ros/ with rclpy).

use std::path::PathBuf;
use std::process::{Command, Output};

fn ftc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ftc"))
        .args(args)
        .output()
        .expect("running ftc")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ftc-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn help_lists_every_command() {
    let out = ftc(&["--help"]);
    assert!(out.status.success());
    let help = text(&out.stdout);
    for cmd in [
        "episode",
        "eval",
        "report",
        "feasibility",
        "campaign",
        "launch",
        "demo",
    ] {
        assert!(help.contains(cmd), "`ftc --help` lacks {cmd}:\n{help}");
    }
}

#[test]
fn an_unknown_controller_is_refused_with_the_choices() {
    let out = ftc(&["episode", "--controller", "ik-magic"]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(err.contains("ik-magic"), "{err}");
    // The refusal names what would have been accepted.
    for choice in ["ik-closed-loop", "ik-qp-fault-aware-oracle", ".onnx"] {
        assert!(err.contains(choice), "the refusal lacks {choice}: {err}");
    }
}

/// The `--controller` help of each command lists core's IK modes (the
/// help text is written out for clap; core's list is the one source).
#[test]
fn controller_help_lists_every_ik_mode_of_core() {
    for cmd in ["episode", "eval", "report", "launch"] {
        let out = ftc(&[cmd, "--help"]);
        assert!(out.status.success(), "ftc {cmd} --help failed");
        let help = text(&out.stdout);
        let words: Vec<&str> = help
            .split(|c: char| !(c.is_ascii_lowercase() || c == '-'))
            .collect();
        for mode in ftc_core::controller::IkMode::NAMES {
            assert!(
                words.contains(&mode),
                "`ftc {cmd} --help` lacks the IK mode {mode}:\n{help}"
            );
        }
    }
}

#[test]
fn an_unknown_scenario_and_a_bad_fault_model_are_refused() {
    let out = ftc(&["episode", "--scenario", "no_such_scenario"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("no_such_scenario"),
        "{}",
        text(&out.stderr)
    );
    let out = ftc(&["episode", "--fault-model", "stuck_at:banana"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("banana"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn a_missing_task_file_is_refused_with_its_path() {
    let out = ftc(&["--task", "/nonexistent/task.yaml", "episode"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("/nonexistent/task.yaml"),
        "{}",
        text(&out.stderr)
    );
}

/// `ftc eval` of closed-loop IK on two scenarios, 3 episodes from seed 5, plus `outputs`.
fn eval(outputs: &[&str]) -> Output {
    let mut args = vec![
        "eval",
        "--controller",
        "ik-closed-loop",
        "--scenarios",
        "no_fault,permanent",
        "--episodes",
        "3",
        "--seed",
        "5",
    ];
    args.extend_from_slice(outputs);
    ftc(&args)
}

#[test]
fn eval_writes_its_table_as_json_csv_and_markdown() {
    let dir = scratch("eval");
    let (json, csv, md) = (dir.join("e.json"), dir.join("e.csv"), dir.join("e.md"));
    let out = eval(&[
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--md",
        md.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["controller"], "ik-closed-loop");
    assert_eq!(v["episodes"], 3);
    let rows = v["scenarios"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for row in rows {
        let rate = row["success_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&rate), "{row}");
        let (lo, hi) = (
            row["ci95_low"].as_f64().unwrap(),
            row["ci95_high"].as_f64().unwrap(),
        );
        assert!(lo <= rate && rate <= hi, "{row}");
        assert_eq!(row["episodes"], 3);
    }
    let csv = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(csv.lines().count(), 3, "a header and two rows:\n{csv}");
    let md = std::fs::read_to_string(&md).unwrap();
    assert!(md.contains("no_fault") && md.contains("permanent"), "{md}");
    // The same evaluation again gives the same figures (seeded).
    let again = dir.join("again.json");
    let out = eval(&["--json", again.to_str().unwrap()]);
    assert!(out.status.success());
    let w: serde_json::Value = serde_json::from_slice(&std::fs::read(&again).unwrap()).unwrap();
    assert_eq!(v["scenarios"], w["scenarios"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_in_process_demo_states_the_task_rule_from_the_config() {
    let out = ftc(&["demo", "--in-process"]);
    let stdout = text(&out.stdout);
    // The rule comes from assets/task.yaml: 0.37 m, 500 steps at 60 Hz.
    assert!(
        stdout.contains("success = drawer open > 0.37 m within 8.3 s"),
        "{stdout}"
    );
    // Four acts, each with its outcome.
    assert_eq!(stdout.matches("   → ").count(), 4, "{stdout}");
    assert!(
        out.status.code().is_some(),
        "the demo ends with an exit code: {:?}",
        out.status
    );
}
