//! Parameters of the `/panda_sim` node, declared here so the node, its
//! tests and its `--help` share one table.

use ftc_msgs::ftc_interfaces::EpisodeStatus;

use crate::{ParamSpec, ParamTable};

/// `control_rate_hz`: policy steps per second of simulated time.
pub const CONTROL_RATE_HZ: &str = "control_rate_hz";
/// `stepping_mode`: `realtime` or `lockstep`.
pub const STEPPING_MODE: &str = "stepping_mode";
/// `scenario`: built-in name or YAML path.
pub const SCENARIO: &str = "scenario";
/// `seed`: seed of the first episode.
pub const SEED: &str = "seed";
/// The episode seed a `seed` parameter value stands for: ROS integer
/// parameters are int64, episode seeds uint64, so a seed travels as the
/// int64 of the same bits (-1 is `u64::MAX`).
pub fn seed_from_param(value: i64) -> u64 {
    value as u64
}

/// The `seed` parameter value of an episode seed (see [`seed_from_param`]).
pub fn seed_to_param(seed: u64) -> i64 {
    seed as i64
}

/// `watchdog_timeout_s`: hold the arm when commands stop for this long.
pub const WATCHDOG_TIMEOUT_S: &str = "watchdog_timeout_s";

/// The parameter table of `/panda_sim`.
pub fn parameters() -> ParamTable {
    ParamTable::new(vec![
        ParamSpec::double(CONTROL_RATE_HZ, 60.0)
            .range(1.0, 1000.0)
            .describe("policy steps per second of simulated time, in Hz (the authors': 60)"),
        ParamSpec::string(STEPPING_MODE, EpisodeStatus::REALTIME).one_of(&EpisodeStatus::STEPPING_MODES).describe(
            "\"realtime\": step on the wall clock at control_rate_hz; \"lockstep\": one step per command received",
        ),
        ParamSpec::string(SCENARIO, "no_fault")
            .check_with(|v| match v {
                ros2_client::ParameterValue::String(s) if s.trim().is_empty() => Err("must not be empty".into()),
                _ => Ok(()),
            })
            .describe("scenario to load: a built-in name or the path of a scenario YAML file"),
        ParamSpec::integer(SEED, 0).describe("seed of the first episode: a uint64 as the int64 of the same bits (ROS integers are signed; -1 is 18446744073709551615), as the episode status reports it"),
        ParamSpec::double(WATCHDOG_TIMEOUT_S, 0.1)
            .range(0.001, 60.0)
            .describe("hold the arm at its last targets when no command came for this long, in s (wall clock)"),
    ])
    .expect("the panda_sim parameter table is valid")
}

#[cfg(test)]
mod tests {
    use ros2_client::ParameterValue;

    use super::*;

    #[test]
    fn the_table_is_valid_and_checks_its_values() {
        let t = parameters();
        assert!(t
            .check(
                STEPPING_MODE,
                &ParameterValue::String("lockstep".into()),
                None
            )
            .is_ok());
        assert!(t
            .check(STEPPING_MODE, &ParameterValue::String("fast".into()), None)
            .is_err());
        assert!(t
            .check(SCENARIO, &ParameterValue::String(" ".into()), None)
            .is_err());
        assert!(t
            .check(WATCHDOG_TIMEOUT_S, &ParameterValue::Double(0.0), None)
            .is_err());
        assert!(t.check(SEED, &ParameterValue::Integer(-1), None).is_ok());
        assert!(t.check(SEED, &ParameterValue::Double(1.0), None).is_err());
        for seed in [0, 7, 1 << 63, u64::MAX] {
            assert_eq!(seed_from_param(seed_to_param(seed)), seed);
        }
        assert_eq!(seed_from_param(-1), u64::MAX);
    }
}
