//! Publishing a message that lives on between cycles, without copying it.
//!
//! ros2-client's `Publisher::publish` takes the message by value. A node that
//! fills the same `JointState` or `DiagnosticArray` every cycle would clone
//! all its strings and vectors per publish. Instead it keeps the message in a
//! [`SharedBuffer`], fills it in place, and publishes a [`Shared`] handle (an
//! `Arc` clone). RustDDS serializes the sample during `publish` and drops the
//! handle, so the next cycle's in-place update does not copy anything.

use std::sync::Arc;

use serde::{Serialize, Serializer};

/// A read-only handle to a message, serialized exactly like the message.
#[derive(Debug)]
pub struct Shared<T>(Arc<T>);

impl<T> Clone for Shared<T> {
    fn clone(&self) -> Self {
        Shared(Arc::clone(&self.0))
    }
}

impl<T: Serialize> Serialize for Shared<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(serializer)
    }
}

impl<T> std::ops::Deref for Shared<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

/// A message updated in place and published by handle.
#[derive(Debug, Default)]
pub struct SharedBuffer<T> {
    msg: Arc<T>,
}

impl<T: Clone> SharedBuffer<T> {
    /// A buffer holding `msg`.
    pub fn new(msg: T) -> Self {
        Self { msg: Arc::new(msg) }
    }

    /// The message, to fill in. Copies it only if a handle from
    /// [`share`](Self::share) is still alive (never after a publish returned).
    pub fn get_mut(&mut self) -> &mut T {
        Arc::make_mut(&mut self.msg)
    }

    /// The message.
    pub fn get(&self) -> &T {
        &self.msg
    }

    /// A handle to publish.
    pub fn share(&self) -> Shared<T> {
        Shared(Arc::clone(&self.msg))
    }

    /// Whether a handle is still alive (a fill would copy the message).
    pub fn is_shared(&self) -> bool {
        Arc::strong_count(&self.msg) > 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filling_after_the_handle_is_gone_does_not_copy() {
        let mut buf = SharedBuffer::new(vec![1.0_f64; 9]);
        let before = buf.get().as_ptr();
        let handle = buf.share();
        assert!(buf.is_shared());
        drop(handle); // what a publish does
        buf.get_mut()[3] = 2.0;
        assert_eq!(buf.get().as_ptr(), before);
        assert_eq!(buf.get()[3], 2.0);
    }

    #[test]
    fn a_live_handle_keeps_its_value() {
        let mut buf = SharedBuffer::new(String::from("a"));
        let handle = buf.share();
        buf.get_mut().push('b');
        assert_eq!(&*handle, "a");
        assert_eq!(buf.get(), "ab");
    }
}
