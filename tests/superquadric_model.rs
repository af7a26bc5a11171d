//! The superquadric model against independent truth: finite differences for the Jacobian,
//! Monte Carlo for the volume, the implicit function for sampled points.

mod common;

use _core::superquadric::RadialKernel;
use _core::Superquadric;
use common::*;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rand::Rng;

/// Residual of the fit cost at parameters `x` = [ε1, ε2, ln a (3), δ (3), t (3)] for world point
/// `p`, with the rotation R0·Exp(δ) and the centre R0·t (the fit steps the centre along the
/// superquadric's own axes). Computed from the public model, not the kernel.
fn residual(x: &[f64; 11], r0: &UnitQuaternion<f64>, p: &Point3<f64>, volume_factor: bool) -> f64 {
    let rot = r0 * UnitQuaternion::from_scaled_axis(Vector3::new(x[5], x[6], x[7]));
    let centre = r0 * Vector3::new(x[8], x[9], x[10]);
    let pose = Isometry3::from_parts(centre.into(), rot);
    let sq = Superquadric::new([x[2].exp(), x[3].exp(), x[4].exp()], [x[0], x[1]], pose).unwrap();
    let d = sq.radial_distance(p, true);
    if volume_factor {
        d * (0.25 * (x[2] + x[3] + x[4])).exp()
    } else {
        d
    }
}

#[test]
fn analytic_jacobian_matches_central_differences() {
    let mut rng = rng(7);
    let mut worst: f64 = 0.0;
    for trial in 0..400 {
        let volume_factor = trial % 2 == 0;
        let e1 = match trial % 5 {
            0 => rng.random_range(0.1..0.13),
            1 => rng.random_range(1.87..1.9),
            _ => rng.random_range(0.1..1.9),
        };
        let e2 = match trial % 3 {
            0 => rng.random_range(0.1..0.13),
            1 => rng.random_range(1.87..1.9),
            _ => rng.random_range(0.1..1.9),
        };
        let sizes: [f64; 3] = [
            rng.random_range(0.02..0.3),
            rng.random_range(0.02..0.3),
            rng.random_range(0.02..0.3),
        ];
        let pose = random_pose(&mut rng, 0.3);
        let r0 = pose.rotation;
        let t = pose.translation.vector;
        let t_local = r0.inverse() * t;
        let x = [
            e1,
            e2,
            sizes[0].ln(),
            sizes[1].ln(),
            sizes[2].ln(),
            0.0,
            0.0,
            0.0,
            t_local.x,
            t_local.y,
            t_local.z,
        ];
        // A point near the surface, off the local axes.
        let sq = Superquadric::new(sizes, [e1, e2], pose).unwrap();
        let dir = Vector3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)).normalize();
        let on = sq.radial_projection(&(pose * Point3::from(dir)));
        let p = pose.translation.vector + (on.coords - t) * rng.random_range(0.7..1.4);
        let p = Point3::from(p);
        let q = sq.to_local(&p);
        let kernel = RadialKernel::new([x[2], x[3], x[4]], e1, e2);
        let (e, jac) = kernel.residual_jacobian(&q, volume_factor);
        assert!((e - residual(&x, &r0, &p, volume_factor)).abs() < 1e-12);
        for k in 0..11 {
            // Richardson-extrapolated central difference (error O(h⁴)).
            let h = 1e-4
                * if k == 0 || k == 1 {
                    1.0
                } else if k >= 8 {
                    sizes[0].min(sizes[1]).min(sizes[2])
                } else {
                    1.0
                };
            let fd = |h: f64| {
                let mut xp = x;
                let mut xm = x;
                xp[k] += h;
                xm[k] -= h;
                (residual(&xp, &r0, &p, volume_factor) - residual(&xm, &r0, &p, volume_factor))
                    / (2.0 * h)
            };
            let num = (4.0 * fd(h / 2.0) - fd(h)) / 3.0;
            let scale = jac.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-12);
            let rel = (jac[k] - num).abs() / num.abs().max(1e-3 * scale);
            worst = worst.max(rel);
            assert!(
                rel < 1e-5,
                "trial {trial} param {k}: analytic {} numeric {num} (e1 {e1} e2 {e2})",
                jac[k]
            );
        }
    }
    println!("worst relative Jacobian error {worst:e}");
}

#[test]
fn sampled_points_are_on_the_surface_evenly_spaced_with_outward_normals() {
    let mut rng = rng(11);
    for trial in 0..24 {
        let e1 = rng.random_range(0.2..1.9);
        let e2 = rng.random_range(0.2..1.9);
        let sizes = [
            rng.random_range(0.03..0.15),
            rng.random_range(0.03..0.15),
            rng.random_range(0.03..0.15),
        ];
        let pose = random_pose(&mut rng, 0.2);
        let sq = Superquadric::new(sizes, [e1, e2], pose).unwrap();
        let spacing = 0.0254 * rng.random_range(0.4..1.0);
        let (pts, nrm) = sq.sample_surface(spacing).unwrap();
        assert!(pts.len() >= 4);
        let mut nn = Vec::new();
        for (i, p) in pts.iter().enumerate() {
            let f = sq.inside_outside(p);
            assert!((f - 1.0).abs() < 1e-9, "F = {f}");
            assert!((nrm[i].norm() - 1.0).abs() < 1e-12);
            // Outward: a small step along the normal goes outside.
            assert!(sq.inside_outside(&(p + nrm[i] * 1e-4 * spacing)) > 1.0);
            assert!(sq.inside_outside(&(p - nrm[i] * 1e-4 * spacing)) < 1.0);
            let d = pts
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| (q - p).norm())
                .fold(f64::INFINITY, f64::min);
            nn.push(d / spacing);
        }
        let within =
            nn.iter().filter(|r| (0.7..=1.3).contains(*r)).count() as f64 / nn.len() as f64;
        let min = nn.iter().copied().fold(f64::INFINITY, f64::min);
        let med = median(&mut nn);
        assert!(
            min >= 0.7,
            "trial {trial}: nearest neighbour {min} of the spacing"
        );
        assert!(
            (0.85..=1.15).contains(&med),
            "trial {trial}: median nearest neighbour {med}"
        );
        assert!(within >= 0.95, "trial {trial}: only {within} within ±30 %");
    }
}

#[test]
fn volume_matches_monte_carlo() {
    let mut rng = rng(5);
    for _ in 0..6 {
        let sq = random_superquadric(&mut rng);
        let a = sq.scale();
        let n = 400_000;
        let mut inside = 0usize;
        for _ in 0..n {
            let q = Vector3::new(
                rng.random_range(-a.x..a.x),
                rng.random_range(-a.y..a.y),
                rng.random_range(-a.z..a.z),
            );
            if sq.inside_outside(&(sq.pose() * Point3::from(q))) < 1.0 {
                inside += 1;
            }
        }
        let mc = 8.0 * a.x * a.y * a.z * inside as f64 / n as f64;
        assert!(
            (sq.volume() / mc - 1.0).abs() < 0.01,
            "closed form {} vs Monte Carlo {mc}",
            sq.volume()
        );
    }
}

#[test]
fn tessellation_is_closed_and_encloses_the_volume() {
    let sq = Superquadric::new([0.05, 0.03, 0.08], [0.6, 1.3], Isometry3::identity()).unwrap();
    let mesh = sq.tessellate(128).unwrap();
    // Signed volume by the divergence theorem; positive means outward orientation.
    let vol: f64 = mesh
        .faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| mesh.vertices[i as usize].coords);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum();
    assert!(
        (vol / sq.volume() - 1.0).abs() < 0.01,
        "mesh volume {vol} vs {}",
        sq.volume()
    );
    // Closed: every edge is shared by exactly two faces, in opposite directions.
    let mut edges = std::collections::HashMap::new();
    for f in &mesh.faces {
        for k in 0..3 {
            *edges.entry((f[k], f[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    for (&(a, b), &count) in &edges {
        assert_eq!(count, 1);
        assert_eq!(edges.get(&(b, a)), Some(&1));
    }
}
