//! The renderer against independent truths: the brute-force f64 reference
//! (`tetcast_tests::reference`), analytic chords and integrals of synthetic
//! grids, and invariants (determinism).
//!
//! Every comparison leaves out only the pixels the image model allows: those
//! whose ray passes within `1e-6` of the bounding-box diagonal of a
//! silhouette edge (`tetcast_tests::silhouette` states the rule), and, on
//! real data, rays through overlapping inverted cells, where the integral is
//! not defined.

use proptest::prelude::*;
use tetcast_core::demo::{demo_mesh_sized, DemoSize};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{FrameStats, OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;
use tetcast_tests::camera::{ortho, persp, up_for, SpecView};
use tetcast_tests::compare::{thickness_ok, PixelRef};
use tetcast_tests::grid::{Grid, Keep};
use tetcast_tests::reference::{integrate, linear_segments};
use tetcast_tests::{RefOptics, RefTf, Reference, Rng, Tally, V3};

// ---------------------------------------------------------------- helpers

fn opts(w: u32, h: u32) -> RenderOptions {
    RenderOptions {
        threads: 2,
        max_width: w,
        max_height: h,
        ..Default::default()
    }
}

fn scene(camera: Camera, tf: &TransferFunction, optics: OpticsKind, quantity: Quantity) -> Scene {
    Scene {
        camera,
        tf: tf.clone(),
        optics,
        quantity,
        eps: None,
    }
}

fn white_tf() -> TransferFunction {
    TransferFunction::from_points(&[[0.0, 1.0, 1.0, 1.0, 1.0]]).unwrap()
}

/// Render and check the walk never failed.
fn render(r: &mut Renderer, s: &Scene, w: u32, h: u32, what: &str) -> FrameStats {
    let st = r
        .render(s, w, h)
        .unwrap_or_else(|e| panic!("{what}: render failed: {e}"));
    assert_eq!(
        st.walk_failures, 0,
        "{what}: {} walk failures ({st:?})",
        st.walk_failures
    );
    st
}

fn bounds_of(m: &Mesh) -> ([f64; 3], [f64; 3]) {
    let (lo, hi) = m.bounds();
    (
        [lo.x as f64, lo.y as f64, lo.z as f64],
        [hi.x as f64, hi.y as f64, hi.z as f64],
    )
}

fn field_range(m: &Mesh) -> (f64, f64) {
    let (lo, hi) = m
        .active_field()
        .and_then(|f| f.range())
        .expect("field range");
    (lo as f64, hi as f64)
}

fn optics_pairs() -> [(OpticsKind, RefOptics); 4] {
    [
        (
            OpticsKind::EmissionAbsorption,
            RefOptics::EmissionAbsorption,
        ),
        (OpticsKind::Absorption, RefOptics::Absorption),
        (OpticsKind::Emission, RefOptics::Emission),
        (OpticsKind::MaxIntensity, RefOptics::MaxIntensity),
    ]
}

/// A camera at `dist` from `centre` along `dir`, framing a sphere of
/// `radius`: perspective or orthographic.
fn camera_around(centre: V3, dir: V3, dist: f64, radius: f64, perspective: bool) -> Camera {
    let eye = centre + dir.unit() * dist;
    let up = up_for(dir);
    if perspective {
        let fov = 2.0 * (1.15 * radius / dist).atan().to_degrees();
        persp(eye.to_array(), centre.to_array(), up, fov)
    } else {
        ortho(eye.to_array(), centre.to_array(), up, 2.3 * radius)
    }
}

/// Compare the frame of `cam` at `w x h` with the reference on `pixels`:
/// every optical model, thickness and crossings.
#[allow(clippy::too_many_arguments)]
fn compare_pixels(
    label: &str,
    mesh: &Mesh,
    reference: &Reference,
    tf: &TransferFunction,
    cam: Camera,
    w: u32,
    h: u32,
    pixels: &[(u32, u32)],
    all_optics: bool,
) {
    let diag = reference.mesh.diag();
    let view = SpecView::new(&cam, w, h);
    let refs: Vec<PixelRef> = pixels
        .iter()
        .map(|&(i, j)| reference.pixel(&view, i, j))
        .collect();
    let rtf = RefTf::from_core(tf);
    let mut r = Renderer::new(mesh, opts(w, h)).expect("renderer");
    let optics: &[(OpticsKind, RefOptics)] = if all_optics {
        &optics_pairs()
    } else {
        &optics_pairs()[..1]
    };
    for &(kind, rk) in optics {
        let mut t = Tally::new(format!("{label} {kind:?}"));
        render(&mut r, &scene(cam, tf, kind, Quantity::Color), w, h, label);
        for (&(i, j), p) in pixels.iter().zip(&refs) {
            match p.excluded {
                Some(why) => t.exclude(why),
                None => t.color((i, j), r.pixel(i, j), p.value(&rtf, rk)),
            }
        }
        t.finish();
    }
    let mut t = Tally::new(format!("{label} thickness"));
    render(
        &mut r,
        &scene(cam, tf, OpticsKind::EmissionAbsorption, Quantity::Thickness),
        w,
        h,
        label,
    );
    for (&(i, j), p) in pixels.iter().zip(&refs) {
        match p.excluded {
            Some(why) => t.exclude(why),
            None => t.thickness((i, j), r.pixel(i, j)[0], p.trace.thickness, diag),
        }
    }
    t.finish();
    let mut t = Tally::new(format!("{label} crossings"));
    render(
        &mut r,
        &scene(cam, tf, OpticsKind::EmissionAbsorption, Quantity::Crossings),
        w,
        h,
        label,
    );
    for (&(i, j), p) in pixels.iter().zip(&refs) {
        if p.excluded.is_some() {
            continue;
        }
        // In general position the bounds are equal: the exact count.
        if let Some(b) = reference.stable_crossings(p.ray.0, p.ray.1, 1e-9 * diag) {
            t.crossings((i, j), r.pixel(i, j)[0], b);
        }
    }
    t.finish();
}

fn random_pixels(rng: &mut Rng, w: u32, h: u32, n: usize) -> Vec<(u32, u32)> {
    (0..n).map(|_| (rng.below(w), rng.below(h))).collect()
}

fn all_pixels(w: u32, h: u32) -> Vec<(u32, u32)> {
    (0..h).flat_map(|j| (0..w).map(move |i| (i, j))).collect()
}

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

// --------------------------------------------- (a) the demo, random views

#[test]
fn demo_small_random_views_match_reference() {
    let mesh = demo_mesh_sized(DemoSize::Small).unwrap();
    let reference = Reference::new(&mesh);
    let (lo, hi) = bounds_of(&mesh);
    let (slo, shi) = field_range(&mesh);
    let diag = reference.mesh.diag();
    let tf = TransferFunction::auto(slo, shi, diag);
    let centre = (V3::from_array(lo) + V3::from_array(hi)) * 0.5;
    let mut rng = Rng(2024);
    let mut cams = vec![Camera::auto(lo, hi)];
    for k in 0..4 {
        let dir = rng.unit();
        cams.push(camera_around(
            centre,
            dir,
            rng.range(1.2, 3.0) * diag,
            0.5 * diag,
            k % 2 == 0,
        ));
    }
    for (n, cam) in cams.into_iter().enumerate() {
        let (w, h) = (48, 40);
        let px = random_pixels(&mut rng, w, h, 120);
        compare_pixels(
            &format!("demo small view {n}"),
            &mesh,
            &reference,
            &tf,
            cam,
            w,
            h,
            &px,
            true,
        );
    }
}

#[test]
fn demo_default_few_pixels_match_reference() {
    let mesh = demo_mesh_sized(DemoSize::Default).unwrap();
    let reference = Reference::new(&mesh);
    let (lo, hi) = bounds_of(&mesh);
    let (slo, shi) = field_range(&mesh);
    let tf = TransferFunction::auto(slo, shi, reference.mesh.diag());
    let mut rng = Rng(99);
    // Pixels that hit, mostly: the middle of the frame.
    let px: Vec<(u32, u32)> = (0..40)
        .map(|_| (16 + rng.below(32), 16 + rng.below(32)))
        .collect();
    compare_pixels(
        "demo default",
        &mesh,
        &reference,
        &tf,
        Camera::auto(lo, hi),
        64,
        64,
        &px,
        false,
    );
}

// ------------------------------------------------------ (a) real data sets

fn real_data(name: &str, files: &[&str], field: Option<&str>) {
    let Some(dir) = tetcast_tests::data_dir() else {
        eprintln!("skipped: TETCAST_DATA not set");
        return;
    };
    for f in files {
        let p = dir.join(f);
        assert!(
            p.is_file(),
            "{name}: TETCAST_DATA is set but {} is missing",
            p.display()
        );
    }
    let path = dir.join(files[0]);
    let mut mesh = tetcast_core::io::load(&path, &tetcast_core::io::LoadOptions::default())
        .unwrap_or_else(|e| panic!("{name}: cannot load {}: {e}", path.display()));
    if let Some(f) = field {
        assert!(
            mesh.select_field(f),
            "{name}: no field {f:?} among {:?}",
            mesh.field_names()
        );
    }
    let reference = Reference::new(&mesh);
    let (lo, hi) = bounds_of(&mesh);
    let (slo, shi) = field_range(&mesh);
    let tf = TransferFunction::auto(slo, shi, reference.mesh.diag());
    let mut rng = Rng(5);
    let (w, h) = (64, 64);
    // 80 pixels that meet the mesh and 20 anywhere.
    let cam = Camera::auto(lo, hi);
    let view = SpecView::new(&cam, w, h);
    let mut px = random_pixels(&mut rng, w, h, 20);
    for _ in 0..2000 {
        let (i, j) = (rng.below(w), rng.below(h));
        let (o, d) = view.ray(i, j);
        if reference.mesh.trace(o, d).thickness > 0.0 {
            px.push((i, j));
            if px.len() == 100 {
                break;
            }
        }
    }
    assert_eq!(px.len(), 100, "{name}: too few pixels meet the mesh");
    compare_pixels(name, &mesh, &reference, &tf, cam, w, h, &px, true);
}

#[test]
fn real_bluntfin_matches_reference() {
    real_data(
        "bluntfin",
        &["bluntfinxyz.bin", "bluntfinq.bin"],
        Some("density"),
    );
}

#[test]
fn real_comb_matches_reference() {
    real_data("comb", &["combxyz.bin", "combq.bin"], Some("density"));
}

#[test]
fn real_post_matches_reference() {
    real_data(
        "post",
        &["postxyz.bin", "postq.bin"],
        Some("velocity_magnitude"),
    );
}

#[test]
fn real_spx_matches_reference() {
    real_data("spx", &["spx.vtk"], None);
}

// ------------------------------------------------- (d) a whole demo frame

#[test]
fn demo_small_whole_frame_matches_reference() {
    let mesh = demo_mesh_sized(DemoSize::Small).unwrap();
    let reference = Reference::new(&mesh);
    let (lo, hi) = bounds_of(&mesh);
    let (slo, shi) = field_range(&mesh);
    let diag = reference.mesh.diag();
    let tf = TransferFunction::auto(slo, shi, diag);
    let cam = Camera::auto(lo, hi);
    let (w, h) = (64, 64);
    let px = all_pixels(w, h);
    compare_pixels(
        "demo small frame",
        &mesh,
        &reference,
        &tf,
        cam,
        w,
        h,
        &px,
        true,
    );

    // Early ray termination at eps may only drop what is behind a
    // transmittance below eps.
    let view = SpecView::new(&cam, w, h);
    let rtf = RefTf::from_core(&tf);
    let mut r = Renderer::new(&mesh, opts(w, h)).unwrap();
    let eps = 0.05;
    let mut s = scene(cam, &tf, OpticsKind::EmissionAbsorption, Quantity::Color);
    s.eps = Some(eps);
    render(&mut r, &s, w, h, "eps");
    let mut t = Tally::new("demo small early termination");
    let mut hit = 0;
    for (i, j) in px {
        let p = reference.pixel(&view, i, j);
        if p.excluded.is_some() {
            continue;
        }
        let want = p.value(&rtf, RefOptics::EmissionAbsorption);
        let got = r.pixel(i, j);
        hit += (want[3] > 0.5) as usize;
        t.compared += 1;
        let err = (0..4)
            .map(|c| (got[c] as f64 - want[c]).abs())
            .fold(0.0, f64::max);
        t.check(err <= eps + tetcast_tests::COLOR_TOL, || {
            format!("pixel ({i},{j}): {got:?} vs {want:?}")
        });
    }
    assert!(hit > 100, "the frame should have opaque pixels ({hit})");
    t.finish();
}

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

// ---------------------------------------------------- synthetic grids

/// Pixel pitch of the exact axis-aligned views; grid spacings are
/// multiples of it, so pixel centres land on grid lines.
const P: f64 = 0.125;

#[derive(Clone, Debug)]
struct GridCase {
    dims: [usize; 3],
    mult: [u32; 3],
    origin: [i32; 3],
    shear: [i32; 3],
    keep: u8,
    seed: u64,
}

impl GridCase {
    fn grid(&self) -> Grid {
        let cells = (self.dims[0] - 1) * (self.dims[1] - 1) * (self.dims[2] - 1);
        let keep = match self.keep {
            0 => Keep::All,
            1 => Keep::L,
            2 => Keep::U,
            _ => {
                let mut rng = Rng(self.seed);
                let mut m: Vec<bool> = (0..cells).map(|_| rng.f64() < 0.7).collect();
                m[0] = true;
                Keep::Mask(m)
            }
        };
        Grid::new(
            self.dims,
            V3::new(
                self.origin[0] as f64 * P,
                self.origin[1] as f64 * P,
                self.origin[2] as f64 * P,
            ),
            V3::new(
                self.mult[0] as f64 * P,
                self.mult[1] as f64 * P,
                self.mult[2] as f64 * P,
            ),
            self.shear.map(|s| s as f64 * 0.25),
            keep,
        )
    }

    fn mesh(&self, g: &Grid) -> Mesh {
        g.mesh(|p| 0.3 * p.x - 0.2 * p.y + 0.7 * p.z + 0.1)
    }
}

fn grid_case(
    min_dim: usize,
    shear: bool,
    keeps: std::ops::RangeInclusive<u8>,
) -> impl Strategy<Value = GridCase> {
    // Half the cases unsheared.
    let sh = if shear {
        prop_oneof![Just([0i32; 3]), prop::array::uniform3(-2i32..=2)].boxed()
    } else {
        Just([0i32; 3]).boxed()
    };
    (
        prop::array::uniform3(min_dim..=6usize),
        prop::array::uniform3(1u32..=4),
        prop::array::uniform3(-8i32..=8),
        sh,
        keeps,
        any::<u64>(),
    )
        .prop_map(|(dims, mult, origin, shear, keep, seed)| GridCase {
            dims,
            mult,
            origin,
            shear,
            keep,
            seed,
        })
}

/// Run a property with a fixed seed (override with `TETCAST_PROPTEST_SEED`)
/// so CI is reproducible, and without regression files; set
/// `TETCAST_PROPTEST_SCALE` to run more cases.
fn run_prop<S: Strategy>(
    name: &str,
    cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), String>,
) where
    S::Value: std::fmt::Debug,
{
    use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
    let seed: u64 = std::env::var("TETCAST_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
                (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
            })
        });
    let mut bytes = [0u8; 32];
    for (k, b) in bytes.iter_mut().enumerate() {
        *b = (seed >> (8 * (k % 8))) as u8 ^ (k as u8);
    }
    // `TETCAST_PROPTEST_SCALE` multiplies the case counts for a longer hunt.
    let scale: u32 = std::env::var("TETCAST_PROPTEST_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let config = Config {
        cases: cases * scale.max(1),
        failure_persistence: None,
        max_shrink_iters: 256,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &bytes));
    if let Err(e) = runner.run(&strategy, |v| test(v).map_err(TestCaseError::fail)) {
        panic!("{name} (seed {seed}): {e}");
    }
}

/// How crossings are checked in a grid view.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Cross {
    /// Not at all.
    No,
    /// Against the reference of the ray moved by the renderer's symbolic
    /// perturbation (exact geometry only).
    Perturbed,
    /// Against the reference of the ray itself, where its trace is clean.
    Generic,
}

/// Totals of one grid view's comparisons.
#[derive(Default, Debug)]
struct ViewTotals {
    compared: usize,
    /// Pixels whose crossing count was pinned exactly.
    exact: usize,
    hit: usize,
    excluded: usize,
}

/// Render thickness (and crossings) of `cam` over a grid and compare every
/// non-silhouette pixel with the analytic chord (and the crossing count).
fn check_grid_view(
    g: &Grid,
    mesh: &Mesh,
    reference: &Reference,
    cam: Camera,
    w: u32,
    cross: Cross,
) -> Result<ViewTotals, String> {
    let h = w;
    let diag = reference.mesh.diag();
    let view = SpecView::new(&cam, w, h);
    let mut r = Renderer::new(mesh, opts(w, h)).map_err(|e| e.to_string())?;
    let tf = white_tf();
    // One quantity frame, walk failures being an error, as a pixel array.
    let mut frame = |q: Quantity, what: &str| -> Result<Vec<f32>, String> {
        let sc = scene(cam, &tf, OpticsKind::EmissionAbsorption, q);
        let st = r.render(&sc, w, h).map_err(|e| e.to_string())?;
        if st.walk_failures != 0 {
            return Err(format!("{what} frame: {} walk failures", st.walk_failures));
        }
        Ok(all_pixels(w, h)
            .iter()
            .map(|&(i, j)| r.pixel(i, j)[0])
            .collect())
    };
    let thick = frame(Quantity::Thickness, "thickness")?;
    let crossings = if cross == Cross::No {
        vec![]
    } else {
        frame(Quantity::Crossings, "crossings")?
    };
    let mut tot = ViewTotals::default();
    let mut errs = Vec::new();
    for (n, (i, j)) in all_pixels(w, h).into_iter().enumerate() {
        let (o, d) = view.ray(i, j);
        if reference
            .boundary
            .near_silhouette(o, d, view.eye_point(), reference.margin())
        {
            tot.excluded += 1;
            continue;
        }
        tot.compared += 1;
        let want = g.chord(o, d);
        tot.hit += (want > 0.0) as usize;
        let got = thick[n] as f64;
        if !thickness_ok(got, want, diag) {
            errs.push(format!(
                "pixel ({i},{j}) ray {o:?} + t {d:?}: thickness {got}, analytic {want}"
            ));
        }
        let want_c = match cross {
            Cross::No => None,
            Cross::Perturbed => Some(reference.perturbed_crossings(&view, i, j, 1e-7 * diag)),
            Cross::Generic => reference.stable_crossings(o, d, 1e-9 * diag),
        };
        if let Some((lo, hi)) = want_c {
            tot.exact += (lo == hi) as usize;
            let c = crossings[n];
            // Rays through vertices and along edges: the walk counts the
            // segments of positive length only (image-model.md), which are
            // the pieces of the perturbed ray that do not vanish with the
            // perturbation, `lo`.
            let hi = if cross == Cross::Perturbed { lo } else { hi };
            if !(c >= lo as f32 && c <= hi as f32) {
                errs.push(format!(
                    "pixel ({i},{j}) ray {o:?} + t {d:?}: crossings {c}, want {lo}..={hi}"
                ));
            }
        }
    }
    if errs.is_empty() {
        Ok(tot)
    } else {
        let n = errs.len();
        errs.truncate(8);
        Err(format!("{cam:?}: {n} mismatches:\n{}", errs.join("\n")))
    }
}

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

/// A view direction: random, a body or face diagonal, or an axis tilted by
/// 1e-7.
fn view_dir(kind: u8, rng: &mut Rng) -> V3 {
    let s = |rng: &mut Rng| if rng.below(2) == 0 { -1.0 } else { 1.0 };
    match kind {
        0 => rng.unit(),
        1 => V3::new(s(rng), s(rng), s(rng)).unit(),
        2 => {
            let mut v = [s(rng), s(rng), s(rng)];
            v[rng.below(3) as usize] = 0.0;
            V3::from_array(v).unit()
        }
        _ => {
            let mut v = [0.0; 3];
            v[rng.below(3) as usize] = s(rng);
            (V3::from_array(v) + rng.unit() * 1e-7).unit()
        }
    }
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
    let g = Grid::new(
        [6, 4, 3],
        V3::ZERO,
        V3::new(0.25, 0.25, 0.25),
        [0.0; 3],
        Keep::U,
    );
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
    let g = Grid::new(
        [6, 4, 3],
        V3::ZERO,
        V3::new(0.25, 0.25, 0.25),
        [0.0; 3],
        Keep::All,
    );
    eye_inside_case(&g, [0.25, 0.5, 0.25], [1.25, 0.55, 0.25]);
}

#[test]
fn eye_exactly_on_an_interior_edge() {
    // (1) The eye at the centre of the quad face z = 0.25 of cell (0, 2, 0):
    // the midpoint of the quad's diagonal, an edge of six tetrahedra. Its
    // end points are exactly opposite about the eye, so the edge's Plücker
    // coordinates are exactly zero.
    let g = Grid::new(
        [6, 4, 3],
        V3::ZERO,
        V3::new(0.25, 0.25, 0.25),
        [0.0; 3],
        Keep::All,
    );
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
    let g = Grid::new(
        [6, 4, 3],
        V3::ZERO,
        V3::new(0.25, 0.25, 0.25),
        [0.0; 3],
        Keep::All,
    );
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
