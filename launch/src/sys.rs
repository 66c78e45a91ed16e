//! The few POSIX calls the launcher needs (through rustix).

use std::{fs::File, os::unix::process::CommandExt as _, path::Path, process::Command};

use rustix::process::{kill_process, Pid, Signal};

/// Sends SIGINT to `pid` (a stale or invalid pid is ignored).
pub fn interrupt(pid: u32) {
    if let Some(pid) = i32::try_from(pid).ok().and_then(Pid::from_raw) {
        let _ = kill_process(pid, Signal::INT);
    }
}

/// An exclusive lock on `path` (created if needed), or `None` if some
/// other process holds it. The lock goes with the file.
pub fn try_lock(path: &Path) -> Option<File> {
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(path)
        .ok()?;
    rustix::fs::flock(&file, rustix::fs::FlockOperation::NonBlockingLockExclusive).ok()?;
    Some(file)
}

/// Starts the child in a process group of its own (a terminal's Ctrl-C
/// goes to the launcher only) and, on Linux, has it sent SIGTERM if the
/// launcher dies first.
pub fn own_group_and_parent_death_signal(cmd: &mut Command) {
    cmd.process_group(0);
    #[cfg(target_os = "linux")]
    // SAFETY: the closure makes one prctl(2) system call, which is
    // async-signal-safe, as pre_exec requires.
    unsafe {
        cmd.pre_exec(|| {
            rustix::process::set_parent_process_death_signal(Some(Signal::TERM))?;
            Ok(())
        });
    }
}
