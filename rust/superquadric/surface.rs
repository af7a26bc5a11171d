//! Points on the surface: even sampling at a spacing (the planner's approach points) and a closed
//! triangle mesh. Both use the spherical product of two superellipses sampled at even arc length:
//! the profile (ρ, z) with sizes (max(a1, a2), a3) and exponent ε1, and the section (x, y) with
//! sizes (a1, a2) and exponent ε2. A product point (ρ·x, ρ·y, z) lies exactly on the surface.

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};

use super::curve::{arc_length, even_polar_angles, point_at_polar};
use super::Superquadric;
use crate::error::{input_err, Result};
use crate::geometry::{farthest_point_sampling, StopRule};

/// The dense pre-sampling is this many times finer than the requested spacing.
const DENSE_FACTOR: f64 = 4.0;
/// Farthest-point thinning stops when every dense point is within this fraction of the spacing
/// of a kept point. Picked points are then at least that far apart and nearest neighbours sit
/// close to the requested spacing (measured: median within a few per cent of it).
const THINNING_RADIUS: f64 = 0.88;
/// Upper bound on dense points: a spacing this small relative to the surface is an input error.
const MAX_DENSE_POINTS: usize = 4_000_000;

/// A closed, outward-oriented triangle mesh.
#[derive(Debug, Clone, Default)]
pub struct TriangleMesh {
    /// Vertices on the surface, object frame.
    pub vertices: Vec<Point3<f64>>,
    /// Triangles, counter-clockwise seen from outside.
    pub faces: Vec<[u32; 3]>,
}

impl Superquadric {
    /// Profile points (ρ normalised to [0, 1], z) from the south pole to the north pole.
    fn profile(&self, count: usize) -> Vec<[f64; 2]> {
        let a = self.scale();
        let r = a.x.max(a.y);
        even_polar_angles(r, a.z, self.shape()[0], -0.5 * PI, 0.5 * PI, count)
            .into_iter()
            .map(|phi| {
                let [rho, z] = point_at_polar(r, a.z, self.shape()[0], phi);
                [(rho / r).max(0.0), z]
            })
            .collect()
    }

    /// `count` section points evenly spaced around the closed (x, y) curve, counter-clockwise.
    fn section(&self, count: usize) -> Vec<[f64; 2]> {
        let a = self.scale();
        let mut phis = even_polar_angles(a.x, a.y, self.shape()[1], 0.0, 2.0 * PI, count + 1);
        phis.pop();
        phis.into_iter()
            .map(|phi| point_at_polar(a.x, a.y, self.shape()[1], phi))
            .collect()
    }

    fn profile_length(&self) -> f64 {
        let a = self.scale();
        arc_length(a.x.max(a.y), a.z, self.shape()[0], -0.5 * PI, 0.5 * PI)
    }

    fn section_length(&self) -> f64 {
        let a = self.scale();
        arc_length(a.x, a.y, self.shape()[1], 0.0, 2.0 * PI)
    }

    /// Outward unit normal at a local surface point, in the local frame.
    fn local_normal(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.kernel().terms(q).scaled_gradient().normalize()
    }

    /// Surface points about `spacing` apart (nearest neighbours close to `spacing`), with outward
    /// unit normals, in the object frame. Dense exact surface points are thinned by farthest-point
    /// sampling, so the result is deterministic and moves rigidly with the pose.
    pub fn sample_surface(&self, spacing: f64) -> Result<(Vec<Point3<f64>>, Vec<Vector3<f64>>)> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(input_err!(
                "spacing must be positive and finite, got {spacing}"
            ));
        }
        let h = spacing / DENSE_FACTOR;
        let n_profile = (self.profile_length() / h).ceil() as usize + 1;
        let n_section = ((self.section_length() / h).ceil() as usize).max(3);
        if n_profile.saturating_mul(n_section) > MAX_DENSE_POINTS {
            return Err(input_err!(
                "spacing {spacing} m is too fine for a superquadric of sizes {:?} m \
                 (more than {MAX_DENSE_POINTS} samples); use a larger spacing",
                self.scale().as_slice()
            ));
        }
        let profile = self.profile(n_profile.max(3));
        let section = self.section(n_section);
        let mut local = Vec::with_capacity(profile.len() * section.len());
        for (j, &[rho, z]) in profile.iter().enumerate() {
            if j == 0 || j + 1 == profile.len() {
                local.push(Vector3::new(0.0, 0.0, z));
                continue;
            }
            // Rings near the poles are short: keep every k-th section point so they stay dense
            // enough without piling thousands of points on a tiny circle.
            let stride = ((1.0 / rho.max(1e-12)).floor() as usize).clamp(1, section.len());
            for s in section.iter().step_by(stride) {
                local.push(Vector3::new(rho * s[0], rho * s[1], z));
            }
        }
        let as_points: Vec<Point3<f64>> = local.iter().map(|q| Point3::from(*q)).collect();
        let picked =
            farthest_point_sampling(&as_points, StopRule::Radius(THINNING_RADIUS * spacing), 0)?;
        let pose = self.pose();
        let points = picked.iter().map(|&i| pose * as_points[i]).collect();
        let normals = picked
            .iter()
            .map(|&i| pose.rotation * self.local_normal(&local[i]))
            .collect();
        Ok((points, normals))
    }

    /// A closed triangle mesh of the surface with `segments` vertices around each ring (≥ 4) and
    /// `segments / 2` bands from pole to pole, vertices evenly spaced in arc length.
    pub fn tessellate(&self, segments: usize) -> Result<TriangleMesh> {
        if !(4..=4096).contains(&segments) {
            return Err(input_err!(
                "tessellation needs between 4 and 4096 segments, got {segments}"
            ));
        }
        let bands = (segments / 2).max(2);
        let profile = self.profile(bands + 1);
        let section = self.section(segments);
        let pose = self.pose();
        let mut vertices = Vec::with_capacity((bands - 1) * segments + 2);
        vertices.push(pose * Point3::new(0.0, 0.0, profile[0][1]));
        for &[rho, z] in &profile[1..bands] {
            for s in &section {
                vertices.push(pose * Point3::new(rho * s[0], rho * s[1], z));
            }
        }
        vertices.push(pose * Point3::new(0.0, 0.0, profile[bands][1]));
        let south = 0u32;
        let north = (vertices.len() - 1) as u32;
        let ring = |j: usize, i: usize| (1 + (j - 1) * segments + (i % segments)) as u32;
        let mut faces = Vec::with_capacity(2 * segments * bands);
        for i in 0..segments {
            faces.push([south, ring(1, i + 1), ring(1, i)]);
        }
        for j in 1..bands - 1 {
            for i in 0..segments {
                faces.push([ring(j, i), ring(j, i + 1), ring(j + 1, i + 1)]);
                faces.push([ring(j, i), ring(j + 1, i + 1), ring(j + 1, i)]);
            }
        }
        for i in 0..segments {
            faces.push([ring(bands - 1, i), ring(bands - 1, i + 1), north]);
        }
        Ok(TriangleMesh { vertices, faces })
    }
}
