//! The nodes' logging: every record to stderr (env_logger's format and
//! filter: `RUST_LOG`, else `--log-level`) and, once the process has a node,
//! to `/rosout` as `rcl_interfaces/msg/Log` under that node's name, as
//! rclcpp does, so `ros2 topic echo /rosout` and rqt_console see a refusal.
//!
//! Not on the control path: only what passes the filter (warnings by
//! default) is written, and only those records allocate.

use std::{cell::Cell, sync::Mutex};

use ros2_client::{
    builtin_interfaces::Time,
    log::LogLevel,
    rosout::{NodeLoggingHandle, RosoutRaw},
};

/// The ROS log levels `--log-level` takes, with the `log` crate's filter of each.
pub(crate) const LOG_LEVELS: [(&str, &str); 5] = [
    ("debug", "debug"),
    ("info", "info"),
    ("warn", "warn"),
    ("error", "error"),
    ("fatal", "error"),
];

/// Where records go to `/rosout`: the first node of the process.
static ROSOUT: Mutex<Option<NodeLoggingHandle>> = Mutex::new(None);

thread_local! {
    /// A record is being written to `/rosout` on this thread: anything the
    /// publish itself logs goes to stderr only.
    static WRITING: Cell<bool> = const { Cell::new(false) };
}

/// stderr first, then `/rosout`.
struct Bridge {
    stderr: env_logger::Logger,
}

fn ros_level(level: log::Level) -> LogLevel {
    match level {
        log::Level::Error => LogLevel::Error,
        log::Level::Warn => LogLevel::Warn,
        log::Level::Info => LogLevel::Info,
        log::Level::Debug | log::Level::Trace => LogLevel::Debug,
    }
}

impl log::Log for Bridge {
    fn enabled(&self, metadata: &log::Metadata<'_>) -> bool {
        self.stderr.enabled(metadata)
    }

    fn log(&self, record: &log::Record<'_>) {
        if !self.stderr.matches(record) {
            return;
        }
        self.stderr.log(record);
        WRITING.with(|writing| {
            if writing.replace(true) {
                return;
            }
            if let Ok(handle) = ROSOUT.try_lock() {
                if let Some(h) = handle.as_ref() {
                    h.rosout_raw(
                        Time::now(),
                        ros_level(record.level()),
                        h.base_name(),
                        &record.args().to_string(),
                        record.file().unwrap_or(""),
                        record.module_path().unwrap_or(""),
                        record.line().unwrap_or(0),
                    );
                }
            }
            writing.set(false);
        });
    }

    fn flush(&self) {
        self.stderr.flush();
    }
}

/// Starts the process's logger: `RUST_LOG` if set, else `--log-level`
/// (`debug`, `info`, `warn`, `error`, `fatal`), else `default`; records go
/// to stderr, and to `/rosout` once a node exists. Call it once, after
/// parsing the arguments. Without `ROS_DISTRO`, ros2-client's warning that
/// it is unset is left out (the nodes are built for Jazzy).
pub fn init_logging(ros_args: &crate::RosArgs, default: &str) {
    let level = ros_args
        .log_level
        .as_deref()
        .and_then(|l| {
            LOG_LEVELS
                .iter()
                .find(|(ros, _)| *ros == l.to_ascii_lowercase())
        })
        .map_or(default, |(_, filter)| filter);
    // ros2-client warns on every start when ROS_DISTRO is unset (a shell
    // without a sourced ROS): these nodes are built for Jazzy and need no
    // ROS install, so that is no cause for a warning here.
    let filter = if std::env::var_os("ROS_DISTRO").is_none() {
        format!("{level},ros2_client::distributions=error")
    } else {
        level.to_owned()
    };
    let stderr =
        env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(filter)).build();
    let max = stderr.filter();
    if log::set_boxed_logger(Box::new(Bridge { stderr })).is_ok() {
        log::set_max_level(max);
    }
}

/// Sends the records from now on to `/rosout` under the node of `handle`,
/// unless a node did so first (the process's first node names its log).
pub(crate) fn attach_rosout(handle: NodeLoggingHandle) {
    if let Ok(mut slot) = ROSOUT.lock() {
        slot.get_or_insert(handle);
    }
}
