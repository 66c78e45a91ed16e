//! The launch itself: lease a domain, start the children, follow the
//! episodes, reset into the next ones, stop everything.

use std::{
    fmt::Write as _,
    time::{Duration, Instant},
};

use ftc_msgs::ftc_interfaces::{
    EpisodeStatus, ResetEpisode, ResetEpisodeRequest, ResetEpisodeResponse,
};
use ftc_nodes::sim::JointCommand;
use ftc_ros::{names, qos, RosError, RosNode, ShutdownFlag};
use ros2_client::NodeOptions;

use crate::{
    check_binaries, children::Children, choose_domain, live::LiveLine, plan_children,
    EpisodeResult, EpisodeSpec, EpisodeWatch, LaunchError, LaunchOptions, LaunchReport, Outcome,
    Stepping, BUILD_HINT, LAUNCH_NODE, RECORDER_BINARY,
};

/// Wait between the end of an episode and the reset into the next one.
const SETTLE_BEFORE_RESET: Duration = Duration::from_millis(20);

/// Runs one episode of the graph described by `opts` and stops it. Raising
/// `shutdown` (the caller's Ctrl-C handler) stops it early with
/// [`Outcome::Interrupted`]. Prints the children's pids on stderr when they
/// start (`ftc launch: started panda_sim (pid N) ...`).
pub fn launch(opts: &LaunchOptions, shutdown: &ShutdownFlag) -> Result<LaunchReport, LaunchError> {
    check_binaries(&opts.bin_dir, &opts.controller)?;
    if let Some(bag) = &opts.record {
        let path = opts.bin_dir.join(RECORDER_BINARY);
        if !path.is_file() {
            return Err(LaunchError::MissingBinary {
                path,
                hint: BUILD_HINT,
            });
        }
        if bag.exists() {
            return Err(LaunchError::BadOption {
                option: "--record",
                value: bag.display().to_string(),
                reason: "exists already; a bag is never overwritten".into(),
            });
        }
    }
    let specs = plan_children(opts)?;
    let lease = choose_domain(opts.domain)?;
    let domain_id = lease.domain_id;
    let (log_dir, temporary_logs) = match &opts.log_dir {
        Some(d) => (d.clone(), false),
        None => (
            std::env::temp_dir().join(format!(
                "ftc-launch-{}-{domain_id}-{}",
                std::process::id(),
                opts.seed
            )),
            true,
        ),
    };
    std::fs::create_dir_all(&log_dir).map_err(|e| LaunchError::Io {
        path: log_dir.clone(),
        reason: e.to_string(),
    })?;

    // Our own node first, so that it listens before the simulator starts.
    // Best effort: a reliable reader shares the simulator's send window with
    // the controller, and an observer must never make the controller miss a
    // status. A missed status costs nothing here: the end of an episode
    // persists in every later status (the simulator holds until a reset).
    let mut node = RosNode::new(domain_id, "/", LAUNCH_NODE, NodeOptions::new())?;
    let statuses =
        node.subscription::<EpisodeStatus>(names::panda_sim::EPISODE_STATUS, &qos::sensor_data())?;
    // Realtime: the simulator steps from its start, commands or not. Once
    // the controller drives it, the episode is started again (same seed), so
    // that the one followed is the controller's from its first step.
    // (In lockstep nothing steps before the first command: no reset, and no
    // extra reader of the commands to slow the loop.)
    let mut reset_pending = opts.stepping == Stepping::Realtime;
    let commands = match reset_pending {
        true => Some(
            node.subscription::<JointCommand>(names::panda_sim::COMMANDS, &qos::sensor_data())?,
        ),
        false => None,
    };
    let reset = node.client::<ResetEpisode>(names::panda_sim::RESET_EPISODE)?;
    node.start_spinner()?;

    let mut children = Children::spawn(specs, domain_id, &log_dir, opts.stop_grace)?;
    {
        let mut line = String::from("ftc launch: domain ");
        let _ = write!(line, "{domain_id}");
        for (name, pid) in children.pids() {
            let _ = write!(line, ", started {name} (pid {pid})");
        }
        eprintln!("{line}; logs in {}", log_dir.display());
    }

    let mut watch = EpisodeWatch::new(opts.episode_steps);
    let mut spec = EpisodeSpec {
        scenario: opts.scenario.clone(),
        seed: opts.seed,
    };
    let mut results: Vec<EpisodeResult> = Vec::with_capacity(1 + opts.next_episodes.len());
    // Steps of the episodes ended before the one followed now.
    let mut steps_before = 0_u32;
    let mut live = LiveLine::new(opts.live_status);
    let started = Instant::now();
    let mut first_status: Option<Instant> = None;
    // When the first step past 0 of the followed episode was seen, and its step.
    let mut episode_start: Option<(Instant, u32)> = None;
    let mut latest_episode: Option<u32> = None;
    let mut last_progress = Instant::now();
    let mut last_step: Option<u32> = None;
    let mut received = 0_u64;
    // Keep-running: the episodes asked for have ended; waiting for the next
    // one someone starts (no stall limit meanwhile).
    let mut idle = false;
    let stream = statuses.async_stream();
    let mut stream = std::pin::pin!(stream);

    let result: Result<Outcome, LaunchError> = loop {
        if shutdown.requested() {
            break Ok(Outcome::Interrupted);
        }
        if let Err(e) = children.check_alive() {
            break Err(e);
        }
        let next = smol::block_on(smol::future::or(
            async { Some(smol::stream::StreamExt::next(&mut stream).await) },
            async {
                smol::Timer::after(Duration::from_millis(50)).await;
                None
            },
        ));
        match next {
            Some(Some(Ok((status, _info)))) => {
                received += 1;
                first_status.get_or_insert_with(Instant::now);
                latest_episode = Some(status.episode);
                if last_step != Some(status.step) {
                    last_step = Some(status.step);
                    last_progress = Instant::now();
                }
                live.draw(&status, opts.episode_steps, false);
                let step = status.step;
                let of_new_episode = (status.scenario.clone(), status.seed);
                let outcome = watch.feed(status);
                if idle && watch.episode().is_some() {
                    // An episode started by someone else: follow it.
                    idle = false;
                    spec = EpisodeSpec {
                        scenario: of_new_episode.0,
                        seed: of_new_episode.1,
                    };
                    last_progress = Instant::now();
                }
                if watch.episode().is_some() && step > 0 {
                    episode_start.get_or_insert_with(|| (Instant::now(), step));
                }
                if let Some(outcome) = outcome {
                    let last = watch.last().cloned();
                    let ended = watch.episode().unwrap_or(0);
                    results.push(EpisodeResult {
                        spec: spec.clone(),
                        outcome,
                        last_status: last,
                    });
                    let ended_steps = results
                        .last()
                        .and_then(|r| r.last_status.as_ref())
                        .map_or(0, |s| s.step);
                    let Some(next) = opts.next_episodes.get(results.len() - 1) else {
                        if !opts.keep_running {
                            break Ok(outcome);
                        }
                        live.finish();
                        if let Some(r) = results.last() {
                            eprintln!("ftc launch: {}; the graph stays up (Ctrl-C stops it), start the next episode with reset_episode", episode_line(ended, r));
                        }
                        steps_before += ended_steps;
                        watch = EpisodeWatch::from_episode(opts.episode_steps, ended + 1);
                        idle = true;
                        continue;
                    };
                    steps_before += ended_steps;
                    // The controller's answer to the last state is on its
                    // way; let it land (the simulator ignores it: the
                    // episode is over) before the next episode starts.
                    std::thread::sleep(SETTLE_BEFORE_RESET);
                    if let Err(reason) = reset_episode(&node, &reset, next.seed, &next.scenario) {
                        break Err(LaunchError::Reset {
                            scenario: next.scenario.clone(),
                            seed: next.seed,
                            reason,
                        });
                    }
                    spec = next.clone();
                    watch = EpisodeWatch::from_episode(opts.episode_steps, ended + 1);
                    last_progress = Instant::now();
                }
            }
            Some(Some(Err(e))) => log::warn!("bad episode status: {e}"),
            Some(None) => {
                break Err(LaunchError::Ros(RosError::Create {
                    what: "episode status stream".into(),
                    reason: "ended".into(),
                }))
            }
            None => {}
        }
        let commanded = commands
            .as_ref()
            .is_some_and(|c| matches!(c.take(), Ok(Some(_))));
        if reset_pending && commanded {
            if let Some(current) = latest_episode {
                reset_pending = false;
                match reset_episode(&node, &reset, opts.seed, "") {
                    Ok(()) => {
                        watch = EpisodeWatch::from_episode(opts.episode_steps, current + 1);
                        episode_start = None;
                    }
                    Err(e) => log::warn!("could not restart the episode once the controller ran ({e}); following the running one"),
                }
            }
        }
        if first_status.is_none() && started.elapsed() > opts.startup_timeout {
            break Err(LaunchError::NoStatus {
                topic: names::panda_sim::EPISODE_STATUS,
                waited_s: started.elapsed().as_secs_f64(),
                domain_id,
                log_dir: log_dir.clone(),
            });
        }
        if first_status.is_some() && !idle && last_progress.elapsed() > opts.stall_timeout {
            break Err(LaunchError::Stalled {
                step: last_step.unwrap_or(0),
                waited_s: last_progress.elapsed().as_secs_f64(),
                log_dir: log_dir.clone(),
            });
        }
    };
    // Steps of all episodes followed: those before the one followed last,
    // plus its own (ended, or cut short by an error or Ctrl-C).
    let total_steps = steps_before + watch.last().map_or(0, |l| l.step);
    let (episode_wall, timed_steps) = match episode_start {
        Some((t, first)) if total_steps > 0 => (t.elapsed(), total_steps.saturating_sub(first)),
        _ => (Duration::ZERO, 0),
    };
    if let Some(s) = watch.last() {
        live.draw(s, opts.episode_steps, true);
    }
    live.finish();
    let child_reports = children.stop();
    drop(node);
    drop(lease);

    let outcome = result?;
    let clean = child_reports.iter().all(|c| !c.killed);
    if temporary_logs && clean {
        let _ = std::fs::remove_dir_all(&log_dir);
    }
    Ok(LaunchReport {
        outcome,
        episodes: results,
        domain_id,
        last_status: watch.last().cloned(),
        statuses_received: received,
        episode_wall,
        timed_steps,
        children: child_reports,
        log_dir,
    })
}

/// `episode 3 (permanent, seed 7): opened at 3.20 s` or `... not opened`.
fn episode_line(episode: u32, r: &EpisodeResult) -> String {
    let how = match r.outcome {
        Outcome::Opened { completion_time_s } => format!("opened at {completion_time_s:.2} s"),
        Outcome::NotOpened => match r.last_status.as_ref().filter(|s| !s.reflex.is_empty()) {
            Some(s) => format!("not opened ({})", s.reflex),
            None => "not opened".to_owned(),
        },
        Outcome::Interrupted => "interrupted".to_owned(),
    };
    format!(
        "episode {episode} ({}, seed {}): {how}",
        r.spec.scenario, r.spec.seed
    )
}

/// Asks the simulator for a new episode with `seed` in `scenario` (empty:
/// the same scenario).
fn reset_episode(
    node: &RosNode,
    client: &ros2_client::Client<ResetEpisodeRequest, ResetEpisodeResponse>,
    seed: u64,
    scenario: &str,
) -> Result<(), String> {
    let call = async {
        client.wait_for_service(node.node()).await;
        let req = ResetEpisodeRequest {
            seed,
            scenario: scenario.to_owned(),
        };
        match client.async_call_service(req).await {
            Ok(r) if r.success => Ok(()),
            Ok(r) => Err(r.message),
            Err(e) => Err(format!("{e:?}")),
        }
    };
    smol::block_on(smol::future::or(call, async {
        smol::Timer::after(Duration::from_secs(5)).await;
        Err("no answer from /panda_sim/reset_episode within 5 s".into())
    }))
}
