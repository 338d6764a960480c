//! The mission language's `sweep { … }` section (issue 21): lowered into the runtime's `SweepSpec`
//! and requirements, and every field's diagnostics (unknown field with did-you-mean, unit, arity,
//! range, an unusable combination) with registered codes.

use amc_cli::check::FsLoader;
use amc_compiler::check::sweep::SweepSection;
use amc_compiler::{CheckOutput, MemoryLoader, check};
use amc_runtime::base::math::Vec3;
use amc_runtime::sweep::dryden::TurbulenceLevel;
use amc_runtime::sweep::spec::{TurbulenceIntensity, XM430_LAG};
use amc_runtime::sweep::{Dispersion, Param, Spread, SweepRequirements, SweepSpec};
use amc_tests::workspace_root;

const UNKNOWN_FIELD: &str = amc_compiler::codes::names::UNKNOWN_FIELD.code;
const UNKNOWN_OPTION: &str = amc_compiler::codes::names::UNKNOWN_OPTION.code;
const WRONG_DIMENSION: &str = amc_compiler::codes::units::WRONG_DIMENSION.code;
const WRONG_ARITY: &str = amc_compiler::codes::units::WRONG_ARITY.code;
const NOT_AN_INTEGER: &str = amc_compiler::codes::units::NOT_AN_INTEGER.code;
const OUT_OF_RANGE: &str = amc_compiler::codes::values::OUT_OF_RANGE.code;
const NOT_POSITIVE: &str = amc_compiler::codes::values::NOT_POSITIVE.code;

/// `missions/peg_in_hole.mission` with its `sweep { … }` section replaced by `section`.
fn peg_with(section: &str) -> CheckOutput {
    let path = workspace_root().join("missions/peg_in_hole.mission");
    let text = std::fs::read_to_string(&path).unwrap();
    let old = "sweep { scenario: moderate, trials: 1000 }";
    assert!(text.contains(old), "the bundled mission's sweep section changed");
    let text = text.replace(old, section);
    let mut loader = MemoryLoader::new();
    loader.insert("m/peg.mission", text.clone().into_bytes());
    check("m/peg.mission", text.as_bytes(), &loader)
}

fn lowered(section: &str) -> SweepSection {
    let out = peg_with(section);
    let text = amc_compiler::diagnostics::render(
        &out.diagnostics,
        &out.sources,
        amc_compiler::diagnostics::RenderStyle::Plain,
    );
    assert!(!out.has_errors(), "{text}");
    out.mission.expect("a mission").sweep.expect("a sweep section")
}

/// The codes and rendered text of a section's diagnostics.
fn diagnosed(section: &str) -> (Vec<&'static str>, String) {
    let out = peg_with(section);
    let text = amc_compiler::diagnostics::render(
        &out.diagnostics,
        &out.sources,
        amc_compiler::diagnostics::RenderStyle::Plain,
    );
    (out.diagnostics.iter().map(|d| d.code.code).collect(), text)
}

#[test]
fn the_bundled_mission_sweeps_the_moderate_scenario() {
    let path = workspace_root().join("missions/peg_in_hole.mission");
    let out = amc_compiler::check_path(path.to_str().unwrap(), &FsLoader).unwrap();
    assert_eq!(out.mission.unwrap().sweep.unwrap().spec, SweepSpec { trials: 1000, ..SweepSpec::moderate() });
    let s = lowered("sweep { scenario: moderate, trials: 1000 }");
    assert_eq!(s.spec, SweepSpec { trials: 1000, ..SweepSpec::moderate() });
    assert_eq!(s.require, SweepRequirements::default());
    // Without a section there is none; an empty one is the planning model itself.
    assert!(peg_with("").mission.unwrap().sweep.is_none());
    assert_eq!(lowered("sweep {}").spec, SweepSpec::default());
}

#[test]
fn every_field_lowers_into_the_spec_in_si_units() {
    let s = lowered(
        r#"sweep {
    trials: 250
    seed: 42
    settle: 500 ms
    plant {
      body_mass: 5 %
      body_com: [1, 1, 0.5] cm
      body_inertia: normal { sigma: 2 % }
      link_mass: uniform { half_width: 3 % }
      mount_offset: 2 mm
      thrust_coefficient: 4 %
      moment_coefficient: 6 %
      motor_time_constant: 20 ms
    }
    wind { mean: [2, 0, 0] m/s, turbulence: moderate, drag_coefficient: 0.08 kg/m }
    control { delay: 15 ms, thrust_limit: 90 % }
    servos { deadband: 0.1 deg, velocity_limit: 4 rad/s, acceleration_limit: 30 rad/s^2, feedforward: 50 % }
    estimation {
      position_noise: 0.5 mm
      velocity_noise: 5 mm/s
      attitude_noise: 0.1 deg
      angular_rate_noise: 0.5 deg/s
      position_bias: 1 cm
      attitude_bias: normal { sigma: 0.2 deg }
    }
    require { success: 95 %, ee_error_p95: 5 mm, ee_error_p99: 1 cm }
  }"#,
    );
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    let spec = &s.spec;
    assert_eq!((spec.trials, spec.seed), (250, 42));
    assert!(close(spec.settle, 0.5));
    let uniform = |w: f64| Spread::Uniform { half_width: w };
    let p = &spec.plant;
    assert_eq!(p.body_mass, Dispersion::Relative(uniform(0.05)));
    assert_eq!(p.body_com[2], Dispersion::Absolute(uniform(0.005)));
    assert_eq!(p.body_com[0], Dispersion::Absolute(uniform(0.01)));
    assert_eq!(p.body_inertia, [Dispersion::Relative(Spread::Normal { sigma: 0.02 }); 3]);
    assert_eq!(p.link_mass, Dispersion::Relative(uniform(0.03)));
    assert_eq!(p.mount_offset, [Dispersion::Absolute(uniform(0.002)); 3]);
    assert_eq!(p.thrust_coefficient, Dispersion::Relative(uniform(0.04)));
    assert_eq!(p.moment_coefficient, Dispersion::Relative(uniform(0.06)));
    assert_eq!(p.motor_time_constant, Some(Param::fixed(0.02)));
    let w = spec.wind.as_ref().unwrap();
    assert_eq!(w.mean.map(|m| m.nominal), [2.0, 0.0, 0.0]);
    assert_eq!(w.turbulence.unwrap().intensity, TurbulenceIntensity::Level(TurbulenceLevel::Moderate));
    assert!(close(w.drag_coefficient.nominal, 0.08));
    assert_eq!(spec.control.delay, Some(Param::fixed(0.015)));
    assert_eq!(spec.control.thrust_limit, Some(0.9));
    let v = spec.servos.as_ref().unwrap();
    assert!(close(v.deadband.nominal, 0.1f64.to_radians()));
    assert_eq!(v.lag, Param::fixed(XM430_LAG), "the lag left out is the XM430's");
    assert_eq!((v.velocity_limit, v.acceleration_limit), (Some(4.0), Some(30.0)));
    assert_eq!(v.feedforward, 0.5);
    let e = &spec.estimation;
    assert!(close(e.position_noise, 5e-4) && close(e.velocity_noise, 5e-3));
    assert!(close(e.attitude_noise, 0.1f64.to_radians()));
    assert!(close(e.angular_rate_noise, 0.5f64.to_radians()));
    assert_eq!(e.position_bias, [Dispersion::Absolute(uniform(0.01)); 3]);
    match e.attitude_bias[1] {
        Dispersion::Absolute(Spread::Normal { sigma }) => assert!(close(sigma, 0.2f64.to_radians())),
        other => panic!("{other:?}"),
    }
    let r = s.require;
    assert!(close(r.min_success_rate.unwrap(), 0.95));
    assert!(close(r.max_ee_error_p95.unwrap(), 0.005) && close(r.max_ee_error_p99.unwrap(), 0.01));
    // A scenario is a base the fields override.
    let s = lowered("sweep { scenario: moderate, control { delay: 20 ms } }");
    assert_eq!(s.spec.control.delay, Some(Param::fixed(0.02)));
    assert_eq!(s.spec.plant, SweepSpec::moderate().plant);
    // Explicit turbulence intensities.
    let s =
        lowered("sweep { wind { turbulence: { sigma: [1, 1, 0.5] m/s, scale_length: [200, 200, 50] m } } }");
    assert_eq!(
        s.spec.wind.unwrap().turbulence.unwrap().intensity,
        TurbulenceIntensity::Explicit {
            sigma: Vec3::new(1.0, 1.0, 0.5),
            scale_length: Vec3::new(200.0, 200.0, 50.0)
        }
    );
}

#[test]
fn every_kind_of_mistake_has_its_diagnostic() {
    // Unknown field, with a did-you-mean.
    let (codes, text) = diagnosed("sweep { plant { body_mas: 5 % } }");
    assert_eq!(codes, [UNKNOWN_FIELD], "{text}");
    assert!(text.contains("body_mass"), "{text}");
    let (codes, text) = diagnosed("sweep { contrl { delay: 10 ms } }");
    assert_eq!(codes, [UNKNOWN_FIELD], "{text}");
    assert!(text.contains("control"), "{text}");
    // Units.
    let (codes, text) = diagnosed("sweep { control { delay: 10 m } }");
    assert_eq!(codes, [WRONG_DIMENSION], "{text}");
    let (codes, text) = diagnosed("sweep { plant { body_com: 1 kg } }");
    assert_eq!(codes, [WRONG_DIMENSION], "{text}");
    // Arity.
    let (codes, text) = diagnosed("sweep { plant { body_com: [1, 1] cm } }");
    assert_eq!(codes, [WRONG_ARITY], "{text}");
    let (codes, text) = diagnosed("sweep { wind { mean: [1, 0] m/s } }");
    assert_eq!(codes, [WRONG_ARITY], "{text}");
    // Ranges.
    for (section, needle) in [
        ("sweep { trials: 0 }", "trials"),
        ("sweep { plant { body_mass: 60 % } }", "body_mass"),
        ("sweep { plant { body_mass: normal { sigma: 20 % } } }", "4σ"),
        ("sweep { control { delay: 200 ms } }", "delay"),
        ("sweep { control { thrust_limit: 120 % } }", "thrust_limit"),
        ("sweep { require { success: 101 % } }", "success"),
        ("sweep { estimation { position_noise: -1 mm } }", "position_noise"),
    ] {
        let (codes, text) = diagnosed(section);
        assert_eq!(codes.len(), 1, "{section}: {text}");
        assert!([OUT_OF_RANGE, NOT_AN_INTEGER, NOT_POSITIVE].contains(&codes[0]), "{section}: {text}");
        assert!(text.contains(needle), "{section}: {text}");
    }
    // Options: a misspelt level or scenario, a spread of another kind.
    let (codes, text) = diagnosed("sweep { wind { turbulence: moderat } }");
    assert_eq!(codes, [UNKNOWN_OPTION], "{text}");
    assert!(text.contains("did you mean `moderate`"), "{text}");
    let (codes, text) = diagnosed("sweep { scenario: moderat }");
    assert_eq!(codes, [UNKNOWN_OPTION], "{text}");
    let (codes, text) = diagnosed("sweep { plant { body_mass: gauss { sigma: 2 % } } }");
    assert_eq!(codes, [UNKNOWN_OPTION], "{text}");
    // Every code used is registered and explained.
    for code in ["AMC0418", "AMC0419"] {
        let info = amc_compiler::codes::lookup(code).expect(code);
        assert!(info.explanation.contains("sweep"), "{code}");
    }
}
