//! The per-point maths of the radial Euclidean distance, in log space.
//!
//! Every quantity is built from ln|x|, ln|y|, ln|z| and two log-add-exps, so no power overflows
//! for ε down to 0.1 and far points. The ratios u/G, H/F come out of the log-add-exps for free,
//! and the Jacobian is written in them (derivation in `reference/superquadrics.md` §2).

use nalgebra::Vector3;

/// Smallest |coordinate| used, relative to the mean size: keeps ln and 1/x finite on the axes.
const COORD_FLOOR: f64 = 1e-12;

/// Log-space terms of F at one local point.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Terms {
    /// Local point with each coordinate clamped away from zero (sign kept).
    pub q: Vector3<f64>,
    /// |q|.
    pub r: f64,
    /// ln|x|/a1, ln|y|/a2, ln|z|/a3.
    pub lx: f64,
    pub ly: f64,
    pub lz: f64,
    /// ln G, G = u + v.
    pub ln_g: f64,
    /// ln F.
    pub ln_f: f64,
    /// u/G and v/G.
    pub pu: f64,
    pub pv: f64,
    /// H/F and w/F.
    pub ph: f64,
    pub pw: f64,
    /// s = F^(−ε1/2): the surface point on the ray through q is s·q.
    pub s: f64,
}

/// ln(e^a + e^b) and the two shares e^a/(e^a + e^b), e^b/(e^a + e^b), without overflow.
#[inline]
fn log_add_exp(a: f64, b: f64) -> (f64, f64, f64) {
    if a >= b {
        let t = (b - a).exp();
        let inv = 1.0 / (1.0 + t);
        (a + t.ln_1p(), inv, t * inv)
    } else {
        let t = (a - b).exp();
        let inv = 1.0 / (1.0 + t);
        (b + t.ln_1p(), t * inv, inv)
    }
}

#[inline]
fn clamp_coord(c: f64, floor: f64) -> f64 {
    if c.abs() >= floor {
        c
    } else if c < 0.0 {
        -floor
    } else {
        floor
    }
}

/// The per-superquadric constants of the kernel, computed once per pass over the points.
#[derive(Debug, Clone, Copy)]
pub struct RadialKernel {
    ln_a: [f64; 3],
    /// The sizes a = e^ln_a, for the surface samples.
    sizes: [f64; 3],
    e1: f64,
    e2: f64,
    floor: f64,
    volume_k: f64,
}

impl RadialKernel {
    /// For log-sizes `ln_a` and shape exponents `(e1, e2)`.
    pub fn new(ln_a: [f64; 3], e1: f64, e2: f64) -> Self {
        let ln_sum = ln_a[0] + ln_a[1] + ln_a[2];
        RadialKernel {
            ln_a,
            sizes: ln_a.map(f64::exp),
            e1,
            e2,
            floor: COORD_FLOOR * (ln_sum / 3.0).exp(),
            volume_k: (0.25 * ln_sum).exp(),
        }
    }

    /// Evaluates the terms of F at local point `q`.
    #[inline]
    pub(crate) fn terms(&self, q: &Vector3<f64>) -> Terms {
        terms(q, &self.ln_a, self.e1, self.e2, self.floor)
    }
}

#[inline]
fn terms(q: &Vector3<f64>, ln_a: &[f64; 3], e1: f64, e2: f64, floor: f64) -> Terms {
    let q = Vector3::new(
        clamp_coord(q.x, floor),
        clamp_coord(q.y, floor),
        clamp_coord(q.z, floor),
    );
    let lx = q.x.abs().ln() - ln_a[0];
    let ly = q.y.abs().ln() - ln_a[1];
    let lz = q.z.abs().ln() - ln_a[2];
    terms_of_logs(q, [lx, ly, lz], e1, e2)
}

/// [`terms`] once the clamped point's ln|x|/a1, ln|y|/a2, ln|z|/a3 are known.
#[inline]
fn terms_of_logs(q: Vector3<f64>, [lx, ly, lz]: [f64; 3], e1: f64, e2: f64) -> Terms {
    let ln_u = 2.0 / e2 * lx;
    let ln_v = 2.0 / e2 * ly;
    let ln_w = 2.0 / e1 * lz;
    let (ln_g, pu, pv) = log_add_exp(ln_u, ln_v);
    let ln_h = e2 / e1 * ln_g;
    let (ln_f, ph, pw) = log_add_exp(ln_h, ln_w);
    let s = (-0.5 * e1 * ln_f).exp();
    Terms {
        q,
        r: q.norm(),
        lx,
        ly,
        lz,
        ln_g,
        ln_f,
        pu,
        pv,
        ph,
        pw,
        s,
    }
}

impl Terms {
    /// Signed radial distance d = |q|(1 − F^(−ε1/2)), positive outside.
    #[inline]
    pub fn signed_distance(&self) -> f64 {
        self.r * (1.0 - self.s)
    }

    /// ∇F / F · (ε1/2) at q (the direction of the outward normal, any length).
    #[inline]
    pub fn scaled_gradient(&self) -> Vector3<f64> {
        Vector3::new(
            self.ph * self.pu / self.q.x,
            self.ph * self.pv / self.q.y,
            self.pw / self.q.z,
        )
    }
}

/// Derivatives of the signed radial distance with respect to the 11 fit parameters, in the
/// order `[ε1, ε2, ln a1, ln a2, ln a3, δ1, δ2, δ3, t1, t2, t3]` where δ is a right rotation
/// increment (R ← R·Exp(δ)) and t a translation increment along the superquadric's own axes
/// (centre ← centre + R·t). Both act in the local frame, so a fit's steps, and with them its
/// result, turn with the cloud (Marquardt's per-parameter scaling of world-frame translations
/// is not rotation-invariant).
pub type ParamJacobian = [f64; 11];

impl RadialKernel {
    /// Residual and Jacobian row for one local point `q` (every column in the local frame, see
    /// [`ParamJacobian`]); `volume_factor` multiplies the residual by k = (a1·a2·a3)^(1/4).
    #[inline]
    pub fn residual_jacobian(&self, q: &Vector3<f64>, volume_factor: bool) -> (f64, ParamJacobian) {
        let (e1, e2) = (self.e1, self.e2);
        let t = self.terms(q);
        let d = t.signed_distance();
        let rs = t.r * t.s;
        let mut j = [0.0; 11];
        j[0] = rs * (0.5 * t.ln_f - 0.5 * e2 / e1 * t.ph * t.ln_g - t.pw * t.lz / e1);
        j[1] = rs * t.ph * (0.5 * t.ln_g - (t.pu * t.lx + t.pv * t.ly) / e2);
        j[2] = -rs * t.ph * t.pu;
        j[3] = -rs * t.ph * t.pv;
        j[4] = -rs * t.pw;
        let g = t.q * ((1.0 - t.s) / t.r) + t.scaled_gradient() * rs;
        let rot = g.cross(&t.q);
        let trans = -g;
        j[5..8].copy_from_slice(rot.as_slice());
        j[8..11].copy_from_slice(trans.as_slice());
        if volume_factor {
            let k = self.volume_k;
            for v in j.iter_mut() {
                *v *= k;
            }
            for v in &mut j[2..5] {
                *v += 0.25 * k * d;
            }
            (k * d, j)
        } else {
            (d, j)
        }
    }
}

/// A fixed direction u of a fit's surface samples, with ln|u| per axis: the sample's local
/// point is diag(a)·u·σ, so its ln|x|/a1, ln|y|/a2, ln|z|/a3 are ln|u| whatever the sizes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SampleDirection {
    pub u: Vector3<f64>,
    ln_abs: [f64; 3],
}

impl SampleDirection {
    pub fn new(u: Vector3<f64>) -> Self {
        SampleDirection {
            u,
            ln_abs: [u.x.abs().ln(), u.y.abs().ln(), u.z.abs().ln()],
        }
    }
}

/// A point of the surface along a size-scaled direction, and how it moves with the shape.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SurfaceSample {
    /// Local surface point q = diag(a)·u·σ.
    pub q: Vector3<f64>,
    /// ∂ln σ/∂ε1 and ∂ln σ/∂ε2 (σ does not depend on the sizes).
    pub dln_sigma: [f64; 2],
}

impl RadialKernel {
    /// k = (a1·a2·a3)^(1/4), the paper's volume factor.
    #[inline]
    pub fn volume_k(&self) -> f64 {
        self.volume_k
    }

    /// The surface point on the ray through diag(a)·u (σ = F^(−ε1/2) there), with the
    /// derivatives of ln σ: the same log-space terms as the radial residual, whose ε-derivatives
    /// are −|q|·∂σ/∂ε.
    #[inline]
    pub(crate) fn surface_sample(&self, direction: &SampleDirection) -> SurfaceSample {
        let (e1, e2) = (self.e1, self.e2);
        let u = &direction.u;
        let a = &self.sizes;
        let scaled = Vector3::new(u.x * a[0], u.y * a[1], u.z * a[2]);
        let floor = self.floor;
        let t = if scaled.iter().all(|c| c.abs() >= floor) {
            terms_of_logs(scaled, direction.ln_abs, e1, e2)
        } else {
            self.terms(&scaled)
        };
        let d1 = -(0.5 * t.ln_f - 0.5 * e2 / e1 * t.ph * t.ln_g - t.pw * t.lz / e1);
        let d2 = -t.ph * (0.5 * t.ln_g - (t.pu * t.lx + t.pv * t.ly) / e2);
        SurfaceSample {
            q: t.q * t.s,
            dln_sigma: [d1, d2],
        }
    }
}
