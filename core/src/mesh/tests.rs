use super::*;

fn v(i: u32) -> VertId {
    VertId(i)
}

fn two_tets() -> MeshParts {
    // Two tets sharing face (1,2,3).
    MeshParts {
        positions: vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::new(1.0, 1.0, 1.0),
        ],
        tets: vec![[v(0), v(1), v(2), v(3)], [v(4), v(1), v(3), v(2)]],
        fields: vec![Field::new("s", vec![0.0; 5])],
        warnings: vec![],
    }
}

#[test]
fn shared_face_and_outward_boundary() {
    let m = Mesh::new(two_tets()).unwrap();
    let t = m.face_table();
    assert_eq!(t.faces.len(), 7);
    assert_eq!(t.boundary_faces.len(), 6);
    assert_eq!(m.neighbors()[0][0].cell(), Some(TetId(1)));
    assert_eq!(m.neighbors()[1][0].cell(), Some(TetId(0)));
    // Every boundary face's normal points away from its cell's centroid.
    for &f in &t.boundary_faces {
        let [a, b, c] = t.faces[f.idx()].map(|v| m.positions()[v.idx()]);
        let n = (b - a).cross(c - a);
        let cell = t.face_cells[f.idx()][0];
        let cen = m.tet_points(cell).iter().copied().sum::<Vec3>() / 4.0;
        assert!(n.dot(a - cen) > 0.0);
    }
    assert_eq!(m.report().inverted, 0);
    assert!((m.volume() - (1.0 / 6.0 + 1.0 / 3.0)).abs() < 1e-9);
}

#[test]
fn non_manifold_is_an_error() {
    let mut p = two_tets();
    p.positions.push(Vec3::new(-1.0, 2.0, 2.0));
    p.fields[0].values.push(0.0);
    p.tets.push([v(5), v(1), v(2), v(3)]);
    match Mesh::new(p) {
        Err(MeshError::NonManifold { face, count, .. }) => {
            assert_eq!(face, [1, 2, 3]);
            assert_eq!(count, 3);
        }
        other => panic!("expected non-manifold, got {other:?}"),
    }
}

#[test]
fn repeated_vertex_dropped_with_warning() {
    let mut p = two_tets();
    p.tets.push([v(0), v(0), v(1), v(2)]);
    let m = Mesh::new(p).unwrap();
    assert_eq!(m.tet_count(), 2);
    assert_eq!(m.report().dropped_repeated, 1);
    assert_eq!(m.report().warnings.len(), 1);
}

#[test]
fn repeated_tet_dropped_in_any_order() {
    for copies in [1, 2] {
        let mut p = two_tets();
        for _ in 0..copies {
            p.tets.push([v(3), v(1), v(0), v(2)]); // tet 0, reordered
        }
        let m = Mesh::new(p).unwrap();
        assert_eq!(m.tet_count(), 2);
        assert_eq!(m.report().dropped_duplicate, copies);
        assert_eq!(m.boundary().len(), 6);
        assert!(m.report().warnings[0].contains(&copies.to_string()));
    }
}

#[test]
fn non_finite_field_is_named_and_counted() {
    let mut p = two_tets();
    p.fields[0].values[3] = f32::NAN;
    p.fields[0].values[4] = f32::INFINITY;
    let m = Mesh::new(p).unwrap();
    let f = &m.fields()[0];
    assert_eq!(f.non_finite(), 2);
    let e = f.check_finite().unwrap_err().to_string();
    assert!(
        e.contains("point 3") && e.contains("NaN") && e.contains("2 non-finite"),
        "{e}"
    );
}

#[test]
fn bad_input_errors() {
    let mut p = two_tets();
    p.tets.push([v(0), v(1), v(2), v(9)]);
    assert!(matches!(
        Mesh::new(p),
        Err(MeshError::IndexOutOfRange { vertex: 9, .. })
    ));
    let mut p = two_tets();
    p.positions[2].y = f32::NAN;
    assert!(matches!(
        Mesh::new(p),
        Err(MeshError::NonFinite { vertex: 2, .. })
    ));
    let mut p = two_tets();
    p.fields[0].values.pop();
    assert!(matches!(Mesh::new(p), Err(MeshError::FieldLength { .. })));
    let p = MeshParts::default();
    assert_eq!(Mesh::new(p).unwrap_err(), MeshError::Empty);
    let mut p = two_tets();
    p.tets = vec![[v(0), v(0), v(1), v(2)]];
    assert_eq!(Mesh::new(p).unwrap_err(), MeshError::AllRepeated(1));
    let mut p = two_tets();
    p.positions[4] = Vec3::splat(3e38);
    p.positions[0] = Vec3::splat(-3e38);
    assert!(matches!(Mesh::new(p), Err(MeshError::Extent(_))));
}

#[test]
fn same_mesh_whatever_the_thread_count() {
    // 20^3 cubes (40,000 cells), every seventh cell flipped, two cells
    // that repeat a vertex and one repeated cell.
    let n = 21;
    let mut tets = crate::structured::split([n, n, n]);
    for t in tets.iter_mut().step_by(7) {
        t.swap(0, 1);
    }
    tets.push([v(0), v(0), v(1), v(2)]);
    tets.push(tets[5]);
    tets.insert(3, [v(9), v(8), v(9), v(2)]);
    let positions: Vec<Vec3> = (0..n * n * n)
        .map(|i| {
            let (x, y, z) = ((i % n) as f32, ((i / n) % n) as f32, (i / (n * n)) as f32);
            Vec3::new(x + 0.1 * (y * 0.7).sin(), y, z + 0.1 * (x * 0.3).cos())
        })
        .collect();
    let parts = MeshParts {
        fields: vec![Field::new("s", vec![0.0; positions.len()])],
        positions,
        tets,
        warnings: vec![],
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Mesh::new(parts.clone()).unwrap())
    };
    let one = run(1);
    assert_eq!(one.report().dropped_repeated, 2);
    assert_eq!(one.report().dropped_duplicate, 1);
    assert_eq!(one.report().reoriented, 40_000_usize.div_ceil(7));
    for threads in [2, 4] {
        let m = run(threads);
        assert_eq!(m.tets(), one.tets());
        assert_eq!(m.neighbors(), one.neighbors());
        assert_eq!(m.boundary(), one.boundary());
        assert_eq!(m.zero_volume(), one.zero_volume());
        assert_eq!(m.report(), one.report());
    }
}

#[test]
fn volume_is_the_chunked_sum_on_any_thread_count() {
    // 29^3 warped cubes: 121,945 cells, a full volume chunk and a part.
    let n = 30;
    let positions: Vec<Vec3> = (0..n * n * n)
        .map(|i| {
            let (x, y, z) = ((i % n) as f32, ((i / n) % n) as f32, (i / (n * n)) as f32);
            Vec3::new(
                x + 0.2 * (y * 0.7).sin(),
                y * 1.1,
                z + 0.2 * (x * 0.3).cos(),
            )
        })
        .collect();
    let parts = MeshParts {
        positions,
        tets: crate::structured::split([n, n, n]),
        ..Default::default()
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Mesh::new_with(parts.clone(), &Silent).unwrap())
    };
    let one = run(1);
    assert!(one.tet_count() > VOLUME_CHUNK);
    // Independent of the mesh's pass: each cell's volume, summed by chunks.
    let want: f64 = (0..one.tet_count())
        .collect::<Vec<_>>()
        .chunks(VOLUME_CHUNK)
        .map(|c| {
            c.iter()
                .map(|&t| one.tet_volume(TetId(t as u32)))
                .sum::<f64>()
        })
        .sum();
    assert_eq!(one.volume().to_bits(), want.to_bits());
    let plain: f64 = (0..one.tet_count())
        .map(|t| one.tet_volume(TetId(t as u32)))
        .sum();
    assert!((one.volume() - plain).abs() <= 1e-12 * plain);
    let three = run(3);
    assert_eq!(three.volume().to_bits(), one.volume().to_bits());
    assert_eq!(three.bounds(), one.bounds());
    let lo = parts
        .positions
        .iter()
        .fold(Vec3::INFINITY, |a, &p| a.min(p));
    assert_eq!(one.bounds().0, lo);
}

#[test]
fn field_range_takes_the_same_zero_whatever_the_order() {
    let f = Field::new("z", vec![0.0, -0.0, 3.0, f32::NAN, -0.0, 0.0]);
    let (lo, hi) = f.range().unwrap();
    assert!(lo == 0.0 && lo.is_sign_negative());
    assert_eq!(hi, 3.0);
    let g = Field::new("z", vec![-0.0, 0.0, -0.0]);
    let (lo, hi) = g.range().unwrap();
    assert!(lo.is_sign_negative() && hi.is_sign_positive());
    assert_eq!(Field::new("n", vec![f32::NAN]).range(), None);
}

#[test]
fn bounds_take_the_same_zero_whatever_the_thread_count() {
    // x is only ever a zero of either sign, ending on +0: the least is
    // -0 and the greatest +0 by the convention of `least` and `most`,
    // which a fold keeping the last of equal values gets wrong.
    let positions: Vec<Vec3> = (0..200_000)
        .map(|i| {
            let x = if i % 3 == 1 { -0.0 } else { 0.0 };
            Vec3::new(x, i as f32, -(i as f32))
        })
        .collect();
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map(|pool| pool.install(|| bounds(&positions)))
            .ok()
    };
    let one = on(1);
    assert!(one.is_some(), "no thread pool");
    for threads in [2, 3, 7] {
        let (lo, hi, ok) = on(threads).unwrap_or((Vec3::ZERO, Vec3::ZERO, false));
        assert!(ok);
        assert!(
            lo.x == 0.0 && lo.x.is_sign_negative(),
            "{threads} threads: lo {lo}"
        );
        assert!(
            hi.x == 0.0 && hi.x.is_sign_positive(),
            "{threads} threads: hi {hi}"
        );
        assert_eq!(lo.y, 0.0);
        assert_eq!(hi.y, 199_999.0);
        assert_eq!(lo.z, -199_999.0);
        let bits = |v: Vec3| v.to_array().map(f32::to_bits);
        let (lo1, hi1, _) = one.unwrap_or((Vec3::ZERO, Vec3::ZERO, false));
        assert_eq!((bits(lo), bits(hi)), (bits(lo1), bits(hi1)));
    }
}

#[test]
fn flat_tet_is_kept_and_counted() {
    let mut p = two_tets();
    p.positions.push(Vec3::new(0.5, 0.5, 0.0)); // in the plane z = 0 of 0,1,2
    p.fields[0].values.push(0.0);
    p.tets.push([v(0), v(1), v(5), v(2)]);
    // It shares face (0, 1, 2) with tet 0 only, so the mesh stays manifold.
    let m = Mesh::new(p).unwrap();
    assert_eq!(m.report().zero_volume, 1);
    assert!(m.zero_volume()[2]);
}
