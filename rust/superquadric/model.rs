use nalgebra::{Isometry3, Point3, Vector3};

use super::kernel::{RadialKernel, Terms};
use crate::error::{input_err, Result};

/// Smallest shape exponent the model accepts. Below it the surface is a box to within 1e-6 of its
/// size and the normals are undefined almost everywhere.
pub const MIN_SHAPE: f64 = 0.01;
/// Largest shape exponent: 2 is the convexity limit of superellipsoids (paper §II).
pub const MAX_SHAPE: f64 = 2.0;

/// Sizes (m) a superquadric may have. Wider than any fit makes (a cloud spans 1 µm to 1000 km,
/// and a fit keeps its sizes within 1e-3 to 10 times the cloud's diagonal); beyond it the
/// tessellation's coordinates and the volume overflow.
pub const SIZE_RANGE: std::ops::RangeInclusive<f64> = 1e-12..=1e9;
/// Largest ratio of a superquadric's largest size to its smallest. The radial distance clamps a
/// coordinate near an axis at 1e-12 of the mean size, which stays below 1e-6 of the smallest size
/// up to this ratio (inside-outside values exact to 5e-8 relative, against the closed form); at
/// a ratio of 1e20 it reached the smallest size and F came out several hundred times too large.
/// A fit's sizes lie within a ratio of 1e4.
pub const MAX_ASPECT_RATIO: f64 = 1e6;
/// Farthest a superquadric's centre may lie from the origin, in multiples of its largest size.
/// Its points carry about 16 digits, so at 1e8 sizes away a point keeps 8 digits of its place
/// on the surface; a 5 cm superquadric centred 1e300 m away sampled 259 copies of one point.
/// A fit's centre lies within its cloud, at most a few diagonals from its sizes.
pub const MAX_CENTRE_DISTANCE_IN_SIZES: f64 = 1e8;

/// A superquadric in the object frame: sizes (a1, a2, a3), shape exponents (ε1, ε2) and a rigid
/// pose mapping local coordinates to the object frame. The constructor enforces the invariants
/// (sizes in [`SIZE_RANGE`] within [`MAX_ASPECT_RATIO`] of each other, ε in [MIN_SHAPE,
/// MAX_SHAPE], the centre within [`MAX_CENTRE_DISTANCE_IN_SIZES`] of the origin).
#[derive(Debug, Clone, PartialEq)]
pub struct Superquadric {
    scale: Vector3<f64>,
    shape: [f64; 2],
    pose: Isometry3<f64>,
}

impl Superquadric {
    /// A superquadric of sizes `scale` (m), exponents `shape` and `pose` (local frame to
    /// object frame); checks that the numbers are finite and in range.
    pub fn new(scale: [f64; 3], shape: [f64; 2], pose: Isometry3<f64>) -> Result<Self> {
        if !scale.iter().all(|a| a.is_finite() && *a > 0.0) {
            return Err(input_err!(
                "superquadric sizes must be positive and finite, got {scale:?}"
            ));
        }
        if !scale.iter().all(|a| SIZE_RANGE.contains(a)) {
            return Err(input_err!(
                "superquadric sizes must lie within {:e} to {:e} m, got {scale:?}",
                SIZE_RANGE.start(),
                SIZE_RANGE.end()
            ));
        }
        let smallest = scale.iter().copied().fold(f64::INFINITY, f64::min);
        let largest = scale.iter().copied().fold(0.0, f64::max);
        if largest > MAX_ASPECT_RATIO * smallest {
            return Err(input_err!(
                "a superquadric's largest size may be at most {MAX_ASPECT_RATIO:e} times its \
                 smallest, got {scale:?}"
            ));
        }
        if !shape.iter().all(|e| (MIN_SHAPE..=MAX_SHAPE).contains(e)) {
            return Err(input_err!(
                "superquadric shape exponents must lie in [{MIN_SHAPE}, {MAX_SHAPE}], got {shape:?}"
            ));
        }
        let finite = pose.translation.vector.iter().all(|c| c.is_finite())
            && pose.rotation.coords.iter().all(|c| c.is_finite());
        if !finite {
            return Err(input_err!("superquadric pose must be finite"));
        }
        let distance = pose.translation.vector.amax();
        if distance > MAX_CENTRE_DISTANCE_IN_SIZES * largest {
            return Err(input_err!(
                "a superquadric's centre may lie at most {MAX_CENTRE_DISTANCE_IN_SIZES:e} times \
                 its largest size ({largest:e} m) from the origin, got a coordinate of \
                 {distance:e} m: its points would lose their digits"
            ));
        }
        Ok(Superquadric {
            scale: Vector3::from(scale),
            shape,
            pose,
        })
    }

    /// Sizes (a1, a2, a3) along the local x, y, z axes, in metres.
    pub fn scale(&self) -> Vector3<f64> {
        self.scale
    }
    /// Shape exponents (ε1, ε2).
    pub fn shape(&self) -> [f64; 2] {
        self.shape
    }
    /// Local-to-object rigid transform.
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.pose
    }
    pub(crate) fn ln_scale(&self) -> [f64; 3] {
        [self.scale.x.ln(), self.scale.y.ln(), self.scale.z.ln()]
    }

    /// The radial-distance kernel of this superquadric.
    pub fn kernel(&self) -> RadialKernel {
        RadialKernel::new(self.ln_scale(), self.shape[0], self.shape[1])
    }

    fn terms_at(&self, p: &Point3<f64>) -> Terms {
        self.kernel().terms(&self.to_local(p))
    }

    /// The point in local coordinates.
    pub fn to_local(&self, p: &Point3<f64>) -> Vector3<f64> {
        self.pose.inverse_transform_point(p).coords
    }

    /// Inside-outside function F: < 1 inside, 1 on the surface, > 1 outside.
    pub fn inside_outside(&self, p: &Point3<f64>) -> f64 {
        let t = self.terms_at(p);
        t.ln_f.exp()
    }

    /// Radial Euclidean distance: the distance from `p` to the surface along the ray from the
    /// centre. Signed (positive outside) when `signed`, else its absolute value.
    pub fn radial_distance(&self, p: &Point3<f64>, signed: bool) -> f64 {
        let t = self.terms_at(p);
        let d = t.signed_distance();
        if signed {
            d
        } else {
            d.abs()
        }
    }

    /// Outward unit normal of the level set of F through `p` in the object frame. F^(ε1/2) is
    /// homogeneous, so this is also the surface normal where the ray from the centre through `p`
    /// meets the surface.
    pub fn outward_normal(&self, p: &Point3<f64>) -> Vector3<f64> {
        let t = self.terms_at(p);
        self.pose.rotation * t.scaled_gradient().normalize()
    }

    /// The surface point on the ray from the centre through `p`.
    pub fn radial_projection(&self, p: &Point3<f64>) -> Point3<f64> {
        let t = self.terms_at(p);
        self.pose * Point3::from(t.q * t.s)
    }

    /// Closed-form volume 2·a1·a2·a3·ε1·ε2·B(ε1/2 + 1, ε1)·B(ε2/2, ε2/2) (Jaklič et al. 2000).
    pub fn volume(&self) -> f64 {
        let [e1, e2] = self.shape;
        2.0 * self.scale.x
            * self.scale.y
            * self.scale.z
            * e1
            * e2
            * beta(0.5 * e1 + 1.0, e1)
            * beta(0.5 * e2, 0.5 * e2)
    }

    /// The same superquadric moved by `motion` (applied in the object frame).
    pub fn transformed(&self, motion: &Isometry3<f64>) -> Superquadric {
        Superquadric {
            scale: self.scale,
            shape: self.shape,
            pose: motion * self.pose,
        }
    }
}

/// Euler's beta function B(x, y) = Γ(x)Γ(y)/Γ(x + y) for positive arguments.
pub(crate) fn beta(x: f64, y: f64) -> f64 {
    (ln_gamma(x) + ln_gamma(y) - ln_gamma(x + y)).exp()
}

/// ln Γ(x) for x > 0 by the Lanczos approximation (g = 7, 9 terms; relative error below 1e-14).
pub(crate) fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_known_values() {
        assert!((ln_gamma(1.0)).abs() < 1e-13);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
        assert!((ln_gamma(0.05) - 2.968_879_201_051_731).abs() < 1e-10);
    }

    #[test]
    fn volume_of_sphere_and_box() {
        let sphere = Superquadric::new([2.0, 2.0, 2.0], [1.0, 1.0], Isometry3::identity()).unwrap();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
        assert!((sphere.volume() - exact).abs() < 1e-10 * exact);
        // ε → 0 tends to the box 2a1 × 2a2 × 2a3.
        let near_box =
            Superquadric::new([1.0, 2.0, 3.0], [0.01, 0.01], Isometry3::identity()).unwrap();
        assert!((near_box.volume() / 48.0 - 1.0).abs() < 0.02);
        // ε1 = 2, ε2 = 1 ... the double cone |z| + r = 1 has volume 2π/3.
        let double_cone =
            Superquadric::new([1.0, 1.0, 1.0], [2.0, 1.0], Isometry3::identity()).unwrap();
        assert!((double_cone.volume() - 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-10);
    }

    #[test]
    fn rejects_bad_parameters() {
        let id = Isometry3::identity();
        assert!(Superquadric::new([0.0, 1.0, 1.0], [1.0, 1.0], id).is_err());
        assert!(Superquadric::new([1.0, f64::NAN, 1.0], [1.0, 1.0], id).is_err());
        assert!(Superquadric::new([1.0, 1.0, 1.0], [2.5, 1.0], id).is_err());
        assert!(Superquadric::new([1.0, 1.0, 1.0], [1.0, 0.0], id).is_err());
    }

    #[test]
    fn distance_on_a_sphere_is_exact() {
        let pose = Isometry3::translation(0.1, -0.2, 0.3);
        let s = Superquadric::new([0.5, 0.5, 0.5], [1.0, 1.0], pose).unwrap();
        let p = Point3::new(0.1 + 0.3, -0.2 + 0.4, 0.3 + 1.2);
        let d_true = (0.09f64 + 0.16 + 1.44).sqrt() - 0.5;
        assert!((s.radial_distance(&p, true) - d_true).abs() < 1e-12);
        let inner = Point3::new(0.1, -0.2 + 0.1, 0.3);
        assert!((s.radial_distance(&inner, true) + 0.4).abs() < 1e-12);
        assert!((s.radial_distance(&inner, false) - 0.4).abs() < 1e-12);
        let n = s.outward_normal(&p);
        assert!((n - Vector3::new(0.3, 0.4, 1.2) / 1.3).norm() < 1e-12);
    }
}
