//! The `task` parameter every ftc node takes: the task file it runs
//! (default: the shipped `assets/task.yaml`). `ftc launch --task FILE` gives
//! the same file to the simulator and the controller, so both run one task.

use std::{path::PathBuf, sync::Arc};

use anyhow::Context as _;
use ftc_core::config::TaskConfig;
use ftc_ros::ParamSpec;
use ros2_client::ParameterValue;

/// `task`: the task file (YAML); empty for the shipped one.
pub const TASK: &str = "task";

/// The `task` parameter's declaration (read only: a node runs one task).
pub fn task_param() -> ParamSpec {
    ParamSpec::string(TASK, "")
        .read_only()
        .describe("the task file (YAML) this node runs; empty: the shipped assets/task.yaml. Give every node of a graph the same file (ftc launch --task does). Read only: a new task needs a restart")
}

/// The task file a `task` value names (empty: the shipped one).
pub fn task_file(value: &str) -> PathBuf {
    if value.trim().is_empty() {
        ftc_core::assets::asset("task.yaml")
    } else {
        PathBuf::from(value)
    }
}

/// The task file named by the start-up overrides (`-p task:=FILE`, or a
/// params file), before the table is installed: a node that checks other
/// parameters against the task needs it first.
pub fn task_file_from_overrides(overrides: &[(String, ParameterValue)]) -> PathBuf {
    let value = overrides.iter().rev().find_map(|(name, v)| match v {
        ParameterValue::String(s) if name == TASK => Some(s.as_str()),
        _ => None,
    });
    task_file(value.unwrap_or(""))
}

/// The task in `file`, loaded and validated, with the file's name in any
/// error.
pub fn load_task(file: &std::path::Path) -> anyhow::Result<Arc<TaskConfig>> {
    let cfg = TaskConfig::from_file(file)
        .with_context(|| format!("loading the task {}", file.display()))?;
    Ok(Arc::new(cfg))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_task_is_the_shipped_one_and_the_last_override_wins() {
        assert_eq!(task_file(""), ftc_core::assets::asset("task.yaml"));
        let overrides = vec![
            (TASK.to_owned(), ParameterValue::String("/a.yaml".into())),
            ("seed".to_owned(), ParameterValue::Integer(3)),
            (TASK.to_owned(), ParameterValue::String("/b.yaml".into())),
        ];
        assert_eq!(
            task_file_from_overrides(&overrides),
            PathBuf::from("/b.yaml")
        );
        assert_eq!(
            task_file_from_overrides(&[]),
            ftc_core::assets::asset("task.yaml")
        );
    }

    #[test]
    fn a_bad_task_file_is_named_in_the_error() {
        let err = load_task(std::path::Path::new("/no/such/task.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("/no/such/task.yaml"), "{err}");
        assert!(load_task(&task_file("")).is_ok());
    }
}
