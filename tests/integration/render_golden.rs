//! The renderer against the brute-force f64 reference on the demo mesh
//! (random views, a few pixels of the default size, a whole frame) and on
//! the real data sets (`TETCAST_DATA`).

use crate::render::*;
use tetcast_core::demo::{demo_mesh_sized, DemoSize};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::{OpticsKind, Quantity, Renderer};
use tetcast_tests::camera::SpecView;
use tetcast_tests::{RefOptics, RefTf, Rng, Tally, V3};

// --------------------------------------------- (a) the demo, random views

#[test]
fn demo_small_random_views_match_reference() {
    let mesh = demo_mesh_sized(DemoSize::Small).unwrap();
    let g = Golden::new(&mesh);
    let diag = g.reference.mesh.diag();
    let centre = (V3::from_array(g.lo) + V3::from_array(g.hi)) * 0.5;
    let mut rng = Rng(2024);
    let mut cams = vec![Camera::auto(g.lo, g.hi)];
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
        g.compare(&format!("demo small view {n}"), cam, (w, h), &px, true);
    }
}

#[test]
fn demo_default_few_pixels_match_reference() {
    let mesh = demo_mesh_sized(DemoSize::Default).unwrap();
    let g = Golden::new(&mesh);
    let mut rng = Rng(99);
    // Pixels that hit, mostly: the middle of the frame.
    let px: Vec<(u32, u32)> = (0..40)
        .map(|_| (16 + rng.below(32), 16 + rng.below(32)))
        .collect();
    g.compare(
        "demo default",
        Camera::auto(g.lo, g.hi),
        (64, 64),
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
    let g = Golden::new(&mesh);
    let mut rng = Rng(5);
    let (w, h) = (64, 64);
    // 80 pixels that meet the mesh and 20 anywhere.
    let cam = Camera::auto(g.lo, g.hi);
    let view = SpecView::new(&cam, w, h);
    let mut px = random_pixels(&mut rng, w, h, 20);
    for _ in 0..2000 {
        let (i, j) = (rng.below(w), rng.below(h));
        let (o, d) = view.ray(i, j);
        if g.reference.mesh.trace(o, d).thickness > 0.0 {
            px.push((i, j));
            if px.len() == 100 {
                break;
            }
        }
    }
    assert_eq!(px.len(), 100, "{name}: too few pixels meet the mesh");
    g.compare(name, cam, (w, h), &px, true);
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
    let g = Golden::new(&mesh);
    let cam = Camera::auto(g.lo, g.hi);
    let (w, h) = (64, 64);
    let px = all_pixels(w, h);
    g.compare("demo small frame", cam, (w, h), &px, true);

    // Early ray termination at eps may only drop what is behind a
    // transmittance below eps.
    let view = SpecView::new(&cam, w, h);
    let rtf = RefTf::from_core(&g.tf);
    let mut r = Renderer::new(&mesh, opts(w, h)).unwrap();
    let eps = 0.05;
    let mut s = scene(cam, &g.tf, OpticsKind::EmissionAbsorption, Quantity::Color);
    s.eps = Some(eps);
    render(&mut r, &s, w, h, "eps");
    let mut t = Tally::new("demo small early termination");
    let mut hit = 0;
    for (i, j) in px {
        let p = g.reference.pixel(&view, i, j);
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
