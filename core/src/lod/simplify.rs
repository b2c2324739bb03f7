//! Boundary simplification with quadric error metrics that carry the
//! fields as attributes: the paper's "interior and boundary" option. Built
//! with the `simplify` feature (it pulls meshoptimizer's C++).
//!
//! ## Design record
//! - Simplification uses meshoptimizer's `simplifyWithAttributes` (through
//!   the `meshopt` crate; its C++ is vendored and built with `cc`). It only
//!   collapses edges onto existing vertices, so every retained vertex is an
//!   original boundary vertex and keeps its exact field values: no
//!   interpolation is needed. Every field is an attribute, normalised to
//!   `[0, 1]` by its range so that the scalar weighs like a position (which
//!   meshoptimizer normalises by the mesh extent). The target is
//!   `(1 - X/100)` of the triangles, with no error cap, so the rate matches
//!   the interior's as in the paper's Figure 8 runs.
//! - The simplifier can leave triangles whose normals point inward at high
//!   rates (the paper observed the same with QSlim); the post-checks of the
//!   level remove what falls outside the original mesh.

use super::surface::Surface;
use crate::mesh::Mesh;

/// Simplify `mesh`'s boundary by `percent` (of its triangles) with every
/// field as an attribute. Vertices left in no triangle are dropped.
pub fn boundary(mesh: &Mesh, percent: f64) -> Result<Surface, String> {
    let full = Surface::of_mesh(mesh);
    let nv = full.vertices.len();
    if nv == 0 {
        return Ok(full);
    }
    let mut xyz: Vec<u8> = Vec::with_capacity(nv * 12);
    for &v in &full.vertices {
        for c in mesh.positions()[v as usize].to_array() {
            xyz.extend_from_slice(&c.to_le_bytes());
        }
    }
    let adapter = meshopt::VertexDataAdapter::new(&xyz, 12, 0).map_err(|e| e.to_string())?;
    let nf = mesh.fields().len();
    let mut attrs = vec![0.0f32; nv * nf.max(1)];
    for (k, f) in mesh.fields().iter().enumerate() {
        let (lo, hi) = f.range().unwrap_or((0.0, 1.0));
        let scale = if hi > lo { 1.0 / (hi - lo) } else { 0.0 };
        for (i, &v) in full.vertices.iter().enumerate() {
            let x = f.values[v as usize];
            attrs[i * nf + k] = if x.is_finite() { (x - lo) * scale } else { 0.0 };
        }
    }
    let weights = vec![1.0f32; nf];
    let indices: Vec<u32> = full.faces.iter().flatten().copied().collect();
    let target = ((1.0 - percent / 100.0) * full.faces.len() as f64).round() as usize * 3;
    let locks = vec![false; nv];
    let out = if nf > 0 {
        meshopt::simplify_with_attributes_and_locks(
            &indices,
            &adapter,
            &attrs,
            &weights,
            nf * 4,
            &locks,
            target,
            f32::MAX,
            meshopt::SimplifyOptions::None,
            None,
        )
    } else {
        meshopt::simplify(
            &indices,
            &adapter,
            target,
            f32::MAX,
            meshopt::SimplifyOptions::None,
            None,
        )
    };
    if out.len() % 3 != 0 || out.iter().any(|&i| i as usize >= nv) {
        return Err("the simplifier returned a malformed index buffer".into());
    }
    let mut local = vec![u32::MAX; nv];
    let mut vertices = Vec::new();
    for &i in &out {
        if local[i as usize] == u32::MAX {
            local[i as usize] = 0;
        }
    }
    for (i, l) in local.iter_mut().enumerate() {
        if *l == 0 {
            *l = vertices.len() as u32;
            vertices.push(full.vertices[i]);
        }
    }
    let faces = out
        .chunks_exact(3)
        .map(|t| {
            [
                local[t[0] as usize],
                local[t[1] as usize],
                local[t[2] as usize],
            ]
        })
        .collect();
    Ok(Surface { vertices, faces })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::{demo_mesh_sized, DemoSize};

    #[test]
    fn simplified_surface_is_closed_and_smaller() {
        let m = demo_mesh_sized(DemoSize::Small).unwrap();
        let full = Surface::of_mesh(&m);
        let s = boundary(&m, 50.0).unwrap();
        assert!(s.faces.len() < full.faces.len());
        assert!(s.faces.len() * 10 > full.faces.len() * 3);
        // Closed: every directed edge has its reverse.
        let mut e: Vec<(u32, u32)> = Vec::new();
        for f in &s.faces {
            for k in 0..3 {
                e.push((f[k], f[(k + 1) % 3]));
            }
        }
        e.sort_unstable();
        for &(a, b) in &e {
            assert!(e.binary_search(&(b, a)).is_ok(), "open edge {a}-{b}");
        }
        // Retained vertices are original boundary vertices.
        let bv = &m.boundary_vertex();
        assert!(s.vertices.iter().all(|&v| bv[v as usize]));
    }
}
