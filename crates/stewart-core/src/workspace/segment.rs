//! Distance between two segments in space.

use nalgebra::Vector3;

/// The smallest distance between the segments `p0 p1` and `q0 q1` (m): the closest points by
/// the standard clamped parametrization (Ericson, Real-Time Collision Detection, 5.1.9),
/// exact also for parallel and degenerate segments.
pub fn segment_distance(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> f64 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    segment_distance_spanned(p0, &d1, d1.dot(&d1), q0, &d2, d2.dot(&d2))
}

/// [`segment_distance`] of the segments `p0 (p0 + d1)` and `q0 (q0 + d2)` given their spans
/// `d1 = p1 - p0`, `d2 = q1 - q0` and squared lengths `a = d1 . d1`, `e = d2 . d2` (each leg's,
/// once for its five pairs): the same value bit for bit.
#[inline]
pub(crate) fn segment_distance_spanned(
    p0: &Vector3<f64>,
    d1: &Vector3<f64>,
    a: f64,
    q0: &Vector3<f64>,
    d2: &Vector3<f64>,
    e: f64,
) -> f64 {
    let r = p0 - q0;
    let f = d2.dot(&r);
    let eps = 1e-18;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > eps * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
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
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}
