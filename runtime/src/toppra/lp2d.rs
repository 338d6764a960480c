//! An exact incremental linear program in two variables (Seidel's algorithm), TOPP-RA's per-stage solver.
//!
//! Problem, in the stage variables (u, x) = (s̈, ṡ²):
//!
//! ```text
//! maximise   c_u·u + c_x·x
//! subject to lo_j ≤ a_j·u + b_j·x ≤ hi_j     (rows, either side may be infinite)
//!            u_lo ≤ u ≤ u_hi,  x_lo ≤ x ≤ x_hi (a finite box, so the problem is bounded)
//! ```
//!
//! Seidel, "Small-dimensional linear programming and convex hulls made easy", Discrete Comput. Geom. 6
//! (1991): start at the box corner that is optimal for the objective and add the rows one by one. While the
//! current optimum satisfies a new row it stays optimal; otherwise the new optimum lies on that row's
//! boundary line, where a one-variable LP over the rows added so far finds it. toppra
//! (`solverwrapper/cy_seidel_solverwrapper.pyx`, `cpp/src/toppra/solver/seidel.cpp`) uses the same method
//! with a warm start; so does this one: the two rows active at the previous stage's optimum are added first,
//! so that on a smooth path almost every other row is only checked, never re-solved.
//!
//! Guards (each is tested): rows with a = b = 0 are checked, never divided by; rows parallel to the
//! current line are checked for consistency instead of producing infinite bounds; an interval that is
//! empty only by rounding (`t_lo > t_hi` by ≤ 1e-10 of the magnitudes, e.g. a controllable set shrunk to
//! one point) is taken as the point in its middle; a genuinely empty one reports the three constraints that
//! conflict.

/// One two-sided row `lo ≤ a·u + b·x ≤ hi`. Use `f64::NEG_INFINITY` / `f64::INFINITY` for a missing side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub a: f64,
    pub b: f64,
    pub lo: f64,
    pub hi: f64,
}

/// The finite box `u ∈ [u[0], u[1]]`, `x ∈ [x[0], x[1]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxBounds {
    pub u: [f64; 2],
    pub x: [f64; 2],
}

/// A constraint of the LP, as solutions and infeasibility certificates name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Active {
    /// Row `index`, its upper (`hi`) or lower (`lo`) side.
    Row { index: usize, upper: bool },
    /// The box bound on u.
    U { upper: bool },
    /// The box bound on x.
    X { upper: bool },
}

/// An optimum and the (at most two) constraints active there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    pub u: f64,
    pub x: f64,
    pub active: [Option<Active>; 2],
}

/// The LP has no feasible point: these constraints (one to three) have no common point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Infeasible {
    pub conflict: [Option<Active>; 3],
}

/// Row indices to add first (the previous optimum's active rows); `usize::MAX` for none. Updated by each
/// successful solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WarmStart(pub [usize; 2]);

impl Default for WarmStart {
    fn default() -> Self {
        WarmStart([usize::MAX; 2])
    }
}

/// Relative tolerance for "the current optimum satisfies a row".
const SATISFY_TOL: f64 = 1e-12;
/// Relative tolerance for "a row is parallel to the current line".
const PARALLEL_TOL: f64 = 1e-12;
/// Relative tolerance for "an interval is empty only by rounding".
const EMPTY_TOL: f64 = 1e-10;

/// Solves the LP: maximises `objective[0]·u + objective[1]·x`.
///
/// The box must be finite with `lo ≤ hi` up to rounding (a box inverted by more than the tolerance is
/// reported infeasible). Runs in expected O(n) for a random row order and, with a good [`WarmStart`],
/// O(n) checks plus two small one-variable LPs.
pub fn maximize(
    rows: &[Row],
    bounds: BoxBounds,
    objective: [f64; 2],
    warm: &mut WarmStart,
) -> Result<Solution, Infeasible> {
    let mut bounds = bounds;
    bounds.u = checked_interval(bounds.u, Active::U { upper: false }, Active::U { upper: true })?;
    bounds.x = checked_interval(bounds.x, Active::X { upper: false }, Active::X { upper: true })?;

    let (mut u, u_active) = corner(bounds.u, objective[0]);
    let (mut x, x_active) = corner(bounds.x, objective[1]);
    let mut active = [u_active.map(|upper| Active::U { upper }), x_active.map(|upper| Active::X { upper })];

    let n = rows.len();
    let hints = [warm.0[0], warm.0[1]];
    let hint_count = if hints[0] < n && hints[1] < n && hints[0] != hints[1] {
        2
    } else if hints[0] < n {
        1
    } else {
        0
    };
    let order = Order { hints, hint_count, n };

    let mut pos = 0;
    while let Some(j) = order.at(pos) {
        let row = rows[j];
        let s = row.a * u + row.b * x;
        let target = if s > row.hi {
            let tol = SATISFY_TOL * ((row.a * u).abs() + (row.b * x).abs() + row.hi.abs());
            (s - row.hi > tol).then_some((row.hi, true))
        } else if s < row.lo {
            let tol = SATISFY_TOL * ((row.a * u).abs() + (row.b * x).abs() + row.lo.abs());
            (row.lo - s > tol).then_some((row.lo, false))
        } else {
            None
        };
        if let Some((r, upper)) = target {
            let line = Active::Row { index: j, upper };
            let (nu, nx, other) = solve_on_line(rows, &order, pos, bounds, objective, row, r, line, (u, x))?;
            u = nu;
            x = nx;
            active = [Some(line), other];
        }
        pos += 1;
    }

    let rows_of = active.map(|a| match a {
        Some(Active::Row { index, .. }) => index,
        _ => usize::MAX,
    });
    if rows_of[0] != usize::MAX {
        warm.0 = rows_of;
    }
    Ok(Solution { u, x, active })
}

/// The largest u with `lo_j ≤ a_j·u + b_j·x ≤ hi_j` for the given fixed x and `u ∈ [u_bounds[0],
/// u_bounds[1]]`: the forward pass's one-variable LP. Returns u and the constraint that bounds it.
///
/// An interval empty only by rounding returns its midpoint; rows independent of u (|a| ≈ 0) must hold at
/// x up to the tolerance or they are reported.
pub fn max_u_at(rows: &[Row], x: f64, u_bounds: [f64; 2]) -> Result<(f64, Option<Active>), Infeasible> {
    let mut t_lo = u_bounds[0];
    let mut t_hi = u_bounds[1];
    let mut who_lo = Some(Active::U { upper: false });
    let mut who_hi = Some(Active::U { upper: true });
    for (index, row) in rows.iter().enumerate() {
        let bx = row.b * x;
        let scale = row.a.abs() + row.b.abs();
        if row.a.abs() > PARALLEL_TOL * scale {
            let inv = 1.0 / row.a;
            let (from_hi, from_lo) = ((row.hi - bx) * inv, (row.lo - bx) * inv);
            let (upper_bound, upper_is_hi, lower_bound) =
                if row.a > 0.0 { (from_hi, true, from_lo) } else { (from_lo, false, from_hi) };
            if upper_bound < t_hi {
                t_hi = upper_bound;
                who_hi = Some(Active::Row { index, upper: upper_is_hi });
            }
            if lower_bound > t_lo {
                t_lo = lower_bound;
                who_lo = Some(Active::Row { index, upper: !upper_is_hi });
            }
        } else {
            let tol = EMPTY_TOL * (bx.abs() + row.hi.abs().min(row.lo.abs())) + 1e-300;
            if bx > row.hi + tol || bx < row.lo - tol {
                let upper = bx > row.hi;
                return Err(Infeasible { conflict: [Some(Active::Row { index, upper }), None, None] });
            }
        }
    }
    if t_lo > t_hi {
        if t_lo - t_hi > empty_tol(t_lo, t_hi) {
            return Err(Infeasible { conflict: [who_lo, who_hi, None] });
        }
        return Ok((0.5 * (t_lo + t_hi), who_hi));
    }
    Ok((t_hi, who_hi))
}

/// The order rows are added in: the warm-start rows first, then every other row in index order.
struct Order {
    hints: [usize; 2],
    hint_count: usize,
    n: usize,
}

impl Order {
    /// The row added at position `pos`, or `None` past the end.
    #[inline]
    fn at(&self, pos: usize) -> Option<usize> {
        if pos < self.hint_count {
            return Some(self.hints[pos]);
        }
        // Position among the non-hint rows, then skip over the hint indices below it.
        let mut j = pos - self.hint_count;
        let (h0, h1) = self.sorted_hints();
        if j >= h0 {
            j += 1;
        }
        if j >= h1 {
            j += 1;
        }
        (j < self.n).then_some(j)
    }

    #[inline]
    fn sorted_hints(&self) -> (usize, usize) {
        match self.hint_count {
            0 => (usize::MAX, usize::MAX),
            1 => (self.hints[0], usize::MAX),
            _ => (self.hints[0].min(self.hints[1]), self.hints[0].max(self.hints[1])),
        }
    }
}

/// The optimal box corner for one variable: the upper bound for a positive objective coefficient, the lower
/// one for a negative coefficient, and 0 clamped into the bounds for a zero one.
fn corner(b: [f64; 2], c: f64) -> (f64, Option<bool>) {
    if c > 0.0 {
        (b[1], Some(true))
    } else if c < 0.0 {
        (b[0], Some(false))
    } else {
        (0.0f64.clamp(b[0], b[1]), None)
    }
}

/// A finite interval `[lo, hi]`; one inverted only by rounding becomes the point in its middle.
fn checked_interval(b: [f64; 2], lo_c: Active, hi_c: Active) -> Result<[f64; 2], Infeasible> {
    if !(b[0].is_finite() && b[1].is_finite()) || b[0] > b[1] + empty_tol(b[0], b[1]) {
        return Err(Infeasible { conflict: [Some(lo_c), Some(hi_c), None] });
    }
    if b[0] > b[1] {
        let mid = 0.5 * (b[0] + b[1]);
        return Ok([mid, mid]);
    }
    Ok(b)
}

fn empty_tol(lo: f64, hi: f64) -> f64 {
    EMPTY_TOL * (lo.abs() + hi.abs()) + 1e-300
}

/// The one-variable LP on the line `row.a·u + row.b·x = r`, over the box and the rows added before
/// position `pos`. Returns the new optimum and the constraint that fixes it on the line.
#[allow(clippy::too_many_arguments)]
fn solve_on_line(
    rows: &[Row],
    order: &Order,
    pos: usize,
    bounds: BoxBounds,
    objective: [f64; 2],
    row: Row,
    r: f64,
    line: Active,
    previous: (f64, f64),
) -> Result<(f64, f64, Option<Active>), Infeasible> {
    let n2 = row.a * row.a + row.b * row.b;
    if !(n2 > 0.0) || !n2.is_finite() {
        // a = b = 0 and the row is violated: 0 is outside [lo, hi].
        return Err(Infeasible { conflict: [Some(line), None, None] });
    }
    // Points of the line: p0 + t·d, p0 the foot of the origin, d the unit direction.
    let p0 = (row.a * r / n2, row.b * r / n2);
    let inv_norm = 1.0 / n2.sqrt();
    let d = (-row.b * inv_norm, row.a * inv_norm);

    let mut t_lo = f64::NEG_INFINITY;
    let mut t_hi = f64::INFINITY;
    let mut who_lo: Option<Active> = None;
    let mut who_hi: Option<Active> = None;

    // One constraint lo ≤ α t + β ≤ hi on the line parameter t.
    let mut bound = |alpha: f64, beta: f64, lo: f64, hi: f64, scale: f64, lo_c: Active, hi_c: Active| {
        if alpha.abs() > PARALLEL_TOL * scale {
            let inv = 1.0 / alpha;
            let (from_hi, from_lo) = ((hi - beta) * inv, (lo - beta) * inv);
            let (up, up_c, down, down_c) =
                if alpha > 0.0 { (from_hi, hi_c, from_lo, lo_c) } else { (from_lo, lo_c, from_hi, hi_c) };
            if up < t_hi {
                t_hi = up;
                who_hi = Some(up_c);
            }
            if down > t_lo {
                t_lo = down;
                who_lo = Some(down_c);
            }
            Ok(())
        } else {
            // Parallel to the line: it holds everywhere on it or nowhere.
            let tol = EMPTY_TOL * (beta.abs() + hi.abs().min(lo.abs())) + 1e-300;
            if beta > hi + tol {
                Err(Infeasible { conflict: [Some(line), Some(hi_c), None] })
            } else if beta < lo - tol {
                Err(Infeasible { conflict: [Some(line), Some(lo_c), None] })
            } else {
                Ok(())
            }
        }
    };

    bound(d.0, p0.0, bounds.u[0], bounds.u[1], 1.0, Active::U { upper: false }, Active::U { upper: true })?;
    bound(d.1, p0.1, bounds.x[0], bounds.x[1], 1.0, Active::X { upper: false }, Active::X { upper: true })?;
    for k_pos in 0..pos {
        let Some(k) = order.at(k_pos) else { break };
        let rk = rows[k];
        let alpha = rk.a * d.0 + rk.b * d.1;
        let beta = rk.a * p0.0 + rk.b * p0.1;
        bound(
            alpha,
            beta,
            rk.lo,
            rk.hi,
            rk.a.abs() + rk.b.abs(),
            Active::Row { index: k, upper: false },
            Active::Row { index: k, upper: true },
        )?;
    }

    let t = if t_lo > t_hi {
        let scale = t_lo.abs() + t_hi.abs() + p0.0.abs() + p0.1.abs();
        if t_lo - t_hi > EMPTY_TOL * scale + 1e-300 {
            return Err(Infeasible { conflict: [Some(line), who_lo, who_hi] });
        }
        0.5 * (t_lo + t_hi)
    } else {
        let slope = objective[0] * d.0 + objective[1] * d.1;
        let tie = 1e-14 * (objective[0].abs() + objective[1].abs());
        if slope > tie {
            t_hi
        } else if slope < -tie {
            t_lo
        } else {
            // The objective is constant on the line: stay as close to the previous optimum as allowed.
            let t_prev = (previous.0 - p0.0) * d.0 + (previous.1 - p0.1) * d.1;
            t_prev.clamp(t_lo, t_hi)
        }
    };
    if !t.is_finite() {
        // Only reachable with a non-finite box, which `maximize` rejects; report rather than propagate.
        return Err(Infeasible { conflict: [Some(line), who_lo, who_hi] });
    }
    let who = if t == t_hi {
        who_hi
    } else if t == t_lo {
        who_lo
    } else {
        None
    };
    Ok((p0.0 + t * d.0, p0.1 + t * d.1, who))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn rect() -> BoxBounds {
        BoxBounds { u: [-10.0, 10.0], x: [0.0, 10.0] }
    }

    #[test]
    fn box_only_returns_the_corner() {
        let s = maximize(&[], rect(), [1.0, 1.0], &mut WarmStart::default()).unwrap();
        assert_eq!((s.u, s.x), (10.0, 10.0));
        let s = maximize(&[], rect(), [0.0, -1.0], &mut WarmStart::default()).unwrap();
        assert_eq!((s.u, s.x), (0.0, 0.0));
    }

    #[test]
    fn two_rows_meet_at_their_intersection() {
        // x ≤ 2 + u and x ≤ 4 − u: max x at u = 1, x = 3.
        let rows = [
            Row { a: -1.0, b: 1.0, lo: f64::NEG_INFINITY, hi: 2.0 },
            Row { a: 1.0, b: 1.0, lo: f64::NEG_INFINITY, hi: 4.0 },
        ];
        let mut warm = WarmStart::default();
        let s = maximize(&rows, rect(), [0.0, 1.0], &mut warm).unwrap();
        assert!((s.u - 1.0).abs() < 1e-14 && (s.x - 3.0).abs() < 1e-14, "{s:?}");
        assert_eq!(warm.0.iter().filter(|&&i| i < 2).count(), 2);
        // Warm-started, the same answer.
        let s2 = maximize(&rows, rect(), [0.0, 1.0], &mut warm).unwrap();
        assert_eq!((s.u, s.x), (s2.u, s2.x));
    }

    #[test]
    fn infeasible_names_the_conflict() {
        // x ≥ 3 and x ≤ 2 (through u-free rows) and the box.
        let rows = [
            Row { a: 0.0, b: 1.0, lo: 3.0, hi: f64::INFINITY },
            Row { a: 0.0, b: 1.0, lo: f64::NEG_INFINITY, hi: 2.0 },
        ];
        let e = maximize(&rows, rect(), [0.0, 1.0], &mut WarmStart::default()).unwrap_err();
        let named: Vec<_> = e.conflict.iter().flatten().collect();
        assert!(named.contains(&&Active::Row { index: 1, upper: true }), "{e:?}");
        assert!(named.contains(&&Active::Row { index: 0, upper: false }), "{e:?}");
    }

    #[test]
    fn degenerate_zero_row_is_checked_not_divided() {
        let ok = [Row { a: 0.0, b: 0.0, lo: -1.0, hi: 1.0 }];
        assert!(maximize(&ok, rect(), [0.0, 1.0], &mut WarmStart::default()).is_ok());
        let bad = [Row { a: 0.0, b: 0.0, lo: 1.0, hi: 2.0 }];
        let e = maximize(&bad, rect(), [0.0, 1.0], &mut WarmStart::default()).unwrap_err();
        assert_eq!(e.conflict[0], Some(Active::Row { index: 0, upper: false }));
    }

    #[test]
    fn point_sets_empty_only_by_rounding_are_feasible() {
        // The controllable set of the next stage is one point x + 2Δu = K, shrunk by one ulp, as the
        // backward pass produces it when K_{i+1} = [k, k·(1 − 1e-16)].
        let k = 0.3;
        let delta = 0.01;
        let rows = [Row { a: 2.0 * delta, b: 1.0, lo: k, hi: k * (1.0 - 1e-16) }];
        let s = maximize(&rows, BoxBounds { u: [-100.0, 100.0], x: [0.0, 1.0] }, [0.0, 1.0], &mut WarmStart::default())
            .unwrap();
        assert!((s.x + 2.0 * delta * s.u - k).abs() < 1e-14);
        // Two rows meeting in one point, both sides rounded the wrong way.
        let rows = [
            Row { a: 1.0, b: 1.0, lo: 1.0 + 1e-16, hi: 1.0 },
            Row { a: 1.0, b: -1.0, lo: 0.0, hi: -1e-17 },
        ];
        let s = maximize(&rows, rect(), [0.0, 1.0], &mut WarmStart::default()).unwrap();
        assert!((s.u - 0.5).abs() < 1e-12 && (s.x - 0.5).abs() < 1e-12, "{s:?}");
        // A box inverted by rounding.
        let b = BoxBounds { u: [1.0 + 1e-16, 1.0], x: [0.0, 1.0] };
        assert!(maximize(&[], b, [1.0, 1.0], &mut WarmStart::default()).is_ok());
    }

    #[test]
    fn tiny_x_stays_exact() {
        // Constraints at ṡ² ≈ 1e-20 (the path ends): x ≤ 1e-20 − 1e-3 u, x ≤ 1e-20 + 1e-3 u.
        let rows = [
            Row { a: 1e-3, b: 1.0, lo: f64::NEG_INFINITY, hi: 1e-20 },
            Row { a: -1e-3, b: 1.0, lo: f64::NEG_INFINITY, hi: 1e-20 },
        ];
        let s = maximize(&rows, BoxBounds { u: [-1.0, 1.0], x: [0.0, 1.0] }, [0.0, 1.0], &mut WarmStart::default())
            .unwrap();
        assert!((s.x - 1e-20).abs() < 1e-35, "{s:?}");
        assert!(s.u.abs() < 1e-30);
    }

    #[test]
    fn max_u_at_fixed_x() {
        let rows = [
            Row { a: 1.0, b: 1.0, lo: -1.0, hi: 2.0 },
            Row { a: -2.0, b: 0.5, lo: -3.0, hi: 1.0 },
            Row { a: 0.0, b: 1.0, lo: 0.0, hi: 5.0 },
        ];
        let (u, who) = max_u_at(&rows, 1.0, [-10.0, 10.0]).unwrap();
        // Row 0: u ≤ 1; row 1: -2u ≥ -3.5 → u ≤ 1.75.
        assert!((u - 1.0).abs() < 1e-15);
        assert_eq!(who, Some(Active::Row { index: 0, upper: true }));
        assert!(max_u_at(&rows, 6.0, [-10.0, 10.0]).is_err());
    }

    /// The same LP through clarabel (an interior-point conic solver): `min −c·v  s.t.  G v ≤ h`.
    fn clarabel_optimum(rows: &[Row], b: BoxBounds, c: [f64; 2]) -> Option<(f64, f64)> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
        };
        let mut g: Vec<[f64; 2]> = Vec::new();
        let mut h = Vec::new();
        for r in rows {
            if r.hi.is_finite() {
                g.push([r.a, r.b]);
                h.push(r.hi);
            }
            if r.lo.is_finite() {
                g.push([-r.a, -r.b]);
                h.push(-r.lo);
            }
        }
        for (row, rhs) in [
            ([1.0, 0.0], b.u[1]),
            ([-1.0, 0.0], -b.u[0]),
            ([0.0, 1.0], b.x[1]),
            ([0.0, -1.0], -b.x[0]),
        ] {
            g.push(row);
            h.push(rhs);
        }
        let m = g.len();
        let dense: Vec<Vec<f64>> = g.iter().map(|r| r.to_vec()).collect();
        let a = CscMatrix::from(&dense);
        let p = CscMatrix::<f64>::zeros((2, 2));
        let q = [-c[0], -c[1]];
        let cones = [NonnegativeConeT(m)];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-12)
            .tol_gap_rel(1e-12)
            .tol_feas(1e-12)
            .build()
            .unwrap();
        let mut solver = DefaultSolver::new(&p, &q, &a, &h, &cones, settings).unwrap();
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                Some((solver.solution.x[0], solver.solution.x[1]))
            }
            _ => None,
        }
    }

    /// Random LPs of the TOPP-RA shape (rows through a region around a random point, some one-sided),
    /// feasible and infeasible, checked against clarabel: same feasibility verdict and the same optimal
    /// value to 1e-7 (relative), and our optimum satisfies every constraint to 1e-9.
    #[test]
    fn matches_clarabel_on_random_instances() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut feasible, mut infeasible) = (0, 0);
        let mut warm = WarmStart::default();
        for case in 0..600 {
            let n = rng.random_range(1..30);
            let centre = (rng.random_range(-2.0..2.0), rng.random_range(0.0..2.0));
            let mut rows = Vec::with_capacity(n);
            for _ in 0..n {
                let ang: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let scale = 10f64.powf(rng.random_range(-2.0..2.0));
                let (a, b) = (ang.cos() * scale, ang.sin() * scale);
                let at = a * centre.0 + b * centre.1;
                // Every third case shifts rows so that the centre is cut off, making some infeasible.
                let shift = if case % 3 == 0 { rng.random_range(-1.0..0.3) } else { rng.random_range(0.05..1.0) };
                let width = rng.random_range(0.0..2.0) * scale;
                let hi = at + shift * scale;
                let lo = if rng.random_bool(0.5) { hi - width - 0.01 * scale } else { f64::NEG_INFINITY };
                rows.push(Row { a, b, lo, hi });
            }
            let bounds = BoxBounds {
                u: [centre.0 - rng.random_range(0.5..5.0), centre.0 + rng.random_range(0.5..5.0)],
                x: [0.0, centre.1 + rng.random_range(0.5..5.0)],
            };
            let ang: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let c = [ang.cos(), ang.sin()];
            let ours = maximize(&rows, bounds, c, &mut warm);
            let oracle = clarabel_optimum(&rows, bounds, c);
            match (ours, oracle) {
                (Ok(s), Some((u, x))) => {
                    feasible += 1;
                    let (ov, cv) = (c[0] * s.u + c[1] * s.x, c[0] * u + c[1] * x);
                    let mag = 1.0 + u.abs() + x.abs();
                    assert!((ov - cv).abs() <= 1e-7 * mag, "case {case}: ours {ov} at {s:?}, clarabel {cv} at ({u}, {x})");
                    for (k, r) in rows.iter().enumerate() {
                        let v = r.a * s.u + r.b * s.x;
                        let tol = 1e-9 * (1.0 + r.a.abs() + r.b.abs()) * mag;
                        assert!(v <= r.hi + tol && v >= r.lo - tol, "case {case}: row {k} violated: {v} vs [{}, {}]", r.lo, r.hi);
                    }
                    assert!(s.u >= bounds.u[0] - 1e-12 && s.u <= bounds.u[1] + 1e-12);
                    assert!(s.x >= bounds.x[0] - 1e-12 && s.x <= bounds.x[1] + 1e-12);
                }
                (Err(_), None) => infeasible += 1,
                (ours, oracle) => panic!("case {case}: verdicts differ: ours {ours:?}, clarabel {oracle:?}"),
            }
        }
        assert!(feasible > 100 && infeasible > 50, "feasible {feasible}, infeasible {infeasible}");
    }
}
