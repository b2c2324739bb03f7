//! VTK XML unstructured grid (`.vtu`) reader and writer.
//!
//! # Variants read
//! - `<VTKFile type="UnstructuredGrid">` with one or more `<Piece>`s
//!   (pieces are concatenated; a point array is kept only if every piece
//!   has it).
//! - `DataArray` `format="ascii"`, `"binary"` (base64 inline) and
//!   `"appended"` (`<AppendedData encoding="raw">` or `"base64"`), with
//!   `header_type` `UInt32` (the default) or `UInt64`, either `byte_order`,
//!   and optionally `compressor="vtkZLibDataCompressor"` (inflated with the
//!   pure-Rust backend of `flate2`). Other compressors are
//!   [`Problem::Unsupported`].
//! - Element types `Int8`, `UInt8`, `Int16`, `UInt16`, `Int32`, `UInt32`,
//!   `Int64`, `UInt64`, `Float32`, `Float64`.
//! - `PointData` arrays all become [`Field`]s with their `Name`; arrays with
//!   several components become their magnitude. The array named by
//!   `PointData`'s `Scalars` attribute comes first, so it is the default
//!   field. `CellData` and `FieldData` are ignored with a warning.
//! - Cells go through [`tetrahedralize`], the same policy as the legacy
//!   reader (tetrahedra kept, hexahedra / voxels / wedges / pyramids split
//!   conformingly, lower-dimensional cells skipped, others unsupported).
//!
//! # Shape of the reader
//! `markup` walks the XML once with quick-xml and records each needed
//! `DataArray`'s attributes and text; the walk stops at `<AppendedData>`,
//! whose raw content is not XML, and the appended block is then addressed by
//! each array's `offset`. `base64` decodes the binary arrays (base64 in
//! 4-character groups, so data that VTK encodes in several padded pieces
//! decodes the same as one stream; header words; zlib blocks). Every size in
//! a binary header is checked against the bytes that remain before anything
//! is allocated for it, and a compressed block may not claim more than zlib
//! could produce from its compressed size. This module turns the arrays into
//! points, cells and fields, piece by piece.
//!
//! # Loading a file
//! [`load`] streams a file whose arrays are appended raw (compressed or
//! not): `stream` reads the markup before `<AppendedData>`, then decodes
//! each appended array by positioned reads in parallel straight into the
//! final arrays, never holding the file whole nor a full-size `f64`/`i64`
//! copy of an array (see `stream`). Files without an appended block
//! (ASCII or inline base64 arrays), and base64 appended data, are read
//! whole and parsed by [`parse`], as before; a pipe or device is read whole
//! (bounded) and goes through the same two paths. Both give the same parts
//! and the same errors.
//!
//! # Writer
//! [`to_bytes`] / [`write()`] (in `write`) write points (`Float32`),
//! tetrahedra (`Int64` connectivity and offsets, `UInt8` types) and every
//! point field (`Float32`) as inline base64 binary with a `UInt32` header
//! (`UInt64` when an array exceeds 4 GiB), the active field as `Scalars`.
//! ParaView and VTK read it; this reader reads it back bit for bit.

mod base64;
mod markup;
mod stream;
mod write;

pub use write::{to_bytes, write};

use self::base64::{payload, Framing, Src, B64};
use super::cells::{tetrahedralize, CellSplit};
use super::error::{At, Fail, Problem, ReadError};
use super::file::load_streamed;
use super::num::{decode_f64, decode_i64, field_from, parse_float, parse_int, Num};
use crate::ids::VertId;
use crate::mesh::{Field, Mesh, MeshParts};
use crate::progress::{Progress, Silent};
use glam::Vec3;
use markup::{syntax, walk, Array, Format, Markup, Piece};
use std::borrow::Cow;
use std::path::Path;

/// Read and validate a `.vtu` file.
pub fn load(path: &Path) -> Result<Mesh, ReadError> {
    load_with(path, &Silent)
}

/// [`load`], reporting the bytes read to `progress`.
pub fn load_with(path: &Path, progress: &dyn Progress) -> Result<Mesh, ReadError> {
    load_streamed(
        path,
        head,
        progress,
        |input| stream::parse(&input.source(), stream::CHUNK, progress),
        parse,
    )
}

/// Parse a `.vtu` held in memory as a file is loaded: its appended raw
/// arrays streamed in chunks of `chunk` bytes (the rest parsed whole, as
/// [`parse`] does). The same result as [`parse`].
#[cfg(test)]
pub(crate) fn parse_streamed(
    path: &Path,
    bytes: &[u8],
    chunk: usize,
) -> Result<MeshParts, ReadError> {
    super::file::parse_streamed(path, bytes, chunk, stream::parse, parse)
}

/// Whether `bytes` start like XML: `<` after any whitespace (and a
/// byte-order mark), then a name, `?` or `!` (a binary file whose first
/// byte is `<`, such as a PLOT3D grid 60 points wide, is not markup).
pub(crate) fn signed(bytes: &[u8]) -> bool {
    let b = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut rest = b.iter().skip_while(|c| c.is_ascii_whitespace());
    rest.next() == Some(&b'<')
        && rest
            .next()
            .is_some_and(|&c| c.is_ascii_alphabetic() || matches!(c, b'?' | b'!' | b'_'))
}

/// Judge the first bytes of a file: markup, not binary data.
pub(crate) fn head(bytes: &[u8]) -> Result<(), Fail> {
    if bytes.iter().all(|c| c.is_ascii_whitespace()) {
        return Err(syntax(At::File, "empty file"));
    }
    if !signed(bytes) {
        return Err((
            At::Byte(0),
            Problem::Header("not a VTK XML file: it does not start with '<' and a tag name".into()),
        ));
    }
    Ok(())
}

/// Parse a `.vtu` file held in memory.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<MeshParts, ReadError> {
    parse_inner(bytes).map_err(|(at, p)| ReadError::new(path, at, p))
}

/// How to read arrays: the framing and the appended block (data after `_`,
/// base64 or not).
struct Data<'a> {
    framing: Framing,
    appended: Option<(&'a [u8], bool)>,
}

fn element_type(arr: &Array) -> Result<Num, Fail> {
    Ok(match arr.ty.as_str() {
        "Int8" | "Char" => Num::I8,
        "UInt8" | "UChar" => Num::U8,
        "Int16" => Num::I16,
        "UInt16" => Num::U16,
        "Int32" => Num::I32,
        "UInt32" => Num::U32,
        "Int64" => Num::I64,
        "UInt64" => Num::U64,
        "Float32" => Num::F32,
        "Float64" => Num::F64,
        o => {
            return Err((
                arr.at,
                Problem::Unsupported(format!(
                    "DataArray {:?} of type {o:?} (only numeric types are read)",
                    arr.name.as_deref().unwrap_or("")
                )),
            ))
        }
    })
}

impl Data<'_> {
    /// For arrays inline in the markup (ASCII or base64): no appended block.
    fn inline(framing: Framing) -> Self {
        Data {
            framing,
            appended: None,
        }
    }
}

impl<'a> Data<'a> {
    /// The decoded binary bytes of a non-ASCII array.
    fn bytes<'b>(&self, arr: &'b Array) -> Result<Cow<'b, [u8]>, Fail>
    where
        'a: 'b,
    {
        let at = arr.at;
        let mut src = match arr.format {
            Format::Binary => Src::B64(B64::new(&arr.text)),
            Format::Appended => {
                let (block, b64) = self.appended.ok_or_else(|| {
                    syntax(at, "format=\"appended\" but there is no AppendedData")
                })?;
                let rest = block.get(arr.offset..).ok_or((
                    at,
                    Problem::Truncated {
                        needed: arr.offset as u64,
                        len: block.len() as u64,
                    },
                ))?;
                if b64 {
                    Src::B64(B64::new(rest))
                } else {
                    Src::Raw(rest)
                }
            }
            Format::Ascii => return Err(syntax(at, "internal: ASCII array has no binary bytes")),
        };
        payload(&mut src, self.framing).map_err(|p| (at, p))
    }

    fn floats(&self, arr: &Array) -> Result<Vec<f64>, Fail> {
        let num = element_type(arr)?;
        if arr.format == Format::Ascii {
            return ascii(arr, parse_float);
        }
        let b = self.bytes(arr)?;
        whole(arr, b.len(), num)?;
        Ok(decode_f64(&b, num, self.framing.big))
    }

    fn ints(&self, arr: &Array) -> Result<Vec<i64>, Fail> {
        let num = element_type(arr)?;
        if arr.format == Format::Ascii {
            return ascii(arr, parse_int);
        }
        let b = self.bytes(arr)?;
        whole(arr, b.len(), num)?;
        decode_i64(&b, num, self.framing.big).map_err(|i| {
            (
                arr.at,
                Problem::Value(format!(
                    "DataArray {:?}: value {i} is not an integer in range",
                    arr.name.as_deref().unwrap_or("")
                )),
            )
        })
    }
}

/// A binary array must be a whole number of elements.
fn whole(arr: &Array, len: usize, num: Num) -> Result<(), Fail> {
    if !len.is_multiple_of(num.size()) {
        return Err((
            arr.at,
            Problem::Value(format!(
                "DataArray {:?}: {len} bytes is not a whole number of {}-byte values",
                arr.name.as_deref().unwrap_or(""),
                num.size()
            )),
        ));
    }
    Ok(())
}

fn ascii<T>(arr: &Array, parse: impl Fn(&[u8]) -> Option<T>) -> Result<Vec<T>, Fail> {
    arr.text
        .split(|c| c.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| {
            parse(t).ok_or_else(|| {
                syntax(
                    arr.at,
                    format!(
                        "DataArray {:?}: {:?} is not a number",
                        arr.name.as_deref().unwrap_or(""),
                        String::from_utf8_lossy(t)
                    ),
                )
            })
        })
        .collect()
}

fn expect_len(arr: &Array, got: usize, want: Option<usize>, what: &str) -> Result<(), Fail> {
    match want {
        Some(w) if w == got => Ok(()),
        _ => Err((
            arr.at,
            Problem::Value(format!(
                "{what}: {got} values, expected {}",
                want.map_or("a count that fits memory".to_string(), |w| w.to_string())
            )),
        )),
    }
}

/// Find the appended block: after `pos`, skip whitespace, expect `_`.
fn appended_block(bytes: &[u8], pos: usize, b64: bool) -> Result<(&[u8], bool), Fail> {
    let rest = bytes.get(pos..).unwrap_or(&[]);
    let skip = rest.iter().take_while(|c| c.is_ascii_whitespace()).count();
    match rest.get(skip) {
        Some(b'_') => {}
        _ => {
            return Err(syntax(
                At::Byte(pos as u64),
                "AppendedData does not start with '_'",
            ))
        }
    }
    let data = rest.get(skip + 1..).unwrap_or(&[]);
    // The markup walk stopped at <AppendedData>; the raw block cannot be
    // parsed as XML, so check at least that the document is complete.
    let end = bytes.trim_ascii_end();
    if !end.ends_with(b"</VTKFile>") {
        return Err(syntax(
            At::Byte(end.len() as u64),
            "the file does not end with </VTKFile> (truncated?)",
        ));
    }
    if b64 {
        let end = data.iter().position(|&c| c == b'<').unwrap_or(data.len());
        Ok((data.get(..end).unwrap_or(&[]), true))
    } else {
        Ok((data, false))
    }
}

fn parse_inner(bytes: &[u8]) -> Result<MeshParts, Fail> {
    if bytes.iter().all(|c| c.is_ascii_whitespace()) {
        return Err(syntax(At::File, "empty file"));
    }
    let m = walk(bytes)?;
    let appended = match m.appended {
        Some((pos, b64)) => Some(appended_block(bytes, pos, b64)?),
        None => None,
    };
    let mut data = Data {
        framing: m.framing,
        appended,
    };
    assemble(&m, &mut data)
}

/// How one piece's arrays are read: from the file held whole ([`Data`]) or
/// streamed (`stream`).
trait PieceReader {
    /// A piece's `Points` array (three components) as positions, `n3`
    /// values expected.
    fn positions(&mut self, arr: &Array, n3: Option<usize>) -> Result<Vec<Vec3>, Fail>;
    /// A piece's cells as tetrahedra, with the piece's own point ids.
    fn cells(&mut self, piece: &Piece) -> Result<CellSplit, Fail>;
    /// A point array as the field `name`, `want` values expected (`what`
    /// names them).
    fn field(
        &mut self,
        arr: &Array,
        name: String,
        want: Option<usize>,
        what: &str,
    ) -> Result<Field, Fail>;

    /// Append a piece's points to `positions`.
    fn points(&mut self, piece: &Piece, positions: &mut Vec<Vec3>) -> Result<(), Fail> {
        match &piece.points {
            Some(arr) => {
                if arr.ncomp != 3 {
                    return Err((
                        arr.at,
                        Problem::Value(format!("Points has {} components, not 3", arr.ncomp)),
                    ));
                }
                let v = self.positions(arr, piece.npoints.checked_mul(3))?;
                if positions.is_empty() {
                    *positions = v;
                } else {
                    positions.extend_from_slice(&v);
                }
                Ok(())
            }
            None if piece.npoints == 0 => Ok(()),
            None => Err(syntax(piece.at, "Piece has no Points DataArray")),
        }
    }

    /// A piece's point arrays as fields; a repeated name is dropped with a
    /// warning.
    fn point_arrays(
        &mut self,
        piece: &Piece,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<Field>, Fail> {
        let mut fields = Vec::new();
        for (k, arr) in piece.point_arrays.iter().enumerate() {
            let name = arr.name.clone().unwrap_or_else(|| format!("array{k}"));
            if fields.iter().any(|f: &Field| f.name == name) {
                warnings.push(format!("ignored a second point array named {name:?}"));
                continue;
            }
            let want = piece.npoints.checked_mul(arr.ncomp.max(1));
            let what = format!("point array {name:?}");
            fields.push(self.field(arr, name, want, &what)?);
        }
        Ok(fields)
    }
}

/// Read the pieces of `m` with `r` and put them together: points and
/// tetrahedra concatenated, the fields every piece has, and the warnings
/// for what is ignored.
fn assemble(m: &Markup, r: &mut impl PieceReader) -> Result<MeshParts, Fail> {
    if m.pieces.is_empty() {
        return Err(syntax(At::File, "no <Piece> in <UnstructuredGrid>"));
    }
    let mut positions: Vec<Vec3> = Vec::new();
    let mut tets: Vec<[VertId; 4]> = Vec::new();
    let mut warnings = Vec::new();
    // Per piece: named fields.
    let mut piece_fields: Vec<Vec<Field>> = Vec::new();
    let mut scalars: Option<String> = None;
    for piece in &m.pieces {
        let base = u32::try_from(positions.len())
            .map_err(|_| (piece.at, Problem::Header("too many points".into())))?;
        r.points(piece, &mut positions)?;
        if piece.ncells > 0 {
            let split = r.cells(piece)?;
            if tets.is_empty() && base == 0 {
                tets = split.tets;
            } else {
                tets.extend(
                    split
                        .tets
                        .iter()
                        .map(|t| t.map(|v| VertId(v.0.saturating_add(base)))),
                );
            }
            warnings.extend(split.warnings);
        }
        piece_fields.push(r.point_arrays(piece, &mut warnings)?);
        if scalars.is_none() {
            scalars.clone_from(&piece.scalars);
        }
    }
    if u32::try_from(positions.len()).is_err() {
        return Err((At::File, Problem::Header("too many points".into())));
    }
    let fields = merge_fields(piece_fields, scalars, &mut warnings);
    if m.cell_arrays > 0 {
        warnings.push(format!(
            "ignored {} CellData arrays (only point data is used)",
            m.cell_arrays
        ));
    }
    if m.field_data > 0 {
        warnings.push(format!("ignored {} FieldData arrays", m.field_data));
    }
    Ok(MeshParts {
        positions,
        tets,
        fields,
        warnings,
    })
}

impl PieceReader for Data<'_> {
    fn positions(&mut self, arr: &Array, n3: Option<usize>) -> Result<Vec<Vec3>, Fail> {
        let v = self.floats(arr)?;
        expect_len(arr, v.len(), n3, "Points")?;
        Ok(v.chunks_exact(3)
            .map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect())
    }

    fn cells(&mut self, piece: &Piece) -> Result<CellSplit, Fail> {
        let need = |a: &Option<Array>, what: &str| -> Result<Vec<i64>, Fail> {
            let arr = a
                .as_ref()
                .ok_or_else(|| syntax(piece.at, format!("Cells has no {what} DataArray")))?;
            self.ints(arr)
        };
        let conn = need(&piece.conn, "connectivity")?;
        let offs = need(&piece.offsets, "offsets")?;
        let types = need(&piece.types, "types")?;
        for (a, v, what) in [
            (&piece.offsets, &offs, "offsets"),
            (&piece.types, &types, "types"),
        ] {
            if let Some(arr) = a {
                expect_len(arr, v.len(), Some(piece.ncells), what)?;
            }
        }
        let mut offsets = Vec::with_capacity(offs.len() + 1);
        offsets.push(0usize);
        for (i, &o) in offs.iter().enumerate() {
            let o = usize::try_from(o).map_err(|_| {
                (
                    piece.at,
                    Problem::Value(format!("offsets: entry {i} is negative ({o})")),
                )
            })?;
            offsets.push(o);
        }
        tetrahedralize(piece.npoints, &types, &offsets, &conn).map_err(|p| (piece.at, p))
    }

    fn field(
        &mut self,
        arr: &Array,
        name: String,
        want: Option<usize>,
        what: &str,
    ) -> Result<Field, Fail> {
        let v = self.floats(arr)?;
        expect_len(arr, v.len(), want, what)?;
        Ok(field_from(name, &v, arr.ncomp))
    }
}

/// Keep the fields every piece has, in the first piece's order, each the
/// concatenation of its pieces; the `Scalars` one first.
fn merge_fields(
    piece_fields: Vec<Vec<Field>>,
    scalars: Option<String>,
    warnings: &mut Vec<String>,
) -> Vec<Field> {
    let mut pf = piece_fields.into_iter();
    let mut fields = pf.next().unwrap_or_default();
    for other in pf {
        let mut kept = Vec::with_capacity(fields.len());
        for mut f in fields {
            match other.iter().find(|g| g.name == f.name) {
                Some(g) => {
                    f.values.extend_from_slice(&g.values);
                    kept.push(f);
                }
                None => warnings.push(format!(
                    "dropped point array {:?}: not every piece has it",
                    f.name
                )),
            }
        }
        fields = kept;
    }
    if let Some(s) = scalars {
        if let Some(i) = fields.iter().position(|f| f.name == s) {
            let f = fields.remove(i);
            fields.insert(0, f);
        }
    }
    fields
}

#[cfg(test)]
mod tests;
