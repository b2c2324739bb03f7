//! Ray origins inside the mesh: the cells that hold them ([`Near`]), and
//! the test whether a perspective eye sits exactly on the mesh skeleton.
//!
//! With the eye outside the mesh (the usual case) the list is empty and
//! costs the walk one branch per ray. Otherwise it holds the eye's cell
//! (perspective) or the cells cut by the eye plane (orthographic, each with
//! its pixel box), found by a linear scan once per frame; the walk starts a
//! ray in the one of them that takes its origin.

use super::cells::Cells;
use super::plucker::Proj;
use super::project::pixel_range;
use super::stats::Counters;
use super::vcache::{FrameK, VertexCache};
use crate::mesh::LOCAL_FACES;
use glam::{DVec3, Vec3};

/// The cells that hold a ray origin this frame, each with the pixel box of
/// the rays it may hold.
pub(crate) struct Near {
    pub(crate) cells: Vec<u32>,
    pub(crate) boxes: Vec<[u16; 4]>,
    /// Per cell, whether a perspective eye lies within [`SKELETON_NEAR`] of
    /// one of its vertices or edges (where the renderer nudges it to): a ray
    /// that leaves the mesh within that distance only touches it at its
    /// origin.
    pub(crate) on_skeleton: Vec<bool>,
}

/// How close (in diagonals) an eye counts as on a cell's vertex or edge: a
/// few times the renderer's nudge of `1e-9` of the diagonal.
pub(crate) const SKELETON_NEAR: f64 = 1e-8;

impl Near {
    /// Empty lists with room for a few cells.
    pub(crate) fn new() -> Near {
        Near {
            cells: Vec::with_capacity(64),
            boxes: Vec::with_capacity(64),
            on_skeleton: Vec::with_capacity(64),
        }
    }

    /// Find the cells that hold a ray origin: the eye's cell (perspective)
    /// or the cells cut by the eye plane (orthographic). `(lo, hi)` is the
    /// mesh's bounding box; a growth of the lists is counted in `grows`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn find<P: Proj, const LAZY: bool>(
        &mut self,
        cells: &Cells,
        vc: &VertexCache,
        (lo, hi): (DVec3, DVec3),
        k: &FrameK,
        c: &mut Counters,
        grows: &mut u64,
    ) {
        self.cells.clear();
        self.boxes.clear();
        self.on_skeleton.clear();
        let view = k.view;
        let diag = (hi - lo).length();
        let slack = 1e-7 * diag;
        let lo = lo - DVec3::splat(slack);
        let hi = hi + DVec3::splat(slack);
        let z_of = |p: DVec3| (p - view.eye).dot(view.f);
        if P::PERSPECTIVE {
            let e = view.eye;
            if e.cmplt(lo).any() || e.cmpgt(hi).any() {
                return;
            }
        } else {
            let mut zlo = f64::INFINITY;
            let mut zhi = f64::NEG_INFINITY;
            for cix in 0..8 {
                let p = DVec3::new(
                    if cix & 1 == 0 { lo.x } else { hi.x },
                    if cix & 2 == 0 { lo.y } else { hi.y },
                    if cix & 4 == 0 { lo.z } else { hi.z },
                );
                zlo = zlo.min(z_of(p));
                zhi = zhi.max(z_of(p));
            }
            if !(zlo <= 0.0 && zhi >= 0.0) {
                return;
            }
        }
        let full = [0, 0, view.width as u16 - 1, view.height as u16 - 1];
        for (ci, cell) in cells.iter().enumerate() {
            let p = cell.v.map(|v| vc.pos[v as usize].as_dvec3());
            let hit = if P::PERSPECTIVE {
                contains_closed(&p, view.eye, slack)
            } else {
                let z = p.map(z_of);
                let (a, b) = z
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                        (a.min(x), b.max(x))
                    });
                a <= slack && b >= -slack
            };
            if !hit {
                continue;
            }
            if self.cells.len() == self.cells.capacity() {
                *grows += 1;
            }
            self.cells.push(ci as u32);
            let bx = if P::PERSPECTIVE {
                full
            } else {
                let fv = cell.v.map(|v| vc.fetch::<LAZY>(v, k, &mut c.verts));
                let mut b = [
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ];
                for q in &fv {
                    let (pi, pj) = view.xy_to_pixel(q.x, q.y);
                    b = [b[0].min(pi), b[1].min(pj), b[2].max(pi), b[3].max(pj)];
                }
                pixel_range(b, view.width, view.height)
            };
            if self.boxes.len() == self.boxes.capacity() {
                *grows += 1;
            }
            self.boxes.push(bx);
            if self.on_skeleton.len() == self.on_skeleton.capacity() {
                *grows += 1;
            }
            self.on_skeleton
                .push(P::PERSPECTIVE && near_skeleton(&p, view.eye, SKELETON_NEAR * diag));
        }
    }
}

/// Whether `eye` lies exactly on an edge or a vertex of some cell (two or
/// more of the cell's face planes through it, by the exact predicate, with
/// the eye inside or on the cell). `(lo, hi)` is the mesh's bounding box.
pub(crate) fn eye_on_skeleton(
    cells: &Cells,
    pos: &[Vec3],
    (lo, hi): (DVec3, DVec3),
    eye: DVec3,
) -> bool {
    if eye.cmplt(lo).any() || eye.cmpgt(hi).any() {
        return false;
    }
    let c = |v: DVec3| robust::Coord3D {
        x: v.x,
        y: v.y,
        z: v.z,
    };
    cells.iter().any(|cell| {
        let p = cell.v.map(|v| pos[v as usize].as_dvec3());
        let lo = p.iter().fold(DVec3::INFINITY, |a, &b| a.min(b));
        let hi = p.iter().fold(DVec3::NEG_INFINITY, |a, &b| a.max(b));
        if eye.cmplt(lo).any() || eye.cmpgt(hi).any() {
            return false;
        }
        let mut zeros = 0;
        for (i, f) in LOCAL_FACES.iter().enumerate() {
            let o = robust::orient3d(c(p[f[0]]), c(p[f[1]]), c(p[f[2]]), c(eye));
            let opp = robust::orient3d(c(p[f[0]]), c(p[f[1]]), c(p[f[2]]), c(p[i]));
            if o == 0.0 {
                zeros += 1;
            } else if (o > 0.0) != (opp > 0.0) {
                return false;
            }
        }
        zeros >= 2
    })
}

/// Whether `e` lies within `tol` of a vertex or an edge of tetrahedron `p`.
fn near_skeleton(p: &[DVec3; 4], e: DVec3, tol: f64) -> bool {
    const EDGES: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
    EDGES.iter().any(|&(a, b)| {
        let (a, b) = (p[a], p[b]);
        let d = b - a;
        let len2 = d.length_squared();
        let u = if len2 > 0.0 {
            ((e - a).dot(d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (a + d * u - e).length() <= tol
    })
}

/// Whether `e` lies in the closed tetrahedron `p` (with slack), in f64.
fn contains_closed(p: &[DVec3; 4], e: DVec3, slack: f64) -> bool {
    for (i, f) in LOCAL_FACES.iter().enumerate() {
        let (a, b, c) = (p[f[0]], p[f[1]], p[f[2]]);
        let n = (b - a).cross(c - a);
        let len = n.length();
        if len == 0.0 {
            continue;
        }
        // Outward normal: the opposite vertex is behind it for positive cells.
        let d = n.dot(e - a) / len;
        let opp = n.dot(p[i] - a) / len;
        if opp < 0.0 && d > slack {
            return false;
        }
        if opp > 0.0 && d < -slack {
            return false;
        }
    }
    true
}
