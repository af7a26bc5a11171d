//! The shipped Barrett BH8-280 built in Rust (the numbers of reference/barrett-bh8-280.md, the
//! collision boxes of the package's URDF), for the integration tests and the benchmarks.
#![allow(dead_code)]

use std::f64::consts::{FRAC_PI_2, PI};

use _core::grasp::{ConvexPiece, HandGeometry};
use _core::hand::{Dof, HandModel, Joint, JointKind};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

pub fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// The Barrett: links palm, then per finger knuckle, proximal, distal, tip.
pub fn barrett() -> (HandModel, HandGeometry) {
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
            default: Some(PI / 3.0),
            ..Dof::new("spread", spread)
        },
    );
    let hand = HandModel::new("Barrett BH8-280".into(), names, joints, dofs, 0).unwrap();
    (hand, HandGeometry { pieces: geometry })
}

/// Palm at `height` above the origin, approaching down the z axis, turned by `yaw`.
pub fn palm_down(height: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, height),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
            * UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
    )
}
