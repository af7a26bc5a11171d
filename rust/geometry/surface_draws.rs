//! Even samplings of a mesh surface from random draws: area-weighted faces, uniform points on
//! them, thinned by farthest-point sampling. The caller draws the random numbers (numpy's
//! generator, so that a seed means the same points as before); the core turns them into points.

use nalgebra::Point3;
use rayon::prelude::*;

use super::sampling::{farthest_point_sampling, StopRule};
use crate::error::{input_err, Result};

/// Random draws on a triangle mesh, before thinning: draw `i` lies on the face where the
/// cumulative area share first exceeds `w[i]`, at the uniform pair (`u[i]`, `v[i]`) on it.
pub struct SurfaceDraws<'a> {
    /// Mesh vertices.
    pub vertices: &'a [Point3<f64>],
    /// Mesh triangles as vertex indices.
    pub triangles: &'a [[u32; 3]],
    /// Each face's cumulative share of the area: non-decreasing, the last exactly 1.
    pub face_cdf: &'a [f64],
    /// Each draw's face number, in `[0, 1)`.
    pub w: &'a [f64],
    /// Each draw's first point number, in `[0, 1]`.
    pub u: &'a [f64],
    /// Each draw's second point number, in `[0, 1]`.
    pub v: &'a [f64],
}

impl SurfaceDraws<'_> {
    fn check(&self) -> Result<()> {
        let n = self.w.len();
        if self.u.len() != n || self.v.len() != n {
            return Err(input_err!(
                "w, u and v must have one entry per draw, got {}, {} and {}",
                n,
                self.u.len(),
                self.v.len()
            ));
        }
        let cdf = self.face_cdf;
        if cdf.len() != self.triangles.len() {
            return Err(input_err!(
                "face_cdf must have one entry per face ({}), got {}",
                self.triangles.len(),
                cdf.len()
            ));
        }
        let rising = cdf.windows(2).all(|p| p[0] <= p[1]);
        if !rising || cdf.first().is_some_and(|&c| c < 0.0) || cdf.last() != Some(&1.0) {
            return Err(input_err!(
                "face_cdf must be non-decreasing from at least 0 to exactly 1"
            ));
        }
        if self.w.iter().any(|x| !(0.0..1.0).contains(x)) {
            return Err(input_err!("w must lie in [0, 1)"));
        }
        if self
            .u
            .iter()
            .chain(self.v)
            .any(|x| !(0.0..=1.0).contains(x))
        {
            return Err(input_err!("u and v must lie in [0, 1]"));
        }
        Ok(())
    }

    /// Each draw's face: the first whose cumulative share exceeds `w` (numpy's
    /// `searchsorted(side="right")`, which `Generator.choice` uses with weights).
    fn faces(&self) -> Vec<usize> {
        self.w
            .par_iter()
            .map(|&w| self.face_cdf.partition_point(|&c| c <= w))
            .collect()
    }

    /// The draws' points: with `r = √u`, `(1 − r)·a + r(1 − v)·b + r·v·c` on the triangle
    /// `a, b, c`, uniform over its area for uniform `u` and `v` (Osada et al., "Shape
    /// distributions", ACM TOG 2002, eq. 1). The terms are summed in this order, as numpy's
    /// elementwise form of the same expression does.
    fn points(&self, faces: &[usize]) -> Vec<Point3<f64>> {
        faces
            .par_iter()
            .zip(self.u.par_iter().zip(self.v.par_iter()))
            .map(|(&f, (&u, &v))| {
                let [a, b, c] = self.triangles[f].map(|k| self.vertices[k as usize]);
                let r = u.sqrt();
                let (wa, wb, wc) = (1.0 - r, r * (1.0 - v), r * v);
                Point3::from(a.coords * wa + b.coords * wb + c.coords * wc)
            })
            .collect()
    }
}

/// An even sampling of a mesh surface: the draws' points thinned by farthest-point sampling to
/// `count`, starting from the first draw. Returns the kept samples' faces and points, in the
/// order taken. Fails on draws that do not fit the mesh (lengths, a bad `face_cdf`, numbers
/// outside their ranges) or on a cancellation.
pub fn even_surface_samples(
    draws: &SurfaceDraws<'_>,
    count: usize,
) -> Result<(Vec<usize>, Vec<Point3<f64>>)> {
    draws.check()?;
    let faces = draws.faces();
    let points = draws.points(&faces);
    let keep = farthest_point_sampling(&points, StopRule::Count(count), 0)?;
    Ok(keep.par_iter().map(|&i| (faces[i], points[i])).unzip())
}
