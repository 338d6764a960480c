//! TOPP-RA's constraints in canonical linear form, per gridpoint and per stage.
//!
//! Along the path q(s) with x = ṡ² and u = s̈ (Pham & Pham, T-RO 2018, Sec. III):
//!
//! ```text
//! q̇  = q'(s) ṡ                  →  velocity:      x ≤ min_k (v_k / |q'_k|)²   (a bound on x per gridpoint)
//! q̈  = q'(s) u + q''(s) x       →  acceleration:  a_min ≤ q' u + q'' x ≤ a_max (linear in (u, x))
//! ```
//!
//! Beyond toppra, the multirotor's differential-flatness limits (Mellinger & Kumar, ICRA 2011): with the
//! position axes p(s) of the path, the specific thrust is `f = p̈ + g e_z = p' u + p'' x + g e_z`, and
//!
//! ```text
//! thrust:  m |f| ≤ T_max,   m f_z ≥ T_min,   tilt:  angle(f, e_z) ≤ θ_max.
//! ```
//!
//! The thrust-and-tilt set is a ball ∩ cone, rotationally symmetric about e_z. It is replaced by a polytope
//! *inside* it (so every accepted trajectory satisfies the true limits): in the half-plane (ρ = |f_xy|, f_z)
//! the region is the sector between the cone edge and the arc of radius F = T_max / m; the polygon
//! inscribed in it (apex, then `cap_facets` chords of the arc) has edges `α ρ + β f_z ≤ γ` with α ≥ 0.
//! Replacing ρ by the `azimuth_facets`-gon gauge `max_k (d_k · f_xy) / cos(π/K) ≥ ρ` keeps the set inside
//! and makes every edge K linear rows `(α / cos(π/K)) d_k · f_xy + β f_z ≤ γ`, i.e. linear in (u, x).
//!
//! Discretisation (toppra's names): *collocation* imposes a gridpoint's constraints on (u_i, x_i);
//! *interpolation* additionally imposes gridpoint i+1's constraints on the same interval's u_i with
//! x_{i+1} = x_i + 2Δ_i u_i, i.e. rows `(a_{i+1} + 2Δ_i b_{i+1}) u + b_{i+1} x`
//! (`canlinear_colloc_to_interpolate` in toppra's `constraint/linear_constraint.py`).

use super::error::{AxisRole, ConstraintRef, LimitKind, Side, ToppraError, UavField};
use super::lp2d::{Active, Row};
use super::spline::CubicSpline;
use crate::Discretization;

/// Standard gravity (m/s²), the default of [`UavLimits::gravity`].
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Largest path velocity ṡ the solver considers. It bounds ṡ where no limit does (a path that stands
/// still there); a result that reaches it is reported as [`ToppraError::Unbounded`].
pub const MAX_PATH_VELOCITY: f64 = 1e6;

/// A two-sided limit `lower ≤ value ≤ upper` with `lower < 0 < upper`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub lower: f64,
    pub upper: f64,
}

impl Bounds {
    /// `[-limit, limit]`.
    pub fn symmetric(limit: f64) -> Bounds {
        Bounds { lower: -limit, upper: limit }
    }
}

/// The multirotor's flatness-derived limits on the position part p(s) of the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavLimits {
    /// Mass the rotors carry (kg): body plus arm.
    pub mass: f64,
    /// Largest total thrust of all rotors (N).
    pub max_thrust: f64,
    /// Smallest total thrust (N, ≥ 0); 0 lets the rotors idle.
    pub min_thrust: f64,
    /// Largest tilt of the thrust axis from vertical (rad, in (0, π/2)).
    pub max_tilt: f64,
    /// The path axes that are the world x, y, z position (m), e.g. `[0, 1, 2]` for (x, y, z, ψ, q…).
    pub position_axes: [usize; 3],
    /// Gravity (m/s², along −z of the world).
    pub gravity: f64,
    /// Number of azimuth directions K of the polyhedral inner approximation (≥ 3). The horizontal
    /// capacity lost is at most 1 − cos(π/K): 1.9 % for 16.
    pub azimuth_facets: usize,
    /// Number of chords J of the thrust arc (≥ 1). The thrust lost is at most 1 − cos(θ_max / 2J).
    pub cap_facets: usize,
}

impl UavLimits {
    /// Limits with zero minimum thrust, standard gravity, position axes (0, 1, 2) and a 16 × 3 polytope.
    pub fn new(mass: f64, max_thrust: f64, max_tilt: f64) -> UavLimits {
        UavLimits {
            mass,
            max_thrust,
            min_thrust: 0.0,
            max_tilt,
            position_axes: [0, 1, 2],
            gravity: STANDARD_GRAVITY,
            azimuth_facets: 16,
            cap_facets: 3,
        }
    }

    /// Checks the values and that the UAV can hover (T_min ≤ m g ≤ T_max).
    pub(crate) fn validate(&self, dof: usize) -> Result<(), ToppraError> {
        let bad = |field, value, reason| Err(ToppraError::InvalidUav { field, value, reason });
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return bad(UavField::Mass, self.mass, "it must be a positive number of kg");
        }
        if !(self.max_thrust.is_finite() && self.max_thrust > 0.0) {
            return bad(UavField::MaxThrust, self.max_thrust, "it must be a positive number of N");
        }
        if !(self.min_thrust.is_finite() && self.min_thrust >= 0.0 && self.min_thrust < self.max_thrust) {
            return bad(UavField::MinThrust, self.min_thrust, "it must be ≥ 0 and below max_thrust");
        }
        if !(self.max_tilt.is_finite() && self.max_tilt > 0.0 && self.max_tilt < std::f64::consts::FRAC_PI_2)
        {
            return bad(UavField::MaxTilt, self.max_tilt, "it must lie strictly between 0 and π/2 rad");
        }
        if !(self.gravity.is_finite() && self.gravity > 0.0) {
            return bad(UavField::Gravity, self.gravity, "it must be a positive number of m/s²");
        }
        if self.azimuth_facets < 3 {
            return bad(UavField::AzimuthFacets, self.azimuth_facets as f64, "at least 3 are needed");
        }
        if self.cap_facets < 1 {
            return bad(UavField::CapFacets, self.cap_facets as f64, "at least 1 is needed");
        }
        for &axis in &self.position_axes {
            if axis >= dof {
                return Err(ToppraError::AxisOutOfRange { axis, dof, role: AxisRole::UavPosition });
            }
        }
        let [a, b, c] = self.position_axes;
        if a == b || b == c || a == c {
            return bad(UavField::PositionAxes, a as f64, "the three position axes must differ");
        }
        let needed = self.mass * self.gravity;
        if needed > self.max_thrust || needed < self.min_thrust {
            return Err(ToppraError::CannotHover {
                needed,
                min_thrust: self.min_thrust,
                max_thrust: self.max_thrust,
            });
        }
        Ok(())
    }
}

/// What a facet of the flatness polytope approximates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FacetKind {
    Tilt,
    Thrust,
    MinThrust,
}

/// One facet `n · f ≤ γ` of the polytope in specific-thrust space f = p̈ + g e_z (m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Facet {
    pub n: [f64; 3],
    pub gamma: f64,
    pub kind: FacetKind,
}

/// The facets of the polyhedral inner approximation of {f : m|f| ≤ T_max, m f_z ≥ T_min, tilt ≤ θ_max}.
pub(crate) fn flatness_facets(uav: &UavLimits) -> Vec<Facet> {
    let theta = uav.max_tilt;
    let f_max = uav.max_thrust / uav.mass;
    let k = uav.azimuth_facets;
    let j = uav.cap_facets;
    let gauge = 1.0 / (std::f64::consts::PI / k as f64).cos();
    // Edges α ρ + β z ≤ γ of the inscribed polygon in the (ρ, z) half-plane.
    let mut edges = Vec::with_capacity(j + 1);
    edges.push((theta.cos(), -theta.sin(), 0.0, FacetKind::Tilt));
    let half = theta / (2.0 * j as f64);
    for c in 0..j {
        // Chord from arc angle θ(1 − c/J) to θ(1 − (c+1)/J) (measured from vertical); normal at the mid-angle.
        let mid = theta * (1.0 - (c as f64 + 0.5) / j as f64);
        edges.push((mid.sin(), mid.cos(), f_max * half.cos(), FacetKind::Thrust));
    }
    let mut facets = Vec::with_capacity(k * edges.len() + 1);
    for (alpha, beta, gamma, kind) in edges {
        for a in 0..k {
            let phi = std::f64::consts::TAU * a as f64 / k as f64;
            let r = alpha * gauge;
            facets.push(Facet { n: [r * phi.cos(), r * phi.sin(), beta], gamma, kind });
        }
    }
    if uav.min_thrust > 0.0 {
        facets.push(Facet {
            n: [0.0, 0.0, -1.0],
            gamma: -uav.min_thrust / uav.mass,
            kind: FacetKind::MinThrust,
        });
    }
    facets
}

/// Checks a per-axis limit list: `dof` entries, finite, lower < 0 < upper.
pub(crate) fn validate_limits(kind: LimitKind, limits: &[Bounds], dof: usize) -> Result<(), ToppraError> {
    if limits.len() != dof {
        return Err(ToppraError::LimitCount { kind, len: limits.len(), dof });
    }
    for (axis, b) in limits.iter().enumerate() {
        let ok = b.lower.is_finite() && b.upper.is_finite() && b.lower < 0.0 && b.upper > 0.0;
        if !ok {
            return Err(ToppraError::InvalidLimit { kind, axis, lower: b.lower, upper: b.upper });
        }
    }
    Ok(())
}

/// The path's derivatives and velocity bounds at every gridpoint, and the per-stage row layout.
#[derive(Debug, Clone)]
pub(crate) struct StageData<'a> {
    pub s: &'a [f64],
    pub dof: usize,
    /// q'(s_i), `[(N+1) × dof]`.
    pub d1: Vec<f64>,
    /// q''(s_i), `[(N+1) × dof]`.
    pub d2: Vec<f64>,
    /// Upper bound on x = ṡ² at each gridpoint from the velocity limits and the cap.
    pub x_max: Vec<f64>,
    /// The axis whose velocity limit sets `x_max` (`None`: the cap).
    pub x_max_axis: Vec<Option<usize>>,
    pub acceleration: Option<&'a [Bounds]>,
    /// The factor on the acceleration bounds at each gridpoint (empty: 1 everywhere).
    pub acceleration_scale: Vec<f64>,
    pub facets: Vec<Facet>,
    pub position_axes: [usize; 3],
    pub gravity: f64,
    pub interpolation: bool,
}

impl<'a> StageData<'a> {
    /// Evaluates the path at the gridpoints `s` (sorted, inside the spline's interval) and the velocity
    /// bounds there, under `problem`'s limits, path-velocity cap and acceleration scale.
    pub fn new(path: &CubicSpline, s: &'a [f64], problem: &'a crate::Problem) -> StageData<'a> {
        let velocity = problem.velocity.as_deref();
        let acceleration = problem.acceleration.as_deref();
        let uav = problem.uav.as_ref();
        let discretization = problem.discretization;
        let sd_cap = problem.sd_cap.as_slice();
        let acceleration_scale = problem.acceleration_scale.as_slice();
        let dof = path.dof();
        let points = s.len();
        let mut d1 = vec![0.0; points * dof];
        let mut d2 = vec![0.0; points * dof];
        let mut segment = 0;
        let segments = path.knots().len().saturating_sub(1);
        for (i, &si) in s.iter().enumerate() {
            // Gridpoints increase: walk the segment forward instead of searching.
            while segment + 1 < segments && path.knots().get(segment + 1).is_some_and(|&k| k <= si) {
                segment += 1;
            }
            let range = i * dof..(i + 1) * dof;
            path.derivatives_on_segment(segment, si, &mut d1[range.clone()], &mut d2[range]);
        }

        let cap = MAX_PATH_VELOCITY * MAX_PATH_VELOCITY;
        let mut x_max = vec![cap; points];
        let mut x_max_axis = vec![None; points];
        if let Some(v) = velocity {
            for i in 0..points {
                let mut best = cap;
                let mut who = None;
                for (axis, b) in v.iter().enumerate() {
                    let dq = d1[i * dof + axis];
                    // q̇ = q' ṡ within [lower, upper] and ṡ ≥ 0: ṡ ≤ upper / q' (q' > 0) or lower / q' (q' < 0).
                    let sd = if dq > 0.0 {
                        b.upper / dq
                    } else if dq < 0.0 {
                        b.lower / dq
                    } else {
                        continue;
                    };
                    let x = sd * sd;
                    if x < best {
                        best = x;
                        who = Some(axis);
                    }
                }
                x_max[i] = best;
                x_max_axis[i] = who;
            }
        }
        if !sd_cap.is_empty() {
            for (i, &si) in s.iter().enumerate() {
                let cap = interpolate_cap(sd_cap, si);
                if cap * cap < x_max[i] {
                    x_max[i] = cap * cap;
                    x_max_axis[i] = None;
                }
            }
        }

        let acceleration_scale = if acceleration_scale.is_empty() {
            Vec::new()
        } else {
            s.iter().map(|&si| interpolate_scale(acceleration_scale, si)).collect()
        };
        let (facets, position_axes, gravity) = match uav {
            Some(u) => (flatness_facets(u), u.position_axes, u.gravity),
            None => (Vec::new(), [0, 0, 0], 0.0),
        };
        StageData {
            s,
            dof,
            d1,
            d2,
            x_max,
            x_max_axis,
            acceleration,
            acceleration_scale,
            facets,
            position_axes,
            gravity,
            interpolation: discretization == Discretization::Interpolation,
        }
    }

    /// Number of stages N (intervals).
    pub fn stages(&self) -> usize {
        self.s.len().saturating_sub(1)
    }

    /// Δ_i = s_{i+1} − s_i.
    #[inline]
    pub fn delta(&self, i: usize) -> f64 {
        self.s[i + 1] - self.s[i]
    }

    /// Fills `rows` with stage i's constraints (i < N), in the layout [`describe`](Self::describe) names:
    /// the reachability row `K_lo ≤ x + 2Δ u ≤ K_hi` of gridpoint i+1, the acceleration rows at i (and at
    /// i+1 for interpolation), the flatness facets at i (and at i+1).
    pub fn stage_rows(&self, i: usize, k_next: [f64; 2], rows: &mut Vec<Row>) {
        rows.clear();
        let dof = self.dof;
        let two_delta = 2.0 * self.delta(i);
        rows.push(Row { a: two_delta, b: 1.0, lo: k_next[0], hi: k_next[1] });
        let here = i * dof..(i + 1) * dof;
        let next = (i + 1) * dof..(i + 2) * dof;
        if let Some(acc) = self.acceleration {
            let scale = |at: usize| self.acceleration_scale.get(at).copied().unwrap_or(1.0);
            let f = scale(i);
            for ((b, &a1), &a2) in acc.iter().zip(&self.d1[here.clone()]).zip(&self.d2[here.clone()]) {
                rows.push(Row { a: a1, b: a2, lo: f * b.lower, hi: f * b.upper });
            }
            if self.interpolation {
                let f = scale(i + 1);
                for ((b, &a1), &a2) in acc.iter().zip(&self.d1[next.clone()]).zip(&self.d2[next.clone()]) {
                    rows.push(Row { a: a1 + two_delta * a2, b: a2, lo: f * b.lower, hi: f * b.upper });
                }
            }
        }
        if !self.facets.is_empty() {
            let [ax, ay, az] = self.position_axes;
            let p = |d: &[f64], at: usize| [d[at * dof + ax], d[at * dof + ay], d[at * dof + az]];
            let (p1, p2) = (p(&self.d1, i), p(&self.d2, i));
            self.push_facets(p1, p2, rows);
            if self.interpolation {
                let (q1, q2) = (p(&self.d1, i + 1), p(&self.d2, i + 1));
                let a = [q1[0] + two_delta * q2[0], q1[1] + two_delta * q2[1], q1[2] + two_delta * q2[2]];
                self.push_facets(a, q2, rows);
            }
        }
    }

    /// Rows `(n·a) u + (n·b) x ≤ γ − g n_z` for every facet: f = a u + b x + g e_z.
    fn push_facets(&self, a: [f64; 3], b: [f64; 3], rows: &mut Vec<Row>) {
        for f in &self.facets {
            let n = f.n;
            rows.push(Row {
                a: n[0] * a[0] + n[1] * a[1] + n[2] * a[2],
                b: n[0] * b[0] + n[1] * b[1] + n[2] * b[2],
                lo: f64::NEG_INFINITY,
                hi: f.gamma - self.gravity * n[2],
            });
        }
    }

    /// The box of stage i's LP: x ∈ [0, x_max_i]; u in the range the reachability row and the x box imply
    /// (`(K_lo − x_max)/2Δ ≤ u ≤ K_hi/2Δ`), so the box adds no constraint of its own.
    pub fn stage_box(&self, i: usize, k_next: [f64; 2]) -> super::lp2d::BoxBounds {
        let two_delta = 2.0 * self.delta(i);
        let x_hi = self.x_max[i];
        super::lp2d::BoxBounds { u: [(k_next[0] - x_hi) / two_delta, k_next[1] / two_delta], x: [0.0, x_hi] }
    }

    /// Names the LP constraint `active` of stage i.
    pub fn describe(&self, i: usize, active: Active) -> ConstraintRef {
        let side = |upper: bool| if upper { Side::Upper } else { Side::Lower };
        match active {
            Active::X { upper: true } => match self.x_max_axis.get(i).copied().flatten() {
                Some(axis) => ConstraintRef::Velocity { axis, gridpoint: i },
                None => ConstraintRef::SpeedCap { gridpoint: i },
            },
            Active::X { upper: false } => ConstraintRef::Forward { gridpoint: i },
            Active::U { upper } => ConstraintRef::ControllableSet { gridpoint: i + 1, side: side(upper) },
            Active::Row { index, upper } => {
                if index == 0 {
                    return ConstraintRef::ControllableSet { gridpoint: i + 1, side: side(upper) };
                }
                let mut k = index - 1;
                let acc_rows = if self.acceleration.is_some() { self.dof } else { 0 };
                let per_point = if self.interpolation { 2 } else { 1 };
                if k < acc_rows * per_point {
                    let (gridpoint, axis) = if k < acc_rows { (i, k) } else { (i + 1, k - acc_rows) };
                    return ConstraintRef::Acceleration { axis, gridpoint, side: side(upper) };
                }
                k -= acc_rows * per_point;
                let nf = self.facets.len().max(1);
                let gridpoint = if k < nf { i } else { i + 1 };
                match self.facets.get(k % nf).map(|f| f.kind) {
                    Some(FacetKind::Tilt) => ConstraintRef::Tilt { gridpoint },
                    Some(FacetKind::MinThrust) => ConstraintRef::MinThrust { gridpoint },
                    _ => ConstraintRef::Thrust { gridpoint },
                }
            }
        }
    }
}

/// The path-velocity cap at `s`: linear between the `[s_j, ṡ_max_j]` points, held beyond the ends;
/// non-finite or negative caps count as 0 (no motion), a cap above [`MAX_PATH_VELOCITY`] as that.
pub(crate) fn interpolate_cap(cap: &[[f64; 2]], s: f64) -> f64 {
    let clean = |v: f64| if v.is_nan() { 0.0 } else { v.clamp(0.0, MAX_PATH_VELOCITY) };
    interpolate(cap, s, MAX_PATH_VELOCITY, clean)
}

/// The acceleration factor at `s`: linear between the `[s_j, factor_j]` points, held beyond the ends,
/// clamped to `[0, 1]` (NaN counts as 1: no change).
pub(crate) fn interpolate_scale(scale: &[[f64; 2]], s: f64) -> f64 {
    interpolate(scale, s, 1.0, |v: f64| if v.is_nan() { 1.0 } else { v.clamp(0.0, 1.0) })
}

/// `points` (`[s_j, v_j]`, increasing `s_j`) at `s`, linear between them and held beyond the ends,
/// through `clean`; `empty` without points.
fn interpolate(points: &[[f64; 2]], s: f64, empty: f64, clean: impl Fn(f64) -> f64) -> f64 {
    let (Some(first), Some(last)) = (points.first(), points.last()) else { return empty };
    if s <= first[0] {
        return clean(first[1]);
    }
    if s >= last[0] {
        return clean(last[1]);
    }
    let j = points.partition_point(|p| p[0] <= s).clamp(1, points.len() - 1);
    let ([s0, v0], [s1, v1]) = (points[j - 1], points[j]);
    let f = if s1 > s0 { (s - s0) / (s1 - s0) } else { 1.0 };
    clean(v0 + f * (v1 - v0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every vertex of the polytope lies inside the true thrust/tilt set, and the polytope reaches close
    /// to the true boundary (within the stated approximation loss) in every direction tried.
    #[test]
    fn flatness_polytope_is_an_inner_approximation() {
        let uav = UavLimits { min_thrust: 2.0, ..UavLimits::new(1.5, 30.0, 0.6) };
        let facets = flatness_facets(&uav);
        let f_max = uav.max_thrust / uav.mass;
        let inside_true = |f: [f64; 3]| {
            let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            let rho = (f[0] * f[0] + f[1] * f[1]).sqrt();
            norm <= f_max * (1.0 + 1e-12)
                && f[2] >= uav.min_thrust / uav.mass - 1e-12
                && rho <= f[2] * uav.max_tilt.tan() + 1e-12
        };
        let inside_poly = |f: [f64; 3]| {
            facets.iter().all(|c| c.n[0] * f[0] + c.n[1] * f[1] + c.n[2] * f[2] <= c.gamma + 1e-12)
        };
        // Rays from the hover point: the polytope's extent along each ray is inside the true set and at
        // least (1 − loss) of the true extent.
        let centre = [0.0, 0.0, uav.gravity];
        let loss = 1.0 - (std::f64::consts::PI / 16.0).cos() * (uav.max_tilt / 6.0).cos();
        for i in 0..40 {
            for j in 0..20 {
                let (az, el) =
                    (std::f64::consts::TAU * i as f64 / 40.0, std::f64::consts::PI * (j as f64 + 0.5) / 20.0);
                let dir = [el.sin() * az.cos(), el.sin() * az.sin(), el.cos()];
                let extent = |inside: &dyn Fn([f64; 3]) -> bool| {
                    let (mut lo, mut hi) = (0.0, 100.0);
                    for _ in 0..80 {
                        let mid = 0.5 * (lo + hi);
                        let p =
                            [centre[0] + mid * dir[0], centre[1] + mid * dir[1], centre[2] + mid * dir[2]];
                        if inside(p) { lo = mid } else { hi = mid }
                    }
                    lo
                };
                let (poly, truth) = (extent(&inside_poly), extent(&inside_true));
                assert!(poly <= truth + 1e-9, "polytope leaves the true set along {dir:?}: {poly} > {truth}");
                assert!(
                    poly >= truth * (1.0 - loss) - 1e-9 || truth - poly < 0.05 * f_max,
                    "{dir:?}: {poly} vs {truth}"
                );
            }
        }
        assert!(inside_poly(centre), "hover is inside");
    }

    #[test]
    fn limits_must_straddle_zero() {
        let ok = [Bounds::symmetric(1.0), Bounds { lower: -0.5, upper: 2.0 }];
        assert!(validate_limits(LimitKind::Velocity, &ok, 2).is_ok());
        assert!(matches!(
            validate_limits(LimitKind::Velocity, &ok, 3),
            Err(ToppraError::LimitCount { len: 2, dof: 3, .. })
        ));
        let bad = [Bounds::symmetric(1.0), Bounds { lower: -1.0, upper: 0.0 }];
        assert!(matches!(
            validate_limits(LimitKind::Acceleration, &bad, 2),
            Err(ToppraError::InvalidLimit { axis: 1, .. })
        ));
        let nan = [Bounds::symmetric(f64::NAN)];
        assert!(validate_limits(LimitKind::Acceleration, &nan, 1).is_err());
    }

    #[test]
    fn uav_that_cannot_hover_is_rejected() {
        let uav = UavLimits::new(2.0, 15.0, 0.5);
        assert!(matches!(uav.validate(4), Err(ToppraError::CannotHover { .. })));
        let uav = UavLimits { position_axes: [0, 1, 5], ..UavLimits::new(1.0, 15.0, 0.5) };
        assert!(matches!(uav.validate(4), Err(ToppraError::AxisOutOfRange { axis: 5, .. })));
        assert!(UavLimits::new(1.0, 15.0, 0.5).validate(4).is_ok());
        assert!(UavLimits::new(1.0, 15.0, 1.7).validate(4).is_err());
    }
}
