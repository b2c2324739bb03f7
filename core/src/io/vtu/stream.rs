//! The streamed `.vtu` reader: a file whose big arrays are appended raw
//! (`<AppendedData encoding="raw">`, compressed or not) is never held
//! whole.
//!
//! The markup before `<AppendedData>` is read (at most [`MARKUP_LIMIT`]
//! bytes) and walked as the whole-file reader walks it; then each appended
//! array is located from its header words by positioned reads
//! (`io::source`) and decoded in parallel (rayon) straight into the final
//! arrays: positions, `f32` fields, and cell columns kept as narrow as their
//! values allow ([`Column`]). Raw data is read in chunks of `chunk` bytes;
//! each zlib block (an independent stream) is read, inflated into a scratch
//! of its own claimed size and converted into place, the few elements that
//! straddle two blocks assembled afterwards. Errors are the whole-file
//! reader's, in the same order: a header's, then the first failing block in
//! order, then a length that is not whole, then the first bad value in
//! order (whatever the thread count), then a count that does not match.
//!
//! Anything else (no appended block, base64 appended data, markup the
//! prefix walk does not end exactly at `<AppendedData>`, a tail that is not
//! found) returns `None`, and the caller parses the whole file with
//! [`super::parse`], which gives the same result by construction.

use super::base64::{inflate, Framing, ZLIB_MAX_RATIO};
use super::markup::{syntax, walk, Array, Format, Piece};
use super::{assemble, element_type, expect_len, whole, Data, PieceReader};
use crate::io::cells::{split_cells, CellSplit, Column, Ends, Ints};
use crate::io::error::{At, Fail, Problem};
use crate::io::limit::{self, Need};
use crate::io::num::{float_at, ints_into, tuple_value, Num};
use crate::io::source::Source;
use crate::mesh::{Field, MeshParts};
use crate::progress::Progress;
use glam::Vec3;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Bytes read per parallel task from raw appended data.
pub(crate) const CHUNK: usize = 256 << 10;

/// The most markup read before `<AppendedData>` (beyond it the file is read
/// whole).
const MARKUP_LIMIT: usize = 64 << 20;

/// Bytes read at a time while looking for `<AppendedData>`, and the window
/// read at the appended block's start and at the file's end.
const WINDOW: usize = 64 << 10;

/// Where the bytes of one appended array's payload are.
enum Payload {
    /// Raw bytes: offset and length.
    Raw { off: u64, len: usize },
    /// zlib blocks, in order, and the bytes they inflate to in all.
    Zlib { blocks: Vec<Block>, total: usize },
}

/// One compressed block.
struct Block {
    /// Offset of its compressed bytes.
    off: u64,
    /// Its compressed bytes.
    clen: usize,
    /// What its header claims.
    claim: u64,
    /// The claim, if zlib could produce it from `clen` bytes.
    plausible: Option<usize>,
    /// Where its bytes start in the inflated array.
    start: usize,
}

impl Payload {
    fn len(&self) -> usize {
        match self {
            Payload::Raw { len, .. } => *len,
            Payload::Zlib { total, .. } => *total,
        }
    }
}

/// The input and how to read its appended arrays.
struct Reader<'s> {
    src: &'s Source<'s>,
    framing: Framing,
    /// The appended block: first byte after `_`, and its length (to the end
    /// of the input, as the whole-file reader takes it).
    block: (u64, u64),
    chunk: usize,
    progress: &'s dyn Progress,
    /// Bytes allocated for the arrays so far (judged against the limit).
    held: u64,
}

fn io_at(off: u64) -> impl Fn(std::io::Error) -> Fail {
    move |e| (At::Byte(off), Problem::Io(e))
}

/// Read `n` bytes at `off`, or fewer at the end of the input.
fn read_upto(src: &Source<'_>, off: u64, n: usize) -> Result<Vec<u8>, Fail> {
    let n = usize::try_from(src.len().saturating_sub(off).min(n as u64)).unwrap_or(0);
    let mut buf = vec![0u8; n];
    src.read_at(off, &mut buf).map_err(io_at(off))?;
    Ok(buf)
}

/// Parse a `.vtu` from `src` with its appended arrays streamed, or `None`
/// when it is not such a file (the caller then parses it whole).
pub(super) fn parse(
    src: &Source<'_>,
    chunk: usize,
    progress: &dyn Progress,
) -> Result<Option<MeshParts>, Fail> {
    // The markup up to and including the `<AppendedData ...>` tag.
    let mut prefix: Vec<u8> = Vec::new();
    let tag = b"<AppendedData";
    let mut found: Option<usize> = None;
    while found.is_none() {
        if prefix.len() > MARKUP_LIMIT || prefix.len() as u64 >= src.len() {
            return Ok(None);
        }
        let from = prefix.len().saturating_sub(tag.len());
        let more = read_upto(src, prefix.len() as u64, WINDOW)?;
        progress.advance(more.len() as u64, "");
        prefix.extend_from_slice(&more);
        found = prefix
            .get(from..)
            .and_then(|w| w.windows(tag.len()).position(|x| x == tag))
            .map(|i| from + i);
    }
    let Some(at) = found else { return Ok(None) };
    let Some(close) = prefix
        .get(at..)
        .and_then(|r| r.iter().position(|&c| c == b'>'))
    else {
        return Ok(None);
    };
    prefix.truncate(at + close + 1);
    let Ok(m) = walk(&prefix) else {
        return Ok(None);
    };
    if m.appended != Some((prefix.len(), false)) {
        return Ok(None);
    }
    let pos = prefix.len();
    drop(prefix);
    // After the tag: whitespace, then `_`.
    let win = read_upto(src, pos as u64, WINDOW)?;
    let skip = win.iter().take_while(|c| c.is_ascii_whitespace()).count();
    match win.get(skip) {
        Some(b'_') => {}
        None => return Ok(None),
        Some(_) => {
            return Err(syntax(
                At::Byte(pos as u64),
                "AppendedData does not start with '_'",
            ))
        }
    }
    // The document must end with </VTKFile>.
    let tail_at = src.len().saturating_sub(WINDOW as u64);
    let tail = read_upto(src, tail_at, WINDOW)?;
    let end = tail.trim_ascii_end();
    if tail_at > 0 && end.len() < b"</VTKFile>".len() {
        return Ok(None);
    }
    if !end.ends_with(b"</VTKFile>") {
        return Err(syntax(
            At::Byte(tail_at + end.len() as u64),
            "the file does not end with </VTKFile> (truncated?)",
        ));
    }
    let start = (pos + skip + 1) as u64;
    let mut r = Reader {
        src,
        framing: m.framing,
        block: (start, src.len().saturating_sub(start)),
        chunk: chunk.max(1),
        progress,
        held: 0,
    };
    assemble(&m, &mut r).map(Some)
}

/// The first error in order, else the first bad element.
fn first<E>(results: Vec<Result<Option<usize>, E>>) -> Result<Option<usize>, E> {
    let mut bad: Option<usize> = None;
    for r in results {
        if let Some(i) = r? {
            bad = Some(bad.map_or(i, |b| b.min(i)));
        }
    }
    Ok(bad)
}

/// Decodes items of a chunk's bytes into their slots; the first bad
/// element's index (in the whole array) if any.
type Put<'f, T> = dyn Fn(&[u8], &mut [T], usize) -> Option<usize> + Sync + 'f;

impl Reader<'_> {
    /// A header word at `*pos` (before `end`).
    fn word(&self, pos: &mut u64, end: u64) -> Result<u64, Problem> {
        let w = self.framing.word;
        let left = end.saturating_sub(*pos);
        if (w as u64) > left {
            return Err(Problem::Truncated {
                needed: w as u64,
                len: left,
            });
        }
        let mut b = [0u8; 8];
        let part = b.get_mut(..w).unwrap_or_default();
        self.src.read_at(*pos, part).map_err(Problem::Io)?;
        *pos += w as u64;
        Ok(word_value(part, self.framing.big))
    }

    /// Where an appended array's payload is, from its header words, with
    /// the whole-file reader's checks and errors.
    fn locate(&self, arr: &Array) -> Result<Payload, Problem> {
        let (bstart, blen) = self.block;
        let offset = arr.offset as u64;
        if offset > blen {
            return Err(Problem::Truncated {
                needed: offset,
                len: blen,
            });
        }
        let end = bstart + blen;
        let mut pos = bstart + offset;
        let f = self.framing;
        if !f.zlib {
            let v = self.word(&mut pos, end)?;
            let left = end - pos;
            return match usize::try_from(v) {
                Ok(len) if v <= left => Ok(Payload::Raw { off: pos, len }),
                _ => Err(Problem::Header(format!(
                    "an array of {v} bytes, but only {left} remain"
                ))),
            };
        }
        let nb = self.word(&mut pos, end)?;
        let bs = self.word(&mut pos, end)?;
        let last = self.word(&mut pos, end)?;
        let nb = usize::try_from(nb)
            .ok()
            .filter(|&n| (n as u64).saturating_mul(f.word as u64) <= end - pos)
            .ok_or_else(|| Problem::Header(format!("a compression header with {nb} blocks")))?;
        let mut words = vec![0u8; nb * f.word];
        self.src.read_at(pos, &mut words).map_err(Problem::Io)?;
        let mut sizes = Vec::with_capacity(nb);
        let mut total = 0usize;
        for w in words.chunks_exact(f.word) {
            pos += f.word as u64;
            let c = word_value(w, f.big);
            let left = end - pos;
            let c = match usize::try_from(c) {
                Ok(c) if (c as u64) <= left => c,
                _ => {
                    return Err(Problem::Header(format!(
                        "a compressed block of {c} bytes, but only {left} remain"
                    )))
                }
            };
            total = total.saturating_add(c);
            sizes.push(c);
        }
        drop(words);
        let left = end - pos;
        if total as u64 > left {
            return Err(Problem::Truncated {
                needed: total as u64,
                len: left,
            });
        }
        let mut blocks = Vec::with_capacity(nb);
        let mut out = 0usize;
        for (k, &clen) in sizes.iter().enumerate() {
            let claim = if k + 1 == nb && last != 0 { last } else { bs };
            let plausible = (claim
                <= (clen as u64)
                    .saturating_mul(ZLIB_MAX_RATIO)
                    .saturating_add(64))
            .then(|| usize::try_from(claim).ok())
            .flatten();
            blocks.push(Block {
                off: pos,
                clen,
                claim,
                plausible,
                start: out,
            });
            out = out.saturating_add(plausible.unwrap_or(0));
            pos += clen as u64;
        }
        limit::check(
            Need {
                extra: out as u64,
                ..Need::default()
            },
            "a compressed array's blocks",
        )?;
        Ok(Payload::Zlib { blocks, total: out })
    }

    /// Refuse holding `bytes` more beside what is already held.
    fn hold(&mut self, arr: &Array, bytes: u64) -> Result<(), Fail> {
        self.held = self.held.saturating_add(bytes);
        limit::check(
            Need {
                extra: self.held,
                ..Need::default()
            },
            "the arrays read so far",
        )
        .map_err(|p| (arr.at, p))
    }

    /// Decode `dest.len()` items of `item` bytes from `p` into `dest`
    /// (`keep` false: only inflate, to find a failing block). The first
    /// failure in order, else the first bad element.
    fn decode<T: Send>(
        &self,
        arr: &Array,
        p: &Payload,
        item: usize,
        dest: &mut [T],
        keep: bool,
        put: &Put<'_, T>,
    ) -> Result<Option<usize>, Fail> {
        let item = item.max(1);
        match p {
            Payload::Raw { off, .. } => {
                let per = (self.chunk / item).max(1);
                let results: Vec<Result<Option<usize>, Fail>> = dest
                    .par_chunks_mut(per)
                    .enumerate()
                    .map(|(c, part)| {
                        let first = c * per;
                        let at = off + (first * item) as u64;
                        let mut buf = vec![0u8; part.len() * item];
                        self.src.read_at(at, &mut buf).map_err(io_at(at))?;
                        self.progress.advance(buf.len() as u64, "");
                        Ok(put(&buf, part, first))
                    })
                    .collect();
                first(results)
            }
            Payload::Zlib { blocks, .. } => self.inflate_into(arr, blocks, item, dest, keep, put),
        }
    }

    fn inflate_into<T: Send>(
        &self,
        arr: &Array,
        blocks: &[Block],
        item: usize,
        dest: &mut [T],
        keep: bool,
        put: &Put<'_, T>,
    ) -> Result<Option<usize>, Fail> {
        // Each block's whole items, as disjoint parts of `dest`.
        let mut parts: Vec<(usize, &mut [T])> = Vec::with_capacity(blocks.len());
        let mut rest: &mut [T] = if keep { dest } else { &mut [] };
        let mut cur = 0usize;
        for b in blocks {
            let s = b.start;
            let e = s.saturating_add(b.plausible.unwrap_or(0));
            let (i0, i1) = (s.div_ceil(item), e / item);
            if !keep || i1 <= i0 || i1 > cur + rest.len() || i0 < cur {
                parts.push((i0, &mut []));
                continue;
            }
            let r = std::mem::take(&mut rest);
            let (_, r) = r.split_at_mut(i0 - cur);
            let (part, r) = r.split_at_mut(i1 - i0);
            rest = r;
            cur = i1;
            parts.push((i0, part));
        }
        type Done = (Option<usize>, Vec<(usize, Vec<u8>)>);
        let results: Vec<Result<Done, Fail>> = blocks
            .par_iter()
            .zip(parts.into_par_iter())
            .enumerate()
            .map(|(k, (b, (i0, part)))| {
                let Some(size) = b.plausible else {
                    return Err((
                        arr.at,
                        Problem::Header(format!(
                            "compressed block {k} claims {} bytes from {}, more than zlib can \
                             produce",
                            b.claim, b.clen
                        )),
                    ));
                };
                let mut raw = vec![0u8; b.clen];
                self.src.read_at(b.off, &mut raw).map_err(io_at(b.off))?;
                self.progress.advance(raw.len() as u64, "");
                let mut out = vec![0u8; size];
                inflate(k, &raw, &mut out, b.claim).map_err(|p| (arr.at, p))?;
                drop(raw);
                if !keep {
                    return Ok((None, Vec::new()));
                }
                let s = b.start;
                let whole_from = (i0 * item).saturating_sub(s);
                let whole_to = whole_from + part.len() * item;
                let bad = match out.get(whole_from..whole_to) {
                    Some(w) if !part.is_empty() => put(w, part, i0),
                    _ => None,
                };
                // The bytes outside whole items, for the items across
                // block boundaries.
                let mut frags = Vec::new();
                if part.is_empty() {
                    frags.push((s, out));
                } else {
                    if let Some(h) = out.get(..whole_from).filter(|h| !h.is_empty()) {
                        frags.push((s, h.to_vec()));
                    }
                    if let Some(t) = out.get(whole_to..).filter(|t| !t.is_empty()) {
                        frags.push((s + whole_to, t.to_vec()));
                    }
                }
                Ok((bad, frags))
            })
            .collect();
        let mut bad: Option<usize> = None;
        let mut pieces: BTreeMap<usize, Vec<u8>> = BTreeMap::new();
        for r in results {
            let (b, frags) = r?;
            if let Some(i) = b {
                bad = Some(bad.map_or(i, |x| x.min(i)));
            }
            for (s, bytes) in frags {
                for (j, &byte) in bytes.iter().enumerate() {
                    let p = s + j;
                    let slot = pieces.entry(p / item).or_insert_with(|| vec![0u8; item]);
                    if let Some(x) = slot.get_mut(p % item) {
                        *x = byte;
                    }
                }
            }
        }
        if keep {
            for (i, bytes) in pieces {
                if let Some(slot) = dest.get_mut(i..i + 1) {
                    if let Some(b) = put(&bytes, slot, i) {
                        bad = Some(bad.map_or(b, |x| x.min(b)));
                    }
                }
            }
        }
        Ok(bad)
    }

    /// An appended array of floats, `per` elements an item, each item made
    /// by `make`; `want` elements expected (`what` names them).
    fn floats<T: Send + Clone + Default>(
        &mut self,
        arr: &Array,
        per: usize,
        want: Option<usize>,
        what: &str,
        make: impl Fn(&[f64]) -> T + Sync,
    ) -> Result<Vec<T>, Fail> {
        let num = element_type(arr)?;
        if arr.format != Format::Appended {
            let v = Data::inline(self.framing).floats(arr)?;
            expect_len(arr, v.len(), want, what)?;
            return Ok(v.chunks_exact(per.max(1)).map(&make).collect());
        }
        let p = self.locate(arr).map_err(|e| (arr.at, e))?;
        let size = num.size();
        let total = p.len();
        let count = total / size;
        if !total.is_multiple_of(size) || want != Some(count) {
            self.decode::<T>(arr, &p, size, &mut [], false, &|_, _, _| None)?;
            whole(arr, total, num)?;
            expect_len(arr, count, want, what)?;
        }
        let per = per.max(1);
        let n = count / per;
        self.hold(arr, (n * std::mem::size_of::<T>()) as u64)?;
        let mut dest = vec![T::default(); n];
        let big = self.framing.big;
        let put = |bytes: &[u8], part: &mut [T], _: usize| {
            let mut vals = Vec::with_capacity(per);
            for (slot, it) in part.iter_mut().zip(bytes.chunks_exact(per * size)) {
                vals.clear();
                vals.extend(it.chunks_exact(size).map(|c| float_at(c, num, big)));
                *slot = make(&vals);
            }
            None
        };
        self.decode(arr, &p, per * size, &mut dest, true, &put)?;
        Ok(dest)
    }

    /// An appended integer array, as narrow as its values allow (`u8`
    /// when `small`, else `u32`; `i64` when a value does not fit).
    fn ints(&mut self, arr: &Array, small: bool) -> Result<Column, Fail> {
        let num = element_type(arr)?;
        if arr.format != Format::Appended {
            return Data::inline(self.framing).ints(arr).map(Column::I64);
        }
        let p = self.locate(arr).map_err(|e| (arr.at, e))?;
        let size = num.size();
        let total = p.len();
        if !total.is_multiple_of(size) {
            self.decode::<u8>(arr, &p, size, &mut [], false, &|_, _, _| None)?;
            whole(arr, total, num)?;
        }
        let count = total / size;
        let got = if small {
            self.narrow::<u8>(arr, &p, num, count)?.map(Column::U8)
        } else {
            self.narrow::<u32>(arr, &p, num, count)?.map(Column::U32)
        };
        if let Ok(c) = got {
            return Ok(c);
        }
        // A value that does not fit (or is bad): read again as `i64`, as
        // the whole-file reader holds it.
        match self.narrow::<i64>(arr, &p, num, count)? {
            Ok(v) => Ok(Column::I64(v)),
            Err(i) => Err((
                arr.at,
                Problem::Value(format!(
                    "DataArray {:?}: value {i} is not an integer in range",
                    arr.name.as_deref().unwrap_or("")
                )),
            )),
        }
    }

    /// `count` integers of `p` as `T`; `Err(index)` of the first that is
    /// not an integer or does not fit `T`.
    fn narrow<T: Send + Default + Clone + TryFrom<i64>>(
        &mut self,
        arr: &Array,
        p: &Payload,
        num: Num,
        count: usize,
    ) -> Result<Result<Vec<T>, usize>, Fail> {
        let size = num.size();
        let big = self.framing.big;
        self.hold(arr, (count * std::mem::size_of::<T>()) as u64)?;
        let mut dest = vec![T::default(); count];
        let put = |bytes: &[u8], part: &mut [T], first: usize| {
            ints_into(bytes, num, big, part, |v| T::try_from(v).ok())
                .err()
                .map(|i| first + i)
        };
        let bad = self.decode(arr, p, size, &mut dest, true, &put)?;
        Ok(match bad {
            None => Ok(dest),
            Some(i) => Err(i),
        })
    }
}

impl PieceReader for Reader<'_> {
    fn positions(&mut self, arr: &Array, n3: Option<usize>) -> Result<Vec<Vec3>, Fail> {
        self.floats(arr, 3, n3, "Points", |p| {
            Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
        })
    }

    fn cells(&mut self, piece: &Piece) -> Result<CellSplit, Fail> {
        let mut need = |a: &Option<Array>, what: &str, small: bool| -> Result<Column, Fail> {
            let arr = a
                .as_ref()
                .ok_or_else(|| syntax(piece.at, format!("Cells has no {what} DataArray")))?;
            self.ints(arr, small)
        };
        let conn = need(&piece.conn, "connectivity", false)?;
        let offs = need(&piece.offsets, "offsets", false)?;
        let types = need(&piece.types, "types", true)?;
        for (a, v, what) in [
            (&piece.offsets, &offs, "offsets"),
            (&piece.types, &types, "types"),
        ] {
            if let Some(arr) = a {
                expect_len(arr, v.count(), Some(piece.ncells), what)?;
            }
        }
        if let Column::I64(v) = &offs {
            if let Some((i, &o)) = v.iter().enumerate().find(|(_, &o)| o < 0) {
                return Err((
                    piece.at,
                    Problem::Value(format!("offsets: entry {i} is negative ({o})")),
                ));
            }
        }
        split_cells(piece.npoints, &types, &Ends(&offs), &conn).map_err(|p| (piece.at, p))
    }

    fn field(
        &mut self,
        arr: &Array,
        name: String,
        want: Option<usize>,
        what: &str,
    ) -> Result<Field, Fail> {
        let ncomp = arr.ncomp;
        let v = self.floats(arr, ncomp.max(1), want, what, tuple_value(ncomp))?;
        Ok(Field::new(name, v))
    }
}

/// A header word's value from its bytes.
fn word_value(b: &[u8], big: bool) -> u64 {
    let mut a = [0u8; 8];
    let n = b.len().min(8);
    a[..n].copy_from_slice(&b[..n]);
    if big {
        a[..n].reverse();
    }
    u64::from_le_bytes(a)
}
