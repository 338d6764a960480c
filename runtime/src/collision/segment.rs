//! Distances from a capsule (a segment swept by a ball) to capsules, balls and cylinders without GJK:
//! the pairs of the self-collision check (links against links and the body) and of links against
//! cylindrical obstacles, which GJK made the planner's most expensive queries.
//!
//! A capsule of radius r around the segment `[a, b]` is at distance `max(d − r, 0)` from a convex set K,
//! where d is the distance from the segment to K. So every function here measures from a segment.
//! Points and segments are in the other shape's frame (parry's conventions: a cylinder's axis is its local
//! y axis, centred at the origin).

use parry3d_f64::math::Vector;

/// Distance (m) between the segments `[p1, q1]` and `[p2, q2]`, exactly (up to rounding): the closest
/// points `p1 + s·d1` and `p2 + t·d2` minimise `|r + s·d1 − t·d2|²` over `[0, 1]²` (Ericson, *Real-Time
/// Collision Detection*, Morgan Kaufmann 2005, §5.1.9, with its treatment of degenerate segments and of
/// parallel ones).
pub(crate) fn segment_segment_distance(p1: Vector, q1: Vector, p2: Vector, q2: Vector) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    const EPS: f64 = 1e-24;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            // Parallel segments (denominator 0): any s works; take 0.
            let mut s = if denom > EPS * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).length()
}

/// Distance (m) from the point `p` to the segment `[a, b]`.
pub(crate) fn point_segment_distance(p: Vector, a: Vector, b: Vector) -> f64 {
    let d = b - a;
    let len2 = d.dot(d);
    let t = if len2 > 0.0 { ((p - a).dot(d) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (a + d * t - p).length()
}

/// Squared distance (m²) from the point `p` to the solid cylinder of radius `radius` and half height
/// `half_height` about the y axis, `max(ρ − R, 0)² + max(|y| − h, 0)²` with `ρ = √(x² + z²)`, and its
/// derivative along `direction`: `2·[max(ρ − R, 0)·(x·dx + z·dz)/ρ + max(|y| − h, 0)·sign(y)·dy]`
/// (continuous: each term vanishes where its excess does).
#[inline]
fn point_cylinder_distance2(p: Vector, direction: Vector, radius: f64, half_height: f64) -> (f64, f64) {
    let rho = (p.x * p.x + p.z * p.z).sqrt();
    let radial = (rho - radius).max(0.0);
    let axial = (p.y.abs() - half_height).max(0.0);
    let mut slope = 0.0;
    if radial > 0.0 {
        slope += radial * (p.x * direction.x + p.z * direction.z) / rho;
    }
    if axial > 0.0 {
        slope += axial * p.y.signum() * direction.y;
    }
    (radial * radial + axial * axial, 2.0 * slope)
}

/// Most root-finding steps of [`segment_cylinder_distance`].
const MAX_STEPS: usize = 64;

/// The bound of [`segment_cylinder_distance`] is within this of the exact distance (m) (unless the step
/// limit ends the search first, which leaves a looser but still valid bound).
const BOUND_SLACK: f64 = 1e-10;

/// A lower bound (m) of the distance from the segment `[a, b]` to the solid cylinder of `radius` and
/// `half_height` about the y axis, within [`BOUND_SLACK`] of the exact distance.
///
/// The squared distance `f(t)` from `a + t·(b − a)` to a convex set is convex and (for a cylinder) C¹ in
/// t, so its minimum over `[0, 1]` is at an end where the slope `f'` does not change sign, or at the
/// root of the non-decreasing `f'`, found by regula falsi with the Illinois modification (Dowell &
/// Jarratt, BIT 1971) in a bracket `[lo, hi]` that always holds the minimiser. At the last evaluated t,
/// convexity gives `f(x) ≥ f(t) + f'(t)·(x − t)` for every x, so `min f ≥ f(t) + min(f'(t)·(lo − t),
/// f'(t)·(hi − t))`; the bound returned is the square root of that.
pub(crate) fn segment_cylinder_distance(a: Vector, b: Vector, radius: f64, half_height: f64) -> f64 {
    let d = b - a;
    let eval = |t: f64| point_cylinder_distance2(a + d * t, d, radius, half_height);
    let (f0, g0) = eval(0.0);
    if f0 <= 0.0 {
        return 0.0;
    }
    if g0 >= 0.0 {
        return f0.sqrt();
    }
    let (f1, g1) = eval(1.0);
    if f1 <= 0.0 {
        return 0.0;
    }
    if g1 <= 0.0 {
        return f1.sqrt();
    }
    // g(lo) < 0 < g(hi): the minimiser is inside.
    let (mut lo, mut hi, mut g_lo, mut g_hi) = (0.0f64, 1.0f64, g0, g1);
    let mut last_side = 0i8;
    let mut bound = 0.0f64;
    for _ in 0..MAX_STEPS {
        let mut t = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
        if !(t > lo && t < hi) {
            t = 0.5 * (lo + hi);
        }
        let (ft, gt) = eval(t);
        if ft <= 0.0 {
            return 0.0;
        }
        if gt < 0.0 {
            lo = t;
            g_lo = gt;
            if last_side == -1 {
                g_hi *= 0.5;
            }
            last_side = -1;
        } else if gt > 0.0 {
            hi = t;
            g_hi = gt;
            if last_side == 1 {
                g_lo *= 0.5;
            }
            last_side = 1;
        } else {
            return ft.sqrt();
        }
        let tangent = ft + (gt * (lo - t)).min(gt * (hi - t));
        bound = bound.max(tangent);
        let upper = ft.sqrt();
        if upper - bound.max(0.0).sqrt() <= BOUND_SLACK {
            break;
        }
    }
    bound.max(0.0).sqrt().min(f0.sqrt()).min(f1.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::unit_f64;
    use rand_chacha::ChaCha8Rng;
    use rand_chacha::rand_core::SeedableRng;

    fn brute_force(a: Vector, b: Vector, distance: impl Fn(Vector) -> f64) -> f64 {
        // Dense sampling then ternary refinement of the convex function along the segment.
        let f = |t: f64| distance(a + (b - a) * t);
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..300 {
            let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if f(m1) <= f(m2) { hi = m2 } else { lo = m1 }
        }
        f(0.5 * (lo + hi)).min(f(0.0)).min(f(1.0))
    }

    fn random_point(rng: &mut ChaCha8Rng, scale: f64) -> Vector {
        let mut r = || scale * (2.0 * unit_f64(rng) - 1.0);
        Vector::new(r(), r(), r())
    }

    #[test]
    fn segment_segment_distance_matches_a_nested_search() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for i in 0..2000 {
            let (p1, q1, p2) =
                (random_point(&mut rng, 1.0), random_point(&mut rng, 1.0), random_point(&mut rng, 1.0));
            // Every tenth pair parallel, every tenth second segment a point.
            let q2 = match i % 10 {
                0 => p2 + (q1 - p1) * 0.7,
                1 => p2,
                _ => random_point(&mut rng, 1.0),
            };
            let exact = segment_segment_distance(p1, q1, p2, q2);
            let reference = brute_force(p1, q1, |x| point_segment_distance(x, p2, q2));
            assert!((exact - reference).abs() < 1e-9, "pair {i}: {exact} vs {reference}");
        }
    }

    #[test]
    fn segment_cylinder_distance_is_a_tight_lower_bound() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let (radius, half_height) = (0.43, 0.05);
        for i in 0..3000 {
            let a = random_point(&mut rng, 0.8);
            let b = if i % 7 == 0 { a } else { random_point(&mut rng, 0.8) };
            let bound = segment_cylinder_distance(a, b, radius, half_height);
            let reference = brute_force(a, b, |x| {
                point_cylinder_distance2(x, Vector::ZERO, radius, half_height).0.sqrt()
            });
            assert!(bound <= reference + 1e-12, "pair {i}: bound {bound} above {reference}");
            assert!(bound >= reference - 1e-9, "pair {i}: bound {bound} far below {reference}");
        }
    }
}
