//! The truths the render tests use, checked first: the spec camera's
//! rays, and the reference integrator and tracer against closed forms and
//! analytic chords.

use tetcast_tests::camera::{ortho, persp, up_for, SpecView};
use tetcast_tests::grid::{Grid, Keep};
use tetcast_tests::reference::{integrate, linear_segments};
use tetcast_tests::{RefOptics, RefTf, Rng, V3};

// ------------------------------------------------------- the test support

#[test]
fn camera_rays_follow_the_spec() {
    // The renderer's View against the spec's formulas, re-derived here.
    let mut rng = Rng(7);
    for n in 0..200 {
        let eye = V3::new(
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
        );
        let dir = rng.unit();
        let target = eye + dir * rng.range(0.5, 3.0);
        let cam = if n % 2 == 0 {
            persp(
                eye.to_array(),
                target.to_array(),
                up_for(dir),
                rng.range(5.0, 170.0),
            )
        } else {
            ortho(
                eye.to_array(),
                target.to_array(),
                up_for(dir),
                rng.range(0.1, 10.0),
            )
        };
        let (w, h) = (1 + rng.below(100), 1 + rng.below(100));
        let spec = SpecView::new(&cam, w, h);
        let view = cam.view(w, h).unwrap();
        for _ in 0..10 {
            let (i, j) = (rng.below(w), rng.below(h));
            let (o, d) = spec.ray(i, j);
            let (vo, vd) = view.ray(i, j);
            let err = (o - V3::new(vo.x, vo.y, vo.z)).len() + (d - V3::new(vd.x, vd.y, vd.z)).len();
            assert!(
                err < 1e-12 * (1.0 + o.len()),
                "{cam:?} {w}x{h} pixel ({i},{j}): {err}"
            );
        }
    }
}

#[test]
fn reference_integrator_matches_closed_forms() {
    // The reference itself, against integrals done by hand.
    let c = [0.2, 0.5, 0.9];
    let tf = RefTf::new(&[[0.0, c[0], c[1], c[2], 1.7]]);
    let segs = linear_segments(&[(0.3, 0.8), (1.0, 2.1)], 0.0, 0.0);
    let l = 0.5 + 1.1;
    let v = integrate(&segs, &tf, RefOptics::EmissionAbsorption);
    let a = 1.0 - (-1.7f64 * l).exp();
    for ch in 0..3 {
        assert!((v[ch] - c[ch] * a).abs() < 1e-12);
    }
    assert!((v[3] - a).abs() < 1e-12);
    // tau = s on [0, 1], s = t over [0, 1]: depth 1/2, white emission.
    let tf = RefTf::new(&[[0.0, 1.0, 1.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0, 1.0]]);
    let segs = linear_segments(&[(0.0, 1.0)], 0.0, 1.0);
    let v = integrate(&segs, &tf, RefOptics::EmissionAbsorption);
    assert!((v[3] - (1.0 - (-0.5f64).exp())).abs() < 1e-12);
    assert!((v[0] - v[3]).abs() < 1e-12, "white emission gives C = A");
    // Colour ramp c = s, tau = 1: C = int_0^1 t e^-t dt = 1 - 2/e.
    let tf = RefTf::new(&[[0.0, 0.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0, 1.0]]);
    let v = integrate(&segs, &tf, RefOptics::EmissionAbsorption);
    assert!(
        (v[0] - (1.0 - 2.0 / std::f64::consts::E)).abs() < 1e-10,
        "{v:?}"
    );
    let v = integrate(&segs, &tf, RefOptics::Emission);
    assert!((v[0] - 0.5).abs() < 1e-12);
    // A kink inside a segment: tau = |s| from -1 to 1 over length 2: depth 1.
    let tf = RefTf::new(&[
        [-1.0, 1.0, 1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0, 1.0, 0.0],
        [1.0, 1.0, 1.0, 1.0, 1.0],
    ]);
    let segs = linear_segments(&[(0.0, 2.0)], -1.0, 1.0);
    let v = integrate(&segs, &tf, RefOptics::Absorption);
    assert!((v[3] - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
}

#[test]
fn reference_tracer_matches_analytic_chords() {
    // Brute-force clipping of a sheared, non-convex grid against the
    // analytic union of its cells.
    let g = Grid::new(
        [4, 5, 3],
        V3::new(-0.5, -0.25, 0.0),
        V3::new(0.5, 0.375, 0.25),
        [0.25, -0.5, 0.25],
        Keep::U,
    );
    let m = g.mesh(|p| p.x + p.y * p.z);
    let rm = tetcast_tests::RefMesh::from_mesh(&m);
    let mut rng = Rng(3);
    let (lo, hi) = g.bounds();
    let c = (lo + hi) * 0.5;
    let mut hits = 0;
    for _ in 0..500 {
        let o = c - rng.unit() * 3.0;
        let target = c + V3::new(
            rng.range(-0.8, 0.8),
            rng.range(-0.8, 0.8),
            rng.range(-0.8, 0.8),
        );
        let d = (target - o).unit();
        let tr = rm.trace(o, d);
        assert!(!tr.overlap);
        let want = g.chord(o, d);
        assert!(
            (tr.thickness - want).abs() < 1e-12,
            "{} vs {want}",
            tr.thickness
        );
        hits += (want > 0.0) as usize;
        // The scalar is continuous along the ray within each interval.
        for w in tr.segs.windows(2) {
            if (w[1].t0 - w[0].t1).abs() < 1e-12 {
                assert!((w[1].s0 - w[0].s1).abs() < 1e-9);
            }
        }
    }
    assert!(hits > 200);
}
