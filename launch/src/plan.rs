//! Which node binaries a launch starts, from where, and with which ROS
//! arguments.

use std::path::{Path, PathBuf};

use ftc_nodes::{sim::params as sim_params, task::TASK};
use ftc_ros::env;

use crate::{
    ControllerChoice, LaunchError, LaunchOptions, BIN_DIR_VAR, BUILD_HINT, IK_BINARY,
    POLICY_BINARY, RECORDER_BINARY, SIM_BINARY,
};

/// Where node binaries are looked up: `FTC_BIN_DIR` if set, else the
/// directory of the running executable (`target/release/` for `ftc`).
pub fn default_bin_dir() -> Result<PathBuf, LaunchError> {
    if let Some(dir) = std::env::var_os(BIN_DIR_VAR).filter(|d| !d.is_empty()) {
        return Ok(PathBuf::from(dir));
    }
    let exe = std::env::current_exe().map_err(|e| LaunchError::Io {
        path: PathBuf::from("/proc/self/exe"),
        reason: e.to_string(),
    })?;
    Ok(exe
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".")))
}

/// The binaries a launch of `controller` needs, in `bin_dir`.
pub fn required_binaries(
    bin_dir: &Path,
    controller: &ControllerChoice,
) -> Result<Vec<PathBuf>, LaunchError> {
    let controller_bin = match controller {
        ControllerChoice::Ik(_) => IK_BINARY,
        ControllerChoice::Policy(_) => POLICY_BINARY,
    };
    Ok(vec![bin_dir.join(controller_bin), bin_dir.join(SIM_BINARY)])
}

/// Fails with [`LaunchError::MissingBinary`] on the first binary of
/// `controller`'s graph missing from `bin_dir`, and with
/// [`LaunchError::BadOption`] on a policy file that is not there.
pub fn check_binaries(bin_dir: &Path, controller: &ControllerChoice) -> Result<(), LaunchError> {
    if let ControllerChoice::Policy(p) = controller {
        if !p.is_file() {
            return Err(LaunchError::BadOption {
                option: "--controller",
                value: p.display().to_string(),
                reason: "no such policy file".into(),
            });
        }
    }
    for path in required_binaries(bin_dir, controller)? {
        if !path.is_file() {
            return Err(LaunchError::MissingBinary {
                path,
                hint: BUILD_HINT,
            });
        }
    }
    Ok(())
}

/// One child to start: binary and arguments.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChildSpec {
    /// Binary name, also the node's name.
    pub name: &'static str,
    /// Path of the binary.
    pub program: PathBuf,
    /// Its arguments (`--ros-args -p NAME:=VALUE ...`).
    pub args: Vec<String>,
}

/// The children of a launch, in start order: the controller first, so it
/// listens when the simulator publishes its first state.
pub fn plan_children(opts: &LaunchOptions) -> Result<Vec<ChildSpec>, LaunchError> {
    let param = |name: &str, value: &str| ["-p".to_owned(), format!("{name}:={value}")];
    let mut controller_args = vec!["--ros-args".to_owned()];
    let controller_bin = match &opts.controller {
        ControllerChoice::Ik(mode) => {
            controller_args.extend(param("mode", mode));
            IK_BINARY
        }
        ControllerChoice::Policy(p) => {
            // Absolute, so the node finds it whatever its working directory.
            let path = std::path::absolute(p).map_err(|e| LaunchError::Io {
                path: p.clone(),
                reason: e.to_string(),
            })?;
            controller_args.extend(param(
                "policy_path",
                &quote_param(&path.display().to_string()),
            ));
            POLICY_BINARY
        }
    };
    let mut sim = vec!["--ros-args".to_owned()];
    if let Some(task) = &opts.task {
        // Absolute, and the same file for the simulator and the controller.
        let path = std::path::absolute(task).map_err(|e| LaunchError::Io {
            path: task.clone(),
            reason: e.to_string(),
        })?;
        let task_param = param(TASK, &quote_param(&path.display().to_string()));
        controller_args.extend(task_param.clone());
        sim.extend(task_param);
    }
    sim.extend(param(sim_params::STEPPING_MODE, opts.stepping.as_str()));
    sim.extend(param(sim_params::SCENARIO, &quote_param(&opts.scenario)));
    sim.extend(param(
        sim_params::SEED,
        &sim_params::seed_to_param(opts.seed).to_string(),
    ));
    let mut children = Vec::new();
    if let Some(bag) = &opts.record {
        // First, so that it hears the graph from its first message.
        let path = std::path::absolute(bag).map_err(|e| LaunchError::Io {
            path: bag.clone(),
            reason: e.to_string(),
        })?;
        let mut args = vec!["--ros-args".to_owned()];
        args.extend(param("output", &quote_param(&path.display().to_string())));
        children.push(ChildSpec {
            name: RECORDER_BINARY,
            program: opts.bin_dir.join(RECORDER_BINARY),
            args,
        });
    }
    children.extend([
        ChildSpec {
            name: controller_bin,
            program: opts.bin_dir.join(controller_bin),
            args: controller_args,
        },
        ChildSpec {
            name: SIM_BINARY,
            program: opts.bin_dir.join(SIM_BINARY),
            args: sim,
        },
    ]);
    Ok(children)
}

/// A string parameter value as `-p` reads it: quoted when it would
/// otherwise parse as a number or boolean.
fn quote_param(value: &str) -> String {
    match env::parse_param_value(value) {
        ros2_client::ParameterValue::String(s) if s == value => value.to_owned(),
        _ => format!("'{value}'"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Stepping;

    #[test]
    fn children_get_their_parameters_as_ros_args() {
        let mut opts = LaunchOptions::new(
            PathBuf::from("/opt/ftc/bin"),
            ControllerChoice::parse("ik-fault-aware").unwrap(),
            "permanent",
            7,
        );
        opts.stepping = Stepping::Lockstep;
        let specs = plan_children(&opts).unwrap();
        assert_eq!(specs[0].name, "ik_baseline");
        assert_eq!(specs[0].program, Path::new("/opt/ftc/bin/ik_baseline"));
        assert_eq!(specs[0].args, ["--ros-args", "-p", "mode:=ik-fault-aware"]);
        assert_eq!(specs[1].name, "panda_sim");
        assert_eq!(
            specs[1].args,
            [
                "--ros-args",
                "-p",
                "stepping_mode:=lockstep",
                "-p",
                "scenario:=permanent",
                "-p",
                "seed:=7"
            ]
        );
        // A policy runs in ppo_policy, its file given as an absolute path.
        opts.controller = ControllerChoice::parse("policies/default.onnx").unwrap();
        let specs_p = plan_children(&opts).unwrap();
        assert_eq!(specs_p[0].name, "ppo_policy");
        assert_eq!(specs_p[0].program, Path::new("/opt/ftc/bin/ppo_policy"));
        let arg = &specs_p[0].args[2];
        assert!(
            arg.starts_with("policy_path:=/") && arg.ends_with("policies/default.onnx"),
            "{arg}"
        );
        assert_eq!(specs_p[1], specs[1]);
        // The node's own parser reads them back.
        let (_, ros) = env::RosArgs::split(
            std::iter::once("panda_sim".to_owned()).chain(specs[1].args.iter().cloned()),
        )
        .unwrap();
        assert_eq!(ros.parameters.len(), 3);
        // A task file goes to both nodes, as the same absolute path.
        opts.task = Some(PathBuf::from("my_task.yaml"));
        let specs_t = plan_children(&opts).unwrap();
        let task_of = |args: &[String]| {
            args.iter()
                .find(|a| a.starts_with("task:="))
                .cloned()
                .unwrap()
        };
        let (ctl, sim) = (task_of(&specs_t[0].args), task_of(&specs_t[1].args));
        assert_eq!(ctl, sim);
        assert!(
            ctl.starts_with("task:=/") && ctl.ends_with("/my_task.yaml"),
            "{ctl}"
        );
    }

    #[test]
    fn a_scenario_that_looks_like_a_number_stays_a_string() {
        assert_eq!(quote_param("permanent"), "permanent");
        assert_eq!(quote_param("42"), "'42'");
        assert_eq!(quote_param("true"), "'true'");
        assert_eq!(quote_param("/tmp/s.yaml"), "/tmp/s.yaml");
        assert_eq!(
            env::parse_param_value(&quote_param("42")),
            ros2_client::ParameterValue::String("42".into())
        );
    }
}
