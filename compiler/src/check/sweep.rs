//! Lowering of a mission's `sweep { … }` section (issue 21) into the runtime's
//! [`SweepSpec`](amc_runtime::sweep::SweepSpec) and the requirements on the sweep itself
//! ([`SweepRequirements`]). Every field has a unit, a range and a default (`docs/language.md`,
//! "`sweep`"); a spread is written `5 %` (uniform within ±5 %), `uniform { half_width: 5 % }` or
//! `normal { sigma: 2 % }`, relative for masses, inertias and coefficients, absolute (in the field's
//! unit) for offsets and biases.

use amc_grammar::ast::{self, Value};
use amc_runtime::base::model::Section;
use amc_runtime::sweep::dryden::TurbulenceLevel;
use amc_runtime::sweep::spec::{
    ControlSpec, EstimationSpec, NORMAL_TRUNCATION, TurbulenceIntensity, TurbulenceSpec, WindSpec,
};
use amc_runtime::sweep::{Dispersion, Param, Spread, SweepRequirements, SweepSpec};

use super::Checker;
use super::read::{Dims, fmt_si};
use super::schema::{Entries, Spec, opt, sec};
use super::units::Dim;
use super::value::Val;
use crate::codes::values;
use crate::diagnostics::Diagnostic;
use crate::spans::SettingsSpans;

/// The lowered section.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSection {
    pub spec: SweepSpec,
    pub require: SweepRequirements,
}

pub(crate) const SWEEP_SPECS: &[Spec] = &[
    opt("scenario", "scenario: moderate"),
    opt("trials", "trials: 1000"),
    opt("seed", "seed: 7"),
    opt("settle", "settle: 1 s"),
    sec("plant", "plant { body_mass: 5 % }"),
    sec("wind", "wind { turbulence: light }"),
    sec("control", "control { delay: 10 ms }"),
    sec("servos", "servos { lag: 45 ms }"),
    sec("estimation", "estimation { position_noise: 0.5 mm }"),
    sec("require", "require { success: 95 % }"),
];
pub(crate) const PLANT_SPECS: &[Spec] = &[
    opt("body_mass", "body_mass: 5 %"),
    opt("body_com", "body_com: 1 cm"),
    opt("body_inertia", "body_inertia: 10 %"),
    opt("link_mass", "link_mass: 5 %"),
    opt("mount_offset", "mount_offset: 5 mm"),
    opt("thrust_coefficient", "thrust_coefficient: 5 %"),
    opt("moment_coefficient", "moment_coefficient: 5 %"),
    opt("motor_time_constant", "motor_time_constant: 20 ms"),
];
pub(crate) const WIND_SPECS: &[Spec] = &[
    opt("mean", "mean: [2, 0, 0] m/s"),
    opt("turbulence", "turbulence: light"),
    opt("drag_coefficient", "drag_coefficient: 0.06 kg/m"),
];
pub(crate) const CONTROL_SPECS: &[Spec] =
    &[opt("delay", "delay: 10 ms"), opt("thrust_limit", "thrust_limit: 90 %")];
pub(crate) const SERVO_SPECS: &[Spec] = &[
    opt("lag", "lag: 45 ms"),
    opt("deadband", "deadband: 0.088 deg"),
    opt("velocity_limit", "velocity_limit: 4.8 rad/s"),
    opt("acceleration_limit", "acceleration_limit: 20 rad/s^2"),
    opt("feedforward", "feedforward: 100 %"),
];
pub(crate) const ESTIMATION_SPECS: &[Spec] = &[
    opt("position_noise", "position_noise: 0.5 mm"),
    opt("velocity_noise", "velocity_noise: 5 mm/s"),
    opt("attitude_noise", "attitude_noise: 0.1 deg"),
    opt("angular_rate_noise", "angular_rate_noise: 0.5 deg/s"),
    opt("position_bias", "position_bias: 1 cm"),
    opt("attitude_bias", "attitude_bias: 0.5 deg"),
];
pub(crate) const REQUIRE_SPECS: &[Spec] = &[
    opt("success", "success: 95 %"),
    opt("ee_error_p95", "ee_error_p95: 5 mm"),
    opt("ee_error_p99", "ee_error_p99: 1 cm"),
];

/// `kg/m`, the drag coefficient `½ρC_D A`.
const DRAG: Dim = Dim([-1, 1, 0, 0]);

/// Largest relative spread of a mass, inertia or coefficient (the largest draw: the half-width, or
/// [`NORMAL_TRUNCATION`]σ).
const MAX_RELATIVE: f64 = 0.5;

impl Checker<'_> {
    /// Lowers `sweep { … }` (`None` when absent or when it has errors, reported).
    pub(crate) fn lower_sweep(
        &mut self,
        m: usize,
        s: Option<&ast::Section>,
        spans: &mut SettingsSpans,
    ) -> Option<Option<SweepSection>> {
        let Some(s) = s else { return Some(None) };
        let e = self.settings_section(m, Some(s), Section::Sweep, SWEEP_SPECS, spans);
        let mut ok = true;
        let mut spec = match e.field("scenario") {
            Some(f) => match self.field_word(m, f, &["nominal", "moderate"]) {
                Some(1) => SweepSpec::moderate(),
                Some(_) => SweepSpec::default(),
                None => {
                    ok = false;
                    SweepSpec::default()
                }
            },
            None => SweepSpec::default(),
        };
        if let Some(f) = e.field("trials") {
            ok &= self.count(m, f, 1, 1_000_000_000).map(|v| spec.trials = v).is_some();
        }
        if let Some(f) = e.field("seed") {
            ok &= self.count(m, f, 0, 1 << 53).map(|v| spec.seed = v).is_some();
        }
        if let Some(f) = e.field("settle") {
            ok &= self.bounded(m, f, Dim::TIME, 0.0, 60.0, "s").map(|v| spec.settle = v).is_some();
        }

        let p = self.settings_section(m, e.section("plant"), Section::SweepPlant, PLANT_SPECS, spans);
        let plant = &mut spec.plant;
        for (name, slot) in [
            ("body_mass", &mut plant.body_mass),
            ("link_mass", &mut plant.link_mass),
            ("thrust_coefficient", &mut plant.thrust_coefficient),
            ("moment_coefficient", &mut plant.moment_coefficient),
        ] {
            if let Some(f) = p.field(name) {
                ok &= self.relative_spread(m, f).map(|d| *slot = d).is_some();
            }
        }
        if let Some(f) = p.field("body_inertia") {
            ok &= self.spread3(m, f, Dim::NONE, MAX_RELATIVE, true).map(|d| plant.body_inertia = d).is_some();
        }
        if let Some(f) = p.field("body_com") {
            ok &= self.spread3(m, f, Dim::LENGTH, 0.1, false).map(|d| plant.body_com = d).is_some();
        }
        if let Some(f) = p.field("mount_offset") {
            ok &= self.spread3(m, f, Dim::LENGTH, 0.05, false).map(|d| plant.mount_offset = d).is_some();
        }
        if let Some(f) = p.field("motor_time_constant") {
            ok &= self
                .param(m, f, Dim::TIME, (0.0, 0.2), "s", false)
                .map(|v| plant.motor_time_constant = Some(v))
                .is_some();
        }

        if let Some(ws) = e.section("wind") {
            let w = self.settings_section(m, Some(ws), Section::SweepWind, WIND_SPECS, spans);
            let mut wind = spec.wind.take().unwrap_or_else(WindSpec::default);
            if let Some(f) = w.field("mean") {
                match self.vec3(m, f, Dim::VELOCITY) {
                    Some(v) if v.iter().all(|x| x.abs() <= 20.0) => {
                        wind.mean = [Param::fixed(v.x), Param::fixed(v.y), Param::fixed(v.z)];
                    }
                    Some(_) => {
                        self.out_of_range(m, f, "every entry of `mean` must be within ±20 m/s", "m/s");
                        ok = false;
                    }
                    None => ok = false,
                }
            }
            if let Some(f) = w.field("turbulence") {
                match self.turbulence(m, f) {
                    Some(t) => wind.turbulence = Some(t),
                    None => ok = false,
                }
            }
            if let Some(f) = w.field("drag_coefficient") {
                ok &= self
                    .param(m, f, DRAG, (0.0, 1.0), "kg/m", true)
                    .map(|v| wind.drag_coefficient = v)
                    .is_some();
            }
            spec.wind = Some(wind);
        }

        let c = self.settings_section(m, e.section("control"), Section::SweepControl, CONTROL_SPECS, spans);
        let control: &mut ControlSpec = &mut spec.control;
        if let Some(f) = c.field("delay") {
            ok &= self
                .param(m, f, Dim::TIME, (0.0, 0.1), "s", false)
                .map(|v| control.delay = Some(v))
                .is_some();
        }
        if let Some(f) = c.field("thrust_limit") {
            ok &= match self.fraction(m, f, 0.0, 1.0, false) {
                Some(v) if v > 0.0 => {
                    control.thrust_limit = Some(v);
                    true
                }
                Some(_) => {
                    self.out_of_range(m, f, "`thrust_limit` must be above 0 %", "%");
                    false
                }
                None => false,
            };
        }

        if let Some(ss) = e.section("servos") {
            let v = self.settings_section(m, Some(ss), Section::SweepServos, SERVO_SPECS, spans);
            let mut servos = spec.servos.take().unwrap_or_default();
            if let Some(f) = v.field("lag") {
                ok &= self.param(m, f, Dim::TIME, (0.0, 0.5), "s", false).map(|p| servos.lag = p).is_some();
            }
            if let Some(f) = v.field("deadband") {
                ok &= self
                    .param(m, f, Dim::ANGLE, (0.0, 5f64.to_radians()), "rad", false)
                    .map(|p| servos.deadband = p)
                    .is_some();
            }
            if let Some(f) = v.field("velocity_limit") {
                ok &= self
                    .positive(m, f, Dim::ANGULAR_VELOCITY, false)
                    .map(|p| servos.velocity_limit = Some(p))
                    .is_some();
            }
            if let Some(f) = v.field("acceleration_limit") {
                ok &= self
                    .positive(m, f, Dim::ANGULAR_ACCELERATION, false)
                    .map(|p| servos.acceleration_limit = Some(p))
                    .is_some();
            }
            if let Some(f) = v.field("feedforward") {
                ok &= self.fraction(m, f, 0.0, 1.0, false).map(|p| servos.feedforward = p).is_some();
            }
            spec.servos = Some(servos);
        }

        let n = self.settings_section(
            m,
            e.section("estimation"),
            Section::SweepEstimation,
            ESTIMATION_SPECS,
            spans,
        );
        let est: &mut EstimationSpec = &mut spec.estimation;
        for (name, dim, hi, unit) in [
            ("position_noise", Dim::LENGTH, 0.1, "m"),
            ("velocity_noise", Dim::VELOCITY, 1.0, "m/s"),
            ("attitude_noise", Dim::ANGLE, 5f64.to_radians(), "rad"),
            ("angular_rate_noise", Dim::ANGULAR_VELOCITY, 1.0, "rad/s"),
        ] {
            let Some(f) = n.field(name) else { continue };
            match self.bounded(m, f, dim, 0.0, hi, unit) {
                Some(v) => match name {
                    "position_noise" => est.position_noise = v,
                    "velocity_noise" => est.velocity_noise = v,
                    "attitude_noise" => est.attitude_noise = v,
                    _ => est.angular_rate_noise = v,
                },
                None => ok = false,
            }
        }
        if let Some(f) = n.field("position_bias") {
            ok &= self.spread3(m, f, Dim::LENGTH, 0.1, false).map(|d| est.position_bias = d).is_some();
        }
        if let Some(f) = n.field("attitude_bias") {
            ok &= self
                .spread3(m, f, Dim::ANGLE, 5f64.to_radians(), false)
                .map(|d| est.attitude_bias = d)
                .is_some();
        }

        let r = self.settings_section(m, e.section("require"), Section::SweepRequire, REQUIRE_SPECS, spans);
        let mut require = SweepRequirements::default();
        if let Some(f) = r.field("success") {
            ok &= self.fraction(m, f, 0.0, 1.0, false).map(|v| require.min_success_rate = Some(v)).is_some();
        }
        if let Some(f) = r.field("ee_error_p95") {
            ok &=
                self.positive(m, f, Dim::LENGTH, false).map(|v| require.max_ee_error_p95 = Some(v)).is_some();
        }
        if let Some(f) = r.field("ee_error_p99") {
            ok &=
                self.positive(m, f, Dim::LENGTH, false).map(|v| require.max_ee_error_p99 = Some(v)).is_some();
        }
        // What the section's own readers do not see (e.g. a relative spread of a zero nominal): the
        // runtime's validation, on the whole section.
        if ok {
            let problems = spec.problems();
            if !problems.is_empty() {
                let span = self.span(m, s.keyword.range);
                for problem in problems {
                    self.report(
                        Diagnostic::error(&values::BAD_SWEEP, format!("the sweep cannot run: {problem}"))
                            .at(span, "this sweep"),
                    );
                }
                ok = false;
            }
        }
        ok.then_some(Some(SweepSection { spec, require }))
    }

    /// A quantity in `[lo, hi]` (SI; `unit` names the SI unit in the message).
    fn bounded(&mut self, m: usize, f: &ast::Field, dim: Dim, lo: f64, hi: f64, unit: &str) -> Option<f64> {
        let v = self.field_quantity(m, f, dim)?;
        if v >= lo && v <= hi {
            return Some(v);
        }
        let message = format!(
            "`{}` must be in [{}, {}] {unit}, found {}",
            f.key.text,
            fmt_si(lo),
            fmt_si(hi),
            fmt_si(v)
        );
        self.out_of_range(m, f, &message, unit);
        None
    }

    fn out_of_range(&mut self, m: usize, f: &ast::Field, message: &str, unit: &str) {
        let span = self.span(m, f.value.range());
        self.report(
            Diagnostic::error(&values::OUT_OF_RANGE, message.to_string()).at(span, "out of range").with_help(
                format!("the sweep's fields and their ranges are in docs/language.md (SI unit: {unit})"),
            ),
        );
    }

    /// A fixed quantity in `[lo, hi]` (`open_lo`: above `lo`).
    fn param(
        &mut self,
        m: usize,
        f: &ast::Field,
        dim: Dim,
        (lo, hi): (f64, f64),
        unit: &str,
        open_lo: bool,
    ) -> Option<Param> {
        let v = self.bounded(m, f, dim, lo, hi, unit)?;
        if open_lo && v <= lo {
            self.require_positive(m, f.value.range(), v, false, &format!("`{}`", f.key.text))?;
        }
        Some(Param::fixed(v))
    }

    /// The kind and the written width(s) of a spread: `Q`, `[Q, Q, Q]`, `uniform { half_width: … }`
    /// or `normal { sigma: … }` (`axes`: 3 when a vector is allowed).
    fn spread_of(&mut self, m: usize, f: &ast::Field, dim: Dim, axes: usize) -> Option<(bool, Vec<f64>)> {
        let (normal, key, expr) = match &f.value {
            Value::Expr(e) => (false, f.key.text.clone(), e),
            Value::Object(_) => {
                let (kind, o) = self.object(m, f, &[Some("uniform"), Some("normal")])?;
                let header = o.tag.as_ref().map_or(o.range, |t| t.range);
                let (name, spec) = if kind == 0 {
                    ("half_width", super::schema::req("half_width", "half_width: 5 %"))
                } else {
                    ("sigma", super::schema::req("sigma", "sigma: 2 %"))
                };
                let what = if kind == 0 { "`uniform`" } else { "`normal`" };
                let e: Entries<'_> = self.entries(m, &o.body, what, header, &[spec]);
                let inner = e.field(name)?;
                let Value::Expr(x) = &inner.value else {
                    self.expr_of(m, &inner.value, &format!("`{name}`"))?;
                    return None;
                };
                (kind == 1, name.to_string(), x)
            }
        };
        let what = format!("`{key}`");
        let widths = match self.eval(m, expr)? {
            Val::Vector(_) if axes == 3 => {
                let help = format!(
                    "one spread for every axis, or three: `[1, 1, 0.5] {}`",
                    super::read::first_unit(dim)
                );
                self.vector(m, expr, &[3], Dims::All(dim), &what, &help)?
            }
            _ => vec![self.quantity(m, expr, dim, &what)?; axes],
        };
        Some((normal, widths))
    }

    /// A spread whose largest draw is within `[0, hi]`.
    fn spread_checked(
        &mut self,
        m: usize,
        f: &ast::Field,
        dim: Dim,
        axes: usize,
        hi: f64,
    ) -> Option<(bool, Vec<f64>)> {
        let (normal, widths) = self.spread_of(m, f, dim, axes)?;
        let reach = if normal { NORMAL_TRUNCATION } else { 1.0 };
        if let Some(bad) = widths.iter().find(|w| !(**w >= 0.0 && **w * reach <= hi)) {
            let message = if *bad < 0.0 {
                format!("the spread of `{}` must be at least zero, found {}", f.key.text, fmt_si(*bad))
            } else if normal {
                format!(
                    "the spread of `{}` reaches {} ({NORMAL_TRUNCATION}σ), beyond its limit {}",
                    f.key.text,
                    fmt_si(bad * reach),
                    fmt_si(hi)
                )
            } else {
                format!("the spread of `{}` is {}, beyond its limit {}", f.key.text, fmt_si(*bad), fmt_si(hi))
            };
            let unit = if dim == Dim::NONE { "a ratio" } else { "SI" };
            self.out_of_range(m, f, &message, unit);
            return None;
        }
        Some((normal, widths))
    }

    fn relative_spread(&mut self, m: usize, f: &ast::Field) -> Option<Dispersion> {
        let (normal, w) = self.spread_checked(m, f, Dim::NONE, 1, MAX_RELATIVE)?;
        Some(Dispersion::Relative(spread(normal, w[0])))
    }

    /// A per-axis spread (relative when `relative`, else absolute in `dim`).
    fn spread3(
        &mut self,
        m: usize,
        f: &ast::Field,
        dim: Dim,
        hi: f64,
        relative: bool,
    ) -> Option<[Dispersion; 3]> {
        let (normal, w) = self.spread_checked(m, f, dim, 3, hi)?;
        let d = |x: f64| {
            if relative {
                Dispersion::Relative(spread(normal, x))
            } else {
                Dispersion::Absolute(spread(normal, x))
            }
        };
        Some([d(w[0]), d(w[1]), d(w[2])])
    }

    /// `light`, `moderate`, `severe`, or `{ sigma: [...] m/s, scale_length: [...] m }`.
    fn turbulence(&mut self, m: usize, f: &ast::Field) -> Option<TurbulenceSpec> {
        let intensity = match &f.value {
            Value::Expr(_) => {
                let level = self.field_word(m, f, &["light", "moderate", "severe"])?;
                TurbulenceIntensity::Level(
                    [TurbulenceLevel::Light, TurbulenceLevel::Moderate, TurbulenceLevel::Severe][level],
                )
            }
            Value::Object(_) => {
                let (_, o) = self.object(m, f, &[None])?;
                let e = self.entries(
                    m,
                    &o.body,
                    "`turbulence`",
                    o.range,
                    &[
                        super::schema::req("sigma", "sigma: [1, 1, 0.7] m/s"),
                        super::schema::req("scale_length", "scale_length: [200, 100, 10] m"),
                    ],
                );
                let sigma = e.field("sigma").and_then(|f| self.vec3(m, f, Dim::VELOCITY));
                let length = e.field("scale_length").and_then(|f| self.vec3(m, f, Dim::LENGTH));
                let (sigma, scale_length) = (sigma?, length?);
                if !sigma.iter().all(|s| (0.0..=10.0).contains(s)) {
                    let f = e.field("sigma")?;
                    self.out_of_range(m, f, "every turbulence intensity must be in [0, 10] m/s", "m/s");
                    return None;
                }
                if !scale_length.iter().all(|l| *l > 0.0 && *l <= 2000.0) {
                    let f = e.field("scale_length")?;
                    self.out_of_range(m, f, "every scale length must be in (0, 2000] m", "m");
                    return None;
                }
                TurbulenceIntensity::Explicit { sigma, scale_length }
            }
        };
        Some(TurbulenceSpec { intensity, altitude: None, airspeed: None })
    }
}

fn spread(normal: bool, width: f64) -> Spread {
    if normal { Spread::Normal { sigma: width } } else { Spread::Uniform { half_width: width } }
}
