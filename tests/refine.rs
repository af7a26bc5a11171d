//! Refinement: never worse than its seed, never a link inside the object or the table, the
//! same with one thread or two, and each refined grasp re-simulates to itself.

mod common;

use _core::geometry::isometry_from_matrix;
use _core::grasp::{
    simulate_grasp, trimesh, ConvexPiece, GraspOutcome, GraspStatus, HandGeometry, ObjectFrame,
    Obstacle, Scene, SimulateOptions,
};
use _core::hand::HandModel;
use _core::plan::{
    refine, superquadric_candidates, RefineContext, RefineOptions, RefineSeed, Stage,
};
use _core::Superquadric;
use common::barrett::barrett;
use nalgebra::{Isometry3, Matrix4, Point3, Vector3};

/// A rounded can, 7 cm across and 12 cm tall, standing on the table z = 0.
fn can() -> Superquadric {
    Superquadric::new(
        [0.035, 0.035, 0.06],
        [0.3, 1.0],
        Isometry3::translation(0.0, 0.0, 0.06),
    )
    .unwrap()
}

fn scene(sq: &Superquadric) -> Scene {
    let mesh = sq.tessellate(96).unwrap();
    let table = Obstacle::Plane {
        point: Point3::origin(),
        normal: Vector3::z(),
    };
    Scene::new(
        trimesh(&mesh.vertices, &mesh.faces, true).unwrap(),
        vec![table],
        true,
    )
    .with_frame(ObjectFrame::new(Point3::new(0.0, 0.0, 0.06), 0.07).unwrap())
}

fn epsilon(out: &GraspOutcome) -> f64 {
    out.quality.as_ref().map_or(0.0, |q| q.epsilon)
}

/// The five best force-closed grasps of the paper's candidates on the can.
fn seeds(hand: &HandModel, geometry: &HandGeometry, scene: &Scene) -> Vec<RefineSeed> {
    let frame = hand.grasp_frame();
    let starts =
        superquadric_candidates(&can(), 0.03, 0.08, &frame.approach, &frame.thumb, None, 3)
            .unwrap();
    let preshape = hand.default_dofs();
    let opts = SimulateOptions::default();
    // Each simulated as a caller holding its 4×4 start pose would pass it.
    let mut found: Vec<(Matrix4<f64>, GraspOutcome)> = starts
        .iter()
        .map(|s| {
            let m = s.to_homogeneous();
            let start = isometry_from_matrix(&m).unwrap();
            let out = simulate_grasp(hand, geometry, scene, &start, &preshape, &opts).unwrap();
            (m, out)
        })
        .filter(|(_, out)| out.status == GraspStatus::Ok && epsilon(out) > 0.0)
        .collect();
    found.sort_by(|a, b| epsilon(&b.1).total_cmp(&epsilon(&a.1)));
    assert!(found.len() >= 5, "only {} force-closed grasps", found.len());
    found
        .into_iter()
        .step_by(3)
        .take(5)
        .map(|(s, out)| RefineSeed::new(s, preshape.clone(), out))
        .collect()
}

fn refined(threads: usize) -> (Vec<RefineSeed>, Vec<RefineSeed>) {
    let (hand, geometry) = barrett();
    let scene = scene(&can());
    let before = seeds(&hand, &geometry, &scene);
    let mut after = before.clone();
    let ctx = RefineContext {
        hand: &hand,
        geometry: &geometry,
        scene: &scene,
        simulate: &SimulateOptions::default(),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut rounds = Vec::new();
    let mut progress = |stage: Stage, done: usize, total: usize| {
        rounds.push((stage, done, total));
        Ok(())
    };
    let opts = RefineOptions::default();
    let simulated = pool
        .install(|| refine(&ctx, &mut after, &opts, &mut progress))
        .unwrap();
    assert!(simulated >= before.len() * opts.rounds * 10, "{simulated}");
    assert_eq!(rounds.len(), opts.rounds);
    assert!(rounds
        .iter()
        .all(|r| r.0 == Stage::Refine && r.2 == opts.rounds));
    (before, after)
}

/// Points filling a box or cylinder piece (5 steps along each axis), in the object frame.
fn grid(pose: &Isometry3<f64>, piece: &ConvexPiece) -> Vec<Point3<f64>> {
    let steps = [-1.0, -0.5, 0.0, 0.5, 1.0];
    let mut out = Vec::new();
    for x in steps {
        for y in steps {
            for z in steps {
                let local = match piece {
                    ConvexPiece::Cuboid(c) => {
                        let h = c.half_extents;
                        Point3::new(x * h.x, y * h.y, z * h.z)
                    }
                    // parry's cylinder runs along y: a disc of radius |x| r at angle z.
                    ConvexPiece::Cylinder(c) => {
                        let angle = z * std::f64::consts::PI;
                        let r = x.abs() * c.radius;
                        Point3::new(r * angle.cos(), y * c.half_height, r * angle.sin())
                    }
                    _ => panic!("the test Barrett is made of boxes and cylinders"),
                };
                out.push(pose * local);
            }
        }
    }
    out
}

#[test]
fn refinement_only_improves_and_never_enters_the_object_or_the_table() {
    let (hand, geometry) = barrett();
    let scene = scene(&can());
    let (before, after) = refined(2);
    let mut improved = 0;
    // The can shrunk by 1 mm all round: a link point inside it is inside the object.
    let sq = can();
    let inner = Superquadric::new(
        (sq.scale() - Vector3::repeat(0.001)).into(),
        sq.shape(),
        *sq.pose(),
    )
    .unwrap();
    for (b, a) in before.iter().zip(&after) {
        let (e0, e1) = (epsilon(&b.outcome), epsilon(&a.outcome));
        assert!(e1 >= e0, "refined to {e1} from {e0}");
        assert_eq!(a.improved, e1 > e0);
        improved += usize::from(a.improved);
        // The refined grasp is what its 4×4 start and preshape simulate to, bit for bit.
        let again = simulate_grasp(
            &hand,
            &geometry,
            &scene,
            &isometry_from_matrix(&a.start).unwrap(),
            &a.preshape,
            &SimulateOptions::default(),
        )
        .unwrap();
        assert_eq!(epsilon(&again), e1);
        assert_eq!(again.pose, a.outcome.pose);
        hand.check_dof_values(&a.preshape).unwrap();
        let poses = hand.link_poses_from_joints(&a.outcome.pose, &a.outcome.joints);
        for (l, pieces) in geometry.pieces.iter().enumerate() {
            for (local, piece) in pieces {
                for p in grid(&(poses[l] * local), piece) {
                    assert!(p.z > -1e-4, "link {l} at z = {} below the table", p.z);
                    assert!(
                        inner.inside_outside(&p) >= 1.0,
                        "link {l} point {p:?} inside the object"
                    );
                }
            }
        }
    }
    assert!(improved >= 2, "refinement improved {improved} of 5 seeds");
}

#[test]
fn refinement_is_the_same_with_one_thread_or_two() {
    let (_, one) = refined(1);
    let (_, two) = refined(2);
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.start, b.start);
        assert_eq!(a.preshape, b.preshape);
        assert_eq!(epsilon(&a.outcome), epsilon(&b.outcome));
    }
}
