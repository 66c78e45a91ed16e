//! `/ftc_recorder`: records the ftc graph's topics into a rosbag2 bag (MCAP).
//!
//! Subscribes to `/joint_states`, `/panda_sim/commands`, `/diagnostics`,
//! `/panda_sim/episode_status`, `/panda_sim/drawer_state` and
//! `/ppo_policy/active_policy`, and writes every message it receives, as its
//! CDR bytes with the receive time (wall clock, as `ros2 bag record` does),
//! until SIGINT/SIGTERM or `max_duration_s`; then it closes the bag and
//! prints what it holds. The bag reads with `ros2 bag info/play`, Foxglove
//! and the `rosbags` Python package.
//!
//! Its subscriptions are reliable with a deep history, so a reliable
//! publisher in lockstep never loses a sample to it; each is created before
//! the node announces itself as ready.
//!
//! ```text
//! ROS_DISTRO=jazzy ROS_DOMAIN_ID=7 target/release/ftc_recorder --ros-args -p output:=runs/bag1
//! ```

use std::{
    pin::Pin,
    process::ExitCode,
    time::{Duration, Instant, SystemTime, UNIX_EPOCH},
};

use anyhow::{bail, Context as _};
use ftc_msgs::{
    diagnostic_msgs::DiagnosticArray,
    ftc_interfaces::{ActivePolicy, EpisodeStatus},
    sensor_msgs::JointState,
    std_msgs::{Float64MultiArray, StringMsg},
    tf2_msgs::TFMessage,
    RosMessage,
};
use ftc_record::{cdr, BagWriter, OfferedQos, TopicId};
use ftc_ros::{
    names, qos,
    ros2_client::{
        qos::{Durability, Reliability},
        Message, NodeOptions, QosProfile, Subscription,
    },
    ParamSpec, ParamTable, RosArgs, RosNode, ShutdownFlag,
};
use futures::{stream::select_all, Stream, StreamExt as _};

/// Name of the node.
const NODE: &str = "ftc_recorder";
/// History of each subscription: samples a reliable reader may hold.
const DEPTH: usize = 1000;
/// How often the loop looks at the shutdown flag and the duration limit.
const POLL: Duration = Duration::from_millis(50);

fn parameters() -> ParamTable {
    ParamTable::new(vec![
        ParamSpec::string("output", "")
            .read_only()
            .describe("the bag directory to create (must not exist), e.g. runs/bag1"),
        ParamSpec::double("max_duration_s", 0.0)
            .range(0.0, 1e6)
            .describe("stop after this long, in s of wall clock (0: until SIGINT/SIGTERM)"),
    ])
    .expect("the ftc_recorder parameter table is valid")
}

/// One received message, serialized, or why it could not be.
enum Received {
    Message {
        topic: TopicId,
        publish_ns: u64,
        cdr: Vec<u8>,
    },
    Refused(String),
    Poll,
}

type ReceivedStream<'a> = Pin<Box<dyn Stream<Item = Received> + 'a>>;

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// A reliable, deep subscription matching a publisher offering `offered`.
fn reader_qos(offered: OfferedQos) -> QosProfile {
    let q = qos::reliable(DEPTH);
    let q = if offered.reliable {
        q
    } else {
        q.reliability(Reliability::BestEffort)
    };
    if offered.transient_local {
        q.durability(Durability::TransientLocal)
    } else {
        q
    }
}

/// The messages of `sub` as bag records of `topic`.
fn records<'a, M>(
    sub: &'a Subscription<M>,
    topic: TopicId,
    name: &'static str,
) -> ReceivedStream<'a>
where
    M: RosMessage + Message + Send + 'static,
{
    Box::pin(sub.async_stream().map(move |r| match r {
        Ok((msg, info)) => {
            let mut bytes = Vec::with_capacity(256);
            match cdr::serialize_into(&msg, &mut bytes) {
                Ok(()) => Received::Message {
                    topic,
                    publish_ns: info
                        .source_timestamp()
                        .map_or_else(now_ns, |t| t.to_nanos().max(0) as u64),
                    cdr: bytes,
                },
                Err(e) => Received::Refused(format!("{name}: re-encoding failed: {e}")),
            }
        }
        Err(e) => Received::Refused(format!("{name}: {e}")),
    }))
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ftc_recorder: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run() -> anyhow::Result<()> {
    let (own_args, ros_args) = RosArgs::from_process(NODE)?;
    ftc_ros::init_logging(&ros_args, "warn");
    let table = parameters();
    if own_args.iter().skip(1).any(|a| a == "--help" || a == "-h") {
        println!(
            "ftc_recorder: records the ftc topics into a rosbag2 bag (MCAP)\n\nusage: ftc_recorder --ros-args -p output:=DIR [-p NAME:=VALUE ...]\n\nparameters:\n{}",
            table.help()
        );
        return Ok(());
    }
    if own_args.len() > 1 {
        bail!(
            "unexpected arguments {:?}; use --ros-args -p NAME:=VALUE",
            &own_args[1..]
        );
    }
    let (options, params) = table.install(NodeOptions::new(), &ros_args.parameters)?;
    let output = params.string("output").expect("declared");
    if output.is_empty() {
        bail!("no bag directory: pass --ros-args -p output:=DIR");
    }
    let max_duration = params.f64("max_duration_s").expect("declared");

    let mut bag = BagWriter::create(&output)?;
    let mut node = RosNode::from_env("/", NODE, &ros_args, options).context("creating the node")?;

    let joints_t = bag.add_topic(
        names::JOINT_STATES,
        JointState::TYPE_NAME,
        OfferedQos::DEFAULT,
    )?;
    let commands_t = bag.add_topic(
        names::panda_sim::COMMANDS,
        Float64MultiArray::TYPE_NAME,
        OfferedQos::DEFAULT,
    )?;
    let diag_t = bag.add_topic(
        names::DIAGNOSTICS,
        DiagnosticArray::TYPE_NAME,
        OfferedQos::DEFAULT,
    )?;
    let status_t = bag.add_topic(
        names::panda_sim::EPISODE_STATUS,
        EpisodeStatus::TYPE_NAME,
        OfferedQos::DEFAULT,
    )?;
    let drawer_t = bag.add_topic(
        names::panda_sim::DRAWER_STATE,
        JointState::TYPE_NAME,
        OfferedQos::DEFAULT,
    )?;
    let policy_t = bag.add_topic(
        names::ppo_policy::ACTIVE_POLICY,
        ActivePolicy::TYPE_NAME,
        OfferedQos::LATCHED,
    )?;
    let tf_t = bag.add_topic(names::TF, TFMessage::TYPE_NAME, OfferedQos::DEFAULT)?;
    let tf_static_t = bag.add_topic(names::TF_STATIC, TFMessage::TYPE_NAME, OfferedQos::LATCHED)?;
    let description_t = bag.add_topic(
        names::ROBOT_DESCRIPTION,
        StringMsg::TYPE_NAME,
        OfferedQos::LATCHED,
    )?;

    let joints =
        node.subscription::<JointState>(names::JOINT_STATES, &reader_qos(OfferedQos::DEFAULT))?;
    let commands = node.subscription::<Float64MultiArray>(
        names::panda_sim::COMMANDS,
        &reader_qos(OfferedQos::DEFAULT),
    )?;
    let diag =
        node.subscription::<DiagnosticArray>(names::DIAGNOSTICS, &reader_qos(OfferedQos::DEFAULT))?;
    let status = node.subscription::<EpisodeStatus>(
        names::panda_sim::EPISODE_STATUS,
        &reader_qos(OfferedQos::DEFAULT),
    )?;
    let drawer = node.subscription::<JointState>(
        names::panda_sim::DRAWER_STATE,
        &reader_qos(OfferedQos::DEFAULT),
    )?;
    let policy = node.subscription::<ActivePolicy>(
        names::ppo_policy::ACTIVE_POLICY,
        &reader_qos(OfferedQos::LATCHED),
    )?;
    let tf = node.subscription::<TFMessage>(names::TF, &reader_qos(OfferedQos::DEFAULT))?;
    let tf_static =
        node.subscription::<TFMessage>(names::TF_STATIC, &reader_qos(OfferedQos::LATCHED))?;
    let description =
        node.subscription::<StringMsg>(names::ROBOT_DESCRIPTION, &reader_qos(OfferedQos::LATCHED))?;
    node.start_spinner()?;
    let shutdown = ShutdownFlag::install()?;
    println!(
        "ftc_recorder ready: {} on domain {}, recording into {output}",
        node.fully_qualified_name(),
        node.domain_id()
    );

    let poll: ReceivedStream<'_> = Box::pin(smol::Timer::interval(POLL).map(|_| Received::Poll));
    let mut all = select_all([
        records(&joints, joints_t, names::JOINT_STATES),
        records(&commands, commands_t, names::panda_sim::COMMANDS),
        records(&diag, diag_t, names::DIAGNOSTICS),
        records(&status, status_t, names::panda_sim::EPISODE_STATUS),
        records(&drawer, drawer_t, names::panda_sim::DRAWER_STATE),
        records(&policy, policy_t, names::ppo_policy::ACTIVE_POLICY),
        records(&tf, tf_t, names::TF),
        records(&tf_static, tf_static_t, names::TF_STATIC),
        records(&description, description_t, names::ROBOT_DESCRIPTION),
        poll,
    ]);
    let started = Instant::now();
    let mut refused = 0_u64;
    let result: anyhow::Result<()> = smol::block_on(async {
        while !shutdown.requested()
            && (max_duration <= 0.0 || started.elapsed().as_secs_f64() < max_duration)
        {
            match all.next().await {
                Some(Received::Message {
                    topic,
                    publish_ns,
                    cdr,
                }) => bag.write(topic, now_ns(), publish_ns, &cdr)?,
                Some(Received::Refused(reason)) => {
                    refused += 1;
                    if refused.is_power_of_two() {
                        log::warn!("not recorded #{refused}: {reason}");
                    }
                }
                Some(Received::Poll) => {}
                None => break,
            }
        }
        Ok(())
    });
    drop(all);
    let summary = bag.finish()?;
    result?;
    println!(
        "ftc_recorder stopping: {} messages in {} ({} not recorded)",
        summary.message_count,
        summary.dir.display(),
        refused
    );
    for (topic, n) in &summary.topics {
        println!("  {topic}: {n}");
    }
    node.shutdown();
    Ok(())
}
