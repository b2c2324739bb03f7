//! Synthetic grids (`tetcast_tests::grid`) seen along axes (rays through
//! vertices, along edges and in faces), obliquely and in perspective:
//! thickness against the analytic chord, crossings against the reference.

use crate::render::*;
use proptest::prelude::*;
use tetcast_core::render::camera::Camera;
use tetcast_tests::camera::{ortho, persp, up_for, SpecView};
use tetcast_tests::grid::Grid;
use tetcast_tests::{Reference, Rng, V3};

/// An orthographic view along `±axis` whose pixel centres are the lattice
/// of pitch `P` through the grid's points: every coordinate of every ray is
/// exact, and rays run along grid lines, through vertices and in face planes.
fn axis_camera(g: &Grid, axis: usize, positive: bool, w: u32) -> Camera {
    let (lo, hi) = g.bounds();
    let c = (lo + hi) * 0.5;
    let snap = |x: f64| (x / P).round() * P + P / 2.0;
    let mut eye = [snap(c.x), snap(c.y), snap(c.z)];
    let mut dir = [0.0; 3];
    dir[axis] = if positive { 1.0 } else { -1.0 };
    eye[axis] = if positive {
        lo[axis] - 1.0
    } else {
        hi[axis] + 1.0
    };
    let target = [eye[0] + dir[0], eye[1] + dir[1], eye[2] + dir[2]];
    let up = if axis == 2 {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    ortho(eye, target, up, w as f64 * P)
}

#[test]
fn axis_views_through_vertices_edges_and_faces() {
    // (b) Exact axis-aligned views of random (sheared, non-convex) grids.
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let hits = AtomicUsize::new(0);
    let generic = AtomicUsize::new(0);
    let strategy = (grid_case(2, true, 0..=3), 0usize..3, any::<bool>());
    run_prop("axis views", 96, strategy, |(case, axis, positive)| {
        let g = case.grid();
        let mesh = case.mesh(&g);
        let reference = Reference::new(&mesh);
        let w = 32;
        let cam = axis_camera(&g, axis, positive, w);
        let tot = check_grid_view(&g, &mesh, &reference, cam, w, Cross::Perturbed)?;
        hits.fetch_add(tot.hit, Relaxed);
        // The count derived by hand: a line along an axis, off every face
        // plane of the split and every quad diagonal, crosses exactly three
        // tetrahedra per cell (one corner, the centre, the opposite corner).
        if case.keep == 0 && case.shear == [0; 3] {
            let view = SpecView::new(&cam, w, w);
            let diag = reference.mesh.diag();
            let ncells = g.dims[axis] - 1;
            let (b1, b2) = ((axis + 1) % 3, (axis + 2) % 3);
            for (i, j) in all_pixels(w, w) {
                let (o, _) = view.ray(i, j);
                // In units of the pixel pitch, exact integers.
                let k1 = ((o[b1] - g.origin[b1]) / P) as i64;
                let k2 = ((o[b2] - g.origin[b2]) / P) as i64;
                let (m1, m2) = (case.mult[b1] as i64, case.mult[b2] as i64);
                let inside = k1 > 0
                    && k2 > 0
                    && k1 < m1 * (g.dims[b1] as i64 - 1)
                    && k2 < m2 * (g.dims[b2] as i64 - 1);
                // Fractions u = r1 / m1, v = r2 / m2 within the cell.
                let (r1, r2) = (k1.rem_euclid(m1), k2.rem_euclid(m2));
                let general =
                    r1 != 0 && r2 != 0 && r1 * m2 != r2 * m1 && r1 * m2 + r2 * m1 != m1 * m2;
                if inside && general {
                    let got = reference.perturbed_crossings(&view, i, j, 1e-7 * diag);
                    if got != (3 * ncells, 3 * ncells) {
                        return Err(format!(
                            "reference: {got:?} crossings at ({i},{j}), derived {}",
                            3 * ncells
                        ));
                    }
                    generic.fetch_add(1, Relaxed);
                }
            }
        }
        Ok(())
    });
    assert!(
        hits.load(Relaxed) > 2000,
        "too few hitting pixels compared: {}",
        hits.load(Relaxed)
    );
    assert!(
        generic.load(Relaxed) > 50,
        "too few generic pixels: {}",
        generic.load(Relaxed)
    );
}

#[test]
fn oblique_and_diagonal_views() {
    // (b) Random, diagonal and nearly axis-aligned views, orthographic and
    // perspective, of sheared and non-convex grids.
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let hits = AtomicUsize::new(0);
    let strategy = (
        grid_case(2, true, 0..=3),
        0u8..4,
        any::<u64>(),
        any::<bool>(),
    );
    run_prop(
        "oblique views",
        96,
        strategy,
        |(case, kind, seed, perspective)| {
            let g = case.grid();
            let mesh = case.mesh(&g);
            let reference = Reference::new(&mesh);
            let mut rng = Rng(seed);
            let dir = view_dir(kind, &mut rng);
            let (lo, hi) = g.bounds();
            let diag = g.diag();
            let cam = camera_around((lo + hi) * 0.5, -dir, 2.0 * diag, 0.5 * diag, perspective);
            let tot = check_grid_view(&g, &mesh, &reference, cam, 24, Cross::Generic)?;
            hits.fetch_add(tot.hit, Relaxed);
            Ok(())
        },
    );
    assert!(
        hits.load(Relaxed) > 2000,
        "too few hitting pixels compared: {}",
        hits.load(Relaxed)
    );
}

#[test]
fn perspective_rays_through_vertices() {
    // (b) The eye on a lattice line of the grid (an axis, a face diagonal or
    // a body diagonal through a vertex): the centre ray of an odd-sized image
    // runs through a row of vertices, and with a 90 degree field of view the
    // pixel rays pass within rounding of many more.
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let hits = AtomicUsize::new(0);
    let strategy = (
        grid_case(2, false, 0..=2),
        prop::array::uniform3(-1i32..=1),
        any::<u64>(),
        any::<bool>(),
    );
    run_prop(
        "perspective through vertices",
        64,
        strategy,
        |(case, step, seed, wide)| {
            let step = if step == [0; 3] { [0, 0, 1] } else { step };
            let g = case.grid();
            let mesh = case.mesh(&g);
            let reference = Reference::new(&mesh);
            let mut rng = Rng(seed);
            let v = [0, 1, 2].map(|a| rng.below(g.dims[a] as u32) as usize);
            let vp = g.point(v[0], v[1], v[2]);
            let dstep = V3::new(
                step[0] as f64 * g.spacing.x,
                step[1] as f64 * g.spacing.y,
                step[2] as f64 * g.spacing.z,
            );
            let n = 2 + g.dims.iter().max().unwrap();
            let eye = vp - dstep * n as f64;
            let fov = if wide { 90.0 } else { rng.range(20.0, 120.0) };
            let cam = persp(eye.to_array(), vp.to_array(), up_for(dstep), fov);
            let w = 25;
            let tot = check_grid_view(&g, &mesh, &reference, cam, w, Cross::Generic)?;
            hits.fetch_add(tot.hit, Relaxed);
            // The centre ray's chord, when it is not a silhouette: checked above
            // with every other pixel; make sure it went through the grid.
            let view = SpecView::new(&cam, w, w);
            let (o, d) = view.ray(w / 2, w / 2);
            if (o + d * (vp - o).len() - vp).len() > 1e-9 * g.diag() {
                return Err("the centre ray does not pass through the vertex".into());
            }
            Ok(())
        },
    );
    assert!(
        hits.load(Relaxed) > 1000,
        "too few hitting pixels compared: {}",
        hits.load(Relaxed)
    );
}
