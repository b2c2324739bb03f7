//! PLOT3D whole-grid binary reader: XYZ (with or without iblank) and Q.
//!
//! # Variants handled
//! - Single grid, no Fortran record markers, 32-bit values: three `int32`
//!   dimensions, then `float32` `x[]`, `y[]`, `z[]` (i fastest), optionally
//!   followed by `int32` `iblank[]`.
//! - Either byte order. The file carries no flag, so the order is found from
//!   the header against the file size: the dimensions are read both ways and
//!   the reading for which `12 + 12 n` (no iblank) or `12 + 16 n` (iblank)
//!   bytes fit the file wins, exact sizes first. Trailing bytes past the
//!   declared arrays are allowed with a warning. When the file is long enough
//!   for iblank but not exactly, iblank is assumed only if those words all
//!   look like iblank values (small integers).
//! - Q files: the same dimensions (they must match the grid), four `float32`
//!   (Mach, alpha, Reynolds number, time), then five `float32` arrays:
//!   density, x/y/z momentum and energy. Their byte order is detected
//!   independently.
//!
//! Not handled: multi-grid files, Fortran-record files, 64-bit values, 2-D
//! grids, function files.
//!
//! # Fields
//! From Q: `density`, `momentum_magnitude`, `energy`, `velocity_magnitude`
//! (|momentum| / density) and `pressure` ((gamma - 1)(energy - |momentum|^2 /
//! (2 density)), gamma = 1.4), in that order, so `density` is the default.
//! Where the density is zero the velocity and the kinetic term are taken as
//! 0, with a warning. A non-finite value in a Q array is an error. From the
//! XYZ file: `iblank` (as `f32`) when present. Without a Q file the mesh has
//! no fields other than `iblank`.
//!
//! # Tetrahedra
//! The grid is split with [`structured::split`], the split pinned by the
//! image model.

use super::error::{At, Fail, Problem, ReadError};
use super::file::{size_of, Input, Loading};
use super::limit::{self, Need};
use super::source::Source;
use crate::mesh::{Field, Mesh, MeshParts};
use crate::progress::{Progress, Silent};
use crate::structured;
use glam::Vec3;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The ratio of specific heats used for `pressure`.
pub const GAMMA: f32 = 1.4;

/// A parsed XYZ file.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Points along i, j, k.
    pub dims: [usize; 3],
    /// Whether the file was big-endian.
    pub big_endian: bool,
    /// Whether it had an iblank array.
    pub iblank: bool,
    /// Positions, tetrahedra, the `iblank` field (if any), warnings.
    pub parts: MeshParts,
}

/// A parsed Q file.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Free-stream Mach number.
    pub mach: f32,
    /// Angle of attack.
    pub alpha: f32,
    /// Reynolds number.
    pub reynolds: f32,
    /// Time.
    pub time: f32,
    /// The derived fields, `density` first.
    pub fields: Vec<Field>,
    /// Warnings (trailing bytes, zero density).
    pub warnings: Vec<String>,
}

fn err(path: &Path, at: At, problem: Problem) -> ReadError {
    ReadError::new(path, at, problem)
}

/// The three header integers in one byte order.
fn dims_raw(bytes: &[u8], big: bool) -> Option<[i32; 3]> {
    let w = |i: usize| -> Option<i32> {
        let b: [u8; 4] = bytes.get(i * 4..i * 4 + 4)?.try_into().ok()?;
        Some(if big {
            i32::from_be_bytes(b)
        } else {
            i32::from_le_bytes(b)
        })
    };
    Some([w(0)?, w(1)?, w(2)?])
}

/// Dimensions and point count, if they make a grid tetcast can hold: each at
/// least 2, and the point and tetrahedron counts fit `u32` ids.
fn valid_dims(d: [i32; 3]) -> Option<([usize; 3], usize)> {
    let mut dims = [0usize; 3];
    for (o, &v) in dims.iter_mut().zip(&d) {
        *o = usize::try_from(v).ok().filter(|&v| v >= 2)?;
    }
    let n = (dims[0] as u64)
        .checked_mul(dims[1] as u64)?
        .checked_mul(dims[2] as u64)?;
    let cells = ((dims[0] - 1) as u64)
        .checked_mul((dims[1] - 1) as u64)?
        .checked_mul((dims[2] - 1) as u64)?;
    if n >= u32::MAX as u64 || cells.checked_mul(5)? >= u32::MAX as u64 {
        return None;
    }
    Some((dims, usize::try_from(n).ok()?))
}

fn word(bytes: &[u8], off: usize, big: bool) -> Option<[u8; 4]> {
    let mut b: [u8; 4] = bytes.get(off..off.checked_add(4)?)?.try_into().ok()?;
    if big {
        b.reverse();
    }
    Some(b)
}

/// Values decoded per parallel task (a 256 KiB read).
const CHUNK: usize = 1 << 16;

/// Why [`decode`] stopped.
enum Bad {
    /// The input could not be read.
    Io(std::io::Error),
    /// Element `index` holds `word` (as little-endian bytes), which `put`
    /// refused.
    Value { index: usize, word: [u8; 4] },
}

/// Where an array of 32-bit words is: its input, first byte and byte order.
#[derive(Clone, Copy)]
struct At32<'s> {
    src: &'s Source<'s>,
    off: u64,
    big: bool,
}

/// Decode `out.len()` 32-bit words of `arr` into `out`, in parallel
/// chunks that each read their own bytes: `put` stores one word (given as
/// little-endian bytes) or refuses it. The first refusal in file order is
/// the error, whatever the thread count; each chunk's bytes are reported to
/// `progress`.
fn decode<T: Send>(
    arr: At32<'_>,
    out: &mut [T],
    progress: &dyn Progress,
    put: impl Fn(&mut T, [u8; 4]) -> bool + Sync,
) -> Result<(), Bad> {
    let At32 { src, off, big } = arr;
    let results: Vec<Result<(), Bad>> = out
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, part)| {
            let start = c * CHUNK;
            let mut buf = vec![0u8; 4 * part.len()];
            src.read_at(off + 4 * start as u64, &mut buf)
                .map_err(Bad::Io)?;
            for (i, (slot, w)) in part.iter_mut().zip(buf.chunks_exact(4)).enumerate() {
                let mut word = [w[0], w[1], w[2], w[3]];
                if big {
                    word.reverse();
                }
                if !put(slot, word) {
                    return Err(Bad::Value {
                        index: start + i,
                        word,
                    });
                }
            }
            progress.advance(buf.len() as u64, "");
            Ok(())
        })
        .collect();
    results.into_iter().collect()
}

/// [`decode`] of `n` finite `f32` values of the array `what` from `off`;
/// a non-finite value is an error naming its point and byte offset.
fn floats<T: Send>(
    path: &Path,
    arr: At32<'_>,
    out: &mut [T],
    what: &str,
    progress: &dyn Progress,
    put: impl Fn(&mut T, f32) + Sync,
) -> Result<(), ReadError> {
    let put = |slot: &mut T, w: [u8; 4]| {
        let v = f32::from_le_bytes(w);
        let ok = v.is_finite();
        if ok {
            put(slot, v);
        }
        ok
    };
    let off = arr.off;
    decode(arr, out, progress, put).map_err(|b| match b {
        Bad::Io(e) => err(path, At::File, Problem::Io(e)),
        Bad::Value { index, word } => err(
            path,
            At::Byte(off + 4 * index as u64),
            Problem::Value(format!(
                "{what} of point {index} is {}",
                f32::from_le_bytes(word)
            )),
        ),
    })
}

/// How the XYZ file is laid out.
struct Layout {
    big: bool,
    dims: [usize; 3],
    n: usize,
    iblank: bool,
    trailing: u64,
}

/// Do the `n` words after the coordinates look like iblank values?
fn looks_like_iblank(src: &Source<'_>, n: usize, big: bool) -> bool {
    let mut flags = vec![(); n];
    let small = |_: &mut (), w: [u8; 4]| (-1000..=1000).contains(&i32::from_le_bytes(w));
    let arr = At32 {
        src,
        off: 12 + 12 * n as u64,
        big,
    };
    decode(arr, &mut flags, &Silent, small).is_ok()
}

/// The error for header words that are a grid in neither byte order.
fn not_a_grid(bytes: &[u8]) -> Fail {
    let shown: Vec<String> = [true, false]
        .iter()
        .filter_map(|&big| dims_raw(bytes, big).map(|d| (big, d)))
        .map(|(big, d)| {
            format!(
                "{} x {} x {} ({})",
                d[0],
                d[1],
                d[2],
                if big { "big-endian" } else { "little-endian" }
            )
        })
        .collect();
    (
        At::Byte(0),
        Problem::Header(format!(
            "dimensions {} are not a grid tetcast can hold (at least 2 points per side, fewer than 2^32 points and tetrahedra)",
            shown.join(" or ")
        )),
    )
}

/// Judge the first bytes of an XYZ file: its dimensions, in either byte
/// order (a file too short for them is left to the parser to report).
pub(crate) fn head(bytes: &[u8]) -> Result<(), Fail> {
    let valid = [true, false]
        .iter()
        .any(|&big| dims_raw(bytes, big).and_then(valid_dims).is_some());
    if bytes.len() >= 12 && !valid {
        return Err(not_a_grid(bytes));
    }
    Ok(())
}

fn layout(path: &Path, src: &Source<'_>) -> Result<Layout, ReadError> {
    let len = src.len();
    if len < 12 {
        return Err(err(path, At::File, Problem::Truncated { needed: 12, len }));
    }
    let mut bytes = [0u8; 12];
    src.read_at(0, &mut bytes)
        .map_err(|e| err(path, At::File, Problem::Io(e)))?;
    let bytes = &bytes[..];
    let mut candidates = Vec::new();
    for big in [true, false] {
        let Some(raw) = dims_raw(bytes, big) else {
            continue;
        };
        let Some((dims, n)) = valid_dims(raw) else {
            continue;
        };
        // n < 2^32, so these fit a u64 and (since they are at most len when
        // used) a usize.
        let plain = 12 + 12 * n as u64;
        let ib = 12 + 16 * n as u64;
        candidates.push((big, dims, n, plain, ib));
    }
    let len64 = len;
    let make = |&(big, dims, n, plain, ib): &(bool, [usize; 3], usize, u64, u64)| -> Layout {
        let iblank = len64 == ib || (len64 > ib && looks_like_iblank(src, n, big));
        let used = if iblank { ib } else { plain };
        Layout {
            big,
            dims,
            n,
            iblank,
            trailing: len64 - used,
        }
    };
    if let Some(c) = candidates.iter().find(|c| len64 == c.3 || len64 == c.4) {
        return Ok(make(c));
    }
    if let Some(c) = candidates
        .iter()
        .filter(|c| len64 > c.3)
        .min_by_key(|c| len64 - c.3)
    {
        return Ok(make(c));
    }
    if let Some(c) = candidates.iter().min_by_key(|c| c.3) {
        return Err(err(
            path,
            At::File,
            Problem::Truncated {
                needed: c.3,
                len: len64,
            },
        ));
    }
    let (at, problem) = not_a_grid(bytes);
    Err(err(path, at, problem))
}

/// Parse an XYZ file held in memory: positions, tetrahedra, `iblank`.
pub fn parse_grid(path: &Path, bytes: &[u8]) -> Result<Grid, ReadError> {
    let src = Source::Mem(bytes);
    let l = layout(path, &src)?;
    read_grid(path, &src, &l, &Silent)
}

/// Read the grid `l` describes: each coordinate array decoded in parallel
/// straight into the positions, `iblank` into its field, and the split.
fn read_grid(
    path: &Path,
    src: &Source<'_>,
    l: &Layout,
    progress: &dyn Progress,
) -> Result<Grid, ReadError> {
    let n = l.n;
    // Set in parallel (and so faulted in by the threads that decode), not
    // by one serial fill.
    let mut positions: Vec<Vec3> = (0..n).into_par_iter().map(|_| Vec3::ZERO).collect();
    let array = |k: u64| At32 {
        src,
        off: 12 + 4 * k * n as u64,
        big: l.big,
    };
    floats(path, array(0), &mut positions, "x", progress, |p, v| {
        p.x = v
    })?;
    floats(path, array(1), &mut positions, "y", progress, |p, v| {
        p.y = v
    })?;
    floats(path, array(2), &mut positions, "z", progress, |p, v| {
        p.z = v
    })?;
    let mut fields = Vec::new();
    let mut warnings = Vec::new();
    if l.iblank {
        let mut values = vec![0f32; n];
        let put = |v: &mut f32, w: [u8; 4]| {
            *v = i32::from_le_bytes(w) as f32;
            true
        };
        decode(array(3), &mut values, progress, put).map_err(|b| {
            let e = match b {
                Bad::Io(e) => e,
                Bad::Value { .. } => std::io::ErrorKind::InvalidData.into(),
            };
            err(path, At::File, Problem::Io(e))
        })?;
        fields.push(Field::new("iblank", values));
    }
    if l.trailing > 0 {
        warnings.push(format!(
            "ignored {} trailing bytes after the grid arrays",
            l.trailing
        ));
    }
    Ok(Grid {
        dims: l.dims,
        big_endian: l.big,
        iblank: l.iblank,
        parts: MeshParts {
            positions,
            tets: structured::split(l.dims),
            fields,
            warnings,
        },
    })
}

/// Parse an XYZ file held in memory (geometry and `iblank` only).
pub fn parse(path: &Path, bytes: &[u8]) -> Result<MeshParts, ReadError> {
    parse_grid(path, bytes).map(|g| g.parts)
}

/// The byte order of a Q file whose header matches the grid's `dims`.
fn q_order(bytes: &[u8], dims: [usize; 3]) -> Result<bool, Fail> {
    let want = dims.map(|d| i32::try_from(d).unwrap_or(-1));
    match (dims_raw(bytes, true), dims_raw(bytes, false)) {
        (Some(b), _) if b == want => Ok(true),
        (_, Some(l)) if l == want => Ok(false),
        (b, _) => {
            let b = b.unwrap_or_default();
            Err((
                At::Byte(0),
                Problem::Header(format!(
                    "Q dimensions {} x {} x {} do not match the grid's {} x {} x {} in either byte order",
                    b[0], b[1], b[2], dims[0], dims[1], dims[2]
                )),
            ))
        }
    }
}

/// Parse a Q file held in memory for a grid of `dims` points.
pub fn parse_q(path: &Path, bytes: &[u8], dims: [usize; 3]) -> Result<Solution, ReadError> {
    read_q(path, &Source::Mem(bytes), dims, &Silent)
}

/// Read a Q file for a grid of `dims` points: density and energy decoded
/// in parallel straight into their fields, the momentum's squared
/// magnitude accumulated component by component (`x² + y² + z²`, in that
/// order), then the derived fields in parallel.
fn read_q(
    path: &Path,
    src: &Source<'_>,
    dims: [usize; 3],
    progress: &dyn Progress,
) -> Result<Solution, ReadError> {
    let len = src.len();
    if len < 28 {
        return Err(err(path, At::File, Problem::Truncated { needed: 28, len }));
    }
    let mut head = [0u8; 28];
    src.read_at(0, &mut head)
        .map_err(|e| err(path, At::File, Problem::Io(e)))?;
    let big = q_order(&head, dims).map_err(|(at, p)| err(path, at, p))?;
    let n = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
    let needed = 28u64.saturating_add((n as u64).saturating_mul(20));
    if len < needed {
        return Err(err(path, At::File, Problem::Truncated { needed, len }));
    }
    let scalar = |i: usize| {
        word(&head, 12 + 4 * i, big)
            .map(f32::from_le_bytes)
            .unwrap_or(0.0)
    };
    let (mach, alpha, reynolds, time) = (scalar(0), scalar(1), scalar(2), scalar(3));
    let array = |k: u64| At32 {
        src,
        off: 28 + 4 * k * n as u64,
        big,
    };
    let mut rho = vec![0f32; n];
    floats(path, array(0), &mut rho, "density", progress, |r, v| *r = v)?;
    let mut mom = vec![0f32; n];
    floats(path, array(1), &mut mom, "x momentum", progress, |m, v| {
        *m = v * v
    })?;
    floats(path, array(2), &mut mom, "y momentum", progress, |m, v| {
        *m += v * v
    })?;
    floats(path, array(3), &mut mom, "z momentum", progress, |m, v| {
        *m += v * v
    })?;
    let mut energy = vec![0f32; n];
    floats(path, array(4), &mut energy, "energy", progress, |e, v| {
        *e = v
    })?;
    let mut warnings = Vec::new();
    let trailing = len - needed;
    if trailing > 0 {
        warnings.push(format!(
            "{}: ignored {trailing} trailing bytes after the Q arrays",
            path.display()
        ));
    }
    // `mom` holds |m|² until each point's derived values are taken.
    let mut vel = vec![0f32; n];
    let mut pre = vec![0f32; n];
    let zero: usize = mom
        .par_chunks_mut(CHUNK)
        .zip(vel.par_chunks_mut(CHUNK))
        .zip(pre.par_chunks_mut(CHUNK))
        .zip(rho.par_chunks(CHUNK).zip(energy.par_chunks(CHUNK)))
        .map(|(((mom, vel), pre), (rho, energy))| {
            let mut zero = 0usize;
            for ((((m, v), p), &r), &e) in mom.iter_mut().zip(vel).zip(pre).zip(rho).zip(energy) {
                let m2 = *m;
                *m = m2.sqrt();
                let kinetic = if r != 0.0 {
                    *v = *m / r;
                    0.5 * m2 / r
                } else {
                    zero += 1;
                    0.0
                };
                *p = (GAMMA - 1.0) * (e - kinetic);
            }
            zero
        })
        .sum();
    if zero > 0 {
        warnings.push(format!(
            "{}: {zero} points have zero density; velocity_magnitude and the kinetic part of pressure are 0 there",
            path.display()
        ));
    }
    Ok(Solution {
        mach,
        alpha,
        reynolds,
        time,
        fields: vec![
            Field::new("density", rho),
            Field::new("momentum_magnitude", mom),
            Field::new("energy", energy),
            Field::new("velocity_magnitude", vel),
            Field::new("pressure", pre),
        ],
        warnings,
    })
}

/// Parse an XYZ file and, when given, its Q file, into one set of parts:
/// the Q fields first, then `iblank`.
pub fn parse_with_q(
    xyz_path: &Path,
    xyz: &[u8],
    q: Option<(&Path, &[u8])>,
) -> Result<MeshParts, ReadError> {
    let grid = parse_grid(xyz_path, xyz)?;
    let sol = match q {
        Some((qp, qb)) => Some(parse_q(qp, qb, grid.dims)?),
        None => None,
    };
    Ok(merge(grid, sol))
}

/// A grid's parts with a solution's fields first.
fn merge(grid: Grid, sol: Option<Solution>) -> MeshParts {
    let mut parts = grid.parts;
    if let Some(sol) = sol {
        let mut fields = sol.fields;
        fields.append(&mut parts.fields);
        parts.fields = fields;
        parts.warnings.extend(sol.warnings);
    }
    parts
}

/// Where a Q file for `xyz` would be: the file name with its last `xyz`
/// replaced by `q` (`bluntfinxyz.bin` -> `bluntfinq.bin`), and the extension
/// `.x` / `.xyz` replaced by `.q`.
pub fn q_candidates(xyz: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Some(name) = xyz.file_name().and_then(|n| n.to_str()) {
        let lower = name.to_ascii_lowercase();
        if let Some(i) = lower.rfind("xyz") {
            let q = if name.get(i..i + 3) == Some("XYZ") {
                "Q"
            } else {
                "q"
            };
            if let (Some(a), Some(b)) = (name.get(..i), name.get(i + 3..)) {
                out.push(xyz.with_file_name(format!("{a}{q}{b}")));
            }
        }
    }
    if let Some(ext) = xyz.extension().and_then(|e| e.to_str()) {
        let lower = ext.to_ascii_lowercase();
        if lower == "x" || lower == "xyz" {
            let q = if ext.chars().all(|c| c.is_ascii_uppercase()) {
                "Q"
            } else {
                "q"
            };
            let p = xyz.with_extension(q);
            if !out.contains(&p) {
                out.push(p);
            }
        }
    }
    out.retain(|p| p != xyz);
    out
}

/// Load an XYZ file and its Q file (`q`, or the first of [`q_candidates`]
/// that exists). Without a Q file the geometry is loaded alone, with a
/// warning.
pub fn load(path: &Path, q: Option<&Path>) -> Result<Mesh, ReadError> {
    load_with(path, q, &Silent)
}

/// [`load`], reporting the bytes read to `progress`. A regular file is
/// never held whole: its arrays are read in chunks straight into the
/// mesh's arrays, after the dimensions have been checked against the
/// memory limit (`io::limit`).
pub fn load_with(
    path: &Path,
    q: Option<&Path>,
    progress: &dyn Progress,
) -> Result<Mesh, ReadError> {
    let q_path = match q {
        Some(q) => Some(q.to_path_buf()),
        None => q_candidates(path).into_iter().find(|p| p.is_file()),
    };
    let total = size_of(path).saturating_add(q_path.as_deref().map_or(0, size_of));
    let loading = Loading::start(progress, path, total);
    let xyz = Input::open(path, head, progress)?;
    let l = layout(path, &xyz.source())?;
    let cells = structured::tet_count(l.dims) as u64;
    let need = Need {
        points: l.n as u64,
        tets: cells,
        fields: u64::from(q_path.is_some()) * 5 + u64::from(l.iblank),
        extra: xyz.held(),
    };
    limit::check(need, "the grid's dimensions").map_err(|p| err(path, At::File, p))?;
    let grid = read_grid(path, &xyz.source(), &l, progress)?;
    drop(xyz);
    let parts = match &q_path {
        Some(qp) => {
            let dims = grid.dims;
            let qf = Input::open(
                qp,
                |h| match h.len() >= 12 {
                    true => q_order(h, dims).map(|_| ()),
                    false => Ok(()),
                },
                progress,
            )?;
            let sol = read_q(qp, &qf.source(), dims, progress)?;
            drop(qf);
            merge(grid, Some(sol))
        }
        None => {
            let mut parts = merge(grid, None);
            let looked: Vec<String> = q_candidates(path)
                .iter()
                .map(|p| p.display().to_string())
                .collect();
            parts.warnings.push(format!(
                "no Q file found for {} (looked for {}); geometry only",
                path.display(),
                if looked.is_empty() {
                    "nothing".to_string()
                } else {
                    looked.join(", ")
                }
            ));
            parts
        }
    };
    loading.building(path, parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn put_i(b: &mut Vec<u8>, v: i32, big: bool) {
        b.extend_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        });
    }

    fn put_f(b: &mut Vec<u8>, v: f32, big: bool) {
        b.extend_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        });
    }

    /// A unit-spaced grid file.
    fn xyz(dims: [usize; 3], big: bool, iblank: bool, trailing: usize) -> Vec<u8> {
        let mut b = Vec::new();
        for d in dims {
            put_i(&mut b, d as i32, big);
        }
        let n = dims[0] * dims[1] * dims[2];
        for axis in 0..3 {
            for p in 0..n {
                let ijk = [
                    p % dims[0],
                    (p / dims[0]) % dims[1],
                    p / (dims[0] * dims[1]),
                ];
                put_f(&mut b, ijk[axis] as f32, big);
            }
        }
        if iblank {
            for p in 0..n {
                put_i(&mut b, if p % 2 == 0 { 1 } else { -1 }, big);
            }
        }
        b.extend(std::iter::repeat_n(0xAB, trailing));
        b
    }

    fn q(dims: [usize; 3], big: bool) -> Vec<u8> {
        let mut b = Vec::new();
        for d in dims {
            put_i(&mut b, d as i32, big);
        }
        for v in [0.5, 1.0, 1e6, 0.0] {
            put_f(&mut b, v, big);
        }
        let n = dims[0] * dims[1] * dims[2];
        // density 2, momentum (2, 4, 4) -> |m| = 6, energy 20.
        for (k, v) in [2.0, 2.0, 4.0, 4.0, 20.0].iter().enumerate() {
            for p in 0..n {
                put_f(&mut b, if k == 0 && p == 0 { 1.0 } else { *v }, big);
            }
        }
        b
    }

    fn p() -> &'static Path {
        Path::new("gridxyz.bin")
    }

    #[test]
    fn both_byte_orders_with_and_without_iblank() {
        let dims = [3, 2, 4];
        for big in [true, false] {
            for ib in [false, true] {
                let g = parse_grid(p(), &xyz(dims, big, ib, 0)).unwrap();
                assert_eq!(g.dims, dims);
                assert_eq!(g.big_endian, big);
                assert_eq!(g.iblank, ib);
                assert_eq!(g.parts.positions.len(), 24);
                assert_eq!(g.parts.positions[23], Vec3::new(2.0, 1.0, 3.0));
                assert_eq!(g.parts.tets.len(), 5 * 2 * 3);
                assert!(g.parts.warnings.is_empty());
                if ib {
                    assert_eq!(g.parts.fields[0].name, "iblank");
                    assert_eq!(g.parts.fields[0].values[1], -1.0);
                }
                let m = Mesh::new(g.parts).unwrap();
                assert!((m.volume() - 6.0).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn trailing_bytes_warn() {
        for (ib, extra) in [(false, 7), (true, 484), (false, 8 * 4 * 3 + 5)] {
            let g = parse_grid(p(), &xyz([2, 2, 2], true, ib, extra)).unwrap();
            assert_eq!(g.iblank, ib, "{extra}");
            assert!(g.parts.warnings[0].contains("trailing"));
        }
    }

    #[test]
    fn q_fields() {
        let dims = [2, 3, 2];
        for big in [true, false] {
            let mut qb = q(dims, !big);
            qb.extend_from_slice(&[0; 9]);
            let parts =
                parse_with_q(p(), &xyz(dims, big, true, 0), Some((Path::new("q"), &qb))).unwrap();
            let names: Vec<_> = parts.fields.iter().map(|f| f.name.as_str()).collect();
            assert_eq!(
                names,
                [
                    "density",
                    "momentum_magnitude",
                    "energy",
                    "velocity_magnitude",
                    "pressure",
                    "iblank"
                ]
            );
            let get = |n: &str| &parts.fields.iter().find(|f| f.name == n).unwrap().values;
            assert_eq!(get("density")[1], 2.0);
            assert_eq!(get("momentum_magnitude")[1], 6.0);
            assert_eq!(get("velocity_magnitude")[1], 3.0);
            assert_eq!(get("velocity_magnitude")[0], 6.0);
            assert!((get("pressure")[1] - 0.4 * (20.0 - 9.0)).abs() < 1e-5);
            assert!(parts.warnings.iter().any(|w| w.contains("trailing")));
        }
    }

    #[test]
    fn bad_headers() {
        let e = parse(p(), &[]).unwrap_err();
        assert!(matches!(e.problem, Problem::Truncated { .. }));
        // 2^31 points declared in a small file.
        let mut b = Vec::new();
        for d in [2048, 1024, 1024] {
            put_i(&mut b, d, true);
        }
        b.resize(1024, 0);
        let e = parse(p(), &b).unwrap_err();
        assert!(matches!(e.problem, Problem::Header(_)), "{e}");
        // A plausible grid in too small a file.
        let mut b = Vec::new();
        for d in [100, 100, 100] {
            put_i(&mut b, d, false);
        }
        b.resize(1024, 0);
        let e = parse(p(), &b).unwrap_err();
        assert!(
            matches!(
                e.problem,
                Problem::Truncated {
                    needed: 12_000_012,
                    len: 1024
                }
            ),
            "{e}"
        );
        // Absurd dimensions.
        let mut b = Vec::new();
        for d in [-5, 1, i32::MAX] {
            put_i(&mut b, d, true);
        }
        let e = parse(p(), &b).unwrap_err().to_string();
        assert!(e.contains("gridxyz.bin: byte 0: bad header"), "{e}");
        // A 1-point-thick grid.
        let e = parse(p(), &xyz([2, 1, 3], true, false, 0)).unwrap_err();
        assert!(matches!(e.problem, Problem::Header(_)), "{e}");
        // NaN coordinate.
        let mut b = xyz([2, 2, 2], false, false, 0);
        b[12 + 4 * 3..12 + 4 * 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = parse(p(), &b).unwrap_err().to_string();
        assert!(e.contains("byte 24") && e.contains("NaN"), "{e}");
        // Q of another grid.
        let e = parse_q(Path::new("q"), &q([2, 2, 3], true), [2, 2, 2]).unwrap_err();
        assert!(e.to_string().contains("do not match"));
        let mut short = q([2, 2, 2], true);
        short.truncate(60);
        assert!(matches!(
            parse_q(Path::new("q"), &short, [2, 2, 2])
                .unwrap_err()
                .problem,
            Problem::Truncated { .. }
        ));
    }

    #[test]
    fn q_file_names() {
        let c = q_candidates(Path::new("/d/bluntfinxyz.bin"));
        assert_eq!(c, [PathBuf::from("/d/bluntfinq.bin")]);
        let c = q_candidates(Path::new("a/wing.x"));
        assert_eq!(c, [PathBuf::from("a/wing.q")]);
        let c = q_candidates(Path::new("WING.XYZ"));
        assert_eq!(c, [PathBuf::from("WING.Q")]);
        assert!(q_candidates(Path::new("grid.bin")).is_empty());
    }

    #[test]
    fn load_without_q_warns() {
        let dir = std::env::temp_dir().join(format!("tetcast-p3d-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let xp = dir.join("boxxyz.bin");
        std::fs::write(&xp, xyz([2, 2, 2], true, false, 0)).unwrap();
        let m = load(&xp, None).unwrap();
        assert!(m.fields().is_empty());
        assert!(m.report().warnings.iter().any(|w| w.contains("no Q file")));
        std::fs::write(dir.join("boxq.bin"), q([2, 2, 2], true)).unwrap();
        let m = load(&xp, None).unwrap();
        assert_eq!(m.active_field().unwrap().name, "density");
        assert!(load(&xp, Some(&dir.join("missing.q"))).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
