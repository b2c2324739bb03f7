//! The optics against closed forms on the unit cube with a linear field:
//! constant media, linear extinction, piecewise-linear transfer functions
//! by quadrature, and the opacity unit distance of the spec.

use crate::render::*;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Quantity, Renderer};
use tetcast_core::Mesh;
use tetcast_tests::camera::{ortho, SpecView};
use tetcast_tests::grid::{Grid, Keep};
use tetcast_tests::reference::{integrate, linear_segments};
use tetcast_tests::{RefOptics, RefTf, Reference, Rng, Tally, V3};

// ------------------------------------------------- (c) analytic optics

/// The unit cube `[0, 1]^3` (4 cells a side) or a U cut from it, with the
/// linear field `s = 0.5 x - 0.25 y + z + 0.125` (exact at the vertices, so
/// the interpolated field is exactly linear).
fn cube(keep: Keep) -> (Grid, Mesh) {
    let g = Grid::new(
        [5, 5, 5],
        V3::ZERO,
        V3::new(0.25, 0.25, 0.25),
        [0.0; 3],
        keep,
    );
    let m = g.mesh(linear_field);
    (g, m)
}

fn linear_field(p: V3) -> f64 {
    0.5 * p.x - 0.25 * p.y + p.z + 0.125
}

const GRAD: V3 = V3::new(0.5, -0.25, 1.0);

fn cube_cameras() -> Vec<Camera> {
    let c = V3::new(0.5, 0.5, 0.5);
    vec![
        // Exactly along -z: chords are the cube's height.
        ortho(
            [0.5 + P / 2.0, 0.5 + P / 2.0, 3.0],
            [0.5 + P / 2.0, 0.5 + P / 2.0, 0.0],
            [0.0, 1.0, 0.0],
            32.0 * P / 2.0,
        ),
        camera_around(c, V3::new(1.0, 0.8, 0.6), 3.0, 0.9, true),
        camera_around(c, V3::new(-0.4, 0.3, -1.0), 2.5, 0.9, false),
        camera_around(c, V3::new(0.2, -1.0, 0.5), 1.6, 0.9, true),
    ]
}

/// The expected raw pixel of a ray `(origin, direction)` from its
/// intervals inside the mesh.
type Expected<'a> = dyn Fn(&[(f64, f64)], V3, V3) -> [f64; 4] + 'a;

/// Render `scene`'s colour over the cube and compare every non-silhouette
/// pixel with `want(ray intervals, ray)`.
fn check_analytic(
    label: &str,
    g: &Grid,
    mesh: &Mesh,
    tf: &TransferFunction,
    optics: OpticsKind,
    want: &Expected<'_>,
) -> usize {
    let reference = Reference::new(mesh);
    let w = 32;
    let mut r = Renderer::new(mesh, opts(w, w)).unwrap();
    let mut nonzero = 0;
    for (n, cam) in cube_cameras().into_iter().enumerate() {
        let view = SpecView::new(&cam, w, w);
        render(
            &mut r,
            &scene(cam, tf, optics, Quantity::Color),
            w,
            w,
            label,
        );
        let mut t = Tally::new(format!("{label} {optics:?} camera {n}"));
        for (i, j) in all_pixels(w, w) {
            let (o, d) = view.ray(i, j);
            if reference
                .boundary
                .near_silhouette(o, d, view.eye_point(), reference.margin())
            {
                t.exclude(tetcast_tests::Excluded::Silhouette);
                continue;
            }
            let iv = g.intervals(o, d);
            let v = want(&iv, o, d);
            nonzero += (v.iter().any(|&x| x > 1e-3)) as usize;
            t.color((i, j), r.pixel(i, j), v);
        }
        t.finish();
    }
    nonzero
}

#[test]
fn constant_medium_closed_form() {
    // (c) Constant colour c and extinction tau: C = c (1 - exp(-tau L)),
    // A = 1 - exp(-tau L), with L the analytic chord; absorption only gives
    // A alone, emission only C = c tau L.
    for keep in [Keep::All, Keep::U] {
        let (g, m) = cube(keep);
        for &(c, tau) in &[
            ([0.2, 0.6, 1.0], 0.7),
            ([1.0, 0.5, 0.0], 4.0),
            ([0.3, 0.3, 0.9], 25.0),
        ] {
            let tf = TransferFunction::from_points(&[[0.0, c[0], c[1], c[2], tau]]).unwrap();
            let len = |iv: &[(f64, f64)]| iv.iter().map(|(a, b)| b - a).sum::<f64>();
            let ea = |iv: &[(f64, f64)], _: V3, _: V3| {
                let a = 1.0 - (-tau * len(iv)).exp();
                [c[0] * a, c[1] * a, c[2] * a, a]
            };
            let n = check_analytic("constant", &g, &m, &tf, OpticsKind::EmissionAbsorption, &ea);
            assert!(n > 1000, "{n}");
            let ab =
                |iv: &[(f64, f64)], _: V3, _: V3| [0.0, 0.0, 0.0, 1.0 - (-tau * len(iv)).exp()];
            check_analytic("constant", &g, &m, &tf, OpticsKind::Absorption, &ab);
            let em = |iv: &[(f64, f64)], _: V3, _: V3| {
                let l = len(iv);
                [c[0] * tau * l, c[1] * tau * l, c[2] * tau * l, 0.0]
            };
            check_analytic("constant", &g, &m, &tf, OpticsKind::Emission, &em);
        }
        // Spec-legal extinctions so large that every ray is opaque within a
        // hair of its entry (issue 15, class 5): finite, and the closed form.
        for tau in [1e7, 1e12] {
            let c = [0.3, 0.3, 0.9];
            let tf = TransferFunction::from_points(&[[0.0, c[0], c[1], c[2], tau]]).unwrap();
            let ea = |iv: &[(f64, f64)], _: V3, _: V3| {
                let a = 1.0 - (-tau * iv.iter().map(|(a, b)| b - a).sum::<f64>()).exp();
                [c[0] * a, c[1] * a, c[2] * a, a]
            };
            let n = check_analytic("opaque", &g, &m, &tf, OpticsKind::EmissionAbsorption, &ea);
            assert!(n > 1000, "{n}");
        }
    }
}

#[test]
fn linear_extinction_closed_form() {
    // (c) A linear field and a linear extinction tau(s) = t0 + k s with a
    // constant colour: along a ray s(t) = s_o + g t, so tau is linear in t
    // and the optical depth of an interval is exact; C = c A, A = 1 - exp(-L).
    let (t0, k) = (0.5, 2.5);
    let c = [0.3, 0.6, 0.9];
    // s ranges over [-0.125, 1.625] in the cube, inside the two points, so
    // tau(s) = t0 + k s throughout.
    let tf = TransferFunction::from_points(&[
        [-0.2, c[0], c[1], c[2], t0 - 0.2 * k],
        [2.0, c[0], c[1], c[2], t0 + 2.0 * k],
    ])
    .unwrap();
    for keep in [Keep::All, Keep::U] {
        let (g, m) = cube(keep);
        let depth = |iv: &[(f64, f64)], o: V3, d: V3| {
            let (so, slope) = (linear_field(o), GRAD.dot(d));
            iv.iter()
                .map(|&(a, b)| {
                    // int_a^b t0 + k (so + slope t) dt
                    (t0 + k * so) * (b - a) + k * slope * (b * b - a * a) / 2.0
                })
                .sum::<f64>()
        };
        let ea = |iv: &[(f64, f64)], o: V3, d: V3| {
            let a = 1.0 - (-depth(iv, o, d)).exp();
            [c[0] * a, c[1] * a, c[2] * a, a]
        };
        let n = check_analytic(
            "linear tau",
            &g,
            &m,
            &tf,
            OpticsKind::EmissionAbsorption,
            &ea,
        );
        assert!(n > 1000);
        let ab = |iv: &[(f64, f64)], o: V3, d: V3| [0.0, 0.0, 0.0, 1.0 - (-depth(iv, o, d)).exp()];
        check_analytic("linear tau", &g, &m, &tf, OpticsKind::Absorption, &ab);
        let em = |iv: &[(f64, f64)], o: V3, d: V3| {
            let l = depth(iv, o, d);
            [c[0] * l, c[1] * l, c[2] * l, 0.0]
        };
        check_analytic("linear tau", &g, &m, &tf, OpticsKind::Emission, &em);
    }
}

#[test]
fn piecewise_linear_transfer_functions_by_quadrature() {
    // (c) A linear field and random transfer functions with several
    // breakpoints: the reference is the 1D integral along each ray (the
    // field is linear in space, so s(t) is known in closed form), by the
    // reference's quadrature; no mesh is involved on that side. MIP's answer
    // is the colour at the larger end value of the chord.
    let mut rng = Rng(11);
    for round in 0..3 {
        let keep = if round == 1 { Keep::U } else { Keep::All };
        let (g, m) = cube(keep);
        let mut s: Vec<f64> = (0..5).map(|_| rng.range(-0.3, 1.8)).collect();
        s.sort_by(f64::total_cmp);
        s.dedup();
        let pts: Vec<[f64; 5]> = s
            .iter()
            .map(|&s| [s, rng.f64(), rng.f64(), rng.f64(), rng.range(0.0, 6.0)])
            .collect();
        let tf = TransferFunction::from_points(&pts).unwrap();
        let rtf = RefTf::new(&pts);
        for (kind, rk) in optics_pairs() {
            let want = |iv: &[(f64, f64)], o: V3, d: V3| {
                integrate(&linear_segments(iv, linear_field(o), GRAD.dot(d)), &rtf, rk)
            };
            check_analytic("piecewise tf", &g, &m, &tf, kind, &want);
        }
    }
}

#[test]
fn opacity_unit_distance_follows_the_spec() {
    // (c) The JSON transfer function with "opacity_unit_distance": each
    // point's alpha becomes tau = -ln(1 - alpha) / d before interpolation.
    let d = 0.4;
    let json = r#"{"points": [[0.0, 1.0, 0.2, 0.1, 0.05], [0.8, 0.1, 0.9, 0.2, 0.6], [1.5, 0.2, 0.3, 1.0, 0.95]],
                   "opacity_unit_distance": 0.4}"#;
    let tf = TransferFunction::from_json(json).unwrap();
    let pts: Vec<[f64; 5]> = [
        [0.0, 1.0, 0.2, 0.1, 0.05],
        [0.8, 0.1, 0.9, 0.2, 0.6],
        [1.5, 0.2, 0.3, 1.0, 0.95],
    ]
    .iter()
    .map(|p| [p[0], p[1], p[2], p[3], -(1.0f64 - p[4]).ln() / d])
    .collect();
    let rtf = RefTf::new(&pts);
    let (g, m) = cube(Keep::All);
    let want = |iv: &[(f64, f64)], o: V3, dir: V3| {
        integrate(
            &linear_segments(iv, linear_field(o), GRAD.dot(dir)),
            &rtf,
            RefOptics::EmissionAbsorption,
        )
    };
    let n = check_analytic(
        "opacity unit distance",
        &g,
        &m,
        &tf,
        OpticsKind::EmissionAbsorption,
        &want,
    );
    assert!(n > 1000);
}
