use nalgebra::Point3;

use super::farthest_split::{finish_run, next_distance};
use super::farthest_tree::FarthestTree;
use crate::error::{input_err, Result};

/// Most surface samples one call returns unless told otherwise (`sample_surface`'s
/// `max_samples`, and so the uniform baseline's candidates): a million samples take about
/// 4.5 s and 0.5 GB on a 2-core machine. A limit against a typo (a spacing in millimetres, a
/// count with three zeros too many), not against a user who asks knowingly.
pub const MAX_SURFACE_SAMPLES: u64 = 1_000_000;

/// Random draws per returned sample allowed at the limit: the default oversampling
/// (`sample_surface`'s `oversample`), so draws stay within this many times `max_samples`.
pub const DRAWS_PER_SAMPLE: u64 = 4;

/// Surface samples `sample_surface` returns by default: about 3 mm apart on a 15 cm object,
/// ten times finer than the paper's 1-inch candidate spacing.
pub const DEFAULT_SURFACE_SAMPLES: usize = 4000;

/// Checks a sampling request: `count` samples thinned from `count × oversample` random draws,
/// both at least 1, `count` at most `max_samples` (default [`MAX_SURFACE_SAMPLES`]) and the
/// draws at most [`DRAWS_PER_SAMPLE`] × `max_samples`.
pub fn check_sample_budget(count: i128, oversample: i128, max_samples: Option<i128>) -> Result<()> {
    let max = max_samples.unwrap_or(MAX_SURFACE_SAMPLES as i128);
    if max < 1 {
        return Err(input_err!("max_samples must be at least 1, got {max}"));
    }
    if count < 1 || oversample < 1 {
        return Err(input_err!(
            "count and oversample must be at least 1, got {count} and {oversample}"
        ));
    }
    if count > max {
        return Err(input_err!(
            "{count} samples exceed max_samples = {max}; pass a larger max_samples to allow them \
             (a million take about 4.5 s)"
        ));
    }
    let draws = count.saturating_mul(oversample);
    let most = max.saturating_mul(DRAWS_PER_SAMPLE as i128);
    if draws > most {
        return Err(input_err!(
            "{count} samples × oversample {oversample} = {draws} draws exceed {most} \
             ({DRAWS_PER_SAMPLE} × max_samples); lower oversample or raise max_samples"
        ));
    }
    Ok(())
}

/// When farthest-point sampling stops.
#[derive(Debug, Clone, Copy)]
pub enum StopRule {
    /// After this many points (or all of them, if fewer).
    Count(usize),
    /// When every input point lies within this distance of a chosen point. All chosen points are
    /// then at least this far apart, so the result is an even sampling at about this spacing.
    Radius(f64),
}

/// Picks between two looks for a cancellation (a few milliseconds of work).
pub(super) const INTERRUPT_POLL: usize = 1024;

/// Below this many point-distance evaluations a plain scan beats the heap and grid.
const DENSE_SCAN_WORK: usize = 1 << 20;

/// Farthest-point sampling by a plain scan over squared distances: O(n·k), branch-light and
/// vectorisable, the fastest way for small clouds. The tree ranks the rounded distances (square
/// roots) instead; the two differ only where two different squares round to the same root, and
/// each keeps the picks of earlier releases.
fn dense_farthest_points(points: &[Point3<f64>], count: usize, first: usize) -> Vec<usize> {
    let xs: Vec<f64> = points.iter().map(|p| p.x).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.y).collect();
    let zs: Vec<f64> = points.iter().map(|p| p.z).collect();
    let mut dist = vec![f64::INFINITY; points.len()];
    let mut order = Vec::with_capacity(count);
    let mut pick = first;
    loop {
        order.push(pick);
        dist[pick] = 0.0;
        if order.len() >= count {
            break;
        }
        let (px, py, pz) = (xs[pick], ys[pick], zs[pick]);
        // Update and arg-max in one pass; comparisons (not f64::min) keep the loop vectorisable.
        let mut best = 0;
        let mut best_d = f64::NEG_INFINITY;
        for (j, d) in dist.iter_mut().enumerate() {
            let dd = (xs[j] - px) * (xs[j] - px)
                + (ys[j] - py) * (ys[j] - py)
                + (zs[j] - pz) * (zs[j] - pz);
            let v = if dd < *d { dd } else { *d };
            *d = v;
            if v > best_d {
                best_d = v;
                best = j;
            }
        }
        if dist[best] <= 0.0 {
            break;
        }
        pick = best;
    }
    order
}

/// Farthest-point sampling: starting from `first`, repeatedly take the point farthest from all
/// points taken so far. Gives spatially even, deterministic subsets (a function of the points and
/// `first` only, so it moves with the cloud under rigid motions). Returns indices in the order
/// taken. Small jobs scan; large ones walk a k-d tree that keeps each node's farthest point, so
/// each step only revisits points near the new pick (near-linear in the points). Fails only when
/// the working memory cannot be allocated.
pub fn farthest_point_sampling(
    points: &[Point3<f64>],
    stop: StopRule,
    first: usize,
) -> Result<Vec<usize>> {
    let n = points.len();
    let target = match stop {
        StopRule::Count(k) => k.min(n),
        StopRule::Radius(_) => n,
    };
    if target == 0 {
        return Ok(Vec::new());
    }
    let first = first.min(n - 1);
    if let StopRule::Count(k) = stop {
        if n.saturating_mul(k) <= DENSE_SCAN_WORK {
            return Ok(dense_farthest_points(points, target, first));
        }
    }
    tree_farthest_points(points, stop, target, first, SEQUENTIAL_PICKS)
}

/// Picks taken one by one before the halves below the root sample in parallel: early picks
/// reach far, so nearly every one would cross between the halves and end a parallel phase.
const SEQUENTIAL_PICKS: usize = 128;

/// Farthest-point sampling on a [`FarthestTree`]: each step updates the points within the
/// current covering radius of the new pick and reads the next pick off the root. After
/// `sequential` picks the two halves below the root continue in parallel
/// (`farthest_split.rs`), with the same picks.
fn tree_farthest_points(
    points: &[Point3<f64>],
    stop: StopRule,
    target: usize,
    first: usize,
    sequential: usize,
) -> Result<Vec<usize>> {
    let min_gap = match stop {
        StopRule::Radius(r) => r,
        StopRule::Count(_) => 0.0,
    };
    let mut tree = FarthestTree::new(points)?;
    let mut order = Vec::new();
    order
        .try_reserve_exact(target)
        .map_err(|_| input_err!("not enough memory for {target} farthest-point samples"))?;
    let (mut pos, mut reach) = (tree.position(first), f64::INFINITY);
    loop {
        order.push(tree.input_index(pos));
        if order.len() >= target {
            break;
        }
        if order.len() % INTERRUPT_POLL == 0 {
            crate::interrupt::check()?;
        }
        tree.take(pos, reach);
        if order.len() >= sequential {
            finish_run(&mut tree, &mut order, target, min_gap)?;
            break;
        }
        let best = tree.best();
        match next_distance(best, min_gap) {
            Some(dist) => (pos, reach) = (best.pos as usize, dist),
            None => break,
        }
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize) -> Vec<Point3<f64>> {
        // A deterministic scatter on a bumpy sphere (no ties between distances).
        (0..n)
            .map(|i| {
                let t = i as f64 * 2.399_963;
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt() * (1.0 + 0.05 * (7.0 * t).sin());
                Point3::new(r * t.cos(), r * t.sin(), z)
            })
            .collect()
    }

    /// The textbook O(n·k) run on rounded distances (the square root taken), ties to the lower
    /// index: the rule the tree follows.
    fn textbook(pts: &[Point3<f64>], count: usize, first: usize) -> Vec<usize> {
        let mut dist = vec![f64::INFINITY; pts.len()];
        let mut picks = vec![first];
        while picks.len() < count {
            let last = pts[*picks.last().unwrap()];
            for (d, p) in dist.iter_mut().zip(pts) {
                *d = d.min((p - last).norm());
            }
            for &i in &picks {
                dist[i] = f64::NEG_INFINITY;
            }
            let (mut best, mut most) = (0, f64::NEG_INFINITY);
            for (i, &d) in dist.iter().enumerate() {
                if d > most {
                    (best, most) = (i, d);
                }
            }
            if most <= 0.0 {
                break;
            }
            picks.push(best);
        }
        picks
    }

    /// The tree's picks one by one and with the halves in parallel from the second pick on, or
    /// from the 40th.
    fn tree_runs(
        pts: &[Point3<f64>],
        stop: StopRule,
        target: usize,
        first: usize,
    ) -> Vec<Vec<usize>> {
        [usize::MAX, 1, 40]
            .iter()
            .map(|&sequential| tree_farthest_points(pts, stop, target, first, sequential).unwrap())
            .collect()
    }

    fn assert_all_equal_to(expected: &[usize], runs: &[Vec<usize>]) {
        for (k, run) in runs.iter().enumerate() {
            assert_eq!(expected, &run[..], "run {k}");
        }
    }

    #[test]
    fn dense_scan_and_tree_pick_the_same_points() {
        // No two distances here round to the same value, so the plain scan's squared distances
        // and the tree's rounded ones agree.
        let pts = cloud(3000);
        let dense = dense_farthest_points(&pts, 1500, 17);
        assert_eq!(dense, textbook(&pts, 1500, 17));
        assert_all_equal_to(&dense, &tree_runs(&pts, StopRule::Count(1500), 1500, 17));
    }

    #[test]
    fn a_large_cloud_picks_as_the_textbook_run() {
        // The build's halves in parallel, and many phases.
        let pts = cloud(150_000);
        let expected = textbook(&pts, 300, 99);
        assert_all_equal_to(&expected, &tree_runs(&pts, StopRule::Count(300), 300, 99));
    }

    #[test]
    fn ties_go_to_the_lower_index_on_every_path() {
        // A lattice: many exactly equal distances.
        let pts: Vec<Point3<f64>> = (0..3000)
            .map(|i| Point3::new((i % 20) as f64, ((i / 20) % 15) as f64, (i / 300) as f64))
            .collect();
        let expected = textbook(&pts, 900, 1234);
        assert_eq!(expected, dense_farthest_points(&pts, 900, 1234));
        assert_all_equal_to(&expected, &tree_runs(&pts, StopRule::Count(900), 900, 1234));
    }

    #[test]
    fn far_apart_halves_and_duplicates_run_to_the_end() {
        // Two clusters far apart (no pick reaches across), every point twice: the run ends at
        // the first zero distance, after each distinct point once.
        let one = cloud(600);
        let mut pts: Vec<Point3<f64>> = one.clone();
        pts.extend(
            one.iter()
                .map(|p| p + nalgebra::Vector3::new(50.0, 0.0, 0.0)),
        );
        let doubled: Vec<Point3<f64>> = pts.iter().chain(pts.iter()).copied().collect();
        let n = doubled.len();
        let expected = textbook(&doubled, n, 5);
        assert_eq!(expected.len(), pts.len());
        assert_all_equal_to(&expected, &tree_runs(&doubled, StopRule::Count(n), n, 5));
    }

    #[test]
    fn radius_rule_stops_at_the_same_pick_on_every_path() {
        let pts = cloud(4000);
        let runs = tree_runs(&pts, StopRule::Radius(0.05), pts.len(), 0);
        assert!(runs[0].len() > 100 && runs[0].len() < pts.len());
        assert_all_equal_to(&runs[0].clone(), &runs);
    }

    #[test]
    fn picks_are_the_same_on_one_thread() {
        let pts = cloud(20_000);
        let many = tree_farthest_points(&pts, StopRule::Count(8000), 8000, 3, 1).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let one =
            pool.install(|| tree_farthest_points(&pts, StopRule::Count(8000), 8000, 3, 1).unwrap());
        assert_eq!(many, one);
    }

    #[test]
    fn radius_rule_gives_a_covering_with_minimum_gap() {
        let pts = cloud(4000);
        let picked = farthest_point_sampling(&pts, StopRule::Radius(0.2), 0).unwrap();
        for (a, &i) in picked.iter().enumerate() {
            for &j in &picked[..a] {
                assert!((pts[i] - pts[j]).norm() >= 0.2);
            }
        }
        for p in &pts {
            let d = picked
                .iter()
                .map(|&i| (pts[i] - p).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d < 0.2);
        }
    }
}
