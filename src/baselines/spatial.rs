//! A uniform grid over 3D points for fixed-radius (Euclidean ball) neighbourhood queries.
//!
//! Points are bucketed by cell and stored in cell order, so one query visits a few contiguous
//! runs of memory: for each (y, z) row of cells overlapping the query box, the cells
//! `x_lo..=x_hi` are adjacent in storage. No n×n structure is ever built.

/// Points bucketed in a uniform grid.
///
/// - `sorted[s]`  position of the point stored at slot `s` (cell order)
/// - `order[s]`   the caller's index of that point
#[derive(Clone, Debug)]
pub struct UniformGrid {
    lo: [f64; 3],
    inv_cell: f64,
    dims: [usize; 3],
    /// #cells + 1 offsets into `sorted` / `order`.
    starts: Vec<u32>,
    order: Vec<u32>,
    sorted: Vec<[f64; 3]>,
}

impl UniformGrid {
    /// Buckets `points` (#P by 3, finite) in cells of edge `cell` (> 0). The cell is enlarged
    /// if needed so that the grid has at most `max(8·#P, 4096)` cells; queries stay exact.
    ///
    /// Panics only on more than `u32::MAX` points (callers validate sizes).
    pub fn new(points: &[[f64; 3]], cell: f64) -> Self {
        assert!(
            points.len() < u32::MAX as usize,
            "too many points for the grid"
        );
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if points.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let max_cells = (8 * points.len()).max(4096) as f64;
        let mut cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            extent.iter().cloned().fold(1.0, f64::max)
        };
        let count = |c: f64| -> f64 { extent.iter().map(|e| (e / c).floor() + 1.0).product() };
        while count(cell) > max_cells {
            cell *= 1.25;
        }
        let dims = extent.map(|e| (e / cell).floor() as usize + 1);
        let inv_cell = 1.0 / cell;
        let ncells = dims[0] * dims[1] * dims[2];
        let cell_of = |p: &[f64; 3]| -> usize {
            let c = |k: usize| (((p[k] - lo[k]) * inv_cell) as usize).min(dims[k] - 1);
            (c(2) * dims[1] + c(1)) * dims[0] + c(0)
        };
        let mut starts = vec![0u32; ncells + 1];
        let cells: Vec<usize> = points.iter().map(cell_of).collect();
        for &c in &cells {
            starts[c + 1] += 1;
        }
        for c in 0..ncells {
            starts[c + 1] += starts[c];
        }
        let mut fill: Vec<u32> = starts[..ncells].to_vec();
        let mut order = vec![0u32; points.len()];
        for (i, &c) in cells.iter().enumerate() {
            order[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        let sorted = order.iter().map(|&i| points[i as usize]).collect();
        UniformGrid {
            lo,
            inv_cell,
            dims,
            starts,
            order,
            sorted,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True if the grid holds no point.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// `order[s]`: the caller's index of the point in storage slot `s` (cell order).
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Positions in storage order.
    pub fn sorted_points(&self) -> &[[f64; 3]] {
        &self.sorted
    }

    /// Calls `f(slot, d²)` for every stored point within the axis-aligned box of half-width
    /// `r` about `p` (a superset of the ball |x − p| ≤ r); `d²` is the squared distance to `p`.
    /// Callers filter by their own exact radius test.
    #[inline]
    pub fn for_each_candidate(&self, p: [f64; 3], r: f64, mut f: impl FnMut(usize, f64)) {
        if self.is_empty() {
            return;
        }
        let range = |k: usize| -> Option<(usize, usize)> {
            let a = (p[k] - r - self.lo[k]) * self.inv_cell;
            let b = (p[k] + r - self.lo[k]) * self.inv_cell;
            if b < 0.0 || a >= self.dims[k] as f64 {
                return None;
            }
            let a = if a <= 0.0 { 0 } else { a as usize };
            let b = (b as usize).min(self.dims[k] - 1);
            Some((a, b))
        };
        let (Some((x0, x1)), Some((y0, y1)), Some((z0, z1))) = (range(0), range(1), range(2))
        else {
            return;
        };
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let s0 = self.starts[row + x0] as usize;
                let s1 = self.starts[row + x1 + 1] as usize;
                for (s, q) in self.sorted[s0..s1].iter().enumerate() {
                    let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
                    f(s0 + s, d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn finds_exactly_the_ball() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let pts: Vec<[f64; 3]> = (0..2000)
            .map(|_| {
                [
                    rng.random::<f64>() * 3.0,
                    rng.random::<f64>(),
                    rng.random::<f64>() * 0.5 - 2.0,
                ]
            })
            .collect();
        for &cell in &[0.05, 0.2, 1.0, 1e-6] {
            let g = UniformGrid::new(&pts, cell);
            for (i, p) in pts.iter().enumerate().step_by(37) {
                let r = 0.17;
                let mut got: Vec<usize> = Vec::new();
                g.for_each_candidate(*p, r, |s, d2| {
                    if d2 <= r * r {
                        got.push(g.order()[s] as usize);
                    }
                });
                got.sort_unstable();
                let want: Vec<usize> = (0..pts.len())
                    .filter(|&j| {
                        let q = pts[j];
                        let d2: f64 = (0..3).map(|k| (q[k] - p[k]).powi(2)).sum();
                        d2 <= r * r
                    })
                    .collect();
                assert_eq!(got, want, "cell {cell} point {i}");
            }
        }
    }

    #[test]
    fn empty_and_single() {
        let g = UniformGrid::new(&[], 1.0);
        let mut n = 0;
        g.for_each_candidate([0.0; 3], 1.0, |_, _| n += 1);
        assert_eq!(n, 0);
        let g = UniformGrid::new(&[[1.0, 2.0, 3.0]], 0.5);
        g.for_each_candidate([1.0, 2.0, 3.0], 0.1, |s, d2| {
            assert_eq!(s, 0);
            assert_eq!(d2, 0.0);
            n += 1;
        });
        assert_eq!(n, 1);
    }
}
