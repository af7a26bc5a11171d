//! The multi-start fit against known superquadrics (the acceptance numbers).

mod common;

use _core::superquadric::{fit_superquadric, CutPlane, FitOptions};
use _core::Error;
use common::*;
use nalgebra::{Point3, Vector3};
use rand::Rng;

#[test]
fn forty_random_noisy_superquadrics() {
    let mut rng = rng(2024);
    let mut errors = Vec::new();
    for trial in 0..40 {
        let truth = random_superquadric(&mut rng);
        let cloud = noisy_cloud(&truth, 1000, 0.01 * mean_size(&truth), &mut rng);
        let fit = fit_superquadric(&cloud, &FitOptions::default()).unwrap();
        let err = surface_error(&fit.superquadric, &truth);
        assert!(
            err < 0.02,
            "trial {trial}: surface error {err} (truth {truth:?}, fit {:?})",
            fit.superquadric
        );
        errors.push(err);
    }
    let med = median(&mut errors);
    println!(
        "median surface error {:.4} %, worst {:.4} %",
        100.0 * med,
        100.0 * errors[39]
    );
    assert!(med < 0.002, "median surface error {med}");
}

#[test]
fn half_clouds_with_cut_plane_starts() {
    let mut rng = rng(99);
    let mut errors = Vec::new();
    let mut whole = Vec::new();
    for _ in 0..30 {
        let truth = random_superquadric(&mut rng);
        let dense = surface_points(&truth, 96);
        let centroid =
            Point3::from(dense.iter().map(|p| p.coords).sum::<Vector3<f64>>() / dense.len() as f64);
        let normal = Vector3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)).normalize();
        let half: Vec<_> = dense
            .into_iter()
            .filter(|p| (p - centroid).dot(&normal) > 0.0)
            .collect();
        let cloud: Vec<_> = (0..2000)
            .map(|_| half[rng.random_range(0..half.len())])
            .collect();
        let opts = FitOptions {
            cut_plane: Some(CutPlane {
                point: centroid,
                normal,
            }),
            ..FitOptions::default()
        };
        let fit = fit_superquadric(&cloud, &opts).unwrap();
        // The half-cloud measure: mean |radial distance| of the cloud over the mean size.
        errors.push(fit.mean_radial_error / mean_size(&truth));
        whole.push(surface_error(&fit.superquadric, &truth));
    }
    let whole_bad = whole.iter().filter(|e| **e > 0.01).count();
    let whole_med = median(&mut whole);
    println!(
        "half clouds vs the whole true surface: median {:.3} %, {whole_bad}/30 above 1 %",
        100.0 * whole_med
    );
    let bad = errors.iter().filter(|e| **e > 0.01).count();
    let med = median(&mut errors);
    println!(
        "half clouds: median {:.3} %, {bad}/30 above 1 %",
        100.0 * med
    );
    assert!(med < 0.01);
}

#[test]
fn fit_moves_with_the_input() {
    let mut rng = rng(3);
    for _ in 0..6 {
        let truth = random_superquadric(&mut rng);
        let cloud = noisy_cloud(&truth, 800, 0.005 * mean_size(&truth), &mut rng);
        let fit = fit_superquadric(&cloud, &FitOptions::default())
            .unwrap()
            .superquadric;
        let motion = random_pose(&mut rng, 1.0);
        let moved: Vec<_> = cloud.iter().map(|p| motion * p).collect();
        let refit = fit_superquadric(&moved, &FitOptions::default())
            .unwrap()
            .superquadric;
        let err = surface_error(&refit, &fit.transformed(&motion));
        assert!(err < 0.001, "moved fit differs by {err}");
    }
}

#[test]
fn same_seed_same_fit_with_or_without_threads() {
    let mut rng = rng(8);
    let truth = random_superquadric(&mut rng);
    let cloud = noisy_cloud(&truth, 3000, 0.01 * mean_size(&truth), &mut rng);
    let a = fit_superquadric(
        &cloud,
        &FitOptions {
            seed: 4,
            ..FitOptions::default()
        },
    )
    .unwrap();
    let b = fit_superquadric(
        &cloud,
        &FitOptions {
            seed: 4,
            parallel: false,
            ..FitOptions::default()
        },
    )
    .unwrap();
    assert_eq!(a.superquadric, b.superquadric);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.points_used, 1000);
}

#[test]
fn degenerate_clouds_are_refused() {
    let line: Vec<_> = (0..50)
        .map(|i| Point3::new(i as f64, 2.0 * i as f64, 0.0))
        .collect();
    let plane: Vec<_> = (0..50)
        .map(|i| Point3::new((i % 7) as f64, (i / 7) as f64, 1.0))
        .collect();
    let same = vec![Point3::new(1.0, 1.0, 1.0); 40];
    let few: Vec<_> = (0..10)
        .map(|i| Point3::new(i as f64, (i * i) as f64, (i * i * i) as f64))
        .collect();
    let mut nan = plane.clone();
    nan[3].y = f64::NAN;
    for (name, cloud) in [
        ("line", line),
        ("plane", plane),
        ("same", same),
        ("few", few),
        ("nan", nan),
    ] {
        match fit_superquadric(&cloud, &FitOptions::default()) {
            Err(Error::Fit(msg)) => assert!(!msg.is_empty(), "{name}"),
            other => panic!("{name}: expected a fit error, got {other:?}"),
        }
    }
}
