//! Sweeps (issue 21, phase 1): the compiled trajectory flown through aircraft that differ from the
//! planning model. Fidelity checks of the models against independent computations, determinism
//! across threads and shards, and the moderate-differences scenario on `peg_in_hole`.

use amc_runtime::base::math::Vec3;
use amc_runtime::base::model::{Integrator, Mission};
use amc_runtime::body::dynamics::GRAVITY;
use amc_runtime::sweep::draw::stream;
use amc_runtime::sweep::dryden::{
    DrydenGenerator, DrydenParameters, FOOT, KNOT, TurbulenceLevel, low_altitude, psd_longitudinal,
    psd_transverse,
};
use amc_runtime::sweep::{CompiledFlight, Requirement, Shard, Sweep, SweepSpec};
use amc_runtime::toppra::trajectory::SampledTrajectory;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

use crate::sim_missions::{artifacts, peg_in_hole};

/// The peg-in-hole mission's compiled flight.
fn peg_flight() -> (&'static amc_runtime::base::model::Mission, CompiledFlight) {
    let built = peg_in_hole();
    let (trajectory, _, outcome) = artifacts(built);
    (&built.lowered.mission, CompiledFlight::new(trajectory, Some(outcome)))
}

#[test]
fn with_every_difference_off_a_trial_flies_exactly_as_the_build_simulated() {
    let (mission, flight) = peg_flight();
    let (_, _, outcome) = artifacts(peg_in_hole());
    let spec = SweepSpec { trials: 3, ..SweepSpec::default() };
    let sweep = Sweep::new(mission, flight, spec).unwrap();
    let trial = sweep.fly(&sweep.draw(1)).unwrap();
    assert_eq!(trial.compensated.ee_errors, outcome.compensated_errors);
    let uncompensated = trial.uncompensated.as_ref().expect("an uncompensated flight");
    assert_eq!(uncompensated.ee_errors, outcome.uncompensated_errors);
    assert_eq!(trial.record.compensated.ee_error_max, outcome.compensated_error.max);
    assert!(trial.record.compensated.success, "{:?}", trial.record.compensated.failures);
    // Every trial is the same flight.
    let partial = sweep.run(Shard::ALL, &|_| {}).unwrap();
    assert!(partial.records.iter().all(|r| r.compensated == trial.record.compensated));
}

/// A control-space reference sampled at the mission's rate for `duration` s: `q0` with its height
/// offset by `z(t) = (position, velocity, acceleration)`.
fn vertical_reference(
    mission: &Mission,
    q0: &[f64],
    duration: f64,
    z: impl Fn(f64) -> (f64, f64, f64),
) -> CompiledFlight {
    let rate = mission.trajectory.sample_rate;
    let n = (duration * rate).round() as usize + 1;
    let mut reference = SampledTrajectory::default();
    for k in 0..n {
        let t = k as f64 / rate;
        let (p, v, a) = z(t);
        let mut q = q0.to_vec();
        q[2] += p;
        let mut qd = vec![0.0; q0.len()];
        let mut qdd = vec![0.0; q0.len()];
        qd[2] = v;
        qdd[2] = a;
        reference.t.push(t);
        reference.q.push(q);
        reference.qd.push(qd);
        reference.qdd.push(qdd);
    }
    CompiledFlight { reference, compensated_arm: None, sample_pairs: vec![0; n] }
}

/// Minimum-jerk rise of `height` over `[t0, t0 + duration]`: position, velocity, acceleration.
fn rise(height: f64, t0: f64, duration: f64, t: f64) -> (f64, f64, f64) {
    let s = ((t - t0) / duration).clamp(0.0, 1.0);
    let inside = t > t0 && t < t0 + duration;
    let p = height * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
    let v = height / duration * (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4));
    let a = height / (duration * duration) * (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3));
    if inside { (p, v, a) } else { (p, 0.0, 0.0) }
}

#[test]
fn a_heavier_body_hovers_low_by_the_offset_the_position_gain_predicts() {
    // The position loop is proportional-derivative with acceleration feed-forward and no integrator:
    // F = m_c·(a_d + g·e3 − K_p∘e_p − K_v∘e_v) with the controller's mass m_c. At rest (a_d = 0, e_v = 0)
    // the thrust carries the plant's weight m_p·g, so m_c·(g − k_z·e_z) = m_p·g and
    // e_z = −(m_p − m_c)·g / (m_c·k_z): below the reference, whatever the climb before.
    let (mission, _) = peg_flight();
    let q0 = mission.waypoints[0].config.clone();
    let flight = vertical_reference(mission, &q0, 9.0, |t| rise(0.3, 1.0, 2.0, t));
    let sweep = Sweep::new(mission, flight.clone(), SweepSpec::default()).unwrap();
    let mut draw = sweep.draw(0);
    let extra = 0.1 * mission.robot.uav.mass;
    draw.plant.body_mass += extra;
    let flown = sweep.fly(&draw).unwrap().compensated;
    let m_c = mission.robot.uav.mass
        + mission.robot.arm.as_ref().unwrap().links.iter().map(|l| l.mass).sum::<f64>();
    let k_z = mission.simulation.gains.position.z;
    let predicted = -extra * GRAVITY / (m_c * k_z);
    let last = flown.t.len() - 1;
    let offset = flown.body[last].translation.vector - Vec3::new(q0[0], q0[1], q0[2] + 0.3);
    assert!((offset.z - predicted).abs() < 1e-6, "offset {:.6} m, predicted {predicted:.6} m", offset.z);
    assert!(offset.xy().norm() < 1e-6, "sideways {:?}", offset.xy());
    assert!(predicted < -0.01, "a 10 % heavier body sinks measurably: {predicted}");
    // Before the climb it hovered at the same offset (the flight starts trimmed).
    assert!((flown.body[0].translation.vector.z - (q0[2] + predicted)).abs() < 1e-6);
}

#[test]
fn a_control_delay_gives_a_yaw_step_the_overshoot_of_an_independent_simulation() {
    // A plain multirotor (the mission's UAV without its arm) turns by 0.02 rad. About the vertical the
    // planning model's attitude law is `M_z = J_zz·(−k_R·sin(ψ − ψ_d) − k_Ω·ω_z)` (Lee et al.: e_R of a
    // pure yaw rotation is `sin Δψ` about z), evaluated at every dynamics step, and the body turns by
    // `J_zz·ψ̈ = M_z`; with the command delayed by D steps (the delay line starts full of the first
    // command) the independent simulation below integrates exactly that, piecewise constant per step,
    // by the mission's integrator: for this double integrator the midpoint rule is `ψ += h·ω + h²/2·α`,
    // `ω += h·α`, and the predicted midpoint rule takes the `α` of the position update from the step
    // before (the first step's own). The step is small enough for the rotors to give the yaw moment
    // unreduced.
    let (peg, _) = peg_flight();
    let mut mission = peg.clone();
    mission.robot.arm = None;
    mission.constraints.clear();
    assert_eq!(mission.simulation.integrator, Integrator::PredictedMidpoint, "the default");
    let q0 = mission.waypoints[0].config[..4].to_vec();
    let step = 0.02;
    let rate = mission.trajectory.sample_rate;
    let n = (2.0 * rate) as usize + 1;
    let mut reference = SampledTrajectory::default();
    for k in 0..n {
        let t = k as f64 / rate;
        let mut q = q0.clone();
        if t >= 0.5 - 1e-9 {
            q[3] += step;
        }
        reference.t.push(t);
        reference.q.push(q);
        reference.qd.push(vec![0.0; 4]);
        reference.qdd.push(vec![0.0; 4]);
    }
    let flight =
        CompiledFlight { reference: reference.clone(), compensated_arm: None, sample_pairs: vec![0; n] };
    let sweep = Sweep::new(&mission, flight, SweepSpec::default()).unwrap();
    let independent = |delay: usize| -> Vec<f64> {
        let gains = &mission.simulation.gains;
        let (k_r, k_w) = (gains.attitude.z, gains.angular_rate.z);
        let j_zz = mission.robot.uav.inertia[(2, 2)];
        let h = 1.0 / mission.simulation.dynamics_rate;
        let ticks = (mission.simulation.dynamics_rate / mission.simulation.controller_rate).round() as usize;
        let (mut psi, mut omega, mut psi_d) = (q0[3], 0.0, q0[3]);
        let (mut q, mut qd, mut qdd) = (vec![0.0; 4], vec![0.0; 4], vec![0.0; 4]);
        let mut commands: Vec<f64> = Vec::new();
        let mut yaws = Vec::new();
        let mut alpha_before: Option<f64> = None;
        let last = reference.t[n - 1];
        for j in 0.. {
            let t = reference.t[0] + j as f64 * h;
            if j % ticks == 0 {
                reference.evaluate_into(t, &mut q, &mut qd, &mut qdd);
                psi_d = q[3];
                yaws.push(psi);
            }
            if t >= last - 1e-9 {
                break;
            }
            commands.push(j_zz * (-k_r * (psi - psi_d).sin() - k_w * omega));
            let alpha = commands[j.saturating_sub(delay)] / j_zz;
            let alpha_position = match mission.simulation.integrator {
                Integrator::PredictedMidpoint => alpha_before.unwrap_or(alpha),
                Integrator::Midpoint | Integrator::Rk4 => alpha,
            };
            psi += omega * h + 0.5 * alpha_position * h * h;
            omega += alpha * h;
            alpha_before = Some(alpha);
        }
        yaws
    };
    let target = q0[3] + step;
    let overshoot = |yaws: &[f64]| yaws.iter().fold(f64::MIN, |a, &b| a.max(b)) - target;
    let mut overshoots = Vec::new();
    for delay in [0, 40] {
        let mut draw = sweep.draw(0);
        draw.delay_steps = delay;
        let flown = sweep.fly(&draw).unwrap().compensated;
        let yaws: Vec<f64> = flown.body.iter().map(|b| b.rotation.euler_angles().2).collect();
        let expected = independent(delay);
        assert_eq!(yaws.len(), expected.len());
        let worst = yaws.iter().zip(&expected).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "delay {delay}: the flight departs from the independent one by {worst:e} rad");
        let (got, want) = (overshoot(&yaws), overshoot(&expected));
        assert!((got - want).abs() < 1e-9, "delay {delay}: overshoot {got} vs {want}");
        overshoots.push(got / step);
    }
    // The yaw loop (ζ ≈ 0.9) barely overshoots; 40 ms of delay eat most of its phase margin.
    assert!(overshoots[0] < 0.05 && overshoots[1] > overshoots[0] + 0.05, "overshoots {overshoots:?}");
}

/// Welch's estimate of the one-sided PSD ((m/s)²/(rad/s)) of `x` sampled every `h` s: Hann-windowed
/// segments of `len` samples overlapping by half, `P(ω_k) = 2h·|X_k|² / (2π·Σw²)` averaged.
fn welch(x: &[f64], h: f64, len: usize) -> Vec<f64> {
    let fft = FftPlanner::new().plan_fft_forward(len);
    let window: Vec<f64> =
        (0..len).map(|i| 0.5 * (1.0 - (std::f64::consts::TAU * i as f64 / len as f64).cos())).collect();
    let energy: f64 = window.iter().map(|w| w * w).sum();
    let mut sum = vec![0.0; len / 2];
    let mut segments = 0;
    let mut buffer = vec![Complex::new(0.0, 0.0); len];
    let mut start = 0;
    while start + len <= x.len() {
        for (b, (v, w)) in buffer.iter_mut().zip(x[start..start + len].iter().zip(&window)) {
            *b = Complex::new(v * w, 0.0);
        }
        fft.process(&mut buffer);
        for (s, b) in sum.iter_mut().zip(&buffer) {
            *s += b.norm_sqr();
        }
        segments += 1;
        start += len / 2;
    }
    sum.iter().map(|s| 2.0 * h * s / (segments as f64 * energy * std::f64::consts::TAU)).collect()
}

#[test]
fn dryden_turbulence_has_the_model_spectrum() {
    // σ (1, 0.8, 0.5) m/s, L (4, 4, 2) m passing at 2 m/s: τ = L/V = 2, 2, 1 s. Drawn at 50 Hz for
    // 2²¹ samples (11.6 h), the PSD estimated by Welch (4096-sample Hann segments, half overlapping:
    // 1023 segments) is compared with the model in six bands between 0.05 Hz and 5 Hz (a tenth of the
    // sampling rate, where aliasing adds at most (5/45)² ≈ 1.2 %). Each band holds at least 8 bins, so
    // its estimate's relative standard deviation is about 1/√(1023·8·1.5) ≈ 0.9 %: the tolerance of
    // 5 % is the aliasing plus over four standard deviations. A least-squares fit of the log spectrum
    // then recovers the scale length within 5 % and the intensity within 3 %.
    let params = DrydenParameters { sigma: Vec3::new(1.0, 0.8, 0.5), scale_length: Vec3::new(4.0, 4.0, 2.0) };
    let (airspeed, h, len) = (2.0, 0.02, 4096);
    let n = 1 << 21;
    let mut rng = stream(11, 0, "dryden psd test");
    let mut gust = DrydenGenerator::new(&params, airspeed, h, &mut rng).unwrap();
    let mut series = [Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n)];
    for _ in 0..n {
        let g = gust.gust();
        for (s, v) in series.iter_mut().zip(g.iter()) {
            s.push(*v);
        }
        gust.advance(&mut rng);
    }
    let omega = |k: usize| std::f64::consts::TAU * k as f64 / (len as f64 * h);
    let edges = [4, 12, 24, 48, 96, 192, 410];
    for (axis, x) in series.iter().enumerate() {
        let (sigma, length) = (params.sigma[axis], params.scale_length[axis]);
        let model = |s: f64, l: f64, w: f64| {
            if axis == 0 { psd_longitudinal(s, l, airspeed, w) } else { psd_transverse(s, l, airspeed, w) }
        };
        let estimate = welch(x, h, len);
        for band in edges.windows(2) {
            let got: f64 = (band[0]..band[1]).map(|k| estimate[k]).sum();
            let want: f64 = (band[0]..band[1]).map(|k| model(sigma, length, omega(k))).sum();
            assert!((got / want - 1.0).abs() < 0.05, "axis {axis} bins {band:?}: {got} vs {want}");
        }
        // Fit L on a fine grid; σ² for each L is the mean log ratio.
        let bins: Vec<usize> = (edges[0]..edges[6]).collect();
        let fit = |l: f64| {
            let logs: Vec<f64> = bins.iter().map(|&k| (estimate[k] / model(1.0, l, omega(k))).ln()).collect();
            let mean = logs.iter().sum::<f64>() / logs.len() as f64;
            (logs.iter().map(|v| (v - mean).powi(2)).sum::<f64>(), mean.exp().sqrt())
        };
        let (best_l, best_sigma) = (0..2000)
            .map(|i| length * (0.5 + i as f64 / 1000.0))
            .map(|l| (l, fit(l)))
            .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
            .map(|(l, (_, s))| (l, s))
            .unwrap();
        assert!((best_l / length - 1.0).abs() < 0.05, "axis {axis}: fitted L {best_l} for {length}");
        assert!((best_sigma / sigma - 1.0).abs() < 0.03, "axis {axis}: fitted σ {best_sigma} for {sigma}");
    }
}

#[test]
fn dryden_light_turbulence_has_the_standard_intensity() {
    // MIL-F-8785C at low altitude: W₂₀ = 15 kt for light turbulence, σ_w = 0.1·W₂₀,
    // σ_u = σ_v = σ_w/(0.177 + 0.000823·h)^0.4, L_w = h, L_u = L_v = h/(0.177 + 0.000823·h)^1.2 (h in
    // ft); a multirotor at 1.2 m is below the model's 10 ft and gets its values at 10 ft.
    let p = low_altitude(TurbulenceLevel::Light.wind_at_20ft(), 1.2);
    let base: f64 = 0.177 + 0.000823 * 10.0;
    let sigma_w = 0.1 * 15.0 * KNOT;
    let expected_sigma = Vec3::new(sigma_w / base.powf(0.4), sigma_w / base.powf(0.4), sigma_w);
    let expected_length = Vec3::new(10.0 / base.powf(1.2), 10.0 / base.powf(1.2), 10.0) * FOOT;
    assert!((p.sigma - expected_sigma).norm() < 1e-12 && (p.scale_length - expected_length).norm() < 1e-9);
    assert!((p.sigma.x - 1.515).abs() < 1e-3 && (p.scale_length.x - 23.06).abs() < 1e-2, "{p:?}");
    // A long draw (2·10⁶ samples every 50 ms: 1.2·10⁵ s, 4300 τ_u at 1 m/s) has these intensities: the
    // standard deviation of σ's estimate is about √(τ/T) ≈ 1.5 %, the tolerance 5 %.
    let mut rng = stream(5, 0, "dryden intensity test");
    let mut gust = DrydenGenerator::new(&p, 1.0, 0.05, &mut rng).unwrap();
    let n = 2_000_000;
    let mut sum2 = Vec3::zeros();
    for _ in 0..n {
        let g = gust.gust();
        sum2 += g.component_mul(&g);
        gust.advance(&mut rng);
    }
    let measured = (sum2 / n as f64).map(f64::sqrt);
    for axis in 0..3 {
        assert!(
            (measured[axis] / p.sigma[axis] - 1.0).abs() < 0.05,
            "axis {axis}: {measured:?} vs {:?}",
            p.sigma
        );
    }
}

fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

#[test]
fn a_sweep_gives_the_same_records_on_one_or_two_threads_alone_or_in_shards() {
    let (mission, flight) = peg_flight();
    let spec = SweepSpec { trials: 6, seed: 42, ..SweepSpec::moderate() };
    let sweep = Sweep::new(mission, flight, spec).unwrap();
    let one = on_threads(1, || sweep.run(Shard::ALL, &|_| {}).unwrap());
    let two = on_threads(2, || sweep.run(Shard::ALL, &|_| {}).unwrap());
    assert_eq!(one, two);
    let shards: Vec<_> =
        (0..3).map(|i| on_threads(2, || sweep.run(Shard::new(i, 3).unwrap(), &|_| {}).unwrap())).collect();
    assert!(shards.iter().all(|s| !s.is_complete()));
    assert!(shards[1].records.iter().all(|r| r.trial % 3 == 1));
    let merged =
        amc_runtime::sweep::SweepPartial::merge(&[shards[2].clone(), shards[0].clone(), shards[1].clone()])
            .unwrap();
    assert_eq!(merged, one);
    let json = |p: &amc_runtime::sweep::SweepPartial| serde_json::to_string(&p.report(3)).unwrap();
    assert_eq!(json(&merged), json(&one));
    // Trial K alone is trial K of the run; the trials differ from each other.
    assert_eq!(sweep.trial(4).unwrap(), one.records[4]);
    assert_ne!(one.records[0].compensated.ee_error_max, one.records[1].compensated.ee_error_max);
}

#[test]
fn each_difference_changes_the_flight_and_the_default_rate_loop_is_the_planning_law() {
    use amc_runtime::sweep::spec::{RateLoopSpec, ServoSpec};
    use amc_runtime::sweep::{Dispersion, Param, Spread};
    let (mission, flight) = peg_flight();
    let nominal = Sweep::new(mission, flight.clone(), SweepSpec::default()).unwrap().trial(0).unwrap();
    let error = |spec: SweepSpec| {
        let sweep =
            Sweep::new(mission, flight.clone(), SweepSpec { trials: 1, settle: 0.0, ..spec }).unwrap();
        sweep.trial(0).unwrap().compensated.ee_error_max
    };
    let base = nominal.compensated.ee_error_max;
    let relative = Dispersion::Relative(Spread::Uniform { half_width: 0.2 });
    let absolute = |w| Dispersion::Absolute(Spread::Uniform { half_width: w });
    let mut cases: Vec<(&str, SweepSpec)> = Vec::new();
    let mut s = SweepSpec::default();
    s.plant.body_inertia = [relative; 3];
    cases.push(("inertia", s));
    let mut s = SweepSpec::default();
    s.plant.link_mass = relative;
    cases.push(("link mass", s));
    let mut s = SweepSpec::default();
    s.plant.mount_offset = [absolute(0.01); 3];
    cases.push(("mount", s));
    let mut s = SweepSpec::default();
    s.plant.thrust_coefficient = relative;
    cases.push(("thrust coefficient", s));
    let mut s = SweepSpec::default();
    s.plant.moment_coefficient = relative;
    cases.push(("moment coefficient", s));
    let mut s = SweepSpec::default();
    s.plant.motor_time_constant = Some(Param::fixed(0.03));
    cases.push(("motor lag", s));
    // A cap just below the hover thrust: the aircraft cannot hold its height.
    let rotors = &mission.robot.uav.rotors;
    let weight = GRAVITY
        * (mission.robot.uav.mass
            + mission.robot.arm.as_ref().unwrap().links.iter().map(|l| l.mass).sum::<f64>());
    let mut s = SweepSpec::default();
    s.control.thrust_limit = Some(0.999 * weight / (rotors.max_thrust * rotors.config.rotor_count() as f64));
    cases.push(("thrust limit", s));
    let mut s = SweepSpec::default();
    s.control.rate_loop =
        Some(RateLoopSpec { rate_i: Vec3::new(20.0, 20.0, 10.0), ..RateLoopSpec::default() });
    cases.push(("rate integral", s));
    let mut s = SweepSpec::default();
    s.estimation.position_noise = 0.002;
    cases.push(("position noise", s));
    let mut s = SweepSpec::default();
    s.estimation.attitude_bias = [absolute(0.02); 3];
    cases.push(("attitude bias", s));
    cases.push(("servos", SweepSpec { servos: Some(ServoSpec::default()), ..SweepSpec::default() }));
    for (name, spec) in cases {
        let e = error(spec);
        assert!((e - base).abs() > 1e-6, "{name}: {e} vs nominal {base}");
    }
    // The rate loop with the mission's gains and no I or D is the geometric law in cascade form.
    let mut s = SweepSpec::default();
    s.control.rate_loop = Some(RateLoopSpec::default());
    let cascade = error(s);
    assert!((cascade - base).abs() < 1e-9, "cascade {cascade} vs {base}");
    // A pure thrust limit above what the flight needs changes nothing.
    let mut s = SweepSpec::default();
    s.control.thrust_limit = Some(1.0);
    assert_eq!(error(s), base);
}

#[test]
fn moderate_differences_on_peg_in_hole() {
    // Issue 21's moderate scenario, untuned (SweepSpec::moderate: mass ±5 %, centre of mass ±1 cm,
    // light turbulence, 10 ms delay, XM430-W350R servos), 40 trials. The figures are reported, not
    // asserted; what is asserted is what holds whatever the draws: both arm trajectories are flown in
    // every trial through the same aircraft, and compensating for the tilt puts the end effector nearer
    // the plan.
    let (mission, flight) = peg_flight();
    let spec = SweepSpec { trials: 40, seed: 1, ..SweepSpec::moderate() };
    let sweep = Sweep::new(mission, flight, spec).unwrap();
    let partial = sweep.run(Shard::ALL, &|_| {}).unwrap();
    assert!(partial.is_complete());
    let report = partial.report(5);
    let (c, u) = (&report.compensated, report.uncompensated.as_ref().unwrap());
    eprintln!(
        "moderate, {} trials: compensated {}/{} ({:.0} %, CI95 {:.2}–{:.2}), ee p50 {:.1} mm p95 {:.1} mm; \
         uncompensated {}/{} ({:.0} %, CI95 {:.2}–{:.2}), ee p50 {:.1} mm p95 {:.1} mm",
        report.trials,
        c.successes,
        c.trials,
        100.0 * c.success_rate,
        c.success_ci95[0],
        c.success_ci95[1],
        1e3 * c.ee_error_m.unwrap().p50,
        1e3 * c.ee_error_m.unwrap().p95,
        u.successes,
        u.trials,
        100.0 * u.success_rate,
        u.success_ci95[0],
        u.success_ci95[1],
        1e3 * u.ee_error_m.unwrap().p50,
        1e3 * u.ee_error_m.unwrap().p95,
    );
    eprintln!("compensated failures {:?}\nuncompensated failures {:?}", c.failures, u.failures);
    assert_eq!((c.trials, u.trials), (40, 40));
    assert!(c.ee_error_m.unwrap().p50 < u.ee_error_m.unwrap().p50);
    assert!(c.ee_error_span_m.unwrap().p50 < u.ee_error_span_m.unwrap().p50);
    // Every failure names an item of this mission, on one of its waypoint pairs.
    for f in c.failures.iter().chain(&u.failures) {
        match f.requirement {
            Requirement::Obstacle(o) => assert!(o.0 < mission.world.obstacles.len()),
            Requirement::Constraint(k) => assert!(k.0 < mission.constraints.len()),
            Requirement::JointLimit(j) => assert!(j < mission.robot.arm_dof()),
            Requirement::SelfCollision | Requirement::WorldBounds | Requirement::Airborne => {}
        }
        assert!(f.by_pair.iter().all(|(pair, _)| pair + 1 < mission.waypoints.len()));
    }
}

/// The servos' lag compensated (issue 22): peg_in_hole flown through XM430-W350R servos (45 ms lag,
/// 0.088° deadband) and nothing else, its goals led by the lag (`servos.feedforward`, the default) or
/// as commanded. The lead takes the flown end effector back towards the build's own flight (0.51 mm);
/// without it the arm trails its command by `τ·q̇` and the end effector strays several times further.
#[test]
fn leading_the_servos_by_their_lag_keeps_the_flown_end_effector_on_the_plan() {
    use amc_runtime::sweep::spec::ServoSpec;
    let (mission, flight) = peg_flight();
    let error = |servos: ServoSpec| {
        let spec = SweepSpec { trials: 1, settle: 0.0, servos: Some(servos), ..SweepSpec::default() };
        Sweep::new(mission, flight.clone(), spec).unwrap().trial(0).unwrap().compensated.ee_error_max
    };
    let led = error(ServoSpec::default());
    let lagging = error(ServoSpec { feedforward: 0.0, ..ServoSpec::default() });
    let (_, _, outcome) = artifacts(peg_in_hole());
    let build = outcome.compensated_error.max;
    eprintln!(
        "peg_in_hole through XM430 servos: led {:.2} mm, as commanded {:.2} mm (the build's flight {:.2} mm)",
        1e3 * led,
        1e3 * lagging,
        1e3 * build
    );
    assert!(led < 0.5 * lagging, "led {led} m, lagging {lagging} m");
    assert!(led < 2e-3, "led {led} m");
}
