//! VTK legacy `.vtk` reader (`DATASET UNSTRUCTURED_GRID`), and the cell
//! splitting shared with the `.vtu` reader.
//!
//! # Variants handled
//! - `ASCII` and `BINARY` (big-endian, as VTK writes it) data.
//! - Both cell layouts: the old `CELLS n size` list of count-prefixed cells,
//!   and the 5.1 layout `CELLS noffsets nconnectivity` followed by
//!   `OFFSETS <type>` and `CONNECTIVITY <type>` arrays.
//! - `POINTS n float|double|...`, `CELL_TYPES`.
//! - `POINT_DATA`: `SCALARS` (with or without the `LOOKUP_TABLE` line),
//!   `VECTORS`, `NORMALS` and `FIELD` arrays become [`Field`]s with the names
//!   in the file (`%20`-style escapes decoded). An array with more than one
//!   component becomes its Euclidean magnitude. Other point attributes
//!   (`COLOR_SCALARS`, `TENSORS`, `TEXTURE_COORDINATES`, ids, ...) are read
//!   and dropped with a warning.
//! - `CELL_DATA` and dataset-level `FIELD` data are read past and dropped
//!   with a warning; if a `CELL_DATA` section cannot be parsed, the rest of
//!   the file is ignored with a warning instead of failing, since the mesh
//!   and its point data are already complete.
//! - `METADATA` blocks (VTK 8+) after any array are skipped.
//!
//! # Cells
//! See [`tetrahedralize`]: linear tetrahedra are kept, hexahedra, voxels,
//! wedges and pyramids are split conformingly, lower-dimensional cells are
//! skipped with a warning, and anything else (quadratic and higher-order
//! cells, polyhedra, prisms with more sides) is [`Problem::Unsupported`].
//!
//! # Shape of the reader
//! A single pass over the bytes with a cursor that is line-aware for the
//! keyword lines and switches to raw bytes for `BINARY` arrays (whose data
//! starts right after the keyword line's newline). Every declared count is
//! checked against the bytes that remain before anything is reserved for it,
//! all arithmetic on counts is checked, and every error names the line (ASCII)
//! or byte offset (binary).

use super::{At, Problem, ReadError};
use crate::ids::VertId;
use crate::mesh::{Field, Mesh, MeshParts};
use glam::Vec3;
use std::collections::BTreeMap;
use std::path::Path;

/// Read and validate a `.vtk` file.
pub fn load(path: &Path) -> Result<Mesh, ReadError> {
    let bytes = super::read_file(path)?;
    let parts = parse(path, &bytes)?;
    Mesh::new(parts).map_err(|e| ReadError::new(path, At::File, Problem::Mesh(e)))
}

// ---------------------------------------------------------------------------
// Cell splitting (shared with vtu.rs)
// ---------------------------------------------------------------------------

/// VTK cell type ids used by the readers.
pub mod cell_type {
    /// `VTK_EMPTY_CELL`.
    pub const EMPTY: i64 = 0;
    /// `VTK_TETRA`.
    pub const TETRA: i64 = 10;
    /// `VTK_VOXEL`.
    pub const VOXEL: i64 = 11;
    /// `VTK_HEXAHEDRON`.
    pub const HEXAHEDRON: i64 = 12;
    /// `VTK_WEDGE`.
    pub const WEDGE: i64 = 13;
    /// `VTK_PYRAMID`.
    pub const PYRAMID: i64 = 14;
}

/// A readable name for a VTK cell type id, for messages.
pub fn cell_type_name(t: i64) -> &'static str {
    match t {
        0 => "empty cell",
        1 => "vertex",
        2 => "poly-vertex",
        3 => "line",
        4 => "poly-line",
        5 => "triangle",
        6 => "triangle strip",
        7 => "polygon",
        8 => "pixel",
        9 => "quad",
        10 => "tetra",
        11 => "voxel",
        12 => "hexahedron",
        13 => "wedge",
        14 => "pyramid",
        15 => "pentagonal prism",
        16 => "hexagonal prism",
        21 => "quadratic edge",
        22 => "quadratic triangle",
        23 => "quadratic quad",
        24 => "quadratic tetra",
        25 => "quadratic hexahedron",
        26 => "quadratic wedge",
        27 => "quadratic pyramid",
        28 => "biquadratic quad",
        29 => "triquadratic hexahedron",
        30 => "quadratic linear quad",
        31 => "quadratic linear wedge",
        32 => "biquadratic quadratic wedge",
        33 => "biquadratic quadratic hexahedron",
        34 => "biquadratic triangle",
        35 => "cubic line",
        36 => "quadratic polygon",
        37 => "triquadratic pyramid",
        41 => "convex point set",
        42 => "polyhedron",
        51..=56 => "parametric cell",
        60..=67 => "higher-order cell",
        68..=74 => "Lagrange cell",
        75..=82 => "Bezier cell",
        _ => "unknown cell type",
    }
}

/// The result of [`tetrahedralize`].
#[derive(Clone, Debug, Default)]
pub struct CellSplit {
    /// The tetrahedra, oriented as the VTK cell ordering implies (so a
    /// correctly ordered cell gives positive tetrahedra).
    pub tets: Vec<[VertId; 4]>,
    /// Warnings (skipped lower-dimensional cells).
    pub warnings: Vec<String>,
}

/// Reference coordinates of the VTK hexahedron corners.
const HEX_REF: [[i32; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [1, 1, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [1, 1, 1],
    [0, 1, 1],
];
/// Faces of the VTK hexahedron, each a cycle.
const HEX_FACES: [&[usize]; 6] = [
    &[0, 3, 2, 1],
    &[4, 5, 6, 7],
    &[0, 1, 5, 4],
    &[1, 2, 6, 5],
    &[2, 3, 7, 6],
    &[3, 0, 4, 7],
];
/// Hexahedron corner `k` is voxel corner `VOXEL_ORDER[k]` (the voxel orders
/// its corners x fastest, then y, then z; the map is its own inverse).
const VOXEL_ORDER: [usize; 8] = [0, 1, 3, 2, 4, 5, 7, 6];
/// Reference coordinates of the VTK wedge: (0, 1, 2) is the bottom triangle.
const WEDGE_REF: [[i32; 3]; 6] = [
    [0, 0, 0],
    [0, 1, 0],
    [1, 0, 0],
    [0, 0, 1],
    [0, 1, 1],
    [1, 0, 1],
];
const WEDGE_FACES: [&[usize]; 5] = [
    &[0, 1, 2],
    &[3, 5, 4],
    &[0, 3, 4, 1],
    &[1, 4, 5, 2],
    &[2, 5, 3, 0],
];
/// Reference coordinates of the VTK pyramid (doubled to stay integral).
const PYRAMID_REF: [[i32; 3]; 5] = [[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [1, 1, 2]];
const PYRAMID_FACES: [&[usize]; 5] = [
    &[0, 3, 2, 1],
    &[0, 1, 4],
    &[1, 2, 4],
    &[2, 3, 4],
    &[3, 0, 4],
];

/// Local index of the smallest global id (the first one on ties).
fn argmin(ids: &[u32]) -> usize {
    let mut best = 0;
    for (i, &v) in ids.iter().enumerate() {
        if ids.get(best).is_some_and(|&b| v < b) {
            best = i;
        }
    }
    best
}

/// The diagonal a quad face `[a, b, c, d]` is cut along: the one through its
/// vertex with the smallest global id.
fn quad_diagonal(f: [usize; 4], ids: &[u32]) -> (usize, usize) {
    let g = |l: usize| ids.get(l).copied().unwrap_or(u32::MAX);
    let m = f.iter().copied().min_by_key(|&l| (g(l), l)).unwrap_or(f[0]);
    if m == f[0] || m == f[2] {
        (f[0], f[2])
    } else {
        (f[1], f[3])
    }
}

/// Push the tetrahedron of local corners `l`, oriented positively in the
/// cell's reference coordinates.
fn push_local(l: [usize; 4], ids: &[u32], refc: &[[i32; 3]], out: &mut Vec<[VertId; 4]>) {
    let p = |i: usize| refc.get(l[i]).copied().unwrap_or([0; 3]);
    let (a, b, c, d) = (p(0), p(1), p(2), p(3));
    let sub = |u: [i32; 3], v: [i32; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
    let (u, v, w) = (sub(b, a), sub(c, a), sub(d, a));
    let det = u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0]);
    let mut t = l.map(|i| VertId(ids.get(i).copied().unwrap_or(u32::MAX)));
    if det < 0 {
        t.swap(2, 3);
    }
    out.push(t);
}

/// Cone from the cell's smallest-id corner over every face not containing
/// it; quads are cut along the diagonal through their smallest-id corner.
fn cone(ids: &[u32], faces: &[&[usize]], refc: &[[i32; 3]], out: &mut Vec<[VertId; 4]>) {
    let apex = argmin(ids);
    for f in faces {
        if f.contains(&apex) {
            continue;
        }
        match *f {
            [a, b, c] => push_local([*a, *b, *c, apex], ids, refc, out),
            [a, b, c, d] => {
                let q = [*a, *b, *c, *d];
                if quad_diagonal(q, ids) == (q[0], q[2]) {
                    push_local([q[0], q[1], q[2], apex], ids, refc, out);
                    push_local([q[0], q[2], q[3], apex], ids, refc, out);
                } else {
                    push_local([q[0], q[1], q[3], apex], ids, refc, out);
                    push_local([q[1], q[2], q[3], apex], ids, refc, out);
                }
            }
            _ => {}
        }
    }
}

/// Split a hexahedron (VTK order). Every quad face is cut along the
/// diagonal through its smallest-id corner. When none of the three faces
/// opposite the smallest corner `v` is cut through the corner opposite `v`,
/// the five-tetrahedron split fits those diagonals; otherwise the cone from
/// `v` over the three far faces (six tetrahedra) does. Both always exist, so
/// no Steiner point is ever needed.
fn split_hex(ids: &[u32], out: &mut Vec<[VertId; 4]>) {
    let apex = argmin(ids);
    let dist = |i: usize, j: usize| -> i32 {
        match (HEX_REF.get(i), HEX_REF.get(j)) {
            (Some(a), Some(b)) => (0..3).map(|k| (a[k] - b[k]).abs()).sum(),
            _ => -1,
        }
    };
    let far = (0..8).find(|&j| dist(apex, j) == 3).unwrap_or(6);
    let mut through_far = false;
    for f in HEX_FACES {
        if f.contains(&apex) {
            continue;
        }
        if let [a, b, c, d] = *f {
            let (p, q) = quad_diagonal([a, b, c, d], ids);
            if p == far || q == far {
                through_far = true;
            }
        }
    }
    if through_far {
        cone(ids, &HEX_FACES, &HEX_REF, out);
        return;
    }
    let at =
        |from: usize, d: i32| -> Vec<usize> { (0..8).filter(|&j| dist(from, j) == d).collect() };
    if let [a, b, c] = at(apex, 2)[..] {
        push_local([apex, a, b, c], ids, &HEX_REF, out);
    }
    let mut corners = at(apex, 1);
    corners.push(far);
    for corner in corners {
        if let [a, b, c] = at(corner, 1)[..] {
            push_local([corner, a, b, c], ids, &HEX_REF, out);
        }
    }
}

/// Turn VTK cells into tetrahedra.
///
/// Cell `i` has type `types[i]` and the point ids
/// `conn[offsets[i]..offsets[i + 1]]` (so `offsets` has one more entry than
/// `types`).
///
/// - Tetrahedra (10) are kept as they are.
/// - Hexahedra (12), voxels (11), wedges (13) and pyramids (14) are split
///   into 5 or 6, 5 or 6, 3 and 2 tetrahedra. Every quadrilateral face is cut
///   along the diagonal through its corner with the smallest global point id
///   (Dompierre et al. 1999), so two cells sharing a quad cut it the same way
///   and the result is conforming across cells of any of these types. Inside
///   a cell the tetrahedra are the cone from its smallest-id corner over the
///   faces not containing it (a hexahedron uses the 5-split when its
///   diagonals allow it); that is valid for every diagonal pattern this rule
///   produces, so no Steiner points are needed. Cells are assumed convex;
///   cells with repeated point ids give tetrahedra that [`Mesh::new`] drops.
/// - Empty cells and vertices, lines, triangles, quads and other
///   lower-dimensional cells (types 0–9) are skipped with one warning.
/// - Anything else is [`Problem::Unsupported`], naming each type and count.
///
/// Point ids must be in `0..npoints` and each cell must have the number of
/// points its type requires; otherwise [`Problem::Value`].
pub fn tetrahedralize(
    npoints: usize,
    types: &[i64],
    offsets: &[usize],
    conn: &[i64],
) -> Result<CellSplit, Problem> {
    if offsets.len() != types.len().saturating_add(1) {
        return Err(Problem::Value(format!(
            "{} cell offsets for {} cell types",
            offsets.len(),
            types.len()
        )));
    }
    let mut out = CellSplit {
        tets: Vec::with_capacity(types.len()),
        warnings: Vec::new(),
    };
    let mut skipped: BTreeMap<i64, usize> = BTreeMap::new();
    let mut unsupported: BTreeMap<i64, usize> = BTreeMap::new();
    let mut ids = [0u32; 8];
    for (i, (&ty, w)) in types.iter().zip(offsets.windows(2)).enumerate() {
        let (s, e) = (w[0], w[1]);
        let cell = match conn.get(s..e) {
            Some(c) if s <= e => c,
            _ => {
                return Err(Problem::Value(format!(
                    "cell {i}: points {s}..{e} are outside the {} connectivity entries",
                    conn.len()
                )))
            }
        };
        let need = match ty {
            cell_type::TETRA => 4,
            cell_type::VOXEL | cell_type::HEXAHEDRON => 8,
            cell_type::WEDGE => 6,
            cell_type::PYRAMID => 5,
            0..=9 => {
                *skipped.entry(ty).or_insert(0) += 1;
                continue;
            }
            _ => {
                *unsupported.entry(ty).or_insert(0) += 1;
                continue;
            }
        };
        if cell.len() != need {
            return Err(Problem::Value(format!(
                "cell {i}: a {} needs {need} points, this one has {}",
                cell_type_name(ty),
                cell.len()
            )));
        }
        for (slot, &v) in ids.iter_mut().zip(cell) {
            match u32::try_from(v) {
                Ok(u) if (u as usize) < npoints => *slot = u,
                _ => {
                    return Err(Problem::Value(format!(
                        "cell {i} names point {v}, but there are {npoints} points"
                    )))
                }
            }
        }
        let ids = &ids[..need];
        match ty {
            cell_type::TETRA => out.tets.push([
                VertId(ids[0]),
                VertId(ids[1]),
                VertId(ids[2]),
                VertId(ids[3]),
            ]),
            cell_type::VOXEL => {
                let hex = VOXEL_ORDER.map(|k| ids[k]);
                split_hex(&hex, &mut out.tets);
            }
            cell_type::HEXAHEDRON => split_hex(ids, &mut out.tets),
            cell_type::WEDGE => cone(ids, &WEDGE_FACES, &WEDGE_REF, &mut out.tets),
            _ => cone(ids, &PYRAMID_FACES, &PYRAMID_REF, &mut out.tets),
        }
    }
    let list = |m: &BTreeMap<i64, usize>| -> String {
        m.iter()
            .map(|(t, n)| format!("{n} of type {t} ({})", cell_type_name(*t)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if !unsupported.is_empty() {
        let total: usize = unsupported.values().sum();
        return Err(Problem::Unsupported(format!(
            "{total} cells of unsupported types: {}; only linear tetrahedra, hexahedra, \
             voxels, wedges and pyramids are read",
            list(&unsupported)
        )));
    }
    if !skipped.is_empty() {
        let total: usize = skipped.values().sum();
        out.warnings.push(format!(
            "skipped {total} cells that are not volumes: {}",
            list(&skipped)
        ));
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Numbers (shared with vtu.rs)
// ---------------------------------------------------------------------------

/// A numeric element type of an array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Num {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Num {
    /// Bytes per element.
    pub(crate) fn size(self) -> usize {
        match self {
            Num::I8 | Num::U8 => 1,
            Num::I16 | Num::U16 => 2,
            Num::I32 | Num::U32 | Num::F32 => 4,
            Num::I64 | Num::U64 | Num::F64 => 8,
        }
    }

    /// Read one element from exactly `size()` bytes.
    fn raw(self, b: &[u8], big: bool) -> Raw {
        let mut a = [0u8; 8];
        let n = self.size().min(b.len());
        a[..n].copy_from_slice(&b[..n]);
        if big {
            a[..n].reverse();
        }
        match self {
            Num::I8 => Raw::I(a[0] as i8 as i64),
            Num::U8 => Raw::I(a[0] as i64),
            Num::I16 => Raw::I(i16::from_le_bytes([a[0], a[1]]) as i64),
            Num::U16 => Raw::I(u16::from_le_bytes([a[0], a[1]]) as i64),
            Num::I32 => Raw::I(i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as i64),
            Num::U32 => Raw::I(u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as i64),
            Num::I64 => Raw::I(i64::from_le_bytes(a)),
            Num::U64 => {
                let v = u64::from_le_bytes(a);
                i64::try_from(v).map_or(Raw::Big(v), Raw::I)
            }
            Num::F32 => Raw::F(f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64),
            Num::F64 => Raw::F(f64::from_le_bytes(a)),
        }
    }
}

/// One decoded element.
enum Raw {
    I(i64),
    Big(u64),
    F(f64),
}

/// Decode packed elements as floats.
pub(crate) fn decode_f64(bytes: &[u8], num: Num, big: bool) -> Vec<f64> {
    bytes
        .chunks_exact(num.size())
        .map(|c| match num.raw(c, big) {
            Raw::I(v) => v as f64,
            Raw::Big(v) => v as f64,
            Raw::F(v) => v,
        })
        .collect()
}

/// Decode packed elements as integers; `Err(index)` names the first element
/// that is not an integer in `i64` range.
pub(crate) fn decode_i64(bytes: &[u8], num: Num, big: bool) -> Result<Vec<i64>, usize> {
    let mut out = Vec::with_capacity(bytes.len() / num.size());
    for (i, c) in bytes.chunks_exact(num.size()).enumerate() {
        out.push(match num.raw(c, big) {
            Raw::I(v) => v,
            Raw::Big(_) => return Err(i),
            Raw::F(v) => float_to_int(v).ok_or(i)?,
        });
    }
    Ok(out)
}

/// An integral float as an integer.
fn float_to_int(v: f64) -> Option<i64> {
    if v.fract() == 0.0 && v.abs() < 9.0e18 {
        Some(v as i64)
    } else {
        None
    }
}

/// Parse an ASCII integer token (an integral float is accepted too).
pub(crate) fn parse_int(tok: &[u8]) -> Option<i64> {
    let s = std::str::from_utf8(tok).ok()?;
    s.parse::<i64>()
        .ok()
        .or_else(|| s.parse::<f64>().ok().and_then(float_to_int))
}

/// Parse an ASCII float token.
pub(crate) fn parse_float(tok: &[u8]) -> Option<f64> {
    std::str::from_utf8(tok).ok()?.parse::<f64>().ok()
}

/// A field from `ncomp`-component tuples: the values themselves, or the
/// Euclidean magnitude of each tuple.
pub(crate) fn field_from(name: String, values: &[f64], ncomp: usize) -> Field {
    if ncomp <= 1 {
        return Field::new(name, values.iter().map(|&v| v as f32).collect());
    }
    Field::new(
        name,
        values
            .chunks_exact(ncomp)
            .map(|t| t.iter().map(|v| v * v).sum::<f64>().sqrt() as f32)
            .collect(),
    )
}

/// The legacy type keyword's element type.
fn legacy_num(word: &[u8]) -> Result<Num, Problem> {
    let w = String::from_utf8_lossy(word).to_ascii_lowercase();
    Ok(match w.as_str() {
        "unsigned_char" | "vtktypeuint8" => Num::U8,
        "char" | "signed_char" | "vtktypeint8" => Num::I8,
        "unsigned_short" | "vtktypeuint16" => Num::U16,
        "short" | "vtktypeint16" => Num::I16,
        "unsigned_int" | "vtktypeuint32" => Num::U32,
        // VTK writes vtkIdType arrays as 32-bit ints in legacy files.
        "int" | "vtkidtype" | "vtktypeint32" => Num::I32,
        "unsigned_long" | "vtktypeuint64" => Num::U64,
        "long" | "vtktypeint64" => Num::I64,
        "float" | "vtktypefloat32" => Num::F32,
        "double" | "vtktypefloat64" => Num::F64,
        _ => {
            return Err(Problem::Unsupported(format!(
                "data type {w:?} (only numeric types are read)"
            )))
        }
    })
}

/// Decode `%XX` escapes VTK writes into names.
fn decode_name(raw: &[u8]) -> String {
    let mut out = Vec::with_capacity(raw.len());
    let mut i = 0;
    while let Some(&c) = raw.get(i) {
        if c == b'%' {
            let hex = raw
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            if let Some(b) = hex {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(c);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

// ---------------------------------------------------------------------------
// The legacy reader
// ---------------------------------------------------------------------------

/// A cursor over the file: keyword lines, ASCII tokens, raw binary bytes.
struct Cur<'a> {
    b: &'a [u8],
    pos: usize,
    /// 1-based line number of `pos` (meaningful in text only).
    line: usize,
    binary: bool,
    /// Where the last keyword line started.
    kw: At,
}

/// An error before the path is attached.
type Fail = (At, Problem);

impl<'a> Cur<'a> {
    fn at(&self) -> At {
        if self.binary {
            At::Byte(self.pos as u64)
        } else {
            At::Line(self.line)
        }
    }

    fn rest(&self) -> usize {
        self.b.len().saturating_sub(self.pos)
    }

    fn skip_ws(&mut self) {
        while let Some(&c) = self.b.get(self.pos) {
            if c == b'\n' {
                self.line += 1;
            } else if !c.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
    }

    fn token(&mut self) -> Option<&'a [u8]> {
        self.skip_ws();
        let s = self.pos;
        while let Some(&c) = self.b.get(self.pos) {
            if c.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        if s == self.pos {
            None
        } else {
            self.b.get(s..self.pos)
        }
    }

    /// The next line as it is (without `\n` / `\r\n`), or `None` at the end.
    fn raw_line(&mut self) -> Option<&'a [u8]> {
        let rest = self.b.get(self.pos..)?;
        if rest.is_empty() {
            return None;
        }
        let (line, used) = match rest.iter().position(|&c| c == b'\n') {
            Some(n) => (&rest[..n], n + 1),
            None => (rest, rest.len()),
        };
        self.pos += used;
        self.line += 1;
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    }

    /// The next non-blank line, with its line number, split into tokens.
    fn line(&mut self) -> Option<(At, Vec<&'a [u8]>)> {
        loop {
            let at = self.at();
            let l = self.raw_line()?;
            let toks: Vec<&[u8]> = l
                .split(|c| c.is_ascii_whitespace())
                .filter(|t| !t.is_empty())
                .collect();
            if !toks.is_empty() {
                self.kw = at;
                return Some((at, toks));
            }
        }
    }

    /// The first token of the next non-blank line, without consuming it.
    fn peek_keyword(&mut self) -> Option<String> {
        let (pos, line) = (self.pos, self.line);
        let k = self.line().and_then(|(_, t)| {
            t.first()
                .map(|w| String::from_utf8_lossy(w).to_ascii_uppercase())
        });
        self.pos = pos;
        self.line = line;
        k
    }

    /// Skip a `METADATA` block (up to the next blank line) if one follows.
    fn skip_metadata(&mut self) {
        if self.peek_keyword().as_deref() != Some("METADATA") {
            return;
        }
        let _ = self.line();
        while let Some(l) = self.raw_line() {
            if l.iter().all(|c| c.is_ascii_whitespace()) {
                break;
            }
        }
    }

    /// The bytes of `count` binary values of type `num`.
    fn bin(&mut self, count: usize, num: Num, what: &str) -> Result<&'a [u8], Fail> {
        let need = count.checked_mul(num.size()).ok_or_else(|| {
            (
                self.at(),
                Problem::Header(format!("{what}: {count} values overflow")),
            )
        })?;
        if need > self.rest() {
            return Err((
                self.at(),
                Problem::Truncated {
                    needed: (self.pos as u64).saturating_add(need as u64),
                    len: self.b.len() as u64,
                },
            ));
        }
        let bytes = self.b.get(self.pos..self.pos + need).unwrap_or(&[]);
        self.pos += need;
        Ok(bytes)
    }

    /// `count` ASCII tokens parsed by `parse`, after checking that the bytes
    /// left can hold them (every value takes a character and a separator).
    fn text<T>(
        &mut self,
        count: usize,
        what: &str,
        kind: &str,
        parse: impl Fn(&[u8]) -> Option<T>,
    ) -> Result<Vec<T>, Fail> {
        if count > self.rest() / 2 + 1 {
            return Err((
                self.kw,
                Problem::Header(format!(
                    "{what} declares {count} values, but only {} bytes remain",
                    self.rest()
                )),
            ));
        }
        let mut out = Vec::with_capacity(count);
        for k in 0..count {
            let t = self.token().ok_or_else(|| {
                (
                    self.at(),
                    Problem::Syntax(format!("{what}: the file ends after {k} of {count} values")),
                )
            })?;
            let v = parse(t).ok_or_else(|| {
                (
                    At::Line(self.line),
                    Problem::Syntax(format!(
                        "{what}: expected {kind}, found {:?}",
                        String::from_utf8_lossy(t)
                    )),
                )
            })?;
            out.push(v);
        }
        Ok(out)
    }

    fn floats(&mut self, count: usize, num: Num, what: &str) -> Result<Vec<f64>, Fail> {
        if self.binary {
            let b = self.bin(count, num, what)?;
            Ok(decode_f64(b, num, true))
        } else {
            self.text(count, what, "a number", parse_float)
        }
    }

    fn ints(&mut self, count: usize, num: Num, what: &str) -> Result<Vec<i64>, Fail> {
        if self.binary {
            let at = self.at();
            let b = self.bin(count, num, what)?;
            decode_i64(b, num, true).map_err(|i| {
                (
                    at,
                    Problem::Value(format!("{what}: value {i} is not an integer in range")),
                )
            })
        } else {
            self.text(count, what, "an integer", parse_int)
        }
    }
}

/// Which attribute section the cursor is in.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Section {
    None,
    Point(usize),
    Cell(usize),
}

fn upper(t: &[u8]) -> String {
    String::from_utf8_lossy(t).to_ascii_uppercase()
}

/// Token `i` of a keyword line as a non-negative count.
fn count_arg(toks: &[&[u8]], i: usize, at: At, what: &str) -> Result<usize, Fail> {
    let t = toks
        .get(i)
        .ok_or_else(|| (at, Problem::Syntax(format!("{what}: missing count"))))?;
    parse_int(t)
        .and_then(|v| usize::try_from(v).ok())
        .ok_or_else(|| {
            (
                at,
                Problem::Header(format!(
                    "{what}: bad count {:?}",
                    String::from_utf8_lossy(t)
                )),
            )
        })
}

fn arg<'t>(toks: &[&'t [u8]], i: usize, at: At, what: &str) -> Result<&'t [u8], Fail> {
    toks.get(i)
        .copied()
        .ok_or_else(|| (at, Problem::Syntax(format!("{what}: missing argument {i}"))))
}

fn typed(word: &[u8], at: At) -> Result<Num, Fail> {
    legacy_num(word).map_err(|p| (at, p))
}

/// Everything parsed so far.
#[derive(Default)]
struct Legacy {
    points: Option<Vec<Vec3>>,
    /// Cell types, offsets (ncells + 1), connectivity.
    cells: Option<(Vec<usize>, Vec<i64>)>,
    cells_at: Option<At>,
    types: Option<Vec<i64>>,
    fields: Vec<Field>,
    warnings: Vec<String>,
}

/// Parse a legacy `.vtk` file held in memory.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<MeshParts, ReadError> {
    parse_inner(bytes).map_err(|(at, p)| ReadError::new(path, at, p))
}

fn parse_inner(bytes: &[u8]) -> Result<MeshParts, Fail> {
    let mut c = Cur {
        b: bytes,
        pos: 0,
        line: 1,
        binary: false,
        kw: At::Line(1),
    };
    let first = c
        .raw_line()
        .ok_or((At::File, Problem::Syntax("empty file".into())))?;
    let first = String::from_utf8_lossy(first);
    if !first
        .trim_start()
        .to_ascii_lowercase()
        .starts_with("# vtk datafile")
    {
        return Err((
            At::Line(1),
            Problem::Header(
                "not a VTK legacy file: expected \"# vtk DataFile Version x.x\"".into(),
            ),
        ));
    }
    if c.raw_line().is_none() {
        return Err((
            At::Line(2),
            Problem::Syntax("the file ends before its title line".into()),
        ));
    }
    let (at, fmt) = c.line().ok_or((
        At::Line(3),
        Problem::Syntax("missing ASCII / BINARY line".into()),
    ))?;
    match fmt.first().map(|t| upper(t)).as_deref() {
        Some("ASCII") => {}
        Some("BINARY") => c.binary = true,
        _ => {
            return Err((
                at,
                Problem::Header("expected ASCII or BINARY on the third line".into()),
            ))
        }
    }
    let (at, ds) = c
        .line()
        .ok_or((c.at(), Problem::Syntax("missing DATASET line".into())))?;
    if ds.first().map(|t| upper(t)).as_deref() != Some("DATASET") {
        return Err((at, Problem::Syntax("expected DATASET".into())));
    }
    let kind = ds.get(1).map(|t| upper(t)).unwrap_or_default();
    if kind != "UNSTRUCTURED_GRID" {
        return Err((
            at,
            Problem::Unsupported(format!("DATASET {kind}: only UNSTRUCTURED_GRID is read")),
        ));
    }
    let mut st = Legacy::default();
    let mut section = Section::None;
    let mut cell_arrays = 0usize;
    while let Some((at, toks)) = c.line() {
        let key = toks.first().map(|t| upper(t)).unwrap_or_default();
        let in_cell = matches!(section, Section::Cell(_));
        match keyword(&mut c, &mut st, &mut section, at, &key, &toks) {
            Ok(()) => {
                if in_cell && is_attribute(&key) {
                    cell_arrays += 1;
                }
            }
            Err(e) if in_cell && key != "POINT_DATA" => {
                st.warnings.push(format!(
                    "ignored the rest of the file from {} (inside CELL_DATA): {}",
                    e.0, e.1
                ));
                break;
            }
            Err(e) => return Err(e),
        }
    }
    if cell_arrays > 0 {
        st.warnings.push(format!(
            "ignored {cell_arrays} CELL_DATA arrays (only point data is used)"
        ));
    }
    let points = st
        .points
        .ok_or((At::File, Problem::Syntax("no POINTS section".into())))?;
    let (offsets, conn) = st
        .cells
        .ok_or((At::File, Problem::Syntax("no CELLS section".into())))?;
    let types = st
        .types
        .ok_or((At::File, Problem::Syntax("no CELL_TYPES section".into())))?;
    if types.len() + 1 != offsets.len() {
        return Err((
            st.cells_at.unwrap_or(At::File),
            Problem::Value(format!(
                "CELLS has {} cells but CELL_TYPES has {}",
                offsets.len().saturating_sub(1),
                types.len()
            )),
        ));
    }
    let split = tetrahedralize(points.len(), &types, &offsets, &conn)
        .map_err(|p| (st.cells_at.unwrap_or(At::File), p))?;
    let mut warnings = st.warnings;
    warnings.extend(split.warnings);
    Ok(MeshParts {
        positions: points,
        tets: split.tets,
        fields: st.fields,
        warnings,
    })
}

fn is_attribute(key: &str) -> bool {
    matches!(
        key,
        "SCALARS"
            | "COLOR_SCALARS"
            | "LOOKUP_TABLE"
            | "VECTORS"
            | "NORMALS"
            | "TEXTURE_COORDINATES"
            | "TENSORS"
            | "TENSORS6"
            | "FIELD"
            | "GLOBAL_IDS"
            | "PEDIGREE_IDS"
            | "EDGE_FLAGS"
            | "TANGENTS"
            | "RATIONAL_WEIGHTS"
            | "HIGHERORDERDEGREES"
    )
}

/// Handle one keyword line.
fn keyword(
    c: &mut Cur<'_>,
    st: &mut Legacy,
    section: &mut Section,
    at: At,
    key: &str,
    toks: &[&[u8]],
) -> Result<(), Fail> {
    match key {
        "POINTS" => {
            if st.points.is_some() {
                return Err((at, Problem::Syntax("a second POINTS section".into())));
            }
            let n = count_arg(toks, 1, at, "POINTS")?;
            let num = typed(arg(toks, 2, at, "POINTS")?, at)?;
            let n3 = n
                .checked_mul(3)
                .ok_or((at, Problem::Header(format!("POINTS {n}: too many"))))?;
            let v = c.floats(n3, num, &format!("POINTS {n}"))?;
            st.points = Some(
                v.chunks_exact(3)
                    .map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32))
                    .collect(),
            );
            c.skip_metadata();
        }
        "CELLS" => {
            if st.cells.is_some() {
                return Err((at, Problem::Syntax("a second CELLS section".into())));
            }
            let a = count_arg(toks, 1, at, "CELLS")?;
            let b = count_arg(toks, 2, at, "CELLS")?;
            st.cells_at = Some(at);
            if c.peek_keyword().as_deref() == Some("OFFSETS") {
                st.cells = Some(cells_51(c, a, b)?);
            } else {
                st.cells = Some(cells_old(c, at, a, b)?);
            }
        }
        "CELL_TYPES" => {
            if st.types.is_some() {
                return Err((at, Problem::Syntax("a second CELL_TYPES section".into())));
            }
            let n = count_arg(toks, 1, at, "CELL_TYPES")?;
            st.types = Some(c.ints(n, Num::I32, "CELL_TYPES")?);
            c.skip_metadata();
        }
        "POINT_DATA" => {
            let n = count_arg(toks, 1, at, "POINT_DATA")?;
            let np = st.points.as_ref().map(Vec::len);
            if np.is_some_and(|np| np != n) {
                return Err((
                    at,
                    Problem::Value(format!(
                        "POINT_DATA {n} for {} points",
                        np.unwrap_or_default()
                    )),
                ));
            }
            *section = Section::Point(n);
        }
        "CELL_DATA" => {
            let n = count_arg(toks, 1, at, "CELL_DATA")?;
            *section = Section::Cell(n);
        }
        "FIELD" if *section == Section::None => {
            // Dataset-level field data (time, cycle, ...): read past it.
            field_block(c, at, toks, None)?;
            st.warnings.push("ignored dataset-level FIELD data".into());
        }
        "METADATA" => {
            while let Some(l) = c.raw_line() {
                if l.iter().all(|ch| ch.is_ascii_whitespace()) {
                    break;
                }
            }
        }
        k if is_attribute(k) => {
            let n = match *section {
                Section::Point(n) | Section::Cell(n) => n,
                Section::None => {
                    return Err((
                        at,
                        Problem::Syntax(format!("{k} outside POINT_DATA / CELL_DATA")),
                    ))
                }
            };
            let keep = matches!(section, Section::Point(_));
            let found = attribute(c, at, k, toks, n)?;
            for (name, field) in found {
                match field {
                    Some(f) if keep => {
                        if st.fields.iter().any(|g| g.name == f.name) {
                            st.warnings
                                .push(format!("ignored a second point array named {:?}", f.name));
                        } else {
                            st.fields.push(f);
                        }
                    }
                    None if keep => st
                        .warnings
                        .push(format!("ignored point attribute {k} {name:?}")),
                    _ => {}
                }
            }
        }
        _ => return Err((at, Problem::Syntax(format!("unknown keyword {key:?}")))),
    }
    Ok(())
}

/// The old layout: `size` integers, each cell its count then its ids.
fn cells_old(
    c: &mut Cur<'_>,
    at: At,
    ncells: usize,
    size: usize,
) -> Result<(Vec<usize>, Vec<i64>), Fail> {
    if ncells > size {
        return Err((
            at,
            Problem::Header(format!(
                "CELLS {ncells} {size}: more cells than list entries"
            )),
        ));
    }
    let list = c.ints(size, Num::I32, "CELLS")?;
    c.skip_metadata();
    let mut offsets = Vec::with_capacity(ncells + 1);
    let mut conn = Vec::with_capacity(size - ncells);
    offsets.push(0);
    let mut p = 0usize;
    for i in 0..ncells {
        let n = list
            .get(p)
            .and_then(|&n| usize::try_from(n).ok())
            .ok_or_else(|| {
                (
                    at,
                    Problem::Value(format!("CELLS: cell {i} has a bad point count")),
                )
            })?;
        let ids = list.get(p + 1..).and_then(|r| r.get(..n)).ok_or_else(|| {
            (
                at,
                Problem::Value(format!(
                    "CELLS: cell {i} declares {n} points, past the end of the {size}-entry list"
                )),
            )
        })?;
        conn.extend_from_slice(ids);
        offsets.push(conn.len());
        p += 1 + n;
    }
    if p != size {
        return Err((
            at,
            Problem::Value(format!(
                "CELLS declares {size} list entries but its {ncells} cells use {p}"
            )),
        ));
    }
    Ok((offsets, conn))
}

/// The 5.1 layout: `OFFSETS` and `CONNECTIVITY` arrays.
fn cells_51(c: &mut Cur<'_>, noff: usize, nconn: usize) -> Result<(Vec<usize>, Vec<i64>), Fail> {
    let (at, toks) = c
        .line()
        .ok_or((c.at(), Problem::Syntax("missing OFFSETS".into())))?;
    let num = typed(arg(&toks, 1, at, "OFFSETS")?, at)?;
    let offs = c.ints(noff, num, "OFFSETS")?;
    c.skip_metadata();
    let (cat, toks) = c
        .line()
        .ok_or((c.at(), Problem::Syntax("missing CONNECTIVITY".into())))?;
    if toks.first().map(|t| upper(t)).as_deref() != Some("CONNECTIVITY") {
        return Err((
            cat,
            Problem::Syntax("expected CONNECTIVITY after OFFSETS".into()),
        ));
    }
    let num = typed(arg(&toks, 1, cat, "CONNECTIVITY")?, cat)?;
    let conn = c.ints(nconn, num, "CONNECTIVITY")?;
    c.skip_metadata();
    let mut offsets = Vec::with_capacity(offs.len().max(1));
    for (i, &o) in offs.iter().enumerate() {
        let o = usize::try_from(o).ok().filter(|&o| o <= conn.len());
        let prev = offsets.last().copied().unwrap_or(0);
        match o {
            Some(o) if o >= prev && (i > 0 || o == 0) => offsets.push(o),
            _ => {
                return Err((
                    at,
                    Problem::Value(format!(
                        "OFFSETS: entry {i} is not a non-decreasing offset within the {} connectivity entries, starting at 0",
                        conn.len()
                    )),
                ))
            }
        }
    }
    if offsets.is_empty() {
        offsets.push(0);
    }
    if offsets.last().copied() != Some(conn.len()) {
        return Err((
            at,
            Problem::Value(format!(
                "OFFSETS ends at {} but CONNECTIVITY has {} entries",
                offsets.last().copied().unwrap_or(0),
                conn.len()
            )),
        ));
    }
    Ok((offsets, conn))
}

/// A `FIELD name narrays` block. Arrays whose tuple count is `keep_tuples`
/// become fields; the others are read past. Returns (name, field) pairs.
fn field_block(
    c: &mut Cur<'_>,
    at: At,
    toks: &[&[u8]],
    keep_tuples: Option<usize>,
) -> Result<Vec<(String, Option<Field>)>, Fail> {
    let narrays = count_arg(toks, 2, at, "FIELD")?;
    // Each array needs at least a header line.
    if narrays > c.rest() / 2 + 1 {
        return Err((
            at,
            Problem::Header(format!(
                "FIELD declares {narrays} arrays in {} bytes",
                c.rest()
            )),
        ));
    }
    let mut out = Vec::new();
    for _ in 0..narrays {
        let (aat, a) = c.line().ok_or((
            c.at(),
            Problem::Syntax("FIELD: the file ends before an array".into()),
        ))?;
        let name = decode_name(arg(&a, 0, aat, "FIELD array")?);
        if name == "NULL_ARRAY" {
            continue;
        }
        let ncomp = count_arg(&a, 1, aat, "FIELD array components")?;
        let ntup = count_arg(&a, 2, aat, "FIELD array tuples")?;
        let num = typed(arg(&a, 3, aat, "FIELD array type")?, aat)?;
        let n = ncomp
            .checked_mul(ntup)
            .ok_or((aat, Problem::Header("FIELD array size overflows".into())))?;
        let v = c.floats(n, num, "FIELD array")?;
        c.skip_metadata();
        let f =
            (keep_tuples == Some(ntup) && ncomp >= 1).then(|| field_from(name.clone(), &v, ncomp));
        out.push((name, f));
    }
    Ok(out)
}

/// One attribute of a POINT_DATA / CELL_DATA section with `n` tuples.
fn attribute(
    c: &mut Cur<'_>,
    at: At,
    key: &str,
    toks: &[&[u8]],
    n: usize,
) -> Result<Vec<(String, Option<Field>)>, Fail> {
    let name = || -> Result<String, Fail> { Ok(decode_name(arg(toks, 1, at, key)?)) };
    let simple =
        |c: &mut Cur<'_>, ncomp: usize, num: Num, keep: bool| -> Result<Option<Field>, Fail> {
            let total = n
                .checked_mul(ncomp)
                .ok_or((at, Problem::Header(format!("{key}: size overflows"))))?;
            let v = c.floats(total, num, key)?;
            c.skip_metadata();
            Ok(keep
                .then(|| field_from(decode_name(toks.get(1).copied().unwrap_or(b"")), &v, ncomp)))
        };
    let one =
        |f: Option<Field>| -> Result<Vec<(String, Option<Field>)>, Fail> { Ok(vec![(name()?, f)]) };
    match key {
        "SCALARS" => {
            let num = typed(arg(toks, 2, at, key)?, at)?;
            let ncomp = match toks.get(3) {
                Some(t) => parse_int(t)
                    .and_then(|v| usize::try_from(v).ok())
                    .filter(|&v| (1..=4).contains(&v))
                    .ok_or((at, Problem::Header("SCALARS: bad component count".into())))?,
                None => 1,
            };
            if c.peek_keyword().as_deref() == Some("LOOKUP_TABLE") {
                let _ = c.line();
            }
            let f = simple(c, ncomp, num, true)?;
            one(f)
        }
        "VECTORS" | "NORMALS" => {
            let num = typed(arg(toks, 2, at, key)?, at)?;
            let f = simple(c, 3, num, true)?;
            one(f)
        }
        "TENSORS" | "TENSORS6" => {
            let num = typed(arg(toks, 2, at, key)?, at)?;
            simple(c, if key == "TENSORS" { 9 } else { 6 }, num, false)?;
            one(None)
        }
        "TANGENTS" | "HIGHERORDERDEGREES" => {
            let num = typed(arg(toks, 2, at, key)?, at)?;
            simple(c, 3, num, false)?;
            one(None)
        }
        "GLOBAL_IDS" | "PEDIGREE_IDS" | "EDGE_FLAGS" | "RATIONAL_WEIGHTS" => {
            let num = typed(arg(toks, 2, at, key)?, at)?;
            simple(c, 1, num, false)?;
            one(None)
        }
        "TEXTURE_COORDINATES" => {
            let dim = count_arg(toks, 2, at, key)?;
            let num = typed(arg(toks, 3, at, key)?, at)?;
            simple(c, dim, num, false)?;
            one(None)
        }
        "COLOR_SCALARS" => {
            let ncomp = count_arg(toks, 2, at, key)?;
            let num = if c.binary { Num::U8 } else { Num::F32 };
            simple(c, ncomp, num, false)?;
            one(None)
        }
        "LOOKUP_TABLE" => {
            // A table definition: `size` RGBA entries.
            let size = count_arg(toks, 2, at, key)?;
            let total = size
                .checked_mul(4)
                .ok_or((at, Problem::Header("LOOKUP_TABLE: size overflows".into())))?;
            let num = if c.binary { Num::U8 } else { Num::F32 };
            c.floats(total, num, key)?;
            Ok(Vec::new())
        }
        "FIELD" => field_block(c, at, toks, Some(n)),
        _ => Err((at, Problem::Syntax(format!("unknown attribute {key:?}")))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII_OLD: &str = "# vtk DataFile Version 3.0\n\
        two tets\n\
        ASCII\n\
        DATASET UNSTRUCTURED_GRID\n\
        POINTS 5 float\n\
        0 0 0  1 0 0  0 1 0\n\
        0 0 1  1 1 1\n\
        CELLS 2 10\n\
        4 0 1 2 3\n\
        4 4 1 3 2\n\
        CELL_TYPES 2\n\
        10\n10\n\
        CELL_DATA 2\n\
        SCALARS c int 1\n\
        LOOKUP_TABLE default\n\
        7 8\n\
        POINT_DATA 5\n\
        SCALARS s float\n\
        LOOKUP_TABLE default\n\
        0 1 2 3 4\n\
        VECTORS vel double\n\
        3 4 0  0 0 0  1 0 0  0 1 0  0 0 2\n\
        FIELD FieldData 1\n\
        temp%20K 1 5 float\n\
        5 6 7 8 9\n";

    fn p() -> &'static Path {
        Path::new("t.vtk")
    }

    #[test]
    fn ascii_old_layout() {
        let parts = parse(p(), ASCII_OLD.as_bytes()).unwrap();
        assert_eq!(parts.positions.len(), 5);
        assert_eq!(parts.tets.len(), 2);
        let names: Vec<_> = parts.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["s", "vel", "temp K"]);
        assert_eq!(parts.fields[1].values[0], 5.0);
        assert_eq!(parts.fields[2].values[4], 9.0);
        assert!(parts.warnings.iter().any(|w| w.contains("CELL_DATA")));
        let m = Mesh::new(parts).unwrap();
        assert_eq!(m.topology().faces.len(), 7);
    }

    /// Big-endian bytes of a legacy binary file with the given cell layout.
    fn binary_file(new_layout: bool) -> Vec<u8> {
        let mut b = b"# vtk DataFile Version 5.1\nbin\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 double\n".to_vec();
        let pts: [f64; 15] = [0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1., 1., 1., 1.];
        for v in pts {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.extend_from_slice(b"\n");
        if new_layout {
            b.extend_from_slice(b"CELLS 3 8\nOFFSETS vtktypeint64\n");
            for o in [0i64, 4, 8] {
                b.extend_from_slice(&o.to_be_bytes());
            }
            b.extend_from_slice(b"\nCONNECTIVITY vtktypeint64\n");
            for v in [0i64, 1, 2, 3, 4, 1, 3, 2] {
                b.extend_from_slice(&v.to_be_bytes());
            }
            b.extend_from_slice(b"\nMETADATA\nINFORMATION 0\n\n");
        } else {
            b.extend_from_slice(b"CELLS 2 10\n");
            for v in [4i32, 0, 1, 2, 3, 4, 4, 1, 3, 2] {
                b.extend_from_slice(&v.to_be_bytes());
            }
            b.extend_from_slice(b"\n");
        }
        b.extend_from_slice(b"CELL_TYPES 2\n");
        for v in [10i32, 10] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.extend_from_slice(b"\nPOINT_DATA 5\nSCALARS s float 1\nLOOKUP_TABLE default\n");
        for v in [0.5f32, 1.5, 2.5, 3.5, 4.5] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.extend_from_slice(b"\n");
        b
    }

    #[test]
    fn binary_both_layouts() {
        for new in [false, true] {
            let parts = parse(p(), &binary_file(new)).unwrap();
            assert_eq!(parts.positions[4], Vec3::ONE);
            assert_eq!(parts.tets.len(), 2);
            assert_eq!(parts.tets[1], [VertId(4), VertId(1), VertId(3), VertId(2)]);
            assert_eq!(parts.fields[0].values, vec![0.5, 1.5, 2.5, 3.5, 4.5]);
            Mesh::new(parts).unwrap();
        }
    }

    #[test]
    fn ascii_51_layout() {
        let s = "# vtk DataFile Version 5.1\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n\
                 POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\n\
                 CELLS 3 5\nOFFSETS vtktypeint64\n0 4 5\nCONNECTIVITY vtktypeint64\n0 1 2 3 2\n\
                 CELL_TYPES 2\n10 1\n";
        let parts = parse(p(), s.as_bytes()).unwrap();
        assert_eq!(parts.tets.len(), 1);
        assert!(
            parts.warnings[0].contains("skipped 1 cells"),
            "{:?}",
            parts.warnings
        );
    }

    #[test]
    fn errors_name_the_problem() {
        let bad = |s: &str| parse(p(), s.as_bytes()).unwrap_err().to_string();
        let head = "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n";
        let e = bad(&format!("{head}POINTS 2147483648 float\n0 0 0\n"));
        assert!(e.contains("t.vtk: line 5: bad header"), "{e}");
        let e = bad(&format!(
            "{head}POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 9\nCELL_TYPES 1\n10\n"
        ));
        assert!(e.contains("names point 9"), "{e}");
        let e = bad(&format!(
            "{head}POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 11\n10 0 1 2 3 0 1 2 3 0 1\nCELL_TYPES 1\n24\n"
        ));
        assert!(
            e.contains("unsupported") && e.contains("quadratic tetra"),
            "{e}"
        );
        let e = bad("# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\n");
        assert!(e.contains("STRUCTURED_POINTS"), "{e}");
        assert!(bad("").contains("empty file"));
    }

    /// Signed volume of a tetrahedron over positions `p`.
    fn volume(p: &[[f64; 3]], t: [VertId; 4]) -> f64 {
        let [a, b, c, d] = t.map(|v| p[v.idx()]);
        let s = |u: [f64; 3], v: [f64; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
        let (u, v, w) = (s(b, a), s(c, a), s(d, a));
        (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
            + u[2] * (v[0] * w[1] - v[1] * w[0]))
            / 6.0
    }

    /// Every permutation of global ids on a single cell: positive tets, the
    /// right total volume, and every quad face cut through its smallest id.
    fn check_all_orders(refc: &[[i32; 3]], faces: &[&[usize]], ty: i64, vol: f64, max_tets: usize) {
        let n = refc.len();
        let mut perm: Vec<usize> = (0..n).collect();
        let pos: Vec<[f64; 3]> = refc.iter().map(|r| r.map(|x| x as f64)).collect();
        let mut count = 0;
        loop {
            // Global ids: corner l has id perm[l]; positions indexed by id.
            let mut by_id = vec![[0.0; 3]; n];
            for (&g, &p) in perm.iter().zip(&pos) {
                by_id[g] = p;
            }
            let conn: Vec<i64> = perm.iter().map(|&g| g as i64).collect();
            let s = tetrahedralize(n, &[ty], &[0, n], &conn).unwrap();
            assert!(s.tets.len() <= max_tets);
            let mut total = 0.0;
            for &t in &s.tets {
                let v = volume(&by_id, t);
                assert!(v > 0.0, "{ty} {perm:?} {t:?}");
                total += v;
            }
            assert!((total - vol).abs() < 1e-12, "{ty} {perm:?}");
            // The boundary triangles of quads use the min-id diagonal.
            for f in faces.iter().filter(|f| f.len() == 4) {
                let g: Vec<u32> = f.iter().map(|&l| perm[l] as u32).collect();
                let m = (0..4).min_by_key(|&k| g[k]).unwrap();
                let (a, c) = (g[m], g[(m + 2) % 4]);
                let has_edge = s.tets.iter().any(|t| {
                    let ids: Vec<u32> = t.iter().map(|v| v.0).collect();
                    ids.contains(&a) && ids.contains(&c)
                });
                assert!(has_edge);
                let other = (g[(m + 1) % 4], g[(m + 3) % 4]);
                let crossing = s.tets.iter().any(|t| {
                    let ids: Vec<u32> = t.iter().map(|v| v.0).collect();
                    ids.contains(&other.0) && ids.contains(&other.1)
                });
                assert!(!crossing, "{ty} {perm:?}: both diagonals of a face");
            }
            count += 1;
            if !next_perm(&mut perm) {
                break;
            }
        }
        assert!(count > 1);
    }

    fn next_perm(p: &mut [usize]) -> bool {
        let Some(i) = (1..p.len()).rev().find(|&i| p[i - 1] < p[i]) else {
            return false;
        };
        let j = (i..p.len()).rev().find(|&j| p[j] > p[i - 1]).unwrap();
        p.swap(i - 1, j);
        p[i..].reverse();
        true
    }

    #[test]
    fn splits_are_valid_for_every_id_order() {
        check_all_orders(&HEX_REF, &HEX_FACES, cell_type::HEXAHEDRON, 1.0, 6);
        check_all_orders(&WEDGE_REF, &WEDGE_FACES, cell_type::WEDGE, 0.5, 3);
        let pyr: Vec<[i32; 3]> = PYRAMID_REF.to_vec();
        check_all_orders(&pyr, &PYRAMID_FACES, cell_type::PYRAMID, 8.0 / 3.0, 2);
    }

    #[test]
    fn voxel_matches_hexahedron() {
        let hex: [i64; 8] = [3, 9, 4, 0, 7, 2, 6, 1];
        // Voxel corner VOXEL_ORDER[k] is hexahedron corner k (an involution).
        let vox = VOXEL_ORDER.map(|k| hex[k]);
        let a = tetrahedralize(10, &[12], &[0, 8], &hex).unwrap();
        let b = tetrahedralize(10, &[11], &[0, 8], &vox).unwrap();
        assert_eq!(a.tets, b.tets);
    }

    /// A structured block of hexahedra with shuffled global ids, plus a layer
    /// of wedges and pyramids, is conforming after splitting.
    #[test]
    fn mixed_cells_are_conforming() {
        let (ni, nj, nk) = (4usize, 3usize, 3usize);
        let n = ni * nj * nk;
        // A fixed scramble of ids.
        let id = |i: usize, j: usize, k: usize| ((i + ni * (j + nj * k)) * 17 + 5) % n;
        let mut pos = vec![Vec3::ZERO; n];
        for k in 0..nk {
            for j in 0..nj {
                for i in 0..ni {
                    pos[id(i, j, k)] = Vec3::new(i as f32, j as f32, k as f32);
                }
            }
        }
        let mut types = Vec::new();
        let mut offsets = vec![0usize];
        let mut conn: Vec<i64> = Vec::new();
        for k in 0..nk - 1 {
            for j in 0..nj - 1 {
                for i in 0..ni - 1 {
                    let c = |a: usize, b: usize, d: usize| id(i + a, j + b, k + d) as i64;
                    let hex = [
                        c(0, 0, 0),
                        c(1, 0, 0),
                        c(1, 1, 0),
                        c(0, 1, 0),
                        c(0, 0, 1),
                        c(1, 0, 1),
                        c(1, 1, 1),
                        c(0, 1, 1),
                    ];
                    if i == 0 {
                        // Two wedges cut along a diagonal plane, each with its
                        // bottom triangle facing away from its top one.
                        for w in [[0, 2, 1, 4, 6, 5], [0, 3, 2, 4, 7, 6]] {
                            conn.extend(w.iter().map(|&l| hex[l]));
                            types.push(13);
                            offsets.push(conn.len());
                        }
                    } else {
                        conn.extend_from_slice(&hex);
                        types.push(12);
                        offsets.push(conn.len());
                    }
                }
            }
        }
        // A pyramid on top of one hexahedron's top face, apex added.
        pos.push(Vec3::new(2.5, 0.5, nk as f32));
        let apex = (pos.len() - 1) as i64;
        let top = |a: usize, b: usize| id(2 + a, b, nk - 1) as i64;
        conn.extend_from_slice(&[top(0, 0), top(1, 0), top(1, 1), top(0, 1), apex]);
        types.push(14);
        offsets.push(conn.len());
        let s = tetrahedralize(pos.len(), &types, &offsets, &conn).unwrap();
        let m = Mesh::new(MeshParts {
            positions: pos,
            tets: s.tets,
            ..Default::default()
        })
        .unwrap();
        assert_eq!(m.report().inverted, 0);
        assert_eq!(m.report().zero_volume, 0);
        let t = m.tet_count();
        let b = m.topology().boundary_faces.len();
        assert_eq!(m.topology().faces.len(), (4 * t + b) / 2);
        // Boundary: the block's quads (2 triangles each), minus the quad the
        // pyramid sits on, plus its 4 side triangles.
        let quads = 2 * ((ni - 1) * (nj - 1) + (ni - 1) * (nk - 1) + (nj - 1) * (nk - 1));
        assert_eq!(b, 2 * quads - 2 + 4);
        let vol = ((ni - 1) * (nj - 1) * (nk - 1)) as f64 + 1.0 / 3.0;
        assert!((m.volume() - vol).abs() < 1e-6);
    }

    #[test]
    fn wrong_point_count_for_type() {
        let e = tetrahedralize(8, &[12], &[0, 7], &[0, 1, 2, 3, 4, 5, 6]).unwrap_err();
        assert!(e.to_string().contains("needs 8 points"));
    }
}
