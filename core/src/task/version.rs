//! The task version: one string that changes when, and only when, what a
//! policy sees and drives changes (the physics, timing, drives, observation
//! and action), so the policy runtime can refuse a policy trained on another
//! task. The trainer stamps it into every exported policy (`task_version`).
//!
//! It hashes the *parsed* definition, not the files' bytes: the task config
//! as loaded from its YAML file and both URDFs (the arm and the cabinet, whose
//! masses, limits and geometry are the dynamics) as urdf-rs reads them, each
//! in serde_json's canonical form (object keys sorted). A comment or a
//! reformatting keeps the version; a changed value or URDF does not. The
//! reward and the success rule are left out: they shape training and scoring,
//! not what the policy meets on the robot (the shipped policy was trained in
//! stages under different rewards).

use std::path::Path;

use crate::config::TaskConfig;
use crate::error::{CoreError, Result};
use crate::urdf;

/// Prefix of a task version string (16 lower-case hex digits follow).
pub const TASK_VERSION_PREFIX: &str = "task-model-fnv1a64:";

/// 64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3): a
/// simple, stable, dependency-free hash that any language recomputes in a few
/// lines.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The version of the task `cfg`: [`TASK_VERSION_PREFIX`] + the FNV-1a-64,
/// in 16 hex digits, of the canonical JSON of `cfg` without its `reward` and
/// `success` sections, then of its robot URDF, then of its cabinet URDF
/// (each parsed), separated by a NUL byte.
pub fn task_version(cfg: &TaskConfig) -> Result<String> {
    if cfg.perturbed {
        return Err(CoreError::InvalidValue {
            field: "task version".into(),
            value: "a perturbed task".into(),
            reason: "a perturbed world is not a task a policy can be trained on or checked against"
                .into(),
        });
    }
    let mut interface =
        serde_json::to_value(cfg).map_err(|e| not_serialisable("task config", &e))?;
    if let Some(sections) = interface.as_object_mut() {
        sections.remove("reward");
        sections.remove("success");
    }
    let mut canonical = to_json(&interface, "task config")?;
    for path in [cfg.robot_urdf_path(), cfg.cabinet_urdf_path()] {
        canonical.push(0);
        canonical.extend(to_json(&urdf::load(&path)?, &path.display().to_string())?);
    }
    Ok(format!("{TASK_VERSION_PREFIX}{:016x}", fnv1a64(&canonical)))
}

/// [`task_version`] of the task file at `path` (loaded and validated first).
pub fn task_version_of_file(path: &Path) -> Result<String> {
    task_version(&TaskConfig::from_file(path)?)
}

fn to_json<T: serde::Serialize>(value: &T, what: &str) -> Result<Vec<u8>> {
    serde_json::to_vec(value).map_err(|e| not_serialisable(what, &e))
}

fn not_serialisable(what: &str, e: &serde_json::Error) -> CoreError {
    CoreError::InvalidValue {
        field: "task version".into(),
        value: what.into(),
        reason: format!("cannot serialise it: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_matches_the_reference_vectors() {
        // From the FNV reference (draft-eastlake-fnv): "" and "a".
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    fn copy_assets(dir: &Path, edit_task: impl Fn(String) -> String) -> std::path::PathBuf {
        for f in ["panda.urdf", "cabinet.urdf", "franka_limits.yaml"] {
            std::fs::copy(crate::assets::asset(f), dir.join(f)).unwrap();
        }
        let task = std::fs::read_to_string(crate::assets::asset("task.yaml")).unwrap();
        let path = dir.join("task.yaml");
        std::fs::write(&path, edit_task(task)).unwrap();
        path
    }

    fn temp_dir(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("ftc-task-version-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_comment_in_the_task_file_keeps_the_version() {
        let shipped = task_version_of_file(&crate::assets::asset("task.yaml")).unwrap();
        assert!(
            shipped.starts_with(TASK_VERSION_PREFIX)
                && shipped.len() == TASK_VERSION_PREFIX.len() + 16
        );
        let dir = temp_dir("comment");
        let path = copy_assets(&dir, |t| format!("# a comment\n{t}\n# another\n"));
        assert_eq!(task_version_of_file(&path).unwrap(), shipped);
    }

    #[test]
    fn reward_and_success_rule_are_not_part_of_it() {
        let mut cfg = TaskConfig::shipped().unwrap();
        let shipped = task_version(&cfg).unwrap();
        cfg.success.drawer_open_m += 0.01;
        cfg.reward.variant = crate::config::RewardVariant::Grasp;
        assert_eq!(task_version(&cfg).unwrap(), shipped);
    }

    #[test]
    fn a_changed_value_or_urdf_changes_the_version() {
        let shipped = task_version_of_file(&crate::assets::asset("task.yaml")).unwrap();
        let dir = temp_dir("value");
        let path = copy_assets(&dir, |t| t);
        assert_eq!(task_version_of_file(&path).unwrap(), shipped);
        let mut cfg = TaskConfig::from_file(&path).unwrap();
        cfg.action.action_scale *= 2.0;
        assert_ne!(task_version(&cfg).unwrap(), shipped);
        // A heavier hand in the arm's URDF: the dynamics changed.
        let urdf = std::fs::read_to_string(dir.join("panda.urdf")).unwrap();
        let heavier = urdf.replacen("<mass value=\"", "<mass value=\"1", 1);
        assert_ne!(heavier, urdf);
        std::fs::write(dir.join("panda.urdf"), heavier).unwrap();
        assert_ne!(task_version_of_file(&path).unwrap(), shipped);
    }
}
