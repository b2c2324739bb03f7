//! Numbers as the VTK formats store them: the element types of arrays,
//! packed binary elements in either byte order, ASCII tokens, and tuples
//! turned into a point field.

use crate::mesh::Field;

/// A numeric element type of an array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Num {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Num {
    /// Bytes per element.
    pub(crate) fn size(self) -> usize {
        match self {
            Num::I8 | Num::U8 => 1,
            Num::I16 | Num::U16 => 2,
            Num::I32 | Num::U32 | Num::F32 => 4,
            Num::I64 | Num::U64 | Num::F64 => 8,
        }
    }

    /// Read one element from exactly `size()` bytes.
    fn raw(self, b: &[u8], big: bool) -> Raw {
        let mut a = [0u8; 8];
        let n = self.size().min(b.len());
        a[..n].copy_from_slice(&b[..n]);
        if big {
            a[..n].reverse();
        }
        match self {
            Num::I8 => Raw::I(a[0] as i8 as i64),
            Num::U8 => Raw::I(a[0] as i64),
            Num::I16 => Raw::I(i16::from_le_bytes([a[0], a[1]]) as i64),
            Num::U16 => Raw::I(u16::from_le_bytes([a[0], a[1]]) as i64),
            Num::I32 => Raw::I(i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as i64),
            Num::U32 => Raw::I(u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as i64),
            Num::I64 => Raw::I(i64::from_le_bytes(a)),
            Num::U64 => {
                let v = u64::from_le_bytes(a);
                i64::try_from(v).map_or(Raw::Big(v), Raw::I)
            }
            Num::F32 => Raw::F(f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64),
            Num::F64 => Raw::F(f64::from_le_bytes(a)),
        }
    }
}

/// One decoded element.
enum Raw {
    I(i64),
    Big(u64),
    F(f64),
}

/// Decode packed elements as floats.
pub(crate) fn decode_f64(bytes: &[u8], num: Num, big: bool) -> Vec<f64> {
    bytes
        .chunks_exact(num.size())
        .map(|c| float_at(c, num, big))
        .collect()
}

/// One packed element (its `size()` bytes) as a float, as [`decode_f64`]
/// reads it.
pub(crate) fn float_at(c: &[u8], num: Num, big: bool) -> f64 {
    match num.raw(c, big) {
        Raw::I(v) => v as f64,
        Raw::Big(v) => v as f64,
        Raw::F(v) => v,
    }
}

/// One packed element as an integer, as [`decode_i64`] reads it: `None`
/// when it is not an integer in `i64` range.
pub(crate) fn int_at(c: &[u8], num: Num, big: bool) -> Option<i64> {
    match num.raw(c, big) {
        Raw::I(v) => Some(v),
        Raw::Big(_) => None,
        Raw::F(v) => float_to_int(v),
    }
}

/// Decode packed elements as integers; `Err(index)` names the first element
/// that is not an integer in `i64` range.
pub(crate) fn decode_i64(bytes: &[u8], num: Num, big: bool) -> Result<Vec<i64>, usize> {
    let mut out = Vec::with_capacity(bytes.len() / num.size());
    for (i, c) in bytes.chunks_exact(num.size()).enumerate() {
        out.push(int_at(c, num, big).ok_or(i)?);
    }
    Ok(out)
}

/// Decode packed elements as integers into `out`, each stored by `put`
/// (which refuses a value that does not fit): the same values as
/// [`int_at`], one loop per element type. `Err(i)` names the first element
/// that is not an integer in range or that `put` refuses.
pub(crate) fn ints_into<T>(
    bytes: &[u8],
    num: Num,
    big: bool,
    out: &mut [T],
    put: impl Fn(i64) -> Option<T>,
) -> Result<(), usize> {
    macro_rules! each {
        ($n:literal, $conv:expr) => {{
            for (i, (slot, c)) in out.iter_mut().zip(bytes.chunks_exact($n)).enumerate() {
                let mut a = [0u8; $n];
                a.copy_from_slice(c);
                if big {
                    a.reverse();
                }
                let v: Option<i64> = $conv(a);
                *slot = v.and_then(&put).ok_or(i)?;
            }
            Ok(())
        }};
    }
    match num {
        Num::I8 => each!(1, |a: [u8; 1]| Some(a[0] as i8 as i64)),
        Num::U8 => each!(1, |a: [u8; 1]| Some(a[0] as i64)),
        Num::I16 => each!(2, |a| Some(i16::from_le_bytes(a) as i64)),
        Num::U16 => each!(2, |a| Some(u16::from_le_bytes(a) as i64)),
        Num::I32 => each!(4, |a| Some(i32::from_le_bytes(a) as i64)),
        Num::U32 => each!(4, |a| Some(u32::from_le_bytes(a) as i64)),
        Num::I64 => each!(8, |a| Some(i64::from_le_bytes(a))),
        Num::U64 => each!(8, |a| i64::try_from(u64::from_le_bytes(a)).ok()),
        Num::F32 => each!(4, |a| float_to_int(f32::from_le_bytes(a) as f64)),
        Num::F64 => each!(8, |a| float_to_int(f64::from_le_bytes(a))),
    }
}

/// An integral float as an integer.
fn float_to_int(v: f64) -> Option<i64> {
    if v.fract() == 0.0 && v.abs() < 9.0e18 {
        Some(v as i64)
    } else {
        None
    }
}

/// Parse an ASCII integer token (an integral float is accepted too).
pub(crate) fn parse_int(tok: &[u8]) -> Option<i64> {
    let s = std::str::from_utf8(tok).ok()?;
    s.parse::<i64>()
        .ok()
        .or_else(|| s.parse::<f64>().ok().and_then(float_to_int))
}

/// Parse an ASCII float token.
pub(crate) fn parse_float(tok: &[u8]) -> Option<f64> {
    std::str::from_utf8(tok).ok()?.parse::<f64>().ok()
}

/// A field from `ncomp`-component tuples: the values themselves, or the
/// Euclidean magnitude of each tuple.
pub(crate) fn field_from(name: String, values: &[f64], ncomp: usize) -> Field {
    if ncomp <= 1 {
        return Field::new(name, values.iter().map(|&v| v as f32).collect());
    }
    Field::new(name, values.chunks_exact(ncomp).map(magnitude).collect())
}

/// A field value from one tuple of `ncomp` components: the value itself
/// (`0` if none) for one component, else the tuple's magnitude.
pub(crate) fn tuple_value(ncomp: usize) -> impl Fn(&[f64]) -> f32 + Sync {
    move |t| {
        if ncomp <= 1 {
            t.first().copied().unwrap_or(0.0) as f32
        } else {
            magnitude(t)
        }
    }
}

/// A tuple's Euclidean magnitude.
fn magnitude(t: &[f64]) -> f32 {
    t.iter().map(|v| v * v).sum::<f64>().sqrt() as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_byte_orders_and_integers_out_of_range() {
        let le: Vec<u8> = [1i32, -2].iter().flat_map(|v| v.to_le_bytes()).collect();
        let be: Vec<u8> = [1i32, -2].iter().flat_map(|v| v.to_be_bytes()).collect();
        assert_eq!(decode_i64(&le, Num::I32, false), Ok(vec![1, -2]));
        assert_eq!(decode_i64(&be, Num::I32, true), Ok(vec![1, -2]));
        assert_eq!(decode_f64(&be, Num::I32, true), vec![1.0, -2.0]);
        let big: Vec<u8> = [3u64, u64::MAX]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        assert_eq!(decode_i64(&big, Num::U64, false), Err(1));
        let half: Vec<u8> = [2.0f32, 2.5].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(decode_i64(&half, Num::F32, false), Err(1));
        assert_eq!(parse_int(b"7"), Some(7));
        assert_eq!(parse_int(b"7.0"), Some(7));
        assert_eq!(parse_int(b"7.5"), None);
        assert_eq!(parse_float(b"x"), None);
    }

    #[test]
    fn ints_into_reads_as_decode_i64() {
        let bytes: Vec<u8> = (0..64u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
            .chain([0, 0, 0x80, 0x3f, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f])
            .collect();
        for num in [
            Num::I8,
            Num::U8,
            Num::I16,
            Num::U16,
            Num::I32,
            Num::U32,
            Num::I64,
            Num::U64,
            Num::F32,
            Num::F64,
        ] {
            for big in [false, true] {
                let n = bytes.len() / num.size();
                let b = &bytes[..n * num.size()];
                let want = decode_i64(b, num, big);
                let mut out = vec![0i64; n];
                let got = ints_into(b, num, big, &mut out, Some).map(|()| out);
                assert_eq!(got, want, "{num:?} {big}");
                // Per element too, so a refusal names the first element.
                for (i, c) in b.chunks_exact(num.size()).enumerate() {
                    let mut one = [0i64];
                    let r = ints_into(c, num, big, &mut one, Some);
                    assert_eq!(r.is_ok(), int_at(c, num, big).is_some(), "{num:?} {i}");
                }
            }
        }
    }

    #[test]
    fn tuples_become_their_magnitude() {
        let f = field_from("v".into(), &[3.0, 4.0, 0.0, 0.0, 0.0, 2.0], 3);
        assert_eq!(f.values, vec![5.0, 2.0]);
        let f = field_from("s".into(), &[1.5, -1.0], 1);
        assert_eq!(f.values, vec![1.5, -1.0]);
    }
}
