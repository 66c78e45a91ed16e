//! [`SwapWorker`]: policy swaps off the control thread.
//!
//! A worker thread loads a policy file (`OnnxPolicy::load`: contract,
//! shapes, dtype, probe observations), wraps it in a [`PolicyController`],
//! warms it up (a few inferences, so the first control step with it runs at
//! speed) and prepares the service response and the `ActivePolicy`
//! message. The control loop takes the result between two ticks
//! ([`SwapWorker::try_take`] or [`SwapWorker::next`]), installs it with a
//! pointer move ([`Switchable::replace_policy`](super::Switchable::replace_policy))
//! and hands the old policy back with [`SwapWorker::retire`], so it is
//! dropped on the worker too. Nothing on the control thread allocates.

use std::path::Path;
use std::sync::mpsc::{self, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use ftc_core::config::TaskConfig;
use ftc_core::task::OBS_DIM;
use ftc_policy::{OnnxPolicy, PolicyController};

use crate::msgs::ftc_interfaces::{ActivePolicy, SwapPolicyResponse};

/// Requests waiting for the worker at most (more are refused as busy).
const QUEUE: usize = 8;
/// Inferences run on a freshly loaded policy before it is handed over.
const WARM_UP_RUNS: usize = 8;

/// A loaded, checked and warmed-up policy, or why the file was refused.
pub struct Prepared<T> {
    /// Who asked (a service request id, a parameter change, ...).
    pub tag: T,
    /// The controller, if the file passed every check.
    pub controller: Option<Box<PolicyController>>,
    /// The answer to give: success and what was loaded, or the loader's reason.
    pub response: SwapPolicyResponse,
    /// What to publish on `active_policy` once installed (`since` to be set).
    pub active: Option<ActivePolicy>,
}

/// Why a swap request was not queued.
#[derive(Debug, thiserror::Error)]
pub enum SwapError {
    /// Too many requests are waiting.
    #[error("{QUEUE} policy loads are already waiting; try again later")]
    Busy,
    /// The worker thread has stopped.
    #[error("the policy loader thread has stopped")]
    WorkerGone,
}

enum Job<T> {
    Load { tag: T, path: String },
    Retire(Box<PolicyController>),
}

/// `sha256:<hex>` of a loaded policy.
pub fn content_hash(p: &PolicyController) -> String {
    format!("sha256:{}", p.policy().sha256())
}

/// The `ActivePolicy` message of `p` (controller `policy`, `since` zero).
pub fn active_policy_msg(p: &PolicyController) -> ActivePolicy {
    ActivePolicy {
        path: p.policy().path().display().to_string(),
        content_hash: content_hash(p),
        contract_version: p.policy().contract().contract_version.clone(),
        since: Default::default(),
        // Room for any controller name, so a switch never reallocates it.
        controller: String::with_capacity(32) + "policy",
    }
}

/// Loads, checks and warms up the policy at `path` for `task` (whose task
/// file has version `task_version`). `Err` is the loader's reason.
pub fn load_policy(
    path: &Path,
    task: &Arc<TaskConfig>,
    task_version: &str,
) -> Result<PolicyController, ftc_policy::PolicyError> {
    let policy = OnnxPolicy::load(path, task, task_version)?;
    let mut c = PolicyController::new(policy, Arc::clone(task))?;
    c.warm_up(&[0.0f32; OBS_DIM], WARM_UP_RUNS)?;
    Ok(c)
}

fn prepare<T>(tag: T, path: &str, task: &Arc<TaskConfig>, version: &str) -> Prepared<T> {
    let started = Instant::now();
    match load_policy(Path::new(path), task, version) {
        Ok(c) => {
            let ms = started.elapsed().as_secs_f64() * 1e3;
            let response = SwapPolicyResponse {
                success: true,
                message: format!(
                    "policy {path} active (contract {}, loaded, checked and warmed up in {ms:.1} ms)",
                    c.policy().contract().contract_version
                ),
                content_hash: content_hash(&c),
            };
            let active = active_policy_msg(&c);
            Prepared {
                tag,
                controller: Some(Box::new(c)),
                response,
                active: Some(active),
            }
        }
        Err(e) => Prepared {
            tag,
            controller: None,
            response: SwapPolicyResponse {
                success: false,
                message: format!("refused; the running policy continues: {e}"),
                content_hash: String::new(),
            },
            active: None,
        },
    }
}

/// Nice value of the loader thread: a load (parse, optimise, probe: a few
/// ms of CPU) yields to the control loop when they share a core.
pub const LOADER_NICE: i32 = 10;

/// Lowers the calling thread's scheduling priority to [`LOADER_NICE`]
/// (Linux: `setpriority` on the thread id); elsewhere, or if refused,
/// nothing changes.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    {
        // On Linux, setpriority(PRIO_PROCESS, tid) sets one thread's nice value.
        let tid = rustix::thread::gettid();
        if let Err(e) = rustix::process::setpriority_process(Some(tid), LOADER_NICE) {
            log::debug!("policy loader keeps its priority: {e}");
        }
    }
}

/// The policy loader thread and its two queues.
pub struct SwapWorker<T> {
    jobs: Option<SyncSender<Job<T>>>,
    ready: smol::channel::Receiver<Prepared<T>>,
    thread: Option<JoinHandle<()>>,
}

impl<T: Send + 'static> SwapWorker<T> {
    /// Starts the worker for policies of `task` (task file version `task_version`).
    pub fn spawn(task: Arc<TaskConfig>, task_version: String) -> std::io::Result<Self> {
        let (jobs, rx) = mpsc::sync_channel::<Job<T>>(QUEUE);
        let (ready_tx, ready) = smol::channel::bounded(QUEUE);
        let thread = std::thread::Builder::new()
            .name("policy-loader".into())
            .spawn(move || {
                lower_priority();
                for job in rx {
                    match job {
                        Job::Load { tag, path } => {
                            let p = prepare(tag, &path, &task, &task_version);
                            if ready_tx.send_blocking(p).is_err() {
                                return;
                            }
                        }
                        // The old policy's plan, state and buffers are freed here.
                        Job::Retire(old) => drop(old),
                    }
                }
            })?;
        Ok(Self {
            jobs: Some(jobs),
            ready,
            thread: Some(thread),
        })
    }

    fn send(&self, job: Job<T>) -> Result<(), (Job<T>, SwapError)> {
        let Some(jobs) = &self.jobs else {
            return Err((job, SwapError::WorkerGone));
        };
        jobs.try_send(job).map_err(|e| match e {
            TrySendError::Full(j) => (j, SwapError::Busy),
            TrySendError::Disconnected(j) => (j, SwapError::WorkerGone),
        })
    }

    /// Queues a load of `path`; the result comes back with `tag`. `Err`
    /// hands the tag back with why nothing was queued.
    pub fn request(&self, tag: T, path: String) -> Result<(), (T, SwapError)> {
        self.send(Job::Load { tag, path })
            .map_err(|(j, e)| match j {
                Job::Load { tag, .. } => (tag, e),
                Job::Retire(_) => unreachable!("a load was sent"),
            })
    }

    /// A prepared policy, if one is ready (never blocks).
    pub fn try_take(&self) -> Option<Prepared<T>> {
        self.ready.try_recv().ok()
    }

    /// The next prepared policy (pending forever once the worker is gone).
    pub async fn next(&self) -> Prepared<T> {
        match self.ready.recv().await {
            Ok(p) => p,
            Err(_) => std::future::pending().await,
        }
    }

    /// Hands a replaced policy to the worker to be dropped there. If the
    /// queue is full it is dropped here (logged).
    pub fn retire(&self, old: Box<PolicyController>) {
        if let Err((job, e)) = self.send(Job::Retire(old)) {
            log::warn!("old policy dropped on the control thread: {e}");
            drop(job);
        }
    }
}

impl<T> Drop for SwapWorker<T> {
    fn drop(&mut self) {
        self.jobs = None; // ends the worker's loop
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task() -> Arc<TaskConfig> {
        Arc::new(TaskConfig::shipped().unwrap())
    }

    fn version() -> String {
        ftc_policy::task_version_of_file(&ftc_core::assets::asset("task.yaml")).unwrap()
    }

    fn shipped(name: &str) -> String {
        ftc_core::assets::assets_dir()
            .join("../policies")
            .join(name)
            .display()
            .to_string()
    }

    #[test]
    fn a_good_file_comes_back_ready_and_a_bad_one_with_the_loaders_reason() {
        let w = SwapWorker::spawn(task(), version()).unwrap();
        w.request(1, shipped("default.onnx"))
            .map_err(|e| e.1)
            .unwrap();
        w.request(2, "/nonexistent/x.onnx".into())
            .map_err(|e| e.1)
            .unwrap();
        let a = smol::block_on(w.next());
        assert_eq!(a.tag, 1);
        assert!(a.response.success, "{}", a.response.message);
        assert!(a.response.content_hash.starts_with("sha256:"));
        let active = a.active.unwrap();
        assert_eq!(active.content_hash, a.response.content_hash);
        assert_eq!(active.controller, "policy");
        let b = smol::block_on(w.next());
        assert_eq!(b.tag, 2);
        assert!(!b.response.success);
        assert!(b.controller.is_none());
        assert!(
            b.response.message.contains("/nonexistent/x.onnx"),
            "{}",
            b.response.message
        );
        w.retire(a.controller.unwrap());
    }
}
