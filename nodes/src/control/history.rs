//! [`History`]: the last few samples of a topic, looked up by stamp.

/// Samples remembered for matching by stamp.
pub const HISTORY: usize = 16;

/// The last [`HISTORY`] samples, in a ring; nothing allocates.
#[derive(Clone, Copy, Debug)]
pub struct History<T: Copy> {
    items: [Option<T>; HISTORY],
    next: usize,
}

impl<T: Copy> Default for History<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy> History<T> {
    /// An empty history.
    pub fn new() -> Self {
        Self {
            items: [None; HISTORY],
            next: 0,
        }
    }

    /// Remembers `item`, forgetting the oldest one when full.
    pub fn push(&mut self, item: T) {
        self.items[self.next] = Some(item);
        self.next = (self.next + 1) % HISTORY;
    }

    /// The newest sample.
    pub fn latest(&self) -> Option<&T> {
        self.items[(self.next + HISTORY - 1) % HISTORY].as_ref()
    }

    /// A remembered sample for which `pred` holds.
    pub fn find(&self, pred: impl Fn(&T) -> bool) -> Option<&T> {
        self.items.iter().flatten().find(|x| pred(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_oldest_sample_is_forgotten_first() {
        let mut h = History::new();
        assert!(h.latest().is_none());
        for k in 0..(HISTORY as u32 + 3) {
            h.push(k);
        }
        assert_eq!(h.latest(), Some(&(HISTORY as u32 + 2)));
        assert!(h.find(|x| *x == 2).is_none());
        assert!(h.find(|x| *x == 3).is_some());
    }
}
