//! Levels of detail against their definitions: the clustering's target,
//! boundary preservation, ghosts outside the mesh, the Delaunay property by
//! exact predicates (checked from the cells alone, not the builder's
//! adjacency), conforming levels that render with no walk failure, and the
//! cache file's round trip and corruption checks.

use std::collections::HashMap;
use tetcast_core::demo::{demo_mesh_sized, DemoSize};
use tetcast_core::lod::delaunay::{insphere, orient, Delaunay};
use tetcast_core::lod::{self, cache, LodOptions, Origin};
use tetcast_core::progress::Silent;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{OpticsKind, Quantity, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;

fn small() -> Mesh {
    demo_mesh_sized(DemoSize::Small).expect("demo mesh")
}

fn render_ok(m: &Mesh, size: u32, what: &str) {
    let (lo, hi) = m.bounds();
    let values = &m.active_field().expect("field").values;
    let scene = Scene {
        camera: Camera::auto(lo.as_dvec3().to_array(), hi.as_dvec3().to_array()),
        tf: TransferFunction::auto_from_values(values, m.diagonal() as f64),
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    };
    let mut r = Renderer::new(
        m,
        RenderOptions {
            threads: 2,
            max_width: size,
            max_height: size,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{what}: {e}"));
    let st = r
        .render(&scene, size, size)
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_eq!(st.walk_failures, 0, "{what}: {st:?}");
    assert!(st.rays_hit > 0, "{what}: nothing hit");
}

/// Every interior face of the cells is locally Delaunay (the opposite vertex
/// of the neighbour is not strictly inside the circumsphere), faces are
/// shared by at most two cells, and every cell is positive. Adjacency is
/// rebuilt here from the cells.
fn assert_delaunay(pts: &[[f64; 3]], tets: &[[u32; 4]]) {
    let mut faces: HashMap<[u32; 3], Vec<(usize, u32)>> = HashMap::new();
    for (i, t) in tets.iter().enumerate() {
        let q = t.map(|v| pts[v as usize]);
        assert!(
            orient(q[0], q[1], q[2], q[3]) > 0.0,
            "cell {i} not positive"
        );
        for k in 0..4 {
            let mut f = [t[(k + 1) % 4], t[(k + 2) % 4], t[(k + 3) % 4]];
            f.sort_unstable();
            faces.entry(f).or_default().push((i, t[k]));
        }
    }
    for (f, cells) in &faces {
        assert!(cells.len() <= 2, "face {f:?} in {} cells", cells.len());
        if let [(a, va), (b, vb)] = cells[..] {
            assert_ne!(va, vb, "face {f:?}: both cells on one side");
            for (c, v) in [(a, vb), (b, va)] {
                let q = tets[c].map(|x| pts[x as usize]);
                let s = insphere(q[0], q[1], q[2], q[3], pts[v as usize]);
                assert!(s <= 0.0, "cell {c}: vertex {v} strictly inside");
            }
        }
    }
}

fn volume(pts: &[[f64; 3]], tets: &[[u32; 4]]) -> f64 {
    lod::delaunay::cells_volume(pts, tets.iter().copied())
}

use tetcast_tests::vec::Rng;

#[test]
fn delaunay_random_points_fill_their_box_hull() {
    let mut r = Rng(2024);
    let mut pts: Vec<[f64; 3]> = (0..2000).map(|_| [r.f64(), r.f64(), r.f64()]).collect();
    // The eight corners make the hull the unit box.
    for c in 0..8 {
        pts.push([(c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64]);
    }
    let d = Delaunay::new(&pts).expect("delaunay");
    let tets: Vec<[u32; 4]> = d.tets().collect();
    assert_delaunay(&pts, &tets);
    assert!((volume(&pts, &tets) - 1.0).abs() < 1e-12);
}

#[test]
fn delaunay_grid_points_with_duplicates() {
    let mut pts = Vec::new();
    for i in 0..8 {
        for j in 0..6 {
            for k in 0..5 {
                pts.push([i as f64 * 0.25, j as f64, k as f64 * 0.5]);
            }
        }
    }
    let n = pts.len();
    for i in (0..n).step_by(3) {
        pts.push(pts[i]);
    }
    let d = Delaunay::new(&pts).expect("delaunay");
    assert_eq!(d.duplicates(), n.div_ceil(3));
    let tets: Vec<[u32; 4]> = d.tets().collect();
    assert_delaunay(&pts, &tets);
    let v = volume(&pts, &tets);
    assert!((v - 1.75 * 5.0 * 2.0).abs() < 1e-12, "{v}");
    // Every distinct point is a vertex.
    let mut used = vec![false; pts.len()];
    tets.iter().flatten().for_each(|&x| used[x as usize] = true);
    assert_eq!(used.iter().filter(|&&u| u).count(), n);
}

#[test]
fn delaunay_cospherical_points() {
    // 24 points of the unit sphere with exact coordinates (3-4-5 triples),
    // plus its centre: every cell's circumsphere is the same sphere or goes
    // through the centre.
    let mut pts = vec![[0.0, 0.0, 0.0]];
    for &(a, b) in &[(0.6, 0.8), (0.8, 0.6), (1.0, 0.0)] {
        for s in 0..4 {
            let sa = if s & 1 == 0 { a } else { -a };
            let sb = if s & 2 == 0 { b } else { -b };
            pts.push([sa, sb, 0.0]);
            pts.push([0.0, sa, sb]);
            pts.push([sb, 0.0, sa]);
        }
    }
    let d = Delaunay::new(&pts).expect("delaunay");
    let tets: Vec<[u32; 4]> = d.tets().collect();
    assert_delaunay(&pts, &tets);
    let hv = lod::delaunay::hull_volume(&pts, &d.hull_faces());
    assert!((volume(&pts, &tets) - hv).abs() < 1e-12);
    assert!(d.on_hull()[1..].iter().all(|&b| b));
    assert!(!d.on_hull()[0]);
}

#[test]
fn demo_pyramid_levels_are_conforming_and_render() {
    let m = small();
    let opts = LodOptions::default();
    let p = lod::build_pyramid(&m, &opts, &Silent).expect("pyramid");
    assert_eq!(p.len(), 5);
    let bv = &m.boundary_vertex();
    let key = |v: glam::Vec3| v.to_array().map(f32::to_bits);
    let interior: Vec<[f64; 3]> = (0..m.vertex_count())
        .filter(|&v| !bv[v])
        .map(|v| m.positions()[v].as_dvec3().to_array())
        .collect();
    let diag = m.diagonal() as f64;
    let mut within = 0;
    for l in p.levels() {
        within += l.stats.within_tolerance as usize;
        let s = &l.stats;
        // The clustering reaches S within 1%, or, where the counts of the
        // demo's regular legs jump past the target, the closest count: no
        // radius of a fine sweep does better.
        if s.within_tolerance {
            assert!(s.interior_reached.abs_diff(s.interior_target) * 100 <= s.interior_target);
        } else {
            let best = (1..=3000)
                .map(|i| lod::cluster::count_regions(&interior, i as f64 * diag / 6000.0))
                .map(|c| c.abs_diff(s.interior_target))
                .min()
                .unwrap_or(usize::MAX);
            assert!(
                s.interior_reached.abs_diff(s.interior_target) <= best,
                "{s:?}: a sweep got within {best}"
            );
            eprintln!(
                "level {}%: {} regions for S = {} (closest reachable)",
                s.percent, s.interior_reached, s.interior_target
            );
        }
        assert_eq!(s.removed_hole_tets, 0, "{s:?}");
        assert!((s.coverage - 1.0).abs() < 1e-9, "{s:?}");
        // Boundary vertices survive exactly, with every field.
        let at: HashMap<[u32; 3], usize> = l
            .mesh
            .positions()
            .iter()
            .enumerate()
            .map(|(i, &q)| (key(q), i))
            .collect();
        for v in (0..m.vertex_count()).filter(|&v| bv[v]) {
            let i = *at
                .get(&key(m.positions()[v]))
                .expect("boundary vertex lost");
            for (f, g) in m.fields().iter().zip(l.mesh.fields()) {
                assert_eq!(f.values[v].to_bits(), g.values[i].to_bits());
            }
        }
        // The boundary surface is the original one as a surface: the same
        // vertices and the same area (coplanar quads of the grid's boundary
        // may be split along the other diagonal), and the same volume.
        let surf = |mesh: &Mesh| {
            let t = mesh.face_table();
            let mut vs: Vec<[u32; 3]> = Vec::new();
            let mut area = 0.0f64;
            for f in &t.boundary_faces {
                let q = t.faces[f.idx()].map(|v| mesh.positions()[v.idx()].as_dvec3());
                area += 0.5 * (q[1] - q[0]).cross(q[2] - q[0]).length();
                vs.extend(t.faces[f.idx()].map(|v| key(mesh.positions()[v.idx()])));
            }
            vs.sort_unstable();
            vs.dedup();
            (vs, area)
        };
        let (va, aa) = surf(&l.mesh);
        let (vb, ab) = surf(&m);
        assert!(va == vb, "level {}%: boundary vertices changed", s.percent);
        assert!(
            (aa - ab).abs() <= 1e-9 * ab,
            "level {}%: area {aa} vs {ab}",
            s.percent
        );
        render_ok(&l.mesh, 48, &format!("level {}%", s.percent));
    }
    assert!(within >= 3, "only {within} of 4 levels within 1%");
}

#[test]
fn demo_ghosts_lie_outside_the_mesh() {
    let m = small();
    let g = lod::ghost_vertices(&m, &LodOptions::default()).expect("ghosts");
    assert!(
        g.concave > 0 && !g.points.is_empty(),
        "the bent duct has concave vertices"
    );
    // Independent point-in-mesh: every cell, exact orientation.
    let tets: Vec<[[f64; 3]; 4]> = (0..m.tet_count())
        .map(|t| {
            m.tet_points(tetcast_core::TetId(t as u32))
                .map(|p| p.as_dvec3().to_array())
        })
        .collect();
    for p in &g.points {
        let inside = tets.iter().any(|q| {
            orient(*p, q[1], q[2], q[3]) >= 0.0
                && orient(q[0], *p, q[2], q[3]) >= 0.0
                && orient(q[0], q[1], *p, q[3]) >= 0.0
                && orient(q[0], q[1], q[2], *p) >= 0.0
        });
        assert!(!inside, "ghost {p:?} is inside the mesh");
    }
}

// The host's `simplify` feature turns on core's.
#[cfg(feature = "simplify")]
#[test]
fn demo_simplified_boundary_levels_render() {
    let m = small();
    let opts = LodOptions {
        levels: vec![50.0, 90.0],
        simplify_boundary: true,
        ..LodOptions::default()
    };
    let p = lod::build_pyramid(&m, &opts, &Silent).expect("pyramid");
    for l in p.levels() {
        let s = &l.stats;
        assert!(s.boundary_vertices < m.boundary_vertex_count(), "{s:?}");
        assert!(s.coverage > 0.8 && s.coverage < 1.0 + 1e-9, "{s:?}");
        render_ok(&l.mesh, 48, &format!("boundary-simplified {}%", s.percent));
    }
}

#[test]
fn cache_round_trips_and_rejects_corruption() {
    let m = small();
    let opts = LodOptions {
        levels: vec![75.0],
        ..LodOptions::default()
    };
    let dir = std::env::temp_dir().join(format!("tetcast-lod-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("demo.lod");
    let (p, o) = lod::load_or_build(&m, &opts, &path, &Silent).expect("build");
    assert_eq!(o, Origin::BuiltMissing);
    let bytes = std::fs::read(&path).expect("written");
    assert_eq!(cache::encode(&p), bytes);
    // Second run: loaded, bit-identical.
    let (q, o) = lod::load_or_build(&m, &opts, &path, &Silent).expect("load");
    assert_eq!(o, Origin::Cached);
    assert_eq!(cache::encode(&q), bytes);
    assert_eq!(
        q.levels()[0].mesh.positions(),
        p.levels()[0].mesh.positions()
    );
    assert_eq!(q.levels()[0].mesh.tets(), p.levels()[0].mesh.tets());
    // Any flipped byte is caught.
    for at in [
        0,
        9,
        13,
        40,
        bytes.len() / 2,
        bytes.len() - 20,
        bytes.len() - 1,
    ] {
        let mut b = bytes.clone();
        b[at] ^= 0x10;
        assert!(cache::decode(&b).is_err(), "flip at {at} accepted");
    }
    // Any truncation is caught.
    for len in [0, 7, 20, bytes.len() / 3, bytes.len() - 1] {
        assert!(
            cache::decode(&bytes[..len]).is_err(),
            "truncation to {len} accepted"
        );
    }
    // A corrupt file on disk is rebuilt, not trusted.
    let mut b = bytes.clone();
    let mid = b.len() / 2;
    b[mid] ^= 1;
    std::fs::write(&path, &b).expect("corrupt");
    let (_, o) = lod::load_or_build(&m, &opts, &path, &Silent).expect("rebuild");
    assert!(matches!(o, Origin::BuiltRejected(_)), "{o:?}");
    // The rebuilt file holds the same levels (only the build times differ).
    let r = cache::decode(&std::fs::read(&path).expect("rewritten")).expect("valid");
    assert_eq!(
        r.levels()[0].mesh.positions(),
        p.levels()[0].mesh.positions()
    );
    assert_eq!(r.levels()[0].mesh.tets(), p.levels()[0].mesh.tets());
    assert_eq!(r.levels()[0].mesh.fields(), p.levels()[0].mesh.fields());
    // Changed input: rebuilt.
    let other = LodOptions {
        ghost_offset: 0.05,
        ..opts.clone()
    };
    let (_, o) = lod::load_or_build(&m, &other, &path, &Silent).expect("rebuild");
    assert_eq!(o, Origin::BuiltStale);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn real_data_levels_render() {
    let Some(dir) = tetcast_tests::data_dir() else {
        eprintln!("skipped: TETCAST_DATA not set");
        return;
    };
    for (file, field) in [("spx.vtk", "scalars"), ("bluntfinxyz.bin", "density")] {
        let path = dir.join(file);
        let mut m =
            tetcast_core::io::load(&path, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(m.select_field(field), "{file}: no field {field}");
        let l = lod::build_level(&m, 75.0, &LodOptions::default())
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        eprintln!("{file}: {:?}", l.stats);
        // Within 1% of the target, or (regular grids, where the count jumps
        // with R) the closest count the radius search found, which must still
        // be within 5%.
        let (got, want) = (
            l.stats.interior_reached as f64,
            l.stats.interior_target as f64,
        );
        assert!(
            l.stats.within_tolerance || (got - want).abs() <= 0.05 * want,
            "{file}: {got} interior vertices for a target of {want}"
        );
        assert!(l.stats.coverage > 0.95, "{file}: {:?}", l.stats);
        render_ok(&l.mesh, 64, file);
    }
}

/// `--lod N` with no pyramid in the cache builds that level alone into a
/// file of its own (one level, N's percentage), loads it from there next
/// time, and it is the same level as the whole pyramid's, byte for byte.
#[test]
fn a_level_asked_for_alone_is_built_alone_and_cached() {
    use std::process::Command;
    let d = std::env::temp_dir().join(format!("tetcast-lod-demand-{}", std::process::id()));
    let cache = d.join("cache");
    std::fs::create_dir_all(&cache).expect("temp dir");
    let run = |args: &[&std::ffi::OsStr]| {
        let out = Command::new(crate::tetcast())
            .args(args)
            .env("TETCAST_CACHE", &cache)
            .output()
            .expect("run tetcast");
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    let os = |s: &str| std::ffi::OsString::from(s);
    let xyz = d.join("gridxyz.bin");
    run(&[
        &os("gen"),
        &os("--dims"),
        &os("9x8x7"),
        &os("--out"),
        xyz.as_os_str(),
    ]);
    let alone = d.join("alone.vtu");
    run(&[
        &os("convert"),
        xyz.as_os_str(),
        &os("--lod"),
        &os("3"),
        &os("--out"),
        alone.as_os_str(),
    ]);
    let files: Vec<_> = std::fs::read_dir(&cache)
        .expect("cache")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "lod"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let info = run(&[&os("lod"), &os("info"), files[0].as_os_str()]);
    let table = String::from_utf8_lossy(&info.stdout);
    assert!(
        table
            .lines()
            .any(|l| l.trim_start().starts_with("1    75%")),
        "{table}"
    );
    assert!(
        !table.lines().any(|l| l.trim_start().starts_with("2 ")),
        "{table}"
    );
    // Next time it comes from the cache.
    let again = run(&[&os("info"), xyz.as_os_str(), &os("--lod"), &os("3")]);
    assert!(String::from_utf8_lossy(&again.stderr).contains("levels loaded from"));
    // The whole pyramid's level 3 is the same mesh.
    let full = d.join("full.lod");
    run(&[
        &os("lod"),
        &os("build"),
        xyz.as_os_str(),
        &os("--out"),
        full.as_os_str(),
    ]);
    let whole = d.join("whole.vtu");
    run(&[
        &os("convert"),
        xyz.as_os_str(),
        &os("--lod"),
        &os("3"),
        &os("--lod-file"),
        full.as_os_str(),
        &os("--out"),
        whole.as_os_str(),
    ]);
    assert_eq!(
        std::fs::read(&alone).expect("alone"),
        std::fs::read(&whole).expect("whole")
    );
    std::fs::remove_dir_all(&d).ok();
}
