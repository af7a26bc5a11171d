//! A parallel-jaw gripper built in Rust for the integration tests: a palm box and two prismatic
//! fingers (0–40 mm each along ±y, the second coupled to the first, the Franka Hand's stroke)
//! with a 20 × 10 × 40 mm pad each, closing when the DOF increases (ratio −1: the joints open).
#![allow(dead_code)]

use _core::grasp::{ConvexPiece, HandGeometry};
use _core::hand::{Dof, HandModel, Joint, JointKind};
use nalgebra::{Isometry3, Point3, Vector3};

/// Travel of each finger (m).
pub const FINGER_TRAVEL: f64 = 0.04;
/// Height of the finger joints above the palm frame (m).
pub const FINGER_BASE: f64 = 0.0584;

/// The gripper: links palm, left finger (+y), right finger (−y); DOF "grip" from −0.04 (open)
/// to 0 (closed), with `mimic_offset` on the right finger's joint.
pub fn gripper(mimic_offset: f64) -> (HandModel, HandGeometry) {
    let finger = |name: &str, child, axis: Vector3<f64>| Joint {
        name: name.into(),
        kind: JointKind::Prismatic,
        parent: 0,
        child,
        origin: Isometry3::translation(0.0, 0.0, FINGER_BASE),
        axis: nalgebra::Unit::new_normalize(axis),
        lower: 0.0,
        upper: FINGER_TRAVEL + mimic_offset.max(0.0),
    };
    let joints = vec![
        finger("left", 1, Vector3::y()),
        finger("right", 2, -Vector3::y()),
    ];
    let grip = Dof {
        default: Some(-FINGER_TRAVEL),
        offsets: vec![0.0, mimic_offset],
        ..Dof::new("grip", vec![(0, -1.0), (1, -1.0)])
    };
    let hand = HandModel::new(
        "toy gripper".into(),
        vec!["palm".into(), "left".into(), "right".into()],
        joints,
        vec![grip],
        0,
    )
    .unwrap();
    let cuboid = |s| ConvexPiece::cuboid(s).unwrap();
    let pad = |side: f64| {
        vec![(
            Isometry3::translation(0.0, side * 0.005, 0.03),
            cuboid([0.02, 0.01, 0.04]),
        )]
    };
    let geometry = HandGeometry {
        pieces: vec![
            vec![(
                Isometry3::translation(0.0, 0.0, 0.03),
                cuboid([0.04, 0.1, 0.04]),
            )],
            pad(1.0),
            pad(-1.0),
        ],
    };
    (hand, geometry)
}

/// An axis-aligned box mesh: vertices and outward-wound faces.
pub fn box_mesh(centre: Vector3<f64>, size: [f64; 3]) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let mut vertices = Vec::new();
    for k in 0..8 {
        let corner = |bit: usize, axis: usize| {
            (if k >> bit & 1 == 1 { 0.5 } else { -0.5 }) * size[axis] + centre[axis]
        };
        vertices.push(Point3::new(corner(0, 0), corner(1, 1), corner(2, 2)));
    }
    let faces = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    (vertices, faces)
}
