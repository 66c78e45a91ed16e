//! [`MotionMonitor`]: what the Franka checks, measured from what moved.
//!
//! Every physics step it takes the arm's joint positions (never a velocity
//! the code wrote) and the hand's pose, and differentiates them at the
//! physics rate. The checks the FCI turns into reflexes raise a [`Reflex`]:
//! a measured joint speed beyond its limit (`joint_velocity_violation`), an
//! external force on the hand beyond the collision threshold
//! (`cartesian_reflex`), and a commanded signal beyond a joint motion
//! generator's limits. Joint acceleration and jerk, and the hand's Cartesian
//! speed, acceleration and jerk, are measured and reported per episode, not
//! turned into reflexes. A joint whose fault is active is exempt: what the
//! fault does to it (a brake locking, a drive stuck toward its value) is the
//! fault, and its peak speed is reported as such.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::Serialize;

use super::limits::{CartesianLimits, FrankaLimits, JointMotionLimits};
use super::reflex::{Reflex, ReflexKind};

/// Arm joints the FCI checks.
pub const ARM_JOINTS: usize = 7;

/// Relative slack of a check, so that a value equal to its limit in floating
/// point never trips it.
const SLACK: f64 = 1e-9;

/// What an episode's motion measured, at the physics rate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MotionStats {
    /// Physics steps measured.
    pub physics_steps: u32,
    /// Highest measured joint speed over its limit (healthy joints).
    pub peak_joint_speed_ratio: f64,
    /// Highest measured joint acceleration over its limit (healthy joints).
    pub peak_joint_acceleration_ratio: f64,
    /// Highest measured joint jerk over its limit (healthy joints).
    pub peak_joint_jerk_ratio: f64,
    /// Physics steps in which every healthy joint's acceleration and jerk were within their limits.
    pub joint_steps_within_limits: u32,
    /// Highest speed of the faulted joint while its fault was active, over its limit.
    pub peak_faulted_joint_speed_ratio: f64,
    /// Highest TCP speed, m/s.
    pub peak_tcp_speed: f64,
    /// Highest TCP acceleration, m/s².
    pub peak_tcp_acceleration: f64,
    /// Highest TCP jerk, m/s³.
    pub peak_tcp_jerk: f64,
    /// Highest angular speed of the hand, rad/s.
    pub peak_tcp_angular_speed: f64,
    /// Physics steps in which the TCP's translation and rotation speed,
    /// acceleration and jerk were all within the Cartesian limits.
    pub cartesian_steps_within_limits: u32,
    /// Largest external force component on the hand, N.
    pub peak_hand_force_n: f64,
}

impl MotionStats {
    /// Share of physics steps with every healthy joint within its acceleration and jerk limits.
    pub fn within_joint_limits_fraction(&self) -> f64 {
        fraction(self.joint_steps_within_limits, self.physics_steps)
    }

    /// Share of physics steps with the TCP within every Cartesian limit.
    pub fn within_cartesian_limits_fraction(&self) -> f64 {
        fraction(self.cartesian_steps_within_limits, self.physics_steps)
    }
}

fn fraction(k: u32, n: u32) -> f64 {
    if n == 0 {
        1.0
    } else {
        f64::from(k) / f64::from(n)
    }
}

/// Finite differences of a signal at a fixed step: the last value and its
/// first three derivatives (a signal at rest at its first value).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Differences<T> {
    value: T,
    velocity: T,
    acceleration: T,
}

/// The measured motion of the arm and the hand, and the commanded signal.
#[derive(Clone, Debug)]
pub struct MotionMonitor {
    joints: [JointMotionLimits; ARM_JOINTS],
    cartesian: CartesianLimits,
    force_limit: [f64; 3],
    dt: f64,
    measured: [Differences<f64>; ARM_JOINTS],
    commanded: [Differences<f64>; ARM_JOINTS],
    tcp: Differences<Vector3<f64>>,
    tcp_rotation: UnitQuaternion<f64>,
    tcp_angular: Differences<Vector3<f64>>,
    stats: MotionStats,
}

impl MotionMonitor {
    /// A monitor of the arm joints with `joint_limits` (in arm order), the
    /// Cartesian limits and collision threshold of `limits`, at physics step
    /// `dt` (s).
    pub fn new(
        limits: &FrankaLimits,
        joint_limits: [JointMotionLimits; ARM_JOINTS],
        dt: f64,
    ) -> Self {
        Self {
            joints: joint_limits,
            cartesian: limits.cartesian,
            force_limit: limits.cartesian_collision_force_n,
            dt,
            measured: Default::default(),
            commanded: Default::default(),
            tcp: Default::default(),
            tcp_rotation: UnitQuaternion::identity(),
            tcp_angular: Default::default(),
            stats: MotionStats::default(),
        }
    }

    /// The joints' limits, in arm order.
    pub fn joint_limits(&self) -> &[JointMotionLimits; ARM_JOINTS] {
        &self.joints
    }

    /// Starts an episode with the arm at rest at `q` (rad) and the TCP at `tcp`.
    pub fn reset(&mut self, q: &[f64], tcp: &Isometry3<f64>) {
        for (i, d) in self.measured.iter_mut().enumerate() {
            *d = Differences {
                value: q[i],
                ..Default::default()
            };
        }
        self.commanded = self.measured;
        self.tcp = Differences {
            value: tcp.translation.vector,
            ..Default::default()
        };
        self.tcp_rotation = tcp.rotation;
        self.tcp_angular = Differences::default();
        self.stats = MotionStats::default();
    }

    /// This episode's measurements so far.
    pub fn stats(&self) -> &MotionStats {
        &self.stats
    }

    /// Checks the commanded position signal `command` (rad, one per arm joint)
    /// of this physics step as the FCI checks a joint motion generator's:
    /// position, then velocity, acceleration and jerk by finite differences.
    /// `time_s` dates a reflex.
    pub fn check_command(&mut self, command: &[f64], time_s: f64) -> Option<Reflex> {
        let mut reflex = None;
        for (i, (d, l)) in self.commanded.iter_mut().zip(&self.joints).enumerate() {
            let (v, a, j) = advance(d, command[i], self.dt);
            if reflex.is_some() {
                continue;
            }
            let [lo, hi] = l.position;
            let checks = [
                (
                    ReflexKind::JointMotionGeneratorPositionLimitsViolation,
                    command[i],
                    if command[i] < lo { lo } else { hi },
                    command[i] < lo - SLACK || command[i] > hi + SLACK,
                ),
                over(
                    ReflexKind::JointMotionGeneratorVelocityLimitsViolation,
                    v,
                    l.velocity,
                ),
                over(
                    ReflexKind::JointMotionGeneratorVelocityDiscontinuity,
                    a,
                    l.acceleration,
                ),
                over(
                    ReflexKind::JointMotionGeneratorAccelerationDiscontinuity,
                    j,
                    l.jerk,
                ),
            ];
            reflex = checks
                .into_iter()
                .find(|c| c.3)
                .map(|(kind, value, limit, _)| Reflex {
                    kind,
                    joint: Some(i),
                    time_s,
                    value,
                    limit,
                });
        }
        reflex
    }

    /// Measures one physics step: the arm's joint positions `q` (rad) and
    /// velocities `qd` (rad/s, the physics' own at the end of the step), the
    /// TCP pose, the external force on the hand (N, base or world frame), and
    /// which joints have an active fault. Returns the first reflex it raises.
    ///
    /// A joint's speed is the larger of its mean over the step (the change
    /// of `q`) and its speed at the end of it: a joint still accelerating
    /// ends a step faster than it moved on average through it, and the FCI,
    /// sampling at 1 kHz, would see that speed.
    pub fn observe(
        &mut self,
        q: &[f64],
        qd: &[f64],
        tcp: &Isometry3<f64>,
        hand_force: &Vector3<f64>,
        faulted: &[bool; ARM_JOINTS],
        time_s: f64,
    ) -> Option<Reflex> {
        let dt = self.dt;
        let s = &mut self.stats;
        s.physics_steps += 1;
        let mut reflex = None;
        let mut within = true;
        for i in 0..ARM_JOINTS {
            let l = &self.joints[i];
            let (v, a, j) = advance(&mut self.measured[i], q[i], dt);
            let v = if qd[i].abs() > v.abs() { qd[i] } else { v };
            let speed = v.abs() / l.velocity;
            if faulted[i] {
                s.peak_faulted_joint_speed_ratio = s.peak_faulted_joint_speed_ratio.max(speed);
                continue;
            }
            s.peak_joint_speed_ratio = s.peak_joint_speed_ratio.max(speed);
            let (ar, jr) = (a.abs() / l.acceleration, j.abs() / l.jerk);
            s.peak_joint_acceleration_ratio = s.peak_joint_acceleration_ratio.max(ar);
            s.peak_joint_jerk_ratio = s.peak_joint_jerk_ratio.max(jr);
            within &= ar <= 1.0 + SLACK && jr <= 1.0 + SLACK;
            if reflex.is_none() && speed > 1.0 + SLACK {
                reflex = Some(Reflex {
                    kind: ReflexKind::JointVelocityViolation,
                    joint: Some(i),
                    time_s,
                    value: v.abs(),
                    limit: l.velocity,
                });
            }
        }
        s.joint_steps_within_limits += u32::from(within);

        let (v, a, j) = advance_vec(&mut self.tcp, tcp.translation.vector, dt);
        let w = (tcp.rotation * self.tcp_rotation.inverse()).scaled_axis() / dt;
        self.tcp_rotation = tcp.rotation;
        let (wv, wa, wj) = differentiate_rate(&mut self.tcp_angular, w, dt);
        let (t, r) = (&self.cartesian.translation, &self.cartesian.rotation);
        s.peak_tcp_speed = s.peak_tcp_speed.max(v);
        s.peak_tcp_acceleration = s.peak_tcp_acceleration.max(a);
        s.peak_tcp_jerk = s.peak_tcp_jerk.max(j);
        s.peak_tcp_angular_speed = s.peak_tcp_angular_speed.max(wv);
        let cart_ok = v <= t.velocity
            && a <= t.acceleration
            && j <= t.jerk
            && wv <= r.velocity
            && wa <= r.acceleration
            && wj <= r.jerk;
        s.cartesian_steps_within_limits += u32::from(cart_ok);

        for (k, &limit) in self.force_limit.iter().enumerate() {
            let f = hand_force[k].abs();
            s.peak_hand_force_n = s.peak_hand_force_n.max(f);
            if reflex.is_none() && f > limit {
                reflex = Some(Reflex {
                    kind: ReflexKind::CartesianReflex,
                    joint: None,
                    time_s,
                    value: f,
                    limit,
                });
            }
        }
        reflex
    }
}

/// `(kind, value, limit, broken)` for a magnitude check.
fn over(kind: ReflexKind, value: f64, limit: f64) -> (ReflexKind, f64, f64, bool) {
    (
        kind,
        value.abs(),
        limit,
        value.abs() > limit * (1.0 + SLACK),
    )
}

/// Moves `d` to the new `value` and returns its velocity, acceleration and jerk.
fn advance<T>(d: &mut Differences<T>, value: T, dt: f64) -> (T, T, T)
where
    T: Copy + std::ops::Sub<Output = T> + std::ops::Div<f64, Output = T>,
{
    let v = (value - d.value) / dt;
    let a = (v - d.velocity) / dt;
    let j = (a - d.acceleration) / dt;
    *d = Differences {
        value,
        velocity: v,
        acceleration: a,
    };
    (v, a, j)
}

/// [`advance`] of a point: speed, acceleration and jerk magnitudes.
fn advance_vec(d: &mut Differences<Vector3<f64>>, value: Vector3<f64>, dt: f64) -> (f64, f64, f64) {
    let (v, a, j) = advance(d, value, dt);
    (v.norm(), a.norm(), j.norm())
}

/// For a rate `w` measured directly (angular velocity): its magnitude, and
/// the magnitudes of its first two derivatives. `d.value` holds the last rate.
fn differentiate_rate(
    d: &mut Differences<Vector3<f64>>,
    w: Vector3<f64>,
    dt: f64,
) -> (f64, f64, f64) {
    let a = (w - d.value) / dt;
    let j = (a - d.velocity) / dt;
    *d = Differences {
        value: w,
        velocity: a,
        acceleration: Vector3::zeros(),
    };
    (w.norm(), a.norm(), j.norm())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monitor() -> MotionMonitor {
        let l = FrankaLimits::from_file(&crate::assets::asset("franka_limits.yaml")).unwrap();
        let names: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let j = l.for_joints(&refs, std::path::Path::new("x")).unwrap();
        let mut m = MotionMonitor::new(&l, j.try_into().unwrap(), 1.0 / 120.0);
        m.reset(
            &[0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0],
            &Isometry3::identity(),
        );
        m
    }

    #[test]
    fn a_measured_speed_beyond_the_limit_is_a_velocity_reflex_unless_the_joint_is_faulted() {
        let mut m = monitor();
        let mut q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        // panda_joint5 moves 0.025 rad in 1/120 s: 3 rad/s against 2.61.
        q[4] = 0.025;
        let mut faulted = [false; 7];
        faulted[4] = true;
        let f = Vector3::zeros();
        assert_eq!(
            m.observe(&q, &[0.0; 7], &Isometry3::identity(), &f, &faulted, 0.01),
            None
        );
        assert!(m.stats().peak_faulted_joint_speed_ratio > 1.1);
        q[4] = 0.05;
        let r = m
            .observe(&q, &[0.0; 7], &Isometry3::identity(), &f, &[false; 7], 0.02)
            .unwrap();
        assert_eq!(r.kind, ReflexKind::JointVelocityViolation);
        assert_eq!(r.joint, Some(4));
        let names = ["j1", "j2", "j3", "j4", "panda_joint5", "j6", "j7"];
        assert!(r
            .describe(&names)
            .starts_with("reflex: joint_velocity_violation panda_joint5 at 0.02 s"));
    }

    #[test]
    fn a_joint_faster_than_its_limit_at_the_end_of_a_step_is_a_reflex_though_its_mean_was_within() {
        // The bug: with 2 substeps a physics step, panda_joint7 under
        // bang-bang actions ended a step at 2.616 rad/s (limit 2.61) while
        // its position had moved at less than 2.61 rad/s on average over the
        // step, and no reflex stopped the arm.
        let mut m = monitor();
        let mut q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        let f = Vector3::zeros();
        let mut qd = [0.0; 7];
        assert_eq!(
            m.observe(&q, &qd, &Isometry3::identity(), &f, &[false; 7], 0.0),
            None
        );
        // 2.5 rad/s on average over 1/120 s, 2.62 rad/s at the end.
        q[6] = 2.5 / 120.0;
        qd[6] = 2.62;
        let r = m
            .observe(
                &q,
                &qd,
                &Isometry3::identity(),
                &f,
                &[false; 7],
                1.0 / 120.0,
            )
            .unwrap();
        assert_eq!(r.kind, ReflexKind::JointVelocityViolation);
        assert_eq!(r.joint, Some(6));
        assert_eq!(r.value, 2.62);
    }

    #[test]
    fn a_command_step_is_a_motion_generator_reflex() {
        let mut m = monitor();
        let mut c = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        assert_eq!(m.check_command(&c, 0.0), None);
        c[2] = 0.125; // one 60 Hz policy step at 120 Hz: 15 rad/s
        let r = m.check_command(&c, 0.01).unwrap();
        assert_eq!(
            r.kind,
            ReflexKind::JointMotionGeneratorVelocityLimitsViolation
        );
        assert_eq!(r.joint, Some(2));
    }

    #[test]
    fn a_push_on_the_hand_beyond_the_threshold_is_a_cartesian_reflex() {
        let mut m = monitor();
        let q = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        let small = Vector3::new(10.0, 0.0, -30.0);
        assert_eq!(
            m.observe(
                &q,
                &[0.0; 7],
                &Isometry3::identity(),
                &small,
                &[false; 7],
                0.0
            ),
            None
        );
        let big = Vector3::new(0.0, 0.0, -45.0);
        let r = m
            .observe(
                &q,
                &[0.0; 7],
                &Isometry3::identity(),
                &big,
                &[false; 7],
                0.0,
            )
            .unwrap();
        assert_eq!(r.kind, ReflexKind::CartesianReflex);
    }
}
