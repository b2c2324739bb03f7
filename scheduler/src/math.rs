//! Float functions for builds without std (`--no-default-features`).
//!
//! `f64::sqrt`, `exp`, `ln`, `powf`, `powi`, `cbrt`, `sin`, `ceil` and
//! `round` are methods of std, not of core (Rust 1.88). Without the `std`
//! feature, the [`Float`] trait gives `f64` methods of those names, written
//! here, and every module that calls them imports it; with `std`, the trait
//! is not compiled and the calls resolve to std's methods, so the default
//! build computes exactly what it did before.
//!
//! `sqrt`, `ceil` and `round` are exact (as IEEE 754 requires, the square
//! root from an integer square root of the significand); `exp`, `ln`,
//! `sin` and `cbrt` are within a few units in the last place (argument
//! reduction by a two-part constant, then a Taylor or atanh series short
//! enough to converge below an ulp on the reduced range); `powf` is
//! repeated multiplication for small integer powers and otherwise
//! `exp(y · ln x)`, whose relative error grows with |y · ln x| (within
//! 1e-14 for the scheduler's arguments). The tests compare each with std.

/// The trait of the float methods std adds to `f64`, each delegating to
/// the function of the same name below.
macro_rules! float_methods {
    ($($name:ident($($arg:ident: $ty:ty),*)),* $(,)?) => {
        /// The float methods std adds to `f64` (see the module
        /// documentation).
        #[cfg(not(feature = "std"))]
        pub(crate) trait Float {
            $(
                #[doc = concat!("`f64::", stringify!($name), "` of std.")]
                fn $name(self $(, $arg: $ty)*) -> f64;
            )*
        }

        #[cfg(not(feature = "std"))]
        impl Float for f64 {
            $(
                fn $name(self $(, $arg: $ty)*) -> f64 {
                    $name(self $(, $arg)*)
                }
            )*
        }
    };
}

float_methods!(
    sqrt(),
    exp(),
    ln(),
    powf(y: f64),
    powi(n: i32),
    cbrt(),
    sin(),
    ceil(),
    round(),
);

const SIGN: u64 = 1 << 63;
/// 2^52: from here on every f64 is an integer.
const TWO_52: f64 = 4_503_599_627_370_496.0;
/// ln 2 in two parts: the high part has 25 significant bits, so that
/// k · LN2_HI is exact for |k| < 2^28; LN2_LO is ln 2 − LN2_HI.
const LN2_HI: f64 = 0.6931471526622772;
const LN2_LO: f64 = 2.7897668087737545e-08;
/// π/2 in two parts, the high part with 33 significant bits (k · PIO2_HI
/// exact for |k| < 2^20).
const PIO2_HI: f64 = 1.5707963267341256;
const PIO2_LO: f64 = 6.077100506506192e-11;

/// 2^n for an exponent n of a normal f64.
fn pow2(n: i32) -> f64 {
    f64::from_bits(((n + 1023) as u64) << 52)
}

/// `t` with the sign of `x` when `t` is zero (IEEE keeps the sign of a
/// rounded zero).
fn signed_zero(t: f64, x: f64) -> f64 {
    if t == 0.0 {
        f64::from_bits(x.to_bits() & SIGN)
    } else {
        t
    }
}

/// Towards zero, for |x| < 2^52.
fn trunc_small(x: f64) -> f64 {
    signed_zero(x as i64 as f64, x)
}

pub(crate) fn ceil(x: f64) -> f64 {
    if x.is_nan() || x.abs() >= TWO_52 {
        return x;
    }
    let t = trunc_small(x);
    if t < x {
        t + 1.0
    } else {
        t
    }
}

pub(crate) fn round(x: f64) -> f64 {
    if x.is_nan() || x.abs() >= TWO_52 {
        return x;
    }
    let t = trunc_small(x);
    // Exact: x and t share their integer bits.
    let d = x - t;
    let r = if d >= 0.5 {
        t + 1.0
    } else if d <= -0.5 {
        t - 1.0
    } else {
        t
    };
    signed_zero(r, x)
}

/// ⌊√n⌋, digit by digit (base 4).
fn isqrt(n: u128) -> u128 {
    let mut rest = n;
    let mut root = 0u128;
    let mut bit = 1u128 << ((127 - n.leading_zeros()) & !1);
    while bit != 0 {
        if rest >= root + bit {
            rest -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    root
}

/// The correctly rounded square root: x = m · 2^e with an even e, and
/// √x = √(m · 2^52) · 2^((e − 52)/2), where √(m · 2^52) is rounded from
/// the integer square root (a square root is never exactly halfway).
pub(crate) fn sqrt(x: f64) -> f64 {
    if x.is_nan() || x < 0.0 {
        return f64::NAN;
    }
    if x == 0.0 || x == f64::INFINITY {
        return x;
    }
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1 << 52) - 1);
    // x = m · 2^e, m in [2^52, 2^53).
    let (mut m, mut e) = if biased == 0 {
        let shift = frac.leading_zeros() - 11;
        (frac << shift, -1074 - shift as i32)
    } else {
        (frac | (1 << 52), biased - 1075)
    };
    if e % 2 != 0 {
        m <<= 1;
        e -= 1;
    }
    let big = u128::from(m) << 52;
    let s = isqrt(big);
    let s = if big - s * s > s { s + 1 } else { s };
    // s ≤ 2^53 is exact as an f64, and the scale is a normal power of two.
    s as f64 * pow2((e - 52) / 2)
}

/// e^x: x = k ln 2 + r with |r| ≤ ln 2 / 2, then e^r by its Taylor series
/// to r^13 (the next term is below 2^-57), scaled by 2^k in two steps so
/// that subnormal results come out right.
pub(crate) fn exp(x: f64) -> f64 {
    if x.is_nan() {
        return x;
    }
    if x > 709.782712893384 {
        return f64::INFINITY;
    }
    if x < -745.1332191019412 {
        return 0.0;
    }
    let k = round(x * core::f64::consts::LOG2_E);
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut sum = 1.0;
    for n in (1..=13).rev() {
        sum = 1.0 + sum * r / f64::from(n);
    }
    let k = k as i32;
    let half = k / 2;
    sum * pow2(half) * pow2(k - half)
}

/// ln x: x = 2^k · m with m in [√½, √2), and ln m = 2 atanh(s) with
/// s = (m − 1)/(m + 1), |s| ≤ 0.172, by its series to s^23.
pub(crate) fn ln(x: f64) -> f64 {
    if x.is_nan() || x < 0.0 {
        return f64::NAN;
    }
    if x == 0.0 {
        return f64::NEG_INFINITY;
    }
    if x == f64::INFINITY {
        return x;
    }
    let (x, k0) = if x < f64::MIN_POSITIVE {
        (x * pow2(54), -54)
    } else {
        (x, 0)
    };
    let bits = x.to_bits();
    let mut k = ((bits >> 52) & 0x7ff) as i32 - 1023 + k0;
    let mut m = f64::from_bits((bits & ((1 << 52) - 1)) | (1023 << 52));
    if m > core::f64::consts::SQRT_2 {
        m *= 0.5;
        k += 1;
    }
    // Exact (Sterbenz): m is within a factor 2 of 1.
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let s2 = s * s;
    let mut series = 0.0;
    for n in (0..12).rev() {
        series = 1.0 / f64::from(2 * n + 1) + s2 * series;
    }
    let k = f64::from(k);
    k * LN2_HI + (k * LN2_LO + 2.0 * s * series)
}

/// x^y: small integer powers by [`powi`], others as exp(y · ln x).
pub(crate) fn powf(x: f64, y: f64) -> f64 {
    if y == 0.0 || x == 1.0 {
        return 1.0;
    }
    if x.is_nan() || y.is_nan() {
        return f64::NAN;
    }
    if y.abs() <= 64.0 && trunc_small(y) == y {
        return powi(x, y as i32);
    }
    if x == 0.0 {
        return if y > 0.0 { 0.0 } else { f64::INFINITY };
    }
    if x < 0.0 {
        if y.abs() >= TWO_52 || trunc_small(y) != y {
            return f64::NAN;
        }
        let r = exp(y * ln(-x));
        // y is an integer below 2^52: odd powers keep the sign.
        return if (y as i64) % 2 != 0 { -r } else { r };
    }
    exp(y * ln(x))
}

pub(crate) fn powi(x: f64, n: i32) -> f64 {
    let mut base = x;
    let mut k = n.unsigned_abs();
    let mut acc = 1.0;
    while k > 0 {
        if k & 1 == 1 {
            acc *= base;
        }
        base *= base;
        k >>= 1;
    }
    if n < 0 {
        1.0 / acc
    } else {
        acc
    }
}

/// Cube root: exp(ln |x| / 3), polished by one Newton step, on |x|
/// scaled by 2^±900 where the step's cube would leave the normal range.
pub(crate) fn cbrt(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let a = x.abs();
    let (a, scale) = if a < pow2(-900) {
        (a * pow2(900), pow2(-300))
    } else if a > pow2(900) {
        (a * pow2(-900), pow2(300))
    } else {
        (a, 1.0)
    };
    let y = exp(ln(a) / 3.0);
    let y = (y - (y * y * y - a) / (3.0 * y * y)) * scale;
    if x < 0.0 {
        -y
    } else {
        y
    }
}

/// sin x: x = k π/2 + r with |r| ≤ π/4, then the Taylor series of sin r or
/// cos r (to r^17 and r^16), by k mod 4. Accurate for |x| < 2^20 π/2; the
/// scheduler's arguments lie in [0, 2π).
pub(crate) fn sin(x: f64) -> f64 {
    if !x.is_finite() {
        return f64::NAN;
    }
    let k = round(x * core::f64::consts::FRAC_2_PI);
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let r2 = r * r;
    let (mut s, mut c) = (1.0, 1.0);
    for n in (1..=8).rev() {
        s = 1.0 - s * r2 / f64::from((2 * n) * (2 * n + 1));
        c = 1.0 - c * r2 / f64::from((2 * n - 1) * (2 * n));
    }
    let s = s * r;
    match (k as i64).rem_euclid(4) {
        0 => s,
        1 => c,
        2 => -s,
        _ => -c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::SplitMix64;

    /// Values spread over many magnitudes, both signs, and the edges.
    fn samples(seed: u64, lo_exp: f64, hi_exp: f64) -> impl Iterator<Item = f64> {
        let mut rng = SplitMix64::new(seed);
        (0..20_000).map(move |_| {
            let m = rng.uniform(1.0, 2.0);
            let e = rng.uniform(lo_exp, hi_exp).floor();
            m * 2f64.powf(e)
        })
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        a == b || (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn sqrt_is_correctly_rounded() {
        let edge = [f64::MIN_POSITIVE, 5e-324, 1e-310, f64::MAX, 1.0, 2.0, 4.0];
        let mut rng = SplitMix64::new(3);
        let random_bits = (0..20_000).map(|_| f64::from_bits(rng.next_u64() >> 1));
        for x in edge
            .into_iter()
            .chain(random_bits)
            .chain(samples(1, -1074.0, 1023.0))
        {
            if x.is_nan() {
                assert!(sqrt(x).is_nan());
                continue;
            }
            assert_eq!(sqrt(x).to_bits(), x.sqrt().to_bits(), "sqrt({x:e})");
        }
        assert!(sqrt(-1.0).is_nan() && sqrt(f64::NAN).is_nan());
        assert_eq!(sqrt(f64::INFINITY), f64::INFINITY);
        assert_eq!(sqrt(-0.0).to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn ceil_and_round_are_exact() {
        let edge = [
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.0,
            1e300,
            -7.0,
        ];
        let mut rng = SplitMix64::new(5);
        let small = (0..20_000).map(|_| rng.uniform(-1e4, 1e4));
        for x in edge.into_iter().chain(small) {
            assert_eq!(ceil(x).to_bits(), x.ceil().to_bits(), "ceil({x})");
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "round({x})");
        }
    }

    #[test]
    fn exp_ln_sin_cbrt_are_within_a_few_ulp_of_std() {
        let ulps = 4.0 * f64::EPSILON;
        for x in samples(7, -30.0, 9.4) {
            for x in [x, -x] {
                assert!(close(exp(x), x.exp(), ulps), "exp({x:e})");
            }
        }
        assert_eq!(exp(-746.0), 0.0);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert!(close(exp(-740.0), (-740f64).exp(), 1e-3)); // subnormal
        for x in samples(11, -1074.0, 1023.0) {
            assert!(close(ln(x), x.ln(), ulps), "ln({x:e})");
            assert!(close(cbrt(x), x.cbrt(), ulps), "cbrt({x:e})");
            assert!(close(cbrt(-x), (-x).cbrt(), ulps), "cbrt({:e})", -x);
        }
        let mut rng = SplitMix64::new(13);
        for _ in 0..20_000 {
            let x = rng.uniform(-100.0, 100.0);
            assert!((sin(x) - x.sin()).abs() <= ulps, "sin({x})");
        }
    }

    #[test]
    fn powers_match_std() {
        let mut rng = SplitMix64::new(17);
        for _ in 0..20_000 {
            let x = rng.uniform(1e-3, 1e3);
            let y = rng.uniform(-3.0, 3.0);
            assert!(close(powf(x, y), x.powf(y), 1e-14), "powf({x}, {y})");
            let n = (rng.next_u64() % 9) as i32 - 4;
            assert!(close(powi(x, n), x.powi(n), 1e-14), "powi({x}, {n})");
        }
        assert_eq!(powf(-2.0, 3.0), -8.0);
        assert!(powf(-2.0, 0.5).is_nan());
        assert_eq!(powf(0.0, 2.0), 0.0);
    }
}
