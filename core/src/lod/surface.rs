//! The boundary surface of a level, over original vertex ids.
//!
//! ## Design record
//! - A [`Surface`] is a list of original vertex ids and triangles over them
//!   (local indices), outward-oriented as [`crate::Topology::faces`] stores
//!   boundary faces, which is what the paper requires of its QSlim input.
//! - A level keeps the mesh's whole boundary ([`Surface::of_mesh`]) unless
//!   it is simplified (the `simplify` module, behind the `simplify`
//!   feature), which gives a smaller [`Surface`] of the same form.

use crate::mesh::Mesh;

/// A boundary surface over original vertex ids.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Surface {
    /// Original vertex ids, ascending.
    pub vertices: Vec<u32>,
    /// Triangles as indices into [`Surface::vertices`], outward.
    pub faces: Vec<[u32; 3]>,
}

impl Surface {
    /// The mesh's whole boundary.
    pub fn of_mesh(mesh: &Mesh) -> Surface {
        let mut local = vec![u32::MAX; mesh.vertex_count()];
        let mut vertices = Vec::new();
        for (v, &b) in mesh.boundary_vertex().iter().enumerate() {
            if b {
                local[v] = vertices.len() as u32;
                vertices.push(v as u32);
            }
        }
        let faces = mesh
            .boundary_triangles()
            .map(|f| f.map(|v| local[v.idx()]))
            .collect();
        Surface { vertices, faces }
    }

    /// Per vertex, the sum of its faces' `(v1 - v0) x (v2 - v0)` (twice the
    /// area times the outward unit normal): the area-weighted normal,
    /// unnormalised.
    pub fn vertex_normals(&self, pts: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let mut n = vec![[0.0f64; 3]; self.vertices.len()];
        for f in &self.faces {
            let p = f.map(|v| pts[self.vertices[v as usize] as usize]);
            let a = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
            let b = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
            let c = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            for &v in f {
                for k in 0..3 {
                    n[v as usize][k] += c[k];
                }
            }
        }
        n
    }
}
