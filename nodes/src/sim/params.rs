//! The parameters of the `/panda_sim` node, in one place for every node that
//! runs the simulator (`panda_sim`, and `ftc_composed` without
//! `stepping_mode`), its tests, its `--help` and the launcher: the table
//! that declares and checks them, the [`SimSettings`] they start the
//! simulator with, and [`PandaSim::apply_parameters`], which applies the
//! accepted changes between steps.

use std::{fmt, time::Duration};

use ftc_msgs::ftc_interfaces::EpisodeStatus;
use ros2_client::ParameterValue;

use super::{PandaSim, SimSettings, SteppingMode};
use ftc_ros::{ParamSpec, ParamTable, Params, RosError};

/// `control_rate_hz`: policy steps per second of simulated time.
pub const CONTROL_RATE_HZ: &str = "control_rate_hz";
/// `stepping_mode`: `realtime` or `lockstep`.
pub const STEPPING_MODE: &str = "stepping_mode";
/// `scenario`: built-in name or YAML path.
pub const SCENARIO: &str = "scenario";
/// `seed`: seed of the first episode.
pub const SEED: &str = "seed";
/// `watchdog_timeout_s`: hold the arm when commands stop for this long.
pub const WATCHDOG_TIMEOUT_S: &str = "watchdog_timeout_s";

/// Default of `control_rate_hz`, in Hz (the authors' rate).
const DEFAULT_CONTROL_RATE_HZ: f64 = 60.0;
/// Default of `scenario`.
const DEFAULT_SCENARIO: &str = "no_fault";
/// Default of `watchdog_timeout_s`, in s.
const DEFAULT_WATCHDOG_TIMEOUT_S: f64 = 0.1;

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

/// The parameter table of `/panda_sim`.
pub fn parameters() -> ParamTable {
    ParamTable::new(vec![
        ParamSpec::double(CONTROL_RATE_HZ, DEFAULT_CONTROL_RATE_HZ)
            .range(1.0, 1000.0)
            .describe("policy steps per second of simulated time, in Hz (the authors': 60)"),
        ParamSpec::string(STEPPING_MODE, EpisodeStatus::REALTIME).one_of(&EpisodeStatus::STEPPING_MODES).describe(
            "\"realtime\": step on the wall clock at control_rate_hz; \"lockstep\": one step per command received",
        ),
        ParamSpec::string(SCENARIO, DEFAULT_SCENARIO)
            .check_with(|v| match v {
                ParameterValue::String(s) if s.trim().is_empty() => Err("must not be empty".into()),
                _ => Ok(()),
            })
            .describe("scenario to load: a built-in name or the path of a scenario YAML file"),
        ParamSpec::integer(SEED, 0).describe("seed of the first episode: a uint64 as the int64 of the same bits (ROS integers are signed; -1 is 18446744073709551615), as the episode status reports it"),
        ParamSpec::double(WATCHDOG_TIMEOUT_S, DEFAULT_WATCHDOG_TIMEOUT_S)
            .range(0.001, 60.0)
            .describe("hold the arm where it is (every joint at its current position) when no command came for this long, in s (wall clock); a one-off command is held only until then, so stream commands (ros2 topic pub -r)"),
        crate::task::task_param(),
    ])
    .expect("the panda_sim parameter table is valid")
}

/// `/panda_sim`'s table without `stepping_mode`, for a simulator that always
/// steps on the wall clock (the composed mode).
pub fn realtime_parameters() -> ParamTable {
    let specs = parameters()
        .specs()
        .iter()
        .filter(|s| s.name() != STEPPING_MODE)
        .cloned()
        .collect();
    ParamTable::new(specs).expect("a subset of the panda_sim table is valid")
}

impl Default for SimSettings {
    /// The table's defaults: `no_fault`, seed 0, realtime at 60 Hz, a
    /// watchdog of 0.1 s.
    fn default() -> Self {
        Self {
            scenario: DEFAULT_SCENARIO.to_owned(),
            seed: 0,
            mode: SteppingMode::Realtime,
            watchdog_timeout: Duration::from_secs_f64(DEFAULT_WATCHDOG_TIMEOUT_S),
            control_rate_hz: DEFAULT_CONTROL_RATE_HZ,
        }
    }
}

impl SimSettings {
    /// The start-up settings from the installed parameters of
    /// [`parameters`] or [`realtime_parameters`] (without `stepping_mode`
    /// the simulator runs realtime); an undeclared one takes the table's
    /// default. The table has checked the values; a `stepping_mode` it
    /// would not have let through is refused here all the same.
    pub fn from_params(params: &Params) -> Result<Self, RosError> {
        let defaults = Self::default();
        let mode = match params.string(STEPPING_MODE) {
            None => SteppingMode::Realtime,
            Some(mode) => SteppingMode::parse(&mode).ok_or_else(|| RosError::BadParameter {
                name: STEPPING_MODE.to_owned(),
                reason: format!("{mode:?} is not realtime or lockstep"),
            })?,
        };
        Ok(Self {
            scenario: params.string(SCENARIO).unwrap_or(defaults.scenario),
            seed: params.i64(SEED).map_or(defaults.seed, seed_from_param),
            mode,
            watchdog_timeout: params
                .f64(WATCHDOG_TIMEOUT_S)
                .map_or(defaults.watchdog_timeout, Duration::from_secs_f64),
            control_rate_hz: params
                .f64(CONTROL_RATE_HZ)
                .unwrap_or(defaults.control_rate_hz),
        })
    }
}

impl SimSettings {
    /// The wall-clock period of a step in realtime mode.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.control_rate_hz)
    }
}

impl fmt::Display for SimSettings {
    /// As the node binaries announce it: `realtime at 60 Hz, scenario
    /// "no_fault", seed 0`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} at {} Hz, scenario {:?}, seed {}",
            self.mode.as_str(),
            self.control_rate_hz,
            self.scenario,
            self.seed
        )
    }
}

/// What the node's loop has to do after [`PandaSim::apply_parameters`],
/// besides what the simulator did itself.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[must_use]
pub struct ParamEffects {
    /// `control_rate_hz` changed: the new control period (of the last
    /// change), for the loop's pacing.
    pub period: Option<Duration>,
    /// `stepping_mode` changed: the wall-clock pacing starts again from now.
    pub mode_changed: bool,
    /// Publish the state at once: a new episode started (a new `seed`, as
    /// `reset_episode` does) or the simulator switched to lockstep (so a
    /// lockstep controller has a state to answer).
    pub publish_state: bool,
}

impl PandaSim {
    /// Applies the accepted parameter changes in `params` (the table has
    /// checked their values), between steps, each logged. A scenario that
    /// does not load is logged and leaves the current one.
    pub fn apply_parameters(&mut self, params: &Params) -> ParamEffects {
        let mut effects = ParamEffects::default();
        for (name, value) in params.take_changes() {
            log::info!("parameter {name} = {value:?}");
            match (name.as_str(), &value) {
                (CONTROL_RATE_HZ, ParameterValue::Double(hz)) => {
                    self.set_control_rate(*hz);
                    effects.period = Some(Duration::from_secs_f64(1.0 / hz));
                }
                (STEPPING_MODE, ParameterValue::String(s)) => {
                    if let Some(mode) = SteppingMode::parse(s) {
                        self.set_mode(mode);
                        effects.mode_changed = true;
                        effects.publish_state |= mode == SteppingMode::Lockstep;
                    }
                }
                (SCENARIO, ParameterValue::String(s)) => {
                    if let Err(e) = self.set_scenario_param(s) {
                        log::error!("scenario parameter {s:?} not loaded: {e}");
                    }
                }
                (SEED, ParameterValue::Integer(seed)) => {
                    self.reset(seed_from_param(*seed));
                    effects.publish_state = true;
                }
                (WATCHDOG_TIMEOUT_S, ParameterValue::Double(s)) => {
                    self.set_watchdog_timeout(Duration::from_secs_f64(*s));
                }
                _ => {}
            }
        }
        effects
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use ftc_core::config::TaskConfig;
    use ros2_client::NodeOptions;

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

    #[test]
    fn the_realtime_table_has_every_parameter_but_stepping_mode() {
        let names: Vec<_> = realtime_parameters()
            .specs()
            .iter()
            .map(|s| s.name())
            .collect();
        assert_eq!(
            names,
            [
                CONTROL_RATE_HZ,
                SCENARIO,
                SEED,
                WATCHDOG_TIMEOUT_S,
                crate::task::TASK
            ]
        );
    }

    #[test]
    fn the_default_settings_are_the_tables_defaults() {
        let d = SimSettings::default();
        let t = parameters();
        let default = |name| t.spec(name).unwrap().default_value().clone();
        assert_eq!(
            default(CONTROL_RATE_HZ),
            ParameterValue::Double(d.control_rate_hz)
        );
        assert_eq!(
            default(STEPPING_MODE),
            ParameterValue::String(d.mode.as_str().to_owned())
        );
        assert_eq!(default(SCENARIO), ParameterValue::String(d.scenario));
        assert_eq!(
            default(SEED),
            ParameterValue::Integer(seed_to_param(d.seed))
        );
        assert_eq!(
            default(WATCHDOG_TIMEOUT_S),
            ParameterValue::Double(d.watchdog_timeout.as_secs_f64())
        );
    }

    #[test]
    fn start_up_overrides_become_the_settings() {
        let overrides = [
            (SEED.to_owned(), ParameterValue::Integer(-1)),
            (
                STEPPING_MODE.to_owned(),
                ParameterValue::String("lockstep".into()),
            ),
            (CONTROL_RATE_HZ.to_owned(), ParameterValue::Double(250.0)),
        ];
        let (_, params) = parameters()
            .install(NodeOptions::new(), &overrides)
            .unwrap();
        let s = SimSettings::from_params(&params).unwrap();
        assert_eq!(
            (s.scenario.as_str(), s.seed, s.mode, s.control_rate_hz),
            ("no_fault", u64::MAX, SteppingMode::Lockstep, 250.0)
        );
        assert_eq!(s.watchdog_timeout, Duration::from_millis(100));
        assert_eq!(s.period(), Duration::from_millis(4));
        assert_eq!(
            s.to_string(),
            "lockstep at 250 Hz, scenario \"no_fault\", seed 18446744073709551615"
        );
        let (_, params) = realtime_parameters()
            .install(NodeOptions::new(), &[])
            .unwrap();
        assert_eq!(
            SimSettings::from_params(&params).unwrap().mode,
            SteppingMode::Realtime
        );
    }

    #[test]
    fn changes_reach_the_simulator_and_say_what_the_loop_must_do() {
        let (_, params) = parameters().install(NodeOptions::new(), &[]).unwrap();
        let cfg = Arc::new(TaskConfig::shipped().unwrap());
        let mut sim = PandaSim::new(cfg, &SimSettings::from_params(&params).unwrap()).unwrap();
        assert_eq!(sim.apply_parameters(&params), ParamEffects::default());

        params.record(CONTROL_RATE_HZ, &ParameterValue::Double(100.0));
        params.record(CONTROL_RATE_HZ, &ParameterValue::Double(200.0));
        params.record(WATCHDOG_TIMEOUT_S, &ParameterValue::Double(0.25));
        params.record(SCENARIO, &ParameterValue::String("no_such_scenario".into()));
        assert_eq!(
            sim.apply_parameters(&params),
            ParamEffects {
                period: Some(Duration::from_millis(5)),
                ..ParamEffects::default()
            }
        );

        params.record(STEPPING_MODE, &ParameterValue::String("lockstep".into()));
        let effects = sim.apply_parameters(&params);
        assert!(effects.mode_changed && effects.publish_state, "{effects:?}");
        assert_eq!(sim.mode(), SteppingMode::Lockstep);
        params.record(STEPPING_MODE, &ParameterValue::String("realtime".into()));
        let effects = sim.apply_parameters(&params);
        assert!(
            effects.mode_changed && !effects.publish_state,
            "{effects:?}"
        );

        let episode = sim.episode();
        params.record(SEED, &ParameterValue::Integer(7));
        assert!(sim.apply_parameters(&params).publish_state);
        assert_eq!(sim.episode(), episode + 1);
        assert_eq!(sim.episode_status().get().seed, 7);
    }
}
