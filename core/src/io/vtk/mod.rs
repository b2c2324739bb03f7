//! VTK legacy `.vtk` reader (`DATASET UNSTRUCTURED_GRID`).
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
//! See [`tetrahedralize`] (shared with the `.vtu` reader): linear tetrahedra are kept, hexahedra, voxels,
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
//!
//! # Streaming
//! A regular file with `BINARY` data is first walked by `stream`, which
//! reads the keyword lines through a small window and the big blocks by
//! positioned parallel chunk reads straight into the final arrays, so the
//! file is never held whole. It gives this parser's result or hands the
//! file back to it (anything it does not take, and every error), so the
//! parts, warnings and errors are this parser's in every case.

mod stream;

use super::cells::tetrahedralize;
use super::error::{At, Fail, Problem, ReadError};
use super::file::{load_streamed, Input};
use super::num::{decode_f64, decode_i64, field_from, parse_float, parse_int, Num};
use crate::mesh::{Field, Mesh, MeshParts};
use crate::progress::{Progress, Silent};
use glam::Vec3;
use std::path::Path;

/// Read and validate a `.vtk` file.
pub fn load(path: &Path) -> Result<Mesh, ReadError> {
    load_with(path, &Silent)
}

/// [`load`], reporting the bytes read to `progress`.
///
/// A regular file with `BINARY` data is streamed (`stream`): its blocks
/// are read by positioned reads straight into the mesh's arrays. Anything
/// the streamed walk does not take (ASCII data, a pipe or device read
/// whole, an error) is parsed whole by [`parse`].
pub fn load_with(path: &Path, progress: &dyn Progress) -> Result<Mesh, ReadError> {
    load_streamed(
        path,
        head,
        progress,
        |input| match input {
            Input::File(..) => stream::parse(&input.source(), stream::CHUNK, progress),
            Input::Mem(_) => Ok(None),
        },
        parse,
    )
}

/// Parse a `.vtk` held in memory as a regular file is loaded: streamed in
/// chunks of `chunk` bytes when the walk takes it, else whole. The same
/// result as [`parse`].
#[cfg(test)]
pub(crate) fn parse_streamed(
    path: &Path,
    bytes: &[u8],
    chunk: usize,
) -> Result<MeshParts, ReadError> {
    super::file::parse_streamed(path, bytes, chunk, stream::parse, parse)
}

/// Whether `bytes` start like a legacy VTK file.
pub(crate) fn signed(bytes: &[u8]) -> bool {
    let first = bytes.split(|&c| c == b'\n').next().unwrap_or(&[]);
    String::from_utf8_lossy(first)
        .trim_start()
        .to_ascii_lowercase()
        .starts_with("# vtk datafile")
}

/// Judge the first bytes of a file: the signature line.
pub(crate) fn head(bytes: &[u8]) -> Result<(), Fail> {
    if bytes.is_empty() {
        return Err((At::File, Problem::Syntax("empty file".into())));
    }
    if !signed(bytes) {
        return Err((
            At::Line(1),
            Problem::Header(
                "not a VTK legacy file: expected \"# vtk DataFile Version x.x\"".into(),
            ),
        ));
    }
    Ok(())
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
        let room = self.rest() / 2 + 1;
        if count > room {
            return Err((
                self.kw,
                Problem::Header(format!(
                    "{what} declares {count} values, but the file ends too soon: \
                     its last {} bytes hold at most {room} numbers",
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
    head(bytes)?;
    let _ = c.raw_line();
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
            keep_point_fields(k, found, keep, &mut st.fields, &mut st.warnings);
        }
        _ => return Err((at, Problem::Syntax(format!("unknown keyword {key:?}")))),
    }
    Ok(())
}

/// Keep an attribute's fields when it is point data (`keep`): a new name
/// is added to `fields`; a repeated name, or an attribute that is not a
/// field (`None`), is dropped with a warning.
fn keep_point_fields(
    key: &str,
    found: Vec<(String, Option<Field>)>,
    keep: bool,
    fields: &mut Vec<Field>,
    warnings: &mut Vec<String>,
) {
    for (name, field) in found {
        match field {
            Some(f) if keep => {
                if fields.iter().any(|g| g.name == f.name) {
                    warnings.push(format!("ignored a second point array named {:?}", f.name));
                } else {
                    fields.push(f);
                }
            }
            None if keep => warnings.push(format!("ignored point attribute {key} {name:?}")),
            _ => {}
        }
    }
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
    use crate::ids::VertId;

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
        assert_eq!(m.face_count(), 7);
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
}
