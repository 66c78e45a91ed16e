//! Stopping a node's loop on SIGINT / SIGTERM, so that its destructors run
//! and it leaves the ROS graph at once instead of lingering until its DDS
//! lease runs out.

use std::sync::{
    atomic::{AtomicBool, Ordering},
    Arc,
};

/// Set once SIGINT or SIGTERM arrives.
#[derive(Clone, Debug)]
pub struct ShutdownFlag(Arc<AtomicBool>);

impl ShutdownFlag {
    /// Installs the process's SIGINT/SIGTERM handler. Only one handler can
    /// exist per process; a second call fails.
    pub fn install() -> Result<Self, crate::RosError> {
        let flag = Self::manual();
        let f = flag.clone();
        ctrlc::set_handler(move || f.request()).map_err(|e| crate::RosError::Create {
            what: "SIGINT/SIGTERM handler".into(),
            reason: e.to_string(),
        })?;
        Ok(flag)
    }

    /// A flag no signal sets (tests, or a caller with its own handler).
    pub fn manual() -> Self {
        Self(Arc::new(AtomicBool::new(false)))
    }

    /// Asks the loop to stop.
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was asked for.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}
