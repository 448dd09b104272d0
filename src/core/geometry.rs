//! Plane geometry kernels shared by the stages: lengths, the crossing of a segment with a
//! circle, and the eigenvalues of a symmetric 2 x 2 tensor.
//!
//! Every kernel uses IEEE-exact operations only (+, -, *, /, sqrt, which are correctly
//! rounded on every platform) and no libm call such as `f64::hypot`, whose rounding may
//! differ between platforms: the packings, networks and tables are then bit-identical on
//! every machine.

/// Euclidean length sqrt(x^2 + y^2).
///
/// Not `f64::hypot`: that calls the platform's libm, which may round differently between
/// machines. The squares overflow only for |x| or |y| above about 1e154, far beyond any
/// length or tensor entry of this crate.
pub fn length(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// Distance between the points `a` and `b`.
pub fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    length(b[0] - a[0], b[1] - a[1])
}

/// Where the line through the segment from `p` to `q` crosses the circle of centre
/// `centre` and radius `radius`.
///
/// Convention: a point of the line is p + t (q - p), so t = 0 at `p`, t = 1 at `q` and the
/// segment is t in [0, 1]. The result `[t_enter, t_exit]`, t_enter < t_exit, are the two
/// parameters where the line meets the circle: the line is inside the disc for t in
/// (t_enter, t_exit) and outside it for t < t_enter and t > t_exit. Hence the part of the
/// segment inside the disc is [max(t_enter, 0), min(t_exit, 1)] when that interval is not
/// empty; `p` is inside when t_enter < 0 < t_exit, `q` when t_enter < 1 < t_exit. The
/// roots are not clipped to [0, 1].
///
/// `None` when p = q or when the line misses the circle or only touches it (tangent:
/// discriminant <= 0): no interval of positive length lies inside.
///
/// The roots of a t^2 + b t + c = 0 are taken in the stable form q = -(b + sign(b)
/// sqrt(b^2 - 4 a c)) / 2, t = q / a and c / q, which never subtracts nearly equal numbers
/// (the textbook (-b +- sqrt(b^2 - 4 a c)) / (2 a) loses the small root to cancellation
/// when |b| is much larger than the square root).
pub fn segment_circle_roots(
    p: [f64; 2],
    q: [f64; 2],
    centre: [f64; 2],
    radius: f64,
) -> Option<[f64; 2]> {
    let d = [q[0] - p[0], q[1] - p[1]];
    let f = [p[0] - centre[0], p[1] - centre[1]];
    let qa = d[0] * d[0] + d[1] * d[1];
    if qa == 0.0 {
        return None;
    }
    let qb = 2.0 * (f[0] * d[0] + f[1] * d[1]);
    let qc = f[0] * f[0] + f[1] * f[1] - radius * radius;
    let disc = qb * qb - 4.0 * qa * qc;
    if disc <= 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // sign(b) with sign(+-0) = +-1, so |q| >= sqrt(disc) / 2 > 0 and c / q is finite
    // (q = 0 only by underflow; then the roots are +-sqrt(disc) / (2 a)).
    let qq = -0.5 * (qb + qb.signum() * sq);
    let (mut t1, mut t2) = if qq == 0.0 {
        let t = (sq / (2.0 * qa)).abs();
        (-t, t)
    } else {
        (qq / qa, qc / qq)
    };
    if t1 > t2 {
        std::mem::swap(&mut t1, &mut t2);
    }
    Some([t1, t2])
}

/// Fraction of the segment from `p` to `q` lying inside the circle of centre `centre`
/// and radius `radius`, in [0, 1] (0 for a tangent or missing segment and for p = q).
pub fn segment_fraction_in_circle(p: [f64; 2], q: [f64; 2], centre: [f64; 2], radius: f64) -> f64 {
    match segment_circle_roots(p, q, centre, radius) {
        Some([t1, t2]) => (t2.min(1.0) - t1.max(0.0)).max(0.0),
        None => 0.0,
    }
}

/// Eigenvalues (ascending) of the symmetric 2 x 2 tensor `t`; the off-diagonal entry is
/// taken as (t[0][1] + t[1][0]) / 2 (exactly t[0][1] for a symmetric array).
///
/// The radius of Mohr's circle is `length(half difference, off-diagonal)`, i.e. sqrt(x^2 +
/// y^2) rather than `f64::hypot`, for results identical on every platform (see
/// [`length`]).
pub fn symmetric_eigenvalues(t: &[[f64; 2]; 2]) -> [f64; 2] {
    let mean = 0.5 * (t[0][0] + t[1][1]);
    let half_diff = 0.5 * (t[0][0] - t[1][1]);
    let radius = length(half_diff, 0.5 * (t[0][1] + t[1][0]));
    [mean - radius, mean + radius]
}

#[cfg(test)]
mod tests {
    use super::*;

    const C: [f64; 2] = [0.0, 0.0];

    #[test]
    fn segment_through_the_centre() {
        // From x = -2 to x = 2 through the unit circle: enters at t = 1/4, leaves at 3/4.
        let [t1, t2] = segment_circle_roots([-2.0, 0.0], [2.0, 0.0], C, 1.0).unwrap();
        assert!(
            (t1 - 0.25).abs() < 1e-15 && (t2 - 0.75).abs() < 1e-15,
            "{t1} {t2}"
        );
        let f = segment_fraction_in_circle([-2.0, 0.0], [2.0, 0.0], C, 1.0);
        assert!((f - 0.5).abs() < 1e-15, "{f}");
        // Reversed direction: the same fraction, roots mirrored t -> 1 - t.
        let [s1, s2] = segment_circle_roots([2.0, 0.0], [-2.0, 0.0], C, 1.0).unwrap();
        assert!((s1 - (1.0 - t2)).abs() < 1e-15 && (s2 - (1.0 - t1)).abs() < 1e-15);
    }

    #[test]
    fn tangent_and_missing_segments_have_no_crossing() {
        // The line y = 1 touches the unit circle at (0, 1).
        assert_eq!(segment_circle_roots([-1.0, 1.0], [1.0, 1.0], C, 1.0), None);
        assert_eq!(
            segment_fraction_in_circle([-1.0, 1.0], [1.0, 1.0], C, 1.0),
            0.0
        );
        // The line y = 2 misses it.
        assert_eq!(segment_circle_roots([-1.0, 2.0], [1.0, 2.0], C, 1.0), None);
        // A segment whose line crosses the circle but which stops before it.
        assert!(segment_circle_roots([2.0, 0.0], [3.0, 0.0], C, 1.0).is_some());
        assert_eq!(
            segment_fraction_in_circle([2.0, 0.0], [3.0, 0.0], C, 1.0),
            0.0
        );
        // A point segment.
        assert_eq!(segment_circle_roots([0.5, 0.0], [0.5, 0.0], C, 1.0), None);
    }

    #[test]
    fn endpoints_inside() {
        // Both ends inside: the whole segment, roots outside [0, 1] on both sides.
        let [t1, t2] = segment_circle_roots([-0.5, 0.0], [0.5, 0.0], C, 1.0).unwrap();
        assert!(t1 < 0.0 && t2 > 1.0);
        assert!(
            (t1 + 0.5).abs() < 1e-15 && (t2 - 1.5).abs() < 1e-15,
            "{t1} {t2}"
        );
        assert_eq!(
            segment_fraction_in_circle([-0.5, 0.0], [0.5, 0.0], C, 1.0),
            1.0
        );
        // p at the centre, q at x = 3: leaves at t = 1/3.
        let [t1, t2] = segment_circle_roots([0.0, 0.0], [3.0, 0.0], C, 1.0).unwrap();
        assert!((t1 + 1.0 / 3.0).abs() < 1e-15 && (t2 - 1.0 / 3.0).abs() < 1e-15);
        let f = segment_fraction_in_circle([0.0, 0.0], [3.0, 0.0], C, 1.0);
        assert!((f - 1.0 / 3.0).abs() < 1e-15, "{f}");
        // p outside, q inside: enters at t = 1/2 on the diagonal.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let [t1, _] = segment_circle_roots([2.0 * s, 2.0 * s], [0.0, 0.0], C, 1.0).unwrap();
        assert!((t1 - 0.5).abs() < 1e-15, "{t1}");
    }

    #[test]
    fn nearly_tangent_chord() {
        // The line y = h, h = 1 - 2^-20, from x = -2 to x = 2 crosses the unit circle at
        // x = +-w, w = sqrt(1 - h^2) (about 1.4e-3): t = 1/2 -+ w/4 and the inside fraction
        // is w/2. The inputs and the discriminant are exact in f64 here, so only the square
        // root and the final subtraction of two numbers near 1/2 round: 1e-12 relative.
        let h = 1.0 - 2f64.powi(-20);
        let w = (1.0 - h * h).sqrt();
        let [t1, t2] = segment_circle_roots([-2.0, h], [2.0, h], C, 1.0).unwrap();
        assert!((t1 - (0.5 - 0.25 * w)).abs() < 1e-15, "{t1}");
        assert!((t2 - (0.5 + 0.25 * w)).abs() < 1e-15, "{t2}");
        let f = segment_fraction_in_circle([-2.0, h], [2.0, h], C, 1.0);
        assert!((f - 0.5 * w).abs() < 1e-12 * 0.5 * w, "{f} vs {}", 0.5 * w);
    }

    #[test]
    fn crossing_near_an_end_has_no_cancellation() {
        // p = (-1 - d, 0) just outside the unit circle, d = 2^-26 (p and c = |p|^2 - 1 are
        // exact in f64), and q = p + (0.3, 0): with the stored direction length l = q_x -
        // p_x the line enters at t = d / l (about 5e-8) and leaves at (2 + d) / l. Here
        // 4 a c is tiny against b^2, so the textbook (-b - sqrt(b^2 - 4 a c)) / (2 a)
        // subtracts two numbers equal to 7 digits (relative error about 2.5e-9 for these
        // inputs); the stable c / q keeps full precision: 1e-14 relative.
        let d = 2f64.powi(-26);
        let p = [-1.0 - d, 0.0];
        let q = [p[0] + 0.3, 0.0];
        let l = q[0] - p[0];
        let [t1, t2] = segment_circle_roots(p, q, C, 1.0).unwrap();
        let (e1, e2) = (d / l, (2.0 + d) / l);
        assert!((t1 - e1).abs() < 1e-14 * e1, "{t1:e} vs {e1:e}");
        assert!((t2 - e2).abs() < 1e-14 * e2, "{t2} vs {e2}");
        // The same segment reversed: t -> 1 - t, the crossing near p now at t near 1.
        let [s1, s2] = segment_circle_roots(q, p, C, 1.0).unwrap();
        assert!((s2 - (1.0 - e1)).abs() < 1e-15, "{s2}");
        assert!((s1 - (1.0 - e2)).abs() < 1e-14 * (1.0 - e2).abs(), "{s1}");
    }

    #[test]
    fn eigenvalues_of_diagonal_and_rotated_tensors() {
        // Diagonal: the entries, ascending, exactly.
        assert_eq!(
            symmetric_eigenvalues(&[[3.0, 0.0], [0.0, -1.0]]),
            [-1.0, 3.0]
        );
        assert_eq!(symmetric_eigenvalues(&[[2.0, 0.0], [0.0, 2.0]]), [2.0, 2.0]);
        // R diag(l1, l2) R^T for several angles: eigenvalues recovered to 1e-14 relative to
        // the largest magnitude (a few roundings of the entries).
        let (l1, l2) = (0.3, 5.0);
        for k in 0..12 {
            let a = k as f64 * 0.37;
            let (c, s) = (a.cos(), a.sin());
            let t = [
                [l1 * c * c + l2 * s * s, (l1 - l2) * c * s],
                [(l1 - l2) * c * s, l1 * s * s + l2 * c * c],
            ];
            let [low, high] = symmetric_eigenvalues(&t);
            assert!((low - l1).abs() < 1e-14 * l2, "angle {a}: {low}");
            assert!((high - l2).abs() < 1e-14 * l2, "angle {a}: {high}");
        }
        // A non-symmetric array is symmetrised: [[0, 1], [3, 0]] -> off-diagonal 2.
        assert_eq!(
            symmetric_eigenvalues(&[[0.0, 1.0], [3.0, 0.0]]),
            [-2.0, 2.0]
        );
    }

    #[test]
    fn lengths() {
        assert_eq!(length(3.0, 4.0), 5.0);
        assert_eq!(distance([1.0, 1.0], [4.0, 5.0]), 5.0);
        assert_eq!(length(0.0, -2.0), 2.0);
    }
}
