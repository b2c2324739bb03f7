//! Readers against malformed input, mutated input and the real data sets.
//!
//! - `malformed_*`: a corpus of broken files per parser (built here as bytes):
//!   each must be an error whose message names the file and the problem.
//! - `mutated_*`: proptest flips, inserts, deletes and truncates bytes of
//!   small valid files; the readers (and `Mesh::new` on what they return)
//!   must never panic.
//! - `vtk9_corpus_reads_alike`: files written by VTK 9.7 itself
//!   (`tests/corpus/vtk9`, from `gen.py` there) in every encoding read to
//!   the same mesh.
//! - `real_*`: the real data sets, when `TETCAST_DATA` names their folder.

use proptest::prelude::*;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use tetcast_core::io::{self, off, plot3d, vtk, vtu, At, ReadError};
use tetcast_core::{Mesh, MeshParts};
use tetcast_tests::mutate::config;

/// The real data folder from `TETCAST_DATA`, or `None` (tests then skip).
fn data_dir() -> Option<PathBuf> {
    tetcast_tests::data_dir()
}

fn corpus(name: &str) -> Vec<u8> {
    let p = tetcast_tests::corpus_dir().join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Plot3d,
    Vtk,
    Vtu,
    Off,
}

fn build(path: &Path, parts: Result<MeshParts, ReadError>) -> Result<Mesh, ReadError> {
    Mesh::new(parts?).map_err(|e| ReadError::new(path, At::File, io::Problem::Mesh(e)))
}

/// Parse and validate as `load` would, from bytes.
fn read(kind: Kind, path: &Path, bytes: &[u8]) -> Result<Mesh, ReadError> {
    let parts = match kind {
        Kind::Plot3d => plot3d::parse(path, bytes),
        Kind::Vtk => vtk::parse(path, bytes),
        Kind::Vtu => vtu::parse(path, bytes),
        Kind::Off => off::parse(path, bytes),
    };
    build(path, parts)
}

/// Deterministic pseudo-random bytes.
fn noise(n: usize, seed: u64) -> Vec<u8> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as u8
        })
        .collect()
}

/// `bytes` must fail with a message naming the file and containing every
/// one of `expect`.
fn must_fail(kind: Kind, name: &str, bytes: &[u8], expect: &[&str]) {
    let path = PathBuf::from(format!("corpus/{name}"));
    match read(kind, &path, bytes) {
        Ok(m) => panic!("{kind:?} {name}: expected an error, got {m:?}"),
        Err(e) => {
            let s = e.to_string();
            assert!(
                s.starts_with(&format!("corpus/{name}: ")),
                "{kind:?} {name}: message does not name the file: {s}"
            );
            for x in expect {
                assert!(s.contains(x), "{kind:?} {name}: {s:?} lacks {x:?}");
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Small valid files
// ---------------------------------------------------------------------------

/// An `i32` in the chosen byte order.
fn i32b(v: i32, big: bool) -> [u8; 4] {
    if big {
        v.to_be_bytes()
    } else {
        v.to_le_bytes()
    }
}

/// An `f32` in the chosen byte order.
fn f32b(v: f32, big: bool) -> [u8; 4] {
    if big {
        v.to_be_bytes()
    } else {
        v.to_le_bytes()
    }
}

fn p3d_xyz(dims: [usize; 3], big: bool, iblank: bool) -> Vec<u8> {
    let (i32b, f32b) = (|v| i32b(v, big), |v| f32b(v, big));
    let mut b = Vec::new();
    for d in dims {
        b.extend(i32b(d as i32));
    }
    let n = dims[0] * dims[1] * dims[2];
    for axis in 0..3 {
        for p in 0..n {
            let ijk = [
                p % dims[0],
                (p / dims[0]) % dims[1],
                p / (dims[0] * dims[1]),
            ];
            b.extend(f32b(ijk[axis] as f32 * 0.5));
        }
    }
    if iblank {
        for _ in 0..n {
            b.extend(i32b(1));
        }
    }
    b
}

fn p3d_q(dims: [usize; 3], big: bool) -> Vec<u8> {
    let (i32b, f32b) = (|v| i32b(v, big), |v| f32b(v, big));
    let mut b = Vec::new();
    for d in dims {
        b.extend(i32b(d as i32));
    }
    for v in [0.5, 0.0, 1e5, 0.0] {
        b.extend(f32b(v));
    }
    let n = dims[0] * dims[1] * dims[2];
    for k in 0..5 {
        for p in 0..n {
            b.extend(f32b(1.0 + (k * n + p) as f32 * 0.01));
        }
    }
    b
}

const VTK_HEAD: &str = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\n";
const FIVE_POINTS: &str = "POINTS 5 float\n0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\n";

fn vtk_ascii() -> String {
    format!(
        "{VTK_HEAD}{FIVE_POINTS}CELLS 2 10\n4 0 1 2 3\n4 4 1 3 2\nCELL_TYPES 2\n10 10\n\
         POINT_DATA 5\nSCALARS s float 1\nLOOKUP_TABLE default\n0 1 2 3 4\n"
    )
}

fn vtu_ascii(
    points: &str,
    conn: &str,
    offsets: &str,
    types: &str,
    np: impl std::fmt::Display,
    nc: usize,
) -> String {
    format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\">\n<UnstructuredGrid>\n\
         <Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">\n\
         <Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">{points}</DataArray></Points>\n\
         <Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">{conn}</DataArray>\n\
         <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">{offsets}</DataArray>\n\
         <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">{types}</DataArray></Cells>\n\
         </Piece>\n</UnstructuredGrid>\n</VTKFile>\n"
    )
}

const PTS5: &str = "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1";

fn vtu_good() -> String {
    vtu_ascii(PTS5, "0 1 2 3 4 1 3 2", "4 8", "10 10", 5, 2)
}

const OFF_GOOD: &str = "5\n2\n0 0 0 0\n1 0 0 1\n0 1 0 2\n0 0 1 3\n1 1 1 4\n0 1 2 3\n4 1 3 2\n";

// ---------------------------------------------------------------------------
// (a) malformed corpus
// ---------------------------------------------------------------------------

#[test]
fn malformed_plot3d() {
    let k = Kind::Plot3d;
    let good = p3d_xyz([3, 2, 2], true, false);
    assert!(read(k, Path::new("ok"), &good).is_ok());
    must_fail(k, "empty.bin", b"", &["truncated"]);
    must_fail(k, "short.bin", &good[..11], &["truncated"]);
    must_fail(k, "cut.bin", &good[..good.len() - 30], &["truncated"]);
    // 2048 x 1024 x 1024 = 2^31 points declared in a 1 KB file.
    let mut b: Vec<u8> = [2048i32, 1024, 1024]
        .iter()
        .flat_map(|v| v.to_be_bytes())
        .collect();
    b.resize(1024, 0);
    must_fail(k, "absurd.bin", &b, &["bad header", "2048 x 1024 x 1024"]);
    let mut b: Vec<u8> = [500i32, 500, 500]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    b.resize(1024, 0);
    must_fail(
        k,
        "big.bin",
        &b,
        &["truncated", "needs 1500000012 bytes, has 1024"],
    );
    let b: Vec<u8> = [-3i32, 2, 2].iter().flat_map(|v| v.to_be_bytes()).collect();
    must_fail(k, "negative.bin", &b, &["bad header"]);
    must_fail(
        k,
        "flat.bin",
        &p3d_xyz([3, 1, 2], true, false),
        &["bad header"],
    );
    let mut b = good.clone();
    b[12 + 4 * 5..12 + 4 * 6].copy_from_slice(&f32::NAN.to_be_bytes());
    must_fail(k, "nan.bin", &b, &["byte 32", "NaN"]);
    let mut b = good.clone();
    b[12 + 4 * 14..12 + 4 * 15].copy_from_slice(&f32::INFINITY.to_be_bytes());
    must_fail(k, "inf.bin", &b, &["bad value", "inf"]);
    must_fail(k, "noise.bin", &noise(1000, 1), &["corpus/noise.bin"]);

    // Q files.
    let qp = Path::new("corpus/q.bin");
    let xyz = p3d_xyz([3, 2, 2], true, false);
    let q_err = |q: &[u8]| {
        plot3d::parse_with_q(Path::new("g"), &xyz, Some((qp, q)))
            .unwrap_err()
            .to_string()
    };
    let e = q_err(&p3d_q([2, 2, 3], true));
    assert!(
        e.starts_with("corpus/q.bin: ") && e.contains("do not match"),
        "{e}"
    );
    let q = p3d_q([3, 2, 2], false);
    let e = q_err(&q[..q.len() - 1]);
    assert!(e.contains("truncated"), "{e}");
    let mut q = p3d_q([3, 2, 2], true);
    let at = q.len() - 8;
    q[at..at + 4].copy_from_slice(&f32::NAN.to_be_bytes());
    let e = q_err(&q);
    assert!(e.contains("energy") && e.contains("NaN"), "{e}");
    assert!(q_err(b"").contains("truncated"));
}

#[test]
fn malformed_vtk() {
    let k = Kind::Vtk;
    assert!(read(k, Path::new("ok"), vtk_ascii().as_bytes()).is_ok());
    let cells = |pts: &str, cells: &str, types: &str| format!("{VTK_HEAD}{pts}{cells}{types}");
    must_fail(k, "empty.vtk", b"", &["empty file"]);
    must_fail(
        k,
        "hello.vtk",
        b"hello\n",
        &["line 1", "not a VTK legacy file"],
    );
    let good = vtk_ascii();
    must_fail(
        k,
        "cut.vtk",
        &good.as_bytes()[..120],
        &["line 8", "CELLS declares 10 values"],
    );
    must_fail(
        k,
        "cut_late.vtk",
        &good.as_bytes()[..good.len() - 2],
        &["the file ends after 4 of 5"],
    );
    let bin = corpus("vtk9/old_binary.vtk");
    must_fail(k, "cut_binary.vtk", &bin[..360], &["truncated"]);
    must_fail(k, "cut_metadata.vtk", &bin[..300], &["no CELLS section"]);
    let bin = corpus("vtk9/new_binary.vtk");
    must_fail(k, "cut_binary51.vtk", &bin[..448], &["truncated"]);
    must_fail(
        k,
        "absurd.vtk",
        format!("{VTK_HEAD}POINTS 2147483648 float\n0 0 0\n").as_bytes(),
        &["line 5", "bad header", "2147483648"],
    );
    must_fail(
        k,
        "absurd_cells.vtk",
        cells(FIVE_POINTS, "CELLS 2 4294967296\n4 0 1 2 3\n", "").as_bytes(),
        &["bad header"],
    );
    must_fail(
        k,
        "absurd_binary.vtk",
        b"# vtk DataFile Version 3.0\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 1000000000 float\n\0\0\0\0",
        &["truncated"],
    );
    must_fail(
        k,
        "nan.vtk",
        cells(
            "POINTS 4 float\n0 0 0 1 nan 0 0 1 0 0 0 1\n",
            "CELLS 1 5\n4 0 1 2 3\n",
            "CELL_TYPES 1\n10\n",
        )
        .as_bytes(),
        &["non-finite", "vertex 1"],
    );
    must_fail(
        k,
        "index.vtk",
        cells(FIVE_POINTS, "CELLS 1 5\n4 0 1 2 5\n", "CELL_TYPES 1\n10\n").as_bytes(),
        &["names point 5"],
    );
    must_fail(
        k,
        "negative.vtk",
        cells(FIVE_POINTS, "CELLS 1 5\n4 0 -1 2 3\n", "CELL_TYPES 1\n10\n").as_bytes(),
        &["names point -1"],
    );
    must_fail(
        k,
        "quadratic.vtk",
        cells(
            FIVE_POINTS,
            "CELLS 2 22\n10 0 1 2 3 4 0 1 2 3 4\n10 0 1 2 3 4 0 1 2 3 4\n",
            "CELL_TYPES 2\n24 24\n",
        )
        .as_bytes(),
        &["unsupported", "2 of type 24 (quadratic tetra)"],
    );
    must_fail(
        k,
        "polyhedron.vtk",
        cells(
            FIVE_POINTS,
            "CELLS 1 6\n5 0 1 2 3 4\n",
            "CELL_TYPES 1\n42\n",
        )
        .as_bytes(),
        &["unsupported", "polyhedron"],
    );
    must_fail(
        k,
        "triangles.vtk",
        cells(
            FIVE_POINTS,
            "CELLS 2 8\n3 0 1 2\n3 1 2 3\n",
            "CELL_TYPES 2\n5 5\n",
        )
        .as_bytes(),
        &["no tetrahedra"],
    );
    must_fail(
        k,
        "short_cell.vtk",
        cells(FIVE_POINTS, "CELLS 1 4\n3 0 1 2\n", "CELL_TYPES 1\n10\n").as_bytes(),
        &["needs 4 points"],
    );
    must_fail(
        k,
        "nonmanifold.vtk",
        cells(
            "POINTS 6 float\n0 0 0 1 0 0 0 1 0 0 0 1 1 1 1 -1 2 2\n",
            "CELLS 3 15\n4 0 1 2 3\n4 4 1 3 2\n4 5 1 2 3\n",
            "CELL_TYPES 3\n10 10 10\n",
        )
        .as_bytes(),
        &["non-manifold"],
    );
    must_fail(
        k,
        "types_count.vtk",
        cells(
            FIVE_POINTS,
            "CELLS 1 5\n4 0 1 2 3\n",
            "CELL_TYPES 2\n10 10\n",
        )
        .as_bytes(),
        &["CELL_TYPES has 2"],
    );
    must_fail(
        k,
        "no_cells.vtk",
        cells(FIVE_POINTS, "", "").as_bytes(),
        &["no CELLS"],
    );
    must_fail(k, "noise.vtk", &noise(2000, 2), &["corpus/noise.vtk"]);
    let mut n = b"# vtk DataFile Version 3.0\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\n".to_vec();
    n.extend(noise(500, 3));
    must_fail(k, "noise_body.vtk", &n, &["corpus/noise_body.vtk"]);
}

#[test]
fn malformed_vtu() {
    let k = Kind::Vtu;
    assert!(read(k, Path::new("ok"), vtu_good().as_bytes()).is_ok());
    must_fail(k, "empty.vtu", b"", &["empty file"]);
    must_fail(k, "text.vtu", b"just text", &["no <VTKFile>"]);
    let good = vtu_good();
    for cut in [50, 200, good.len() / 2, good.len() - 12] {
        must_fail(
            k,
            &format!("cut{cut}.vtu"),
            &good.as_bytes()[..cut],
            &["corpus/cut"],
        );
    }
    for name in ["binary_z.vtu", "app_raw.vtu", "app_b64_z64.vtu"] {
        let b = corpus(&format!("vtk9/{name}"));
        for cut in [b.len() / 2, b.len() * 3 / 4, b.len() - 30] {
            must_fail(k, &format!("cut_{name}"), &b[..cut], &[]);
        }
    }
    must_fail(
        k,
        "absurd.vtu",
        vtu_ascii(PTS5, "0 1 2 3", "4", "10", 2147483648u64, 1).as_bytes(),
        &["Points: 15 values, expected 6442450944"],
    );
    must_fail(
        k,
        "bad_count.vtu",
        vtu_ascii(PTS5, "0 1 2 3", "4", "10", "99999999999999999999", 1).as_bytes(),
        &["bad header", "NumberOfPoints"],
    );
    must_fail(
        k,
        "nan.vtu",
        vtu_ascii(&PTS5.replacen('1', "NaN", 1), "0 1 2 3", "4", "10", 5, 1).as_bytes(),
        &["non-finite"],
    );
    must_fail(
        k,
        "index.vtu",
        vtu_ascii(PTS5, "0 1 2 7", "4", "10", 5, 1).as_bytes(),
        &["names point 7"],
    );
    must_fail(
        k,
        "offsets.vtu",
        vtu_ascii(PTS5, "0 1 2 3", "40", "10", 5, 1).as_bytes(),
        &["outside the 4 connectivity entries"],
    );
    must_fail(
        k,
        "quadratic.vtu",
        vtu_ascii(PTS5, "0 1 2 3 4 0 1 2 3 4", "10", "24", 5, 1).as_bytes(),
        &["unsupported", "quadratic tetra"],
    );
    must_fail(
        k,
        "nonmanifold.vtu",
        vtu_ascii(
            &format!("{PTS5} -1 2 2"),
            "0 1 2 3 4 1 3 2 5 1 2 3",
            "4 8 12",
            "10 10 10",
            6,
            3,
        )
        .as_bytes(),
        &["non-manifold"],
    );
    // A raw appended header claiming 2^31 bytes.
    let mut b = corpus("vtk9/app_raw.vtu");
    let tag = b
        .windows(15)
        .position(|w| w == b"encoding=\"raw\">")
        .unwrap();
    let us = tag + b[tag..].iter().position(|&c| c == b'_').unwrap();
    b[us + 1..us + 5].copy_from_slice(&(1u32 << 31).to_le_bytes());
    must_fail(k, "claims.vtu", &b, &["bad header", "2147483648"]);
    // Garbage in a zlib block.
    let mut b = corpus("vtk9/app_raw_z.vtu");
    let us = b.iter().rposition(|&c| c == b'_').unwrap_or(0);
    let len = b.len();
    for x in b[us + 40..(us + 80).min(len)].iter_mut() {
        *x ^= 0x5a;
    }
    must_fail(k, "zlib.vtu", &b, &[]);
    // Bad base64.
    let s = String::from_utf8(corpus("vtk9/binary.vtu")).unwrap();
    let s = s.replacen("LAAAAAAA", "LA*AAAAA", 1);
    must_fail(k, "b64.vtu", s.as_bytes(), &["base64"]);
    must_fail(k, "noise.vtu", &noise(2000, 4), &["corpus/noise.vtu"]);
}

#[test]
fn malformed_off() {
    let k = Kind::Off;
    assert!(read(k, Path::new("ok"), OFF_GOOD.as_bytes()).is_ok());
    must_fail(k, "empty.off", b"", &["empty file"]);
    must_fail(k, "blank.off", b"\n\n  \n", &["empty file"]);
    must_fail(
        k,
        "absurd.off",
        b"2147483648\n2147483648\n0 0 0 0\n",
        &["line 1", "bad header"],
    );
    must_fail(k, "huge.off", b"18446744073709551616 1\n", &["bad header"]);
    must_fail(
        k,
        "cut.off",
        &OFF_GOOD.as_bytes()[..52],
        &["the file ends after 1 of 2"],
    );
    must_fail(
        k,
        "cut_more.off",
        &OFF_GOOD.as_bytes()[..30],
        &["cannot fit"],
    );
    must_fail(
        k,
        "nan.off",
        OFF_GOOD.replace("0 1 0 2", "0 NaN 0 2").as_bytes(),
        &["line 5", "non-finite"],
    );
    must_fail(
        k,
        "index.off",
        OFF_GOOD.replace("4 1 3 2", "5 1 3 2").as_bytes(),
        &["line 9", "names vertex 5"],
    );
    must_fail(
        k,
        "negative.off",
        OFF_GOOD.replace("4 1 3 2", "4 1 -3 2").as_bytes(),
        &["names vertex -3"],
    );
    must_fail(
        k,
        "word.off",
        OFF_GOOD.replace("1 1 1 4", "1 one 1 4").as_bytes(),
        &["line 7", "\"one\" is not a number"],
    );
    must_fail(
        k,
        "nonmanifold.off",
        b"6 3\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n1 1 1 0\n-1 2 2 0\n0 1 2 3\n4 1 3 2\n5 1 2 3\n",
        &["non-manifold"],
    );
    must_fail(
        k,
        "flat_only.off",
        b"4 1\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 2\n",
        &["all 1 tetrahedra repeat a vertex id"],
    );
    must_fail(k, "noise.off", &noise(2000, 5), &["corpus/noise.off"]);
}

// ---------------------------------------------------------------------------
// (b) mutated input never panics
// ---------------------------------------------------------------------------

type Ops = Vec<(u8, u32, u8)>;

fn mutate(seed: &[u8], ops: &[(u8, u32, u8)]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for &(op, pos, val) in ops {
        let n = b.len();
        let at = pos as usize;
        match op % 8 {
            0..=2 if n > 0 => b[at % n] ^= val.max(1),
            3 | 4 => b.insert(at % (n + 1), val),
            5 | 6 if n > 0 => {
                b.remove(at % n);
            }
            7 => b.truncate(at % (n + 1)),
            _ => {}
        }
    }
    b
}

fn ops() -> impl Strategy<Value = Ops> {
    proptest::collection::vec((any::<u8>(), any::<u32>(), any::<u8>()), 1..6)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mutated_plot3d(seed in 0usize..4, ops in ops()) {
        let xyz = [
            p3d_xyz([3, 2, 2], true, false),
            p3d_xyz([2, 3, 2], false, true),
            p3d_xyz([2, 2, 2], true, true),
            p3d_xyz([3, 3, 2], false, false),
        ];
        let s = &xyz[seed % 4];
        let m = mutate(s, &ops);
        let _ = read(Kind::Plot3d, Path::new("m.bin"), &m);
        // A mutated Q beside an intact grid.
        let dims = [[3, 2, 2], [2, 3, 2], [2, 2, 2], [3, 3, 2]][seed % 4];
        let q = mutate(&p3d_q(dims, seed % 2 == 0), &ops);
        if let Ok(parts) = plot3d::parse_with_q(Path::new("m.bin"), s, Some((Path::new("m.q"), &q))) {
            let _ = Mesh::new(parts);
        }
    }

    #[test]
    fn mutated_vtk(seed in 0usize..5, ops in ops()) {
        let seeds = [
            vtk_ascii().into_bytes(),
            corpus("vtk9/old_ascii.vtk"),
            corpus("vtk9/old_binary.vtk"),
            corpus("vtk9/new_ascii.vtk"),
            corpus("vtk9/new_binary.vtk"),
        ];
        let m = mutate(&seeds[seed % 5], &ops);
        let _ = read(Kind::Vtk, Path::new("m.vtk"), &m);
    }

    #[test]
    fn mutated_vtu(seed in 0usize..9, ops in ops()) {
        let names = [
            "ascii.vtu", "binary.vtu", "binary_z.vtu", "binary_z64.vtu", "app_raw.vtu",
            "app_b64.vtu", "app_raw_z.vtu", "app_b64_z64.vtu",
        ];
        let s = if seed < 8 {
            corpus(&format!("vtk9/{}", names[seed]))
        } else {
            vtu_good().into_bytes()
        };
        let m = mutate(&s, &ops);
        let _ = read(Kind::Vtu, Path::new("m.vtu"), &m);
    }

    #[test]
    fn mutated_off(ops in ops()) {
        let m = mutate(OFF_GOOD.as_bytes(), &ops);
        let _ = read(Kind::Off, Path::new("m.off"), &m);
    }
}

// ---------------------------------------------------------------------------
// Files written by VTK
// ---------------------------------------------------------------------------

/// Every encoding VTK 9.7 writes reads to the same mesh: a hexahedron, a
/// wedge and a pyramid sharing quad faces (split conformingly), and a
/// triangle (skipped).
#[test]
fn vtk9_corpus_reads_alike() {
    let files = [
        "ascii.vtu",
        "binary.vtu",
        "binary_z.vtu",
        "binary_z64.vtu",
        "app_raw.vtu",
        "app_b64.vtu",
        "app_raw_z.vtu",
        "app_b64_z64.vtu",
        "old_ascii.vtk",
        "old_binary.vtk",
        "new_ascii.vtk",
        "new_binary.vtk",
    ];
    let mut first: Option<Mesh> = None;
    for name in files {
        let kind = if name.ends_with(".vtu") {
            Kind::Vtu
        } else {
            Kind::Vtk
        };
        let m = read(kind, Path::new(name), &corpus(&format!("vtk9/{name}")))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.vertex_count(), 11, "{name}");
        assert_eq!(m.field_names(), ["temp", "vel"], "{name}");
        assert_eq!(m.fields()[0].values[10], 5.0, "{name}");
        assert_eq!(m.fields()[1].values[10], 10.0, "{name}");
        let w = &m.report().warnings;
        assert!(
            w.iter().any(|w| w.contains("skipped 1 cells")),
            "{name}: {w:?}"
        );
        assert!(
            w.iter()
                .any(|w| w.contains("CELL_DATA") || w.contains("CellData")),
            "{name}: {w:?}"
        );
        assert_eq!(m.report().reoriented, 0, "{name}");
        assert_eq!(m.report().zero_volume, 0, "{name}");
        let t = m.tet_count();
        let b = m.boundary().len();
        assert_eq!(m.face_count(), (4 * t + b) / 2, "{name}");
        // Hexahedron: 4 outer quads; wedge: 2 triangles and 2 outer quads;
        // pyramid: 4 triangles.
        assert_eq!(b, 8 + 6 + 4, "{name}");
        assert!(
            (m.volume() - (1.0 + 0.5 + 1.0 / 3.0)).abs() < 1e-6,
            "{name}"
        );
        match &first {
            None => first = Some(m),
            Some(f) => {
                assert_eq!(f.positions(), m.positions(), "{name}");
                assert_eq!(f.tets(), m.tets(), "{name}");
                assert_eq!(f.fields(), m.fields(), "{name}");
            }
        }
    }
}

/// The writers' output reads back identically, through `io::load`.
#[test]
fn writers_round_trip_through_load() {
    let m = read(Kind::Vtu, Path::new("a.vtu"), &corpus("vtk9/binary_z.vtu")).unwrap();
    let dir = std::env::temp_dir().join(format!("tetcast-readers-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pv = dir.join("m.vtu");
    vtu::write(&m, &pv).unwrap();
    let back = io::load(&pv, &io::LoadOptions::default()).unwrap();
    assert_eq!(back.positions(), m.positions());
    assert_eq!(back.tets(), m.tets());
    assert_eq!(back.fields(), m.fields());
    let po = dir.join("m.off");
    off::write(&m, &po).unwrap();
    let back = io::load(&po, &io::LoadOptions::default()).unwrap();
    assert_eq!(back.positions(), m.positions());
    assert_eq!(back.tets(), m.tets());
    assert_eq!(back.fields()[0].values, m.fields()[0].values);
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------------------
// (c) real data
// ---------------------------------------------------------------------------

fn need(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    assert!(
        p.is_file(),
        "TETCAST_DATA is set but {} is missing",
        p.display()
    );
    p
}

/// Counts, conformity and finite fields.
fn check_mesh(name: &str, m: &Mesh, verts: usize, tets: usize, faces: usize) {
    assert_eq!(m.vertex_count(), verts, "{name}: vertices");
    assert_eq!(m.tet_count(), tets, "{name}: tetrahedra");
    let topo = m.face_table();
    assert_eq!(topo.faces.len(), faces, "{name}: unique faces");
    let b = topo.boundary_faces.len();
    assert_eq!(
        topo.faces.len(),
        (4 * tets + b) / 2,
        "{name}: face count vs (4T + B) / 2"
    );
    assert_eq!((4 * tets + b) % 2, 0, "{name}");
    for (f, cells) in topo.face_cells.iter().enumerate() {
        assert!(cells[0].get().is_some(), "{name}: face {f} has no cell");
    }
    let unique: HashSet<[u32; 3]> = topo
        .faces
        .iter()
        .map(|f| {
            let mut k = [f[0].0, f[1].0, f[2].0];
            k.sort_unstable();
            k
        })
        .collect();
    assert_eq!(unique.len(), faces, "{name}: faces are unique");
    for f in m.fields() {
        assert!(
            f.values.iter().all(|v| v.is_finite()),
            "{name}: field {} has non-finite values",
            f.name
        );
        let (lo, hi) = f.range().unwrap();
        assert!(lo <= hi, "{name}: {}", f.name);
        println!("{name}: {} in [{lo}, {hi}]", f.name);
    }
    println!(
        "{name}: {} vertices, {} tetrahedra, {} faces ({} boundary), zero-volume {}, inverted {}, warnings {:?}",
        m.vertex_count(),
        m.tet_count(),
        topo.faces.len(),
        b,
        m.report().zero_volume,
        m.report().inverted,
        m.report().warnings
    );
}

fn field<'m>(m: &'m Mesh, name: &str) -> &'m [f32] {
    &m.fields()
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no field {name:?}: {:?}", m.field_names()))
        .values
}

const Q_FIELDS: [&str; 5] = [
    "density",
    "momentum_magnitude",
    "energy",
    "velocity_magnitude",
    "pressure",
];

#[test]
fn real_blunt_fin() {
    let Some(dir) = data_dir() else {
        println!("skipped: TETCAST_DATA not set");
        return;
    };
    need(&dir, "bluntfinq.bin");
    let m = plot3d::load(&need(&dir, "bluntfinxyz.bin"), None).unwrap();
    check_mesh("Blunt Fin", &m, 40_960, 187_395, 381_548);
    assert_eq!(m.report().zero_volume, 77);
    assert_eq!(m.field_names(), Q_FIELDS);
    assert_eq!(m.active_field().unwrap().name, "density");
    let w = &m.report().warnings;
    assert!(
        w.iter()
            .any(|w| w.contains("bluntfinq.bin") && w.contains("484 trailing bytes")),
        "{w:?}"
    );
    assert!(field(&m, "density").iter().all(|&d| d > 0.0));
    assert!(field(&m, "pressure").iter().all(|&p| p > 0.0));
}

#[test]
fn real_combustion() {
    let Some(dir) = data_dir() else {
        println!("skipped: TETCAST_DATA not set");
        return;
    };
    need(&dir, "combq.bin");
    let m = plot3d::load(&need(&dir, "combxyz.bin"), None).unwrap();
    check_mesh("Combustion", &m, 47_025, 215_040, 437_888);
    assert_eq!(m.report().inverted, 2);
    assert_eq!(m.field_names(), Q_FIELDS);
    assert!(field(&m, "density").iter().all(|&d| d > 0.0));
}

#[test]
fn real_post() {
    let Some(dir) = data_dir() else {
        println!("skipped: TETCAST_DATA not set");
        return;
    };
    let q = need(&dir, "postq.bin");
    let xyz = need(&dir, "postxyz.bin");
    // Explicit Q path, and through io::load's lookup beside the file.
    let m = plot3d::load(&xyz, Some(&q)).unwrap();
    check_mesh("Post", &m, 109_744, 513_375, 1_040_588);
    let mut names = Q_FIELDS.to_vec();
    names.push("iblank");
    assert_eq!(m.field_names(), names);
    assert!(field(&m, "density").iter().all(|&d| d == 1.0));
    assert!(field(&m, "iblank").iter().all(|&b| b == 1.0 || b == -1.0));
    let (lo, hi) = m.fields()[3].range().unwrap();
    assert!(lo >= 0.0 && hi > lo, "velocity_magnitude {lo}..{hi}");
    let m2 = io::load(&xyz, &io::LoadOptions::default()).unwrap();
    assert_eq!(m2.fields(), m.fields());
}

#[test]
fn real_spx_vtk() {
    let Some(dir) = data_dir() else {
        println!("skipped: TETCAST_DATA not set");
        return;
    };
    let m = vtk::load(&need(&dir, "spx.vtk")).unwrap();
    check_mesh("SPX (vtk)", &m, 2_896, 12_936, 27_252);
    assert_eq!(m.field_names(), ["scalars"]);
}

#[test]
fn real_spx_off() {
    let Some(dir) = data_dir() else {
        println!("skipped: TETCAST_DATA not set");
        return;
    };
    let m = off::load(&need(&dir, "spx.off")).unwrap();
    check_mesh("SPX (off)", &m, 2_896, 12_936, 27_252);
    assert_eq!(m.field_names(), [off::FIELD]);
    // Through the writers and back.
    let back = vtu::parse(Path::new("spx.vtu"), &vtu::to_bytes(&m)).unwrap();
    assert_eq!(back.positions, m.positions());
    assert_eq!(back.tets, m.tets());
    assert_eq!(back.fields, m.fields());
}

// ---------------------------------------------------------------------------
// (d) streamed, parallel loads
// ---------------------------------------------------------------------------

/// Counts what a load reports.
#[derive(Default)]
struct Count {
    total: std::sync::atomic::AtomicU64,
    done: std::sync::atomic::AtomicU64,
    finished: std::sync::atomic::AtomicU64,
    notes: std::sync::Mutex<Vec<String>>,
}

impl tetcast_core::progress::Progress for Count {
    fn start(&self, _: &str, total: u64) {
        self.total
            .store(total, std::sync::atomic::Ordering::Relaxed);
    }
    fn advance(&self, steps: u64, note: &str) {
        self.done
            .fetch_add(steps, std::sync::atomic::Ordering::Relaxed);
        if !note.is_empty() {
            if let Ok(mut notes) = self.notes.lock() {
                notes.push(note.to_string());
            }
        }
    }
    fn finish(&self) {
        self.finished
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

/// A PLOT3D grid of several read chunks per array, 60 points wide (its
/// first byte is `<`, which is not markup), loaded from its files on 1 and
/// 3 threads, is the mesh parsed from memory (topology, volume and bounds
/// included, bit for bit), and the load reports exactly the bytes of both
/// files, then the mesh's stages up to its topology, then finishes once
/// (also on an error).
#[test]
fn streamed_plot3d_is_the_in_memory_parse_on_any_thread_count() {
    let dims = [60, 40, 36];
    let dir = std::env::temp_dir().join(format!("tetcast-stream-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (xyz, q) = (p3d_xyz(dims, false, true), p3d_q(dims, true));
    let (xp, qp) = (dir.join("gridxyz.bin"), dir.join("gridq.bin"));
    std::fs::write(&xp, &xyz).unwrap();
    std::fs::write(&qp, &q).unwrap();
    let want = Mesh::new(plot3d::parse_with_q(&xp, &xyz, Some((&qp, &q))).unwrap()).unwrap();
    for threads in [1, 3] {
        let pool = tetcast_core::render::Workers::new(threads).unwrap();
        let count = Count::default();
        let m = pool
            .install(|| io::load_with(&xp, &io::LoadOptions::default(), &count))
            .unwrap();
        assert_eq!(m.positions(), want.positions(), "{threads}");
        assert_eq!(m.tets(), want.tets(), "{threads}");
        assert_eq!(m.fields(), want.fields(), "{threads}");
        assert_eq!(m.neighbors(), want.neighbors(), "{threads}");
        assert_eq!(m.boundary(), want.boundary(), "{threads}");
        assert_eq!(m.report(), want.report(), "{threads}");
        assert_eq!(m.volume().to_bits(), want.volume().to_bits(), "{threads}");
        assert_eq!(m.bounds(), want.bounds(), "{threads}");
        let notes = count.notes.lock().unwrap().clone();
        let stage = |s: &str| notes.iter().position(|n| n == s);
        assert!(
            stage("building the mesh") < stage("checking the cells")
                && stage("checking the cells") < stage("building the topology")
                && stage("checking the points").is_some(),
            "{notes:?}"
        );
        let files = (xyz.len() + q.len()) as u64;
        let get = |a: &std::sync::atomic::AtomicU64| a.load(std::sync::atomic::Ordering::Relaxed);
        assert_eq!(get(&count.total), files);
        // Every array byte is reported; the headers are judged apart.
        assert_eq!(get(&count.done), files - 12 - 28);
        assert_eq!(get(&count.finished), 1);
    }
    // A NaN in the last chunk of z: the same error as from memory.
    let mut bad = xyz.clone();
    let n = dims[0] * dims[1] * dims[2];
    let at = 12 + 4 * (2 * n + n - 5);
    bad[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&xp, &bad).unwrap();
    let count = Count::default();
    let e = io::load_with(&xp, &io::LoadOptions::default(), &count)
        .unwrap_err()
        .to_string();
    let mem = plot3d::parse(&xp, &bad).unwrap_err().to_string();
    assert_eq!(e, mem);
    assert!(
        e.contains(&format!("byte {at}")) && e.contains("NaN"),
        "{e}"
    );
    assert_eq!(count.finished.load(std::sync::atomic::Ordering::Relaxed), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `info` on a generated grid of several chunks of every parallel pass
/// (read chunks, cell chunks, vertex bins, volume chunks) prints the same
/// text on 1 and 3 threads, but for the load time.
#[test]
fn info_is_the_same_on_any_thread_count() {
    let dir = std::env::temp_dir().join(format!("tetcast-info-threads-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let xyz = dir.join("gridxyz.bin");
    let run = |threads: &str, args: &[&str]| {
        let out = std::process::Command::new(crate::tetcast())
            .env("RAYON_NUM_THREADS", threads)
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter(|l| !l.starts_with("load time"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    run(
        "1",
        &["gen", "--dims", "41x30x62", "--out", xyz.to_str().unwrap()],
    );
    let one = run("1", &["info", xyz.to_str().unwrap()]);
    assert!(one.contains("353,800") && one.contains("volume"), "{one}");
    assert_eq!(run("3", &["info", xyz.to_str().unwrap()]), one);
    std::fs::remove_dir_all(&dir).unwrap();
}
