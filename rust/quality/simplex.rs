//! The plane geometry of 6-D simplices that both hull builders share: the hyperplane through
//! six points (by elimination, or in O(6) from the two facets at a horizon ridge), the
//! determinant of six vectors (for the volume), the initial simplex of a point set, and the
//! input checks with the scale of the tolerances.

use super::hull::{HullError, DIM, MAX_POINTS};

/// A point of wrench space as a plain array (the engine's layout).
pub(crate) type V6 = [f64; DIM];

#[inline(always)]
pub(crate) fn dot(a: &V6, b: &V6) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

#[inline(always)]
pub(crate) fn sub(a: &V6, b: &V6) -> V6 {
    std::array::from_fn(|k| a[k] - b[k])
}

/// Unit normal `n` oriented away from `interior`, with the offset of the plane through `on`.
fn orient(mut n: V6, on: &V6, interior: &V6) -> Option<(V6, f64)> {
    let len = dot(&n, &n).sqrt();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    let inverse = 1.0 / len;
    n.iter_mut().for_each(|x| *x *= inverse);
    let mut offset = dot(&n, on);
    if dot(&n, interior) > offset {
        n.iter_mut().for_each(|x| *x = -*x);
        offset = -offset;
    }
    Some((n, offset))
}

/// The hyperplane through 6 points by elimination with full pivoting on the 5 × 6 edge system,
/// oriented away from `interior`; `None` if the points are affinely dependent.
pub(crate) fn plane(pts: &[V6; DIM], interior: &V6) -> Option<(V6, f64)> {
    let mut m: [V6; DIM - 1] = std::array::from_fn(|r| sub(&pts[r + 1], &pts[0]));
    let mut pivot_cols = [0usize; DIM - 1];
    let mut used = [false; DIM];
    for r in 0..DIM - 1 {
        let (mut best, mut br, mut bc) = (0.0, r, 0);
        for (rr, row) in m.iter().enumerate().skip(r) {
            for (c, &v) in row.iter().enumerate() {
                if !used[c] && v.abs() > best {
                    (best, br, bc) = (v.abs(), rr, c);
                }
            }
        }
        if best == 0.0 {
            return None;
        }
        m.swap(r, br);
        used[bc] = true;
        pivot_cols[r] = bc;
        let pivot_row = m[r];
        for (rr, row) in m.iter_mut().enumerate() {
            if rr != r {
                let f = row[bc] / pivot_row[bc];
                row.iter_mut()
                    .zip(&pivot_row)
                    .for_each(|(x, &y)| *x -= f * y);
            }
        }
    }
    let free = (0..DIM).find(|&c| !used[c])?;
    let mut n = [0.0; DIM];
    n[free] = 1.0;
    for (r, &c) in pivot_cols.iter().enumerate() {
        n[c] = -m[r][free] / m[r][c];
    }
    orient(n, &pts[0], interior)
}

/// The plane of a new facet, the points `points[v[k]]` (a horizon ridge plus the apex at
/// `apex_slot`): the ridge's orthogonal complement is spanned by the normals of the two facets
/// that met there, so the new normal is their combination orthogonal to (apex − ridge point).
/// Falls back to [`plane`] when that is ill-conditioned or misses a vertex by more than `tol`.
pub(crate) fn plane_from_ridge(
    points: &[V6],
    v: &[u32; DIM],
    apex_slot: usize,
    n_visible: &V6,
    n_hidden: &V6,
    interior: &V6,
    tol: f64,
) -> Option<(V6, f64)> {
    let at = |k: usize| &points[v[k] as usize];
    let r0 = at((apex_slot + 1) % DIM);
    let e = sub(at(apex_slot), r0);
    let (a, b) = (dot(n_hidden, &e), dot(n_visible, &e));
    let n: V6 = std::array::from_fn(|k| n_visible[k] * a - n_hidden[k] * b);
    if dot(&n, &n) > 1e-12 * dot(&e, &e) {
        if let Some((n, offset)) = orient(n, r0, interior) {
            if (0..DIM).all(|k| (dot(&n, at(k)) - offset).abs() <= tol) {
                return Some((n, offset));
            }
        }
    }
    plane(&std::array::from_fn(|k| *at(k)), interior)
}

/// Determinant of the 6 × 6 matrix with these rows (elimination with partial pivoting).
pub(crate) fn det6(rows: &[V6; DIM]) -> f64 {
    let mut m = *rows;
    let mut det = 1.0;
    for k in 0..DIM {
        let mut p = k;
        for r in k + 1..DIM {
            if m[r][k].abs() > m[p][k].abs() {
                p = r;
            }
        }
        if m[p][k] == 0.0 {
            return 0.0;
        }
        if p != k {
            m.swap(p, k);
            det = -det;
        }
        let pivot = m[k];
        det *= pivot[k];
        for row in m.iter_mut().skip(k + 1) {
            let f = row[k] / pivot[k];
            for c in k + 1..DIM {
                row[c] -= f * pivot[c];
            }
        }
    }
    det
}

/// Affine rank of the points and a maximal affinely independent subset (greedy: farthest from
/// the span so far, starting from the point farthest from the origin).
pub(crate) fn initial_simplex(points: &[V6], tol: f64) -> (usize, [usize; DIM + 1]) {
    let mut chosen = [0usize; DIM + 1];
    let mut best = (0, f64::NEG_INFINITY);
    for (i, p) in points.iter().enumerate() {
        if dot(p, p) > best.1 {
            best = (i, dot(p, p));
        }
    }
    chosen[0] = best.0;
    let origin = points[chosen[0]];
    let mut basis = [[0.0; DIM]; DIM];
    let residual = |p: &V6, basis: &[V6]| {
        let mut r = sub(p, &origin);
        for b in basis {
            let t = dot(b, &r);
            r.iter_mut().zip(b).for_each(|(x, &y)| *x -= y * t);
        }
        r
    };
    let mut count = 1;
    while count <= DIM {
        let mut best = (0, 0.0);
        for (i, p) in points.iter().enumerate() {
            let r = residual(p, &basis[..count - 1]);
            if dot(&r, &r) > best.1 {
                best = (i, dot(&r, &r));
            }
        }
        if best.1.sqrt() <= tol {
            break;
        }
        // Re-orthogonalised once for accuracy.
        let mut r = residual(&points[best.0], &basis[..count - 1]);
        for b in &basis[..count - 1] {
            let t = dot(b, &r);
            r.iter_mut().zip(b).for_each(|(x, &y)| *x -= y * t);
        }
        let len = dot(&r, &r).sqrt();
        basis[count - 1] = r.map(|x| x / len);
        chosen[count] = best.0;
        count += 1;
    }
    (count - 1, chosen)
}

/// The largest coordinate magnitude of `points` (the scale of the tolerances), once they are
/// known to be finite and between DIM + 1 and the hull's maximum in number.
pub(crate) fn checked_scale(points: &[V6]) -> Result<f64, HullError> {
    if points.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(HullError::NotFinite);
    }
    if points.len() <= DIM {
        return Err(HullError::TooFewPoints(points.len()));
    }
    if points.len() > MAX_POINTS {
        return Err(HullError::TooManyPoints(points.len()));
    }
    Ok(points
        .iter()
        .flatten()
        .fold(0.0f64, |m, c| m.max(c.abs()))
        .max(f64::MIN_POSITIVE))
}
