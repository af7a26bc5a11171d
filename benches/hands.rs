//! `cargo bench --bench hands`: grasp closing and the shake test with a Barrett BH8-280 built
//! from the numbers of the shipped URDF (python/sqgrasp_rs/hands/barrett_bh8_280.urdf, written
//! by scripts/make_barrett_urdf.py from the published DH table), on synthetic meshes.

use std::f64::consts::{FRAC_PI_2, PI};
use std::hint::black_box;

use _core::grasp::{simulate_grasp, trimesh, ConvexPiece, HandGeometry, Scene, SimulateOptions};
use _core::hand::{Dof, HandModel, Joint, JointKind};
use _core::validate::{validate_grasp, DynamicObject, ShakeOptions};
use _core::Superquadric;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// The Barrett: links palm, then per finger knuckle, proximal, distal, tip.
fn barrett() -> (HandModel, HandGeometry) {
    let mut names = vec!["palm".to_string()];
    let mut joints = Vec::new();
    let (frame, palm) = ConvexPiece::cylinder(0.0445, 0.073).unwrap();
    let mut geometry = vec![vec![(origin([0.0, 0.0, -0.0365], [0.0; 3]) * frame, palm)]];
    let revolute = |name: String, parent, child, o, lower, upper| Joint {
        name,
        kind: JointKind::Revolute,
        parent,
        child,
        origin: o,
        axis: Vector3::z_axis(),
        lower,
        upper,
    };
    let mut dofs = Vec::new();
    let mut spread = Vec::new();
    for (f, x, yaw) in [
        (1, -0.025, -FRAC_PI_2),
        (2, 0.025, -FRAC_PI_2),
        (3, 0.0, FRAC_PI_2),
    ] {
        let base = names.len();
        for part in ["knuckle", "proximal", "distal", "tip"] {
            names.push(format!("f{f}_{part}"));
        }
        let knuckle_origin = origin([x, 0.0, -0.0796], [0.0, 0.0, yaw]);
        if f == 3 {
            joints.push(Joint {
                kind: JointKind::Fixed,
                lower: 0.0,
                upper: 0.0,
                ..revolute("f3_base".into(), 0, base, knuckle_origin, 0.0, 0.0)
            });
        } else {
            let (lo, hi) = if f == 1 { (-PI, 0.0) } else { (0.0, PI) };
            spread.push((joints.len(), if f == 1 { -1.0 } else { 1.0 }));
            joints.push(revolute(
                format!("f{f}_spread"),
                0,
                base,
                knuckle_origin,
                lo,
                hi,
            ));
        }
        let proximal = joints.len();
        joints.push(revolute(
            format!("f{f}_proximal"),
            base,
            base + 1,
            origin([0.05, 0.0, 0.076], [FRAC_PI_2, 0.0, 0.0]),
            0.0,
            2.443_460_952_792_061,
        ));
        joints.push(revolute(
            format!("f{f}_distal"),
            base + 1,
            base + 2,
            origin([0.07, 0.0, 0.0], [0.0, 0.0, 0.733_038_285_837_618_4]),
            0.0,
            0.837_758_040_957_278_2,
        ));
        joints.push(Joint {
            kind: JointKind::Fixed,
            lower: 0.0,
            upper: 0.0,
            ..revolute(
                format!("f{f}_tip"),
                base + 2,
                base + 3,
                origin([0.05, 0.0095, 0.0], [-FRAC_PI_2, 0.0, 0.0]),
                0.0,
                0.0,
            )
        });
        dofs.push(Dof {
            breakaway: true,
            ..Dof::new(
                format!("f{f}"),
                vec![(proximal, 1.0), (proximal + 1, 1.0 / 3.0)],
            )
        });
        let cuboid = |s| ConvexPiece::cuboid(s).unwrap();
        geometry.push(vec![(
            origin([0.025, 0.0, 0.0716], [0.0; 3]),
            cuboid([0.05, 0.025, 0.016]),
        )]);
        geometry.push(vec![(
            origin([0.035, 0.0, 0.0], [0.0; 3]),
            cuboid([0.07, 0.021, 0.026]),
        )]);
        geometry.push(vec![(
            origin([0.0295, 0.00075, 0.0], [0.0; 3]),
            cuboid([0.059, 0.0215, 0.023]),
        )]);
        geometry.push(Vec::new());
    }
    dofs.insert(
        0,
        Dof {
            closes: false,
            default: PI / 3.0,
            ..Dof::new("spread", spread)
        },
    );
    let hand = HandModel::new("Barrett BH8-280".into(), names, joints, dofs, 0).unwrap();
    (hand, HandGeometry { pieces: geometry })
}

/// Palm at `height` above the origin, approaching down the z axis, turned by `yaw`.
fn palm_down(height: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, height),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
            * UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
    )
}

fn closed_mesh(sq: &Superquadric, segments: usize) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let mesh = sq.tessellate(segments).unwrap();
    (mesh.vertices, mesh.faces)
}

fn approach_and_close(c: &mut Criterion) {
    let (hand, geometry) = barrett();
    // A can-like superquadric, 15.4k triangles: the size of the YCB meshes.
    let can = Superquadric::new([0.035, 0.035, 0.06], [0.3, 1.0], Isometry3::identity()).unwrap();
    let (v, f) = closed_mesh(&can, 124);
    assert!(f.len() > 15_000);
    let scene = Scene::new(trimesh(&v, &f, true).unwrap(), Vec::new(), true);
    let opts = SimulateOptions {
        max_radius: 0.07,
        ..SimulateOptions::default()
    };
    let preshape = hand.default_dofs();
    let starts: Vec<Isometry3<f64>> = (0..8).map(|k| palm_down(0.2, 0.4 * k as f64)).collect();
    let variants = [
        ("grasp/approach_close_15k_triangles", false, false),
        ("grasp/approach_close_eps_15k_triangles", true, false),
        ("grasp/approach_close_eps_volume_15k_triangles", true, true),
    ];
    for (name, score, volume) in variants {
        let opts = SimulateOptions {
            score,
            volume,
            ..opts.clone()
        };
        let mut k = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % starts.len();
                let out = simulate_grasp(
                    &hand,
                    &geometry,
                    &scene,
                    &starts[k],
                    &preshape,
                    &Vector3::z(),
                    &opts,
                )
                .unwrap();
                black_box(out.contacts.len())
            })
        });
    }
}

fn shake_test(c: &mut Criterion) {
    let (hand, geometry) = barrett();
    let ball = Superquadric::new([0.025; 3], [1.0, 1.0], Isometry3::identity()).unwrap();
    let (v, f) = closed_mesh(&ball, 64);
    let tri = trimesh(&v, &f, true).unwrap();
    let object = DynamicObject::from_trimesh(&tri, true).unwrap();
    let scene = Scene::new(tri.clone(), Vec::new(), true);
    // Fingertips on the upper half of the ball, palm held 7.5 cm above it.
    let grasp = simulate_grasp(
        &hand,
        &geometry,
        &scene,
        &palm_down(0.1, 0.0),
        &hand.default_dofs(),
        &Vector3::z(),
        &SimulateOptions {
            max_approach: 0.0,
            max_radius: 0.025,
            ..SimulateOptions::default()
        },
    )
    .unwrap();
    let opts = ShakeOptions::default();
    let mut group = c.benchmark_group("validate");
    group.sample_size(10);
    group.bench_function("shake_5cm_ball", |b| {
        b.iter(|| {
            let r = validate_grasp(&hand, &geometry, &object, &grasp.pose, &grasp.joints, &opts)
                .unwrap();
            black_box(r.held)
        })
    });
    group.bench_function("decompose_ball_object", |b| {
        b.iter(|| black_box(DynamicObject::from_trimesh(&tri, true).is_ok()))
    });
    group.finish();
}

criterion_group!(hands, approach_and_close, shake_test);
criterion_main!(hands);
