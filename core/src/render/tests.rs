//! Whole-frame tests of the renderer's modes on small grids: each mode
//! against the exact frame, bit for bit where the modes promise it.

use super::camera::{Camera, Projection};
use super::tf::TransferFunction;
use super::*;
use crate::{Field, Mesh, MeshParts};
use glam::Vec3;
use std::time::Instant;

pub(super) fn grid(n: usize) -> Mesh {
    let dims = [n + 1; 3];
    let mut positions = Vec::new();
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                positions.push(Vec3::new(i as f32, j as f32, k as f32) / n as f32);
            }
        }
    }
    let s = positions.iter().map(|p| p.x + 2.0 * p.y).collect();
    Mesh::new(MeshParts {
        positions,
        tets: crate::structured::split(dims),
        fields: vec![Field::new("s", s)],
        warnings: vec![],
    })
    .unwrap()
}

pub(super) fn scene(camera: Camera, q: Quantity) -> Scene {
    Scene {
        camera,
        tf: TransferFunction::from_points(&[[0.0, 1.0, 1.0, 1.0, 1.0]]).unwrap(),
        optics: OpticsKind::EmissionAbsorption,
        quantity: q,
        eps: None,
    }
}

#[test]
fn axis_aligned_thickness_is_exact() {
    let m = grid(4);
    let mut r = Renderer::new(
        &m,
        RenderOptions {
            max_width: 64,
            max_height: 64,
            ..Default::default()
        },
    )
    .unwrap();
    // Looking down -z at the unit cube, pixel centres on grid lines.
    let cam = Camera {
        eye: [0.5, 0.5, 3.0],
        target: [0.5, 0.5, 0.0],
        up: [0.0, 1.0, 0.0],
        projection: Projection::Orthographic { height: 2.0 },
    };
    let st = r.render(&scene(cam, Quantity::Thickness), 32, 32).unwrap();
    assert_eq!(st.walk_failures, 0);
    let mut inside = 0;
    for j in 0..32 {
        for i in 0..32 {
            let v = r.view_ray_xy(&cam, 32, 32, i, j);
            let t = r.pixel(i, j)[0] as f64;
            let expect = if (0.0..=1.0).contains(&v.0) && (0.0..=1.0).contains(&v.1) {
                1.0
            } else {
                0.0
            };
            // Edge pixels of the cube are silhouettes: either value.
            let on_edge = v.0 == 0.0 || v.0 == 1.0 || v.1 == 0.0 || v.1 == 1.0;
            if !on_edge {
                assert!(
                    (t - expect).abs() < 1e-6,
                    "pixel {i},{j} at {v:?}: {t} vs {expect}"
                );
                inside += (expect > 0.0) as usize;
            }
        }
    }
    assert!(inside > 100);
    let st = r.render(&scene(cam, Quantity::Crossings), 32, 32).unwrap();
    assert_eq!(st.walk_failures, 0);
}

pub(super) fn ea_scene(camera: Camera) -> Scene {
    Scene {
        camera,
        tf: TransferFunction::from_points(&[[0.0, 0.2, 0.4, 1.0, 0.5], [3.0, 1.0, 0.5, 0.1, 4.0]])
            .unwrap(),
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    }
}

pub(super) fn persp() -> Camera {
    Camera {
        eye: [2.2, 1.7, 1.4],
        target: [0.5, 0.5, 0.5],
        up: [0.0, 0.0, 1.0],
        projection: Projection::Perspective { fov_y_deg: 35.0 },
    }
}

pub(super) fn bits(r: &Renderer) -> Vec<[u32; 4]> {
    r.image().iter().map(|p| p.map(f32::to_bits)).collect()
}

/// A renderer for a 5^3 grid at `w x h`, its scene, and the exact frame's bits.
fn with_exact(w: u32, h: u32) -> (Renderer, Scene, Vec<[u32; 4]>) {
    let opts = RenderOptions {
        max_width: w,
        max_height: h,
        ..Default::default()
    };
    let mut r = Renderer::new(&grid(5), opts).unwrap();
    let sc = ea_scene(persp());
    r.render(&sc, w, h).unwrap();
    let exact = bits(&r);
    (r, sc, exact)
}

#[test]
fn block_anytime_is_block_when_not_cut_and_twice_the_block_when_cut_at_once() {
    let (w, h) = (61, 47);
    let (mut r, sc, _) = with_exact(w, h);
    // From p = 5 on the 4p grid misses tiles, which the frame leaves out
    // of its items (`items.rs`); at 9 the 2p grid does too.
    for p in [1u32, 2, 3, 4, 5, 9] {
        for recon in [Reconstruct::Nearest, Reconstruct::Bilinear] {
            r.render_mode(
                &sc,
                w,
                h,
                Mode::Block {
                    p,
                    reconstruct: recon,
                },
            )
            .unwrap();
            let block = bits(&r);
            let far = Instant::now() + std::time::Duration::from_secs(3600);
            let st = r
                .render_mode(
                    &sc,
                    w,
                    h,
                    Mode::BlockAnytime {
                        p,
                        deadline: far,
                        reconstruct: recon,
                        resume: false,
                    },
                )
                .unwrap();
            assert!(!st.cut);
            assert_eq!(
                bits(&r),
                block,
                "p {p} {recon:?}: not cut = the block frame"
            );
            assert_eq!(
                st.rays_traced,
                u64::from(w.div_ceil(p)) * u64::from(h.div_ceil(p))
            );
        }
        // A deadline already past: only the 4p grid (the floor) is
        // traced, and the missing samples are bilinear in it, so with
        // bilinear reconstruction the frame is block 4p's (a bilinear
        // function is bilinear on every sub-cell). Block 4p itself is
        // the bilinear reconstruction of the 4p grid.
        r.render_mode(
            &sc,
            w,
            h,
            Mode::Block {
                p: 1,
                reconstruct: Reconstruct::Bilinear,
            },
        )
        .unwrap();
        r.reconstruct(4 * p, Reconstruct::Bilinear);
        let coarse = r.image().to_vec();
        let st = r
            .render_mode(
                &sc,
                w,
                h,
                Mode::BlockAnytime {
                    p,
                    deadline: Instant::now(),
                    reconstruct: Reconstruct::Bilinear,
                    resume: false,
                },
            )
            .unwrap();
        assert!(st.cut, "p {p}");
        assert_eq!(
            st.rays_traced,
            u64::from(w.div_ceil(4 * p)) * u64::from(h.div_ceil(4 * p))
        );
        let worst = r
            .image()
            .iter()
            .zip(&coarse)
            .flat_map(|(a, b)| (0..4).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "p {p}: {worst}");
    }
}

#[test]
fn resumed_block_anytime_frames_trace_each_sample_once_and_end_as_the_block_frame() {
    let (w, h) = (61, 47);
    // Two workers: each frame of a run past its deadline traces at most
    // two of the 36 (level, tile) items, so the run takes many frames.
    let opts = RenderOptions {
        max_width: w,
        max_height: h,
        threads: 2,
        ..Default::default()
    };
    let mut r = Renderer::new(&grid(5), opts).unwrap();
    let sc = ea_scene(persp());
    let ntiles = (w.div_ceil(TILE) * h.div_ceil(TILE)) as usize;
    let frame = |r: &mut Renderer, p: u32, resume: bool, sc: &Scene| {
        r.render_mode(
            sc,
            w,
            h,
            Mode::BlockAnytime {
                p,
                deadline: Instant::now(),
                reconstruct: Reconstruct::Bilinear,
                resume,
            },
        )
        .unwrap()
    };
    // At p = 7 the run's first pass (the 28 grid) leaves tiles out of its
    // items, which it marks done before its first frame.
    for p in [1u32, 2, 3, 7] {
        r.render_mode(
            &sc,
            w,
            h,
            Mode::Block {
                p,
                reconstruct: Reconstruct::Bilinear,
            },
        )
        .unwrap();
        let block = bits(&r);
        // The image on screen when the run starts: a coarser block.
        r.render_mode(
            &sc,
            w,
            h,
            Mode::Block {
                p: p + 2,
                reconstruct: Reconstruct::Bilinear,
            },
        )
        .unwrap();
        let before = bits(&r);
        assert_ne!(before, block);
        // Nothing to resume after a block frame: it starts over, and
        // in a run even the floor (12 items) is cut; a cut frame of a
        // run leaves the image on screen alone.
        let first = frame(&mut r, p, true, &sc);
        assert!(first.cut && !first.resumed && first.step == 0, "p {p}");
        assert_eq!(bits(&r), before, "p {p}: the image stays");
        let mut traced = first.rays_traced;
        let mut transformed = first.vertices_transformed;
        let mut frames = 0;
        let last = loop {
            // Deadlines already past: each frame traces what it owes.
            let st = frame(&mut r, p, true, &sc);
            assert!(st.resumed, "p {p}");
            if st.cut {
                assert_eq!(bits(&r), before, "p {p}: the image stays");
            }
            traced += st.rays_traced;
            transformed += st.vertices_transformed;
            frames += 1;
            assert!(frames <= 3 * ntiles, "p {p}: the run does not end");
            if !st.cut {
                break st;
            }
        };
        assert!(frames >= ntiles, "p {p}: {frames} resumed frames");
        // Resumed frames reuse the projection and the transformed
        // vertices: each is transformed at most once in the whole run.
        assert!(
            transformed <= r.vcache.len() as u64,
            "p {p}: {transformed} transforms of {} vertices",
            r.vcache.len()
        );
        assert!(!last.cut);
        assert_eq!(
            traced,
            u64::from(w.div_ceil(p)) * u64::from(h.div_ceil(p)),
            "p {p}: every sample of the p grid once"
        );
        assert_eq!(bits(&r), block, "p {p}: the finished run is block p");
        // A finished run resumed traces nothing and stays block p.
        let st = frame(&mut r, p, true, &sc);
        assert!(st.resumed && !st.cut && st.rays_traced == 0, "p {p}");
        assert_eq!(bits(&r), block);
    }
    // A run of p after a finished run of 2p or 4p on the same view
    // starts from that run's samples: it traces only the rest of the p
    // grid, and ends as block p.
    let grid = |q: u32| u64::from(w.div_ceil(q)) * u64::from(h.div_ceil(q));
    for (q, p) in [(2u32, 1u32), (4, 1), (6, 3), (3, 1)] {
        r.render_mode(
            &sc,
            w,
            h,
            Mode::Block {
                p,
                reconstruct: Reconstruct::Bilinear,
            },
        )
        .unwrap();
        let block = bits(&r);
        // Frames of a run until it ends: whether the first continued
        // something, and what the run traced; after each frame, what is
        // left is what the run has not traced of `total`.
        let mut run = |p: u32, total: u64| {
            let mut traced = 0;
            let mut first = None;
            loop {
                let st = frame(&mut r, p, true, &sc);
                first.get_or_insert(st.resumed);
                traced += st.rays_traced;
                assert_eq!(st.rays_left, total - traced, "run of {p}");
                if !st.cut {
                    break (first == Some(true), traced);
                }
            }
        };
        let (resumed, traced) = run(q, grid(q));
        assert!(!resumed && traced == grid(q), "run of {q}");
        if q % (2 * p) == 0 && q <= 4 * p {
            let (resumed, traced) = run(p, grid(p) - grid(q));
            assert!(resumed, "{q} then {p}");
            assert_eq!(traced, grid(p) - grid(q), "{q} then {p}");
        } else {
            // Block 3 then 1: the grids of the runs do not nest.
            let (resumed, traced) = run(p, grid(p));
            assert!(!resumed && traced == grid(p), "{q} then {p}");
        }
        assert_eq!(bits(&r), block, "{q} then {p}: block {p}");
    }
    // Another block size or another view starts over.
    frame(&mut r, 2, false, &sc);
    assert!(!frame(&mut r, 3, true, &sc).resumed);
    let mut moved = sc.clone();
    moved.camera.eye[0] += 0.05;
    assert!(!frame(&mut r, 3, true, &moved).resumed);
    // So does any other kind of frame in between.
    r.render(&moved, w, h).unwrap();
    assert!(!frame(&mut r, 3, true, &moved).resumed);
}

/// The worst channel difference between two images.
fn worst(a: &[[f32; 4]], b: &[[f32; 4]]) -> f32 {
    a.iter()
        .zip(b)
        .flat_map(|(a, b)| (0..4).map(move |c| (a[c] - b[c]).abs()))
        .fold(0.0f32, f32::max)
}

#[test]
fn cut_frames_smaller_than_the_capacity_fill_exactly_their_unfinished_tiles() {
    // The tile bits are on the frame's tile grid: 3 tiles per row here
    // against the capacity's 4.
    let opts = RenderOptions {
        max_width: 64,
        max_height: 64,
        ..Default::default()
    };
    let mut r = Renderer::new(&grid(5), opts).unwrap();
    let sc = ea_scene(persp());
    let mut other = sc.clone();
    other.camera.eye = [1.9, -1.2, 1.1];
    let bilinear = Reconstruct::Bilinear;
    let far = Instant::now() + std::time::Duration::from_secs(3600);
    for (w, h) in [(40, 40), (47, 61), (33, 20)] {
        for p in [1u32, 2] {
            // The cut frame's image: the bilinear reconstruction of the 4p
            // grid (see the test above).
            r.render_mode(
                &sc,
                w,
                h,
                Mode::Block {
                    p: 1,
                    reconstruct: bilinear,
                },
            )
            .unwrap();
            r.reconstruct(4 * p, bilinear);
            let coarse = r.image().to_vec();
            // A full-size frame of another view: every tile bit set, and
            // other samples in every tile of the store.
            let mode = |deadline, p| Mode::BlockAnytime {
                p,
                deadline,
                reconstruct: bilinear,
                resume: false,
            };
            assert!(!r.render_mode(&other, 64, 64, mode(far, 1)).unwrap().cut);
            // Cut at once: the 4p grid on every tile, the rest filled.
            let st = r.render_mode(&sc, w, h, mode(Instant::now(), p)).unwrap();
            assert!(st.cut, "{w}x{h} p {p}");
            let worst = worst(r.image(), &coarse);
            assert!(worst < 1e-5, "{w}x{h} p {p}: {worst}");
        }
    }
}

#[test]
fn cut_frames_are_the_same_bit_for_bit_on_any_thread_count() {
    // Cut at once: the 4p grid traced, then the unfinished tiles filled in
    // parallel; a frame larger than a few tiles, so the workers share them.
    let (w, h) = (150, 97);
    let sc = ea_scene(persp());
    let image = |threads| {
        let opts = RenderOptions {
            max_width: w,
            max_height: h,
            threads,
            ..Default::default()
        };
        let mut r = Renderer::new(&grid(5), opts).unwrap();
        let mut out = Vec::new();
        for p in [1u32, 2, 3] {
            let mode = Mode::BlockAnytime {
                p,
                deadline: Instant::now(),
                reconstruct: Reconstruct::Bilinear,
                resume: false,
            };
            let st = r.render_mode(&sc, w, h, mode).unwrap();
            assert!(st.cut, "p {p}");
            out.push(bits(&r));
        }
        out
    };
    let one = image(1);
    for threads in [2, 3] {
        assert!(image(threads) == one, "{threads} threads");
    }
}

#[test]
fn block_one_is_exact_bit_for_bit() {
    let (mut r, sc, exact) = with_exact(61, 47);
    for recon in [Reconstruct::Nearest, Reconstruct::Bilinear] {
        let st = r
            .render_mode(
                &sc,
                61,
                47,
                Mode::Block {
                    p: 1,
                    reconstruct: recon,
                },
            )
            .unwrap();
        assert_eq!(bits(&r), exact);
        assert_eq!(st.rays_traced, 61 * 47);
    }
    // Coarser blocks trace one ray per block.
    let st = r
        .render_mode(
            &sc,
            61,
            47,
            Mode::Block {
                p: 3,
                reconstruct: Reconstruct::Nearest,
            },
        )
        .unwrap();
    assert_eq!(st.rays_traced, 61u64.div_ceil(3) * 47u64.div_ceil(3));
    assert!(r
        .render_mode(
            &sc,
            61,
            47,
            Mode::Block {
                p: 10,
                reconstruct: Reconstruct::Nearest
            }
        )
        .is_err());
}

#[test]
fn progressive_refinement_ends_exact_tracing_each_pixel_once() {
    let (mut r, sc, exact) = with_exact(70, 45);
    let mut total = 0;
    let mut steps = Vec::new();
    for n in 0..6 {
        let st = r
            .render_mode(
                &sc,
                70,
                45,
                Mode::Refine {
                    restart: n == 0,
                    reconstruct: Reconstruct::Bilinear,
                },
            )
            .unwrap();
        total += st.rays_traced;
        steps.push(st.step);
    }
    assert_eq!(steps, [8, 4, 2, 1, 1, 1]);
    assert_eq!(total, 70 * 45);
    assert_eq!(bits(&r), exact);
}

#[test]
fn anytime_frames_are_full_images() {
    let (mut r, sc, exact) = with_exact(64, 64);
    // A deadline already past: the floor level only, reconstructed.
    let st = r
        .render_mode(
            &sc,
            64,
            64,
            Mode::Anytime {
                deadline: Instant::now(),
                restart: true,
                reconstruct: Reconstruct::Bilinear,
            },
        )
        .unwrap();
    assert!(st.cut);
    assert_eq!(st.step, 8);
    assert_eq!(st.rays_traced, 8 * 8);
    // Every pixel is set from the samples: opaque where the cube is.
    assert!(r.image().iter().filter(|p| p[3] > 0.0).count() > 64 * 64 / 4);
    // An ample deadline reaches the exact image.
    let far = Instant::now() + std::time::Duration::from_secs(60);
    let st = r
        .render_mode(
            &sc,
            64,
            64,
            Mode::Anytime {
                deadline: far,
                restart: true,
                reconstruct: Reconstruct::Nearest,
            },
        )
        .unwrap();
    assert!(!st.cut);
    assert_eq!(st.step, 1);
    assert_eq!(bits(&r), exact);
}

#[test]
fn reconstruction_is_exact_for_constants_and_ramps() {
    let m = grid(2);
    let opts = RenderOptions {
        max_width: 50,
        max_height: 40,
        ..Default::default()
    };
    let mut r = Renderer::new(&m, opts).unwrap();
    r.width = 50;
    r.height = 40;
    let ramp = |i: u32, j: u32| {
        [
            0.25,
            i as f32 * 0.01,
            j as f32 * 0.02,
            0.5 + 0.003 * (i + j) as f32,
        ]
    };
    for j in 0..40 {
        for i in 0..50 {
            r.sample_store.set(i, j, ramp(i, j));
        }
    }
    for q in [2u32, 3, 4, 7, 8] {
        r.reconstruct(q, Reconstruct::Bilinear);
        let (li, lj) = ((50 - 1) / q * q, (40 - 1) / q * q);
        for j in 0..=lj {
            for i in 0..=li {
                let (got, want) = (r.pixel(i, j), ramp(i, j));
                for ch in 0..4 {
                    assert!(
                        (got[ch] - want[ch]).abs() < 1e-5,
                        "q {q} at {i},{j}: {got:?} vs {want:?}"
                    );
                }
            }
        }
        r.reconstruct(q, Reconstruct::Nearest);
        // Nearest reproduces the channel that is constant everywhere.
        assert!(r.image().iter().all(|p| p[0] == 0.25));
    }
}

impl Renderer {
    pub(super) fn view_ray_xy(&self, cam: &Camera, w: u32, h: u32, i: u32, j: u32) -> (f64, f64) {
        let (o, _) = cam.view(w, h).unwrap().ray(i, j);
        (o.x, o.y)
    }
}

// ---------------------------------------------------------------------------
// The display image, blank tiles and the shared workers (issue 13's frame
// cost, issue 15's shared pool).

/// Every kind of frame the renderer makes: exact, block (nearest and
/// bilinear, every p), block anytime cut at once (its unfinished tiles
/// filled), a refinement step and an anytime frame.
fn every_mode() -> Vec<Mode> {
    let mut modes = vec![Mode::Exact];
    for p in 2..=9 {
        for reconstruct in [Reconstruct::Nearest, Reconstruct::Bilinear] {
            modes.push(Mode::Block { p, reconstruct });
        }
        modes.push(Mode::BlockAnytime {
            p,
            deadline: Instant::now(),
            reconstruct: Reconstruct::Bilinear,
            resume: false,
        });
    }
    modes.push(Mode::Refine {
        restart: true,
        reconstruct: Reconstruct::Bilinear,
    });
    modes.push(Mode::Anytime {
        deadline: Instant::now(),
        restart: true,
        reconstruct: Reconstruct::Nearest,
    });
    modes
}

/// Views of the unit grid where the mesh covers a small part of the frame
/// (most tiles blank, some next to the mesh), all of it, none of it, and
/// one from inside (no tile may be blank).
fn display_views() -> Vec<Camera> {
    let far = Camera {
        eye: [6.0, 4.5, 3.5],
        ..persp()
    };
    // From `far`, straight away from the grid's centre.
    let away = Camera {
        target: [11.5, 8.5, 6.5],
        ..far
    };
    let inside = Camera {
        eye: [0.45, 0.55, 0.5],
        target: [1.0, 0.2, 0.9],
        ..persp()
    };
    vec![far, persp(), away, inside]
}

#[test]
fn the_display_image_is_the_raw_image_displayed_and_blank_tiles_change_nothing() {
    // A frame narrower and lower than the capacity, not a multiple of the
    // tile size.
    let (w, h) = (83, 61);
    let opts = RenderOptions {
        max_width: 100,
        max_height: 72,
        threads: 2,
        ..Default::default()
    };
    let mut r = Renderer::new(&grid(5), opts).unwrap();
    let bg = [0.2, 0.5, 0.9];
    r.set_output(Output::Both { background: bg });
    for cam in display_views() {
        let sc = ea_scene(cam);
        for mode in every_mode() {
            let st = r.render_mode(&sc, w, h, mode).unwrap();
            let what = format!("{cam:?} {mode:?}");
            let shown: Vec<[u8; 4]> = r.display_image().to_vec();
            assert_eq!(shown.len(), (w * h) as usize, "{what}");
            let want: Vec<[u8; 4]> = r
                .image()
                .iter()
                .map(|&p| metrics::display_rgba8(p, bg))
                .collect();
            assert!(shown == want, "{what}: display image != display8(raw)");
            // The same samples rebuilt with no tile blank: the same bits.
            let fast = bits(&r);
            let recon = match mode {
                Mode::Block { reconstruct, .. } => reconstruct,
                Mode::Anytime { reconstruct, .. } | Mode::Refine { reconstruct, .. } => reconstruct,
                _ => Reconstruct::Bilinear,
            };
            if st.step > 0 {
                r.reconstruct(st.step, recon);
                assert!(bits(&r) == fast, "{what}: blank tiles changed the image");
            }
        }
    }
}

#[test]
fn frames_make_only_the_images_asked_for() {
    let (w, h) = (40, 30);
    let opts = RenderOptions {
        max_width: w,
        max_height: h,
        ..Default::default()
    };
    let mut raw = Renderer::new(&grid(3), opts).unwrap();
    let mut shown = Renderer::new(&grid(3), opts).unwrap();
    let bg = [1.0, 1.0, 1.0];
    shown.set_output(Output::Display { background: bg });
    let sc = ea_scene(persp());
    let mode = Mode::Block {
        p: 3,
        reconstruct: Reconstruct::Bilinear,
    };
    let a = raw.render_mode(&sc, w, h, mode).unwrap();
    let b = shown.render_mode(&sc, w, h, mode).unwrap();
    assert_eq!((a.rays_traced, a.segments), (b.rays_traced, b.segments));
    assert!(raw.display_image().is_empty());
    assert!(shown.image().is_empty());
    assert_eq!(shown.pixel(5, 5), [0.0; 4]);
    let want: Vec<[u8; 4]> = raw
        .image()
        .iter()
        .map(|&p| metrics::display_rgba8(p, bg))
        .collect();
    assert!(shown.display_image() == want.as_slice());
    // Asked for again, the raw image is made again.
    shown.set_output(Output::Raw);
    shown.render_mode(&sc, w, h, mode).unwrap();
    assert!(shown.image() == raw.image());
}

#[test]
fn an_empty_frame_walks_nothing_and_shows_the_background() {
    let (w, h) = (64, 48);
    let opts = RenderOptions {
        max_width: w,
        max_height: h,
        ..Default::default()
    };
    let mut r = Renderer::new(&grid(4), opts).unwrap();
    let bg = [0.25, 0.5, 0.75];
    r.set_output(Output::Both { background: bg });
    let away = display_views()[2];
    for mode in every_mode() {
        let st = r.render_mode(&ea_scene(away), w, h, mode).unwrap();
        assert_eq!((st.rays_hit, st.entries, st.segments), (0, 0, 0));
        assert!(r.image().iter().all(|&p| p == [0.0; 4]), "{mode:?}");
        let bg8 = metrics::display_rgba8([0.0; 4], bg);
        assert!(r.display_image().iter().all(|&p| p == bg8), "{mode:?}");
    }
}

#[test]
fn renderers_of_one_thread_count_share_one_pool() {
    let opts = |threads| RenderOptions {
        max_width: 16,
        max_height: 16,
        threads,
        ..Default::default()
    };
    let m = grid(2);
    let a = Renderer::new(&m, opts(3)).unwrap();
    let b = Renderer::new(&grid(3), opts(3)).unwrap();
    let c = Renderer::new(&m, opts(1)).unwrap();
    assert!(std::sync::Arc::ptr_eq(&a.workers(), &b.workers()));
    assert!(!std::sync::Arc::ptr_eq(&a.workers(), &c.workers()));
    assert_eq!((a.threads(), c.threads()), (3, 1));
}

#[test]
fn frames_of_renderers_sharing_workers_at_once_count_only_their_own() {
    // Two renderers on the same workers render from two threads at once;
    // each frame's statistics are those it has rendered alone.
    let opts = RenderOptions {
        max_width: 48,
        max_height: 48,
        threads: 2,
        ..Default::default()
    };
    let (m1, m2) = (grid(4), grid(3));
    let sc = ea_scene(persp());
    let alone = |m: &Mesh| {
        let mut r = Renderer::new(m, opts).unwrap();
        r.render(&sc, 48, 48).unwrap()
    };
    let (s1, s2) = (alone(&m1), alone(&m2));
    let mut r1 = Renderer::new(&m1, opts).unwrap();
    let mut r2 = Renderer::new(&m2, opts).unwrap();
    std::thread::scope(|s| {
        let a = s.spawn(|| {
            (0..4)
                .map(|_| r1.render(&sc, 48, 48).unwrap())
                .collect::<Vec<_>>()
        });
        let b = s.spawn(|| {
            (0..4)
                .map(|_| r2.render(&sc, 48, 48).unwrap())
                .collect::<Vec<_>>()
        });
        for (got, want) in [(a.join().unwrap(), s1), (b.join().unwrap(), s2)] {
            for g in got {
                assert_eq!(
                    (g.rays_hit, g.segments, g.entries),
                    (want.rays_hit, want.segments, want.entries)
                );
            }
        }
    });
}

#[test]
fn a_capacity_outside_one_to_max_side_is_refused_and_the_edges_are_taken() {
    let m = grid(1);
    let with = |w: u32, h: u32| {
        Renderer::new(
            &m,
            RenderOptions {
                max_width: w,
                max_height: h,
                ..RenderOptions::default()
            },
        )
    };
    for (w, h) in [
        (0, 16),
        (16, 0),
        (MAX_SIDE + 1, 16),
        (16, MAX_SIDE + 1),
        (u32::MAX, u32::MAX),
    ] {
        let e = with(w, h).err().expect("refused");
        assert!(matches!(e, RenderError::Capacity { w: ew, h: eh } if (ew, eh) == (w, h)));
        assert!(e.to_string().contains(&MAX_SIDE.to_string()), "{e}");
    }
    assert!(with(1, MAX_SIDE).is_ok() && with(MAX_SIDE, 1).is_ok());
}

#[test]
fn samples_of_a_block_frame_are_read_on_its_grid_and_zeros_off_it() {
    let (w, h) = (40, 24);
    let (mut r, sc, _) = with_exact(w, h);
    // Every pixel traced, each sample at its pixel.
    r.mask_mut(w, h).fill(1);
    r.render_mode(&sc, w, h, Mode::Masked).unwrap();
    let masked: Vec<[f32; 4]> = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| r.samples_at(i, j))
        .collect();
    let block = Mode::Block {
        p: 9,
        reconstruct: Reconstruct::Nearest,
    };
    r.render_mode(&sc, w, h, block).unwrap();
    let mut on_grid = 0;
    for j in 0..h {
        for i in 0..w {
            let s = r.samples_at(i, j);
            if i.is_multiple_of(9) && j.is_multiple_of(9) {
                // A block pixel's ray is the exact frame's at that pixel.
                assert_eq!(s, masked[(j * w + i) as usize], "({i}, {j})");
                on_grid += u32::from(s[3] > 0.0);
            } else {
                assert_eq!(s, [0.0; 4], "({i}, {j})");
            }
        }
    }
    assert!(on_grid > 0, "the grid's rays meet the mesh");
}
