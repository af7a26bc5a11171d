//! The split–merge tree: structure, known parts, separate bodies, determinism, bad input.

mod common;

use _core::decompose::{decompose, DecomposeOptions, DecompositionTree};
use _core::{Error, Superquadric};
use common::*;
use nalgebra::{Isometry3, Point3, Vector3};

/// `count` points spread evenly over `sq`'s surface, with a little noise.
fn cloud_of(
    sq: &Superquadric,
    count: usize,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Vec<Point3<f64>> {
    noisy_cloud(sq, count, 0.002 * mean_size(sq), rng)
}

fn check_structure(tree: &DecompositionTree, n_points: usize) {
    let n = tree.leaf_count();
    assert_eq!(tree.nodes().len(), 2 * n - 1);
    assert_eq!(tree.leaves().len(), n);
    assert!(tree.leaves().iter().all(|l| l.children.is_none()));
    assert_eq!(tree.root().point_indices.len(), n_points);
    assert!(tree.root().parent.is_none());
    for node in tree.nodes() {
        if let Some([a, b]) = node.children {
            let mut both = tree.nodes()[a].point_indices.clone();
            both.extend(&tree.nodes()[b].point_indices);
            both.sort();
            assert_eq!(
                both, node.point_indices,
                "children of {} do not partition it",
                node.id
            );
            assert_eq!(tree.nodes()[a].parent, Some(node.id));
            assert_eq!(tree.nodes()[a].depth, node.depth + 1);
        }
    }
    for m in 1..=n {
        let cut = tree.cut(m).unwrap();
        assert_eq!(cut.len(), m);
        let mut covered: Vec<u32> = cut
            .iter()
            .flat_map(|c| c.point_indices.iter().copied())
            .collect();
        covered.sort();
        assert_eq!(
            covered,
            (0..n_points as u32).collect::<Vec<_>>(),
            "cut({m}) does not cover every point once"
        );
    }
    assert!(tree.cut(0).is_err() && tree.cut(n + 1).is_err());
}

fn three_parts(rng: &mut rand_chacha::ChaCha8Rng) -> (Vec<Superquadric>, Vec<Point3<f64>>) {
    let parts = vec![
        Superquadric::new(
            [0.04, 0.03, 0.05],
            [0.3, 0.8],
            Isometry3::new(Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.2, 0.1, 0.0)),
        )
        .unwrap(),
        Superquadric::new(
            [0.05, 0.02, 0.03],
            [1.0, 1.0],
            Isometry3::new(Vector3::new(0.25, 0.0, 0.0), Vector3::new(0.0, 0.4, 0.3)),
        )
        .unwrap(),
        Superquadric::new(
            [0.03, 0.03, 0.06],
            [1.5, 0.4],
            Isometry3::new(Vector3::new(0.0, 0.25, 0.05), Vector3::new(-0.3, 0.0, 0.2)),
        )
        .unwrap(),
    ];
    let pts = parts.iter().flat_map(|p| cloud_of(p, 1500, rng)).collect();
    (parts, pts)
}

#[test]
fn three_separated_superquadrics_give_three_matching_leaves() {
    let mut rng = rng(21);
    let (parts, pts) = three_parts(&mut rng);
    let opts = DecomposeOptions {
        leaves: 3,
        ..Default::default()
    };
    let result = decompose(&pts, &opts).unwrap();
    check_structure(&result.tree, pts.len());
    let mut matched = [false; 3];
    for leaf in result.tree.leaves() {
        let (best, err) = parts
            .iter()
            .enumerate()
            .map(|(i, p)| (i, surface_error(&leaf.superquadric, p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(
            err < 0.02,
            "leaf {} is {:.2} % off its nearest part",
            leaf.id,
            100.0 * err
        );
        assert!(!matched[best], "two leaves matched part {best}");
        matched[best] = true;
    }
    // The parts are 25 cm apart: no k-NN link, so the merge had to bridge them.
    assert!(result.warnings.iter().any(|w| w.contains("separate parts")));
}

#[test]
fn two_boxes_ten_centimetres_apart_reach_one_root() {
    let mut rng = rng(4);
    let a = Superquadric::new([0.03, 0.03, 0.03], [0.1, 0.1], Isometry3::identity()).unwrap();
    let b = a.transformed(&Isometry3::translation(0.16, 0.0, 0.0));
    let mut pts = cloud_of(&a, 2000, &mut rng);
    pts.extend(cloud_of(&b, 2000, &mut rng));
    let result = decompose(&pts, &DecomposeOptions::default()).unwrap();
    check_structure(&result.tree, pts.len());
    assert_eq!(result.tree.leaf_count(), 6);
}

#[test]
fn finer_cuts_fit_better_on_a_composite_shape() {
    let mut rng = rng(9);
    let (_, pts) = three_parts(&mut rng);
    let tree = decompose(&pts, &DecomposeOptions::default()).unwrap().tree;
    check_structure(&tree, pts.len());
    let cut_error = |m: usize| {
        let total: f64 = tree
            .cut(m)
            .unwrap()
            .iter()
            .map(|node| {
                node.point_indices
                    .iter()
                    .map(|&i| node.superquadric.radial_distance(&pts[i as usize], false))
                    .sum::<f64>()
            })
            .sum();
        total / pts.len() as f64
    };
    assert!(cut_error(6) < cut_error(1));
    assert!(cut_error(3) < 0.5 * cut_error(1));
}

#[test]
fn same_seed_same_tree_with_one_or_two_threads() {
    let mut rng = rng(33);
    let (_, pts) = three_parts(&mut rng);
    let run = |threads: usize, parallel: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            decompose(
                &pts,
                &DecomposeOptions {
                    seed: 5,
                    parallel,
                    ..Default::default()
                },
            )
            .unwrap()
            .tree
        })
    };
    let one = run(1, true);
    assert_eq!(one, run(2, true));
    assert_eq!(one, run(2, false));
}

#[test]
fn degenerate_input_is_an_error_or_a_documented_smaller_tree() {
    let plate: Vec<_> = (0..400)
        .map(|i| Point3::new((i % 20) as f64 * 0.01, (i / 20) as f64 * 0.01, 0.0))
        .collect();
    let line: Vec<_> = (0..400)
        .map(|i| Point3::new(i as f64 * 0.001, 0.0, 0.0))
        .collect();
    let ten: Vec<_> = (0..10)
        .map(|i| Point3::new(i as f64, (i * i) as f64, (i * i * i) as f64))
        .collect();
    for (name, pts) in [("plate", plate), ("line", line), ("ten points", ten)] {
        assert!(
            matches!(
                decompose(&pts, &DecomposeOptions::default()),
                Err(Error::Fit(_))
            ),
            "{name}"
        );
    }
    let mut rng = rng(1);
    let sphere = Superquadric::new([0.05; 3], [1.0, 1.0], Isometry3::identity()).unwrap();
    let few = cloud_of(&sphere, 30, &mut rng);
    let result = decompose(&few, &DecomposeOptions::default()).unwrap();
    assert!(result.tree.leaf_count() < 6);
    check_structure(&result.tree, few.len());
    assert!(result
        .warnings
        .iter()
        .any(|w| w.contains("fewer than the 6 leaves")));
    let zero = DecomposeOptions {
        leaves: 0,
        ..Default::default()
    };
    assert!(decompose(&few, &zero).is_err());
    let one = decompose(
        &few,
        &DecomposeOptions {
            leaves: 1,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(one.tree.nodes().len(), 1);
}

/// A flask-like cloud: a round body and a narrow neck on top, each part's points inside the
/// other part dropped; with the two parts.
fn body_and_neck(rng: &mut rand_chacha::ChaCha8Rng) -> ([Superquadric; 2], Vec<Point3<f64>>) {
    let body = Superquadric::new([0.05, 0.05, 0.045], [1.0, 1.0], Isometry3::identity()).unwrap();
    let neck = Superquadric::new(
        [0.012, 0.012, 0.05],
        [0.2, 1.0],
        Isometry3::translation(0.0, 0.0, 0.08),
    )
    .unwrap();
    let mut pts: Vec<Point3<f64>> = cloud_of(&body, 4000, rng)
        .into_iter()
        .filter(|p| neck.inside_outside(p) > 1.0)
        .collect();
    pts.extend(
        cloud_of(&neck, 1000, rng)
            .into_iter()
            .filter(|p| body.inside_outside(p) > 1.0),
    );
    ([body, neck], pts)
}

/// Share of `sq`'s surface (its tessellation's vertices) more than `margin` outside both parts
/// (distance to the nearest of the parts' dense surface points, for samples inside neither).
fn outside_share(sq: &Superquadric, parts: &[Superquadric; 2], margin: f64) -> f64 {
    let dense: Vec<Point3<f64>> = parts.iter().flat_map(|p| surface_points(p, 128)).collect();
    let samples = surface_points(sq, 32);
    let outside = samples
        .iter()
        .filter(|s| parts.iter().all(|p| p.inside_outside(s) > 1.0))
        .filter(|s| dense.iter().all(|d| (*s - d).norm() > margin))
        .count();
    outside as f64 / samples.len() as f64
}

#[test]
fn heavier_internal_weight_keeps_the_merges_on_a_flask_and_leaves_the_leaves() {
    let (parts, pts) = body_and_neck(&mut rng(8));
    let two_sided = DecomposeOptions {
        two_sided: true,
        ..Default::default()
    };
    let same_weight = DecomposeOptions {
        internal_surface_weight: two_sided.surface_weight,
        ..two_sided.clone()
    };
    let heavier = decompose(&pts, &two_sided).unwrap().tree;
    let merged = decompose(&pts, &same_weight).unwrap().tree;
    check_structure(&heavier, pts.len());
    let n = heavier.leaf_count();
    assert_eq!(
        heavier.leaves(),
        merged.leaves(),
        "the leaves must not change"
    );
    for (a, b) in heavier.nodes()[n..].iter().zip(&merged.nodes()[n..]) {
        assert_eq!(
            (a.children, &a.point_indices),
            (b.children, &b.point_indices)
        );
    }
    let (before, after) = (
        outside_share(&merged.root().superquadric, &parts, 0.005),
        outside_share(&heavier.root().superquadric, &parts, 0.005),
    );
    assert!(
        before > 0.02,
        "the root is expected to reach past the neck ({before:.3})"
    );
    assert!(
        after <= 0.5 * before,
        "root outside share {before:.3} → {after:.3}"
    );
    // Pulled in, the root is the body (the part most points lie on), not something smaller.
    let off_body = surface_error(&heavier.root().superquadric, &parts[0]);
    assert!(
        off_body < 0.03,
        "the root is {:.1} % off the body",
        100.0 * off_body
    );
}
