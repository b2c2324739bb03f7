//! The walk's own cases, whole frames on small meshes: media too thick
//! for the integral's naive form, a ray that only touches the mesh at its
//! origin, the walk's two compilations (`cpu::Isa`) frame for frame, and
//! each ray traced beside the others of its tile against the ray alone.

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

/// Two unit grids side by side with a gap between them along x, so that a
/// ray along x leaves the mesh and enters it again.
fn two_blocks(n: usize) -> Mesh {
    let a = grid(n);
    let shift = Vec3::new(1.5, 0.0, 0.0);
    let nv = a.vertex_count() as u32;
    let positions: Vec<Vec3> = a
        .positions()
        .iter()
        .copied()
        .chain(a.positions().iter().map(|&p| p + shift))
        .collect();
    let tets = a
        .tets()
        .iter()
        .copied()
        .chain(a.tets().iter().map(|t| t.map(|v| crate::VertId(v.0 + nv))))
        .collect();
    let s = positions.iter().map(|p| p.x + 2.0 * p.y - p.z).collect();
    Mesh::new(MeshParts {
        positions,
        tets,
        fields: vec![Field::new("s", s)],
        warnings: vec![],
    })
    .unwrap()
}

/// What one frame of [`a_ray_traced_beside_others_is_the_ray_traced_alone`]
/// counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Counts {
    segments: u64,
    reentries: u64,
    hit: u64,
    failures: u64,
}

impl Counts {
    fn of(st: &FrameStats) -> Counts {
        Counts {
            segments: st.segments,
            reentries: st.reentries,
            hit: st.rays_hit,
            failures: st.walk_failures,
        }
    }

    fn add(&mut self, o: Counts) {
        self.segments += o.segments;
        self.reentries += o.reentries;
        self.hit += o.hit;
        self.failures += o.failures;
    }
}

#[test]
fn a_ray_traced_beside_others_is_the_ray_traced_alone() {
    // A tile's pixels share its entry fragments, lists and scratch; each
    // ray must come out as it does alone (the only pixel of its frame),
    // value bits and counts. Cases: rays that leave and re-enter, an eye
    // inside the mesh (near starts, then re-entries), early termination,
    // failed walks (a tiny step limit), and rays along grid lines (the
    // exact sides) with lazy vertices.
    let m = two_blocks(3);
    let (w, h) = (25, 17);
    let tf = TransferFunction::from_points(&[
        [-1.0, 1.0, 0.0, 0.0, 0.5],
        [1.0, 0.0, 1.0, 0.0, 3.0],
        [3.0, 0.0, 0.0, 1.0, 0.2],
    ])
    .unwrap();
    let along_x = |eye: [f64; 3]| Camera {
        eye,
        target: [eye[0] + 1.0, eye[1], eye[2]],
        up: [0.0, 0.0, 1.0],
        projection: Projection::Perspective { fov_y_deg: 60.0 },
    };
    // A grid line of the mesh (its f32 coordinate), which the centre
    // pixel's ray runs along.
    let third = f64::from(1.0f32 / 3.0);
    let outside = along_x([-1.0, 0.5, 0.5]);
    let cases = [
        ("re-entries", outside, None, false, 1 << 20),
        (
            "eye inside",
            along_x([0.3, 0.45, 0.55]),
            None,
            false,
            1 << 20,
        ),
        ("early termination", outside, Some(0.6), true, 1 << 20),
        ("step limit", outside, None, false, 3),
        (
            "grid lines",
            along_x([-1.0, third, third]),
            None,
            true,
            1 << 20,
        ),
    ];
    let mut frames = Vec::new();
    for (name, cam, eps, lazy, step_limit) in cases {
        let sc = Scene {
            camera: cam,
            tf: tf.clone(),
            eps,
            ..ea_scene(cam)
        };
        let opts = RenderOptions {
            max_width: w,
            max_height: h,
            lazy,
            step_limit,
            ..Default::default()
        };
        let mut r = Renderer::new(&m, opts).unwrap();
        r.mask_mut(w, h).fill(1);
        let all = r.render_mode(&sc, w, h, Mode::Masked).unwrap();
        let whole: Vec<[u32; 4]> = (0..h)
            .flat_map(|j| (0..w).map(move |i| (i, j)))
            .map(|(i, j)| r.samples_at(i, j).map(f32::to_bits))
            .collect();
        let mut alone = Counts::default();
        for j in 0..h {
            for i in 0..w {
                let mask = r.mask_mut(w, h);
                mask.fill(0);
                mask[(j * w + i) as usize] = 1;
                // The frame must write the pixel, not leave the last one's.
                r.sample_store.set(i, j, [f32::NAN; 4]);
                let one = r.render_mode(&sc, w, h, Mode::Masked).unwrap();
                assert_eq!(one.rays_traced, 1);
                let got = r.samples_at(i, j).map(f32::to_bits);
                assert_eq!(got, whole[(j * w + i) as usize], "{name}: ({i}, {j})");
                alone.add(Counts::of(&one));
            }
        }
        let all = Counts::of(&all);
        assert_eq!(alone, all, "{name}");
        assert!(all.hit > 0, "{name}");
        frames.push(all);
    }
    let [re, inside, early, limit, lines] = frames[..] else {
        panic!("five cases");
    };
    assert!(
        re.reentries > 0,
        "some rays leave the mesh and enter it again"
    );
    assert!(
        inside.reentries > 0 && inside.hit > 0,
        "rays that start in the eye's cell leave it and enter the other block"
    );
    assert!(early.segments < re.segments, "early termination stops rays");
    assert!(limit.failures > 0 && limit.segments < re.segments);
    assert_eq!(
        (re.failures, inside.failures, early.failures, lines.failures),
        (0, 0, 0, 0)
    );
}
