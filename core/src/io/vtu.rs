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
//! - Cells go through [`vtk::tetrahedralize`], the same policy as the legacy
//!   reader (tetrahedra kept, hexahedra / voxels / wedges / pyramids split
//!   conformingly, lower-dimensional cells skipped, others unsupported).
//!
//! # Shape of the reader
//! quick-xml walks the markup once and records each needed `DataArray`'s
//! attributes and text; the walk stops at `<AppendedData>`, whose raw
//! content is not XML, and the appended block is then addressed by each
//! array's `offset`. Base64 is decoded in 4-character groups, so data that
//! VTK encodes in several padded pieces (a compression header, then the
//! blocks) decodes the same as one stream. Every size in a binary header is
//! checked against the bytes that remain before anything is allocated for
//! it, and a compressed block may not claim more than zlib could produce
//! from its compressed size.
//!
//! # Writer
//! [`to_bytes`] / [`write()`] write points (`Float32`), tetrahedra
//! (`Int64` connectivity and offsets, `UInt8` types) and every point field
//! (`Float32`) as inline base64 binary with a `UInt32` header (`UInt64` when
//! an array exceeds 4 GiB), the active field as `Scalars`. ParaView and VTK
//! read it; this reader reads it back bit for bit.

use super::vtk::{self, decode_f64, decode_i64, field_from, parse_float, parse_int, Num};
use super::{At, Problem, ReadError};
use crate::ids::VertId;
use crate::mesh::{Field, Mesh, MeshParts};
use base64::Engine;
use glam::Vec3;
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::borrow::Cow;
use std::io::Read;
use std::path::Path;

/// An error before the path is attached.
type Fail = (At, Problem);

/// The most bytes zlib can inflate from one compressed byte (its maximum
/// ratio is about 1032:1), used to bound what a header may claim.
const ZLIB_MAX_RATIO: u64 = 1032;

/// Read and validate a `.vtu` file.
pub fn load(path: &Path) -> Result<Mesh, ReadError> {
    let bytes = super::read_file(path)?;
    let parts = parse(path, &bytes)?;
    Mesh::new(parts).map_err(|e| ReadError::new(path, At::File, Problem::Mesh(e)))
}

/// Parse a `.vtu` file held in memory.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<MeshParts, ReadError> {
    parse_inner(bytes).map_err(|(at, p)| ReadError::new(path, at, p))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Binary,
    Appended,
}

/// One `DataArray` as found in the markup.
#[derive(Debug)]
struct Array {
    name: Option<String>,
    ty: String,
    ncomp: usize,
    format: Format,
    offset: usize,
    text: Vec<u8>,
    at: At,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Points,
    Conn,
    Offsets,
    Types,
    Point,
    Ignore,
}

#[derive(Debug)]
struct Piece {
    npoints: usize,
    ncells: usize,
    at: At,
    points: Option<Array>,
    conn: Option<Array>,
    offsets: Option<Array>,
    types: Option<Array>,
    point_arrays: Vec<Array>,
    scalars: Option<String>,
}

/// How binary data is framed.
#[derive(Clone, Copy, Debug)]
struct Framing {
    big: bool,
    word: usize,
    zlib: bool,
}

fn syntax(at: At, msg: impl Into<String>) -> Fail {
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

fn get<'v>(attrs: &'v [(Vec<u8>, String)], key: &str) -> Option<&'v str> {
    attrs
        .iter()
        .find(|(k, _)| k.as_slice() == key.as_bytes())
        .map(|(_, v)| v.as_str())
}

fn count_attr(attrs: &[(Vec<u8>, String)], key: &str, at: At) -> Result<Option<usize>, Fail> {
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
struct Markup {
    framing: Framing,
    pieces: Vec<Piece>,
    cell_arrays: usize,
    field_data: usize,
    /// Byte offset just past `<AppendedData ...>`, and whether it is base64.
    appended: Option<(usize, bool)>,
}

fn walk(bytes: &[u8]) -> Result<Markup, Fail> {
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
                if let Some((arr, _, depth)) = open.as_mut() {
                    if stack.len() == *depth + 1 {
                        arr.text.extend_from_slice(t);
                    }
                }
                continue;
            }
            Event::CData(t) => {
                if let Some((arr, _, depth)) = open.as_mut() {
                    if stack.len() == *depth + 1 {
                        arr.text.extend_from_slice(t);
                    }
                }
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
            b"VTKFile" => {
                let ty = get(&a, "type").unwrap_or("");
                if ty != "UnstructuredGrid" {
                    return Err((
                        at,
                        Problem::Unsupported(format!(
                            "VTKFile type {ty:?}: only UnstructuredGrid is read"
                        )),
                    ));
                }
                let big = match get(&a, "byte_order").unwrap_or("LittleEndian") {
                    "LittleEndian" => false,
                    "BigEndian" => true,
                    o => return Err((at, Problem::Header(format!("byte_order {o:?}")))),
                };
                let word = match get(&a, "header_type").unwrap_or("UInt32") {
                    "UInt32" => 4,
                    "UInt64" => 8,
                    o => return Err((at, Problem::Unsupported(format!("header_type {o:?}")))),
                };
                let zlib = match get(&a, "compressor") {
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
                framing = Some(Framing { big, word, zlib });
            }
            b"Piece" if parent == Some(b"UnstructuredGrid") => {
                let npoints = count_attr(&a, "NumberOfPoints", at)?
                    .ok_or_else(|| syntax(at, "Piece without NumberOfPoints"))?;
                let ncells = count_attr(&a, "NumberOfCells", at)?
                    .ok_or_else(|| syntax(at, "Piece without NumberOfCells"))?;
                pieces.push(Piece {
                    npoints,
                    ncells,
                    at,
                    points: None,
                    conn: None,
                    offsets: None,
                    types: None,
                    point_arrays: Vec::new(),
                    scalars: None,
                });
            }
            b"PointData" => {
                if let (Some(p), Some(s)) = (pieces.last_mut(), get(&a, "Scalars")) {
                    p.scalars = Some(s.to_string());
                }
            }
            b"DataArray" => {
                let role = match parent {
                    Some(b"Points") => Role::Points,
                    Some(b"Cells") => match get(&a, "Name") {
                        Some("connectivity") => Role::Conn,
                        Some("offsets") => Role::Offsets,
                        Some("types") => Role::Types,
                        _ => Role::Ignore,
                    },
                    Some(b"PointData") => Role::Point,
                    Some(b"CellData") => {
                        cell_arrays += 1;
                        Role::Ignore
                    }
                    Some(b"FieldData") => {
                        field_data += 1;
                        Role::Ignore
                    }
                    _ => Role::Ignore,
                };
                let format = match get(&a, "format").unwrap_or("ascii") {
                    "ascii" => Format::Ascii,
                    "binary" => Format::Binary,
                    "appended" => Format::Appended,
                    o => return Err((at, Problem::Unsupported(format!("DataArray format {o:?}")))),
                };
                let ncomp = count_attr(&a, "NumberOfComponents", at)?.unwrap_or(1);
                let offset = count_attr(&a, "offset", at)?.unwrap_or(0);
                let arr = Array {
                    name: get(&a, "Name").map(str::to_string),
                    ty: get(&a, "type").unwrap_or("").to_string(),
                    ncomp,
                    format,
                    offset,
                    text: Vec::new(),
                    at,
                };
                if empty {
                    place(&mut pieces, arr, role)?;
                } else if open.is_none() {
                    open = Some((arr, role, stack.len()));
                }
            }
            b"AppendedData" => {
                let b64 = match get(&a, "encoding").unwrap_or("raw") {
                    "raw" => false,
                    "base64" => true,
                    o => {
                        return Err((
                            at,
                            Problem::Unsupported(format!("AppendedData encoding {o:?}")),
                        ))
                    }
                };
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

// ---------------------------------------------------------------------------
// Binary data
// ---------------------------------------------------------------------------

/// A base64 decoder working in 4-character groups, skipping whitespace.
struct B64<'a> {
    text: &'a [u8],
    pos: usize,
    pending: Vec<u8>,
}

fn sextet(c: u8) -> Option<u8> {
    match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    }
}

impl<'a> B64<'a> {
    fn new(text: &'a [u8]) -> Self {
        B64 {
            text,
            pos: 0,
            pending: Vec::new(),
        }
    }

    /// At most this many bytes can still come out.
    fn bound(&self) -> usize {
        self.text.len().saturating_sub(self.pos) / 4 * 3 + 3 + self.pending.len()
    }

    /// Decode the next group into `out`; `false` at the end of the text.
    fn group(&mut self, out: &mut Vec<u8>) -> Result<bool, Problem> {
        let mut v = [0u8; 4];
        let mut k = 0; // data characters
        let mut seen = 0; // characters including padding
        while seen < 4 {
            let Some(&c) = self.text.get(self.pos) else {
                break;
            };
            self.pos += 1;
            if c.is_ascii_whitespace() {
                continue;
            }
            if c == b'=' {
                seen += 1;
                continue;
            }
            if seen > k {
                return Err(Problem::Syntax(format!(
                    "base64: data after padding at character {}",
                    self.pos - 1
                )));
            }
            let s = sextet(c).ok_or_else(|| {
                Problem::Syntax(format!(
                    "base64: invalid character {:?} at character {}",
                    c as char,
                    self.pos - 1
                ))
            })?;
            if let Some(slot) = v.get_mut(k) {
                *slot = s;
            }
            k += 1;
            seen += 1;
        }
        let bytes = [
            (v[0] << 2) | (v[1] >> 4),
            (v[1] << 4) | (v[2] >> 2),
            (v[2] << 6) | v[3],
        ];
        match k {
            0 if seen == 0 => Ok(false),
            2..=4 => {
                out.extend_from_slice(&bytes[..k - 1]);
                Ok(true)
            }
            _ => Err(Problem::Syntax("base64: incomplete group".into())),
        }
    }

    fn read(&mut self, n: usize) -> Result<Vec<u8>, Problem> {
        if n > self.bound() {
            return Err(Problem::Truncated {
                needed: n as u64,
                len: self.bound() as u64,
            });
        }
        let mut out = Vec::with_capacity(n);
        let take = n.min(self.pending.len());
        out.extend(self.pending.drain(..take));
        let mut buf = Vec::with_capacity(3);
        while out.len() < n {
            buf.clear();
            if !self.group(&mut buf)? {
                return Err(Problem::Truncated {
                    needed: n as u64,
                    len: out.len() as u64,
                });
            }
            let want = (n - out.len()).min(buf.len());
            out.extend_from_slice(&buf[..want]);
            self.pending.extend_from_slice(&buf[want..]);
        }
        Ok(out)
    }
}

/// Where an array's binary bytes come from.
enum Src<'a> {
    Raw(&'a [u8]),
    B64(B64<'a>),
}

impl<'a> Src<'a> {
    fn bound(&self) -> usize {
        match self {
            Src::Raw(b) => b.len(),
            Src::B64(d) => d.bound(),
        }
    }

    fn read(&mut self, n: usize) -> Result<Cow<'a, [u8]>, Problem> {
        match self {
            Src::Raw(b) => {
                if n > b.len() {
                    return Err(Problem::Truncated {
                        needed: n as u64,
                        len: b.len() as u64,
                    });
                }
                let (head, tail) = b.split_at(n);
                *b = tail;
                Ok(Cow::Borrowed(head))
            }
            Src::B64(d) => d.read(n).map(Cow::Owned),
        }
    }

    fn word(&mut self, f: Framing) -> Result<u64, Problem> {
        let b = self.read(f.word)?;
        let mut a = [0u8; 8];
        let n = b.len().min(8);
        a[..n].copy_from_slice(&b[..n]);
        if f.big {
            a[..n].reverse();
        }
        Ok(u64::from_le_bytes(a))
    }

    /// A size from a header, checked against what can still come out.
    fn size(&mut self, f: Framing, what: &str) -> Result<usize, Problem> {
        let v = self.word(f)?;
        match usize::try_from(v) {
            Ok(v) if v <= self.bound() => Ok(v),
            _ => Err(Problem::Header(format!(
                "{what} of {v} bytes, but only {} remain",
                self.bound()
            ))),
        }
    }
}

/// The payload of one binary array: header, then the data (inflated).
fn payload<'a>(src: &mut Src<'a>, f: Framing) -> Result<Cow<'a, [u8]>, Problem> {
    if !f.zlib {
        let n = src.size(f, "an array")?;
        return src.read(n);
    }
    let nb = src.word(f)?;
    let bs = src.word(f)?;
    let last = src.word(f)?;
    let nb = usize::try_from(nb)
        .ok()
        .filter(|&nb| nb.saturating_mul(f.word) <= src.bound())
        .ok_or_else(|| Problem::Header(format!("a compression header with {nb} blocks")))?;
    let mut sizes = Vec::with_capacity(nb);
    let mut total = 0usize;
    for _ in 0..nb {
        let c = src.size(f, "a compressed block")?;
        total = total.saturating_add(c);
        sizes.push(c);
    }
    if total > src.bound() {
        return Err(Problem::Truncated {
            needed: total as u64,
            len: src.bound() as u64,
        });
    }
    let mut out = Vec::new();
    for (k, &c) in sizes.iter().enumerate() {
        let raw = src.read(c)?;
        let expect = if k + 1 == nb && last != 0 { last } else { bs };
        if expect > (c as u64).saturating_mul(ZLIB_MAX_RATIO).saturating_add(64) {
            return Err(Problem::Header(format!(
                "compressed block {k} claims {expect} bytes from {c}, more than zlib can produce"
            )));
        }
        let before = out.len();
        // Reserve what a plausible ratio needs; read_to_end grows past it
        // only if the data really inflates that far.
        out.reserve((expect as usize).min(c.saturating_mul(8).saturating_add(4096)));
        let mut d = flate2::read::ZlibDecoder::new(&raw[..]).take(expect.saturating_add(1));
        d.read_to_end(&mut out)
            .map_err(|e| Problem::Value(format!("compressed block {k}: {e}")))?;
        let got = out.len() - before;
        if got as u64 != expect {
            return Err(Problem::Value(format!(
                "compressed block {k} inflates to {got} bytes, its header says {expect}"
            )));
        }
    }
    Ok(Cow::Owned(out))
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
    if len % num.size() != 0 {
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
    let data = Data {
        framing: m.framing,
        appended,
    };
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
        let n3 = piece.npoints.checked_mul(3);
        match &piece.points {
            Some(arr) => {
                if arr.ncomp != 3 {
                    return Err((
                        arr.at,
                        Problem::Value(format!("Points has {} components, not 3", arr.ncomp)),
                    ));
                }
                let v = data.floats(arr)?;
                expect_len(arr, v.len(), n3, "Points")?;
                positions.extend(
                    v.chunks_exact(3)
                        .map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)),
                );
            }
            None if piece.npoints == 0 => {}
            None => return Err(syntax(piece.at, "Piece has no Points DataArray")),
        }
        if piece.ncells > 0 {
            let need = |a: &Option<Array>, what: &str| -> Result<Vec<i64>, Fail> {
                let arr = a
                    .as_ref()
                    .ok_or_else(|| syntax(piece.at, format!("Cells has no {what} DataArray")))?;
                data.ints(arr)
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
            let split = vtk::tetrahedralize(piece.npoints, &types, &offsets, &conn)
                .map_err(|p| (piece.at, p))?;
            tets.extend(
                split
                    .tets
                    .iter()
                    .map(|t| t.map(|v| VertId(v.0.saturating_add(base)))),
            );
            warnings.extend(split.warnings);
        }
        let mut fields = Vec::new();
        for (k, arr) in piece.point_arrays.iter().enumerate() {
            let name = arr.name.clone().unwrap_or_else(|| format!("array{k}"));
            if fields.iter().any(|f: &Field| f.name == name) {
                warnings.push(format!("ignored a second point array named {name:?}"));
                continue;
            }
            let v = data.floats(arr)?;
            let want = piece.npoints.checked_mul(arr.ncomp.max(1));
            expect_len(arr, v.len(), want, &format!("point array {name:?}"))?;
            fields.push(field_from(name, &v, arr.ncomp));
        }
        if scalars.is_none() {
            scalars.clone_from(&piece.scalars);
        }
        piece_fields.push(fields);
    }
    if u32::try_from(positions.len()).is_err() {
        return Err((At::File, Problem::Header("too many points".into())));
    }
    // Keep the fields every piece has, in the first piece's order.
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

// ---------------------------------------------------------------------------
// Writer
// ---------------------------------------------------------------------------

fn escape_attr(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

/// Append one inline binary `DataArray`.
fn data_array(out: &mut String, attrs: &str, data: &[u8], word64: bool) {
    let mut buf = Vec::with_capacity(data.len() + 8);
    if word64 {
        buf.extend_from_slice(&(data.len() as u64).to_le_bytes());
    } else {
        buf.extend_from_slice(&(data.len() as u32).to_le_bytes());
    }
    buf.extend_from_slice(data);
    out.push_str("        <DataArray ");
    out.push_str(attrs);
    out.push_str(" format=\"binary\">\n          ");
    base64::engine::general_purpose::STANDARD.encode_string(&buf, out);
    out.push_str("\n        </DataArray>\n");
}

/// The mesh as a `.vtu` file.
pub fn to_bytes(mesh: &Mesh) -> Vec<u8> {
    let nv = mesh.vertex_count();
    let nt = mesh.tet_count();
    let biggest = [nv.saturating_mul(12), nt.saturating_mul(32)]
        .into_iter()
        .max()
        .unwrap_or(0);
    let word64 = biggest > u32::MAX as usize;
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(&format!(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"{}\">\n",
        if word64 { "UInt64" } else { "UInt32" }
    ));
    out.push_str("  <UnstructuredGrid>\n");
    out.push_str(&format!(
        "    <Piece NumberOfPoints=\"{nv}\" NumberOfCells=\"{nt}\">\n"
    ));
    match mesh.active_field() {
        Some(f) => out.push_str(&format!(
            "      <PointData Scalars=\"{}\">\n",
            escape_attr(&f.name)
        )),
        None => out.push_str("      <PointData>\n"),
    }
    for f in mesh.fields() {
        let bytes: Vec<u8> = f.values.iter().flat_map(|v| v.to_le_bytes()).collect();
        data_array(
            &mut out,
            &format!("type=\"Float32\" Name=\"{}\"", escape_attr(&f.name)),
            &bytes,
            word64,
        );
    }
    out.push_str("      </PointData>\n      <Points>\n");
    let pts: Vec<u8> = mesh
        .positions()
        .iter()
        .flat_map(|p| p.to_array())
        .flat_map(|v| v.to_le_bytes())
        .collect();
    data_array(
        &mut out,
        "type=\"Float32\" Name=\"Points\" NumberOfComponents=\"3\"",
        &pts,
        word64,
    );
    out.push_str("      </Points>\n      <Cells>\n");
    let conn: Vec<u8> = mesh
        .tets()
        .iter()
        .flatten()
        .flat_map(|v| (v.0 as i64).to_le_bytes())
        .collect();
    data_array(
        &mut out,
        "type=\"Int64\" Name=\"connectivity\"",
        &conn,
        word64,
    );
    let offs: Vec<u8> = (1..=nt as u64)
        .flat_map(|i| ((i * 4) as i64).to_le_bytes())
        .collect();
    data_array(&mut out, "type=\"Int64\" Name=\"offsets\"", &offs, word64);
    let types = vec![vtk::cell_type::TETRA as u8; nt];
    data_array(&mut out, "type=\"UInt8\" Name=\"types\"", &types, word64);
    out.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    out.into_bytes()
}

/// Write the mesh as a `.vtu` file, atomically.
pub fn write(mesh: &Mesh, path: &Path) -> std::io::Result<()> {
    super::write_atomic(path, &to_bytes(mesh))
}

#[cfg(test)]
mod tests {
    use super::*;
    use base64::engine::general_purpose::STANDARD;
    use std::io::Write;

    fn p() -> &'static Path {
        Path::new("t.vtu")
    }

    /// Arrays of a two-tetrahedron mesh: points, connectivity, offsets,
    /// types, and a scalar, as little-endian bytes.
    fn arrays() -> Vec<(&'static str, &'static str, &'static str, Vec<u8>, String)> {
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

    fn header(n: usize, word64: bool) -> Vec<u8> {
        if word64 {
            (n as u64).to_le_bytes().to_vec()
        } else {
            (n as u32).to_le_bytes().to_vec()
        }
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
        let (z, w64) = match mode {
            Mode::Ascii => (false, false),
            Mode::Inline { z, w64 } | Mode::Appended { z, w64, .. } => (z, w64),
        };
        let mut appended: Vec<u8> = Vec::new();
        let mut xml = |name: &str, ty: &str, extra: &str, bytes: &[u8], text: &str| -> String {
            let enc = |bytes: &[u8]| -> (Vec<u8>, Vec<u8>) {
                if z {
                    compress(bytes, w64, 16)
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
        let a = arrays();
        let da: Vec<String> = a.iter().map(|(n, t, e, b, s)| xml(n, t, e, b, s)).collect();
        let comp = if z {
            " compressor=\"vtkZLibDataCompressor\""
        } else {
            ""
        };
        let ht = if w64 { "UInt64" } else { "UInt32" };
        let mut s = format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"{ht}\"{comp}>\n\
             <UnstructuredGrid>\n<Piece NumberOfPoints=\"5\" NumberOfCells=\"2\">\n\
             <PointData Scalars=\"s\">\n{}</PointData>\n<CellData><DataArray type=\"Int32\" Name=\"c\" format=\"ascii\">1 2</DataArray></CellData>\n\
             <Points>\n{}</Points>\n<Cells>\n{}{}{}</Cells>\n</Piece>\n</UnstructuredGrid>\n",
            da[4], da[0], da[1], da[2], da[3]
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

    #[test]
    fn base64_groups() {
        let mut d = B64::new(b"AQID BA==\nBQ==");
        assert_eq!(d.read(3).unwrap(), vec![1, 2, 3]);
        assert_eq!(d.read(2).unwrap(), vec![4, 5]);
        assert!(d.read(1).is_err());
        let mut d = B64::new(b"A=AA");
        assert!(d.read(1).is_err());
        let mut d = B64::new(b"AQ*D");
        assert!(d.read(1).is_err());
    }
}
