//! Which rays pass near a silhouette edge, so that image comparisons can
//! leave them out as the image model allows.
//!
//! ## The exclusion rule
//! The boundary is found from the tetrahedra alone (faces that occur once),
//! each face oriented outward by its cell's fourth vertex. For one view a
//! boundary face is *front* (`n . v < 0`), *back* (`n . v > 0`) or *edge-on*
//! (`|n . v| <= 1e-12 |n| |v|`), with `v` the view direction for
//! orthographic views and `v = m - eye` (any point `m` of the face) for
//! perspective ones. A boundary edge is a **silhouette edge** when the faces
//! around it are not all front or all back: a front and a back face meet
//! there, or one of them is edge-on, or (non-manifold boundary) it has an odd
//! number of faces. A pixel is left out when its ray (the half-line `t >= 0`)
//! comes closer than `margin` to a silhouette edge; the image model's margin
//! is `1e-6` of the bounding-box diagonal. Everywhere else the integral is
//! a continuous function of the ray and the renderer must match it.
//!
//! A ray lying in the plane of an edge-on face and passing through that face
//! always crosses the face's edges, so it is caught by the same rule.

use crate::vec::V3;
use std::collections::HashMap;

/// The boundary of a tetrahedral mesh, as edges with their faces' normals.
#[derive(Clone, Debug)]
pub struct Boundary {
    /// Boundary edges: end points and the outward normals (unnormalised) of
    /// the boundary faces around each.
    pub edges: Vec<(V3, V3, Vec<V3>)>,
    /// Number of boundary faces.
    pub faces: usize,
}

impl Boundary {
    /// Find the boundary of `tets` over `pos`.
    pub fn new(pos: &[V3], tets: &[[u32; 4]]) -> Boundary {
        // Sorted face -> (count, outward-oriented copy).
        let mut faces: HashMap<[u32; 3], (u32, [u32; 3])> = HashMap::with_capacity(tets.len() * 3);
        for t in tets {
            for k in 0..4 {
                let mut f = [t[(k + 1) % 4], t[(k + 2) % 4], t[(k + 3) % 4]];
                let p = f.map(|v| pos[v as usize]);
                let n = (p[1] - p[0]).cross(p[2] - p[0]);
                if n.dot(pos[t[k] as usize] - p[0]) > 0.0 {
                    f.swap(1, 2);
                }
                let mut key = f;
                key.sort_unstable();
                faces.entry(key).and_modify(|e| e.0 += 1).or_insert((1, f));
            }
        }
        let mut edge_map: HashMap<[u32; 2], Vec<V3>> = HashMap::new();
        let mut nb = 0;
        for (count, f) in faces.values() {
            if *count != 1 {
                continue;
            }
            nb += 1;
            let p = f.map(|v| pos[v as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                edge_map.entry([a.min(b), a.max(b)]).or_default().push(n);
            }
        }
        let mut edges: Vec<(V3, V3, Vec<V3>)> = edge_map
            .into_iter()
            .map(|(e, n)| (pos[e[0] as usize], pos[e[1] as usize], n))
            .collect();
        // Deterministic order (hash maps are not).
        edges.sort_by(|a, b| {
            a.0.to_array()
                .partial_cmp(&b.0.to_array())
                .unwrap()
                .then(a.1.to_array().partial_cmp(&b.1.to_array()).unwrap())
        });
        Boundary { edges, faces: nb }
    }

    /// Whether the ray `o + t d`, `t >= 0`, passes within `margin` of a
    /// silhouette edge of the view whose eye is `eye` (perspective) or whose
    /// direction is `d` (orthographic, `eye = None`).
    pub fn near_silhouette(&self, o: V3, d: V3, eye: Option<V3>, margin: f64) -> bool {
        self.edges.iter().any(|(a, b, normals)| {
            let m = (*a + *b) * 0.5;
            let v = match eye {
                Some(e) => m - e,
                None => d,
            };
            let vl = v.len();
            let mut front = 0;
            let mut back = 0;
            for n in normals {
                let x = n.dot(v);
                if x.abs() <= 1e-12 * n.len() * vl || vl == 0.0 {
                    return ray_segment_distance(o, d, *a, *b) < margin;
                }
                if x < 0.0 {
                    front += 1;
                } else {
                    back += 1;
                }
            }
            let silhouette = (front > 0 && back > 0) || normals.len() % 2 == 1;
            silhouette && ray_segment_distance(o, d, *a, *b) < margin
        })
    }
}

/// Distance between the half-line `o + t d` (`t >= 0`, `|d| = 1`) and the
/// segment `[a, b]`.
pub fn ray_segment_distance(o: V3, d: V3, a: V3, b: V3) -> f64 {
    // Minimise |o + t d - (a + s e)|^2 over t >= 0, s in [0, 1]: a convex
    // quadratic, so the minimum is at the unconstrained optimum or on the
    // boundary of the domain; check the candidates.
    let e = b - a;
    let w = o - a;
    let dist = |t: f64, s: f64| (o + t * d - (a + s * e)).len();
    let ee = e.dot(e);
    let de = d.dot(e);
    let dw = d.dot(w);
    let ew = e.dot(w);
    let mut best = f64::INFINITY;
    // s fixed at an end: t = max(0, -(o - p).d).
    for s in [0.0, 1.0] {
        let p = a + s * e;
        let t = (-(o - p).dot(d)).max(0.0);
        best = best.min(dist(t, s));
    }
    // t = 0: s = clamp((o - a).e / ee).
    if ee > 0.0 {
        let s = (ew / ee).clamp(0.0, 1.0);
        best = best.min(dist(0.0, s));
    }
    // Interior: solve [1, -de; -de, ee] [t; s] = [-dw; ew].
    let den = ee - de * de;
    if den > 1e-14 * ee.max(1e-300) {
        let t = (-dw * ee + de * ew) / den;
        let s = (ew - de * dw) / den;
        if t >= 0.0 && (0.0..=1.0).contains(&s) {
            best = best.min(dist(t, s));
        }
    }
    best
}
