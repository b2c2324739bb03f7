//! The encoded data of binary `DataArray`s: base64 decoded in 4-character
//! groups, the header words that frame each array, and zlib blocks.
//!
//! VTK encodes compressed data in several padded base64 pieces (the
//! compression header, then the blocks), so the decoder works group by
//! group and never assumes one stream. Every size a header claims is checked
//! against what the source can still produce before anything is allocated,
//! and a compressed block may not claim more than zlib could inflate from
//! its compressed size.

use crate::io::error::Problem;
use crate::io::limit;
use rayon::prelude::*;
use std::borrow::Cow;
use std::io::Read;

/// The most bytes zlib can inflate from one compressed byte (its maximum
/// ratio is about 1032:1), used to bound what a header may claim.
pub(super) const ZLIB_MAX_RATIO: u64 = 1032;

/// How binary data is framed.
#[derive(Clone, Copy, Debug)]
pub(super) struct Framing {
    /// Big-endian header words and elements.
    pub(super) big: bool,
    /// Bytes per header word (4 for `UInt32`, 8 for `UInt64`).
    pub(super) word: usize,
    /// Whether each array is zlib-compressed in blocks.
    pub(super) zlib: bool,
}

/// A base64 decoder working in 4-character groups, skipping whitespace.
pub(super) struct B64<'a> {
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
    pub(super) fn new(text: &'a [u8]) -> Self {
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

/// Where an array's binary bytes come from: raw appended bytes, or base64
/// text (inline or appended).
pub(super) enum Src<'a> {
    /// Raw bytes (`<AppendedData encoding="raw">`).
    Raw(&'a [u8]),
    /// Base64 text.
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
pub(super) fn payload<'a>(src: &mut Src<'a>, f: Framing) -> Result<Cow<'a, [u8]>, Problem> {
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
    // The compressed blocks, in order; a block that cannot be read ends
    // the list with its error, after the blocks before it.
    let mut raws = Vec::with_capacity(nb);
    let mut read_err = None;
    for &c in &sizes {
        match src.read(c) {
            Ok(r) => raws.push(r),
            Err(e) => {
                read_err = Some(e);
                break;
            }
        }
    }
    // What each block claims, or nothing for a claim zlib cannot meet (that
    // block fails below, so the output never holds more than zlib could
    // produce from the compressed bytes present).
    let claims: Vec<u64> = raws
        .iter()
        .enumerate()
        .map(|(k, _)| if k + 1 == nb && last != 0 { last } else { bs })
        .collect();
    let plausible = |k: usize, c: usize| -> Option<usize> {
        let e = *claims.get(k)?;
        (e <= (c as u64).saturating_mul(ZLIB_MAX_RATIO).saturating_add(64))
            .then(|| usize::try_from(e).ok())
            .flatten()
    };
    let total: usize = raws
        .iter()
        .enumerate()
        .map(|(k, r)| plausible(k, r.len()).unwrap_or(0))
        .fold(0usize, usize::saturating_add);
    limit::check(
        limit::Need {
            extra: total as u64,
            ..limit::Need::default()
        },
        "a compressed array's blocks",
    )?;
    let mut out = vec![0u8; total];
    let mut parts = Vec::with_capacity(raws.len());
    let mut rest: &mut [u8] = &mut out;
    for (k, r) in raws.iter().enumerate() {
        let (part, tail) = rest.split_at_mut(plausible(k, r.len()).unwrap_or(0).min(rest.len()));
        parts.push(part);
        rest = tail;
    }
    // Blocks are independent zlib streams: inflated in parallel, each into
    // its own part of the output; the first failure in block order is the
    // error, as a sequential read would find it.
    let results: Vec<Result<(), Problem>> = raws
        .par_iter()
        .zip(parts.into_par_iter())
        .enumerate()
        .map(|(k, (raw, dst))| {
            let expect = claims.get(k).copied().unwrap_or(0);
            if plausible(k, raw.len()).is_none() {
                return Err(Problem::Header(format!(
                    "compressed block {k} claims {expect} bytes from {}, more than zlib can produce",
                    raw.len()
                )));
            }
            inflate(k, raw, dst, expect)
        })
        .collect();
    results.into_iter().collect::<Result<(), Problem>>()?;
    if let Some(e) = read_err {
        return Err(e);
    }
    Ok(Cow::Owned(out))
}

/// Inflate one zlib block into `dst`, which must come out exactly full.
pub(super) fn inflate(k: usize, raw: &[u8], dst: &mut [u8], expect: u64) -> Result<(), Problem> {
    let mut d = flate2::read::ZlibDecoder::new(raw);
    let fail = |e: std::io::Error| Problem::Value(format!("compressed block {k}: {e}"));
    let mut got = 0usize;
    while let Some(free) = dst.get_mut(got..).filter(|f| !f.is_empty()) {
        match d.read(free) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(fail(e)),
        }
    }
    if got == dst.len() {
        // One byte more means the block inflates beyond its claim.
        let mut one = [0u8; 1];
        loop {
            match d.read(&mut one) {
                Ok(0) => break,
                Ok(_) => {
                    got += 1;
                    break;
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(fail(e)),
            }
        }
    }
    if got as u64 != expect {
        return Err(Problem::Value(format!(
            "compressed block {k} inflates to {got} bytes, its header says {expect}"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
