//! [`RateLimiter`]: one joint's position command filtered to its velocity,
//! acceleration and jerk limits at the physics rate, in the manner of
//! libfranka's `limitRate` (jerk first, then acceleration, then velocity,
//! each limit less libfranka's safety margin).
//!
//! Unlike `limitRate`, which filters a 1 kHz stream that is already smooth,
//! this one takes the 60 Hz target of a joint-position interface and holds
//! it between commands, so it also bounds the speed toward the target by the
//! speed from which the joint can still stop there at the acceleration
//! limit: the filtered command reaches a held target without overshoot.

use super::limits::{JointMotionLimits, RateLimitMargin};

/// Share of the acceleration limit the stop at a held target is planned with.
const BRAKING_SHARE: f64 = 0.9;

/// The filter's state: the last commanded position, velocity and
/// acceleration of one joint (rad, rad/s, rad/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RateLimiter {
    /// Safe velocity limit, rad/s.
    max_velocity: f64,
    /// Safe acceleration limit, rad/s².
    max_acceleration: f64,
    /// Safe jerk limit, rad/s³.
    max_jerk: f64,
    /// The joint's range, rad.
    range: [f64; 2],
    /// Last commanded position, rad.
    position: f64,
    /// Last commanded velocity, rad/s.
    velocity: f64,
    /// Last commanded acceleration, rad/s².
    acceleration: f64,
}

impl RateLimiter {
    /// A filter for a joint with `limits`, each reduced by `margin`, the
    /// velocity and acceleration limits then scaled by `share` (≤ 1), at rest at 0 rad.
    pub fn new(limits: &JointMotionLimits, margin: &RateLimitMargin, share: f64) -> Self {
        Self {
            max_velocity: share * margin.apply(limits.velocity),
            max_acceleration: share * margin.apply(limits.acceleration),
            max_jerk: margin.apply(limits.jerk),
            range: limits.position,
            ..Self::default()
        }
    }

    /// Starts at rest at `position` (rad).
    pub fn reset(&mut self, position: f64) {
        self.position = position;
        self.velocity = 0.0;
        self.acceleration = 0.0;
    }

    /// The last commanded position, rad.
    pub fn position(&self) -> f64 {
        self.position
    }

    /// The last commanded velocity, rad/s.
    pub fn velocity(&self) -> f64 {
        self.velocity
    }

    /// The last commanded acceleration, rad/s².
    pub fn acceleration(&self) -> f64 {
        self.acceleration
    }

    /// Advances the command by `dt` (s) toward `target` (rad) and returns the
    /// new commanded position. The commanded velocity, acceleration and jerk
    /// (finite differences at `dt`) stay within the safe limits.
    pub fn step(&mut self, target: f64, dt: f64) -> f64 {
        let error = target - self.position;
        // The speed from which a constant deceleration `a`, applied in steps of
        // `dt`, stops exactly at the target: v_k = a·dt·k covers a·dt²·k(k+1)/2.
        // Planned at 90 % of the limit, so the filter can always follow it.
        let a = BRAKING_SHARE * self.max_acceleration;
        let half = 0.5 * a * dt;
        let stopping = -half + (half * half + 2.0 * a * error.abs()).sqrt();
        let desired = error.signum() * (error.abs() / dt).min(stopping).min(self.max_velocity);
        let jerk = ((desired - self.velocity) / dt - self.acceleration) / dt;
        let acceleration = (self.acceleration + jerk.clamp(-self.max_jerk, self.max_jerk) * dt)
            .clamp(-self.max_acceleration, self.max_acceleration);
        let velocity =
            (self.velocity + acceleration * dt).clamp(-self.max_velocity, self.max_velocity);
        let mut velocity = velocity;
        // Land on a held target rather than cross it, where that needs no
        // more than the acceleration limit (a target that jumps behind a
        // moving command is crossed and come back to).
        if error != 0.0
            && (error - velocity * dt) * error < 0.0
            && (error / dt - self.velocity).abs() <= self.max_acceleration * dt
        {
            velocity = error / dt;
        }
        // Never past the joint's range (the braking plan's rounding would
        // overshoot a target on the limit by micro-radians).
        let [lo, hi] = self.range;
        let next = self.position + velocity * dt;
        if next > hi || next < lo {
            velocity = (next.clamp(lo, hi) - self.position) / dt;
        }
        self.acceleration = (velocity - self.velocity) / dt;
        self.velocity = velocity;
        self.position += velocity * dt;
        self.position
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1.0 / 120.0;

    fn j2() -> JointMotionLimits {
        JointMotionLimits {
            position: [-1.7628, 1.7628],
            velocity: 2.175,
            acceleration: 7.5,
            jerk: 3750.0,
            torque: 87.0,
            torque_rate: 1000.0,
        }
    }

    const MARGIN: RateLimitMargin = RateLimitMargin {
        absolute: 1e-3,
        relative: 3e-3,
    };

    /// Positions of the filter's output for a target sequence, one per step.
    fn run(targets: impl IntoIterator<Item = f64>) -> Vec<f64> {
        let mut f = RateLimiter::new(&j2(), &MARGIN, 1.0);
        f.reset(0.0);
        let mut out = vec![0.0];
        out.extend(targets.into_iter().map(|t| f.step(t, DT)));
        out
    }

    fn derivatives(q: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let d = |x: &[f64]| -> Vec<f64> { x.windows(2).map(|w| (w[1] - w[0]) / DT).collect() };
        let v = d(q);
        let mut v0 = vec![0.0];
        v0.extend(&v);
        let a = d(&v0);
        let mut a0 = vec![0.0];
        a0.extend(&a);
        let j = d(&a0);
        (v, a, j)
    }

    #[test]
    fn a_step_target_is_reached_within_every_limit_and_without_overshoot() {
        let q = run(std::iter::repeat_n(1.0, 240));
        let (v, a, j) = derivatives(&q);
        let l = j2();
        assert!(v.iter().all(|x| x.abs() <= l.velocity), "velocity");
        assert!(
            a.iter().all(|x| x.abs() <= l.acceleration + 1e-9),
            "acceleration"
        );
        assert!(j.iter().all(|x| x.abs() <= l.jerk), "jerk");
        assert!(
            q.iter().all(|&x| x <= 1.0 + 1e-9),
            "overshoot: {:?}",
            q.iter().cloned().fold(0.0, f64::max)
        );
        assert!(
            (q.last().unwrap() - 1.0).abs() < 1e-6,
            "reached: {}",
            q.last().unwrap()
        );
    }

    #[test]
    fn random_targets_never_break_a_limit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let targets: Vec<f64> = (0..2000)
            .map(|k| {
                if k % 2 == 0 {
                    rng.random_range(-1.7..1.7)
                } else {
                    f64::NAN
                }
            })
            .collect();
        // Hold each target for two physics steps, as a 60 Hz command at 120 Hz.
        let held: Vec<f64> = targets.chunks(2).flat_map(|c| [c[0], c[0]]).collect();
        let q = run(held);
        let (v, a, j) = derivatives(&q);
        let l = j2();
        let peak = |x: &[f64]| x.iter().fold(0.0_f64, |m, y| m.max(y.abs()));
        assert!(peak(&v) <= l.velocity, "{}", peak(&v));
        assert!(peak(&a) <= l.acceleration, "{}", peak(&a));
        assert!(peak(&j) <= l.jerk, "{}", peak(&j));
    }

    #[test]
    fn a_held_position_stays_put() {
        let q = run(std::iter::repeat_n(0.0, 10));
        assert!(q.iter().all(|&x| x == 0.0));
    }
}
