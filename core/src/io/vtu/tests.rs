use super::*;
use crate::io::compare::describe;
use ::base64::engine::general_purpose::STANDARD;
use ::base64::Engine;
use std::io::Write;

fn p() -> &'static Path {
    Path::new("t.vtu")
}

/// Arrays of a two-tetrahedron mesh: points, connectivity, offsets,
/// types, and a scalar, as little-endian bytes.
type Arr = (&'static str, &'static str, &'static str, Vec<u8>, String);

fn arrays() -> Vec<Arr> {
    let pts: [f32; 15] = [0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1., 1., 1., 1.];
    let conn: [i64; 8] = [0, 1, 2, 3, 4, 1, 3, 2];
    let offs: [i32; 2] = [4, 8];
    let types: [u8; 2] = [10, 10];
    let s: [f64; 5] = [0.5, 1.5, 2.5, 3.5, 4.5];
    let le = |v: &[u8]| v.to_vec();
    let join = |v: Vec<String>| v.join(" ");
    vec![
        (
            "Points",
            "Float32",
            "NumberOfComponents=\"3\"",
            pts.iter().flat_map(|v| v.to_le_bytes()).collect(),
            join(pts.iter().map(|v| v.to_string()).collect()),
        ),
        (
            "connectivity",
            "Int64",
            "",
            conn.iter().flat_map(|v| v.to_le_bytes()).collect(),
            join(conn.iter().map(|v| v.to_string()).collect()),
        ),
        (
            "offsets",
            "Int32",
            "",
            offs.iter().flat_map(|v| v.to_le_bytes()).collect(),
            join(offs.iter().map(|v| v.to_string()).collect()),
        ),
        ("types", "UInt8", "", le(&types), "10 10".into()),
        (
            "s",
            "Float64",
            "",
            s.iter().flat_map(|v| v.to_le_bytes()).collect(),
            join(s.iter().map(|v| v.to_string()).collect()),
        ),
    ]
}

thread_local! {
    /// Whether the test files are written big-endian.
    static BIG: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn header(n: usize, word64: bool) -> Vec<u8> {
    let mut b = if word64 {
        (n as u64).to_le_bytes().to_vec()
    } else {
        (n as u32).to_le_bytes().to_vec()
    };
    if BIG.get() {
        b.reverse();
    }
    b
}

/// Little-endian elements of the type named `ty` in the test files'
/// byte order.
fn ordered(ty: &str, bytes: &[u8]) -> Vec<u8> {
    let size = match ty {
        "Float64" | "Int64" | "UInt64" => 8,
        "UInt8" | "Int8" => 1,
        _ => 4,
    };
    if !BIG.get() {
        return bytes.to_vec();
    }
    bytes
        .chunks(size)
        .flat_map(|c| c.iter().rev().copied().collect::<Vec<_>>())
        .collect()
}

/// Compression framing: header words and compressed blocks of `block`
/// bytes each.
fn compress(data: &[u8], word64: bool, block: usize) -> (Vec<u8>, Vec<u8>) {
    let chunks: Vec<&[u8]> = data.chunks(block).collect();
    let mut head = header(chunks.len(), word64);
    head.extend(header(block, word64));
    head.extend(header(data.len() % block, word64));
    let mut body = Vec::new();
    for c in &chunks {
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(c).unwrap();
        let z = z.finish().unwrap();
        head.extend(header(z.len(), word64));
        body.extend(z);
    }
    (head, body)
}

#[derive(Clone, Copy)]
enum Mode {
    Ascii,
    Inline { z: bool, w64: bool },
    Appended { z: bool, b64: bool, w64: bool },
}

fn file(mode: Mode) -> Vec<u8> {
    file_of(mode, &arrays(), 5, 2, 16)
}

/// A file of `arrs` (points, connectivity, offsets, types, then point
/// arrays) for `np` points and `nc` cells, zlib blocks of `block` bytes.
fn file_of(mode: Mode, arrs: &[Arr], np: usize, nc: usize, block: usize) -> Vec<u8> {
    let (z, w64) = match mode {
        Mode::Ascii => (false, false),
        Mode::Inline { z, w64 } | Mode::Appended { z, w64, .. } => (z, w64),
    };
    let mut appended: Vec<u8> = Vec::new();
    let mut xml = |name: &str, ty: &str, extra: &str, bytes: &[u8], text: &str| -> String {
        let bytes = &ordered(ty, bytes)[..];
        let enc = |bytes: &[u8]| -> (Vec<u8>, Vec<u8>) {
            if z {
                compress(bytes, w64, block)
            } else {
                (header(bytes.len(), w64), bytes.to_vec())
            }
        };
        match mode {
            Mode::Ascii => format!(
                "<DataArray type=\"{ty}\" Name=\"{name}\" {extra} format=\"ascii\">\n{text}\n</DataArray>\n"
            ),
            Mode::Inline { .. } => {
                let (h, d) = enc(bytes);
                // VTK encodes the compression header apart from the data.
                let b = if z {
                    format!("{}{}", STANDARD.encode(h), STANDARD.encode(d))
                } else {
                    STANDARD.encode([h, d].concat())
                };
                format!(
                    "<DataArray type=\"{ty}\" Name=\"{name}\" {extra} format=\"binary\">\n  {b}\n</DataArray>\n"
                )
            }
            Mode::Appended { b64, .. } => {
                let (h, d) = enc(bytes);
                let off = appended.len();
                if b64 {
                    appended.extend(STANDARD.encode(h).bytes());
                    appended.extend(STANDARD.encode(d).bytes());
                } else {
                    appended.extend(h);
                    appended.extend(d);
                }
                format!(
                    "<DataArray type=\"{ty}\" Name=\"{name}\" {extra} format=\"appended\" offset=\"{off}\"/>\n"
                )
            }
        }
    };
    let da: Vec<String> = arrs
        .iter()
        .map(|(n, t, e, b, s)| xml(n, t, e, b, s))
        .collect();
    let point_data: String = da.iter().skip(4).cloned().collect();
    let comp = if z {
        " compressor=\"vtkZLibDataCompressor\""
    } else {
        ""
    };
    let ht = if w64 { "UInt64" } else { "UInt32" };
    let order = if BIG.get() {
        "BigEndian"
    } else {
        "LittleEndian"
    };
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"{order}\" header_type=\"{ht}\"{comp}>\n\
         <UnstructuredGrid>\n<Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">\n\
         <PointData Scalars=\"s\">\n{}</PointData>\n<CellData><DataArray type=\"Int32\" Name=\"c\" format=\"ascii\">1 2</DataArray></CellData>\n\
         <Points>\n{}</Points>\n<Cells>\n{}{}{}</Cells>\n</Piece>\n</UnstructuredGrid>\n",
        point_data, da[0], da[1], da[2], da[3]
    )
    .into_bytes();
    if let Mode::Appended { b64, .. } = mode {
        s.extend_from_slice(
            format!(
                "<AppendedData encoding=\"{}\">\n   _",
                if b64 { "base64" } else { "raw" }
            )
            .as_bytes(),
        );
        s.extend_from_slice(&appended);
        s.extend_from_slice(b"\n</AppendedData>\n");
    }
    s.extend_from_slice(b"</VTKFile>\n");
    s
}

fn all_modes() -> Vec<Mode> {
    let mut v = vec![Mode::Ascii];
    for z in [false, true] {
        for w64 in [false, true] {
            v.push(Mode::Inline { z, w64 });
            for b64 in [false, true] {
                v.push(Mode::Appended { z, b64, w64 });
            }
        }
    }
    v
}

#[test]
fn every_encoding_reads_the_same() {
    for mode in all_modes() {
        let f = file(mode);
        let parts =
            parse(p(), &f).unwrap_or_else(|e| panic!("{e}\n{}", String::from_utf8_lossy(&f)));
        assert_eq!(parts.positions.len(), 5);
        assert_eq!(parts.positions[4], Vec3::ONE);
        assert_eq!(parts.tets[1], [VertId(4), VertId(1), VertId(3), VertId(2)]);
        assert_eq!(parts.fields.len(), 1);
        assert_eq!(parts.fields[0].values, vec![0.5, 1.5, 2.5, 3.5, 4.5]);
        assert!(parts.warnings.iter().any(|w| w.contains("CellData")));
        Mesh::new(parts).unwrap();
        same_as_whole(&f);
        if let Mode::Appended { b64: false, .. } = mode {
            assert!(streams(&f), "the streamed path is taken");
        }
    }
}

/// Whether the streamed reader reads `f` itself (not handing it back
/// to be read whole).
fn streams(f: &[u8]) -> bool {
    let src = crate::io::source::Source::Mem(f);
    !matches!(stream::parse(&src, 7, &Silent), Ok(None))
}

/// The streamed reader gives the whole-file parser's parts or error.
fn same_as_whole(f: &[u8]) {
    crate::io::compare::same_as_whole(p(), f, parse, parse_streamed);
}

#[test]
fn big_endian_files_read_the_same() {
    let little: Vec<String> = all_modes()
        .into_iter()
        .map(|m| describe(parse(p(), &file(m))))
        .collect();
    BIG.set(true);
    for (mode, want) in all_modes().into_iter().zip(little) {
        let f = file(mode);
        assert!(String::from_utf8_lossy(&f).contains("BigEndian"));
        assert_eq!(describe(parse(p(), &f)), want);
        if let Mode::Appended { b64: false, .. } = mode {
            assert!(streams(&f), "the streamed path is taken");
        }
        same_as_whole(&f);
        let a = random_arrays(7, 30, 25);
        same_as_whole(&file_of(mode, &a, 30, 25, 13));
    }
    BIG.set(false);
}

#[test]
fn streamed_cuts_and_corruptions_match_the_whole_reader() {
    for mode in all_modes() {
        let f = file(mode);
        for cut in 0..f.len() {
            same_as_whole(&f[..cut]);
        }
        if let Mode::Appended { b64: false, .. } = mode {
            let start = f.iter().position(|&c| c == b'_').unwrap();
            for i in start..f.len() {
                for x in [0x01u8, 0x80, 0xff] {
                    let mut g = f.clone();
                    g[i] ^= x;
                    same_as_whole(&g);
                }
            }
        }
    }
}

/// Little-endian bytes of values.
fn le_bytes<T: Copy>(v: &[T], f: impl Fn(T) -> Vec<u8>) -> Vec<u8> {
    v.iter().flat_map(|&x| f(x)).collect()
}

/// A random mesh's arrays: points as Float32 or Float64, cells (tetra,
/// hexahedra, triangles, now and then an id out of range) with
/// connectivity, offsets and types of various integer types, a scalar
/// and a 3-component field.
fn random_arrays(seed: u64, np: usize, nc: usize) -> Vec<Arr> {
    let mut x = seed | 1;
    let mut rnd = move |n: u64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x % n.max(1)
    };
    let pts: Vec<f64> = (0..3 * np)
        .map(|_| rnd(2000) as f64 / 7.0 - 100.0)
        .collect();
    let mut conn: Vec<i64> = Vec::new();
    let mut offs: Vec<i64> = Vec::new();
    let mut types: Vec<i64> = Vec::new();
    for _ in 0..nc {
        let (ty, n) = match rnd(10) {
            0 => (12, 8),
            1 => (5, 3),
            _ => (10, 4),
        };
        for _ in 0..n {
            let bad = rnd(500) == 0;
            conn.push(if bad {
                np as i64 + 3
            } else {
                rnd(np as u64) as i64
            });
        }
        offs.push(conn.len() as i64);
        types.push(ty);
    }
    let ints = |v: &[i64], k: u64| -> (&'static str, Vec<u8>) {
        match k {
            0 => ("Int32", le_bytes(v, |x| (x as i32).to_le_bytes().to_vec())),
            1 => ("UInt32", le_bytes(v, |x| (x as u32).to_le_bytes().to_vec())),
            2 => ("UInt64", le_bytes(v, |x| (x as u64).to_le_bytes().to_vec())),
            3 => (
                "Float64",
                le_bytes(v, |x| (x as f64).to_le_bytes().to_vec()),
            ),
            _ => ("Int64", le_bytes(v, |x| x.to_le_bytes().to_vec())),
        }
    };
    let text = |v: &[f64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    let itext = |v: &[i64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    let (pt, pb) = if rnd(2) == 0 {
        (
            "Float32",
            le_bytes(&pts, |v| (v as f32).to_le_bytes().to_vec()),
        )
    } else {
        ("Float64", le_bytes(&pts, |v| v.to_le_bytes().to_vec()))
    };
    let (ct, cb) = ints(&conn, rnd(5));
    let (ot, ob) = ints(&offs, rnd(5));
    let (tt, tb) = if rnd(2) == 0 {
        ("UInt8", types.iter().map(|&t| t as u8).collect())
    } else {
        ints(&types, rnd(5))
    };
    let s: Vec<f64> = (0..np).map(|_| rnd(1000) as f64 / 3.0).collect();
    let v: Vec<f64> = (0..3 * np).map(|_| rnd(1000) as f64 / 9.0 - 50.0).collect();
    vec![
        ("Points", pt, "NumberOfComponents=\"3\"", pb, text(&pts)),
        ("connectivity", ct, "", cb, itext(&conn)),
        ("offsets", ot, "", ob, itext(&offs)),
        ("types", tt, "", tb, itext(&types)),
        (
            "s",
            "Float64",
            "",
            le_bytes(&s, |x| x.to_le_bytes().to_vec()),
            text(&s),
        ),
        (
            "v",
            "Float32",
            "NumberOfComponents=\"3\"",
            le_bytes(&v, |x| (x as f32).to_le_bytes().to_vec()),
            text(&v),
        ),
    ]
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
    /// Random small meshes, zlib block sizes and chunk sizes: the
    /// streamed reader gives the whole-file reader's parts (or error),
    /// with one byte corrupted too.
    #[test]
    fn streamed_matches_whole_on_random_meshes(
        seed in 1u64..u64::MAX,
        np in 1usize..40,
        nc in 0usize..30,
        z in proptest::bool::ANY,
        w64 in proptest::bool::ANY,
        block in 1usize..80,
        flip in 0usize..4000,
    ) {
        let a = random_arrays(seed, np, nc);
        let f = file_of(Mode::Appended { z, b64: false, w64 }, &a, np, nc, block);
        let whole = describe(parse(p(), &f));
        proptest::prop_assert!(!whole.starts_with("error") || whole.contains("point"), "{whole}");
        proptest::prop_assert!(streams(&f));
        same_as_whole(&f);
        let mut g = f.clone();
        let i = flip % g.len();
        g[i] ^= 0x5a;
        same_as_whole(&g);
    }
}

#[test]
fn truncations_and_lies_are_errors() {
    for mode in all_modes() {
        let f = file(mode);
        for cut in [f.len() / 3, f.len() / 2, f.len() - 20] {
            assert!(parse(p(), &f[..cut]).is_err());
        }
    }
    // A raw appended header claiming 2^31 bytes.
    let f = String::from_utf8_lossy(&file(Mode::Appended {
        z: false,
        b64: false,
        w64: false,
    }))
    .into_owned();
    let i = f.find('_').unwrap();
    let mut b = f.into_bytes();
    b[i + 1..i + 5].copy_from_slice(&(1u32 << 31).to_le_bytes());
    let e = parse(p(), &b).unwrap_err().to_string();
    assert!(e.contains("t.vtu: byte") && e.contains("bad header"), "{e}");
}

#[test]
fn zlib_bomb_header_is_rejected() {
    let data = vec![0u8; 64];
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(&data).unwrap();
    let z = z.finish().unwrap();
    let mut h = Vec::new();
    for v in [1u32, u32::MAX, u32::MAX, z.len() as u32] {
        h.extend(v.to_le_bytes());
    }
    let b64 = format!("{}{}", STANDARD.encode(h), STANDARD.encode(z));
    let f = format!(
        "<VTKFile type=\"UnstructuredGrid\" compressor=\"vtkZLibDataCompressor\"><UnstructuredGrid>\
         <Piece NumberOfPoints=\"1\" NumberOfCells=\"0\"><Points>\
         <DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"binary\">{b64}</DataArray>\
         </Points></Piece></UnstructuredGrid></VTKFile>"
    );
    let e = parse(p(), f.as_bytes()).unwrap_err().to_string();
    assert!(e.contains("more than zlib can produce"), "{e}");
}

#[test]
fn unsupported_things() {
    let e = parse(p(), b"<VTKFile type=\"PolyData\"></VTKFile>").unwrap_err();
    assert!(matches!(e.problem, Problem::Unsupported(_)));
    let e = parse(
        p(),
        b"<VTKFile type=\"UnstructuredGrid\" compressor=\"vtkLZ4DataCompressor\"></VTKFile>",
    )
    .unwrap_err();
    assert!(e.to_string().contains("LZ4"));
    assert!(parse(p(), b"").is_err());
    assert!(parse(p(), b"<a><b></a>").is_err());
    let e = parse(p(), b"<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid><Piece NumberOfPoints=\"1\" NumberOfCells=\"0\"><Points><DataArray type=\"String\" NumberOfComponents=\"3\" format=\"ascii\">a b c</DataArray></Points></Piece></UnstructuredGrid></VTKFile>").unwrap_err();
    assert!(matches!(e.problem, Problem::Unsupported(_)), "{e}");
}

#[test]
fn round_trip() {
    let parts = parse(p(), &file(Mode::Ascii)).unwrap();
    let mut parts2 = parts.clone();
    parts2
        .fields
        .push(Field::new("w & <x>", vec![1.0, -2.0, 3.25, 1e-30, 7.0]));
    let m = Mesh::new(parts2).unwrap();
    let bytes = to_bytes(&m);
    let back = Mesh::new(parse(p(), &bytes).unwrap()).unwrap();
    assert_eq!(back.positions(), m.positions());
    assert_eq!(back.tets(), m.tets());
    assert_eq!(back.fields(), m.fields());
    assert_eq!(back.active_field().unwrap().name, "s");
    // Through a file too.
    let dir = std::env::temp_dir().join(format!("tetcast-vtu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("m.vtu");
    write(&m, &path).unwrap();
    let again = load(&path).unwrap();
    assert_eq!(again.tets(), m.tets());
    std::fs::remove_dir_all(&dir).unwrap();
}
