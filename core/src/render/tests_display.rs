//! What a frame loop shows after cut frames, resumed runs and scene
//! changes: the display image is the raw image displayed, and every image a
//! run or a refinement completes is the frame of the *current* scene, bit
//! for bit, whatever the sample store held from earlier frames.
//!
//! The truth is a second renderer that renders each scene fresh (a block
//! frame, the exact frame); the renderer under test goes through the
//! sequences a viewer and replay make: runs cut at a deadline already
//! passed (so every cut is certain, whatever the machine's load), resumed
//! and nested runs, camera moves, transfer-function and field changes with
//! the camera still.

use super::camera::Camera;
use super::metrics::display_rgba8;
use super::tf::TransferFunction;
use super::*;
use crate::demo::{demo_mesh_sized, DemoSize};
use crate::Mesh;
use std::time::{Duration, Instant};

const BG: [f32; 3] = [0.1, 0.3, 0.6];
const W: u32 = 70;
const H: u32 = 50;

fn mesh() -> Mesh {
    demo_mesh_sized(DemoSize::Small).expect("demo mesh")
}

fn renderer(m: &Mesh, output: Output) -> Renderer {
    let opts = RenderOptions {
        max_width: 80,
        max_height: 64,
        threads: 2,
        ..Default::default()
    };
    let mut r = Renderer::new(m, opts).expect("renderer");
    r.set_output(output);
    r
}

/// The image model's colour scene.
fn scene(camera: Camera, tf: &TransferFunction) -> Scene {
    let (optics, quantity) = (OpticsKind::EmissionAbsorption, Quantity::Color);
    let tf = tf.clone();
    Scene {
        camera,
        tf,
        optics,
        quantity,
        eps: None,
    }
}

fn bits(img: &[[f32; 4]]) -> Vec<[u32; 4]> {
    img.iter().map(|p| p.map(f32::to_bits)).collect()
}

/// A block anytime frame of `p`; `late`: its deadline has already passed.
fn run_frame(p: u32, resume: bool, late: bool) -> Mode {
    let now = Instant::now();
    Mode::BlockAnytime {
        p,
        deadline: if late {
            now.checked_sub(Duration::from_secs(1)).unwrap_or(now)
        } else {
            now + Duration::from_secs(3600)
        },
        reconstruct: Reconstruct::Bilinear,
        resume,
    }
}

/// The fresh frame a completed run of `p` must equal.
fn block(p: u32) -> Mode {
    match p {
        1 => Mode::Exact,
        p => Mode::Block {
            p,
            reconstruct: Reconstruct::Bilinear,
        },
    }
}

/// The renderer under test and its truth.
struct Loop {
    r: Renderer,
    truth: Renderer,
    steps: usize,
}

impl Loop {
    fn new(m: &Mesh) -> Loop {
        Loop {
            r: renderer(m, Output::Both { background: BG }),
            truth: renderer(m, Output::Raw),
            steps: 0,
        }
    }

    /// One frame; checks that the display image is the raw one displayed.
    fn frame(&mut self, sc: &Scene, mode: Mode) -> FrameStats {
        self.steps += 1;
        let st = self.r.render_mode(sc, W, H, mode).expect("frame");
        let want: Vec<[u8; 4]> = (self.r.image().iter())
            .map(|&p| display_rgba8(p, BG))
            .collect();
        assert_eq!(want.len(), (W * H) as usize);
        assert!(
            self.r.display_image() == want.as_slice(),
            "step {} ({mode:?}): the display image is not the raw image displayed",
            self.steps
        );
        st
    }

    /// Frames of a run of `p` until it completes; cut ones leave the image
    /// as it was. Returns the frames it took.
    fn run(&mut self, sc: &Scene, p: u32, late: bool) -> usize {
        let before = bits(self.r.image());
        for n in 1..=10_000 {
            let st = self.frame(sc, run_frame(p, true, late));
            if !st.cut {
                return n;
            }
            assert_eq!(st.step, 0);
            assert!(
                bits(self.r.image()) == before,
                "step {}: a cut frame of a run changed the image",
                self.steps
            );
        }
        panic!("a run of {p} did not end");
    }

    /// The image shown is the fresh frame `mode` of `sc`.
    fn shows(&mut self, sc: &Scene, mode: Mode, what: &str) {
        self.truth.render_mode(sc, W, H, mode).expect("truth");
        let (got, want) = (bits(self.r.image()), bits(self.truth.image()));
        let off = got.iter().zip(&want).filter(|(a, b)| a != b).count();
        assert!(
            off == 0,
            "step {} ({what}): {off} of {} pixels differ from the fresh {mode:?}",
            self.steps,
            want.len()
        );
    }
}

fn tfs(m: &Mesh) -> (TransferFunction, TransferFunction) {
    let f = m.active_field().expect("field");
    let a = TransferFunction::auto_from_values(&f.values, m.diagonal() as f64);
    let (lo, hi) = (a.s[0], a.s[a.len() - 1]);
    let b = TransferFunction::from_points(&[
        [lo, 1.0, 0.2, 0.1, 0.0],
        [hi, 0.1, 1.0, 0.3, 2.0 * a.max_tau()],
    ])
    .expect("tf");
    (a, b)
}

#[test]
fn runs_resumed_after_cuts_and_scene_changes_show_the_current_scene() {
    let m = mesh();
    let (ta, tb) = tfs(&m);
    let v1 = Camera::framing(&m);
    let mut v2 = v1;
    v2.eye[0] += 0.3 * m.diagonal() as f64;
    let mut l = Loop::new(&m);

    // A finished run of 4 on v1, then the transfer function changes with
    // the camera still: the nested run of 2 must not build on samples of
    // the old transfer function.
    l.run(&scene(v1, &ta), 4, false);
    l.shows(&scene(v1, &ta), block(4), "run of 4");
    l.run(&scene(v1, &tb), 2, false);
    l.shows(&scene(v1, &tb), block(2), "nested run after a tf change");
    // The same run asked for again, after the transfer function changed
    // back: not the finished run's image.
    l.run(&scene(v1, &ta), 2, false);
    l.shows(&scene(v1, &ta), block(2), "finished run after a tf change");

    // The field changes (as the viewer's `f`): the run starts over.
    let values = m.fields()[1].values.clone();
    assert!(m.fields()[0].values != values);
    l.r.set_scalars(&values).unwrap();
    l.truth.set_scalars(&values).unwrap();
    l.run(&scene(v1, &ta), 2, false);
    l.shows(&scene(v1, &ta), block(2), "run after a field change");

    // The camera moves: a cut moving frame, then runs on the still view,
    // every frame cut, nested down to the exact image.
    let st = l.frame(&scene(v2, &ta), run_frame(3, false, true));
    assert!(st.cut && st.step == 3);
    let st = l.frame(&scene(v2, &ta), run_frame(4, false, true));
    assert!(st.cut && st.step == 4);
    assert!(l.run(&scene(v2, &ta), 4, true) > 1);
    l.shows(&scene(v2, &ta), block(4), "cut run of 4");
    assert!(l.run(&scene(v2, &ta), 2, true) > 1);
    l.shows(&scene(v2, &ta), block(2), "cut nested run of 2");
    assert!(l.run(&scene(v2, &ta), 1, true) > 1);
    l.shows(&scene(v2, &ta), block(1), "cut nested run of 1");
    // The transfer function changes on the still view after the exact image.
    l.run(&scene(v2, &tb), 1, true);
    l.shows(&scene(v2, &tb), block(1), "exact run after a tf change");

    // A run cut part way, the scene changed, then continued.
    let st = l.frame(&scene(v1, &tb), run_frame(2, true, true));
    assert!(st.cut);
    l.run(&scene(v1, &ta), 2, true);
    l.shows(
        &scene(v1, &ta),
        block(2),
        "run continued across a tf change",
    );
}

#[test]
fn refinement_restarts_when_the_scene_changes() {
    let m = mesh();
    let (ta, tb) = tfs(&m);
    let v = Camera::framing(&m);
    let mut l = Loop::new(&m);
    let refine = Mode::Refine {
        restart: false,
        reconstruct: Reconstruct::Bilinear,
    };
    for sc in [scene(v, &ta), scene(v, &tb)] {
        for _ in 0..LEVELS.len() {
            l.frame(&sc, refine);
        }
        l.shows(&sc, Mode::Exact, "refined to the end");
    }
}

/// `c` moved `back` times as far from its target and translated by `dx`
/// along x (eye and target), so the mesh covers a few tiles off centre.
fn far(c: Camera, back: f64, dx: f64) -> Camera {
    let mut c = c;
    for k in 0..3 {
        c.eye[k] = c.target[k] + (c.eye[k] - c.target[k]) * back;
    }
    c.eye[0] += dx;
    c.target[0] += dx;
    c
}

#[test]
fn blank_tiles_left_as_they_were_hold_the_current_frame() {
    // The reconstruction leaves a blank tile unwritten when the images hold
    // it blank already; frames that move the mesh between tiles, look away
    // and come back, change block size, reconstruction and output must each
    // show the fresh frame, in both images.
    let m = mesh();
    let (ta, _) = tfs(&m);
    let v = Camera::framing(&m);
    let d = m.diagonal() as f64;
    let left = far(v, 3.0, -0.6 * d);
    let right = far(v, 3.0, 0.6 * d);
    let mut away = v;
    for k in 0..3 {
        away.target[k] = 2.0 * v.eye[k] - v.target[k];
    }
    let modes = [
        Mode::Block {
            p: 3,
            reconstruct: Reconstruct::Nearest,
        },
        block(2),
        Mode::Exact,
    ];
    let mut l = Loop::new(&m);
    let mut display = renderer(&m, Output::Display { background: BG });
    let mut blank_frames = 0;
    for mode in modes {
        for cam in [left, right, away, away, left, left, away, right, right] {
            let sc = scene(cam, &ta);
            let st = l.frame(&sc, mode);
            blank_frames += usize::from(st.rays_hit == 0);
            l.shows(&sc, mode, "after moving between tiles");
            display.render_mode(&sc, W, H, mode).expect("display frame");
            let want: Vec<[u8; 4]> = (l.truth.image().iter())
                .map(|&p| display_rgba8(p, BG))
                .collect();
            assert!(
                display.display_image() == want.as_slice(),
                "step {} ({mode:?}): the display-only image is not the fresh frame",
                l.steps
            );
        }
        // A frame of another size (another tile grid) on the display-only
        // renderer: the next frame of the loop's size must not keep tiles
        // of it.
        let (w2, h2) = (48, 40);
        // (After an empty frame, so every tile of the loop's grid is held
        // blank.)
        display
            .render_mode(&scene(away, &ta), W, H, mode)
            .expect("away");
        display
            .render_mode(&scene(v, &ta), w2, h2, mode)
            .expect("other size");
        assert_eq!(display.display_image().len(), (w2 * h2) as usize);
        for cam in [away, v] {
            let sc = scene(cam, &ta);
            display.render_mode(&sc, W, H, mode).expect("display frame");
            l.truth.render_mode(&sc, W, H, mode).expect("truth");
            let want: Vec<[u8; 4]> = (l.truth.image().iter())
                .map(|&p| display_rgba8(p, BG))
                .collect();
            assert!(
                display.display_image() == want.as_slice(),
                "{mode:?}: after a frame of another size, not the fresh frame"
            );
        }
        // A change of output between frames: the images newly made are
        // rebuilt whole.
        l.r.set_output(Output::Display { background: BG });
        l.r.set_output(Output::Both { background: BG });
    }
    // The sequence did show empty frames (the away view traces nothing).
    assert!(blank_frames >= 3, "{blank_frames} empty frames");
}

/// The bilinear blend of the image model's block reconstruction, scalar
/// `f32` per channel: the four samples around `(i, j)` on the `q` grid
/// (the last sample row or column holding beyond), `top + (bot - top) fy`.
fn bilinear_at(
    s: impl Fn(u32, u32) -> [f32; 4],
    (w, h): (u32, u32),
    q: u32,
    i: u32,
    j: u32,
) -> [f32; 4] {
    let (li, lj) = ((w - 1) / q * q, (h - 1) / q * q);
    let (i0, j0) = (i / q * q, j / q * q);
    let (i1, j1) = ((i0 + q).min(li), (j0 + q).min(lj));
    let fx = if i1 > i0 {
        (i - i0) as f32 / q as f32
    } else {
        0.0
    };
    let fy = if j1 > j0 {
        (j - j0) as f32 / q as f32
    } else {
        0.0
    };
    let (a, b, c, d) = (s(i0, j0), s(i1, j0), s(i0, j1), s(i1, j1));
    [0, 1, 2, 3].map(|ch| {
        let top = a[ch] + (b[ch] - a[ch]) * fx;
        let bot = c[ch] + (d[ch] - c[ch]) * fx;
        top + (bot - top) * fy
    })
}

#[test]
fn bilinear_rebuild_is_the_scalar_blend_bit_for_bit_for_every_spacing_and_output() {
    // Irregular samples (a hash of the position, premultiplied-looking, a
    // few negative zeros and values past 1), on sizes that end inside a
    // sample interval and inside a tile, so bands are cut short and span
    // two tile rows.
    let sample = |i: u32, j: u32| {
        let x = (i.wrapping_mul(2_654_435_761) ^ j.wrapping_mul(40_503)) % 1000;
        let v = x as f32 / 700.0;
        [
            v,
            1.0 - v,
            if x.is_multiple_of(7) { -0.0 } else { v * v },
            (v * 0.9).min(1.0),
        ]
    };
    let m = mesh();
    for output in [
        Output::Raw,
        Output::Display { background: BG },
        Output::Both { background: BG },
    ] {
        let mut r = renderer(&m, output);
        for (w, h) in [(79u32, 61u32), (33, 17)] {
            r.width = w;
            r.height = h;
            for j in 0..h {
                for i in 0..w {
                    r.sample_store.set(i, j, sample(i, j));
                }
            }
            for q in 2..=9 {
                r.reconstruct(q, Reconstruct::Bilinear);
                let want: Vec<[f32; 4]> = (0..h)
                    .flat_map(|j| (0..w).map(move |i| (i, j)))
                    .map(|(i, j)| bilinear_at(sample, (w, h), q, i, j))
                    .collect();
                if output.raw() {
                    assert!(bits(r.image()) == bits(&want), "raw, q {q}, {w}x{h}");
                }
                if output.display().is_some() {
                    let want8: Vec<[u8; 4]> = want.iter().map(|&p| display_rgba8(p, BG)).collect();
                    assert!(
                        r.display_image() == want8.as_slice(),
                        "display, q {q}, {w}x{h}"
                    );
                }
            }
        }
    }
}
