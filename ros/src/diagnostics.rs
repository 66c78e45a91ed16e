//! Building `/diagnostics` messages in place, cycle after cycle.
//!
//! A [`DiagnosticsBuilder`] is laid out once (one status per component, each
//! with a fixed list of keys); every cycle the node sets levels, messages and
//! values, which are written into the existing strings, so once they have
//! grown to their working size no cycle allocates. Publish
//! [`DiagnosticsBuilder::buffer`] with a [`RosPublisher`](crate::RosPublisher).

use std::fmt::{self, Write as _};

use ftc_msgs::{
    builtin_interfaces::Time,
    diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue},
};

use crate::shared::SharedBuffer;

/// Level of a status, as `diagnostic_msgs/DiagnosticStatus` encodes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
pub enum Level {
    /// Works.
    Ok = DiagnosticStatus::OK,
    /// Works, with a problem worth knowing.
    Warn = DiagnosticStatus::WARN,
    /// Does not work.
    Error = DiagnosticStatus::ERROR,
    /// No recent information.
    Stale = DiagnosticStatus::STALE,
}

/// Index of a status in a [`DiagnosticsBuilder`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct StatusId(usize);

/// Index of a key within one status.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct KeyId(usize);

/// A `DiagnosticArray` with a fixed layout, updated in place.
#[derive(Debug, Default)]
pub struct DiagnosticsBuilder {
    buffer: SharedBuffer<DiagnosticArray>,
}

impl DiagnosticsBuilder {
    /// An empty array.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a component: its status `name` (by ROS habit `"node: part"`,
    /// e.g. `"panda_sim: panda_joint3"`), its hardware id and its keys, in
    /// the order they are shown. Starts at level [`Level::Stale`].
    pub fn add_status(&mut self, name: &str, hardware_id: &str, keys: &[&str]) -> StatusId {
        let array = self.buffer.get_mut();
        array.status.push(DiagnosticStatus {
            level: Level::Stale as u8,
            name: name.to_owned(),
            message: String::from("no data yet"),
            hardware_id: hardware_id.to_owned(),
            values: keys
                .iter()
                .map(|k| KeyValue {
                    key: (*k).to_owned(),
                    value: String::with_capacity(16),
                })
                .collect(),
        });
        StatusId(array.status.len() - 1)
    }

    /// The key `key` of status `id`, if it has one.
    pub fn key(&self, id: StatusId, key: &str) -> Option<KeyId> {
        self.buffer
            .get()
            .status
            .get(id.0)?
            .values
            .iter()
            .position(|kv| kv.key == key)
            .map(KeyId)
    }

    /// Sets the time stamp of the array.
    pub fn stamp(&mut self, stamp: Time) {
        self.buffer.get_mut().header.stamp = stamp;
    }

    /// Sets level and message of a status (`format_args!` for the message
    /// avoids a temporary string).
    ///
    /// # Panics
    /// If `id` is not from this builder.
    pub fn set(&mut self, id: StatusId, level: Level, message: fmt::Arguments<'_>) {
        let status = &mut self.buffer.get_mut().status[id.0];
        status.level = level as u8;
        overwrite(&mut status.message, message);
    }

    /// Sets one value of a status.
    ///
    /// # Panics
    /// If `id` or `key` is not from this builder.
    pub fn set_value(&mut self, id: StatusId, key: KeyId, value: impl fmt::Display) {
        let kv = &mut self.buffer.get_mut().status[id.0].values[key.0];
        overwrite(&mut kv.value, format_args!("{value}"));
    }

    /// Level of a status.
    pub fn level(&self, id: StatusId) -> u8 {
        self.buffer.get().status[id.0].level
    }

    /// The array, to publish.
    pub fn buffer(&self) -> &SharedBuffer<DiagnosticArray> {
        &self.buffer
    }

    /// The array as it is now.
    pub fn array(&self) -> &DiagnosticArray {
        self.buffer.get()
    }
}

/// Replaces the contents of `s` without giving up its allocation.
pub fn overwrite(s: &mut String, args: fmt::Arguments<'_>) {
    s.clear();
    // Writing to a String cannot fail.
    let _ = s.write_fmt(args);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_keep_their_layout_and_update_in_place() {
        let mut d = DiagnosticsBuilder::new();
        let j3 = d.add_status(
            "panda_sim: panda_joint3",
            "panda/joint3",
            &["position_rad", "fault"],
        );
        let pos = d.key(j3, "position_rad").unwrap();
        assert!(d.key(j3, "nope").is_none());
        assert_eq!(d.level(j3), DiagnosticStatus::STALE);

        d.set(j3, Level::Error, format_args!("stuck at {:.3} rad", 0.0));
        d.set_value(j3, pos, 1.25);
        d.stamp(Time { sec: 3, nanosec: 5 });
        let s = &d.array().status[0];
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert_eq!(s.message, "stuck at 0.000 rad");
        assert_eq!(s.values[0].value, "1.25");
        assert_eq!(d.array().header.stamp, Time { sec: 3, nanosec: 5 });
    }

    #[test]
    fn a_warm_cycle_does_not_reallocate_strings() {
        let mut d = DiagnosticsBuilder::new();
        let id = d.add_status("a", "hw", &["v"]);
        let key = d.key(id, "v").unwrap();
        d.set(id, Level::Ok, format_args!("running fine at {} Hz", 60));
        d.set_value(id, key, 123.456);
        let msg_ptr = d.array().status[0].message.as_ptr();
        let val_ptr = d.array().status[0].values[0].value.as_ptr();
        for i in 0..100 {
            drop(d.buffer().share()); // a publish
            d.set(
                id,
                Level::Ok,
                format_args!("running fine at {} Hz", 60 - i % 10),
            );
            d.set_value(id, key, 100 + i);
        }
        assert_eq!(d.array().status[0].message.as_ptr(), msg_ptr);
        assert_eq!(d.array().status[0].values[0].value.as_ptr(), val_ptr);
    }

    #[test]
    fn levels_have_the_ros_codes() {
        assert_eq!(Level::Ok as u8, 0);
        assert_eq!(Level::Warn as u8, 1);
        assert_eq!(Level::Error as u8, 2);
        assert_eq!(Level::Stale as u8, 3);
    }
}
