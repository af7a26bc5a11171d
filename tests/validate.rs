//! The shake test's object body against analytic mass properties, and its option checks.

use _core::grasp::trimesh;
use _core::validate::{DynamicObject, ShakeOptions};
use _core::Superquadric;
use nalgebra::{Isometry3, Vector3};

fn ball_body(radius: f64, centre: Vector3<f64>) -> DynamicObject {
    let ball = Superquadric::new(
        [radius; 3],
        [1.0, 1.0],
        Isometry3::new(centre, Vector3::new(0.3, -0.2, 0.9)),
    )
    .unwrap();
    let mesh = ball.tessellate(64).unwrap();
    let tri = trimesh(&mesh.vertices, &mesh.faces, true).unwrap();
    DynamicObject::from_trimesh(&tri, true).unwrap()
}

#[test]
fn ball_mass_properties_are_analytic() {
    let (r, centre) = (0.04, Vector3::new(0.1, -0.05, 0.02));
    let body = ball_body(r, centre);
    let volume = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    // A 64-segment tessellation is inscribed: its volume is within 0.5 % below the ball's.
    assert!(body.volume() < volume && body.volume() > 0.995 * volume);
    assert!((body.centre_of_mass().coords - centre).norm() < 1e-6);
    let mass = 0.3;
    let props = body.mass_properties(mass);
    assert!((props.mass() - mass).abs() < 1e-12);
    let inertia = 0.4 * mass * r * r;
    for i in props.principal_inertia().to_array() {
        assert!((i - inertia).abs() < 0.01 * inertia, "{i} vs {inertia}");
    }
    assert!(body.pieces().len() >= 2);
}

#[test]
fn moving_the_object_moves_its_centre_only() {
    let a = ball_body(0.03, Vector3::zeros());
    let b = ball_body(0.03, Vector3::new(0.2, 0.1, -0.3));
    assert!((a.volume() - b.volume()).abs() < 1e-3 * a.volume());
    let shift = b.centre_of_mass() - a.centre_of_mass();
    assert!((shift - Vector3::new(0.2, 0.1, -0.3)).norm() < 1e-6);
}

#[test]
fn empty_meshes_are_refused() {
    let tri = trimesh(&[], &[], false);
    if let Ok(tri) = tri {
        assert!(DynamicObject::from_trimesh(&tri, false).is_err());
    }
}

#[test]
fn default_options_are_the_documented_test() {
    let o = ShakeOptions::default();
    assert_eq!(o.timestep, 1.0 / 240.0);
    assert_eq!((o.shake_amplitude, o.shake_frequency), (0.02, 2.0));
    assert_eq!((o.slip_tolerance, o.mass), (0.02, 0.2));
}
