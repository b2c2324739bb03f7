//! Exact point-in-mesh queries against the original mesh.
//!
//! ## Design record
//! A uniform grid over the mesh's bounding box, with about one cell per
//! tetrahedron, lists every tetrahedron in each cell its bounding box
//! overlaps (counting pass, prefix sum, scatter: two flat arrays). A query
//! tests the tetrahedra of its one cell with the exact `orient3d` predicate,
//! closed (a point on a face or edge is inside). Flat (zero-volume) cells are
//! left out: they contain nothing. Exact tests make "is this ghost outside?"
//! and "is this centroid in a hole?" decisions reproducible bit for bit.

use super::delaunay::orient;
use crate::mesh::Mesh;

/// A point-in-mesh index over a mesh's tetrahedra.
#[derive(Debug)]
pub struct Inside {
    pts: Vec<[f64; 3]>,
    tets: Vec<[u32; 4]>,
    lo: [f64; 3],
    hi: [f64; 3],
    inv: [f64; 3],
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Inside {
    /// Index `mesh`.
    pub fn new(mesh: &Mesh) -> Inside {
        let pts: Vec<[f64; 3]> = mesh
            .positions()
            .iter()
            .map(|p| p.as_dvec3().to_array())
            .collect();
        let tets: Vec<[u32; 4]> = mesh
            .tets()
            .iter()
            .zip(mesh.zero_volume())
            .filter(|(_, &z)| !z)
            .map(|(t, _)| t.map(|v| v.0))
            .collect();
        let (blo, bhi) = mesh.bounds();
        let lo = blo.as_dvec3().to_array();
        let hi = bhi.as_dvec3().to_array();
        let ext: [f64; 3] = std::array::from_fn(|a| (hi[a] - lo[a]).max(1e-30));
        let vol = ext[0] * ext[1] * ext[2];
        let cells = (tets.len().max(1) as f64).min(4.0e6);
        let h = (vol / cells).cbrt();
        let dims: [usize; 3] =
            std::array::from_fn(|a| ((ext[a] / h).ceil() as usize).clamp(1, 512));
        let inv: [f64; 3] = std::array::from_fn(|a| dims[a] as f64 / ext[a]);
        let mut g = Inside {
            pts,
            tets,
            lo,
            hi,
            inv,
            dims,
            start: Vec::new(),
            items: Vec::new(),
        };
        let nc = dims[0] * dims[1] * dims[2];
        let mut count = vec![0u32; nc + 1];
        // The cell ranges are recomputed in the scatter rather than kept: a
        // list of them would be 48 bytes per tetrahedron, the index's
        // largest array.
        for t in &g.tets {
            g.each_cell(&g.range(t), |c| count[c] += 1);
        }
        let mut acc = 0u32;
        for c in count.iter_mut() {
            let n = *c;
            *c = acc;
            acc += n;
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; acc as usize];
        for (t, cell) in g.tets.iter().enumerate() {
            g.each_cell(&g.range(cell), |c| {
                items[fill[c] as usize] = t as u32;
                fill[c] += 1;
            });
        }
        g.start = count;
        g.items = items;
        g
    }

    fn cell_of(&self, p: [f64; 3]) -> Option<[usize; 3]> {
        let mut c = [0usize; 3];
        for a in 0..3 {
            // The exact box test first; the cell index is then clamped, the
            // same map `range` uses, so rounding cannot miss a cell.
            if !(p[a] >= self.lo[a] && p[a] <= self.hi[a]) {
                return None;
            }
            let x = (p[a] - self.lo[a]) * self.inv[a];
            c[a] = (x.max(0.0) as usize).min(self.dims[a] - 1);
        }
        Some(c)
    }

    fn range(&self, t: &[u32; 4]) -> [[usize; 2]; 3] {
        std::array::from_fn(|a| {
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for &v in t {
                let x = self.pts[v as usize][a];
                lo = lo.min(x);
                hi = hi.max(x);
            }
            let f =
                |x: f64| (((x - self.lo[a]) * self.inv[a]).max(0.0) as usize).min(self.dims[a] - 1);
            [f(lo), f(hi)]
        })
    }

    fn each_cell(&self, r: &[[usize; 2]; 3], mut f: impl FnMut(usize)) {
        for i in r[0][0]..=r[0][1] {
            for j in r[1][0]..=r[1][1] {
                for k in r[2][0]..=r[2][1] {
                    f((k * self.dims[1] + j) * self.dims[0] + i);
                }
            }
        }
    }

    /// Whether `p` lies in a (closed) tetrahedron of the mesh.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        let Some(c) = self.cell_of(p) else {
            return false;
        };
        let ci = (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0];
        let (s, e) = (self.start[ci] as usize, self.start[ci + 1] as usize);
        self.items[s..e].iter().any(|&t| {
            let q = self.tets[t as usize].map(|v| self.pts[v as usize]);
            orient(p, q[1], q[2], q[3]) >= 0.0
                && orient(q[0], p, q[2], q[3]) >= 0.0
                && orient(q[0], q[1], p, q[3]) >= 0.0
                && orient(q[0], q[1], q[2], p) >= 0.0
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::{demo_mesh_sized, DemoSize};

    #[test]
    fn vertices_and_centroids_inside_far_points_outside() {
        let m = demo_mesh_sized(DemoSize::Small).unwrap();
        let g = Inside::new(&m);
        for t in (0..m.tet_count()).step_by(37) {
            let p = m.tet_points(crate::TetId(t as u32));
            let c = std::array::from_fn(|a| p.iter().map(|q| q[a] as f64).sum::<f64>() / 4.0);
            assert!(g.contains(c));
            assert!(g.contains(p[0].as_dvec3().to_array()));
        }
        let (lo, hi) = m.bounds();
        let far = (hi + (hi - lo)).as_dvec3().to_array();
        assert!(!g.contains(far));
    }
}
