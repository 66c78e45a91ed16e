//! The `<node>: controller` status every controller node publishes on
//! `/diagnostics`: what runs, the episode and step, and the loop's counters.

use std::fmt;

use super::control_loop::ControlLoop;
use super::runtime::Dispatch;
use ftc_ros::diagnostics::{KeyId, StatusId};
use ftc_ros::{DiagnosticsBuilder, Level};

const KEYS: [&str; 7] = [
    "episode",
    "step",
    "commands_sent",
    "commands_dropped",
    "refused_inputs",
    "unmatched_status",
    "holds",
];

/// The controller status of a node, rewritten in place.
pub struct LoopStatus {
    id: StatusId,
    /// The key naming what runs (`mode`, `controller`).
    what: KeyId,
    keys: [KeyId; 7],
}

impl LoopStatus {
    /// Declares `"{node}: controller"` in `builder`, its first key `what_key`
    /// (what runs) followed by the loop's counters.
    pub fn new(builder: &mut DiagnosticsBuilder, node: &str, what_key: &'static str) -> Self {
        let mut names = vec![what_key];
        names.extend(KEYS);
        let id = builder.add_status(&format!("{node}: controller"), node, &names);
        let key = |k| builder.key(id, k).expect("declared");
        Self {
            id,
            what: key(what_key),
            keys: KEYS.map(key),
        }
    }

    /// The status's id in the builder.
    pub fn id(&self) -> StatusId {
        self.id
    }

    /// Writes the status: WARN while waiting for input, while the arm is
    /// held (`holding`: why), or once inputs were refused or commands
    /// dropped; OK otherwise.
    pub fn update<C>(
        &self,
        b: &mut DiagnosticsBuilder,
        running: &str,
        lp: &ControlLoop<C>,
        d: &Dispatch,
        holding: Option<&dyn fmt::Display>,
    ) where
        C: ftc_core::controller::Controller,
    {
        let (refused, dropped) = (d.refused, d.out.dropped());
        let id = self.id;
        match (lp.episode(), holding) {
            (_, Some(why)) => b.set(
                id,
                Level::Warn,
                format_args!("{running}: holding the arm: {why}"),
            ),
            (None, None) => b.set(
                id,
                Level::Warn,
                format_args!("{running}: waiting for /joint_states and the episode status"),
            ),
            (Some(_), None) if refused > 0 || dropped > 0 => b.set(
                id,
                Level::Warn,
                format_args!(
                    "{running}: running; {refused} input(s) refused, {dropped} command(s) dropped"
                ),
            ),
            (Some(_), None) => b.set(id, Level::Ok, format_args!("{running}: running")),
        }
        b.set_value(id, self.what, running);
        let k = &self.keys;
        match lp.episode() {
            Some(e) => b.set_value(id, k[0], e),
            None => b.set_value(id, k[0], "-"),
        }
        b.set_value(id, k[1], lp.step());
        b.set_value(id, k[2], d.out.sent());
        b.set_value(id, k[3], dropped);
        b.set_value(id, k[4], refused);
        b.set_value(id, k[5], lp.unmatched);
        b.set_value(id, k[6], lp.holds);
    }
}
