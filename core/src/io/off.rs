//! The OFF-style tetrahedral text format (as used by ZSweep's `spx.off`):
//! reader and writer.
//!
//! # Layout
//! ```text
//! nv nt            (or nv and nt on two lines)
//! x y z s          nv vertex lines: position and one scalar
//! a b c d          nt tetrahedron lines: 0-based vertex ids
//! ```
//! Variants accepted: the two counts on one line or on two; vertex lines
//! with three columns (no scalar; the first vertex line decides for all);
//! tetrahedron lines with a leading `4`; `#` comments and blank lines
//! anywhere. Anything after the last tetrahedron is ignored with a warning.
//! The scalar becomes the field [`FIELD`] (`"scalar"`).
//!
//! # Shape of the reader
//! Line by line, so every error names its line. The counts are checked
//! against the bytes that remain (a vertex line takes at least 6 bytes, a
//! tetrahedron line 8) before anything is reserved for them.
//!
//! # Writer
//! [`to_bytes`] / [`write()`] write the counts on two lines, then `x y z s`
//! with the active field's value (0 without fields) and the tetrahedra.
//! Numbers are written in Rust's shortest round-trip form, so reading the
//! file back gives the same `f32`s.

use super::error::{At, Fail, Problem, ReadError};
use super::file::{load_whole, write_atomic};
use crate::ids::VertId;
use crate::mesh::{Field, Mesh, MeshParts};
use crate::progress::{Progress, Silent};
use glam::Vec3;
use std::fmt::Write as _;
use std::path::Path;

/// The name of the field read from the fourth vertex column.
pub const FIELD: &str = "scalar";

/// Read and validate a `.off` file.
pub fn load(path: &Path) -> Result<Mesh, ReadError> {
    load_with(path, &Silent)
}

/// [`load`], reporting the bytes read to `progress`.
pub fn load_with(path: &Path, progress: &dyn Progress) -> Result<Mesh, ReadError> {
    load_whole(path, head, progress, |b| parse(path, b))
}

/// Whether `bytes` look like text: no control characters but whitespace.
pub(crate) fn textual(bytes: &[u8]) -> bool {
    head(bytes).is_ok()
}

/// Judge the first bytes of a file: an OFF file is text.
pub(crate) fn head(bytes: &[u8]) -> Result<(), Fail> {
    match bytes
        .iter()
        .position(|&c| c < 0x20 && !matches!(c, b'\n' | b'\r' | b'\t' | 0x0b | 0x0c))
    {
        Some(i) => Err((
            At::Byte(i as u64),
            Problem::Header(format!(
                "not an OFF text file: control byte 0x{:02x}",
                bytes[i]
            )),
        )),
        None => Ok(()),
    }
}

/// Lines with their numbers, comments stripped, blank lines skipped.
struct Lines<'a> {
    b: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Lines<'a> {
    fn rest(&self) -> usize {
        self.b.len().saturating_sub(self.pos)
    }

    /// The next non-blank line's number and tokens.
    fn next_tokens(&mut self) -> Option<(usize, Vec<&'a [u8]>)> {
        loop {
            let rest = self.b.get(self.pos..)?;
            if rest.is_empty() {
                return None;
            }
            let (l, used) = match rest.iter().position(|&c| c == b'\n') {
                Some(n) => (&rest[..n], n + 1),
                None => (rest, rest.len()),
            };
            self.pos += used;
            self.line += 1;
            let l = match l.iter().position(|&c| c == b'#') {
                Some(h) => &l[..h],
                None => l,
            };
            let toks: Vec<&[u8]> = l
                .split(|c| c.is_ascii_whitespace())
                .filter(|t| !t.is_empty())
                .collect();
            if !toks.is_empty() {
                return Some((self.line, toks));
            }
        }
    }
}

fn text(t: &[u8]) -> String {
    String::from_utf8_lossy(t).into_owned()
}

fn count(t: &[u8], line: usize, what: &str) -> Result<usize, Fail> {
    std::str::from_utf8(t)
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .ok_or_else(|| {
            (
                At::Line(line),
                Problem::Header(format!("{what}: {:?} is not a count", text(t))),
            )
        })
}

/// Parse an OFF tetrahedral file held in memory.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<MeshParts, ReadError> {
    parse_inner(bytes).map_err(|(at, p)| ReadError::new(path, at, p))
}

fn parse_inner(bytes: &[u8]) -> Result<MeshParts, Fail> {
    let mut lines = Lines {
        b: bytes,
        pos: 0,
        line: 0,
    };
    let Counts {
        vertices: nv,
        tets: nt,
        line: l1,
    } = counts(&mut lines)?;
    // A vertex line is at least "0 0 0\n", a tetrahedron line "0 1 2 3\n".
    let need = nv
        .checked_mul(6)
        .and_then(|v| nt.checked_mul(8).and_then(|t| v.checked_add(t)));
    let fits = matches!(need, Some(n) if n <= lines.rest().saturating_add(1));
    if !fits {
        return Err((
            At::Line(l1),
            Problem::Header(format!(
                "{nv} vertices and {nt} tetrahedra cannot fit in the {} bytes that remain",
                lines.rest()
            )),
        ));
    }
    let Vertices {
        positions,
        scalars,
        columns,
    } = vertices(&mut lines, nv)?;
    let tets = tetrahedra(&mut lines, nt, nv)?;
    let mut warnings = Vec::new();
    if let Some((ln, _)) = lines.next_tokens() {
        warnings.push(format!(
            "ignored text after the last tetrahedron, from line {ln}"
        ));
    }
    let fields = if columns == Some(3) {
        Vec::new()
    } else {
        vec![Field::new(FIELD, scalars)]
    };
    Ok(MeshParts {
        positions,
        tets,
        fields,
        warnings,
    })
}

/// The header: the counts, on one line or two.
struct Counts {
    vertices: usize,
    tets: usize,
    /// The line of the first count.
    line: usize,
}

/// Read the header.
fn counts(lines: &mut Lines<'_>) -> Result<Counts, Fail> {
    let (l1, first) = lines
        .next_tokens()
        .ok_or((At::File, Problem::Syntax("empty file".into())))?;
    let (nv, nt) = match first.as_slice() {
        [a, b] => (
            count(a, l1, "vertex count")?,
            count(b, l1, "tetrahedron count")?,
        ),
        [a] => {
            let nv = count(a, l1, "vertex count")?;
            let (l2, second) = lines.next_tokens().ok_or((
                At::Line(l1 + 1),
                Problem::Syntax("missing the tetrahedron count".into()),
            ))?;
            match second.as_slice() {
                [b] => (nv, count(b, l2, "tetrahedron count")?),
                _ => {
                    return Err((
                        At::Line(l2),
                        Problem::Header("expected the tetrahedron count alone on its line".into()),
                    ))
                }
            }
        }
        _ => {
            return Err((
                At::Line(l1),
                Problem::Header(format!(
                    "expected \"nv nt\" or \"nv\" on the first line, found {} values",
                    first.len()
                )),
            ))
        }
    };
    Ok(Counts {
        vertices: nv,
        tets: nt,
        line: l1,
    })
}

/// The vertex lines.
struct Vertices {
    positions: Vec<Vec3>,
    /// The fourth column (0 where there are three).
    scalars: Vec<f32>,
    /// The column count the first vertex line set (`None` without vertices).
    columns: Option<usize>,
}

/// Read `nv` vertex lines.
fn vertices(lines: &mut Lines<'_>, nv: usize) -> Result<Vertices, Fail> {
    let mut positions = Vec::with_capacity(nv);
    let mut scalars = Vec::with_capacity(nv);
    let mut columns = None;
    for i in 0..nv {
        let (ln, toks) = lines.next_tokens().ok_or_else(|| {
            (
                At::Line(lines.line + 1),
                Problem::Syntax(format!("the file ends after {i} of {nv} vertices")),
            )
        })?;
        let cols = *columns.get_or_insert(toks.len());
        if toks.len() != cols || !(cols == 3 || cols == 4) {
            return Err((
                At::Line(ln),
                Problem::Syntax(format!(
                    "vertex {i}: expected {} numbers, found {}",
                    if cols == 3 { "3" } else { "4 (x y z s)" },
                    toks.len()
                )),
            ));
        }
        let mut v = [0f32; 4];
        for (slot, t) in v.iter_mut().zip(&toks) {
            *slot = std::str::from_utf8(t)
                .ok()
                .and_then(|s| s.parse::<f32>().ok())
                .ok_or_else(|| {
                    (
                        At::Line(ln),
                        Problem::Syntax(format!("vertex {i}: {:?} is not a number", text(t))),
                    )
                })?;
        }
        let p = Vec3::new(v[0], v[1], v[2]);
        if !p.is_finite() {
            return Err((
                At::Line(ln),
                Problem::Value(format!("vertex {i} has a non-finite coordinate {p}")),
            ));
        }
        positions.push(p);
        scalars.push(v[3]);
    }
    Ok(Vertices {
        positions,
        scalars,
        columns,
    })
}

/// `nt` tetrahedron lines over `nv` vertices.
fn tetrahedra(lines: &mut Lines<'_>, nt: usize, nv: usize) -> Result<Vec<[VertId; 4]>, Fail> {
    let mut tets = Vec::with_capacity(nt);
    for i in 0..nt {
        let (ln, toks) = lines.next_tokens().ok_or_else(|| {
            (
                At::Line(lines.line + 1),
                Problem::Syntax(format!("the file ends after {i} of {nt} tetrahedra")),
            )
        })?;
        let ids = match toks.as_slice() {
            [a, b, c, d] => [*a, *b, *c, *d],
            [n, a, b, c, d] if *n == b"4" => [*a, *b, *c, *d],
            _ => {
                return Err((
                    At::Line(ln),
                    Problem::Syntax(format!(
                        "tetrahedron {i}: expected 4 vertex ids, found {} values",
                        toks.len()
                    )),
                ))
            }
        };
        let mut t = [VertId(0); 4];
        for (slot, tok) in t.iter_mut().zip(ids) {
            let v = std::str::from_utf8(tok)
                .ok()
                .and_then(|s| s.parse::<i64>().ok())
                .ok_or_else(|| {
                    (
                        At::Line(ln),
                        Problem::Syntax(format!(
                            "tetrahedron {i}: {:?} is not an integer",
                            text(tok)
                        )),
                    )
                })?;
            match u32::try_from(v) {
                Ok(u) if (u as usize) < nv => *slot = VertId(u),
                _ => {
                    return Err((
                        At::Line(ln),
                        Problem::Value(format!(
                            "tetrahedron {i} names vertex {v}, but there are {nv} vertices (ids are 0-based)"
                        )),
                    ))
                }
            }
        }
        tets.push(t);
    }
    Ok(tets)
}

/// The mesh as OFF tetrahedral text.
pub fn to_bytes(mesh: &Mesh) -> Vec<u8> {
    let scalars = mesh.scalars();
    let mut s = String::with_capacity(32 * (mesh.vertex_count() + mesh.tet_count()) + 32);
    let _ = writeln!(s, "{}\n{}", mesh.vertex_count(), mesh.tet_count());
    for (i, p) in mesh.positions().iter().enumerate() {
        let v = scalars.and_then(|f| f.get(i)).copied().unwrap_or(0.0);
        let _ = writeln!(s, "{} {} {} {}", p.x, p.y, p.z, v);
    }
    for t in mesh.tets() {
        let _ = writeln!(s, "{} {} {} {}", t[0].0, t[1].0, t[2].0, t[3].0);
    }
    s.into_bytes()
}

/// Write the mesh as OFF tetrahedral text, atomically.
pub fn write(mesh: &Mesh, path: &Path) -> std::io::Result<()> {
    write_atomic(path, &to_bytes(mesh))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.off")
    }

    const TWO: &str = "0 0 0 0.5\n1 0 0 1.5\n0 1 0 2.5\n0 0 1 3.5\n1 1 1 4.5\n0 1 2 3\n4 1 3 2\n";

    #[test]
    fn counts_on_one_or_two_lines() {
        for head in ["5 2\n", "5\n2\n", "# comment\n\n5   2  # counts\n"] {
            let parts = parse(p(), format!("{head}{TWO}").as_bytes()).unwrap();
            assert_eq!(parts.positions.len(), 5);
            assert_eq!(parts.tets[1], [VertId(4), VertId(1), VertId(3), VertId(2)]);
            assert_eq!(parts.fields[0].name, "scalar");
            assert_eq!(parts.fields[0].values[4], 4.5);
            assert!(parts.warnings.is_empty());
        }
    }

    #[test]
    fn three_columns_and_count_prefix() {
        let s = "4 1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n4 0 1 2 3\n";
        let parts = parse(p(), s.as_bytes()).unwrap();
        assert!(parts.fields.is_empty());
        assert_eq!(parts.tets.len(), 1);
    }

    #[test]
    fn errors() {
        let bad = |s: &str| parse(p(), s.as_bytes()).unwrap_err().to_string();
        assert!(bad("").contains("empty file"));
        let e = bad("2147483648 2147483648\n0 0 0 0\n");
        assert!(e.contains("t.off: line 1: bad header"), "{e}");
        let e = bad(&format!("5 2\n{}", TWO.replace("4 1 3 2", "4 1 3 5")));
        assert!(e.contains("line 8") && e.contains("names vertex 5"), "{e}");
        let e = bad(&format!("5 2\n{}", TWO.replace("1 1 1 4.5", "1 nan 1 4.5")));
        assert!(e.contains("line 6") && e.contains("non-finite"), "{e}");
        let e = bad(&format!("5 3\n{TWO}"));
        assert!(e.contains("ends after 2 of 3"), "{e}");
        let e = bad("5 2 7\n");
        assert!(e.contains("first line"), "{e}");
        let e = bad(&format!("5 2\n{}", TWO.replace("0 1 0 2.5", "0 1 0")));
        assert!(e.contains("vertex 2"), "{e}");
    }

    #[test]
    fn trailing_text_warns() {
        let parts = parse(p(), format!("5 2\n{TWO}extra\n").as_bytes()).unwrap();
        assert!(parts.warnings[0].contains("line 9"), "{:?}", parts.warnings);
    }

    #[test]
    fn round_trip() {
        let mut parts = parse(p(), format!("5 2\n{TWO}").as_bytes()).unwrap();
        parts.positions[4] = Vec3::new(1.0e-7, 1.0 / 3.0, 123456.79);
        parts.fields[0].values[0] = -0.1;
        let m = Mesh::new(parts).unwrap();
        let back = Mesh::new(parse(p(), &to_bytes(&m)).unwrap()).unwrap();
        assert_eq!(back.positions(), m.positions());
        assert_eq!(back.tets(), m.tets());
        assert_eq!(back.fields(), m.fields());
        let dir = std::env::temp_dir().join(format!("tetcast-off-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.off");
        write(&m, &path).unwrap();
        assert_eq!(load(&path).unwrap().tets(), m.tets());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn without_fields_writes_zero() {
        let parts = MeshParts {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            tets: vec![[VertId(0), VertId(1), VertId(2), VertId(3)]],
            ..Default::default()
        };
        let m = Mesh::new(parts).unwrap();
        let s = String::from_utf8(to_bytes(&m)).unwrap();
        assert!(s.starts_with("4\n1\n0 0 0 0\n"), "{s}");
    }
}
