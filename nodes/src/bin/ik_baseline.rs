//! `/ik_baseline`: the Jacobian pseudo-inverse IK baseline
//! (`ftc_core::controller::IkBaseline`) as a ROS 2 node.
//!
//! - subscribes `/joint_states` (the 9 Panda joints), `/panda_sim/drawer_state`
//!   and `/panda_sim/episode_status`;
//! - in mode `ik-fault-aware-oracle` (an analysis yardstick, not a
//!   controller a robot would have) it also takes which joint drivers have
//!   an active fault, from the `faults` of the episode status of the same
//!   step: exactly what the in-process oracle gets, so lockstep reproduces
//!   it. (The simulator's `/diagnostics` carry the same verdicts but come
//!   after the step's joint state and at most every 100 ms, so an oracle
//!   reading them lags and is not reproducible.) No other mode reads the
//!   faults;
//! - on every `/joint_states` it builds the controller's input from that
//!   measurement, the episode status of the same step (matched by stamp:
//!   step and time of the episode) and the drawer state, and publishes the 9
//!   position targets on `/panda_sim/commands`;
//! - resets its controller on the first message and whenever the episode
//!   counter changes;
//! - publishes `/diagnostics`: its mode, counters and, in the fault-aware
//!   modes, the joints it has declared failed.
//!
//! Parameters: `mode` (`ik` | `ik-closed-loop` | `ik-fault-aware` |
//! `ik-fault-aware-oracle` | `ik-qp` | `ik-qp-fault-aware` |
//! `ik-qp-fault-aware-oracle`, read-only: `-p mode:=...` at start),
//! `diagnostics_period_s`.
//!
//! The control path does not allocate once warm: the incoming messages are
//! decoded into fixed-size mirrors (names checked, not stored; the episode
//! status's strings skipped, its faults reduced to one flag per arm joint),
//! the command is a fixed array published by handle, and the diagnostics
//! are rewritten in place. What remains is inside RustDDS (the
//! received and serialized sample buffers).
//!
//! ```text
//! ROS_DISTRO=jazzy ROS_DOMAIN_ID=7 target/release/ik_baseline --ros-args -p mode:=ik-fault-aware
//! ```

use std::{
    fmt,
    process::ExitCode,
    sync::Arc,
    time::{Duration, Instant},
};

use anyhow::{bail, Context as _};
use ftc_core::controller::{IkBaseline, IkBaselineConfig, IkMode};
use ftc_nodes::control::{
    node_main, CommandOutput, ControlLoop, ControllerInputs, Dispatch, LoopStatus, JOINTS,
};
use ftc_nodes::task::{load_task, task_file, task_param, TASK};
use ftc_ros::{
    diagnostics::{KeyId, StatusId},
    msgs::diagnostic_msgs::DiagnosticArray,
    names, qos,
    ros2_client::NodeOptions,
    DiagnosticsBuilder, Level, ParamSpec, ParamTable, RosArgs, RosNode, ShutdownFlag,
};
use smol::{future::FutureExt as _, stream::StreamExt as _};

fn parameters() -> ParamTable {
    ParamTable::new(vec![
        ParamSpec::string("mode", "ik")
            .one_of(&IkMode::NAMES)
            .read_only()
            .describe("which IK controller: the paper's open-loop plan (ik), resolved-rate closed loop, fault-aware (detects a failed joint itself), or fault-aware told the faults by the simulator (oracle: the fault flags of each step's episode status; analysis only)"),
        ParamSpec::double("diagnostics_period_s", 0.5)
            .range(0.01, 60.0)
            .describe("period of the /diagnostics status, in s (wall clock); a change of the declared failed joints is published at once"),
        task_param(),
    ])
    .expect("the ik_baseline parameter table is valid")
}

/// The joints the controller treats as failed: the detector's verdicts
/// (`ik-fault-aware`) or the simulator's (oracle); `None` for the modes
/// that assume a healthy arm.
fn failed(lp: &ControlLoop<IkBaseline>) -> Option<&[bool; 7]> {
    let mode = lp.controller().mode();
    if mode.is_oracle() {
        Some(lp.oracle_faults())
    } else if mode.detects_faults() {
        Some(lp.controller().detector().failed())
    } else {
        None
    }
}

/// `panda_joint3, panda_joint5` or `none`.
struct JointList<'a>(&'a [bool; 7]);

impl fmt::Display for JointList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for (i, _) in self.0.iter().enumerate().filter(|(_, x)| **x) {
            if !first {
                f.write_str(", ")?;
            }
            f.write_str(JOINTS[i])?;
            first = false;
        }
        if first {
            f.write_str("none")?;
        }
        Ok(())
    }
}

/// `panda_joint3@12`, the steps the detector declared each joint failed at.
struct DetectedAt<'a>(&'a IkBaseline);

impl fmt::Display for DetectedAt<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = self.0.detector();
        let mut first = true;
        for (i, joint) in JOINTS[..7].iter().enumerate() {
            if let Some(step) = d.detected_at_step(i) {
                if !first {
                    f.write_str(", ")?;
                }
                write!(f, "{joint}@{step}")?;
                first = false;
            }
        }
        if first {
            f.write_str("-")?;
        }
        Ok(())
    }
}

/// The node's `/diagnostics`: the controller status and, in the
/// fault-aware modes, the fault detector's.
struct Diagnostics {
    builder: DiagnosticsBuilder,
    controller: LoopStatus,
    detector: Option<(StatusId, [KeyId; 2])>,
    shown_failed: [bool; 7],
}

const DETECTOR_KEYS: [&str; 2] = ["failed_joints", "detected_at_step"];

impl Diagnostics {
    fn new(node: &str, mode: IkMode) -> Self {
        let mut builder = DiagnosticsBuilder::new();
        let controller = LoopStatus::new(&mut builder, node, "mode");
        let detector = (mode.is_oracle() || mode.detects_faults()).then(|| {
            let id = builder.add_status(&format!("{node}: fault detector"), node, &DETECTOR_KEYS);
            (
                id,
                DETECTOR_KEYS.map(|k| builder.key(id, k).expect("declared")),
            )
        });
        Self {
            builder,
            controller,
            detector,
            shown_failed: [false; 7],
        }
    }

    /// Whether the failed joints changed since the last [`update`](Self::update).
    fn failed_changed(&self, lp: &ControlLoop<IkBaseline>) -> bool {
        failed(lp).is_some_and(|f| *f != self.shown_failed)
    }

    fn update(&mut self, lp: &ControlLoop<IkBaseline>, d: &Dispatch) {
        let b = &mut self.builder;
        b.stamp(d.last_stamp);
        let mode = lp.controller().mode();
        self.controller.update(b, mode.name(), lp, d, d.holding());
        self.update_detector(lp);
    }

    /// The fault detector's status (fault-aware modes only).
    fn update_detector(&mut self, lp: &ControlLoop<IkBaseline>) {
        let b = &mut self.builder;
        let mode = lp.controller().mode();
        if let (Some((id, k)), Some(failed)) = (self.detector, failed(lp)) {
            let source = if mode.is_oracle() {
                "oracle: the simulator's fault state"
            } else {
                "detected"
            };
            if failed.iter().any(|x| *x) {
                b.set(
                    id,
                    Level::Warn,
                    format_args!("failed joints ({source}): {}", JointList(failed)),
                );
            } else {
                b.set(
                    id,
                    Level::Ok,
                    format_args!("no joint declared failed ({source})"),
                );
            }
            b.set_value(id, k[0], JointList(failed));
            if mode.detects_faults() {
                b.set_value(id, k[1], DetectedAt(lp.controller()));
            } else {
                b.set_value(id, k[1], "-");
            }
            self.shown_failed = *failed;
        }
    }
}

fn main() -> ExitCode {
    node_main(
        "ik_baseline",
        "the IK baseline controller node",
        parameters(),
        run,
    )
}

fn run(table: ParamTable, ros_args: RosArgs) -> anyhow::Result<()> {
    let (options, params) = table.install(NodeOptions::new(), &ros_args.parameters)?;
    let mode = IkMode::from_name(&params.string("mode").expect("declared"))?;
    let diag_period =
        Duration::from_secs_f64(params.f64("diagnostics_period_s").expect("declared"));

    let task = load_task(&task_file(&params.string(TASK).expect("declared")))?;
    if task.joint_names() != JOINTS {
        bail!(
            "the task's joints {:?} are not the ones this node reads ({JOINTS:?})",
            task.joint_names()
        );
    }
    let controller = IkBaseline::new(
        mode,
        IkBaselineConfig::shipped().context("loading the IK settings")?,
        Arc::clone(&task),
    )
    .context("building the IK controller")?;

    let mut node = RosNode::from_env("/", names::ik_baseline::NODE, &ros_args, options)
        .context("creating the node")?;
    let inputs = ControllerInputs::subscribe(&mut node)?;
    let mut dispatch = Dispatch::new(CommandOutput::new(&mut node)?);
    let mut diag_pub =
        node.publisher::<DiagnosticArray>(names::DIAGNOSTICS, &qos::topic_default())?;
    node.start_spinner()?;
    let shutdown = ShutdownFlag::install()?;
    println!(
        "ik_baseline ready: {} ({}) on domain {}",
        node.fully_qualified_name(),
        mode.name(),
        node.domain_id()
    );

    let mut lp = ControlLoop::new(controller, mode.is_oracle());
    let mut diag = Diagnostics::new(names::ik_baseline::NODE, mode);
    let mut last_diag_at: Option<Instant> = None;
    let mut tick = smol::Timer::interval(Duration::from_millis(100));

    smol::block_on(async {
        while !shutdown.requested() {
            let tick_next = async {
                tick.next().await;
                None
            };
            let input = async { Some(dispatch.next(&inputs).await) }
                .or(tick_next)
                .await;
            if let Some(input) = input {
                dispatch.handle(&mut lp, input);
            }
            let due = last_diag_at.is_none_or(|t| t.elapsed() >= diag_period);
            if due || diag.failed_changed(&lp) {
                diag.update(&lp, &dispatch);
                if let Err(e) = diag_pub.publish(diag.builder.buffer()) {
                    log::warn!("{e}");
                }
                last_diag_at = Some(Instant::now());
            }
        }
    });

    println!(
        "ik_baseline stopping: {} commands sent ({} dropped), {} episodes",
        dispatch.out.sent(),
        dispatch.out.dropped(),
        lp.resets
    );
    drop((inputs, dispatch, diag_pub));
    node.shutdown();
    Ok(())
}

#[cfg(test)]
mod tests {
    use ftc_core::{config::TaskConfig, physics::NUM_JOINTS};
    use ftc_nodes::control::{ArmSample, Decision, StatusSample};
    use ftc_ros::msgs::{builtin_interfaces::Time, diagnostic_msgs::DiagnosticStatus};

    use super::*;

    fn control_loop(mode: IkMode) -> ControlLoop<IkBaseline> {
        let task = Arc::new(TaskConfig::shipped().unwrap());
        let c = IkBaseline::new(mode, IkBaselineConfig::shipped().unwrap(), task).unwrap();
        ControlLoop::new(c, mode.is_oracle())
    }

    fn start_pose() -> [f64; NUM_JOINTS] {
        TaskConfig::shipped().unwrap().robot.default_pose
    }

    fn arm0(position: [f64; NUM_JOINTS]) -> ArmSample {
        ArmSample {
            stamp: Time::default(),
            position,
            velocity: [0.0; NUM_JOINTS],
        }
    }

    #[test]
    fn only_the_oracle_takes_the_fault_flags_of_its_step() {
        let q = start_pose();
        let mut faults = [false; 7];
        faults[2] = true;
        for mode in [
            IkMode::FaultAwareOracle,
            IkMode::FaultAware,
            IkMode::Planned,
        ] {
            let mut lp = control_loop(mode);
            lp.on_status(StatusSample {
                faults_active: faults,
                ..StatusSample::default()
            });
            assert!(matches!(
                lp.on_joint_state(&arm0(q), false),
                Decision::Command(_)
            ));
            match mode {
                IkMode::FaultAwareOracle => assert_eq!(failed(&lp), Some(&faults)),
                // The detector has not seen the joint lag yet.
                IkMode::FaultAware => assert_eq!(failed(&lp), Some(&[false; 7])),
                _ => assert!(failed(&lp).is_none()),
            }
            assert_eq!(
                *lp.oracle_faults(),
                if lp.is_oracle() { faults } else { [false; 7] }
            );
        }
        assert_eq!(JointList(&faults).to_string(), "panda_joint3");
        assert_eq!(JointList(&[false; 7]).to_string(), "none");
    }

    #[test]
    fn the_diagnostics_name_the_failed_joints() {
        let q = start_pose();
        let mut lp = control_loop(IkMode::FaultAwareOracle);
        let mut d = Diagnostics::new("ik_baseline", IkMode::FaultAwareOracle);
        assert!(!d.failed_changed(&lp));
        let mut faults = [false; 7];
        faults[2] = true;
        lp.on_status(StatusSample {
            faults_active: faults,
            ..StatusSample::default()
        });
        lp.on_joint_state(&arm0(q), false);
        assert!(d.failed_changed(&lp));
        d.update_detector(&lp);
        let detector = &d.builder.array().status[1];
        assert_eq!(detector.name, "ik_baseline: fault detector");
        assert_eq!(detector.level, DiagnosticStatus::WARN);
        assert!(
            detector.message.contains("panda_joint3"),
            "{}",
            detector.message
        );
        assert_eq!(detector.values[0].value, "panda_joint3");
        assert!(!d.failed_changed(&lp));
        let d = Diagnostics::new("ik_baseline", IkMode::Planned);
        assert_eq!(d.builder.array().status.len(), 1);
    }
}
