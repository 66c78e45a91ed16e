//! A small node that proves the ROS plumbing end to end (tests/ros drives it
//! from rclpy):
//!
//! - publishes `sensor_msgs/JointState` for the 9 Panda joints on
//!   `/joint_states` at `rate_hz` (default 50 Hz),
//! - publishes `rosgraph_msgs/Clock` on `/clock` and
//!   `diagnostic_msgs/DiagnosticArray` on `/diagnostics` (every 10th cycle),
//! - serves `std_srvs/Trigger` at `~/trigger` and
//!   `ftc_interfaces/InjectFault` at `~/inject_fault` (which validates the
//!   request),
//! - subscribes to `std_msgs/Float64MultiArray` on `~/commands` and
//!   publishes `ftc_interfaces/EpisodeStatus` on `~/episode_status` (every
//!   5th cycle) as an echo: `episode` counts the commands received,
//!   `drawer_opening_m` is the sum of the last command's values, `faults`
//!   lists the faults accepted, `stepping_mode` follows the `mode` parameter,
//! - has parameters `rate_hz` (double in [1, 500]), `mode` ("realtime" or
//!   "lockstep") and `label` (read-only).
//!
//! ```text
//! ROS_DISTRO=jazzy ROS_DOMAIN_ID=7 cargo run -p ftc-nodes --example talker_service -- \
//!     --ros-args -p rate_hz:=100.0
//! ```

use std::time::{Duration, Instant};

use anyhow::{bail, Context as _};
use ftc_nodes::{
    control::JOINTS,
    faults::{inject_fault_response, parse_inject_fault},
};
use ftc_ros::{
    msgs::{
        ftc_interfaces::{EpisodeStatus, InjectFault},
        sensor_msgs::JointState,
        std_msgs::Float64MultiArray,
        std_srvs::{Trigger, TriggerResponse},
    },
    names, qos, serve_pending, ClockPublisher, DiagnosticsBuilder, Level, ParamSpec, ParamTable,
    RosArgs, RosNode, SharedBuffer, ShutdownFlag, SimClock,
};

fn main() -> anyhow::Result<()> {
    let (own_args, ros_args) = RosArgs::from_process("talker_service")?;
    ftc_ros::init_logging(&ros_args, "warn");
    if own_args.len() > 1 {
        bail!(
            "unexpected arguments {:?}; use --ros-args -p NAME:=VALUE",
            &own_args[1..]
        );
    }

    let table = ParamTable::new(vec![
        ParamSpec::double("rate_hz", 50.0)
            .range(1.0, 500.0)
            .describe("publish rate of /joint_states, in Hz"),
        ParamSpec::string("mode", "realtime")
            .one_of(&["realtime", "lockstep"])
            .describe("a choice, for tests"),
        ParamSpec::string("label", "probe")
            .read_only()
            .describe("a read-only value, for tests"),
    ])?;
    let (options, params) = table.install(
        ftc_ros::ros2_client::NodeOptions::new(),
        &ros_args.parameters,
    )?;
    let mut node = RosNode::from_env("/", "talker_service", &ros_args, options)
        .context("creating the node")?;

    let mut joint_pub =
        node.publisher::<JointState>(names::JOINT_STATES, &qos::realtime_topic())?;
    let mut clock_pub = ClockPublisher::new(&mut node)?;
    let mut diag_pub = node.publisher(names::DIAGNOSTICS, &qos::topic_default())?;
    let trigger = node.server::<Trigger>("~/trigger")?;
    let inject = node.server::<InjectFault>("~/inject_fault")?;
    let commands = node.subscription::<Float64MultiArray>("~/commands", &qos::topic_default())?;
    let mut status_pub =
        node.publisher::<EpisodeStatus>("~/episode_status", &qos::realtime_topic())?;
    node.start_spinner()?;
    let shutdown = ShutdownFlag::install()?;

    let mut rate_hz = params.f64("rate_hz").expect("declared");
    let mut clock = SimClock::new(1.0 / rate_hz);
    let mut joints = SharedBuffer::new(JointState::with_names(&JOINTS));
    let mut diagnostics = DiagnosticsBuilder::new();
    let status = diagnostics.add_status(
        "talker_service: loop",
        "talker_service",
        &["cycles", "dropped", "node_time_s"],
    );
    let cycles_key = diagnostics.key(status, "cycles").expect("declared");
    let dropped_key = diagnostics.key(status, "dropped").expect("declared");
    let time_key = diagnostics.key(status, "node_time_s").expect("declared");
    let mut episode = SharedBuffer::new(EpisodeStatus {
        scenario: "probe".into(),
        seed: 42,
        stepping_mode: params.string("mode").expect("declared"),
        completion_time_s: EpisodeStatus::NOT_COMPLETED,
        ..EpisodeStatus::default()
    });
    let mut triggers = 0_u64;
    let mut faults = 0_u64;
    let mut commands_received = 0_u32;

    println!(
        "talker_service ready: {} on domain {}",
        node.fully_qualified_name(),
        node.domain_id()
    );
    let mut next = Instant::now();
    let mut cycle = 0_u64;
    while !shutdown.requested() {
        for (name, value) in params.take_changes() {
            log::info!("parameter {name} = {value:?}");
            if name == "rate_hz" {
                rate_hz = params.f64("rate_hz").expect("declared");
                clock.set_step(1.0 / rate_hz);
            }
            if name == "mode" {
                episode.get_mut().stepping_mode = params.string("mode").expect("declared");
            }
        }
        loop {
            match commands.take() {
                Ok(Some((cmd, _info))) => {
                    commands_received += 1;
                    episode.get_mut().drawer_opening_m = cmd.data.iter().sum();
                }
                Ok(None) => break,
                Err(e) => {
                    log::warn!("bad command: {e}");
                    break;
                }
            }
        }

        let now = clock.advance();
        let t = clock.now_s();
        {
            let msg = joints.get_mut();
            msg.header.stamp = now;
            for (i, (q, v)) in msg
                .position
                .iter_mut()
                .zip(msg.velocity.iter_mut())
                .enumerate()
            {
                let w = 0.5 + 0.1 * i as f64;
                *q = 0.2 * (w * t).sin();
                *v = 0.2 * w * (w * t).cos();
            }
        }
        joint_pub.publish(&joints)?;
        clock_pub.publish(now)?;
        if cycle.is_multiple_of(10) {
            diagnostics.stamp(now);
            diagnostics.set(
                status,
                Level::Ok,
                format_args!("publishing at {rate_hz} Hz"),
            );
            diagnostics.set_value(status, cycles_key, cycle);
            diagnostics.set_value(status, dropped_key, joint_pub.dropped());
            // The node's ROS time: simulation time when `use_sim_time` is true.
            let ros_now = node.node().time_now().to_nanos();
            diagnostics.set_value(
                status,
                time_key,
                format_args!("{:.3}", ros_now as f64 * 1e-9),
            );
            diag_pub.publish(diagnostics.buffer())?;
        }
        if cycle.is_multiple_of(5) {
            let status = episode.get_mut();
            status.header.stamp = now;
            status.step = cycle as u32;
            status.time_s = t;
            status.episode = commands_received;
            status_pub.publish(&episode)?;
        }

        serve_pending(&trigger, |_req| {
            triggers += 1;
            TriggerResponse {
                success: true,
                message: format!("triggered {triggers} times"),
            }
        });
        serve_pending(&inject, |req| {
            let parsed = parse_inject_fault(&req, &JOINTS);
            if let Ok(cmd) = &parsed {
                faults += 1;
                let list = &mut episode.get_mut().faults;
                list.retain(|f| f.joint != cmd.joint);
                list.push(cmd.to_status(true));
            }
            inject_fault_response(&parsed)
        });

        cycle += 1;
        next += Duration::from_secs_f64(1.0 / rate_hz);
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now; // overran: do not try to catch up
        }
    }
    println!("talker_service stopping after {cycle} cycles, {faults} faults accepted");
    node.shutdown();
    Ok(())
}
