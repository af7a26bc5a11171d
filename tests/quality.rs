//! Grasp quality against independent truth: the support function of the wrench set for ε,
//! analytic contact layouts, invariance under rotation, and the degenerate outcomes.

mod common;

use _core::quality::{
    epsilon_at_least, grasp_quality, grasp_wrenches, hull_depth, hull_depth_reference, Closure,
    ConvexHull, HullError, QualityOptions, WrenchSpace,
};
use common::*;
use nalgebra::{Point3, SVector, Vector3};
use rand::Rng;

type V6 = SVector<f64, 6>;

/// An upper bound on ε without any hull: the inscribed radius about the origin is the minimum
/// over unit directions u of the support function max_i w_i·u; random search plus local
/// refinement finds a direction close to the minimum.
fn epsilon_by_support(wrenches: &[[f64; 6]], rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    let w: Vec<V6> = wrenches.iter().map(|x| V6::from_column_slice(x)).collect();
    let support = |u: &V6| w.iter().map(|x| x.dot(u)).fold(f64::NEG_INFINITY, f64::max);
    let mut best_u = V6::zeros();
    let mut best = f64::INFINITY;
    for _ in 0..40_000 {
        let u = V6::from_fn(|_, _| gauss(rng)).normalize();
        let s = support(&u);
        if s < best {
            best = s;
            best_u = u;
        }
    }
    let mut step = 0.1;
    while step > 1e-9 {
        let mut improved = false;
        for _ in 0..200 {
            let u = (best_u + V6::from_fn(|_, _| gauss(rng)) * step).normalize();
            let s = support(&u);
            if s < best {
                best = s;
                best_u = u;
                improved = true;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    best
}

/// The hull is a hull: every wrench lies inside every facet plane, every facet's vertices lie
/// on its plane, and every ridge is shared by exactly two facets (a closed surface).
fn assert_valid_hull(wrenches: &[[f64; 6]]) {
    let pts: Vec<V6> = wrenches.iter().map(|x| V6::from_column_slice(x)).collect();
    let hull = ConvexHull::new(&pts).unwrap();
    let mut ridges = std::collections::HashMap::new();
    for f in &hull.facets {
        for p in &pts {
            assert!(
                f.normal.dot(p) <= f.offset + 1e-9,
                "a wrench lies outside a facet"
            );
        }
        for &v in &f.vertices {
            assert!((f.normal.dot(&pts[v as usize]) - f.offset).abs() < 1e-9);
        }
        for skip in 0..6 {
            let mut ridge: Vec<u32> = f
                .vertices
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != skip)
                .map(|(_, &v)| v)
                .collect();
            ridge.sort();
            *ridges.entry(ridge).or_insert(0) += 1;
        }
    }
    assert!(
        ridges.values().all(|&c| c == 2),
        "the hull surface is not closed"
    );
}

/// ε against the independent checks: a valid hull, and the support-function upper bound.
fn assert_epsilon_checks(epsilon: f64, wrenches: &[[f64; 6]], rng: &mut rand_chacha::ChaCha8Rng) {
    assert_valid_hull(wrenches);
    let bound = epsilon_by_support(wrenches, rng);
    assert!(
        epsilon <= bound + 1e-12,
        "ε {epsilon} above the support bound {bound}"
    );
    assert!(
        bound <= 1.05 * epsilon,
        "ε {epsilon} far below the support bound {bound}"
    );
}

fn equator_contacts(radius: f64, count: usize) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
    (0..count)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / count as f64;
            let p = Point3::new(radius * a.cos(), radius * a.sin(), 0.0);
            (p, -p.coords / radius)
        })
        .unzip()
}

#[test]
fn three_contacts_on_an_equator_are_force_closed_with_the_support_function_epsilon() {
    let (pts, nrm) = equator_contacts(0.04, 3);
    let opts = QualityOptions::default();
    let q = grasp_quality(&pts, &nrm, &Point3::origin(), 0.04, &opts).unwrap();
    assert_eq!(q.closure, Closure::ForceClosed);
    let w = grasp_wrenches(&pts, &nrm, &Point3::origin(), 0.04, &opts).unwrap();
    assert_epsilon_checks(q.epsilon, &w, &mut rng(1));
    // scipy.spatial.ConvexHull (Qhull) on the same 24 wrenches gives 0.554694462291888.
    assert!(
        (q.epsilon - 0.554_694_462_291_888).abs() < 1e-12,
        "ε {}",
        q.epsilon
    );
    // Less friction, smaller ε; no friction, no closure.
    let low = grasp_quality(
        &pts,
        &nrm,
        &Point3::origin(),
        0.04,
        &QualityOptions {
            friction: 0.3,
            ..opts.clone()
        },
    )
    .unwrap();
    assert!(low.epsilon < q.epsilon);
    let none = grasp_quality(
        &pts,
        &nrm,
        &Point3::origin(),
        0.04,
        &QualityOptions {
            friction: 0.0,
            ..opts
        },
    )
    .unwrap();
    assert!(!none.force_closure() && none.epsilon == 0.0);
}

#[test]
fn two_antipodal_frictionless_contacts_are_not_force_closed() {
    let (pts, nrm) = equator_contacts(0.05, 2);
    let opts = QualityOptions {
        friction: 0.0,
        ..Default::default()
    };
    let q = grasp_quality(&pts, &nrm, &Point3::origin(), 0.05, &opts).unwrap();
    assert!(!q.force_closure());
    assert_eq!(q.epsilon, 0.0);
    // With friction the pair still cannot resist torque about its axis with point contacts.
    let q = grasp_quality(
        &pts,
        &nrm,
        &Point3::origin(),
        0.05,
        &QualityOptions::default(),
    )
    .unwrap();
    assert!(!q.force_closure(), "{q:?}");
    // Soft fingers add torsion about the contact normal and close the grasp.
    let soft = QualityOptions {
        torsion: 0.01,
        ..Default::default()
    };
    let q = grasp_quality(&pts, &nrm, &Point3::origin(), 0.05, &soft).unwrap();
    assert_eq!(q.closure, Closure::ForceClosed);
}

#[test]
fn random_grasps_match_the_support_function_and_are_rotation_invariant() {
    let mut rng = rng(17);
    let mut closed = 0;
    for trial in 0..40 {
        let count = rng.random_range(3..=8);
        let centre = Point3::new(
            rng.random_range(-0.1..0.1),
            rng.random_range(-0.1..0.1),
            rng.random_range(-0.1..0.1),
        );
        let (pts, nrm): (Vec<_>, Vec<_>) = (0..count)
            .map(|_| {
                let d = Vector3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)).normalize();
                let tilt = Vector3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)) * 0.3;
                (centre + d * 0.05, (-d + tilt).normalize())
            })
            .unzip();
        let opts = QualityOptions {
            friction: rng.random_range(0.3..1.2),
            ..Default::default()
        };
        let q = grasp_quality(&pts, &nrm, &centre, 0.05, &opts).unwrap();
        // The ε-only search (nearest facets first, early stop) agrees with the whole hull.
        let fast = grasp_quality(
            &pts,
            &nrm,
            &centre,
            0.05,
            &QualityOptions {
                volume: false,
                ..opts.clone()
            },
        )
        .unwrap();
        assert!(
            (fast.epsilon - q.epsilon).abs() <= 1e-12 * q.epsilon.max(1.0),
            "trial {trial}"
        );
        assert_eq!(fast.closure, q.closure);
        assert!(fast.volume.is_none());
        if q.force_closure() {
            closed += 1;
            if trial % 4 == 0 {
                let w = grasp_wrenches(&pts, &nrm, &centre, 0.05, &opts).unwrap();
                assert_epsilon_checks(q.epsilon, &w, &mut rng);
            }
        }
        let motion = random_pose(&mut rng, 0.5);
        let moved_pts: Vec<_> = pts.iter().map(|p| motion * p).collect();
        let moved_nrm: Vec<_> = nrm.iter().map(|n| motion.rotation * n).collect();
        let moved = grasp_quality(&moved_pts, &moved_nrm, &(motion * centre), 0.05, &opts).unwrap();
        assert!(
            (moved.epsilon - q.epsilon).abs() < 1e-9 * q.epsilon.max(1e-3),
            "trial {trial}"
        );
        let (mv, qv) = (moved.volume.unwrap(), q.volume.unwrap());
        assert!((mv - qv).abs() < 1e-8 * qv.max(1e-12));
    }
    assert!(closed >= 10, "only {closed} of 40 random grasps closed");
}

#[test]
fn degenerate_sets_are_reported_as_such() {
    let origin = Point3::origin();
    let opts = QualityOptions::default();
    let one = grasp_quality(
        &[Point3::new(0.05, 0.0, 0.0)],
        &[-Vector3::x()],
        &origin,
        0.05,
        &opts,
    )
    .unwrap();
    assert!(matches!(one.closure, Closure::Degenerate(_)));
    let nan = grasp_quality(
        &[Point3::new(0.05, 0.0, 0.0); 3],
        &[Vector3::new(f64::NAN, 0.0, 0.0); 3],
        &origin,
        0.05,
        &opts,
    )
    .unwrap();
    assert!(matches!(nan.closure, Closure::Degenerate(_)));
    let empty = grasp_quality(&[], &[], &origin, 0.05, &opts).unwrap();
    assert!(matches!(empty.closure, Closure::Degenerate(_)));
    assert!(grasp_quality(&[origin], &[], &origin, 0.05, &opts).is_err());
    assert!(grasp_quality(&[origin], &[Vector3::x()], &origin, 0.0, &opts).is_err());
    let huge = QualityOptions {
        space: WrenchSpace::LInf,
        ..Default::default()
    };
    let (pts, nrm) = equator_contacts(0.05, 12);
    assert!(grasp_quality(&pts, &nrm, &origin, 0.05, &huge).is_err());
    let (pts, nrm) = equator_contacts(0.05, 3);
    let linf = grasp_quality(&pts, &nrm, &origin, 0.05, &huge).unwrap();
    let l1 = grasp_quality(&pts, &nrm, &origin, 0.05, &opts).unwrap();
    assert!(linf.force_closure() && linf.epsilon > l1.epsilon);
}

/// A random contact set of one of the kinds the planner meets, near-degenerate ones included:
/// general, coplanar contacts (normals in their plane), two contacts, and repeated contacts.
fn random_contacts(
    rng: &mut rand_chacha::ChaCha8Rng,
    kind: usize,
) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
    let count = if kind == 2 {
        2
    } else {
        rng.random_range(2..=8)
    };
    let mut pts = Vec::new();
    let mut nrm = Vec::new();
    for _ in 0..count {
        let mut d = Vector3::new(gauss(rng), gauss(rng), gauss(rng));
        if kind == 1 {
            d.z = 0.0;
        }
        let d = d.normalize();
        let mut tilt = Vector3::new(gauss(rng), gauss(rng), gauss(rng)) * 0.3;
        if kind == 1 {
            tilt.z = 0.0;
        }
        pts.push(Point3::from(d * rng.random_range(0.02..0.06)));
        nrm.push((-d + tilt).normalize());
    }
    if kind == 3 {
        let k = rng.random_range(0..count);
        pts.push(pts[k]);
        nrm.push(nrm[k]);
    }
    (pts, nrm)
}

/// The hull engine against the reference builder it replaced (its own Quickhull, kept as the
/// fallback), on random wrench sets: the same outcome, volume, facet depth and nearest-facet
/// depth; and the threshold form agreeing with ε ≥ t at ε itself, on either side of it and far
/// from it.
#[test]
fn engine_matches_the_reference_hull_and_the_threshold_form_agrees_with_epsilon() {
    let mut rng = rng(2014);
    let mut outcomes = [0usize; 3];
    for trial in 0..240 {
        let kind = trial % 4;
        let (pts, nrm) = random_contacts(&mut rng, kind);
        let opts = QualityOptions {
            friction: rng.random_range(0.1..1.5),
            cone_edges: rng.random_range(4..=10),
            volume: false,
            ..Default::default()
        };
        let w = grasp_wrenches(&pts, &nrm, &Point3::origin(), 0.06, &opts).unwrap();
        let v: Vec<V6> = w.iter().map(|x| V6::from_column_slice(x)).collect();
        let (new, old) = (ConvexHull::new(&v), ConvexHull::reference(&v));
        let (fast, slow) = (
            hull_depth(&v, &V6::zeros()),
            hull_depth_reference(&v, &V6::zeros()),
        );
        match (&new, &old) {
            (Ok(a), Ok(b)) => {
                assert!(
                    (a.volume - b.volume).abs() <= 1e-9 * b.volume.max(1e-12),
                    "trial {trial}"
                );
                let (da, db) = (a.depth(&V6::zeros()), b.depth(&V6::zeros()));
                assert!((da - db).abs() <= 1e-10, "trial {trial}: {da} vs {db}");
                // The nearest-facet searches give the depth when positive, and some
                // non-positive slack when the origin is outside.
                let clamp = |d: f64| if d > 1e-12 { d } else { 0.0 };
                let (fa, fb) = (fast.clone().unwrap(), slow.clone().unwrap());
                assert!(
                    (clamp(fa) - clamp(db)).abs() <= 1e-10
                        && (clamp(fb) - clamp(db)).abs() <= 1e-10,
                    "trial {trial}: {fa} {fb} {db}"
                );
            }
            (Err(a), Err(b)) => {
                assert_eq!(a, b, "trial {trial}");
                assert_eq!(fast.clone().unwrap_err(), *b, "trial {trial}");
            }
            _ => panic!("trial {trial}: engine {new:?} but reference {old:?}"),
        }
        let q = grasp_quality(&pts, &nrm, &Point3::origin(), 0.06, &opts).unwrap();
        outcomes[match q.closure {
            Closure::ForceClosed => 0,
            Closure::NotForceClosed => 1,
            Closure::Degenerate(_) => 2,
        }] += 1;
        let e = q.epsilon;
        let above = f64::from_bits(e.to_bits() + 1);
        let thresholds = [
            e,
            above,
            e * (1.0 - 1e-7),
            e * (1.0 + 1e-7),
            0.1,
            1e-13,
            0.0,
            -1.0,
        ];
        for t in thresholds {
            let answer = epsilon_at_least(&pts, &nrm, &Point3::origin(), 0.06, &opts, t).unwrap();
            assert_eq!(answer, e >= t, "trial {trial}: ε {e}, threshold {t}");
        }
    }
    assert!(
        outcomes.iter().all(|&c| c >= 20),
        "too few of some outcome: {outcomes:?}"
    );
}

/// The threshold form on the degenerate outcomes: ε is 0 there, so only t ≤ 0 passes.
#[test]
fn threshold_form_on_degenerate_sets() {
    let opts = QualityOptions::default();
    let one = [Point3::new(0.05, 0.0, 0.0)];
    let n = [-Vector3::x()];
    assert!(!epsilon_at_least(&one, &n, &Point3::origin(), 0.05, &opts, 1e-9).unwrap());
    assert!(epsilon_at_least(&one, &n, &Point3::origin(), 0.05, &opts, 0.0).unwrap());
    // No answer is true of a NaN threshold: it is an input error.
    assert!(epsilon_at_least(&one, &n, &Point3::origin(), 0.05, &opts, f64::NAN).is_err());
    let flat: Vec<V6> = (0..10)
        .map(|i| V6::new(i as f64, 1.0, 0.0, 0.0, (i % 3) as f64, 0.0))
        .collect();
    assert!(matches!(ConvexHull::new(&flat), Err(HullError::Flat(_))));
}
