//! Physical dimensions and the unit table: every quantity is converted to SI on evaluation.
//!
//! A dimension is a vector of integer exponents over length (m), mass (kg), time (s) and angle (rad).
//! Angles are a dimension of their own here (unlike SI, where the radian is 1), so that writing `deg`
//! where a length is expected is an error; the conversion factor of `rad` is still 1.

use std::f64::consts::PI;
use std::fmt;

/// Exponents of (length, mass, time, angle).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Dim(pub [i16; 4]);

/// Largest exponent a dimension may carry (`m^12` is fine, `m^1000` is a typo).
pub const MAX_EXPONENT: i16 = 12;

impl Dim {
    pub const NONE: Dim = Dim([0, 0, 0, 0]);
    pub const LENGTH: Dim = Dim([1, 0, 0, 0]);
    pub const MASS: Dim = Dim([0, 1, 0, 0]);
    pub const TIME: Dim = Dim([0, 0, 1, 0]);
    pub const ANGLE: Dim = Dim([0, 0, 0, 1]);
    pub const FREQUENCY: Dim = Dim([0, 0, -1, 0]);
    pub const PER_TIME2: Dim = Dim([0, 0, -2, 0]);
    pub const VELOCITY: Dim = Dim([1, 0, -1, 0]);
    pub const ACCELERATION: Dim = Dim([1, 0, -2, 0]);
    pub const ANGULAR_VELOCITY: Dim = Dim([0, 0, -1, 1]);
    pub const ANGULAR_ACCELERATION: Dim = Dim([0, 0, -2, 1]);
    pub const FORCE: Dim = Dim([1, 1, -2, 0]);
    pub const TORQUE: Dim = Dim([2, 1, -2, 0]);
    pub const INERTIA: Dim = Dim([2, 1, 0, 0]);
    /// N·s²/rad² (thrust = k_f ω²).
    pub const THRUST_COEFFICIENT: Dim = Dim([1, 1, 0, -2]);
    /// N·m·s²/rad² (drag torque = k_m ω²).
    pub const MOMENT_COEFFICIENT: Dim = Dim([2, 1, 0, -2]);
    pub const PER_LENGTH: Dim = Dim([-1, 0, 0, 0]);
    pub const PER_ANGLE: Dim = Dim([0, 0, 0, -1]);

    /// `self · other`, or `None` when an exponent leaves [`MAX_EXPONENT`].
    pub fn times(self, other: Dim) -> Option<Dim> {
        self.combine(other, 1)
    }

    /// `self / other`.
    pub fn per(self, other: Dim) -> Option<Dim> {
        self.combine(other, -1)
    }

    fn combine(self, other: Dim, sign: i16) -> Option<Dim> {
        let mut out = [0i16; 4];
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.0[k] + sign * other.0[k];
            if o.abs() > MAX_EXPONENT {
                return None;
            }
        }
        Some(Dim(out))
    }

    /// `self^k`.
    pub fn pow(self, k: i32) -> Option<Dim> {
        let mut out = [0i16; 4];
        for (o, e) in out.iter_mut().zip(self.0) {
            let v = i32::from(e).checked_mul(k)?;
            if v.abs() > i32::from(MAX_EXPONENT) {
                return None;
            }
            *o = v as i16;
        }
        Some(Dim(out))
    }

    /// What a user would call a quantity of this dimension, with an article ("a length").
    pub fn noun(self) -> String {
        let known = match self {
            Dim::NONE => "a plain number",
            Dim::LENGTH => "a length",
            Dim::MASS => "a mass",
            Dim::TIME => "a time",
            Dim::ANGLE => "an angle",
            Dim::FREQUENCY => "a frequency",
            Dim::PER_TIME2 => "a gain in 1/s^2",
            Dim::VELOCITY => "a velocity",
            Dim::ACCELERATION => "an acceleration",
            Dim::ANGULAR_VELOCITY => "an angular velocity",
            Dim::ANGULAR_ACCELERATION => "an angular acceleration",
            Dim::FORCE => "a force",
            Dim::TORQUE => "a torque",
            Dim::INERTIA => "a moment of inertia",
            Dim::THRUST_COEFFICIENT => "a thrust coefficient",
            Dim::MOMENT_COEFFICIENT => "a moment coefficient",
            Dim::PER_LENGTH => "a weight per metre",
            Dim::PER_ANGLE => "a weight per radian",
            Dim([2, 0, 0, 0]) => "an area",
            Dim([3, 0, 0, 0]) => "a volume",
            Dim([0, 0, 0, 2]) => "an angle squared",
            _ => return format!("a quantity in {self}"),
        };
        known.to_string()
    }

    /// How to write a quantity of this dimension: "`m`, `cm` or `mm`".
    pub fn spelling(self) -> String {
        match self {
            Dim::NONE => "no unit".to_string(),
            Dim::LENGTH => "`m`, `cm` or `mm`".to_string(),
            Dim::MASS => "`kg` or `g`".to_string(),
            Dim::TIME => "`s`, `ms` or `us`".to_string(),
            Dim::ANGLE => "`deg` or `rad`".to_string(),
            Dim::FREQUENCY => "`Hz` or `kHz`".to_string(),
            Dim::VELOCITY => "`m/s`".to_string(),
            Dim::ACCELERATION => "`m/s^2`".to_string(),
            Dim::ANGULAR_VELOCITY => "`deg/s` or `rad/s`".to_string(),
            Dim::ANGULAR_ACCELERATION => "`deg/s^2` or `rad/s^2`".to_string(),
            Dim::FORCE => "`N`".to_string(),
            Dim::TORQUE => "`N*m`".to_string(),
            Dim::INERTIA => "`kg*m^2`".to_string(),
            _ => format!("`{}`", self.formula()),
        }
    }

    /// The unit formula in SI base units as the language spells it, e.g. `kg*m^2/s^2`.
    pub fn formula(self) -> String {
        let names = ["m", "kg", "s", "rad"];
        let order = [1usize, 0, 3, 2]; // kg, m, rad, s
        let mut num = Vec::new();
        let mut den = Vec::new();
        for k in order {
            let e = self.0[k];
            let part = |e: i16| if e == 1 { names[k].to_string() } else { format!("{}^{}", names[k], e) };
            if e > 0 {
                num.push(part(e));
            } else if e < 0 {
                den.push(part(-e));
            }
        }
        let top = if num.is_empty() { "1".to_string() } else { num.join("*") };
        if den.is_empty() { top } else { format!("{top}/{}", den.join("/")) }
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.formula())
    }
}

/// A named unit: its factor to SI and its dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub factor: f64,
    pub dim: Dim,
}

/// Every unit the language knows.
pub const UNITS: &[Unit] = &[
    Unit { name: "m", factor: 1.0, dim: Dim::LENGTH },
    Unit { name: "cm", factor: 0.01, dim: Dim::LENGTH },
    Unit { name: "mm", factor: 0.001, dim: Dim::LENGTH },
    Unit { name: "rad", factor: 1.0, dim: Dim::ANGLE },
    Unit { name: "deg", factor: PI / 180.0, dim: Dim::ANGLE },
    Unit { name: "s", factor: 1.0, dim: Dim::TIME },
    Unit { name: "ms", factor: 1e-3, dim: Dim::TIME },
    Unit { name: "us", factor: 1e-6, dim: Dim::TIME },
    Unit { name: "min", factor: 60.0, dim: Dim::TIME },
    Unit { name: "Hz", factor: 1.0, dim: Dim::FREQUENCY },
    Unit { name: "kHz", factor: 1e3, dim: Dim::FREQUENCY },
    Unit { name: "MHz", factor: 1e6, dim: Dim::FREQUENCY },
    Unit { name: "kg", factor: 1.0, dim: Dim::MASS },
    Unit { name: "g", factor: 1e-3, dim: Dim::MASS },
    Unit { name: "N", factor: 1.0, dim: Dim::FORCE },
    Unit { name: "%", factor: 0.01, dim: Dim::NONE },
];

/// Looks a unit up by its exact name.
pub fn unit(name: &str) -> Option<&'static Unit> {
    UNITS.iter().find(|u| u.name == name)
}

/// Common misspellings and their unit, for "did you mean" help.
pub const ALIASES: &[(&str, &str)] = &[
    ("meter", "m"),
    ("meters", "m"),
    ("metre", "m"),
    ("metres", "m"),
    ("M", "m"),
    ("CM", "cm"),
    ("MM", "mm"),
    ("sec", "s"),
    ("secs", "s"),
    ("second", "s"),
    ("seconds", "s"),
    ("msec", "ms"),
    ("µs", "us"),
    ("degree", "deg"),
    ("degrees", "deg"),
    ("degs", "deg"),
    ("radian", "rad"),
    ("radians", "rad"),
    ("rads", "rad"),
    ("hz", "Hz"),
    ("khz", "kHz"),
    ("KHz", "kHz"),
    ("mhz", "MHz"),
    ("kgs", "kg"),
    ("Kg", "kg"),
    ("KG", "kg"),
    ("gram", "g"),
    ("grams", "g"),
    ("newton", "N"),
    ("newtons", "N"),
    ("n", "N"),
    ("Nm", "N*m"),
    ("minutes", "min"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_and_names() {
        assert_eq!(Dim::FORCE.times(Dim::LENGTH), Some(Dim::TORQUE));
        assert_eq!(Dim::LENGTH.per(Dim::TIME).and_then(|v| v.per(Dim::TIME)), Some(Dim::ACCELERATION));
        assert_eq!(Dim::LENGTH.pow(13), None);
        assert_eq!(Dim::TORQUE.formula(), "kg*m^2/s^2");
        assert_eq!(Dim::THRUST_COEFFICIENT.formula(), "kg*m/rad^2");
        assert_eq!(Dim::FREQUENCY.formula(), "1/s");
        assert_eq!(Dim::ANGLE.noun(), "an angle");
        assert!(Dim([5, 0, 0, 0]).noun().contains("m^5"));
    }

    #[test]
    fn every_alias_points_at_a_unit_spelling() {
        for (_, to) in ALIASES {
            assert!(to.split('*').all(|u| unit(u).is_some()), "{to}");
        }
        assert!((unit("deg").map(|u| u.factor).unwrap_or(0.0) * 180.0 - PI).abs() < 1e-15);
    }
}
