//! The pyramid's cache file: versioned, keyed, checksummed, little-endian.
//!
//! ## Layout
//! ```text
//! magic    8 bytes  "TETCLOD\0"
//! version  u32      VERSION
//! key      u64      content_key(source, options)
//! field    str      active field (u32 length + UTF-8)
//! options  u32 n, n x f64 levels, u8 simplify_boundary, f64 ghost_offset
//! base     stats    level 0's figures
//! levels   u32 n, then per level: stats, u32 nv, nv x 3 f32, u32 nt,
//!          nt x 4 u32, u32 nfields, per field (str name, nv x f32)
//! checksum u64      FNV-1a of every byte before it
//! ```
//!
//! ## Why
//! - The checksum covers everything, so a flipped byte or a truncated file is
//!   detected before any of it is trusted; the caller rebuilds.
//! - Counts are checked against the bytes left before anything is reserved,
//!   as the mesh readers do, and each level goes through [`Mesh::new`] again,
//!   so a file that passes the checksum but was written by a buggy build
//!   still cannot produce an invalid mesh.
//! - Level 0 (the source) is not stored: the key is computed from it, so it
//!   must be at hand anyway.
//! - Encoding is deterministic, so decode-then-encode reproduces the file bit
//!   for bit.

use super::{Fnv, Level, LevelStats, LodOptions, Pyramid, Summary};
use crate::mesh::{Field, Mesh, MeshError, MeshParts};
use crate::VertId;

/// The format version; bump on any change of layout or of the build's
/// semantics (it is part of the content key too).
pub const VERSION: u32 = 1;
const MAGIC: &[u8; 8] = b"TETCLOD\0";

/// Why a cache file was rejected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CacheError {
    /// Not a tetcast level-of-detail file.
    #[error("not a tetcast level-of-detail file")]
    Magic,
    /// Written by another format version.
    #[error("format version {0}, expected {VERSION}")]
    Version(u32),
    /// The checksum does not match: corrupt or truncated.
    #[error("checksum mismatch (corrupt or truncated file)")]
    Checksum,
    /// The file ends early.
    #[error("truncated at byte {0}")]
    Truncated(usize),
    /// A value that cannot be right.
    #[error("malformed: {0}")]
    Malformed(String),
    /// A stored level is not a valid mesh.
    #[error("stored level {level} is invalid: {error}")]
    Mesh {
        /// The level (1-based).
        level: usize,
        /// What [`Mesh::new`] said.
        error: MeshError,
    },
}

/// Encode a pyramid.
pub fn encode(p: &Pyramid) -> Vec<u8> {
    let mut w = encode_head(&p.summary());
    for l in &p.levels {
        w.extend_from_slice(&encode_level(&l.stats, &l.mesh));
    }
    seal(&mut w);
    w
}

/// The file's bytes before its levels: everything of `s` but the levels'
/// stats, and the level count.
pub fn encode_head(s: &Summary) -> Vec<u8> {
    let mut w = Vec::new();
    w.extend_from_slice(MAGIC);
    put_u32(&mut w, VERSION);
    put_u64(&mut w, s.key);
    put_str(&mut w, &s.field);
    put_u32(&mut w, s.options.levels.len() as u32);
    for &l in &s.options.levels {
        put_f64(&mut w, l);
    }
    w.push(s.options.simplify_boundary as u8);
    put_f64(&mut w, s.options.ghost_offset);
    put_stats(&mut w, &s.base);
    put_u32(&mut w, s.levels.len() as u32);
    w
}

/// One level's bytes: its stats, then its mesh's points, cells and fields.
/// A level encoded as soon as it is built lets its mesh go (the file's
/// bytes are far smaller than the mesh with its topology).
pub fn encode_level(stats: &LevelStats, m: &Mesh) -> Vec<u8> {
    let nv = m.vertex_count();
    let mut w =
        Vec::with_capacity(200 + 12 * nv + 16 * m.tet_count() + m.fields().len() * (4 * nv + 64));
    put_stats(&mut w, stats);
    put_u32(&mut w, nv as u32);
    for q in m.positions() {
        for c in q.to_array() {
            w.extend_from_slice(&c.to_le_bytes());
        }
    }
    put_u32(&mut w, m.tet_count() as u32);
    for t in m.tets() {
        for v in t {
            put_u32(&mut w, v.0);
        }
    }
    put_u32(&mut w, m.fields().len() as u32);
    for f in m.fields() {
        put_str(&mut w, &f.name);
        for v in &f.values {
            w.extend_from_slice(&v.to_le_bytes());
        }
    }
    w
}

/// Append the checksum of every byte of `w`: the file is complete.
pub fn seal(w: &mut Vec<u8>) {
    let mut h = Fnv::default();
    h.bytes(w);
    put_u64(w, h.finish());
}

/// Read only the key of a cache file (after checking magic and version),
/// without the checksum: to decide quickly whether a file is the one wanted.
pub fn peek_key(bytes: &[u8]) -> Result<u64, CacheError> {
    let mut r = Reader { b: bytes, at: 0 };
    if r.take(8)? != MAGIC {
        return Err(CacheError::Magic);
    }
    let v = r.u32()?;
    if v != VERSION {
        return Err(CacheError::Version(v));
    }
    r.u64()
}

/// Decode a cache file, verifying its checksum and every level.
pub fn decode(bytes: &[u8]) -> Result<Pyramid, CacheError> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(CacheError::Magic);
    }
    if bytes.len() < 8 + 4 + 8 + 8 {
        return Err(CacheError::Truncated(bytes.len()));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    let mut h = Fnv::default();
    h.bytes(body);
    let mut s = [0u8; 8];
    s.copy_from_slice(sum);
    if h.finish() != u64::from_le_bytes(s) {
        // A different version may have a different checksum rule: say so.
        let v = u32::from_le_bytes([body[8], body[9], body[10], body[11]]);
        if v != VERSION {
            return Err(CacheError::Version(v));
        }
        return Err(CacheError::Checksum);
    }
    let mut r = Reader { b: body, at: 8 };
    let v = r.u32()?;
    if v != VERSION {
        return Err(CacheError::Version(v));
    }
    let key = r.u64()?;
    let field = r.str()?;
    let nl = r.count(8)?;
    let mut levels_opt = Vec::with_capacity(nl);
    for _ in 0..nl {
        levels_opt.push(r.f64()?);
    }
    let simplify_boundary = match r.take(1)?[0] {
        0 => false,
        1 => true,
        x => return Err(CacheError::Malformed(format!("flag {x}"))),
    };
    let ghost_offset = r.f64()?;
    let base = r.stats()?;
    let n = r.count(1)?;
    let mut levels = Vec::with_capacity(n);
    for li in 0..n {
        let stats = r.stats()?;
        let nv = r.count(12)?;
        let mut positions = Vec::with_capacity(nv);
        for _ in 0..nv {
            positions.push(glam::Vec3::new(r.f32()?, r.f32()?, r.f32()?));
        }
        let nt = r.count(16)?;
        let mut tets = Vec::with_capacity(nt);
        for _ in 0..nt {
            tets.push([
                VertId(r.u32()?),
                VertId(r.u32()?),
                VertId(r.u32()?),
                VertId(r.u32()?),
            ]);
        }
        let nf = r.count(4)?;
        let mut fields = Vec::with_capacity(nf);
        for _ in 0..nf {
            let name = r.str()?;
            let need = nv
                .checked_mul(4)
                .ok_or_else(|| CacheError::Malformed("field too large".into()))?;
            if r.b.len() - r.at < need {
                return Err(CacheError::Truncated(r.at));
            }
            let mut values = Vec::with_capacity(nv);
            for _ in 0..nv {
                values.push(r.f32()?);
            }
            fields.push(Field::new(name, values));
        }
        let mut mesh = Mesh::new(MeshParts {
            positions,
            tets,
            fields,
            warnings: Vec::new(),
        })
        .map_err(|error| CacheError::Mesh {
            level: li + 1,
            error,
        })?;
        if !mesh.select_field(&field) {
            return Err(CacheError::Malformed(format!(
                "level {} has no field {field:?}",
                li + 1
            )));
        }
        levels.push(Level { stats, mesh });
    }
    if r.at != body.len() {
        return Err(CacheError::Malformed(format!(
            "{} trailing bytes",
            body.len() - r.at
        )));
    }
    Ok(Pyramid {
        key,
        options: LodOptions {
            levels: levels_opt,
            simplify_boundary,
            ghost_offset,
        },
        field,
        base,
        levels,
    })
}

fn put_u32(w: &mut Vec<u8>, x: u32) {
    w.extend_from_slice(&x.to_le_bytes());
}
fn put_u64(w: &mut Vec<u8>, x: u64) {
    w.extend_from_slice(&x.to_le_bytes());
}
fn put_f64(w: &mut Vec<u8>, x: f64) {
    w.extend_from_slice(&x.to_le_bytes());
}
fn put_str(w: &mut Vec<u8>, s: &str) {
    put_u32(w, s.len() as u32);
    w.extend_from_slice(s.as_bytes());
}

fn put_stats(w: &mut Vec<u8>, s: &LevelStats) {
    put_f64(w, s.percent);
    for x in [
        s.vertices,
        s.tets,
        s.faces,
        s.boundary_faces,
        s.interior_source,
        s.interior_target,
        s.interior_reached,
        s.search_iterations,
        s.boundary_vertices,
        s.concave,
        s.ghosts,
        s.ghosts_moved,
        s.ghosts_dropped,
        s.removed_ghost_tets,
        s.removed_hole_tets,
        s.unused_vertices,
    ] {
        put_u64(w, x as u64);
    }
    w.push(s.within_tolerance as u8);
    for x in [s.radius, s.volume, s.coverage, s.build_seconds] {
        put_f64(w, x);
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], CacheError> {
        if self.b.len() - self.at < n {
            return Err(CacheError::Truncated(self.at));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, CacheError> {
        let s = self.take(4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u64(&mut self) -> Result<u64, CacheError> {
        let s = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(u64::from_le_bytes(a))
    }
    fn f32(&mut self) -> Result<f32, CacheError> {
        Ok(f32::from_bits(self.u32()?))
    }
    fn f64(&mut self) -> Result<f64, CacheError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn usize(&mut self) -> Result<usize, CacheError> {
        usize::try_from(self.u64()?).map_err(|_| CacheError::Malformed("count overflow".into()))
    }
    /// A `u32` count of items of at least `size` bytes each, checked
    /// against the bytes left.
    fn count(&mut self, size: usize) -> Result<usize, CacheError> {
        let n = self.u32()? as usize;
        if n.saturating_mul(size) > self.b.len() - self.at {
            return Err(CacheError::Malformed(format!(
                "count {n} at byte {} exceeds the file",
                self.at - 4
            )));
        }
        Ok(n)
    }
    fn str(&mut self) -> Result<String, CacheError> {
        let n = self.count(1)?;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| CacheError::Malformed("string is not UTF-8".into()))
    }
    fn stats(&mut self) -> Result<LevelStats, CacheError> {
        let percent = self.f64()?;
        let mut u = [0usize; 16];
        for x in u.iter_mut() {
            *x = self.usize()?;
        }
        let within_tolerance = match self.take(1)?[0] {
            0 => false,
            1 => true,
            x => return Err(CacheError::Malformed(format!("flag {x}"))),
        };
        Ok(LevelStats {
            percent,
            vertices: u[0],
            tets: u[1],
            faces: u[2],
            boundary_faces: u[3],
            interior_source: u[4],
            interior_target: u[5],
            interior_reached: u[6],
            search_iterations: u[7],
            boundary_vertices: u[8],
            concave: u[9],
            ghosts: u[10],
            ghosts_moved: u[11],
            ghosts_dropped: u[12],
            removed_ghost_tets: u[13],
            removed_hole_tets: u[14],
            unused_vertices: u[15],
            within_tolerance,
            radius: self.f64()?,
            volume: self.f64()?,
            coverage: self.f64()?,
            build_seconds: self.f64()?,
        })
    }
}
