//! The renderer against independent truths: the brute-force f64 reference
//! (`tetcast_tests::reference`), analytic chords and integrals of synthetic
//! grids, and invariants (determinism). This file is the tests' shared
//! harness (scenes, a checked frame, pixel comparison against the
//! reference, the synthetic-grid cases and their view check); the tests
//! are split by what they hold the renderer to:
//!
//! * `render_reference`: the reference and the spec's camera rays against
//!   closed forms, so the truth the others use is itself checked;
//! * `render_golden`: the demo and the real data sets against the
//!   reference, pixel by pixel and as a whole frame;
//! * `render_determinism`: frames bit-identical across threads and modes;
//! * `render_grids`: synthetic grids seen along axes, obliquely and in
//!   perspective, against their analytic chords and crossing counts;
//! * `render_eye`: the eye inside the mesh, on its vertices, edges and
//!   faces, and faces crossing the eye plane;
//! * `render_analytic`: the optics against closed forms and quadrature.
//!
//! Every comparison leaves out only the pixels the image model allows: those
//! whose ray passes within `1e-6` of the bounding-box diagonal of a
//! silhouette edge (`tetcast_tests::silhouette` states the rule), and, on
//! real data, rays through overlapping inverted cells, where the integral is
//! not defined.

use proptest::prelude::*;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{FrameStats, OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;
use tetcast_tests::camera::{ortho, persp, up_for, SpecView};
use tetcast_tests::compare::{thickness_ok, PixelRef};
use tetcast_tests::grid::{Grid, Keep};
use tetcast_tests::{RefOptics, RefTf, Reference, Rng, Tally, V3};

// ---------------------------------------------------------------- helpers

pub(crate) fn opts(w: u32, h: u32) -> RenderOptions {
    RenderOptions {
        threads: 2,
        max_width: w,
        max_height: h,
        ..Default::default()
    }
}

pub(crate) fn scene(
    camera: Camera,
    tf: &TransferFunction,
    optics: OpticsKind,
    quantity: Quantity,
) -> Scene {
    Scene {
        camera,
        tf: tf.clone(),
        optics,
        quantity,
        eps: None,
    }
}

pub(crate) fn white_tf() -> TransferFunction {
    TransferFunction::from_points(&[[0.0, 1.0, 1.0, 1.0, 1.0]]).unwrap()
}

/// Render and check the walk never failed.
pub(crate) fn render(r: &mut Renderer, s: &Scene, w: u32, h: u32, what: &str) -> FrameStats {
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

pub(crate) fn bounds_of(m: &Mesh) -> ([f64; 3], [f64; 3]) {
    let (lo, hi) = m.bounds();
    (
        [lo.x as f64, lo.y as f64, lo.z as f64],
        [hi.x as f64, hi.y as f64, hi.z as f64],
    )
}

pub(crate) fn field_range(m: &Mesh) -> (f64, f64) {
    let (lo, hi) = m
        .active_field()
        .and_then(|f| f.range())
        .expect("field range");
    (lo as f64, hi as f64)
}

pub(crate) fn optics_pairs() -> [(OpticsKind, RefOptics); 4] {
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
pub(crate) fn camera_around(
    centre: V3,
    dir: V3,
    dist: f64,
    radius: f64,
    perspective: bool,
) -> Camera {
    let eye = centre + dir.unit() * dist;
    let up = up_for(dir);
    if perspective {
        let fov = 2.0 * (1.15 * radius / dist).atan().to_degrees();
        persp(eye.to_array(), centre.to_array(), up, fov)
    } else {
        ortho(eye.to_array(), centre.to_array(), up, 2.3 * radius)
    }
}

/// A mesh with what every comparison of it against the reference starts
/// from: its f64 reference, its box and the automatic transfer function of
/// its active field.
pub(crate) struct Golden<'m> {
    pub(crate) mesh: &'m Mesh,
    pub(crate) reference: Reference,
    pub(crate) lo: [f64; 3],
    pub(crate) hi: [f64; 3],
    pub(crate) tf: TransferFunction,
}

impl<'m> Golden<'m> {
    pub(crate) fn new(mesh: &'m Mesh) -> Self {
        let reference = Reference::new(mesh);
        let (lo, hi) = bounds_of(mesh);
        let (slo, shi) = field_range(mesh);
        let tf = TransferFunction::auto(slo, shi, reference.mesh.diag());
        Golden {
            mesh,
            reference,
            lo,
            hi,
            tf,
        }
    }

    /// Compare the frame of `cam` at `w x h` with the reference on
    /// `pixels`: every optical model (or emission-absorption only, without
    /// `all_optics`), thickness and crossings.
    pub(crate) fn compare(
        &self,
        label: &str,
        cam: Camera,
        (w, h): (u32, u32),
        pixels: &[(u32, u32)],
        all_optics: bool,
    ) {
        let (mesh, reference, tf) = (self.mesh, &self.reference, &self.tf);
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
}

pub(crate) fn random_pixels(rng: &mut Rng, w: u32, h: u32, n: usize) -> Vec<(u32, u32)> {
    (0..n).map(|_| (rng.below(w), rng.below(h))).collect()
}

pub(crate) fn all_pixels(w: u32, h: u32) -> Vec<(u32, u32)> {
    (0..h).flat_map(|j| (0..w).map(move |i| (i, j))).collect()
}

// ---------------------------------------------------- synthetic grids

/// Pixel pitch of the exact axis-aligned views; grid spacings are
/// multiples of it, so pixel centres land on grid lines.
pub(crate) const P: f64 = 0.125;

#[derive(Clone, Debug)]
pub(crate) struct GridCase {
    pub(crate) dims: [usize; 3],
    pub(crate) mult: [u32; 3],
    pub(crate) origin: [i32; 3],
    pub(crate) shear: [i32; 3],
    pub(crate) keep: u8,
    pub(crate) seed: u64,
}

impl GridCase {
    pub(crate) fn grid(&self) -> Grid {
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

    pub(crate) fn mesh(&self, g: &Grid) -> Mesh {
        g.mesh(|p| 0.3 * p.x - 0.2 * p.y + 0.7 * p.z + 0.1)
    }
}

pub(crate) fn grid_case(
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
pub(crate) fn run_prop<S: Strategy>(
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
pub(crate) enum Cross {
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
pub(crate) struct ViewTotals {
    pub(crate) compared: usize,
    /// Pixels whose crossing count was pinned exactly.
    pub(crate) exact: usize,
    pub(crate) hit: usize,
    pub(crate) excluded: usize,
}

/// Render thickness (and crossings) of `cam` over a grid and compare every
/// non-silhouette pixel with the analytic chord (and the crossing count).
pub(crate) fn check_grid_view(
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

/// A view direction: random, a body or face diagonal, or an axis tilted by
/// 1e-7.
pub(crate) fn view_dir(kind: u8, rng: &mut Rng) -> V3 {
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
