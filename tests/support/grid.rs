//! Synthetic structured grids with analytic geometry.
//!
//! A grid has `dims` points per axis; point `(i, j, k)` sits at
//! `M (origin + (i sx, j sy, k sz))`, with `M` a unit lower-triangular shear
//! (so its inverse is exact too). With dyadic spacings, origins and
//! shears every coordinate is exact in `f32`, and the union of the kept cells
//! is exactly a union of parallelepipeds: the chord of any ray is the union
//! length of its parameter intervals in those cells, computed in grid space
//! where each cell is an axis-aligned box.

use crate::vec::V3;
use glam::Vec3;
use tetcast_core::structured;
use tetcast_core::{Field, Mesh, MeshParts, VertId};

/// Which cells of the grid are kept (the mesh stays conforming whatever the
/// choice, because the split is the same in every cell).
#[derive(Clone, Debug, PartialEq)]
pub enum Keep {
    /// Every cell.
    All,
    /// An L: drop the cells with `i` and `j` both in their upper half.
    L,
    /// A U: drop the cells with `i` strictly inside and `j` in the upper half.
    U,
    /// An explicit mask (`i` fastest), one flag per cell.
    Mask(Vec<bool>),
}

/// A synthetic grid mesh and its geometry.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Points per axis.
    pub dims: [usize; 3],
    /// Grid-space origin.
    pub origin: V3,
    /// Spacing per axis.
    pub spacing: V3,
    /// Shear coefficients `[m10, m20, m21]` of `M = [[1,0,0],[m10,1,0],[m20,m21,1]]`.
    pub shear: [f64; 3],
    /// Kept cells, `i` fastest.
    pub kept: Vec<bool>,
}

impl Grid {
    /// A grid description; see [`Grid::mesh`] to build it.
    pub fn new(dims: [usize; 3], origin: V3, spacing: V3, shear: [f64; 3], keep: Keep) -> Grid {
        let cells = [dims[0] - 1, dims[1] - 1, dims[2] - 1];
        let n = cells[0] * cells[1] * cells[2];
        let kept = match keep {
            Keep::All => vec![true; n],
            Keep::Mask(m) => {
                assert_eq!(m.len(), n);
                m
            }
            Keep::L | Keep::U => {
                let mut v = vec![true; n];
                for k in 0..cells[2] {
                    for j in 0..cells[1] {
                        for i in 0..cells[0] {
                            let up_j = 2 * j >= cells[1];
                            let drop = match keep {
                                Keep::L => up_j && 2 * i >= cells[0],
                                _ => up_j && i > 0 && i + 1 < cells[0],
                            };
                            v[i + cells[0] * (j + cells[1] * k)] = !drop;
                        }
                    }
                }
                v
            }
        };
        Grid {
            dims,
            origin,
            spacing,
            shear,
            kept,
        }
    }

    /// Cells per axis.
    pub fn cells(&self) -> [usize; 3] {
        [self.dims[0] - 1, self.dims[1] - 1, self.dims[2] - 1]
    }

    /// Grid space to world.
    pub fn to_world(&self, q: V3) -> V3 {
        let [a, b, c] = self.shear;
        V3::new(q.x, a * q.x + q.y, b * q.x + c * q.y + q.z)
    }

    /// World to grid space (exact inverse of the unit triangular shear).
    pub fn to_grid(&self, p: V3) -> V3 {
        let [a, b, c] = self.shear;
        let x = p.x;
        let y = p.y - a * x;
        let z = p.z - b * x - c * y;
        V3::new(x, y, z)
    }

    /// Grid-space position of point `(i, j, k)`.
    pub fn point_q(&self, i: usize, j: usize, k: usize) -> V3 {
        self.origin
            + V3::new(
                i as f64 * self.spacing.x,
                j as f64 * self.spacing.y,
                k as f64 * self.spacing.z,
            )
    }

    /// World position of point `(i, j, k)`.
    pub fn point(&self, i: usize, j: usize, k: usize) -> V3 {
        self.to_world(self.point_q(i, j, k))
    }

    /// Grid-space boxes of the kept cells.
    pub fn boxes(&self) -> Vec<[V3; 2]> {
        let c = self.cells();
        let mut out = Vec::new();
        for k in 0..c[2] {
            for j in 0..c[1] {
                for i in 0..c[0] {
                    if self.kept[i + c[0] * (j + c[1] * k)] {
                        out.push([self.point_q(i, j, k), self.point_q(i + 1, j + 1, k + 1)]);
                    }
                }
            }
        }
        out
    }

    /// World bounding box of the kept cells.
    pub fn bounds(&self) -> (V3, V3) {
        let mut lo = V3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for b in self.boxes() {
            for c in 0..8 {
                let q = V3::new(
                    if c & 1 == 0 { b[0].x } else { b[1].x },
                    if c & 2 == 0 { b[0].y } else { b[1].y },
                    if c & 4 == 0 { b[0].z } else { b[1].z },
                );
                let p = self.to_world(q);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (lo, hi)
    }

    /// Bounding-box diagonal.
    pub fn diag(&self) -> f64 {
        let (lo, hi) = self.bounds();
        (hi - lo).len()
    }

    /// The mesh: the kept cells split by the pinned split, unused points
    /// dropped, with `field(world position)` as the only scalar.
    pub fn mesh(&self, field: impl Fn(V3) -> f64) -> Mesh {
        let c = self.cells();
        let mut tets = Vec::new();
        for k in 0..c[2] {
            for j in 0..c[1] {
                for i in 0..c[0] {
                    if self.kept[i + c[0] * (j + c[1] * k)] {
                        tets.extend_from_slice(&structured::cell_tets(self.dims, i, j, k));
                    }
                }
            }
        }
        let n = self.dims[0] * self.dims[1] * self.dims[2];
        let mut remap = vec![u32::MAX; n];
        let mut positions = Vec::new();
        let mut values = Vec::new();
        for t in &mut tets {
            for v in t.iter_mut() {
                let id = v.0 as usize;
                if remap[id] == u32::MAX {
                    remap[id] = positions.len() as u32;
                    let (i, j, k) = (
                        id % self.dims[0],
                        (id / self.dims[0]) % self.dims[1],
                        id / (self.dims[0] * self.dims[1]),
                    );
                    let p = self.point(i, j, k);
                    let pf = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
                    assert_eq!(
                        V3::from_f32(pf.x, pf.y, pf.z),
                        p,
                        "grid point {p:?} is not exact in f32"
                    );
                    positions.push(pf);
                    values.push(field(p) as f32);
                }
                *v = VertId(remap[id]);
            }
        }
        Mesh::new(MeshParts {
            positions,
            tets,
            fields: vec![Field::new("s", values)],
            warnings: vec![],
        })
        .expect("grid mesh is valid")
    }

    /// The `t` intervals (`t >= 0`, merged) where the ray `o + t d` is inside
    /// the kept cells.
    pub fn intervals(&self, o: V3, d: V3) -> Vec<(f64, f64)> {
        // The map is affine, so t is the same parameter in grid space.
        let oq = self.to_grid(o);
        let dq = self.to_grid(d);
        let mut iv: Vec<(f64, f64)> = self
            .boxes()
            .iter()
            .filter_map(|b| slab(b, oq, dq))
            .collect();
        iv.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut out: Vec<(f64, f64)> = Vec::new();
        for (a, b) in iv {
            match out.last_mut() {
                Some(last) if a <= last.1 => last.1 = last.1.max(b),
                _ => out.push((a, b)),
            }
        }
        out
    }

    /// Length of the ray inside the kept cells.
    pub fn chord(&self, o: V3, d: V3) -> f64 {
        self.intervals(o, d).iter().map(|(a, b)| b - a).sum()
    }
}

/// The `t >= 0` interval of the ray `o + t d` in the closed box `b`.
pub fn slab(b: &[V3; 2], o: V3, d: V3) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < b[0][k] || o[k] > b[1][k] {
                return None;
            }
            continue;
        }
        let (a, c) = ((b[0][k] - o[k]) / d[k], (b[1][k] - o[k]) / d[k]);
        let (a, c) = if a < c { (a, c) } else { (c, a) };
        lo = lo.max(a);
        hi = hi.min(c);
    }
    (hi > lo).then_some((lo, hi))
}
