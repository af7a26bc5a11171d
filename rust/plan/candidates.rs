//! Candidate palm poses (paper §III): approach points about `spacing` apart on a superquadric
//! (or the mesh's own surface samples), the hand a standoff off the surface approaching palm
//! first along the inward normal, its thumb along the cross product of the approach vector and
//! each principal axis (3 orientations per point).
//!
//! A parallel-jaw gripper ([`JawStroke`]) keeps only the candidates whose closing direction
//! fits the superquadric inside its opening, and adds antipodal pairs: two surface points whose
//! normals face apart along the line between them, closer than the opening, approached from
//! the side along each principal axis.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::error::{non_negative, Result};
use crate::grasp::{HandGeometry, ParallelJaw};
use crate::hand::HandModel;
use crate::superquadric::Superquadric;

/// Segments of the tessellation whose vertices give a superquadric's width along a direction.
const WIDTH_SEGMENTS: usize = 24;
/// Largest angle between an antipodal pair's line and either surface normal (20°, inside the
/// 45° friction cone of the paper's μ = 1).
const ANTIPODAL_CONE_COS: f64 = 0.939_692_620_785_908_4;
/// A principal axis this close to the closing line (|cos| above this) gives no side approach.
const SIDE_APPROACH_MAX_COS: f64 = 0.9;

/// What a parallel-jaw gripper can close on: its closing axis in the palm frame and the gap
/// between its open pads along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawStroke {
    /// The closing axis in the palm frame (unit; the first finger's sliding direction).
    pub axis: Vector3<f64>,
    /// Gap between the two fingers' pieces along the axis at the preshape (m).
    pub opening: f64,
}

impl JawStroke {
    /// The stroke of the hand's first closing parallel jaw at `preshape` (`None` for a hand
    /// without one, or whose open fingers overlap along the axis).
    pub fn of(hand: &HandModel, geometry: &HandGeometry, preshape: &[f64]) -> Result<Option<Self>> {
        let q = hand.joint_values(preshape)?;
        let Some(jaw) = (0..hand.dofs().len())
            .filter(|&d| hand.dofs()[d].closes)
            .find_map(|d| ParallelJaw::of(hand, d, &q))
        else {
            return Ok(None);
        };
        let poses = hand.link_poses_from_joints(&Isometry3::identity(), &q);
        let axis = jaw.sliding_axis(hand, &poses, 0);
        let span = |j: usize| {
            let mut range = (f64::INFINITY, f64::NEG_INFINITY);
            for l in hand.descendants(hand.joints()[j].child) {
                for (local, piece) in &geometry.pieces[l] {
                    let pose = poses[l] * local;
                    for p in piece.probe_points() {
                        let x = (pose * Point3::new(p.x, p.y, p.z)).coords.dot(&axis);
                        range = (range.0.min(x), range.1.max(x));
                    }
                }
            }
            range
        };
        let (a, b) = (span(jaw.joints[0]), span(jaw.joints[1]));
        let opening = (a.0 - b.1).max(b.0 - a.1);
        Ok((opening.is_finite() && opening > 0.0).then_some(JawStroke { axis, opening }))
    }
}

/// Width of the points along the unit direction `w`.
fn width(points: &[Point3<f64>], w: &Vector3<f64>) -> f64 {
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let x = p.coords.dot(w);
            (lo.min(x), hi.max(x))
        });
    hi - lo
}

/// The palm rotation that maps the palm-frame `approach` and `thumb` axes onto the world
/// directions `a` and `t` (both unit, `t` ⟂ `a`).
fn palm_rotation(
    approach: &Vector3<f64>,
    thumb: &Vector3<f64>,
    a: &Vector3<f64>,
    t: &Vector3<f64>,
) -> UnitQuaternion<f64> {
    let zp = approach.normalize();
    let yp = (thumb - zp * zp.dot(thumb)).normalize();
    let xp = yp.cross(&zp);
    let xw = t.cross(a);
    let palm = Matrix3::from_columns(&[xp, yp, zp]);
    let world = Matrix3::from_columns(&[xw, *t, *a]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        world * palm.transpose(),
    ))
}

/// The reference axes of the thumb orientations: the three `axes`, and with `thumbs` = 6 each
/// one's opposite too (the thumb on the other side of the approach).
pub fn thumb_axes(axes: &[Vector3<f64>], thumbs: usize) -> Vec<Vector3<f64>> {
    let mut out = axes.to_vec();
    if thumbs > axes.len() {
        out.extend(axes.iter().map(|e| -e));
    }
    out
}

/// Palm poses of the candidates on one superquadric (`thumbs` orientations per approach
/// point, see [`thumb_axes`]); with a parallel `jaw`, only those that fit its opening, then
/// its antipodal candidates.
pub fn superquadric_candidates(
    sq: &Superquadric,
    spacing: f64,
    standoff: f64,
    approach: &Vector3<f64>,
    thumb: &Vector3<f64>,
    jaw: Option<&JawStroke>,
    thumbs: usize,
) -> Result<Vec<Isometry3<f64>>> {
    non_negative("standoff", standoff)?;
    let (points, normals) = sq.sample_surface(spacing)?;
    let axes: Vec<Vector3<f64>> = (0..3)
        .map(|k| sq.pose().rotation * Vector3::ith(k, 1.0))
        .collect();
    let poses = surface_candidates(
        &points,
        &normals,
        &thumb_axes(&axes, thumbs),
        standoff,
        approach,
        thumb,
    );
    let Some(jaw) = jaw else {
        return Ok(poses);
    };
    let hull = sq.tessellate(WIDTH_SEGMENTS)?.vertices;
    let mut out: Vec<Isometry3<f64>> = poses
        .into_iter()
        .filter(|p| width(&hull, &(p.rotation * jaw.axis)) < jaw.opening)
        .collect();
    let side = SideApproach {
        hull: &hull,
        axes: &axes,
        standoff,
        approach,
        closing: &jaw.axis,
    };
    out.extend(antipodal_candidates(&points, &normals, jaw.opening, &side));
    Ok(out)
}

/// How a parallel jaw comes at a closing line from the side.
struct SideApproach<'a> {
    /// Points whose extent the palm starts outside of (the superquadric's tessellation).
    hull: &'a [Point3<f64>],
    /// Principal axes: the approach directions, made perpendicular to the closing line.
    axes: &'a [Vector3<f64>],
    standoff: f64,
    /// Palm-frame approach and closing axes.
    approach: &'a Vector3<f64>,
    closing: &'a Vector3<f64>,
}

impl SideApproach<'_> {
    /// Palm poses closing along `u` through `centre`, approaching along ± each principal axis
    /// not too close to `u`, starting `standoff` outside the hull.
    fn poses(&self, centre: &Point3<f64>, u: &Vector3<f64>) -> Vec<Isometry3<f64>> {
        let mut out = Vec::new();
        for e in self.axes {
            if e.dot(u).abs() > SIDE_APPROACH_MAX_COS {
                continue;
            }
            let a0 = (e - u * u.dot(e)).normalize();
            for a in [a0, -a0] {
                let back = self
                    .hull
                    .iter()
                    .map(|p| (centre - p).dot(&a))
                    .fold(0.0, f64::max);
                let rot = palm_rotation(self.approach, self.closing, &a, u);
                let start = centre.coords - a * (back + self.standoff);
                out.push(Isometry3::from_parts(Translation3::from(start), rot));
            }
        }
        out
    }
}

/// Antipodal candidates: pairs of surface points (`normals` outward) whose normals face apart
/// along the line between them within 20°, closer than `opening`, each approached from the side.
fn antipodal_candidates(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    opening: f64,
    side: &SideApproach<'_>,
) -> Vec<Isometry3<f64>> {
    let mut out = Vec::new();
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            let d = points[j] - points[i];
            let length = d.norm();
            if !(length > 0.0 && length < opening) {
                continue;
            }
            let u = d / length;
            let (ni, nj) = (normals[i].normalize(), normals[j].normalize());
            if -ni.dot(&u) < ANTIPODAL_CONE_COS || nj.dot(&u) < ANTIPODAL_CONE_COS {
                continue;
            }
            let centre = Point3::from(0.5 * (points[i].coords + points[j].coords));
            out.extend(side.poses(&centre, &u));
        }
    }
    out
}

/// Candidates from surface points and outward normals: start `standoff` outside, approach along
/// −normal, thumb along approach × each of `axes`.
pub fn surface_candidates(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    axes: &[Vector3<f64>],
    standoff: f64,
    approach: &Vector3<f64>,
    thumb: &Vector3<f64>,
) -> Vec<Isometry3<f64>> {
    let mut out = Vec::with_capacity(points.len() * axes.len());
    for (p, n) in points.iter().zip(normals) {
        let a = -n.normalize();
        for e in axes {
            let t = a.cross(e);
            if t.norm() < 1e-6 {
                continue;
            }
            let rot = palm_rotation(approach, thumb, &a, &t.normalize());
            out.push(Isometry3::from_parts(
                Translation3::from(p.coords - a * standoff),
                rot,
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palm_axes_land_on_the_requested_directions() {
        let approach = Vector3::z();
        let thumb = Vector3::y();
        let a = Vector3::new(1.0, 2.0, -0.5).normalize();
        let t = a.cross(&Vector3::x()).normalize();
        let r = palm_rotation(&approach, &thumb, &a, &t);
        assert!((r * approach - a).norm() < 1e-12);
        assert!((r * thumb - t).norm() < 1e-12);
    }

    #[test]
    fn three_orientations_per_point_facing_the_surface() {
        let sq = Superquadric::new([0.05, 0.04, 0.06], [1.0, 1.0], Isometry3::identity()).unwrap();
        let poses = superquadric_candidates(&sq, 0.03, 0.08, &Vector3::z(), &Vector3::y(), None, 3)
            .unwrap();
        assert!(poses.len() > 10);
        for pose in &poses {
            // 8 cm out, looking at the centre-ish: the approach axis points inwards.
            let a = pose.rotation * Vector3::z();
            let p = pose.translation.vector;
            assert!(a.dot(&-p) > 0.0);
        }
    }

    #[test]
    fn a_jaw_closes_only_across_widths_inside_its_opening() {
        // A 6 × 12 × 20 cm box-like superquadric; an 8 cm opening fits only across x.
        let sq = Superquadric::new([0.03, 0.06, 0.10], [0.2, 0.2], Isometry3::identity()).unwrap();
        let jaw = JawStroke {
            axis: Vector3::y(),
            opening: 0.08,
        };
        let all = superquadric_candidates(&sq, 0.0254, 0.08, &Vector3::z(), &Vector3::y(), None, 3)
            .unwrap();
        let gripper = superquadric_candidates(
            &sq,
            0.0254,
            0.08,
            &Vector3::z(),
            &Vector3::y(),
            Some(&jaw),
            3,
        )
        .unwrap();
        let hull = sq.tessellate(WIDTH_SEGMENTS).unwrap().vertices;
        // The normal candidates that fit come first, in order, then the antipodal ones.
        let fitting: Vec<_> = all
            .iter()
            .filter(|p| width(&hull, &(p.rotation * jaw.axis)) < jaw.opening)
            .collect();
        assert!(!fitting.is_empty() && fitting.len() < all.len());
        assert!(gripper.len() > fitting.len(), "no antipodal candidates");
        for (kept, want) in gripper.iter().zip(&fitting) {
            assert_eq!(kept, *want);
        }
        for pose in &gripper {
            let closing = pose.rotation * jaw.axis;
            // Every candidate closes across x (the only width under 8 cm; antipodal lines
            // within 20° of the normals) ...
            assert!(closing.x.abs() > 0.93, "{closing:?}");
            // ... with the approach perpendicular to the closing axis, from outside the box.
            let a = pose.rotation * Vector3::z();
            assert!(a.dot(&closing).abs() < 1e-9);
            assert!(sq.inside_outside(&Point3::from(pose.translation.vector)) > 1.0);
        }
        let too_narrow = JawStroke {
            opening: 0.05,
            ..jaw
        };
        let none = superquadric_candidates(
            &sq,
            0.0254,
            0.08,
            &Vector3::z(),
            &Vector3::y(),
            Some(&too_narrow),
            3,
        )
        .unwrap();
        assert!(none.is_empty());
    }
}
