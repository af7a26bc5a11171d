//! A region of the cloud with its fitted superquadric, and the fitter shared by split and merge.

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use crate::error::Result;
use crate::geometry::{
    farthest_point_sampling, principal_axes, principal_box_diagonal, PrincipalAxes, StopRule,
};
use crate::superquadric::{fit_superquadric, CutPlane, FitOptions, Superquadric};

/// A set of points (indices into the cloud, sorted) and the superquadric fitted to them.
#[derive(Debug, Clone)]
pub(crate) struct Region {
    pub indices: Vec<u32>,
    /// The even subsample the fit ran on (indices into the cloud).
    pub sample: Vec<u32>,
    pub superquadric: Superquadric,
    /// Mean |radial distance| over the subsample, metres.
    pub error: f64,
    /// `error` over the diagonal of the region's box along its principal axes (scale-free, and
    /// the same in any frame).
    pub relative_error: f64,
    /// The principal axes of all the region's points: its box for `relative_error`, and its cut.
    pub axes: PrincipalAxes,
}

pub(crate) struct RegionFitter<'a> {
    pub points: &'a [Point3<f64>],
    pub fit: FitOptions,
    pub parallel: bool,
}

impl RegionFitter<'_> {
    /// An even subsample of at most `region_fit_points` of `candidates`.
    fn subsample(&self, candidates: &[u32]) -> Result<Vec<u32>> {
        if candidates.len() <= self.fit.max_points {
            return Ok(candidates.to_vec());
        }
        let pts: Vec<Point3<f64>> = candidates
            .iter()
            .map(|&i| self.points[i as usize])
            .collect();
        let picked = farthest_point_sampling(&pts, StopRule::Count(self.fit.max_points), 0)?;
        Ok(picked.into_iter().map(|k| candidates[k]).collect())
    }

    /// Fits a region. `sample_from` are the candidates of its even subsample (the region itself,
    /// or the union of two children's subsamples); `cut` and `warm` add starts.
    pub fn fit(
        &self,
        indices: Vec<u32>,
        sample_from: &[u32],
        cut: Option<CutPlane>,
        warm: Vec<Superquadric>,
    ) -> Result<Region> {
        let sample = self.subsample(sample_from)?;
        let pts: Vec<Point3<f64>> = sample.iter().map(|&i| self.points[i as usize]).collect();
        let opts = FitOptions {
            cut_plane: cut,
            warm_starts: warm,
            ..self.fit.clone()
        };
        let report = fit_superquadric(&pts, &opts)?;
        // Along the principal axes: with the box along the world axes (before 2026-12-24) the
        // relative error that decides the splits changed as the input turned, and so did the
        // tree.
        let region: Vec<Point3<f64>> = indices.iter().map(|&i| self.points[i as usize]).collect();
        let axes = principal_axes(&region);
        let diag = principal_box_diagonal(&region, &axes).max(f64::MIN_POSITIVE);
        Ok(Region {
            indices,
            sample,
            superquadric: report.superquadric,
            error: report.mean_radial_error,
            relative_error: report.mean_radial_error / diag,
            axes,
        })
    }

    /// Runs `work` over `items`, in parallel when allowed; output order = input order.
    pub fn map<T: Sync, U: Send>(
        &self,
        items: &[T],
        work: impl Fn(&T) -> U + Sync + Send,
    ) -> Vec<U> {
        if self.parallel {
            items.par_iter().map(work).collect()
        } else {
            items.iter().map(work).collect()
        }
    }

    /// The cut of a region: the plane through its centroid normal to its principal axis, and
    /// the two halves (each sorted). `None` when a half would be too small to fit.
    pub fn cut(&self, region: &Region) -> Option<(CutPlane, Vec<u32>, Vec<u32>)> {
        let pa = &region.axes;
        let axis: Vector3<f64> = pa.axes[0];
        let (mut above, mut below) = (Vec::new(), Vec::new());
        for &i in &region.indices {
            if (self.points[i as usize] - pa.centroid).dot(&axis) > 0.0 {
                above.push(i);
            } else {
                below.push(i);
            }
        }
        let min = crate::superquadric::MIN_FIT_POINTS;
        (above.len() >= min && below.len() >= min).then_some((
            CutPlane {
                point: pa.centroid,
                normal: axis,
            },
            above,
            below,
        ))
    }
}
