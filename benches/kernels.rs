//! `cargo bench`: the core kernels, each on deterministic synthetic input.

use std::hint::black_box;

use _core::decompose::{decompose, DecomposeOptions};
use _core::quality::{
    epsilon_at_least, grasp_quality, grasp_wrenches, hull_depth_reference, ConvexHull,
    QualityOptions,
};
use _core::superquadric::{fit_superquadric, FitOptions};
use _core::Superquadric;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{Isometry3, Point3, SVector, Vector3};

/// A fixed, oriented, non-trivial superquadric.
fn reference_superquadric() -> Superquadric {
    let pose = Isometry3::new(
        Vector3::new(0.02, -0.01, 0.05),
        Vector3::new(0.3, -0.5, 0.8),
    );
    Superquadric::new([0.08, 0.05, 0.03], [0.6, 1.3], pose).unwrap()
}

/// `n` points on the surface of `sq`, pushed in and out by a deterministic ±1 % ripple.
fn cloud(sq: &Superquadric, n: usize) -> Vec<Point3<f64>> {
    let dense = sq.tessellate(128).unwrap().vertices;
    (0..n)
        .map(|i| {
            let p = dense[(i * 7919) % dense.len()];
            let c = sq.pose().translation.vector;
            let ripple = 1.0 + 0.01 * ((i as f64) * 0.37).sin();
            Point3::from(c + (p.coords - c) * ripple)
        })
        .collect()
}

fn radial_distance(c: &mut Criterion) {
    let sq = reference_superquadric();
    let pts = cloud(&sq, 100_000);
    c.bench_function("radial_distance/100k", |b| {
        b.iter(|| {
            pts.iter()
                .map(|p| sq.radial_distance(black_box(p), true))
                .sum::<f64>()
        })
    });
}

fn fit(c: &mut Criterion) {
    let sq = reference_superquadric();
    let mut group = c.benchmark_group("fit_superquadric");
    for &n in &[500usize, 1000, 2000] {
        let pts = cloud(&sq, n);
        let one_core = FitOptions {
            parallel: false,
            max_points: n,
            ..FitOptions::default()
        };
        group.bench_with_input(BenchmarkId::new("one_core", n), &pts, |b, pts| {
            b.iter(|| fit_superquadric(black_box(pts), &one_core).unwrap())
        });
        let threads = FitOptions {
            max_points: n,
            ..FitOptions::default()
        };
        group.bench_with_input(BenchmarkId::new("threads", n), &pts, |b, pts| {
            b.iter(|| fit_superquadric(black_box(pts), &threads).unwrap())
        });
    }
    group.finish();
}

fn sample_surface(c: &mut Criterion) {
    let sq = reference_superquadric();
    c.bench_function("sample_surface/25.4mm", |b| {
        b.iter(|| sq.sample_surface(black_box(0.0254)).unwrap())
    });
}

/// 5000 points on a composite object: a body, a handle-like arm and a cap, touching.
fn composite_cloud() -> Vec<Point3<f64>> {
    let parts = [
        Superquadric::new([0.04, 0.04, 0.07], [0.4, 1.0], Isometry3::identity()).unwrap(),
        Superquadric::new(
            [0.01, 0.012, 0.035],
            [1.0, 1.0],
            Isometry3::translation(0.05, 0.0, 0.0),
        )
        .unwrap(),
        Superquadric::new(
            [0.015, 0.015, 0.02],
            [0.6, 1.0],
            Isometry3::translation(0.0, 0.0, 0.085),
        )
        .unwrap(),
    ];
    let counts = [3600, 700, 700];
    parts
        .iter()
        .zip(counts)
        .flat_map(|(p, n)| cloud(p, n))
        .collect()
}

fn tree(c: &mut Criterion) {
    let pts = composite_cloud();
    let mut group = c.benchmark_group("decompose");
    group.sample_size(10);
    // The paper's one-sided fits under the names these figures have always had (the README's
    // history, and its check of the machine's speed), then the default two-sided tree.
    let paper = DecomposeOptions {
        two_sided: false,
        ..DecomposeOptions::default()
    };
    group.bench_function("n6/5000_points", |b| {
        b.iter(|| decompose(black_box(&pts), &paper).unwrap())
    });
    let one_core = DecomposeOptions {
        parallel: false,
        ..paper.clone()
    };
    group.bench_function("n6/5000_points/one_core", |b| {
        b.iter(|| decompose(black_box(&pts), &one_core).unwrap())
    });
    group.bench_function("n6/5000_points/two_sided", |b| {
        b.iter(|| decompose(black_box(&pts), &DecomposeOptions::default()).unwrap())
    });
    group.finish();
}

/// `count` contacts spread over a 5 cm sphere, pushing inwards with a fixed tilt.
fn contacts(count: usize) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
    (0..count)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / count as f64;
            let a = k as f64 * 2.399_963;
            let d = Vector3::new(
                (1.0 - z * z).sqrt() * a.cos(),
                (1.0 - z * z).sqrt() * a.sin(),
                z,
            );
            let tilt = Vector3::new(0.1 * a.sin(), 0.1 * a.cos(), 0.05);
            (Point3::from(d * 0.05), (-d + tilt).normalize())
        })
        .unzip()
}

fn epsilon(c: &mut Criterion) {
    let mut group = c.benchmark_group("epsilon_quality");
    let both = QualityOptions::default();
    let eps_only = QualityOptions {
        volume: false,
        ..QualityOptions::default()
    };
    for &count in &[3usize, 6, 12] {
        let (pts, nrm) = contacts(count);
        for (name, opts) in [("eps_and_volume", &both), ("eps_only", &eps_only)] {
            group.bench_with_input(BenchmarkId::new(name, count), &count, |b, _| {
                b.iter(|| {
                    grasp_quality(black_box(&pts), &nrm, &Point3::origin(), 0.05, opts).unwrap()
                })
            });
        }
        // The threshold form at the paper's 0.1 (these grasps are far above it) and just below
        // and above the exact ε (the hardest calls: the search must run to the end).
        let eps = grasp_quality(&pts, &nrm, &Point3::origin(), 0.05, &eps_only)
            .unwrap()
            .epsilon;
        for (name, t) in [
            ("at_least_0.1", 0.1),
            ("at_least_eps", eps),
            ("at_least_2eps", 2.0 * eps),
        ] {
            group.bench_with_input(BenchmarkId::new(name, count), &count, |b, _| {
                b.iter(|| {
                    epsilon_at_least(black_box(&pts), &nrm, &Point3::origin(), 0.05, &eps_only, t)
                        .unwrap()
                })
            });
        }
        // The reference builder (the pre-engine hull) on the same wrenches, for the ratio.
        let w: Vec<SVector<f64, 6>> = grasp_wrenches(&pts, &nrm, &Point3::origin(), 0.05, &both)
            .unwrap()
            .iter()
            .map(|x| SVector::from(*x))
            .collect();
        group.bench_with_input(
            BenchmarkId::new("reference_hull_and_volume", count),
            &count,
            |b, _| b.iter(|| ConvexHull::reference(black_box(&w)).unwrap().volume),
        );
        group.bench_with_input(
            BenchmarkId::new("reference_eps_only", count),
            &count,
            |b, _| b.iter(|| hull_depth_reference(black_box(&w), &SVector::zeros()).unwrap()),
        );
    }
    group.finish();
}

criterion_group! {
    name = kernels;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = radial_distance, fit, sample_surface, tree, epsilon
}
criterion_main!(kernels);
