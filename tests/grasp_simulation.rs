//! Grasp simulation on analytic shapes: contacts on a ball lie on its surface with normals
//! towards its centre, breakaway, joint limits on empty space, a table, determinism, and a
//! deferred volume.

mod common;

use _core::grasp::{
    simulate_grasp, trimesh, GraspStatus, ObjectFrame, Obstacle, Scene, SimulateOptions,
};
use _core::hand::HandModel;
use _core::Superquadric;
use common::barrett::{barrett, palm_down};
use nalgebra::{Isometry3, Point3, Vector3};

const RADIUS: f64 = 0.04;

fn ball_scene(obstacles: Vec<Obstacle>) -> Scene {
    let ball = Superquadric::new([RADIUS; 3], [1.0, 1.0], Isometry3::identity()).unwrap();
    let mesh = ball.tessellate(96).unwrap();
    Scene::new(
        trimesh(&mesh.vertices, &mesh.faces, true).unwrap(),
        obstacles,
        true,
    )
    .with_frame(ObjectFrame::new(Point3::origin(), RADIUS).unwrap())
}

fn dof(hand: &HandModel, name: &str) -> usize {
    hand.dofs().iter().position(|d| d.name == name).unwrap()
}

#[test]
fn contacts_on_a_ball_lie_on_its_surface_and_push_to_its_centre() {
    let (hand, geometry) = barrett();
    let scene = ball_scene(Vec::new());
    let out = simulate_grasp(
        &hand,
        &geometry,
        &scene,
        &palm_down(0.2, 0.3),
        &hand.default_dofs(),
        &SimulateOptions::default(),
    )
    .unwrap();
    assert_eq!(out.status, GraspStatus::Ok);
    assert!(out.contacts.len() >= 3, "{} contacts", out.contacts.len());
    // The tessellation is inscribed: its faces lie within 0.1 % of the radius inside the ball.
    for c in &out.contacts {
        let r = c.point.coords.norm();
        assert!(
            r <= RADIUS + 1e-9 && r > 0.998 * RADIUS,
            "contact at radius {r}"
        );
        let inward = -c.point.coords / r;
        assert!(c.normal.dot(&inward) > 0.99, "normal {:?}", c.normal);
    }
    // The palm stopped on the ball: the approach ended with the hand touching it.
    assert!(out.pose.translation.vector.z < 0.2);
    let q = out.quality.expect("scored");
    assert!(q.force_closure() && q.epsilon > 0.1, "eps {}", q.epsilon);
}

#[test]
fn a_thin_rod_on_the_proximal_links_makes_the_distal_links_break_away() {
    let (hand, geometry) = barrett();
    // A 12 mm rod across the open F1 and F2 fingers (pointing along +y with the palm facing
    // down, spread 0): their proximal links land on it in the approach and stop at once; only
    // the distal joints close on.
    let rod = Superquadric::new(
        [0.006, 0.006, 0.15],
        [0.1, 1.0],
        Isometry3::new(
            Vector3::new(0.0, 0.085, 0.0),
            Vector3::new(0.0, std::f64::consts::FRAC_PI_2, 0.0),
        ),
    )
    .unwrap();
    let mesh = rod.tessellate(64).unwrap();
    let scene = Scene::new(
        trimesh(&mesh.vertices, &mesh.faces, true).unwrap(),
        vec![],
        true,
    );
    let mut preshape = hand.default_dofs();
    preshape[dof(&hand, "spread")] = 0.0;
    let out = simulate_grasp(
        &hand,
        &geometry,
        &scene,
        &palm_down(0.1, 0.0),
        &preshape,
        &SimulateOptions::default(),
    )
    .unwrap();
    assert_eq!(out.status, GraspStatus::Ok);
    for name in ["f1", "f2"] {
        let d = &hand.dofs()[dof(&hand, name)];
        let ((proximal, _), (distal, ratio)) = (d.joints[0], d.joints[1]);
        // Coupled closing would keep distal = proximal / 3; breakaway leaves it far ahead.
        assert!(
            out.joints[distal] > ratio * out.joints[proximal] + 0.1,
            "{name}: distal {} proximal {}",
            out.joints[distal],
            out.joints[proximal]
        );
        assert!(out
            .contacts
            .iter()
            .any(|c| c.link == proximal_link(&hand, proximal)));
    }
    // F3 meets nothing and closes to its coupled limit.
    let (f3, _) = hand.dofs()[dof(&hand, "f3")].joints[0];
    assert!((out.joints[f3] - hand.joints()[f3].upper).abs() < 1e-9);
}

/// The link a joint moves.
fn proximal_link(hand: &HandModel, joint: usize) -> usize {
    hand.joints()[joint].child
}

#[test]
fn closing_on_empty_space_runs_to_the_joint_limits() {
    let (hand, geometry) = barrett();
    let scene = ball_scene(Vec::new());
    let out = simulate_grasp(
        &hand,
        &geometry,
        &scene,
        &palm_down(1.0, 0.0),
        &hand.default_dofs(),
        &SimulateOptions {
            max_approach: 0.05,
            ..SimulateOptions::default()
        },
    )
    .unwrap();
    assert_eq!(out.status, GraspStatus::NoContact);
    assert!(out.quality.is_none());
    for name in ["f1", "f2", "f3"] {
        let (j, _) = hand.dofs()[dof(&hand, name)].joints[0];
        let joint = &hand.joints()[j];
        assert!(
            (out.joints[j] - joint.upper).abs() < 1e-9,
            "{name} stopped at {}",
            out.joints[j]
        );
    }
}

#[test]
fn a_table_blocks_fingers_that_would_pass_below_it() {
    let (hand, geometry) = barrett();
    // A 3 cm cube standing on the table z = 0.
    let cube = Superquadric::new(
        [0.015; 3],
        [0.1, 0.1],
        Isometry3::translation(0.0, 0.0, 0.015),
    )
    .unwrap();
    let mesh = cube.tessellate(48).unwrap();
    let object = trimesh(&mesh.vertices, &mesh.faces, true).unwrap();
    let table = Obstacle::Plane {
        point: Point3::origin(),
        normal: Vector3::z(),
    };
    let lowest = |scene: &Scene| {
        let out = simulate_grasp(
            &hand,
            &geometry,
            scene,
            &palm_down(0.2, 0.0),
            &hand.default_dofs(),
            &SimulateOptions::default(),
        )
        .unwrap();
        let poses = hand.link_poses_from_joints(&out.pose, &out.joints);
        let z = poses
            .iter()
            .enumerate()
            .flat_map(|(l, pose)| {
                geometry.pieces[l]
                    .iter()
                    .map(move |(local, piece)| (pose * local, piece))
            })
            .map(|(pose, piece)| piece.bounds(&pose).0.z)
            .fold(f64::INFINITY, f64::min);
        (out.status, z)
    };
    let (_, free) = lowest(&Scene::new(object.clone(), vec![], true));
    assert!(
        free < -0.005,
        "without the table the fingers sweep below it: {free}"
    );
    let (status, blocked) = lowest(&Scene::new(object, vec![table], true));
    assert!(blocked > -1e-4, "a link {blocked} m below the table");
    assert!(matches!(status, GraspStatus::Ok | GraspStatus::NoContact));
}

#[test]
fn the_same_grasp_twice_is_identical_and_starting_inside_is_a_start_collision() {
    let (hand, geometry) = barrett();
    let scene = ball_scene(Vec::new());
    let run = |pose: &Isometry3<f64>| {
        simulate_grasp(
            &hand,
            &geometry,
            &scene,
            pose,
            &hand.default_dofs(),
            &SimulateOptions::default(),
        )
        .unwrap()
    };
    let a = run(&palm_down(0.15, 0.7));
    let b = run(&palm_down(0.15, 0.7));
    assert_eq!(a.joints, b.joints);
    assert_eq!(a.contacts, b.contacts);
    assert_eq!(
        run(&palm_down(0.0, 0.0)).status,
        GraspStatus::StartCollision
    );
}

#[test]
fn bad_options_are_input_errors() {
    let (hand, geometry) = barrett();
    let scene = ball_scene(Vec::new());
    for opts in [
        SimulateOptions {
            contact_threshold: 0.0,
            ..SimulateOptions::default()
        },
        SimulateOptions {
            max_approach: f64::NAN,
            ..SimulateOptions::default()
        },
        SimulateOptions {
            friction: Some(-1.0),
            ..SimulateOptions::default()
        },
    ] {
        let err = simulate_grasp(
            &hand,
            &geometry,
            &scene,
            &palm_down(0.2, 0.0),
            &hand.default_dofs(),
            &opts,
        )
        .unwrap_err();
        assert!(matches!(err, _core::Error::Input(_)), "{err:?}");
    }
}

#[test]
fn a_deferred_volume_is_the_eager_one() {
    let (hand, geometry) = barrett();
    let scene = ball_scene(Vec::new());
    let start = palm_down(0.2, 0.3);
    let eager = SimulateOptions::default();
    let (lazy, scoring) = eager.defer_volume(&hand, &scene);
    let scoring = scoring.expect("the default options ask for the volume");
    let simulate = |opts: &SimulateOptions| {
        simulate_grasp(&hand, &geometry, &scene, &start, &hand.default_dofs(), opts).unwrap()
    };
    let (full, quick) = (simulate(&eager), simulate(&lazy));
    let (qf, qq) = (full.quality.unwrap(), quick.quality.unwrap());
    assert!(qf.volume.unwrap() > 0.0 && qq.volume.is_none());
    // The contacts do not depend on scoring; ε within rounding of the whole hull's.
    assert_eq!(full.contacts.len(), quick.contacts.len());
    assert!(
        (qf.epsilon - qq.epsilon).abs() <= 1e-12,
        "{} {}",
        qf.epsilon,
        qq.epsilon
    );
    let points: Vec<_> = quick.contacts.iter().map(|c| c.point).collect();
    let normals: Vec<_> = quick.contacts.iter().map(|c| c.normal).collect();
    assert_eq!(
        scoring.volume(&points, &normals).unwrap(),
        qf.volume.unwrap()
    );
    assert_eq!(scoring.quality(&quick.contacts).unwrap(), qf);
    // Options that do not ask for the volume have nothing to defer.
    assert!(lazy.defer_volume(&hand, &scene).1.is_none());
}
