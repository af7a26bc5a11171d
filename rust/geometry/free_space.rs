//! The free space around a sampled surface: which places are outside the object, and how far
//! they are from its points. Built once per cloud and shared by every fit that asks for it.
//!
//! A voxel grid of side `cell` is laid over the cloud along its principal axes (so that the
//! grid, and every answer, turns and moves with the cloud); voxels within one voxel
//! (26-neighbourhood) of a point form the shell, and the voxels a 6-connected flood fill reaches
//! from the grid's border without crossing the shell are outside. The remaining voxels are
//! enclosed by the shell: the object's interior, for a closed surface sampled more densely than
//! the voxel size.
//! A cloud with holes wider than a voxel (a partial scan) leaks: then nothing is interior, and
//! the free space is simply "away from every point".

use std::collections::VecDeque;

use nalgebra::{Matrix3, Point3, Vector3};

use super::{principal_axes, KdTree};

/// The voxel side is this multiple of the cloud's point spacing: two spacings close the gaps
/// between neighbouring samples (after the one-voxel dilation) without filling concavities much
/// wider than the shell.
const CELL_SPACINGS: f64 = 2.0;
/// Voxels per axis at most; beyond it the voxel grows (keeps a thin, long cloud cheap).
const MAX_CELLS_PER_AXIS: usize = 160;
/// Empty voxels kept around the cloud's bounding box, so the flood fill starts outside.
const MARGIN_CELLS: usize = 2;
/// Points whose nearest-neighbour distances set the spacing estimate (an even subset is enough).
const SPACING_PROBES: usize = 512;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cell {
    Shell,
    Outside,
    Interior,
}

/// Outside/interior classification and nearest-point distances for one point cloud.
pub struct FreeSpace {
    tree: KdTree<'static>,
    /// Median nearest-neighbour distance of the cloud, metres.
    spacing: f64,
    /// The grid's frame: the cloud's centroid and principal axes (rows of `to_grid`).
    centroid: Point3<f64>,
    to_grid: Matrix3<f64>,
    /// The grid's lowest corner in that frame.
    origin: Point3<f64>,
    cell: f64,
    dims: [usize; 3],
    cells: Vec<Cell>,
}

impl std::fmt::Debug for FreeSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FreeSpace")
            .field("points", &self.tree.points().len())
            .field("spacing", &self.spacing)
            .field("cell", &self.cell)
            .field("dims", &self.dims)
            .finish()
    }
}

/// Median distance from a point to its nearest other point, over an even set of probes.
fn median_spacing(tree: &KdTree, points: &[Point3<f64>]) -> f64 {
    let step = points.len().div_ceil(SPACING_PROBES).max(1);
    let mut d: Vec<f64> = points
        .iter()
        .step_by(step)
        .filter_map(|p| {
            let near = tree.nearest(p, 2);
            near.get(1).map(|&j| (points[j] - p).norm())
        })
        .filter(|d| *d > 0.0)
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

impl FreeSpace {
    /// Builds the free space of `points` (at least two distinct points, all finite).
    pub fn new(points: &[Point3<f64>]) -> FreeSpace {
        let tree = KdTree::owning(points.to_vec());
        let spacing = median_spacing(&tree, points);
        let frame = principal_axes(points);
        let [a, b, c] = frame.axes;
        let to_grid = Matrix3::from_rows(&[a.transpose(), b.transpose(), c.transpose()]);
        let local: Vec<Point3<f64>> = points
            .iter()
            .map(|p| Point3::from(to_grid * (p - frame.centroid)))
            .collect();
        let (mut lo, mut hi) = (local[0], local[0]);
        for p in &local {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let extent = hi - lo;
        let longest = extent.max().max(f64::MIN_POSITIVE);
        let cell = (CELL_SPACINGS * spacing)
            .max(longest / (MAX_CELLS_PER_AXIS - 2 * MARGIN_CELLS) as f64)
            .max(f64::MIN_POSITIVE);
        let origin = lo - Vector3::repeat(MARGIN_CELLS as f64 * cell);
        let dims = [0, 1, 2].map(|k| (extent[k] / cell).floor() as usize + 1 + 2 * MARGIN_CELLS);
        let mut space = FreeSpace {
            tree,
            spacing,
            centroid: frame.centroid,
            to_grid,
            origin,
            cell,
            dims,
            cells: vec![Cell::Interior; dims[0] * dims[1] * dims[2]],
        };
        space.mark_shell(&local);
        space.flood_outside();
        space
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// The voxel holding `p` (in the grid's frame), if inside the grid.
    fn voxel(&self, p: &Point3<f64>) -> Option<[usize; 3]> {
        let l = (p - self.origin) / self.cell;
        let mut c = [0usize; 3];
        for k in 0..3 {
            if !(l[k] >= 0.0 && l[k] < self.dims[k] as f64) {
                return None;
            }
            c[k] = l[k] as usize;
        }
        Some(c)
    }

    /// Marks the shell around `local`, the cloud in the grid's frame.
    fn mark_shell(&mut self, local: &[Point3<f64>]) {
        for p in local {
            let Some(c) = self.voxel(p) else { continue };
            // The margin keeps every neighbour of a point's voxel inside the grid.
            for dz in 0..3 {
                for dy in 0..3 {
                    for dx in 0..3 {
                        let n = [c[0] + dx - 1, c[1] + dy - 1, c[2] + dz - 1];
                        let i = self.index(n);
                        self.cells[i] = Cell::Shell;
                    }
                }
            }
        }
    }

    fn flood_outside(&mut self) {
        let [nx, ny, nz] = self.dims;
        let mut queue = VecDeque::new();
        // The corner voxel is in the margin, and the margin is one connected empty layer.
        let start = self.index([0, 0, 0]);
        self.cells[start] = Cell::Outside;
        queue.push_back([0usize, 0, 0]);
        while let Some(c) = queue.pop_front() {
            for k in 0..3 {
                for up in [false, true] {
                    let mut n = c;
                    if up {
                        if n[k] + 1 >= [nx, ny, nz][k] {
                            continue;
                        }
                        n[k] += 1;
                    } else {
                        if n[k] == 0 {
                            continue;
                        }
                        n[k] -= 1;
                    }
                    let i = self.index(n);
                    if self.cells[i] == Cell::Interior {
                        self.cells[i] = Cell::Outside;
                        queue.push_back(n);
                    }
                }
            }
        }
    }

    /// Median nearest-neighbour distance of the cloud (its sampling resolution), metres.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// Whether `p` lies in the region the cloud encloses (not outside and not on the shell).
    pub fn is_interior(&self, p: &Point3<f64>) -> bool {
        let local = Point3::from(self.to_grid * (p - self.centroid));
        self.voxel(&local)
            .is_some_and(|c| self.cells[self.index(c)] == Cell::Interior)
    }

    /// The cloud point nearest to `p`.
    pub fn nearest(&self, p: &Point3<f64>) -> Point3<f64> {
        let (i, _) = self
            .tree
            .nearest_one(p)
            .expect("a free space is built on a non-empty cloud");
        self.tree.points()[i]
    }

    /// The index of the cloud point nearest to `p`, searched from the point `hint` (any
    /// index; see [`KdTree::nearest_one_from`]): the same answer as without the hint.
    pub fn nearest_index_from(&self, p: &Point3<f64>, hint: usize) -> usize {
        self.tree
            .nearest_one_from(p, hint)
            .expect("a free space is built on a non-empty cloud")
            .0
    }

    /// The cloud point of index `i`.
    pub fn point(&self, i: usize) -> Point3<f64> {
        self.tree.points()[i]
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// Even points on a sphere of radius `r` (Fibonacci lattice).
    fn sphere(r: f64, count: usize) -> Vec<Point3<f64>> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..count)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / count as f64;
                let rho = (1.0 - z * z).sqrt();
                let t = golden * i as f64;
                Point3::new(r * rho * t.cos(), r * rho * t.sin(), r * z)
            })
            .collect()
    }

    #[test]
    fn closed_sphere_has_an_interior_and_an_outside() {
        let pts = sphere(0.1, 4000);
        let fs = FreeSpace::new(&pts);
        assert!(fs.is_interior(&Point3::origin()));
        assert!(fs.is_interior(&Point3::new(0.05, 0.0, 0.0)));
        assert!(!fs.is_interior(&Point3::new(0.15, 0.0, 0.0)));
        assert!(!fs.is_interior(&Point3::new(0.0, 0.0, 1.0)));
        let expected = (4.0 * std::f64::consts::PI * 0.01 / 4000.0).sqrt();
        assert!((fs.spacing() / expected - 1.0).abs() < 0.3, "{fs:?}");
        let q = Point3::new(0.0, 0.0, 0.2);
        assert!(((fs.nearest(&q) - q).norm() - 0.1).abs() < 0.01);
    }

    #[test]
    fn the_grid_turns_and_moves_with_the_cloud() {
        // An ellipsoid of three different axes (so its principal axes are well defined),
        // classified at random places, and the same cloud and places turned and moved.
        let pts: Vec<_> = sphere(1.0, 4000)
            .into_iter()
            .map(|p| Point3::new(0.1 * p.x, 0.06 * p.y, 0.04 * p.z))
            .collect();
        let motion =
            nalgebra::Isometry3::new(Vector3::new(0.3, -0.2, 0.1), Vector3::new(0.3, -0.5, 0.9));
        let moved: Vec<_> = pts.iter().map(|p| motion * p).collect();
        let (fs, fs_moved) = (FreeSpace::new(&pts), FreeSpace::new(&moved));
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut interior, mut differ) = (0, 0);
        for _ in 0..20_000 {
            let extent = Vector3::new(0.12, 0.08, 0.06);
            let q = Point3::from(extent.map(|e| rng.random_range(-e..e)));
            let inside = fs.is_interior(&q);
            interior += usize::from(inside);
            differ += usize::from(inside != fs_moved.is_interior(&(motion * q)));
        }
        assert_eq!(differ, 0, "{interior} interior of 20000");
        assert!(interior > 1000, "{interior}");
    }

    #[test]
    fn open_hemisphere_leaks() {
        let pts: Vec<_> = sphere(0.1, 4000)
            .into_iter()
            .filter(|p| p.z > 0.0)
            .collect();
        let fs = FreeSpace::new(&pts);
        assert!(!fs.is_interior(&Point3::new(0.0, 0.0, 0.02)));
    }
}
