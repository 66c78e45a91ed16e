//! The per-cell feasibility bound: with full knowledge of the fault, can the
//! remaining joints grasp the handle bar and pull it out at all? The ceiling
//! any controller can reach in a cell, checked offline with IK.
//!
//! For one start pose, a failed joint held where its fault holds it
//! (`stuck_at: v` at v, clamped into the joint's range as the driver clamps
//! it; `locked` at its start angle), the check is the grasp-set search the
//! QP IK's fault-aware modes plan their reach with
//! ([`crate::controller::search_grasp`]):
//! 1. it samples the grasp set — the bar's centre ± `bar_slack_m` along the
//!    bar and rolls within ± `bar_rotation_tolerance_rad` about it (the QP
//!    IK's free axes, `assets/controllers/ik_baseline.yaml`) — and solves each
//!    grasp pose for the other six joints (restarts from seeded random
//!    configurations, no wall-clock timeout: deterministic);
//! 2. from each grasp found, it follows the pull `pull_m` along the drawer's
//!    axis in 1 cm steps, each solved from the last, within the joint limits.
//!
//! A `limp` joint is held at no angle: its check is one of statics
//! ([`super::limp_statics`]): a grasp where gravity leaves the joint at
//! rest, then a pull in which the bar's reaction, within the grip, holds it.
//! A `weak` joint still moves; it is reported as not checked.

use serde::Serialize;

use crate::config::TaskConfig;
use crate::controller::{search_grasp, DrawerTrajectory, GraspGoal, IkBaselineConfig};
use crate::error::Result;
use crate::fault::FaultModel;
use crate::kinematics::{ArmKinematics, JointVector};

use super::limp_statics::LimpStatics;

/// The outcome for one start pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Feasibility {
    /// A grasp pose within the grasp set is reachable within the limits.
    pub grasp: bool,
    /// From such a grasp, the whole pull is.
    pub pull: bool,
}

/// The angle a fault holds its joint at, for a joint at `start` (rad) when
/// the fault begins; `None` where the fault holds no angle (limp, weak).
pub fn held_angle(model: &FaultModel, start: f64) -> Option<f64> {
    match *model {
        FaultModel::StuckAt(v) => Some(v),
        FaultModel::Locked => Some(start),
        FaultModel::Limp | FaultModel::Weak(_) => None,
    }
}

/// The check, set up once for the task's scene.
pub struct FeasibilityCheck {
    kin: ArmKinematics,
    task: TaskConfig,
    ik: IkBaselineConfig,
    limp: LimpStatics,
}

impl FeasibilityCheck {
    /// The check for the task `task` with the IK settings `ik` (grasp set,
    /// pre-grasp and pull length).
    pub fn new(task: &TaskConfig, ik: &IkBaselineConfig) -> Result<Self> {
        let robot = crate::urdf::load(&task.robot_urdf_path())?;
        let kin = ArmKinematics::from_urdf(&robot, &task.robot.base_link, &task.robot.tcp_link)?;
        Ok(Self {
            kin,
            task: task.clone(),
            ik: ik.clone(),
            limp: LimpStatics::new(task)?,
        })
    }

    /// Whether, from `start` (rad) with joint `j` limp from the start, the
    /// arm can grasp the bar and pull it out (the statics check of
    /// [`super::limp_statics`]). `seed` seeds the IK restarts.
    pub fn check_limp(&self, start: &JointVector, j: usize, seed: u64) -> Result<Feasibility> {
        let traj = DrawerTrajectory::new(&self.task, &self.ik, self.kin.forward(start))?;
        let (_, grasp, pulled) = traj.key_poses();
        let goal = GraspGoal {
            grasp: &grasp,
            pull: pulled.translation.vector - grasp.translation.vector,
            pregrasp_back_m: self.ik.pregrasp_back_m,
        };
        Ok(self
            .limp
            .check(&self.kin, &self.ik.ik_qp, start, j, &goal, seed))
    }

    /// Whether, from `start` (rad) with joint `held.0` held at `held.1` (rad;
    /// `None`: every joint works), the arm can grasp the bar and pull it out.
    /// `seed` seeds the IK restarts.
    pub fn check(
        &self,
        start: &JointVector,
        held: Option<(usize, f64)>,
        seed: u64,
    ) -> Result<Feasibility> {
        let traj = DrawerTrajectory::new(&self.task, &self.ik, self.kin.forward(start))?;
        let (_, grasp, pulled) = traj.key_poses();
        let pull = pulled.translation.vector - grasp.translation.vector;
        let mut usable = [true; 7];
        let mut q0 = *start;
        if let Some((j, angle)) = held {
            // A drive stuck beyond the joint's range stops at the range (the
            // driver clamps its target, as the stuck drive's does).
            let lim = &self.kin.limits()[j];
            usable[j] = false;
            q0[j] = angle.clamp(lim.lower, lim.upper);
        }
        let search = search_grasp(
            &self.kin,
            &self.ik.ik_qp,
            &q0,
            &usable,
            &GraspGoal {
                grasp: &grasp,
                pull,
                pregrasp_back_m: self.ik.pregrasp_back_m,
            },
            seed,
        );
        Ok(Feasibility {
            grasp: search.grasp_reachable,
            pull: search.plan.is_some(),
        })
    }
}

/// One cell of the bound: a joint and a fault model over the start poses.
#[derive(Clone, Debug, Serialize)]
pub struct FeasibilityCell {
    /// The failed joint.
    pub joint: String,
    /// The fault model's name (`paper`, `locked`, `stuck_at:0.3`, ...).
    pub model: String,
    /// Whether the model was checked (every model but weak).
    pub checked: bool,
    /// Start poses checked (those of the evaluation's episodes 0..n).
    pub starts: usize,
    /// Start poses from which a grasp exists.
    pub grasp_feasible: usize,
    /// Start poses from which a grasp and the whole pull exist: the ceiling.
    pub feasible: usize,
    /// `feasible / starts`, with its 95 % Wilson interval.
    pub feasible_rate: f64,
    /// The interval's bounds.
    pub feasible_interval: (f64, f64),
}

/// The bound for every (joint, model) pair over the start poses of the
/// evaluation's episodes 0..`starts` (base seed `seed`: the same start poses
/// `ftc eval`/`ftc report` run). The fault is taken as present from the start.
pub fn feasibility_table(
    cfg: &std::sync::Arc<TaskConfig>,
    ik: &IkBaselineConfig,
    joints: &[String],
    models: &[super::ModelChoice],
    starts: usize,
    seed: u64,
) -> Result<Vec<FeasibilityCell>> {
    use rayon::prelude::*;
    let mut env = crate::env::DrawerEnv::new(std::sync::Arc::clone(cfg))?;
    let poses: Vec<JointVector> = (0..starts)
        .map(|i| {
            env.reset(crate::fault::derive_seed(seed, i as u64));
            JointVector::from_column_slice(&env.state().position[..7])
        })
        .collect();
    let check = FeasibilityCheck::new(cfg, ik)?;
    let arm = &cfg.robot.arm_joints;
    let mut cells = Vec::new();
    for joint in joints {
        let j = arm.iter().position(|a| a == joint).ok_or_else(|| {
            crate::error::CoreError::InvalidValue {
                field: "feasibility joint".into(),
                value: joint.clone(),
                reason: format!("not an arm joint ({})", arm.join(", ")),
            }
        })?;
        for m in models {
            let limp = m.model == FaultModel::Limp;
            let checked = limp || held_angle(&m.model, 0.0).is_some();
            let outcomes: Vec<Feasibility> = if checked {
                poses
                    .par_iter()
                    .enumerate()
                    .map(|(i, q)| match held_angle(&m.model, q[j]) {
                        Some(angle) => check.check(q, Some((j, angle)), i as u64),
                        None => check.check_limp(q, j, i as u64),
                    })
                    .collect::<Result<_>>()?
            } else {
                Vec::new()
            };
            let feasible = outcomes.iter().filter(|f| f.pull).count();
            let n = if checked { starts } else { 0 };
            cells.push(FeasibilityCell {
                joint: joint.clone(),
                model: m.name.clone(),
                checked,
                starts: n,
                grasp_feasible: outcomes.iter().filter(|f| f.grasp).count(),
                feasible,
                feasible_rate: if n > 0 {
                    feasible as f64 / n as f64
                } else {
                    f64::NAN
                },
                feasible_interval: crate::eval::wilson_interval(feasible, n),
            });
        }
    }
    Ok(cells)
}

/// The bound as a Markdown table: joints as rows, models as columns, each
/// cell `feasible % [95 % CI] (grasp g %)`.
pub fn feasibility_markdown(cells: &[FeasibilityCell]) -> String {
    use std::fmt::Write as _;
    let mut models: Vec<&str> = Vec::new();
    let mut joints: Vec<&str> = Vec::new();
    for c in cells {
        if !models.contains(&c.model.as_str()) {
            models.push(&c.model);
        }
        if !joints.contains(&c.joint.as_str()) {
            joints.push(&c.joint);
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "| failed joint | {} |", models.join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(models.len()));
    for j in &joints {
        let _ = write!(s, "| {j} |");
        for m in &models {
            let text = cells
                .iter()
                .find(|c| c.joint == *j && c.model == *m)
                .map(|c| {
                    if !c.checked {
                        "not checked".to_string()
                    } else {
                        let pct = |k: usize| 100.0 * k as f64 / c.starts.max(1) as f64;
                        format!(
                            "{:.0} [{:.0}, {:.0}] (grasp {:.0})",
                            pct(c.feasible),
                            100.0 * c.feasible_interval.0,
                            100.0 * c.feasible_interval.1,
                            pct(c.grasp_feasible)
                        )
                    }
                })
                .unwrap_or_default();
            let _ = write!(s, " {text} |");
        }
        let _ = writeln!(s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check() -> FeasibilityCheck {
        let task = TaskConfig::shipped().unwrap();
        FeasibilityCheck::new(&task, &IkBaselineConfig::shipped().unwrap()).unwrap()
    }

    fn start() -> JointVector {
        JointVector::from_column_slice(&[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    }

    #[test]
    fn the_healthy_arm_and_the_papers_fault_can_grasp_and_pull() {
        let c = check();
        let all = Feasibility {
            grasp: true,
            pull: true,
        };
        assert_eq!(c.check(&start(), None, 0).unwrap(), all);
        // The paper's fault: panda_joint3 stuck at 0 rad.
        assert_eq!(c.check(&start(), Some((2, 0.0)), 0).unwrap(), all);
    }

    #[test]
    fn a_joint_held_where_no_grasp_exists_is_infeasible() {
        let c = check();
        // panda_joint4 held at its lower limit (arm folded tight): the hand
        // cannot reach the bar 0.65 m in front of the base.
        let lower = c.kin.limits()[3].lower;
        let f = c.check(&start(), Some((3, lower)), 0).unwrap();
        assert!(!f.grasp && !f.pull, "{f:?}");
        // Beyond the range the joint stops at its limit: the same answer.
        let f = c.check(&start(), Some((3, lower - 1.0)), 0).unwrap();
        assert!(!f.grasp && !f.pull, "{f:?}");
    }

    #[test]
    fn limp_and_weak_hold_no_angle() {
        assert_eq!(held_angle(&FaultModel::StuckAt(0.3), 1.0), Some(0.3));
        assert_eq!(held_angle(&FaultModel::Locked, 1.0), Some(1.0));
        assert_eq!(held_angle(&FaultModel::Limp, 1.0), None);
        assert_eq!(held_angle(&FaultModel::Weak(0.5), 1.0), None);
    }
}
