//! `builtin_interfaces`: the wire types of time stamps and durations.

use serde::{Deserialize, Serialize};

use crate::ros_message;

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// Declares a `builtin_interfaces` type laid out as `int32 sec`, `uint32
/// nanosec` (`Time` and `Duration`: the same wire layout and the same
/// arithmetic, different meanings) with its conversions. `$since` completes
/// "nanoseconds…" / "seconds…" in the docs (" since the epoch" for a point
/// in time, empty for a span).
macro_rules! sec_nanosec {
    (
        $(#[$meta:meta])*
        $ty:ident, $name:literal,
        sec: $sec_doc:literal,
        nanosec: $nanosec_doc:literal,
        zero: $zero_doc:literal,
        since: $since:literal
    ) => {
        $(#[$meta])*
        #[derive(
            Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
        )]
        pub struct $ty {
            #[doc = $sec_doc]
            pub sec: i32,
            #[doc = $nanosec_doc]
            pub nanosec: u32,
        }
        ros_message!($ty, "builtin_interfaces", $name);

        impl $ty {
            #[doc = $zero_doc]
            pub const ZERO: $ty = $ty { sec: 0, nanosec: 0 };

            #[doc = concat!("From nanoseconds", $since, "; saturates at the range of `sec`.")]
            pub fn from_nanos(nanos: i64) -> Self {
                let (sec, nanosec) = split_nanos(nanos);
                $ty { sec, nanosec }
            }

            #[doc = concat!("Nanoseconds", $since, ".")]
            pub fn to_nanos(self) -> i64 {
                i64::from(self.sec) * NANOS_PER_SEC + i64::from(self.nanosec)
            }

            #[doc = concat!(
                "From seconds", $since, " (rounded to the nearest nanosecond; a non-finite value gives [`",
                stringify!($ty), "::ZERO`])."
            )]
            pub fn from_secs_f64(secs: f64) -> Self {
                Self::from_nanos(secs_to_nanos(secs))
            }

            #[doc = concat!("Seconds", $since, ".")]
            pub fn as_secs_f64(self) -> f64 {
                f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
            }
        }
    };
}

sec_nanosec!(
    /// `builtin_interfaces/Time`: a point in time, as seconds and nanoseconds
    /// since the clock's epoch (the Unix epoch for the system clock, the start of
    /// the simulation for `/clock`).
    Time, "Time",
    sec: "Whole seconds (may be negative).",
    nanosec: "Nanoseconds past `sec`, in [0, 10⁹).",
    zero: "The epoch.",
    since: " since the epoch"
);

impl Time {
    /// The current system time (Unix epoch).
    pub fn now() -> Self {
        let since = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Self::from_nanos(i64::try_from(since.as_nanos()).unwrap_or(i64::MAX))
    }
}

sec_nanosec!(
    /// `builtin_interfaces/Duration`: a signed span of time.
    Duration, "Duration",
    sec: "Whole seconds (negative for a negative duration).",
    nanosec: "Nanoseconds added to `sec`, in [0, 10⁹).",
    zero: "No time at all.",
    since: ""
);

fn secs_to_nanos(secs: f64) -> i64 {
    if secs.is_finite() {
        // `as` saturates for out-of-range floats.
        (secs * 1e9).round() as i64
    } else {
        0
    }
}

/// Splits nanoseconds into (seconds, non-negative sub-second nanoseconds),
/// saturating at the range of an `i32` of seconds.
fn split_nanos(nanos: i64) -> (i32, u32) {
    let sec = nanos.div_euclid(NANOS_PER_SEC);
    let nanosec = nanos.rem_euclid(NANOS_PER_SEC) as u32;
    if sec > i64::from(i32::MAX) {
        (i32::MAX, 999_999_999)
    } else if sec < i64::from(i32::MIN) {
        (i32::MIN, 0)
    } else {
        (sec as i32, nanosec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_times_keep_positive_nanoseconds() {
        let t = Time::from_nanos(-1_500_000_000);
        assert_eq!(
            t,
            Time {
                sec: -2,
                nanosec: 500_000_000
            }
        );
        assert_eq!(t.to_nanos(), -1_500_000_000);
    }

    #[test]
    fn seconds_round_trip() {
        let t = Time::from_secs_f64(3.25);
        assert_eq!(
            t,
            Time {
                sec: 3,
                nanosec: 250_000_000
            }
        );
        assert_eq!(t.as_secs_f64(), 3.25);
        assert_eq!(Duration::from_secs_f64(f64::NAN), Duration::ZERO);
        assert_eq!(Duration::from_secs_f64(0.0166).to_nanos(), 16_600_000);
    }

    #[test]
    fn out_of_range_saturates() {
        assert_eq!(Time::from_nanos(i64::MAX).sec, i32::MAX);
        assert_eq!(Time::from_nanos(i64::MIN).sec, i32::MIN);
    }
}
