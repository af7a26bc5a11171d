use nalgebra::Point3;
use rayon::prelude::*;

use super::farthest_tree::FarthestTree;
use crate::error::{input_err, Result};

/// Most surface samples one call returns unless told otherwise (`sample_surface`'s
/// `max_samples`, and so the uniform baseline's candidates): a million samples take about
/// 15 s and 0.5 GB on a 2-core machine. A limit against a typo (a spacing in millimetres, a
/// count with three zeros too many), not against a user who asks knowingly.
pub const MAX_SURFACE_SAMPLES: u64 = 1_000_000;

/// Random draws per returned sample allowed at the limit: the default oversampling
/// (`sample_surface`'s `oversample`), so draws stay within this many times `max_samples`.
pub const DRAWS_PER_SAMPLE: u64 = 4;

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
             (a million take about 15 s)"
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
const INTERRUPT_POLL: usize = 1024;

/// Below this many point-distance evaluations a plain scan beats the heap and grid.
const DENSE_SCAN_WORK: usize = 1 << 20;

/// Farthest-point sampling by a plain scan over squared distances: O(n·k), branch-light and
/// vectorisable, the fastest way for small clouds. Same picks as the heap version.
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
    tree_farthest_points(points, stop, target, first)
}

/// Farthest-point sampling on a [`FarthestTree`]: each step updates the points within the
/// current covering radius of the new pick and reads the next pick off the root.
fn tree_farthest_points(
    points: &[Point3<f64>],
    stop: StopRule,
    target: usize,
    first: usize,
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
    let mut pos = tree.position(first);
    let mut reach = f64::INFINITY;
    loop {
        order.push(tree.input_index(pos));
        if order.len() >= target {
            break;
        }
        if order.len() % INTERRUPT_POLL == 0 {
            crate::interrupt::check()?;
        }
        match tree.take(pos, reach) {
            Some((dist, next)) if dist >= min_gap && dist > 0.0 => {
                reach = dist;
                pos = next;
            }
            _ => break,
        }
    }
    Ok(order)
}

/// Random surface draws on a triangle mesh, before thinning: draw `i` lies on face `faces[i]`
/// at the uniform pair (`u[i]`, `v[i]`).
pub struct SurfaceDraws<'a> {
    /// Mesh vertices.
    pub vertices: &'a [Point3<f64>],
    /// Mesh triangles as vertex indices.
    pub triangles: &'a [[u32; 3]],
    /// The triangle of each draw.
    pub faces: &'a [usize],
    /// First uniform number of each draw, in `[0, 1]`.
    pub u: &'a [f64],
    /// Second uniform number of each draw, in `[0, 1]`.
    pub v: &'a [f64],
}

impl SurfaceDraws<'_> {
    fn check(&self) -> Result<()> {
        let n = self.faces.len();
        if self.u.len() != n || self.v.len() != n {
            return Err(input_err!(
                "faces, u and v must have one entry per draw, got {}, {} and {}",
                n,
                self.u.len(),
                self.v.len()
            ));
        }
        if let Some(i) = self.faces.iter().position(|&f| f >= self.triangles.len()) {
            return Err(input_err!(
                "draw {i} names face {} of a mesh with {} faces",
                self.faces[i],
                self.triangles.len()
            ));
        }
        let out_of_unit = |x: &f64| !(0.0..=1.0).contains(x);
        if self.u.iter().chain(self.v).any(out_of_unit) {
            return Err(input_err!("u and v must lie in [0, 1]"));
        }
        Ok(())
    }

    /// The draws' points: with `r = √u`, `(1 − r)·a + r(1 − v)·b + r·v·c` on the triangle
    /// `a, b, c`, uniform over its area for uniform `u` and `v` (Osada et al., "Shape
    /// distributions", ACM TOG 2002, eq. 1). The terms are summed in this order, as numpy's
    /// elementwise form of the same expression does.
    fn points(&self) -> Vec<Point3<f64>> {
        (0..self.faces.len())
            .into_par_iter()
            .map(|i| {
                let [a, b, c] = self.triangles[self.faces[i]].map(|k| self.vertices[k as usize]);
                let r = self.u[i].sqrt();
                let (wa, wb, wc) = (1.0 - r, r * (1.0 - self.v[i]), r * self.v[i]);
                Point3::from(a.coords * wa + b.coords * wb + c.coords * wc)
            })
            .collect()
    }
}

/// An even sampling of a mesh surface: the draws' points thinned by farthest-point sampling to
/// `count`, starting from the first draw. Returns the kept draws (in the order taken) and their
/// points. Fails on draws that do not fit the mesh (lengths, face indices, numbers outside
/// `[0, 1]`) or on a cancellation.
pub fn even_surface_samples(
    draws: &SurfaceDraws<'_>,
    count: usize,
) -> Result<(Vec<usize>, Vec<Point3<f64>>)> {
    draws.check()?;
    let points = draws.points();
    let keep = farthest_point_sampling(&points, StopRule::Count(count), 0)?;
    let kept = keep.iter().map(|&i| points[i]).collect();
    Ok((keep, kept))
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

    #[test]
    fn dense_scan_and_tree_pick_the_same_points() {
        let pts = cloud(3000);
        let dense = dense_farthest_points(&pts, 250, 17);
        let tree = tree_farthest_points(&pts, StopRule::Count(250), 250, 17).unwrap();
        assert_eq!(dense, tree);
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
