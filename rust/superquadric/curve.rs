//! Superellipses |x/a|^(2/ε) + |y/b|^(2/ε) = 1 sampled at even arc length: the two curves whose
//! spherical product is the superquadric (Pilu & Fisher 1995 step the parameter for the same
//! purpose; we step exact points along a fine polyline instead, which handles every ε alike).

use std::f64::consts::PI;

/// Fine polyline resolution per quarter turn used to measure arc length.
const QUARTER_STEPS: usize = 2048;

/// The point of the superellipse on the ray at polar angle `phi` (exact).
#[inline]
pub(crate) fn point_at_polar(a: f64, b: f64, eps: f64, phi: f64) -> [f64; 2] {
    let (s, c) = phi.sin_cos();
    let lx = if c == 0.0 {
        f64::NEG_INFINITY
    } else {
        2.0 / eps * (c.abs().ln() - a.ln())
    };
    let ly = if s == 0.0 {
        f64::NEG_INFINITY
    } else {
        2.0 / eps * (s.abs().ln() - b.ln())
    };
    let m = lx.max(ly);
    let ln_f = m + ((lx - m).exp() + (ly - m).exp()).ln();
    let r = (-0.5 * eps * ln_f).exp();
    [r * c, r * s]
}

/// Polar angles in `[phi0, phi1]` whose curve points are evenly spaced in arc length, `count`
/// of them including both ends (`count` ≥ 2).
pub(crate) fn even_polar_angles(
    a: f64,
    b: f64,
    eps: f64,
    phi0: f64,
    phi1: f64,
    count: usize,
) -> Vec<f64> {
    let turns = ((phi1 - phi0).abs() / (0.5 * PI)).max(1e-9);
    let steps = ((QUARTER_STEPS as f64) * turns).ceil() as usize;
    let angle = |i: usize| phi0 + (phi1 - phi0) * i as f64 / steps as f64;
    let mut cumulative = Vec::with_capacity(steps + 1);
    cumulative.push(0.0);
    let mut prev = point_at_polar(a, b, eps, phi0);
    for i in 1..=steps {
        let p = point_at_polar(a, b, eps, angle(i));
        let last = *cumulative.last().unwrap_or(&0.0);
        cumulative.push(last + ((p[0] - prev[0]).powi(2) + (p[1] - prev[1]).powi(2)).sqrt());
        prev = p;
    }
    let total = cumulative[steps];
    let count = count.max(2);
    let mut out = Vec::with_capacity(count);
    let mut k = 0;
    for j in 0..count {
        let target = total * j as f64 / (count - 1) as f64;
        while k + 1 < steps && cumulative[k + 1] < target {
            k += 1;
        }
        let span = cumulative[k + 1] - cumulative[k];
        let f = if span > 0.0 {
            ((target - cumulative[k]) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(angle(k) + f * (angle(k + 1) - angle(k)));
    }
    out
}

/// Arc length of the superellipse between polar angles `phi0` and `phi1`.
pub(crate) fn arc_length(a: f64, b: f64, eps: f64, phi0: f64, phi1: f64) -> f64 {
    let turns = ((phi1 - phi0).abs() / (0.5 * PI)).max(1e-9);
    let steps = ((QUARTER_STEPS as f64) * turns).ceil() as usize;
    let mut prev = point_at_polar(a, b, eps, phi0);
    let mut total = 0.0;
    for i in 1..=steps {
        let p = point_at_polar(a, b, eps, phi0 + (phi1 - phi0) * i as f64 / steps as f64);
        total += ((p[0] - prev[0]).powi(2) + (p[1] - prev[1]).powi(2)).sqrt();
        prev = p;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_arc_length_and_even_spacing() {
        let l = arc_length(2.0, 2.0, 1.0, 0.0, 2.0 * PI);
        assert!((l - 4.0 * PI).abs() < 1e-5);
        let phis = even_polar_angles(2.0, 2.0, 1.0, 0.0, PI, 5);
        for (i, phi) in phis.iter().enumerate() {
            assert!((phi - PI * i as f64 / 4.0).abs() < 1e-6);
        }
    }

    #[test]
    fn square_like_curve_points_are_on_the_curve() {
        for &eps in &[0.1, 0.5, 1.9] {
            for i in 0..50 {
                let phi = i as f64 * 0.13;
                let [x, y] = point_at_polar(1.5, 0.5, eps, phi);
                let f = (x / 1.5).abs().powf(2.0 / eps) + (y / 0.5).abs().powf(2.0 / eps);
                assert!((f - 1.0).abs() < 1e-9, "eps {eps} phi {phi} f {f}");
            }
        }
    }
}
