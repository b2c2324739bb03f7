//! The content key of a pyramid: a hash of the source (positions, cells,
//! every field, the active field), the options and the cache format
//! version. A cached pyramid is trusted only when its key is the source's,
//! so every input that changes a level is fed, in a fixed order and as bit
//! patterns (no float formatting, no `Hash` whose output could change
//! between Rust versions).

use super::{cache, Fnv, LodOptions};
use crate::mesh::Mesh;

/// The cache key of `mesh` (positions, cells, every field, the active
/// field) with `opts` and the cache format version.
pub fn content_key(mesh: &Mesh, opts: &LodOptions) -> u64 {
    let mut h = Fnv::default();
    h.u32(cache::VERSION);
    h.u64(mesh.vertex_count() as u64);
    for p in mesh.positions() {
        for c in p.to_array() {
            h.u32(c.to_bits());
        }
    }
    h.u64(mesh.tet_count() as u64);
    for t in mesh.tets() {
        for v in t {
            h.u32(v.0);
        }
    }
    for f in mesh.fields() {
        h.u64(f.name.len() as u64);
        h.bytes(f.name.as_bytes());
        for v in &f.values {
            h.u32(v.to_bits());
        }
    }
    let active = mesh.active_field().map_or("", |f| f.name.as_str());
    h.u64(active.len() as u64);
    h.bytes(active.as_bytes());
    h.u64(opts.levels.len() as u64);
    for l in &opts.levels {
        h.u64(l.to_bits());
    }
    h.u32(opts.simplify_boundary as u32);
    h.u64(opts.ghost_offset.to_bits());
    h.finish()
}
