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
/// `half_height` about the y axis: `max(ρ − R, 0)² + max(|y| − h, 0)²` with `ρ = √(x² + z²)`.
#[inline]
fn point_cylinder_distance2(p: Vector, radius: f64, half_height: f64) -> f64 {
    let radial = ((p.x * p.x + p.z * p.z).sqrt() - radius).max(0.0);
    let axial = (p.y.abs() - half_height).max(0.0);
    radial * radial + axial * axial
}

/// Most golden-section steps of [`segment_cylinder_distance`]: the bracket shrinks to 0.618⁴⁸ ≈ 1e-10 of
/// the segment.
const GOLDEN_STEPS: usize = 48;

/// The search stops once the bound is within this of the exact distance (m).
const BOUND_SLACK: f64 = 1e-10;

/// A lower bound (m) of the distance from the segment `[a, b]` to the solid cylinder of `radius` and
/// `half_height` about the y axis, below the exact distance by at most `max(1e-10 m, 1e-10·|b − a|)`.
///
/// The distance `f(t)` from `a + t·(b − a)` to a convex set is convex in t and `|b − a|`-Lipschitz.
/// Golden-section search (Kiefer 1953) keeps the minimiser inside a bracket `[lo, hi]`, so for any m in
/// it `min f ≥ f(m) − |b − a|·(hi − lo)`; the bound returned is that, at the best point evaluated.
pub(crate) fn segment_cylinder_distance(a: Vector, b: Vector, radius: f64, half_height: f64) -> f64 {
    let d = b - a;
    // The search compares squared distances (same order, no square root per step).
    let f2 = |t: f64| point_cylinder_distance2(a + d * t, radius, half_height);
    let (f0, f1) = (f2(0.0), f2(1.0));
    if f0 <= 0.0 || f1 <= 0.0 {
        return 0.0;
    }
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let (mut y1, mut y2) = (f2(x1), f2(x2));
    let length = d.length();
    for _ in 0..GOLDEN_STEPS {
        if length * (hi - lo) <= BOUND_SLACK {
            break;
        }
        if y1 <= y2 {
            hi = x2;
            x2 = x1;
            y2 = y1;
            x1 = hi - INV_PHI * (hi - lo);
            y1 = f2(x1);
        } else {
            lo = x1;
            x1 = x2;
            y1 = y2;
            x2 = lo + INV_PHI * (hi - lo);
            y2 = f2(x2);
        }
        if y1 <= 0.0 || y2 <= 0.0 {
            return 0.0;
        }
    }
    // The minimiser lies in [lo, hi], and so do x1 and x2.
    let inner = (y1.min(y2).sqrt() - length * (hi - lo)).max(0.0);
    // An end point may be lower still (f monotone on [0, 1]): then that end is the exact minimum.
    inner.min(f0.sqrt()).min(f1.sqrt())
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
            let (p1, q1, p2) = (random_point(&mut rng, 1.0), random_point(&mut rng, 1.0), random_point(&mut rng, 1.0));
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
            let reference = brute_force(a, b, |x| point_cylinder_distance2(x, radius, half_height).sqrt());
            assert!(bound <= reference + 1e-12, "pair {i}: bound {bound} above {reference}");
            assert!(bound >= reference - 1e-9, "pair {i}: bound {bound} far below {reference}");
        }
    }
}
