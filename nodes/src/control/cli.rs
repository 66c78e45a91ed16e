//! The command line every controller node binary shares.

use std::process::ExitCode;

use ftc_ros::{ParamTable, RosArgs};

/// Runs a node binary: logging from `RUST_LOG` (default `warn`), `--help`
/// (prints `about` and the parameter table), any other own argument refused
/// (parameters come as `--ros-args -p NAME:=VALUE`), then `run` with the
/// table and the ROS arguments. Exit 0, or 2 with the error chain on stderr.
pub fn node_main(
    name: &str,
    about: &str,
    table: ParamTable,
    run: impl FnOnce(ParamTable, RosArgs) -> anyhow::Result<()>,
) -> ExitCode {
    let result = RosArgs::from_process(name)
        .map_err(anyhow::Error::from)
        .and_then(|(own_args, ros_args)| {
            ftc_ros::init_logging(&ros_args, "warn");
            if own_args.iter().skip(1).any(|a| a == "--help" || a == "-h") {
                println!(
                    "{name}: {about}\n\nusage: {name} [--ros-args -p NAME:=VALUE ...]\n\nparameters:\n{}",
                    table.help()
                );
                return Ok(());
            }
            if own_args.len() > 1 {
                anyhow::bail!(
                    "unexpected arguments {:?}; use --ros-args -p NAME:=VALUE",
                    &own_args[1..]
                );
            }
            run(table, ros_args)
        });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
