//! The child node processes of a launch: started with their logs, watched,
//! and stopped in order (SIGINT, then SIGKILL after a grace period).

use std::{
    fs::File,
    path::{Path, PathBuf},
    process::{Child, Command, ExitStatus, Stdio},
    time::{Duration, Instant},
};

use ftc_ros::env;

use crate::{sys, ChildReport, ChildSpec, LaunchError, RECORDER_BINARY};

/// How long the recorder runs on after the nodes stopped: time for the
/// samples they sent last to arrive (reliable readers, same host).
pub const RECORDER_SETTLE: Duration = Duration::from_millis(300);

/// A started child, stopped on drop if still running.
pub(crate) struct Running {
    spec: ChildSpec,
    child: Child,
    stderr_log: PathBuf,
    report: Option<ChildReport>,
}

/// The children of one launch; dropping it stops those still running.
pub(crate) struct Children {
    running: Vec<Running>,
    grace: Duration,
}

impl Children {
    pub(crate) fn spawn(
        specs: Vec<ChildSpec>,
        domain_id: u16,
        log_dir: &Path,
        grace: Duration,
    ) -> Result<Self, LaunchError> {
        let mut children = Children {
            running: Vec::new(),
            grace,
        };
        for spec in specs {
            let log = |ext: &str| {
                let path = log_dir.join(format!("{}.{ext}", spec.name));
                File::create(&path)
                    .map(|f| (f, path.clone()))
                    .map_err(|e| LaunchError::Io {
                        path,
                        reason: e.to_string(),
                    })
            };
            let (out, _) = log("stdout")?;
            let (err, stderr_log) = log("stderr")?;
            let mut cmd = Command::new(&spec.program);
            cmd.args(&spec.args)
                .env(env::DOMAIN_ID_VAR, domain_id.to_string())
                .stdin(Stdio::null())
                .stdout(out)
                .stderr(err);
            if std::env::var_os("ROS_DISTRO").is_none() {
                cmd.env("ROS_DISTRO", "jazzy");
            }
            if std::env::var_os("RUST_LOG").is_none() {
                cmd.env("RUST_LOG", "warn");
            }
            sys::own_group_and_parent_death_signal(&mut cmd);
            let child = cmd.spawn().map_err(|e| LaunchError::Spawn {
                program: spec.program.clone(),
                reason: e.to_string(),
            })?;
            children.running.push(Running {
                spec,
                child,
                stderr_log,
                report: None,
            });
        }
        Ok(children)
    }

    /// The first child that has exited, as an error.
    pub(crate) fn check_alive(&mut self) -> Result<(), LaunchError> {
        for r in &mut self.running {
            if let Ok(Some(status)) = r.child.try_wait() {
                return Err(LaunchError::ChildExited {
                    name: r.spec.name.to_owned(),
                    pid: r.child.id(),
                    status: status.to_string(),
                    stderr_tail: tail(&r.stderr_log, 2000),
                });
            }
        }
        Ok(())
    }

    pub(crate) fn pids(&self) -> Vec<(&'static str, u32)> {
        self.running
            .iter()
            .map(|r| (r.spec.name, r.child.id()))
            .collect()
    }

    /// Stops every child and waits for all: the nodes first, then the
    /// recorder, [`RECORDER_SETTLE`] later, so that it writes the samples
    /// still on their way (the last episode status among them).
    pub(crate) fn stop(&mut self) -> Vec<ChildReport> {
        self.stop_matching(|name| name != RECORDER_BINARY);
        let recording = self
            .running
            .iter_mut()
            .any(|r| r.report.is_none() && matches!(r.child.try_wait(), Ok(None)));
        if recording {
            std::thread::sleep(RECORDER_SETTLE);
        }
        self.stop_matching(|_| true);
        self.running
            .iter()
            .filter_map(|r| r.report.clone())
            .collect()
    }

    /// SIGINT to the children still running whose name passes `which`, then
    /// SIGKILL to those still there after the grace period; waits for them.
    fn stop_matching(&mut self, which: impl Fn(&str) -> bool) {
        for r in &mut self.running {
            if which(r.spec.name) && r.report.is_none() && matches!(r.child.try_wait(), Ok(None)) {
                sys::interrupt(r.child.id());
            }
        }
        let deadline = Instant::now() + self.grace;
        loop {
            let mut waiting = false;
            for r in &mut self.running {
                if r.report.is_some() || !which(r.spec.name) {
                    continue;
                }
                match r.child.try_wait() {
                    Ok(Some(status)) => r.report = Some(report(r, Some(status), false)),
                    Ok(None) if Instant::now() >= deadline => {
                        let _ = r.child.kill();
                        let status = r.child.wait().ok();
                        r.report = Some(report(r, status, true));
                    }
                    Ok(None) => waiting = true,
                    Err(_) => r.report = Some(report(r, None, false)),
                }
            }
            if !waiting {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

fn report(r: &Running, exit: Option<ExitStatus>, killed: bool) -> ChildReport {
    ChildReport {
        name: r.spec.name.to_owned(),
        pid: r.child.id(),
        exit,
        killed,
        stderr_log: r.stderr_log.clone(),
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The last `max` bytes of a log file, or a note that it is empty.
fn tail(path: &Path, max: usize) -> String {
    let text = std::fs::read(path).unwrap_or_default();
    let start = text.len().saturating_sub(max);
    let s = String::from_utf8_lossy(&text[start..])
        .trim_end()
        .to_owned();
    if s.is_empty() {
        "(empty)".into()
    } else {
        s
    }
}
