//! The arm's joints as position-controlled servos (the paper's arm: Dynamixel XM430-W350R), between the
//! commanded joint trajectory and the simulator's joint control.
//!
//! The planning model's joints follow their reference by computed torque (the simulator's joint
//! servos, `sim`). A real position servo is slower: it receives goal positions and moves its horn
//! with its own position loop, within its speed and acceleration. Per joint, at every dynamics step
//! of length `h` (s), from the servo's state `(s, ṡ)` (its horn's reference position and velocity) and
//! the commanded position and velocity `q_c`, `q̇_c`:
//! - the goal, led by a share `f` of the lag (`servos.feedforward`): `g = q_c + f·τ·q̇_c`. With
//!   `f = 1` this is the lag compensated: on a ramp the first-order loop below settles at
//!   `s = g − d − τ·q̇_c = q_c − d`, the commanded position less the deadband, instead of `τ·q̇_c`
//!   behind it (it equals a velocity feed-forward `v_d = e_d/τ + f·q̇_c`, the Dynamixel's
//!   "Feedforward 1st Gain", which ships at 0: `f = 0`);
//! - error `e = g − s`; within the deadband `|e| ≤ d` the servo does not drive (`v_d = 0`),
//!   outside it drives the error beyond the deadband, `e_d = e − d·sign(e)`;
//! - first-order tracking: `v_d = e_d / max(τ, h)` (τ the tracking lag, s: a proportional position
//!   loop on a voltage-driven motor, [`crate::sweep::spec::XM430_LAG`]), limited to the velocity
//!   limit `v_max` (the no-load speed) and to the braking speed `√(2·a_max·|e_d|)` from which the
//!   servo can still stop at the goal (the deceleration ramp of a trapezoidal profile, as the
//!   Dynamixel's velocity-based profile plans it);
//! - acceleration `a = (v_d − ṡ)/h` clamped to `±a_max`; `ṡ ← ṡ + a·h`, `s ← s + ṡ·h`
//!   (semi-implicit Euler).
//!
//! Step and ramp responses (the unit tests check both): a step of `Δ` small enough that neither
//! limit binds is the first-order lag, `s(t) = Δ·(1 − e^{−t/τ})` (63 % of the step at `t = τ`); a ramp of
//! speed `v` is followed `d + v·τ` behind without the lead and `d` behind with it.
//!
//! The horn's `(s, ṡ, a)` is then the reference the simulator's joint control tracks (with the arm's
//! dynamics on the body: the torques the servos need act on the UAV). The servo starts at rest on the
//! first goal.
//!
//! Parameters against the ROBOTIS e-manual (XM430-W350, specifications and control table,
//! <https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/>): position resolution 4096 pulses/rev
//! (0.088°, the default deadband: the servo cannot resolve less); no-load speed 46 rev/min at 12 V
//! (4.82 rad/s, the default velocity limit in the stdlib arm); stall torque 4.1 N·m at 12 V (the
//! stdlib arm's joint torque limit); Position P gain 800, I 0, D 0 (factory), whence the tracking lag;
//! Feedforward 1st and 2nd gains 0 (factory); Profile Acceleration in units of 214.577 rev/min² (the
//! acceleration limit, here the joint's). Not modelled: the gearhead's backlash, the current limit's
//! effect on speed under load, the time-based profile.

use super::draw::ServoParams;
use crate::stages::sim::{ArmFeed, SimError, TrajectoryFeed};

/// One joint's servo state.
#[derive(Debug, Clone, Copy, Default)]
struct Horn {
    position: f64,
    velocity: f64,
    acceleration: f64,
}

/// The commanded arm trajectory through the joints' servos, as the arm reference of a flight.
pub(crate) struct ServoFeed<'a> {
    command: TrajectoryFeed<'a>,
    params: &'a [ServoParams],
    horns: Vec<Horn>,
    goal: Vec<f64>,
    goal_qd: Vec<f64>,
    goal_qdd: Vec<f64>,
    last_t: Option<f64>,
}

impl<'a> ServoFeed<'a> {
    pub(crate) fn new(command: TrajectoryFeed<'a>, params: &'a [ServoParams]) -> Self {
        let m = params.len();
        ServoFeed {
            command,
            params,
            horns: vec![Horn::default(); m],
            goal: vec![0.0; m],
            goal_qd: vec![0.0; m],
            goal_qdd: vec![0.0; m],
            last_t: None,
        }
    }
}

/// One servo step of `h` seconds toward the command `q_c` moving at `q̇_c` (see the module docs: the
/// goal is `q_c + f·τ·q̇_c`).
fn servo_step(horn: &mut Horn, p: &ServoParams, command: f64, command_velocity: f64, h: f64) {
    let goal = command + p.feedforward * p.lag * command_velocity;
    let e = goal - horn.position;
    let driven = if e.abs() <= p.deadband { 0.0 } else { e - p.deadband.copysign(e) };
    let braking = (2.0 * p.acceleration_limit * driven.abs()).sqrt();
    let v_d = (driven / p.lag.max(h)).clamp(-p.velocity_limit.min(braking), p.velocity_limit.min(braking));
    let a = ((v_d - horn.velocity) / h).clamp(-p.acceleration_limit, p.acceleration_limit);
    horn.velocity += a * h;
    horn.position += horn.velocity * h;
    horn.acceleration = a;
}

impl ArmFeed for ServoFeed<'_> {
    fn evaluate(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) -> Result<(), SimError> {
        self.command.evaluate(t, &mut self.goal, &mut self.goal_qd, &mut self.goal_qdd)?;
        match self.last_t {
            None => {
                for (horn, &goal) in self.horns.iter_mut().zip(&self.goal) {
                    *horn = Horn { position: goal, velocity: 0.0, acceleration: 0.0 };
                }
            }
            Some(t_last) if t > t_last => {
                let h = t - t_last;
                let commands = self.goal.iter().zip(&self.goal_qd);
                for ((horn, p), (&goal, &goal_qd)) in self.horns.iter_mut().zip(self.params).zip(commands) {
                    servo_step(horn, p, goal, goal_qd, h);
                }
            }
            Some(_) => {}
        }
        self.last_t = Some(t);
        for (j, horn) in self.horns.iter().enumerate() {
            q[j] = horn.position;
            qd[j] = horn.velocity;
            qdd[j] = horn.acceleration;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> ServoParams {
        ServoParams {
            velocity_limit: 4.8,
            acceleration_limit: 10.0,
            lag: 0.045,
            deadband: 0.0015,
            feedforward: 0.0,
        }
    }

    /// The XM430-W350R as the sweep's default models it (`ServoSpec::default`, the stdlib arm's limits).
    fn xm430() -> ServoParams {
        use crate::sweep::spec::{XM430_LAG, XM430_NO_LOAD_SPEED, XM430_RESOLUTION};
        ServoParams {
            velocity_limit: XM430_NO_LOAD_SPEED,
            acceleration_limit: 600f64.to_radians(),
            lag: XM430_LAG,
            deadband: XM430_RESOLUTION,
            feedforward: 1.0,
        }
    }

    #[test]
    fn a_small_step_is_the_documented_first_order_lag() {
        // Neither limit binds for a 0.5° step when the acceleration limit is high: s(t) = Δ·(1 − e^{−t/τ}).
        let p = ServoParams { acceleration_limit: 1e6, deadband: 0.0, ..xm430() };
        let (h, step) = (1e-4, 0.5f64.to_radians());
        let mut horn = Horn::default();
        let steps = (p.lag / h).round() as usize;
        for _ in 0..steps {
            servo_step(&mut horn, &p, step, 0.0, h);
        }
        let expected = step * (1.0 - (-1.0f64).exp());
        assert!((horn.position - expected).abs() < 0.01 * step, "{} vs {expected}", horn.position);
        // With the XM430's acceleration limit (600°/s²) the same step takes longer: it is rate-limited.
        let mut limited = Horn::default();
        for _ in 0..steps {
            servo_step(&mut limited, &xm430(), step, 0.0, h);
        }
        assert!(limited.position < horn.position);
    }

    #[test]
    fn the_lead_removes_the_lag_on_a_ramp_down_to_the_deadband() {
        let h = 1e-3;
        let speed = 0.5;
        let run = |p: &ServoParams| {
            let mut horn = Horn::default();
            for k in 1..=4000 {
                servo_step(&mut horn, p, speed * k as f64 * h, speed, h);
            }
            speed * 4.0 - horn.position
        };
        let p = xm430();
        let (led, lagging) = (run(&p), run(&ServoParams { feedforward: 0.0, ..p }));
        // Without the lead: d + v·τ behind (22.6 mm at 0.55 m for 0.5 rad/s); with it: the deadband only.
        assert!((lagging - (p.deadband + speed * p.lag)).abs() < speed * h, "lagging {lagging}");
        assert!((led - p.deadband).abs() < speed * h, "led {led}");
    }

    #[test]
    fn a_ramp_is_followed_with_the_lag_times_the_speed_behind() {
        let (p, h) = (params(), 1e-3);
        let mut horn = Horn::default();
        let speed = 0.5;
        for k in 1..=4000 {
            servo_step(&mut horn, &p, speed * k as f64 * h, 0.0, h);
        }
        // Steady state of ṡ = (q_c − d − s)/τ on a ramp: s = q_c − d − speed·τ (Euler: τ + h/2 … within h).
        let error = speed * 4.0 - horn.position;
        assert!((error - (p.deadband + speed * p.lag)).abs() < speed * h, "error {error}");
        assert!((horn.velocity - speed).abs() < 1e-9);
    }

    #[test]
    fn speed_and_acceleration_stay_within_their_limits_and_small_errors_are_not_driven() {
        let (p, h) = (params(), 1e-3);
        let mut horn = Horn::default();
        let mut peak_v: f64 = 0.0;
        // 3 rad: long enough to reach full speed (accelerating and braking take 2·v²/2a = 2.3 rad).
        for _ in 0..3000 {
            let before = horn.velocity;
            servo_step(&mut horn, &p, 3.0, 0.0, h);
            peak_v = peak_v.max(horn.velocity.abs());
            assert!(((horn.velocity - before) / h).abs() <= p.acceleration_limit * (1.0 + 1e-12));
        }
        assert!(peak_v <= p.velocity_limit && peak_v > 0.99 * p.velocity_limit);
        // It ends within the deadband of the goal, and a goal within the deadband does not move it.
        assert!((3.0 - horn.position).abs() <= p.deadband + 1e-6, "{}", horn.position);
        let mut still = Horn::default();
        for _ in 0..100 {
            servo_step(&mut still, &p, 0.9 * p.deadband, 0.0, h);
        }
        assert_eq!(still.position, 0.0);
    }
}
