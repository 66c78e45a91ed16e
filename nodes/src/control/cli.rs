//! The command line every node binary shares.

use std::process::ExitCode;

use ftc_ros::{ParamTable, RosArgs};

/// Runs a node binary: [`process_main`] with the node's name, `about` and
/// its parameter table as the help, then `run` with the table and the ROS
/// arguments.
pub fn node_main(
    name: &str,
    about: &str,
    table: ParamTable,
    run: impl FnOnce(ParamTable, RosArgs) -> anyhow::Result<()>,
) -> ExitCode {
    let help = format!(
        "{name}: {about}\n\nusage: {name} [--ros-args -p NAME:=VALUE ...]\n\nparameters:\n{}",
        table.help()
    );
    process_main(name, &[name], &help, |ros_args| run(table, ros_args))
}

/// Runs a process of the nodes `nodes` (their names pick the sections of a
/// `--params-file`): logging from `--log-level` or `RUST_LOG` (default
/// `warn`), `--help` (prints `help`), any other own argument refused
/// (parameters come as `--ros-args -p NAME:=VALUE`), then `run` with the
/// ROS arguments. Exit 0, or 2 with the error chain on stderr.
pub fn process_main(
    name: &str,
    nodes: &[&str],
    help: &str,
    run: impl FnOnce(RosArgs) -> anyhow::Result<()>,
) -> ExitCode {
    let result = RosArgs::split(std::env::args())
        .map_err(anyhow::Error::from)
        .and_then(|(own_args, mut ros_args)| {
            ros_args.resolve_params_files(nodes);
            ftc_ros::init_logging(&ros_args, "warn");
            if own_args.iter().skip(1).any(|a| a == "--help" || a == "-h") {
                println!("{help}");
                return Ok(());
            }
            if own_args.len() > 1 {
                anyhow::bail!(
                    "unexpected arguments {:?}; use --ros-args -p NAME:=VALUE (see --help)",
                    &own_args[1..]
                );
            }
            run(ros_args)
        });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
