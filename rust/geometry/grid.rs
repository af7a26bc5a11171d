use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::Point3;

/// A multiply-rotate hasher for small integer cell keys: the default SipHash costs more than the
/// distance tests a query saves, and the keys are not attacker-controlled.
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_i32(&mut self, v: i32) {
        self.write_u64(v as u32 as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(23) ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

type CellMap = HashMap<[i32; 3], Vec<u32>, BuildHasherDefault<CellHasher>>;

/// A uniform grid over a fixed point set, for radius queries. Points are bucketed once; a query
/// visits only the cells its ball overlaps, or falls back to a linear scan when that is cheaper.
pub struct SpatialGrid {
    cell: f64,
    origin: Point3<f64>,
    cells: CellMap,
}

impl SpatialGrid {
    /// Buckets `points` into cubes of side `cell` (> 0).
    pub fn new(points: &[Point3<f64>], cell: f64) -> Self {
        let mut origin = points.first().copied().unwrap_or_else(Point3::origin);
        for p in points {
            origin = origin.inf(p);
        }
        let mut grid = SpatialGrid {
            cell,
            origin,
            cells: CellMap::default(),
        };
        for (i, p) in points.iter().enumerate() {
            let key = grid.key(p);
            grid.cells.entry(key).or_default().push(i as u32);
        }
        grid
    }

    fn key(&self, p: &Point3<f64>) -> [i32; 3] {
        let d = (p - self.origin) / self.cell;
        [d.x.floor() as i32, d.y.floor() as i32, d.z.floor() as i32]
    }

    /// Calls `visit(i)` for every point index whose cell meets the ball of `radius` around
    /// `centre` (a superset of the points within the ball; callers test the distance).
    pub fn for_each_near(&self, centre: &Point3<f64>, radius: f64, mut visit: impl FnMut(usize)) {
        let reach = (radius / self.cell).ceil();
        let side = 2.0 * reach + 1.0;
        if !reach.is_finite() || side * side * side > self.cells.len() as f64 {
            for bucket in self.cells.values() {
                bucket.iter().for_each(|&i| visit(i as usize));
            }
            return;
        }
        let reach = reach as i32;
        let k = self.key(centre);
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                for dz in -reach..=reach {
                    if let Some(bucket) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        bucket.iter().for_each(|&i| visit(i as usize));
                    }
                }
            }
        }
    }
}
