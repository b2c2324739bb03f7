//! The walk's own cases, whole frames on small meshes: media too thick
//! for the integral's naive form, a ray that only touches the mesh at its
//! origin, and the walk's two compilations (`cpu::Isa`) frame for frame.

use super::camera::{Camera, Projection};
use super::tests::{bits, ea_scene, grid, persp, scene};
use super::tf::TransferFunction;
use super::*;
use crate::{Field, Mesh, MeshParts};
use glam::Vec3;

fn renderer_for(m: &Mesh, w: u32, h: u32) -> Renderer {
    let opts = RenderOptions {
        max_width: w,
        max_height: h,
        ..Default::default()
    };
    Renderer::new(m, opts).unwrap()
}

fn ortho_down(height: f64) -> Camera {
    Camera {
        eye: [0.5, 0.5, 3.0],
        target: [0.5, 0.5, 0.0],
        up: [0.0, 1.0, 0.0],
        projection: Projection::Orthographic { height },
    }
}

#[test]
fn thick_media_are_finite_and_show_the_colour_where_rays_enter() {
    // A spec-legal transfer function with extinction 1e7 per unit: every
    // ray that meets the unit cube is opaque within 1e-5 of its entry, so
    // (C, A) is the colour at the entry point and 1, to far better than the
    // spec's 2e-3. Looking down -z, a ray at (x, y) enters at z = 1, where
    // s = x + 2y; the colour ramps from red at s = 0 to blue at s = 3.
    let m = grid(4);
    let (w, h) = (31, 31);
    let mut r = renderer_for(&m, w, h);
    for tau in [1e7, 1e12, 1e300] {
        let tf =
            TransferFunction::from_points(&[[0.0, 1.0, 0.0, 0.0, tau], [3.0, 0.0, 0.0, 1.0, tau]])
                .unwrap();
        let cam = ortho_down(1.6);
        let sc = Scene {
            camera: cam,
            tf: tf.clone(),
            ..ea_scene(cam)
        };
        let st = r.render(&sc, w, h).unwrap();
        assert_eq!(st.walk_failures, 0);
        let mut inside = 0;
        for j in 0..h {
            for i in 0..w {
                let px = r.pixel(i, j);
                assert!(px.iter().all(|v| v.is_finite()), "{tau}: {px:?}");
                let (x, y) = r.view_ray_xy(&cam, w, h, i, j);
                let margin = 1e-6;
                if x > margin && x < 1.0 - margin && y > margin && y < 1.0 - margin {
                    let u = (x + 2.0 * y) / 3.0;
                    let want = [1.0 - u, 0.0, u, 1.0];
                    for (g, w) in px.iter().zip(want) {
                        assert!(
                            (*g as f64 - w).abs() < 2e-3,
                            "{tau} ({i},{j}): {px:?} vs {want:?}"
                        );
                    }
                    inside += 1;
                }
            }
        }
        assert!(inside > 300, "{inside}");
        // A perspective view through the cube's edges and corners: finite.
        let sc = Scene {
            camera: persp(),
            ..sc
        };
        r.render(&sc, w, h).unwrap();
        for j in 0..h {
            for i in 0..w {
                assert!(r.pixel(i, j).iter().all(|v| v.is_finite()));
            }
        }
    }
}

fn one_tet() -> Mesh {
    let positions = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
    ];
    Mesh::new(MeshParts {
        tets: vec![[0, 1, 2, 3].map(crate::ids::VertId)],
        fields: vec![Field::new("s", vec![0.0, 1.0, 2.0, 3.0])],
        positions,
        warnings: vec![],
    })
    .unwrap()
}

#[test]
fn a_ray_that_only_touches_the_mesh_at_its_origin_is_no_hit() {
    // The eye on a vertex of a one-tetrahedron mesh: looking away, no ray
    // meets the mesh beyond its origin, so nothing is hit and every
    // thickness is 0; looking in, the centre ray runs along (1, 1, 1) to
    // the opposite face x + y + z = 1, a chord of 1 / sqrt(3).
    let m = one_tet();
    let (w, h) = (15, 15);
    let mut r = renderer_for(&m, w, h);
    let cam = |target: [f64; 3]| Camera {
        eye: [0.0, 0.0, 0.0],
        target,
        up: [0.0, 0.0, 1.0],
        projection: Projection::Perspective { fov_y_deg: 40.0 },
    };
    for target in [[-1.0, -1.0, -1.0], [-1.0, -2.0, -0.5], [1.0, -2.0, -1.0]] {
        let st = r
            .render(&scene(cam(target), Quantity::Thickness), w, h)
            .unwrap();
        assert_eq!(st.rays_hit, 0, "looking at {target:?}");
        assert_eq!(st.walk_failures, 0);
        for j in 0..h {
            for i in 0..w {
                assert_eq!(r.pixel(i, j)[0], 0.0, "({i},{j}) looking at {target:?}");
            }
        }
    }
    let st = r
        .render(&scene(cam([1.0, 1.0, 1.0]), Quantity::Thickness), w, h)
        .unwrap();
    assert_eq!(st.walk_failures, 0);
    assert!(st.rays_hit > 0);
    let t = r.pixel(w / 2, h / 2)[0] as f64;
    let want = 1.0 / 3f64.sqrt();
    assert!((t - want).abs() < 1e-5 * want, "{t} vs {want}");
}

/// The walk compiled for AVX2 and for the baseline (`cpu::Isa`) makes the
/// same frames bit for bit: every optics and quantity, both projections
/// (the orthographic one axis-aligned, its rays through the grid's
/// vertices and edges, where the exact predicate decides), eager and lazy
/// vertices, and an eye inside the mesh.
#[test]
fn frames_are_the_same_bit_for_bit_on_either_instruction_set() {
    let detected = cpu::Isa::detect();
    if detected == cpu::Isa::Baseline {
        eprintln!("skipped: this CPU has no AVX2");
        return;
    }
    let (w, h) = (53, 41);
    let m = grid(4);
    let inside = Camera {
        eye: [0.45, 0.55, 0.5],
        target: [1.0, 0.2, 0.9],
        ..persp()
    };
    let mut scenes = Vec::new();
    for camera in [persp(), ortho_down(1.3), inside] {
        for optics in [
            OpticsKind::EmissionAbsorption,
            OpticsKind::Absorption,
            OpticsKind::Emission,
            OpticsKind::MaxIntensity,
        ] {
            scenes.push(Scene {
                optics,
                ..ea_scene(camera)
            });
        }
        for q in [Quantity::Thickness, Quantity::Crossings] {
            scenes.push(scene(camera, q));
        }
    }
    for lazy in [false, true] {
        let frames = |isa| {
            let opts = RenderOptions {
                max_width: w,
                max_height: h,
                lazy,
                ..Default::default()
            };
            let mut r = Renderer::new(&m, opts).unwrap();
            r.isa = isa;
            let mut out = Vec::new();
            for sc in &scenes {
                r.render(sc, w, h).unwrap();
                out.push(bits(&r));
            }
            out
        };
        let (base, wide) = (frames(cpu::Isa::Baseline), frames(detected));
        for (k, (a, b)) in base.iter().zip(&wide).enumerate() {
            assert!(a == b, "scene {k}, lazy {lazy}");
        }
    }
}
