//! The streamed legacy reader: a `BINARY` `DATASET UNSTRUCTURED_GRID` file
//! in a regular file is never held whole.
//!
//! The keyword lines are read through a small window (at most
//! [`LINE_LIMIT`] bytes a line) and walked as the whole-file parser walks
//! them; each binary block's byte range follows from its counts and is
//! seeked over, and the big blocks (points, the old cell list or
//! `OFFSETS` / `CONNECTIVITY`, `CELL_TYPES`, point arrays) are decoded by
//! positioned reads (`io::source`) in parallel chunks straight into the
//! final arrays: positions, `f32` fields, and cell columns held as `u32`
//! (types as `u8`). The old list (count, then ids, per cell) is decoded as
//! `u32`, then its counts walked once in order while the ids are moved
//! down in place, which leaves the connectivity and gives the offsets.
//!
//! The walk only ever succeeds where the whole-file parser succeeds, with
//! the same parts (positions, tetrahedra, fields, warnings): on anything
//! it does not handle (ASCII data, a keyword or attribute outside the
//! usual set, dataset-level `FIELD` data, a value that does not fit the
//! narrow column) and on every error, it gives up ([`Back`]) and the
//! caller parses the whole file with [`super::parse`], whose result, error
//! or warnings are then today's by construction. Only a refusal by the
//! memory limit is its own error.

use super::{
    arg, count_arg, decode_name, head, is_attribute, keep_point_fields, typed, upper, Section,
};
use crate::io::cells::{split_cells, Column};
use crate::io::error::{At, Fail};
use crate::io::limit::{self, Need};
use crate::io::num::{float_at, ints_into, parse_int, tuple_value, Num};
use crate::io::source::Source;
use crate::mesh::{Field, MeshParts};
use crate::progress::Progress;
use glam::Vec3;
use rayon::prelude::*;

/// Bytes read per parallel task from a binary block.
pub(crate) const CHUNK: usize = 256 << 10;

/// Bytes read at a time for the keyword lines.
const WINDOW: usize = 64 << 10;

/// The longest line the walk reads (beyond it the file is read whole).
const LINE_LIMIT: usize = 1 << 20;

/// Why the streamed walk stopped.
#[derive(Debug)]
pub(super) enum Stop {
    /// Not handled here, or an error: parse the whole file instead.
    Back,
    /// The memory limit refuses the arrays.
    Refused(Fail),
}
use Stop::Back;

type R<T> = Result<T, Stop>;

fn back<E>(_: E) -> Stop {
    Back
}

/// The input, the walk's position, and the window of text around it.
struct Walk<'s> {
    src: &'s Source<'s>,
    pos: u64,
    buf: Vec<u8>,
    buf_at: u64,
    /// Bytes read at a time for the keyword lines.
    win: usize,
    chunk: usize,
    progress: &'s dyn Progress,
    /// Bytes allocated for the arrays so far (judged against the limit).
    held: u64,
}

/// A keyword line's tokens.
type Toks = Vec<Vec<u8>>;

fn refs(t: &Toks) -> Vec<&[u8]> {
    t.iter().map(Vec::as_slice).collect()
}

impl Walk<'_> {
    fn rest(&self) -> u64 {
        self.src.len().saturating_sub(self.pos)
    }

    /// The next line as it is (without `\n` / `\r\n`), or `None` at the
    /// end: the whole-file cursor's `raw_line`.
    fn raw_line(&mut self) -> R<Option<Vec<u8>>> {
        if self.pos >= self.src.len() {
            return Ok(None);
        }
        let mut line = Vec::new();
        loop {
            let rel = self
                .pos
                .checked_sub(self.buf_at)
                .and_then(|r| usize::try_from(r).ok())
                .filter(|&r| r < self.buf.len());
            let rel = match rel {
                Some(r) => r,
                None => {
                    if self.pos >= self.src.len() {
                        break;
                    }
                    let n = usize::try_from(self.rest().min(self.win as u64)).unwrap_or(0);
                    let mut b = vec![0u8; n];
                    self.src.read_at(self.pos, &mut b).map_err(back)?;
                    self.progress.advance(n as u64, "");
                    self.buf = b;
                    self.buf_at = self.pos;
                    0
                }
            };
            let rest = self.buf.get(rel..).unwrap_or_default();
            match rest.iter().position(|&c| c == b'\n') {
                Some(n) => {
                    line.extend_from_slice(rest.get(..n).unwrap_or_default());
                    self.pos += n as u64 + 1;
                    break;
                }
                None => {
                    line.extend_from_slice(rest);
                    self.pos += rest.len() as u64;
                    if line.len() > LINE_LIMIT {
                        return Err(Back);
                    }
                }
            }
        }
        if line.last() == Some(&b'\r') {
            line.pop();
        }
        Ok(Some(line))
    }

    /// The next non-blank line split into tokens.
    fn line(&mut self) -> R<Option<Toks>> {
        loop {
            let Some(l) = self.raw_line()? else {
                return Ok(None);
            };
            let toks: Toks = l
                .split(|c| c.is_ascii_whitespace())
                .filter(|t| !t.is_empty())
                .map(<[u8]>::to_vec)
                .collect();
            if !toks.is_empty() {
                return Ok(Some(toks));
            }
        }
    }

    /// The first token of the next non-blank line, without consuming it.
    fn peek_keyword(&mut self) -> R<Option<String>> {
        let pos = self.pos;
        let k = self.line()?.and_then(|t| t.first().map(|w| upper(w)));
        self.pos = pos;
        Ok(k)
    }

    /// Skip a `METADATA` block (up to the next blank line) if one follows.
    fn skip_metadata(&mut self) -> R<()> {
        if self.peek_keyword()?.as_deref() != Some("METADATA") {
            return Ok(());
        }
        self.line()?;
        while let Some(l) = self.raw_line()? {
            if l.iter().all(|c| c.is_ascii_whitespace()) {
                break;
            }
        }
        Ok(())
    }

    /// Where `count` binary values of type `num` are; the walk moves past
    /// them.
    fn bin(&mut self, count: usize, num: Num) -> R<u64> {
        let need = count.checked_mul(num.size()).ok_or(Back)? as u64;
        if need > self.rest() {
            return Err(Back);
        }
        let off = self.pos;
        self.pos += need;
        Ok(off)
    }

    /// Refuse holding `bytes` more beside what is already held.
    fn hold(&mut self, bytes: usize) -> R<()> {
        self.held = self.held.saturating_add(bytes as u64);
        limit::check(
            Need {
                extra: self.held,
                ..Need::default()
            },
            "the arrays read so far",
        )
        .map_err(|p| Stop::Refused((At::File, p)))
    }

    /// Decode `dest.len()` items of `item` bytes from `off` into `dest` in
    /// parallel chunks; `put` says whether a chunk's items were all good.
    fn decode<T: Send>(
        &self,
        off: u64,
        item: usize,
        dest: &mut [T],
        put: &(dyn Fn(&[u8], &mut [T]) -> bool + Sync),
    ) -> R<()> {
        let item = item.max(1);
        let per = (self.chunk / item).max(1);
        let ok = dest
            .par_chunks_mut(per)
            .enumerate()
            .map(|(c, part)| {
                let at = off + (c * per * item) as u64;
                let mut buf = vec![0u8; part.len() * item];
                self.src.read_at(at, &mut buf).ok()?;
                self.progress.advance(buf.len() as u64, "");
                put(&buf, part).then_some(())
            })
            .collect::<Option<Vec<()>>>();
        ok.map(|_| ()).ok_or(Back)
    }

    /// `n` tuples of `per` floats of type `num` at `off`, each made by
    /// `make` (as the whole-file parser makes them from its `f64`s).
    fn floats<T: Send + Clone + Default>(
        &mut self,
        off: u64,
        n: usize,
        per: usize,
        num: Num,
        make: impl Fn(&[f64]) -> T + Sync,
    ) -> R<Vec<T>> {
        let per = per.max(1);
        self.hold(n.saturating_mul(std::mem::size_of::<T>()))?;
        let mut dest = vec![T::default(); n];
        let size = num.size();
        let put = |bytes: &[u8], part: &mut [T]| {
            let mut vals = Vec::with_capacity(per);
            for (slot, t) in part.iter_mut().zip(bytes.chunks_exact(per * size)) {
                vals.clear();
                vals.extend(t.chunks_exact(size).map(|c| float_at(c, num, true)));
                *slot = make(&vals);
            }
            true
        };
        self.decode(off, per * size, &mut dest, &put)?;
        Ok(dest)
    }

    /// `count` integers of type `num` at `off` as `T` (each an integer in
    /// range that fits `T`, else [`Back`]).
    fn ints<T: Send + Copy + Default + TryFrom<i64>>(
        &mut self,
        off: u64,
        count: usize,
        num: Num,
    ) -> R<Vec<T>> {
        self.hold(count.saturating_mul(std::mem::size_of::<T>()))?;
        let mut dest = vec![T::default(); count];
        let put = |bytes: &[u8], part: &mut [T]| {
            ints_into(bytes, num, true, part, |v| T::try_from(v).ok()).is_ok()
        };
        self.decode(off, num.size(), &mut dest, &put)?;
        Ok(dest)
    }
}

/// Everything walked so far.
#[derive(Default)]
struct Parts {
    points: Option<Vec<Vec3>>,
    /// Offsets (with the leading 0) and connectivity.
    cells: Option<(Vec<u32>, Vec<u32>)>,
    types: Option<Vec<u8>>,
    fields: Vec<Field>,
    warnings: Vec<String>,
}

/// Parse a legacy binary `.vtk` from `src` with its blocks streamed, or
/// `None` when the whole-file parser is to read it (see the module
/// comment).
pub(super) fn parse(
    src: &Source<'_>,
    chunk: usize,
    progress: &dyn Progress,
) -> Result<Option<MeshParts>, Fail> {
    let mut w = Walk {
        src,
        pos: 0,
        buf: Vec::new(),
        buf_at: 0,
        win: chunk.clamp(1, WINDOW),
        chunk: chunk.max(1),
        progress,
        held: 0,
    };
    match walk(&mut w) {
        Ok(p) => Ok(Some(p)),
        Err(Back) => Ok(None),
        Err(Stop::Refused(f)) => Err(f),
    }
}

fn walk(c: &mut Walk<'_>) -> R<MeshParts> {
    let n = usize::try_from(c.src.len().min(4096)).unwrap_or(0);
    let mut first = vec![0u8; n];
    c.src.read_at(0, &mut first).map_err(back)?;
    head(&first).map_err(back)?;
    c.raw_line()?;
    c.raw_line()?.ok_or(Back)?;
    let fmt = c.line()?.ok_or(Back)?;
    if fmt.first().map(|t| upper(t)).as_deref() != Some("BINARY") {
        return Err(Back);
    }
    let ds = c.line()?.ok_or(Back)?;
    if ds.first().map(|t| upper(t)).as_deref() != Some("DATASET")
        || ds.get(1).map(|t| upper(t)).unwrap_or_default() != "UNSTRUCTURED_GRID"
    {
        return Err(Back);
    }
    let mut st = Parts::default();
    let mut section = Section::None;
    let mut cell_arrays = 0usize;
    while let Some(toks) = c.line()? {
        let key = toks.first().map(|t| upper(t)).unwrap_or_default();
        let in_cell = matches!(section, Section::Cell(_));
        keyword(c, &mut st, &mut section, &key, &toks)?;
        if in_cell && is_attribute(&key) {
            cell_arrays += 1;
        }
    }
    if cell_arrays > 0 {
        st.warnings.push(format!(
            "ignored {cell_arrays} CELL_DATA arrays (only point data is used)"
        ));
    }
    let points = st.points.ok_or(Back)?;
    let (offsets, conn) = st.cells.ok_or(Back)?;
    let types = st.types.ok_or(Back)?;
    if types.len() + 1 != offsets.len() {
        return Err(Back);
    }
    let types = Column::U8(types);
    let conn = Column::U32(conn);
    let split = split_cells(points.len(), &types, offsets.as_slice(), &conn).map_err(back)?;
    let mut warnings = st.warnings;
    warnings.extend(split.warnings);
    Ok(MeshParts {
        positions: points,
        tets: split.tets,
        fields: st.fields,
        warnings,
    })
}

/// One keyword line, as the whole-file parser's `keyword` handles it.
fn keyword(
    c: &mut Walk<'_>,
    st: &mut Parts,
    section: &mut Section,
    key: &str,
    toks: &Toks,
) -> R<()> {
    let t = refs(toks);
    let at = At::File;
    match key {
        "POINTS" => {
            if st.points.is_some() {
                return Err(Back);
            }
            let n = count_arg(&t, 1, at, "POINTS").map_err(back)?;
            let num = typed(arg(&t, 2, at, "POINTS").map_err(back)?, at).map_err(back)?;
            let n3 = n.checked_mul(3).ok_or(Back)?;
            let off = c.bin(n3, num)?;
            st.points = Some(c.floats(off, n, 3, num, |p| {
                Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
            })?);
            c.skip_metadata()?;
        }
        "CELLS" => {
            if st.cells.is_some() {
                return Err(Back);
            }
            let a = count_arg(&t, 1, at, "CELLS").map_err(back)?;
            let b = count_arg(&t, 2, at, "CELLS").map_err(back)?;
            st.cells = Some(if c.peek_keyword()?.as_deref() == Some("OFFSETS") {
                cells_51(c, a, b)?
            } else {
                cells_old(c, a, b)?
            });
        }
        "CELL_TYPES" => {
            if st.types.is_some() {
                return Err(Back);
            }
            let n = count_arg(&t, 1, at, "CELL_TYPES").map_err(back)?;
            let off = c.bin(n, Num::I32)?;
            st.types = Some(c.ints::<u8>(off, n, Num::I32)?);
            c.skip_metadata()?;
        }
        "POINT_DATA" => {
            let n = count_arg(&t, 1, at, "POINT_DATA").map_err(back)?;
            if st.points.as_ref().is_some_and(|p| p.len() != n) {
                return Err(Back);
            }
            *section = Section::Point(n);
        }
        "METADATA" => {
            while let Some(l) = c.raw_line()? {
                if l.iter().all(|ch| ch.is_ascii_whitespace()) {
                    break;
                }
            }
        }
        "CELL_DATA" => {
            let n = count_arg(&t, 1, at, "CELL_DATA").map_err(back)?;
            *section = Section::Cell(n);
        }
        "SCALARS" | "VECTORS" | "NORMALS" | "FIELD" | "LOOKUP_TABLE" => {
            let n = match *section {
                Section::Point(n) | Section::Cell(n) => n,
                Section::None => return Err(Back),
            };
            let keep = matches!(section, Section::Point(_));
            let found = attribute(c, key, &t, n, keep)?;
            keep_point_fields(key, found, keep, &mut st.fields, &mut st.warnings);
        }
        _ => return Err(Back),
    }
    Ok(())
}

/// The old layout: `size` integers, each cell its count then its ids. The
/// list is decoded in parallel as `u32`, then walked once: each count
/// gives an offset and its ids are moved down over the counts before them.
fn cells_old(c: &mut Walk<'_>, ncells: usize, size: usize) -> R<(Vec<u32>, Vec<u32>)> {
    if ncells > size {
        return Err(Back);
    }
    let off = c.bin(size, Num::I32)?;
    let mut list = c.ints::<u32>(off, size, Num::I32)?;
    c.skip_metadata()?;
    c.hold((ncells + 1).saturating_mul(4))?;
    let mut offsets = Vec::with_capacity(ncells + 1);
    offsets.push(0u32);
    let (mut p, mut w) = (0usize, 0usize);
    for _ in 0..ncells {
        let n = *list.get(p).ok_or(Back)? as usize;
        let from = p + 1;
        let to = from.checked_add(n).filter(|&e| e <= size).ok_or(Back)?;
        list.copy_within(from..to, w);
        w += n;
        offsets.push(u32::try_from(w).map_err(back)?);
        p = to;
    }
    if p != size {
        return Err(Back);
    }
    list.truncate(w);
    list.shrink_to_fit();
    Ok((offsets, list))
}

/// The 5.1 layout: `OFFSETS` and `CONNECTIVITY` arrays.
fn cells_51(c: &mut Walk<'_>, noff: usize, nconn: usize) -> R<(Vec<u32>, Vec<u32>)> {
    let toks = c.line()?.ok_or(Back)?;
    let t = refs(&toks);
    let at = At::File;
    let num = typed(arg(&t, 1, at, "OFFSETS").map_err(back)?, at).map_err(back)?;
    let ooff = c.bin(noff, num)?;
    let mut offs = c.ints::<u32>(ooff, noff, num)?;
    c.skip_metadata()?;
    let toks = c.line()?.ok_or(Back)?;
    let t = refs(&toks);
    if t.first().map(|w| upper(w)).as_deref() != Some("CONNECTIVITY") {
        return Err(Back);
    }
    let cnum = typed(arg(&t, 1, at, "CONNECTIVITY").map_err(back)?, at).map_err(back)?;
    let coff = c.bin(nconn, cnum)?;
    let conn = c.ints::<u32>(coff, nconn, cnum)?;
    c.skip_metadata()?;
    let mut prev = 0u32;
    for (i, &o) in offs.iter().enumerate() {
        if (o as usize) > nconn || o < prev || (i == 0 && o != 0) {
            return Err(Back);
        }
        prev = o;
    }
    if offs.is_empty() {
        offs.push(0);
    }
    if offs.last().map(|&o| o as usize) != Some(nconn) {
        return Err(Back);
    }
    Ok((offs, conn))
}

/// One attribute of a section with `n` tuples: (name, field) pairs as the
/// whole-file parser's `attribute` gives them (fields only when `keep`;
/// the data of the others is only located).
fn attribute(
    c: &mut Walk<'_>,
    key: &str,
    t: &[&[u8]],
    n: usize,
    keep: bool,
) -> R<Vec<(String, Option<Field>)>> {
    let at = At::File;
    let err = back;
    let simple = |c: &mut Walk<'_>, ncomp: usize, num: Num| -> R<Option<Field>> {
        let total = n.checked_mul(ncomp).ok_or(Back)?;
        let off = c.bin(total, num)?;
        let f = if keep {
            let name = decode_name(t.get(1).copied().unwrap_or(b""));
            let v = c.floats(off, n, ncomp, num, tuple_value(ncomp))?;
            Some(Field::new(name, v))
        } else {
            None
        };
        c.skip_metadata()?;
        Ok(f)
    };
    match key {
        "SCALARS" => {
            let num = typed(arg(t, 2, at, key).map_err(err)?, at).map_err(err)?;
            let ncomp = match t.get(3) {
                Some(w) => parse_int(w)
                    .and_then(|v| usize::try_from(v).ok())
                    .filter(|&v| (1..=4).contains(&v))
                    .ok_or(Back)?,
                None => 1,
            };
            if c.peek_keyword()?.as_deref() == Some("LOOKUP_TABLE") {
                c.line()?;
            }
            let f = simple(c, ncomp, num)?;
            let name = decode_name(arg(t, 1, at, key).map_err(err)?);
            Ok(vec![(name, f)])
        }
        "VECTORS" | "NORMALS" => {
            let num = typed(arg(t, 2, at, key).map_err(err)?, at).map_err(err)?;
            let f = simple(c, 3, num)?;
            let name = decode_name(arg(t, 1, at, key).map_err(err)?);
            Ok(vec![(name, f)])
        }
        "LOOKUP_TABLE" => {
            let size = count_arg(t, 2, at, key).map_err(err)?;
            let total = size.checked_mul(4).ok_or(Back)?;
            c.bin(total, Num::U8)?;
            Ok(Vec::new())
        }
        "FIELD" => field_block(c, t, n, keep),
        _ => Err(Back),
    }
}

/// A `FIELD name narrays` block inside a section of `n` tuples.
fn field_block(
    c: &mut Walk<'_>,
    t: &[&[u8]],
    n: usize,
    keep: bool,
) -> R<Vec<(String, Option<Field>)>> {
    let at = At::File;
    let err = back;
    let narrays = count_arg(t, 2, at, "FIELD").map_err(err)?;
    if narrays as u64 > c.rest() / 2 + 1 {
        return Err(Back);
    }
    let mut out = Vec::new();
    for _ in 0..narrays {
        let toks = c.line()?.ok_or(Back)?;
        let a = refs(&toks);
        let name = decode_name(arg(&a, 0, at, "FIELD array").map_err(err)?);
        if name == "NULL_ARRAY" {
            continue;
        }
        let ncomp = count_arg(&a, 1, at, "FIELD array components").map_err(err)?;
        let ntup = count_arg(&a, 2, at, "FIELD array tuples").map_err(err)?;
        let num = typed(arg(&a, 3, at, "FIELD array type").map_err(err)?, at).map_err(err)?;
        let total = ncomp.checked_mul(ntup).ok_or(Back)?;
        let off = c.bin(total, num)?;
        let f = if keep && ntup == n && ncomp >= 1 {
            let v = c.floats(off, ntup, ncomp, num, tuple_value(ncomp))?;
            Some(Field::new(name.clone(), v))
        } else {
            None
        };
        c.skip_metadata()?;
        out.push((name, f));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::{parse as parse_whole, parse_streamed};
    use super::*;
    use crate::io::compare::describe;
    use crate::progress::Silent;
    use std::path::Path;

    fn p() -> &'static Path {
        Path::new("t.vtk")
    }

    /// Whether the streamed walk reads `f` itself.
    fn streams(f: &[u8]) -> bool {
        let src = Source::Mem(f);
        matches!(parse(&src, 7, &Silent), Ok(Some(_)))
    }

    /// The streamed reader gives the whole-file parser's parts or error.
    fn same_as_whole(f: &[u8]) {
        crate::io::compare::same_as_whole(p(), f, parse_whole, parse_streamed);
    }

    /// A small deterministic generator.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n.max(1) as u64) as usize
        }
    }

    /// How a generated file is laid out.
    #[derive(Clone, Copy, Debug)]
    struct Shape {
        new_layout: bool,
        double: bool,
        wide_ids: bool,
        metadata: bool,
        cell_data: bool,
        lookup: bool,
    }

    fn shapes() -> Vec<Shape> {
        let mut v = Vec::new();
        for k in 0..64u32 {
            let b = |i: u32| k & (1 << i) != 0;
            v.push(Shape {
                new_layout: b(0),
                double: b(1),
                wide_ids: b(2),
                metadata: b(3),
                cell_data: b(4),
                lookup: b(5),
            });
        }
        v
    }

    fn put_num(b: &mut Vec<u8>, v: f64, num: &str) {
        match num {
            "float" => b.extend_from_slice(&(v as f32).to_be_bytes()),
            "double" => b.extend_from_slice(&v.to_be_bytes()),
            "int" => b.extend_from_slice(&(v as i32).to_be_bytes()),
            "vtktypeint64" => b.extend_from_slice(&(v as i64).to_be_bytes()),
            "unsigned_char" => b.push(v as u8),
            "short" => b.extend_from_slice(&(v as i16).to_be_bytes()),
            _ => unreachable!(),
        }
    }

    fn block(b: &mut Vec<u8>, vals: &[f64], num: &str, meta: bool) {
        for &v in vals {
            put_num(b, v, num);
        }
        b.extend_from_slice(b"\n");
        if meta {
            b.extend_from_slice(b"METADATA\nINFORMATION 0\n\n");
        }
    }

    /// A legacy binary file of `np` points and `nc` random cells (tetra,
    /// hexahedra, wedges, pyramids, vertices), with point and cell data.
    fn file(s: Shape, seed: u64, np: usize, nc: usize) -> Vec<u8> {
        let mut r = Rng(seed | 1);
        let fnum = if s.double { "double" } else { "float" };
        let inum = if s.wide_ids { "vtktypeint64" } else { "int" };
        let mut b = format!(
            "# vtk DataFile Version 5.1\nrandom {seed}\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS {np} {fnum}\n"
        )
        .into_bytes();
        let pts: Vec<f64> = (0..np * 3)
            .map(|_| (r.below(2001) as f64 - 1000.0) / 7.0)
            .collect();
        block(&mut b, &pts, fnum, s.metadata);
        let mut types = Vec::new();
        let mut cells: Vec<Vec<f64>> = Vec::new();
        for _ in 0..nc {
            let (ty, n) = [(10, 4), (12, 8), (13, 6), (14, 5), (1, 1), (11, 8)][r.below(6)];
            types.push(ty as f64);
            cells.push((0..n).map(|_| r.below(np) as f64).collect());
        }
        let total: usize = cells.iter().map(Vec::len).sum();
        if s.new_layout {
            b.extend_from_slice(format!("CELLS {} {total}\nOFFSETS {inum}\n", nc + 1).as_bytes());
            let mut offs = vec![0.0];
            let mut o = 0;
            for c in &cells {
                o += c.len();
                offs.push(o as f64);
            }
            block(&mut b, &offs, inum, s.metadata);
            b.extend_from_slice(format!("CONNECTIVITY {inum}\n").as_bytes());
            let conn: Vec<f64> = cells.concat();
            block(&mut b, &conn, inum, s.metadata);
        } else {
            b.extend_from_slice(format!("CELLS {nc} {}\n", total + nc).as_bytes());
            let mut list = Vec::new();
            for c in &cells {
                list.push(c.len() as f64);
                list.extend_from_slice(c);
            }
            block(&mut b, &list, "int", s.metadata);
        }
        b.extend_from_slice(format!("CELL_TYPES {nc}\n").as_bytes());
        block(&mut b, &types, "int", s.metadata);
        if s.cell_data {
            b.extend_from_slice(format!("CELL_DATA {nc}\nSCALARS c short 1\n").as_bytes());
            if s.lookup {
                b.extend_from_slice(b"LOOKUP_TABLE default\n");
            }
            let v: Vec<f64> = (0..nc).map(|i| i as f64).collect();
            block(&mut b, &v, "short", false);
            b.extend_from_slice(b"LOOKUP_TABLE tab 2\n");
            block(&mut b, &[1.0; 8], "unsigned_char", false);
            b.extend_from_slice(format!("FIELD f 1\ncf 2 {nc} double\n").as_bytes());
            let v: Vec<f64> = (0..2 * nc).map(|i| i as f64).collect();
            block(&mut b, &v, "double", s.metadata);
        }
        b.extend_from_slice(format!("POINT_DATA {np}\nSCALARS s%20x {fnum} 1\n").as_bytes());
        if s.lookup {
            b.extend_from_slice(b"LOOKUP_TABLE default\n");
        }
        let v: Vec<f64> = (0..np).map(|_| r.below(1000) as f64 / 3.0).collect();
        block(&mut b, &v, fnum, s.metadata);
        b.extend_from_slice(b"VECTORS vel float\n");
        let v: Vec<f64> = (0..np * 3).map(|_| r.below(100) as f64 - 50.0).collect();
        block(&mut b, &v, "float", false);
        b.extend_from_slice(b"SCALARS two double 2\n");
        let v: Vec<f64> = (0..np * 2).map(|_| r.below(100) as f64 / 9.0).collect();
        block(&mut b, &v, "double", false);
        b.extend_from_slice(format!("FIELD FieldData 4\nt 1 {np} int\n").as_bytes());
        let v: Vec<f64> = (0..np).map(|i| i as f64).collect();
        block(&mut b, &v, "int", s.metadata);
        b.extend_from_slice(b"NULL_ARRAY\n");
        b.extend_from_slice(b"short 1 2 float\n");
        block(&mut b, &[1.0, 2.0], "float", false);
        b.extend_from_slice(b"vel 3 1 float\n");
        block(&mut b, &[1.0, 2.0, 3.0], "float", false);
        b.extend_from_slice(b"NORMALS s%20x float\n");
        let v: Vec<f64> = (0..np * 3).map(|i| i as f64).collect();
        block(&mut b, &v, "float", false);
        b
    }

    #[test]
    fn every_shape_streams_and_reads_the_same() {
        for (k, s) in shapes().into_iter().enumerate() {
            let f = file(s, 11 + k as u64, 9, 7);
            let whole = parse_whole(p(), &f);
            assert!(whole.is_ok(), "{s:?}: {}", describe(whole));
            assert!(streams(&f), "{s:?}: the streamed walk is taken");
            same_as_whole(&f);
        }
    }

    #[test]
    fn the_existing_fixture_and_the_converter_layout_stream() {
        // The shape /tmp/vtu/tovtk.py writes: 5.1 layout, int64 columns,
        // float points and one SCALARS array with its LOOKUP_TABLE.
        let mut b =
            b"# vtk DataFile Version 5.1\ng\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n"
                .to_vec();
        block(
            &mut b,
            &[0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1.],
            "float",
            false,
        );
        b.extend_from_slice(b"CELLS 2 4\nOFFSETS vtktypeint64\n");
        block(&mut b, &[0., 4.], "vtktypeint64", false);
        b.extend_from_slice(b"CONNECTIVITY vtktypeint64\n");
        block(&mut b, &[0., 1., 2., 3.], "vtktypeint64", false);
        b.extend_from_slice(b"CELL_TYPES 1\n");
        block(&mut b, &[10.], "int", false);
        b.extend_from_slice(b"POINT_DATA 4\nSCALARS density float 1\nLOOKUP_TABLE default\n");
        block(&mut b, &[0.5, 1.5, 2.5, 3.5], "float", false);
        assert!(streams(&b));
        same_as_whole(&b);
        let parts = parse_streamed(p(), &b, 3).unwrap();
        assert_eq!(parts.tets.len(), 1);
        assert_eq!(parts.fields[0].name, "density");
    }

    #[test]
    fn ascii_and_unknown_sections_are_read_whole() {
        let ascii = "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n\
                     POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n";
        assert!(!streams(ascii.as_bytes()));
        same_as_whole(ascii.as_bytes());
        let mut f = file(shapes()[0], 5, 6, 4);
        f.extend_from_slice(b"TENSORS t float\n");
        f.extend_from_slice(&[0u8; 6 * 9 * 4]);
        assert!(!streams(&f));
        same_as_whole(&f);
    }

    #[test]
    fn every_truncation_gives_the_whole_parsers_outcome() {
        for s in [shapes()[0], shapes()[63], shapes()[9], shapes()[22]] {
            let f = file(s, 3, 5, 4);
            for cut in 0..=f.len() {
                let g = &f[..cut];
                let want = describe(parse_whole(p(), g));
                for chunk in [1, 5, 1 << 20] {
                    assert_eq!(
                        describe(parse_streamed(p(), g, chunk)),
                        want,
                        "{s:?} cut {cut}"
                    );
                }
            }
        }
    }

    #[test]
    fn byte_flips_give_the_whole_parsers_outcome() {
        for s in [shapes()[1], shapes()[62]] {
            let f = file(s, 8, 5, 4);
            for i in 0..f.len() {
                for v in [f[i] ^ 0xff, f[i] ^ 0x01, b'\n', b' ', b'9', 0x80] {
                    let mut g = f.clone();
                    g[i] = v;
                    let want = describe(parse_whole(p(), &g));
                    for chunk in [2, 1 << 20] {
                        assert_eq!(
                            describe(parse_streamed(p(), &g, chunk)),
                            want,
                            "{s:?} byte {i} = {v}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn a_regular_file_loads_as_it_parses() {
        let f = file(shapes()[5], 21, 12, 9);
        let path =
            std::env::temp_dir().join(format!("tetcast-vtk-stream-{}.vtk", std::process::id()));
        std::fs::write(&path, &f).unwrap();
        let file = std::fs::File::open(&path).unwrap();
        let src = Source::File(&file, f.len() as u64);
        let got = match parse(&src, 64, &Silent) {
            Ok(Some(parts)) => describe(Ok(parts)),
            other => panic!("not streamed: {:?}", other.map(|o| o.is_some())),
        };
        assert_eq!(got, describe(parse_whole(p(), &f)));
        let mesh = crate::io::vtk::load(&path);
        std::fs::remove_file(&path).unwrap();
        let whole = crate::mesh::Mesh::new(parse_whole(p(), &f).unwrap());
        assert_eq!(mesh.is_ok(), whole.is_ok());
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// Random small meshes, layouts and chunk sizes: the streamed reader
        /// gives the whole-file parser's parts (or error), with one byte
        /// changed too.
        #[test]
        fn streamed_matches_whole_on_random_meshes(
            seed in 1u64..u64::MAX,
            np in 1usize..30,
            nc in 0usize..25,
            shape in 0usize..64,
            chunk in 1usize..100,
            at in 0usize..100_000,
            byte in 0u8..=255,
        ) {
            let f = file(shapes()[shape], seed, np, nc);
            let want = describe(parse_whole(p(), &f));
            proptest::prop_assert_eq!(describe(parse_streamed(p(), &f, chunk)), want);
            let mut g = f.clone();
            let i = at % g.len();
            g[i] = byte;
            let want = describe(parse_whole(p(), &g));
            proptest::prop_assert_eq!(describe(parse_streamed(p(), &g, chunk)), want);
        }
    }
}
