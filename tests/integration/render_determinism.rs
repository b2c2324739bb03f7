//! Frames are bit-identical whatever the thread count and the frame mode.

use crate::render::*;
use tetcast_core::demo::{demo_mesh_sized, DemoSize};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{FrameStats, OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_tests::camera::persp;
use tetcast_tests::V3;

// ---------------------------------------------------- (e) determinism

fn frame_bits(r: &mut Renderer, s: &Scene, w: u32, h: u32) -> (Vec<[u32; 4]>, FrameStats) {
    let st = render(r, s, w, h, "determinism");
    let mut out = vec![[0.0f32; 4]; (w * h) as usize];
    r.copy_rows(&mut out);
    (out.iter().map(|p| p.map(f32::to_bits)).collect(), st)
}

#[test]
fn frames_are_bit_identical_across_threads_and_modes() {
    let mesh = demo_mesh_sized(DemoSize::Small).unwrap();
    let (lo, hi) = bounds_of(&mesh);
    let (slo, shi) = field_range(&mesh);
    let tf = TransferFunction::auto(slo, shi, mesh.diagonal() as f64);
    let centre = (V3::from_array(lo) + V3::from_array(hi)) * 0.5;
    let (w, h) = (64, 48);
    let cams = [
        Camera::auto(lo, hi),
        camera_around(centre, V3::new(-0.3, 1.0, 0.4), 4.0, 1.4, false),
        // Eye inside the mesh (leg B).
        persp([0.5, 0.6, 0.0], [0.0, 0.6, 0.1], [0.0, 0.0, 1.0], 100.0),
    ];
    let mk = |threads: usize, lazy: bool| {
        Renderer::new(
            &mesh,
            RenderOptions {
                threads,
                lazy,
                ..opts(w, h)
            },
        )
        .unwrap()
    };
    let mut base = mk(1, true);
    let mut others = [mk(2, true), mk(1, false), mk(2, false)];
    for cam in cams {
        for q in [Quantity::Color, Quantity::Thickness, Quantity::Crossings] {
            let s = scene(cam, &tf, OpticsKind::EmissionAbsorption, q);
            let (want, st0) = frame_bits(&mut base, &s, w, h);
            assert!(st0.rays_hit > 0);
            // The same renderer again (a new epoch) gives the same frame.
            assert_eq!(
                frame_bits(&mut base, &s, w, h).0,
                want,
                "repeat frame differs"
            );
            for (n, r) in others.iter_mut().enumerate() {
                let (got, st) = frame_bits(r, &s, w, h);
                let diff = got.iter().zip(&want).filter(|(a, b)| a != b).count();
                assert_eq!(
                    diff, 0,
                    "renderer {n} ({cam:?}, {q:?}): {diff} pixels differ"
                );
                assert_eq!(
                    (st.segments, st.entries, st.rays_hit),
                    (st0.segments, st0.entries, st0.rays_hit)
                );
            }
        }
    }
}
