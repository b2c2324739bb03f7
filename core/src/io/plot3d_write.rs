//! The PLOT3D writer: whole-grid binary XYZ and Q files in the one layout
//! the reader ([`super::plot3d`]) handles first: no Fortran record markers,
//! 32-bit little-endian values, three `int32` dimensions, then the arrays
//! with `i` fastest (`x[]`, `y[]`, `z[]`; for Q, the four header floats and
//! five arrays).
//!
//! The values come from a function of the point index rather than from
//! arrays, so a generated grid is written without holding a second copy of
//! its coordinates (the file bytes are the only buffer).

use super::file::write_atomic;
use std::path::Path;

/// The bytes of an XYZ file of `dims` points whose point `n` (`i + ni (j +
/// nj k)`) is at `point(n)`. The caller keeps the point count within `u32`
/// and each dimension within `i32` (see [`super::plot3d`]).
pub fn xyz_bytes(dims: [usize; 3], point: impl Fn(usize) -> [f32; 3]) -> Vec<u8> {
    let n = dims[0] * dims[1] * dims[2];
    let mut b = Vec::with_capacity(12 + 12 * n);
    put_dims(&mut b, dims);
    for axis in 0..3 {
        for p in 0..n {
            b.extend_from_slice(&point(p)[axis].to_le_bytes());
        }
    }
    b
}

/// The bytes of a Q file of `dims` points: `header` is (Mach, alpha,
/// Reynolds number, time) and `value(n)` the five conserved quantities
/// (density, x/y/z momentum, energy) at point `n`.
pub fn q_bytes(dims: [usize; 3], header: [f32; 4], value: impl Fn(usize) -> [f32; 5]) -> Vec<u8> {
    let n = dims[0] * dims[1] * dims[2];
    let mut b = Vec::with_capacity(28 + 20 * n);
    put_dims(&mut b, dims);
    for h in header {
        b.extend_from_slice(&h.to_le_bytes());
    }
    for q in 0..5 {
        for p in 0..n {
            b.extend_from_slice(&value(p)[q].to_le_bytes());
        }
    }
    b
}

fn put_dims(b: &mut Vec<u8>, dims: [usize; 3]) {
    for d in dims {
        b.extend_from_slice(&(d as i32).to_le_bytes());
    }
}

/// Write an XYZ file (see [`xyz_bytes`]) atomically.
pub fn write_xyz(
    path: &Path,
    dims: [usize; 3],
    point: impl Fn(usize) -> [f32; 3],
) -> std::io::Result<()> {
    write_atomic(path, &xyz_bytes(dims, point))
}

/// Write a Q file (see [`q_bytes`]) atomically.
pub fn write_q(
    path: &Path,
    dims: [usize; 3],
    header: [f32; 4],
    value: impl Fn(usize) -> [f32; 5],
) -> std::io::Result<()> {
    write_atomic(path, &q_bytes(dims, header, value))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::plot3d::{parse_grid, parse_with_q};

    #[test]
    fn the_reader_reads_back_what_was_written() {
        let dims = [3, 2, 4];
        let point = |n: usize| [n as f32, 0.5 * n as f32, -(n as f32)];
        let value = |n: usize| [1.0 + n as f32, 0.1, 0.2, 0.3, 10.0 + n as f32];
        let xyz = xyz_bytes(dims, point);
        let g = parse_grid(Path::new("g.xyz"), &xyz).unwrap();
        assert_eq!(g.dims, dims);
        assert!(!g.big_endian && !g.iblank);
        for (n, p) in g.parts.positions.iter().enumerate() {
            assert_eq!(p.to_array(), point(n));
        }
        let q = q_bytes(dims, [0.5, 0.0, 1e6, 0.0], value);
        let parts = parse_with_q(Path::new("g.xyz"), &xyz, Some((Path::new("g.q"), &q))).unwrap();
        let density = &parts.fields[0];
        assert_eq!(density.name, "density");
        for (n, &d) in density.values.iter().enumerate() {
            assert_eq!(d, value(n)[0]);
        }
    }
}
