//! The camera in awkward places: the eye inside the mesh (convex or not),
//! exactly on an interior vertex, edge or face, on or just outside a
//! boundary face, in the plane of interior faces, and faces crossing the
//! eye plane.

use crate::render::*;
use proptest::prelude::*;
use tetcast_tests::camera::{ortho, persp, up_for, SpecView};
use tetcast_tests::grid::{Grid, Keep};
use tetcast_tests::{Reference, Rng, V3};

// ----------------------------------------- (f) the camera inside the mesh

#[test]
fn eye_inside_the_mesh() {
    // (f) A perspective eye inside a (sheared) grid: at a random point, on an
    // interior vertex, face or edge. Every ray hits, and its thickness is the
    // distance from the eye to the boundary along it.
    let strategy = (grid_case(3, true, 0..=0), 0u8..4, 0u8..4, any::<u64>());
    run_prop("eye inside", 64, strategy, |(case, at, kind, seed)| {
        let g = case.grid();
        let mesh = case.mesh(&g);
        let reference = Reference::new(&mesh);
        let mut rng = Rng(seed);
        // Grid-index coordinates of the eye.
        let mut idx = [0.0f64; 3];
        for (a, x) in idx.iter_mut().enumerate() {
            let n = (g.dims[a] - 1) as f64;
            *x = rng.range(0.1 * n, 0.9 * n);
        }
        // On 1 (face), 2 (edge) or 3 (vertex) interior grid planes. An eye
        // exactly on an edge or a vertex is a known failure (see
        // `eye_exactly_on_an_interior_vertex` and the tests after it); here
        // it is moved off the edge or vertex by 1e-12 of the diagonal.
        for (a, x) in idx.iter_mut().enumerate().take(at.min(3) as usize) {
            *x = (1 + rng.below(g.dims[a] as u32 - 2)) as f64;
        }
        let q = g.origin
            + V3::new(
                idx[0] * g.spacing.x,
                idx[1] * g.spacing.y,
                idx[2] * g.spacing.z,
            );
        let nudge = if at >= 2 {
            rng.unit() * (1e-12 * g.diag())
        } else {
            V3::ZERO
        };
        let eye = g.to_world(q) + nudge;
        let dir = view_dir(kind, &mut rng);
        let fov = rng.range(60.0, 160.0);
        let cam = persp(eye.to_array(), (eye + dir).to_array(), up_for(dir), fov);
        let w = 24;
        let tot = check_grid_view(&g, &mesh, &reference, cam, w, Cross::Generic)?;
        if tot.hit != (w * w) as usize || tot.excluded != 0 {
            return Err(format!(
                "eye inside: {} of {} rays hit, {} excluded",
                tot.hit,
                w * w,
                tot.excluded
            ));
        }
        Ok(())
    });
}

#[test]
fn eye_inside_a_non_convex_mesh() {
    // (f) The eye in one arm of a U looking across the gap into the other:
    // rays leave the mesh and re-enter it.
    let g = quarter_grid(Keep::U);
    let mesh = g.mesh(|p| p.x + p.y);
    let reference = Reference::new(&mesh);
    // In the left arm (cells i = 0), upper half in j, looking along +x (off
    // the grid's planes: on-plane eyes are tested with the convex grid).
    for (eye, fov) in [
        ([0.13, 0.6, 0.2], 120.0),
        ([0.2, 0.55, 0.3], 150.0),
        ([0.2, 0.7, 0.3], 90.0),
    ] {
        let target = [eye[0] + 1.0, eye[1] + 0.05, eye[2]];
        let cam = persp(eye, target, [0.0, 0.0, 1.0], fov);
        let tot = check_grid_view(&g, &mesh, &reference, cam, 32, Cross::Generic).unwrap();
        assert!(tot.hit > 500, "{tot:?}");
    }
}

// ----------------------------------- (g) faces crossing the eye plane

#[test]
fn faces_crossing_the_eye_plane() {
    // (g) A wide perspective eye just outside (or on) a face of the grid's
    // box, looking nearly along it: boundary faces straddle the eye plane.
    // Also orthographic views whose eye plane cuts the mesh.
    let strategy = (
        grid_case(2, true, 0..=3),
        (
            0usize..3,
            any::<bool>(),
            0usize..6,
            0usize..3,
            any::<bool>(),
        ),
        any::<u64>(),
    );
    run_prop(
        "eye plane",
        64,
        strategy,
        |(case, (axis, upper, gap, tilt, ortho_cut), seed)| {
            let g = case.grid();
            let mesh = case.mesh(&g);
            let reference = Reference::new(&mesh);
            let mut rng = Rng(seed);
            let diag = g.diag();
            let w = 24;
            let cam = if ortho_cut && gap == 5 {
                // Orthographic, eye plane through the middle of the mesh.
                let (lo, hi) = g.bounds();
                let c = (lo + hi) * 0.5;
                let dir = rng.unit();
                ortho(c.to_array(), (c + dir).to_array(), up_for(dir), 1.2 * diag)
            } else {
                let n = (g.dims[axis] - 1) as f64 * g.spacing[axis];
                let mut q = g.origin;
                let mut qa = [q.x, q.y, q.z];
                for (b, x) in qa.iter_mut().enumerate() {
                    if b != axis {
                        let m = (g.dims[b] - 1) as f64 * g.spacing[b];
                        *x += rng.range(0.0, m);
                    }
                }
                // On the face, or within ~1e-9 of the diagonal in front of
                // it, is `eye_on_or_just_outside_a_boundary_face`, a known
                // failure; negative gaps are inside.
                let gaps = [-1e-12, -1e-6, 1e-6, 1e-4, 1e-2, 0.05];
                let out = if upper { 1.0 } else { -1.0 };
                qa[axis] = g.origin[axis] + if upper { n } else { 0.0 } + out * gaps[gap] * diag;
                q = V3::from_array(qa);
                // A tangent direction with a small inward, zero or outward tilt.
                let mut t = rng.unit();
                let mut ta = t.to_array();
                ta[axis] = 0.0;
                t = V3::from_array(ta).unit();
                let tilts = [0.0, 0.02, -0.02];
                let mut da = t.to_array();
                da[axis] = -out * tilts[tilt];
                let dq = V3::from_array(da);
                let eye = g.to_world(q);
                let dir = (g.to_world(q + dq) - eye).unit();
                let fov = rng.range(100.0, 170.0);
                persp(eye.to_array(), (eye + dir).to_array(), up_for(dir), fov)
            };
            check_grid_view(&g, &mesh, &reference, cam, w, Cross::Generic)?;
            Ok(())
        },
    );
}

/// The grid of 5 x 3 x 2 cells of 0.25 from the origin (or the part
/// `keep` keeps) that the eye-inside cases stand in.
fn quarter_grid(keep: Keep) -> Grid {
    Grid::new(
        [6, 4, 3],
        V3::ZERO,
        V3::new(0.25, 0.25, 0.25),
        [0.0; 3],
        keep,
    )
}

/// Thickness of every pixel of a perspective view from `eye` inside the
/// unit-spaced grid `g`, against the analytic distance to the boundary.
fn eye_inside_case(g: &Grid, eye: [f64; 3], target: [f64; 3]) {
    let mesh = g.mesh(|p| p.x + p.y);
    let reference = Reference::new(&mesh);
    let cam = persp(eye, target, [0.0, 0.0, 1.0], 120.0);
    let tot = check_grid_view(g, &mesh, &reference, cam, 16, Cross::Generic)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(tot.hit, 256);
}

#[test]
fn eye_exactly_on_an_interior_vertex() {
    // Grid 5 x 3 x 2 cells of 0.25, eye on the grid point (1, 2, 1).
    // Every ray starts inside the mesh, so every ray must hit. (Regression:
    // the renderer once returned thickness 0 everywhere here, because every
    // edge through the eye has a zero Plücker product; it now moves the eye
    // off the mesh's edges and vertices by 1e-9 of the diagonal.)
    let g = quarter_grid(Keep::All);
    eye_inside_case(&g, [0.25, 0.5, 0.25], [1.25, 0.55, 0.25]);
}

#[test]
fn eye_exactly_on_an_interior_edge() {
    // (1) The eye at the centre of the quad face z = 0.25 of cell (0, 2, 0):
    // the midpoint of the quad's diagonal, an edge of six tetrahedra. Its
    // end points are exactly opposite about the eye, so the edge's Plücker
    // coordinates are exactly zero.
    let g = quarter_grid(Keep::All);
    eye_inside_case(&g, [0.125, 0.625, 0.25], [1.125, 0.675, 0.25]);
    // (2) The eye on the grid line x = y = 0.25 (an edge along z) looking
    // horizontally: the edge's camera coordinates are (0, Y, 0), so again
    // exactly zero.
    eye_inside_case(&g, [0.25, 0.25, 0.1], [-0.45, 0.95, 0.1]);
}

#[test]
fn eye_on_or_just_outside_a_boundary_face() {
    // One cell [0, 0.125]^3; the eye at x = -gap on (or just outside) the
    // face x = 0, looking along the face (f.x = 0) or tilted into it by 0.02,
    // field of view 117 degrees. Every ray with d.x > 0 enters the cell
    // within ~gap of the eye and has the analytic chord. (Regression: the
    // renderer once gave thickness 0 to some of them, for gap 0 and every gap
    // up to the eye-plane clip depth, 1e-9 of the diagonal.)
    let g = Grid::new(
        [2, 2, 2],
        V3::ZERO,
        V3::new(0.125, 0.125, 0.125),
        [0.0; 3],
        Keep::All,
    );
    let mesh = g.mesh(|p| p.x + p.y);
    let reference = Reference::new(&mesh);
    let diag = g.diag();
    let mut failures = Vec::new();
    for gap in [0.0, 1e-12, 1e-10, 1e-9] {
        for tilt in [0.0, 0.02] {
            let eye = [-gap * diag, 0.11041385102670533, 0.053940999631063746];
            let target = [eye[0] + tilt, -0.6580741593928291, 0.6938051866593937];
            let cam = persp(eye, target, [0.0, 0.0, 1.0], 117.1982264188092);
            match check_grid_view(&g, &mesh, &reference, cam, 24, Cross::No) {
                Err(e) => failures.push(format!("gap {gap:e} diag, tilt {tilt}: {e}")),
                Ok(tot) => assert!(tot.hit > 0, "gap {gap:e}, tilt {tilt}: no ray hit"),
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn eye_on_an_interior_face_and_near_a_vertex() {
    // Controls for the two cases above: on a face (not on an edge), and
    // 1e-12 off the vertex.
    let g = quarter_grid(Keep::All);
    eye_inside_case(&g, [0.125, 0.3, 0.25], [1.125, 0.35, 0.25]);
    eye_inside_case(
        &g,
        [0.25 + 1e-12, 0.5 - 1e-12, 0.25 + 1e-12],
        [1.25, 0.55, 0.25],
    );
}

#[test]
fn ray_in_the_plane_of_an_interior_face() {
    // A U of 2 x 4 x 3 cells of 0.375 x 0.5 x 0.125; the eye lies in the
    // plane of the interior face {(0.75, 1, 0.25), (0.375, 1, 0.375),
    // (0.75, 1.5, 0.375)} (between the centre and a corner tetrahedron of
    // cell (1, 2, 2)), so pixel (24, 7)'s ray runs inside that face, from the
    // diagonal of the boundary quad x = 0.75 to the diagonal of the top quad.
    // All three sides of the face are within the error bound. (Regression:
    // the crossing depth once fell back to the face's centroid, beyond the
    // ray's exit, so the first cell got 0.303 instead of the analytic 0.182;
    // the walk now takes the entry depth for such in-plane crossings.)
    let g = Grid::new(
        [3, 5, 4],
        V3::ZERO,
        V3::new(0.375, 0.5, 0.125),
        [0.0; 3],
        Keep::U,
    );
    let mesh = g.mesh(|p| 0.3 * p.x - 0.2 * p.y + 0.7 * p.z + 0.1);
    let reference = Reference::new(&mesh);
    let cam = persp(
        [3.0, 3.5, 0.125],
        [0.375, 0.0, 0.125],
        [0.0, 0.0, 1.0],
        22.284042062238157,
    );
    let w = 25;
    let view = SpecView::new(&cam, w, w);
    let (o, d) = view.ray(24, 7);
    assert!(!reference
        .boundary
        .near_silhouette(o, d, view.eye_point(), reference.margin()));
    let want = g.chord(o, d);
    assert!((want - 0.18206806716174828).abs() < 1e-12);
    assert!((reference.mesh.trace(o, d).thickness - want).abs() < 1e-12);
    let tot = check_grid_view(&g, &mesh, &reference, cam, w, Cross::Generic)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(tot.hit > 0);
}

#[test]
fn eye_in_the_plane_of_interior_faces() {
    // The property behind `ray_in_the_plane_of_an_interior_face`: the eye
    // and the target in the plane of a random face of a random cell, so the
    // centre pixel's ray (odd image) runs inside that plane.
    let strategy = (grid_case(2, true, 0..=3), any::<u64>());
    run_prop("eye in face planes", 64, strategy, |(case, seed)| {
        let g = case.grid();
        let mesh = case.mesh(&g);
        let reference = Reference::new(&mesh);
        let mut rng = Rng(seed);
        let t = mesh.tets()[rng.below(mesh.tet_count() as u32) as usize];
        let k = rng.below(4) as usize;
        let p: Vec<V3> = (0..4)
            .filter(|&m| m != k)
            .map(|m| {
                let q = mesh.positions()[t[m].0 as usize];
                V3::from_f32(q.x, q.y, q.z)
            })
            .collect();
        let c = (p[0] + p[1] + p[2]) / 3.0;
        let n = (p[1] - p[0]).cross(p[2] - p[0]).unit();
        let a = rng.unit();
        let u = (a - n * a.dot(n)).unit();
        let eye = c + u * (2.0 * g.diag());
        let fov = rng.range(20.0, 60.0);
        let cam = persp(eye.to_array(), c.to_array(), up_for(-u), fov);
        check_grid_view(&g, &mesh, &reference, cam, 25, Cross::No)?;
        Ok(())
    });
}
