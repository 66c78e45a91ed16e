//! `/panda_sim`: the simulated Franka Panda (physics and its nine joint
//! drivers) in front of the cabinet, as a ROS 2 node.
//!
//! Out, every step, in this order: `/clock`, `/panda_sim/drawer_state`
//! (`sensor_msgs/JointState`, `drawer_top_joint`), `/panda_sim/episode_status`
//! (`ftc_interfaces/EpisodeStatus`), and `/joint_states` last (controllers
//! trigger on it and may use the others' latest values). `/diagnostics`: one
//! status per joint driver (OK, or ERROR with the active fault), one for the
//! command input (WARN with the reason after a rejected command or while the
//! watchdog holds) and one for the episode; every 100 ms and at once on
//! events.
//!
//! In: `/panda_sim/commands` (`std_msgs/Float64MultiArray`, 9 position
//! targets in `/joint_states` order). Services under `/panda_sim/`:
//! `inject_fault`, `clear_faults`, `load_scenario`, `reset_episode`.
//! Parameters: `control_rate_hz`, `stepping_mode`, `scenario`, `seed`,
//! `watchdog_timeout_s` (`panda_sim --help` lists them).
//!
//! Stepping: `realtime` steps every 1/`control_rate_hz` s of wall-clock time
//! with the latest command (each step is one control period of the task,
//! 1/60 s of simulated time, so a rate other than 60 Hz runs the simulation
//! faster or slower than the wall clock); `lockstep` takes exactly one step
//! per command received and publishes, publishes the initial state at start
//! and after each reset, and re-publishes the current state every 0.5 s
//! while no command comes (without stepping).
//!
//! At SIGTERM / Ctrl-C it prints its counters and one `panda_sim latency:`
//! line: the sense→act latency of the whole run (publish of a state → the
//! first command after it) with its quantiles, missed cycles and overruns,
//! which `scripts/bench_latency.sh` reads. Service answers are cut to
//! [`ftc_ros::MAX_RESPONSE_MESSAGE`] bytes, saying how long they were.
//!
//! ```text
//! ROS_DISTRO=jazzy ROS_DOMAIN_ID=7 cargo run --release -p ftc-nodes --bin panda_sim -- \
//!     --ros-args -p stepping_mode:=lockstep -p scenario:=permanent
//! ```

use std::{
    process::ExitCode,
    time::{Duration, Instant},
};

use anyhow::Context as _;
use ftc_nodes::control::node_main;
use ftc_nodes::sim::{
    endpoints::{warn_failed, SimPublishers, SimServices},
    params::parameters,
    CommandOutcome, JointCommand, LatencyReport, PandaSim, SimSettings, SteppingMode,
};
use ftc_nodes::task::{load_task, task_file, TASK};
use ftc_ros::{
    names::panda_sim,
    qos,
    ros2_client::{NodeOptions, Subscription},
    ParamTable, RosArgs, RosNode, ShutdownFlag,
};

/// Longest wait without looking at services, parameters and the shutdown flag.
const POLL: Duration = Duration::from_millis(10);
/// Lockstep: re-publish the state this often while no command comes.
const REPUBLISH: Duration = Duration::from_millis(500);
/// `/diagnostics` at least this often.
const DIAGNOSTICS_PERIOD: Duration = Duration::from_millis(100);
/// Most commands handled in one pass of the loop.
const MAX_COMMANDS_PER_PASS: usize = 64;
/// A pass of the loop slower than this is logged (it should take at most
/// [`POLL`] plus a few steps).
const SLOW_PASS: Duration = Duration::from_millis(100);

fn main() -> ExitCode {
    node_main(
        panda_sim::NODE,
        "the simulated Panda (physics and nine joint drivers) as a ROS 2 node",
        parameters(),
        run,
    )
}

fn run(table: ParamTable, ros_args: RosArgs) -> anyhow::Result<()> {
    let (options, params) = table.install(NodeOptions::new(), &ros_args.parameters)?;
    let settings = SimSettings::from_params(&params)?;

    let cfg = load_task(&task_file(&params.string(TASK).expect("declared")))?;
    let mut sim = PandaSim::new(cfg, &settings).with_context(|| {
        format!(
            "starting the simulation with scenario {:?}",
            settings.scenario
        )
    })?;

    let mut node =
        RosNode::from_env("/", panda_sim::NODE, &ros_args, options).context("creating the node")?;
    let mut out = Outputs {
        publishers: SimPublishers::new(&mut node, &sim)?,
        last_state: Instant::now(),
        last_diagnostics: Instant::now(),
    };
    let commands = node.subscription::<JointCommand>(panda_sim::COMMANDS, &qos::topic_default())?;
    let services = SimServices::new(&mut node)?;
    node.start_spinner()?;
    let shutdown = ShutdownFlag::install()?;

    let mut period = settings.period();
    println!(
        "panda_sim ready: {} on domain {}, {settings}",
        node.fully_qualified_name(),
        node.domain_id(),
    );

    // The initial state, once, so a lockstep controller can answer.
    out.state(&mut sim);
    out.diagnostics(&mut sim, Instant::now());
    let mut next_tick = Instant::now() + period;
    let mut steps = 0_u64;
    let mut overruns = 0_u64;
    let started = Instant::now();
    while !shutdown.requested() {
        let pass_start = Instant::now();
        // Parameters and services: between steps, never inside one.
        let changed = sim.apply_parameters(&params);
        if let Some(new) = changed.period {
            // At once: the next tick comes one new period after the last one.
            next_tick = next_tick.checked_sub(period).unwrap_or(next_tick) + new;
            period = new;
        }
        if changed.mode_changed {
            next_tick = Instant::now() + period;
        }
        let new_episode = services.serve(&mut sim);
        if changed.publish_state || new_episode {
            out.state(&mut sim);
        }

        // Wait for a command, the next tick or the next look around.
        let now = Instant::now();
        let deadline = match sim.mode() {
            SteppingMode::Realtime => next_tick.min(now + POLL),
            SteppingMode::Lockstep => (out.last_state + REPUBLISH).min(now + POLL),
        };
        let mut first = wait_for_command(&commands, deadline);
        for _ in 0..MAX_COMMANDS_PER_PASS {
            let received = match first.take() {
                Some(r) => r,
                None => match commands.take() {
                    Ok(Some((cmd, _))) => Ok(cmd),
                    Ok(None) => break,
                    Err(e) => Err(e.to_string()),
                },
            };
            let now = Instant::now();
            let undecodable = received.is_err();
            match received {
                Ok(cmd) => {
                    if let CommandOutcome::Rejected(e) = sim.on_command(&cmd, now) {
                        let (_, rejected) = sim.command_counts();
                        if rejected <= 3 || rejected.is_multiple_of(100) {
                            log::warn!("command rejected ({rejected} so far): {e}");
                        }
                    }
                }
                Err(e) => {
                    log::warn!("undecodable command: {e}");
                    sim.on_undecodable_command(&e, now);
                }
            }
            if sim.mode() == SteppingMode::Lockstep && !sim.is_over() {
                // One step per command; a rejected one steps with the
                // previous targets, so the controller's loop goes on.
                // Once the episode is over the loop rests (no step, no new
                // state) until a reset: so no command answering the old
                // episode is left in flight to become the first step of
                // the next one.
                sim.step_lockstep();
                steps += 1;
                out.state(&mut sim);
            }
            if undecodable {
                break; // read on in the next pass
            }
        }

        let now = Instant::now();
        match sim.mode() {
            SteppingMode::Realtime if now >= next_tick => {
                sim.step_realtime(now);
                steps += 1;
                out.state(&mut sim);
                next_tick += period;
                if next_tick + period < now {
                    // More than a period behind: skip ahead, do not catch up.
                    overruns += 1;
                    next_tick = now + period;
                }
            }
            SteppingMode::Lockstep if now >= out.last_state + REPUBLISH => out.state(&mut sim),
            _ => {}
        }
        if sim.take_events() || now >= out.last_diagnostics + DIAGNOSTICS_PERIOD {
            out.diagnostics(&mut sim, now);
        }
        let pass = pass_start.elapsed();
        if pass > SLOW_PASS {
            log::warn!(
                "a pass of the loop took {:.1} ms (waits included: up to {} ms)",
                pass.as_secs_f64() * 1e3,
                POLL.as_millis()
            );
        }
    }
    let (received, rejected) = sim.command_counts();
    let (p50, max) = sim.latency().p50_max_ms();
    println!(
        "panda_sim stopping after {steps} steps ({overruns} overruns), {received} commands \
         accepted, {rejected} rejected; sense->act p50 {p50:.3} ms, max {max:.3} ms"
    );
    report_latency(&sim, steps, overruns, started.elapsed());
    // Every entity goes before the node and its context, so DDS removes
    // them cleanly and the node leaves the graph at once.
    drop((out, commands, services));
    node.shutdown();
    Ok(())
}

/// The whole run's sense→act figures, one line on stdout for
/// `scripts/bench_latency.sh`: time from the end of publishing a step's
/// `/joint_states` to taking the controller's command for it, over every
/// timed command since start (in µs, quantiles to 1 µs), the realtime
/// steps taken before the controller answered (missed cycles) and their
/// longest run, the steps the loop itself overran (skipped ahead), and the
/// achieved step rate.
fn report_latency(sim: &PandaSim, steps: u64, overruns: u64, elapsed: Duration) {
    let report = LatencyReport {
        sense_act: sim.latency_histogram(),
        missed_cycles: sim.missed_cycles(),
        most_missed_in_a_row: sim.most_missed_in_a_row(),
        steps,
        overruns,
        elapsed,
    };
    println!("panda_sim latency: {report}");
}

/// The publishers, and when they last published.
struct Outputs {
    publishers: SimPublishers,
    last_state: Instant,
    last_diagnostics: Instant,
}

impl Outputs {
    /// The state of this step (clock, drawer, episode status, and the joint
    /// states last), its hand-over timed for the sense→act latency.
    fn state(&mut self, sim: &mut PandaSim) {
        let results = self.publishers.publish_state(sim);
        let now = Instant::now();
        sim.state_published(now);
        self.last_state = now;
        warn_failed(results);
    }

    fn diagnostics(&mut self, sim: &mut PandaSim, now: Instant) {
        sim.update_diagnostics(now);
        self.publishers.publish_diagnostics(sim);
        self.last_diagnostics = now;
    }
}

/// The next command, if one arrives before `deadline`.
fn wait_for_command(
    commands: &Subscription<JointCommand>,
    deadline: Instant,
) -> Option<Result<JointCommand, String>> {
    if deadline <= Instant::now() {
        return None;
    }
    smol::block_on(smol::future::or(
        async {
            Some(
                commands
                    .async_take()
                    .await
                    .map(|(cmd, _)| cmd)
                    .map_err(|e| e.to_string()),
            )
        },
        async {
            smol::Timer::at(deadline).await;
            None
        },
    ))
}
