//! The markup of a `.vtu` file: one quick-xml walk that records the
//! `<VTKFile>` framing, each `<Piece>`'s counts and the attributes and text
//! of every `DataArray` the reader needs.
//!
//! The walk stops at `<AppendedData>`, whose raw content is not XML; the
//! appended block is addressed afterwards by each array's `offset`.

use super::base64::Framing;
use crate::io::error::{At, Fail, Problem};
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

/// How a `DataArray` stores its data (its `format` attribute).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Format {
    Ascii,
    Binary,
    Appended,
}

/// One `DataArray` as found in the markup.
#[derive(Debug)]
pub(super) struct Array {
    /// The `Name` attribute.
    pub(super) name: Option<String>,
    /// The `type` attribute (`Float32`, `Int64`, ...).
    pub(super) ty: String,
    /// `NumberOfComponents` (1 when absent).
    pub(super) ncomp: usize,
    /// How the data is stored.
    pub(super) format: Format,
    /// The `offset` into the appended block (0 when absent).
    pub(super) offset: usize,
    /// The element's text (ASCII values or inline base64).
    pub(super) text: Vec<u8>,
    /// Where its start tag is.
    pub(super) at: At,
}

/// What a `DataArray` is for, from its parent element and name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Points,
    Conn,
    Offsets,
    Types,
    Point,
    Ignore,
}

/// One `<Piece>` and the arrays found in it.
#[derive(Debug)]
pub(super) struct Piece {
    /// `NumberOfPoints`.
    pub(super) npoints: usize,
    /// `NumberOfCells`.
    pub(super) ncells: usize,
    /// Where its start tag is.
    pub(super) at: At,
    /// The `Points` array.
    pub(super) points: Option<Array>,
    /// The `Cells` arrays.
    pub(super) conn: Option<Array>,
    pub(super) offsets: Option<Array>,
    pub(super) types: Option<Array>,
    /// The `PointData` arrays, in file order.
    pub(super) point_arrays: Vec<Array>,
    /// `PointData`'s `Scalars` attribute.
    pub(super) scalars: Option<String>,
}

/// A syntax error at `at`.
pub(super) fn syntax(at: At, msg: impl Into<String>) -> Fail {
    (at, Problem::Syntax(msg.into()))
}

/// The attributes of a start tag as (local name, unescaped value) pairs.
fn attrs(e: &BytesStart<'_>, at: At) -> Result<Vec<(Vec<u8>, String)>, Fail> {
    let mut out = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| syntax(at, format!("XML attribute: {err}")))?;
        let v = a
            .unescape_value()
            .map_err(|err| syntax(at, format!("XML attribute value: {err}")))?;
        out.push((a.key.local_name().as_ref().to_vec(), v.into_owned()));
    }
    Ok(out)
}

fn get<'v>(attrs: &'v Attrs, key: &str) -> Option<&'v str> {
    attrs
        .iter()
        .find(|(k, _)| k.as_slice() == key.as_bytes())
        .map(|(_, v)| v.as_str())
}

fn count_attr(attrs: &Attrs, key: &str, at: At) -> Result<Option<usize>, Fail> {
    match get(attrs, key) {
        None => Ok(None),
        Some(v) => v
            .trim()
            .parse::<usize>()
            .map(Some)
            .map_err(|_| (at, Problem::Header(format!("{key}={v:?} is not a count")))),
    }
}

/// Everything the markup walk collects.
pub(super) struct Markup {
    /// From `<VTKFile>`.
    pub(super) framing: Framing,
    /// The pieces, in file order.
    pub(super) pieces: Vec<Piece>,
    /// `CellData` arrays seen (ignored).
    pub(super) cell_arrays: usize,
    /// `FieldData` arrays seen (ignored).
    pub(super) field_data: usize,
    /// Byte offset just past `<AppendedData ...>`, and whether it is base64.
    pub(super) appended: Option<(usize, bool)>,
}

/// A start tag's attributes as (local name, unescaped value) pairs.
type Attrs = [(Vec<u8>, String)];

/// Walk the markup once, up to `<AppendedData>` or the end.
pub(super) fn walk(bytes: &[u8]) -> Result<Markup, Fail> {
    let mut r = Reader::from_reader(bytes);
    let mut stack: Vec<Vec<u8>> = Vec::new();
    let mut framing: Option<Framing> = None;
    let mut pieces: Vec<Piece> = Vec::new();
    let mut open: Option<(Array, Role, usize)> = None;
    let mut cell_arrays = 0;
    let mut field_data = 0;
    let mut appended = None;
    loop {
        let start = r.buffer_position();
        let ev = r
            .read_event()
            .map_err(|e| syntax(At::Byte(r.error_position()), format!("XML: {e}")))?;
        let at = At::Byte(start);
        let (e, empty) = match &ev {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::Text(t) => {
                add_text(&mut open, stack.len(), t);
                continue;
            }
            Event::CData(t) => {
                add_text(&mut open, stack.len(), t);
                continue;
            }
            Event::End(_) => {
                stack.pop();
                if open.as_ref().is_some_and(|(_, _, d)| *d == stack.len()) {
                    if let Some((arr, role, _)) = open.take() {
                        place(&mut pieces, arr, role)?;
                    }
                }
                continue;
            }
            Event::Eof => {
                if let Some(inside) = stack.last() {
                    return Err(syntax(
                        At::Byte(start),
                        format!(
                            "the file ends inside <{}> (truncated?)",
                            String::from_utf8_lossy(inside)
                        ),
                    ));
                }
                break;
            }
            _ => continue,
        };
        let name = e.local_name().as_ref().to_vec();
        let parent = stack.last().map(|p| p.as_slice());
        let a = attrs(e, at)?;
        match name.as_slice() {
            b"VTKFile" => framing = Some(vtk_file(&a, at)?),
            b"Piece" if parent == Some(b"UnstructuredGrid") => pieces.push(piece(&a, at)?),
            b"PointData" => {
                if let (Some(p), Some(s)) = (pieces.last_mut(), get(&a, "Scalars")) {
                    p.scalars = Some(s.to_string());
                }
            }
            b"DataArray" => {
                match parent {
                    Some(b"CellData") => cell_arrays += 1,
                    Some(b"FieldData") => field_data += 1,
                    _ => {}
                }
                let role = role(parent, &a);
                let arr = data_array(&a, at)?;
                if empty {
                    place(&mut pieces, arr, role)?;
                } else if open.is_none() {
                    open = Some((arr, role, stack.len()));
                }
            }
            b"AppendedData" => {
                let b64 = appended_encoding(&a, at)?;
                let pos = usize::try_from(r.buffer_position()).unwrap_or(usize::MAX);
                appended = Some((pos, b64));
                break;
            }
            _ => {}
        }
        if !empty {
            stack.push(name);
        }
    }
    let framing = framing.ok_or_else(|| {
        (
            At::File,
            Problem::Header("not a VTK XML file: no <VTKFile> element".into()),
        )
    })?;
    Ok(Markup {
        framing,
        pieces,
        cell_arrays,
        field_data,
        appended,
    })
}

/// Text directly inside the open `DataArray` (at `depth + 1`) is its data.
fn add_text(open: &mut Option<(Array, Role, usize)>, depth_now: usize, t: &[u8]) {
    if let Some((arr, _, depth)) = open.as_mut() {
        if depth_now == *depth + 1 {
            arr.text.extend_from_slice(t);
        }
    }
}

/// The framing a `<VTKFile>` tag declares.
fn vtk_file(a: &Attrs, at: At) -> Result<Framing, Fail> {
    let ty = get(a, "type").unwrap_or("");
    if ty != "UnstructuredGrid" {
        return Err((
            at,
            Problem::Unsupported(format!(
                "VTKFile type {ty:?}: only UnstructuredGrid is read"
            )),
        ));
    }
    let big = match get(a, "byte_order").unwrap_or("LittleEndian") {
        "LittleEndian" => false,
        "BigEndian" => true,
        o => return Err((at, Problem::Header(format!("byte_order {o:?}")))),
    };
    let word = match get(a, "header_type").unwrap_or("UInt32") {
        "UInt32" => 4,
        "UInt64" => 8,
        o => return Err((at, Problem::Unsupported(format!("header_type {o:?}")))),
    };
    let zlib = match get(a, "compressor") {
        None | Some("") => false,
        Some("vtkZLibDataCompressor") => true,
        Some(o) => {
            return Err((
                at,
                Problem::Unsupported(format!(
                    "compressor {o:?} (only vtkZLibDataCompressor is read)"
                )),
            ))
        }
    };
    Ok(Framing { big, word, zlib })
}

/// An empty piece with the counts a `<Piece>` tag declares.
fn piece(a: &Attrs, at: At) -> Result<Piece, Fail> {
    let npoints = count_attr(a, "NumberOfPoints", at)?
        .ok_or_else(|| syntax(at, "Piece without NumberOfPoints"))?;
    let ncells = count_attr(a, "NumberOfCells", at)?
        .ok_or_else(|| syntax(at, "Piece without NumberOfCells"))?;
    Ok(Piece {
        npoints,
        ncells,
        at,
        points: None,
        conn: None,
        offsets: None,
        types: None,
        point_arrays: Vec::new(),
        scalars: None,
    })
}

/// What a `DataArray` inside `parent` is for.
fn role(parent: Option<&[u8]>, a: &Attrs) -> Role {
    match parent {
        Some(b"Points") => Role::Points,
        Some(b"Cells") => match get(a, "Name") {
            Some("connectivity") => Role::Conn,
            Some("offsets") => Role::Offsets,
            Some("types") => Role::Types,
            _ => Role::Ignore,
        },
        Some(b"PointData") => Role::Point,
        _ => Role::Ignore,
    }
}

/// A `DataArray` from its tag's attributes, its text still to come.
fn data_array(a: &Attrs, at: At) -> Result<Array, Fail> {
    let format = match get(a, "format").unwrap_or("ascii") {
        "ascii" => Format::Ascii,
        "binary" => Format::Binary,
        "appended" => Format::Appended,
        o => return Err((at, Problem::Unsupported(format!("DataArray format {o:?}")))),
    };
    let ncomp = count_attr(a, "NumberOfComponents", at)?.unwrap_or(1);
    let offset = count_attr(a, "offset", at)?.unwrap_or(0);
    Ok(Array {
        name: get(a, "Name").map(str::to_string),
        ty: get(a, "type").unwrap_or("").to_string(),
        ncomp,
        format,
        offset,
        text: Vec::new(),
        at,
    })
}

/// Whether an `<AppendedData>` tag declares base64 (`false`: raw).
fn appended_encoding(a: &Attrs, at: At) -> Result<bool, Fail> {
    match get(a, "encoding").unwrap_or("raw") {
        "raw" => Ok(false),
        "base64" => Ok(true),
        o => Err((
            at,
            Problem::Unsupported(format!("AppendedData encoding {o:?}")),
        )),
    }
}

/// Put a finished `DataArray` into the current piece.
fn place(pieces: &mut [Piece], arr: Array, role: Role) -> Result<(), Fail> {
    if role == Role::Ignore {
        return Ok(());
    }
    let at = arr.at;
    let p = pieces
        .last_mut()
        .ok_or_else(|| syntax(at, "DataArray outside a Piece"))?;
    let slot = match role {
        Role::Points => &mut p.points,
        Role::Conn => &mut p.conn,
        Role::Offsets => &mut p.offsets,
        Role::Types => &mut p.types,
        Role::Point => {
            p.point_arrays.push(arr);
            return Ok(());
        }
        Role::Ignore => return Ok(()),
    };
    if slot.is_some() {
        return Err(syntax(
            at,
            format!("a second {role:?} DataArray in one Piece"),
        ));
    }
    *slot = Some(arr);
    Ok(())
}
