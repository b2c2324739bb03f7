//! Optical models, one monomorphised kernel each.
//!
//! The walk calls [`Optics::segment`] once per cell with the scalar at the
//! entry and exit points and the segment's length. Each model is its own
//! type, so the compiler emits one walk per model and a scene pays only for
//! the effects it uses: the thickness kernel is a single add per cell, the
//! emission-absorption kernel splits at transfer-function breakpoints and
//! integrates each linear piece in closed form.
//!
//! The emission-absorption piece math (the closed form per transfer-function
//! piece, piece coordinates, running sums, the short polynomials, their
//! error bound) is [`ea`]'s; this file holds the [`Optics`] trait and its
//! kinds, each a few lines over [`ea`] or [`for_each_piece`].
//!
//!
//! The other optics (absorption, emission, maximum intensity, the
//! diagnostics) keep their closed forms per piece through
//! [`for_each_piece`].

mod ea;

pub use ea::{ea_piece, thin_weights, EaAcc, EaEnd, Run, FAST_DEPTH};

use super::tf::TransferFunction;

/// What a kernel accumulates along one ray.
pub trait Optics: Copy + Send + Sync + 'static {
    /// The per-ray accumulator.
    type Acc: Copy;
    /// A fresh accumulator.
    fn start(&self) -> Self::Acc;
    /// Integrate one cell's segment: scalar `s0` at entry, `s1` at exit,
    /// length `len >= 0`.
    fn segment(&self, acc: &mut Self::Acc, tf: &TransferFunction, s0: f64, s1: f64, len: f64);
    /// Whether the ray can stop (early termination).
    fn done(&self, _acc: &Self::Acc) -> bool {
        false
    }
    /// The pixel's raw value `(C, A)` (for quantities, the value in R).
    fn finish(&self, acc: &Self::Acc) -> [f32; 4];
}

/// The transfer function at the end of the previous segment, which is where
/// the next one starts: the walk hands over the exit scalar bit for bit, so
/// one lookup per segment is saved.
#[derive(Clone, Copy, Debug)]
pub struct PieceCache {
    s: f64,
    k: usize,
    c: [f64; 3],
    tau: f64,
}

impl Default for PieceCache {
    fn default() -> Self {
        PieceCache {
            s: f64::NAN,
            k: 0,
            c: [0.0; 3],
            tau: 0.0,
        }
    }
}

/// The ends of a segment in the transfer function: `(k, c, tau)` at `s0`
/// (from `cache` when it matches) and at `s1` (looked up in `s0`'s piece
/// first: neighbouring values mostly share one), with the end stored into
/// `cache`.
type End = (usize, [f64; 3], f64);

#[inline(always)]
fn ends_cached(tf: &TransferFunction, cache: &mut PieceCache, s0: f64, s1: f64) -> (End, End) {
    let (k0, c0, t0) = if s0 == cache.s {
        (cache.k, cache.c, cache.tau)
    } else {
        let k = tf.piece(s0);
        let (c, t) = tf.piece_rec(k).eval(s0);
        (k, c, t)
    };
    let k1 = if tf.piece_rec(k0).holds(s1) {
        k0
    } else {
        tf.piece(s1)
    };
    let (c1, t1) = tf.piece_rec(k1).eval(s1);
    *cache = PieceCache {
        s: s1,
        k: k1,
        c: c1,
        tau: t1,
    };
    ((k0, c0, t0), (k1, c1, t1))
}

/// [`for_each_piece`] with the start of the segment taken from `cache` when
/// it matches, and the end stored into it.
#[inline(always)]
pub fn for_each_piece_cached(
    tf: &TransferFunction,
    cache: &mut PieceCache,
    s0: f64,
    s1: f64,
    len: f64,
    mut f: impl FnMut(f64, f64, [f64; 3], [f64; 3], f64),
) {
    let (e0, e1) = ends_cached(tf, cache, s0, s1);
    if e0.0 == e1.0 {
        f(e0.2, e1.2, e0.1, e1.1, len);
        return;
    }
    split_pieces(tf, s0, s1, len, e0, e1, &mut f);
}

/// The pieces of a segment that crosses breakpoints.
#[inline(never)]
fn split_pieces(
    tf: &TransferFunction,
    s0: f64,
    s1: f64,
    len: f64,
    (k0, c0, t0): (usize, [f64; 3], f64),
    (k1, c1, t1): (usize, [f64; 3], f64),
    f: &mut dyn FnMut(f64, f64, [f64; 3], [f64; 3], f64),
) {
    // Breakpoints crossed, in ray order: indices k0..k1 going up (s[k0] is
    // the first breakpoint above s0), k1..k0 going down.
    let inv = 1.0 / (s1 - s0);
    let (mut prev_u, mut prev_c, mut prev_t) = (0.0, c0, t0);
    let mut emit = |k: usize| {
        let u = ((tf.s[k] - s0) * inv).clamp(0.0, 1.0);
        let (c, t) = (tf.rgb[k], tf.tau[k]);
        f(prev_t, t, prev_c, c, (u - prev_u) * len);
        prev_u = u;
        prev_c = c;
        prev_t = t;
    };
    if k0 < k1 {
        for k in k0..k1 {
            emit(k);
        }
    } else {
        for k in (k1..k0).rev() {
            emit(k);
        }
    }
    f(prev_t, t1, prev_c, c1, (1.0 - prev_u) * len);
}

/// Call `f(tau0, tau1, c0, c1, l)` for each linear piece of the segment from
/// scalar `s0` to `s1` of length `len`, split at the transfer function's
/// breakpoints.
#[inline(always)]
pub fn for_each_piece(
    tf: &TransferFunction,
    s0: f64,
    s1: f64,
    len: f64,
    f: impl FnMut(f64, f64, [f64; 3], [f64; 3], f64),
) {
    for_each_piece_cached(tf, &mut PieceCache::default(), s0, s1, len, f)
}

/// Emission and absorption, the image model's optics.
#[derive(Clone, Copy, Debug)]
pub struct EmissionAbsorption {
    /// Stop when the transmittance falls below this (0: never).
    pub eps: f64,
}

impl Optics for EmissionAbsorption {
    type Acc = EaAcc;
    #[inline]
    fn start(&self) -> EaAcc {
        EaAcc::START
    }
    #[inline(always)]
    fn segment(&self, acc: &mut EaAcc, tf: &TransferFunction, s0: f64, s1: f64, len: f64) {
        acc.segment(tf, s0, s1, len);
    }
    #[inline]
    fn done(&self, acc: &EaAcc) -> bool {
        acc.t < self.eps
    }
    fn finish(&self, acc: &EaAcc) -> [f32; 4] {
        let c = acc.colour();
        [c[0] as f32, c[1] as f32, c[2] as f32, (1.0 - acc.t) as f32]
    }
}

/// Absorption only: the background seen through the medium; `C = 0`.
#[derive(Clone, Copy, Debug)]
pub struct AbsorptionOnly {
    /// Stop when the transmittance falls below this (0: never).
    pub eps: f64,
}

impl Optics for AbsorptionOnly {
    type Acc = f64;
    #[inline]
    fn start(&self) -> f64 {
        0.0
    }
    #[inline]
    fn segment(&self, depth: &mut f64, tf: &TransferFunction, s0: f64, s1: f64, len: f64) {
        if len <= 0.0 {
            return;
        }
        for_each_piece(tf, s0, s1, len, |t0, t1, _, _, l| {
            *depth += 0.5 * (t0 + t1) * l
        });
    }
    #[inline]
    fn done(&self, depth: &f64) -> bool {
        (-*depth).exp() < self.eps
    }
    fn finish(&self, depth: &f64) -> [f32; 4] {
        [0.0, 0.0, 0.0, (1.0 - (-*depth).exp()) as f32]
    }
}

/// Emission only: `C = int c tau dt` with no attenuation; `A = 0`.
#[derive(Clone, Copy, Debug)]
pub struct EmissionOnly;

impl Optics for EmissionOnly {
    type Acc = [f64; 3];
    #[inline]
    fn start(&self) -> [f64; 3] {
        [0.0; 3]
    }
    #[inline]
    fn segment(&self, acc: &mut [f64; 3], tf: &TransferFunction, s0: f64, s1: f64, len: f64) {
        if len <= 0.0 {
            return;
        }
        for_each_piece(tf, s0, s1, len, |t0, t1, c0, c1, l| {
            // Exact integral of the product of two linear functions.
            for ch in 0..3 {
                acc[ch] +=
                    l * (c0[ch] * t0 / 3.0 + (c0[ch] * t1 + c1[ch] * t0) / 6.0 + c1[ch] * t1 / 3.0);
            }
        });
    }
    fn finish(&self, acc: &[f64; 3]) -> [f32; 4] {
        [acc[0] as f32, acc[1] as f32, acc[2] as f32, 0.0]
    }
}

/// Maximum intensity projection: the colour of the largest scalar met, with
/// opacity 1 where the ray meets the mesh.
#[derive(Clone, Copy, Debug)]
pub struct MaxIntensity;

/// Accumulator of [`MaxIntensity`]: the largest scalar so far.
#[derive(Clone, Copy, Debug)]
pub struct MipAcc {
    max: f64,
    tf_color: [f64; 3],
}

impl Optics for MaxIntensity {
    type Acc = MipAcc;
    #[inline]
    fn start(&self) -> MipAcc {
        MipAcc {
            max: f64::NEG_INFINITY,
            tf_color: [0.0; 3],
        }
    }
    #[inline]
    fn segment(&self, acc: &mut MipAcc, tf: &TransferFunction, s0: f64, s1: f64, _len: f64) {
        // The field is linear in a cell, so its maximum is at an end.
        let m = s0.max(s1);
        if m > acc.max {
            acc.max = m;
            acc.tf_color = tf.eval(m).0;
        }
    }
    fn finish(&self, acc: &MipAcc) -> [f32; 4] {
        if acc.max == f64::NEG_INFINITY {
            [0.0; 4]
        } else {
            let c = acc.tf_color;
            [c[0] as f32, c[1] as f32, c[2] as f32, 1.0]
        }
    }
}

/// Diagnostic: total length of the ray inside the mesh, in R.
#[derive(Clone, Copy, Debug)]
pub struct Thickness;

impl Optics for Thickness {
    type Acc = f64;
    #[inline]
    fn start(&self) -> f64 {
        0.0
    }
    #[inline]
    fn segment(&self, acc: &mut f64, _: &TransferFunction, _: f64, _: f64, len: f64) {
        *acc += len;
    }
    fn finish(&self, acc: &f64) -> [f32; 4] {
        [*acc as f32, 0.0, 0.0, 0.0]
    }
}

/// Diagnostic: number of cell segments of positive length, in R.
#[derive(Clone, Copy, Debug)]
pub struct Crossings;

impl Optics for Crossings {
    type Acc = u32;
    #[inline]
    fn start(&self) -> u32 {
        0
    }
    #[inline]
    fn segment(&self, acc: &mut u32, _: &TransferFunction, _: f64, _: f64, len: f64) {
        if len > 0.0 {
            *acc += 1;
        }
    }
    fn finish(&self, acc: &u32) -> [f32; 4] {
        [*acc as f32, 0.0, 0.0, 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitting_at_breakpoints_is_exact() {
        // tau(s) = |s| with a kink at 0; the segment goes from s = -1 to 1
        // over length 2, so tau(x) = |x - 1| and the optical depth is 1.
        let tf = TransferFunction::from_points(&[
            [-1.0, 1.0, 1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0, 1.0, 0.0],
            [1.0, 1.0, 1.0, 1.0, 1.0],
        ])
        .unwrap();
        let mut d = 0.0;
        AbsorptionOnly { eps: 0.0 }.segment(&mut d, &tf, -1.0, 1.0, 2.0);
        assert!((d - 1.0).abs() < 1e-14);
        // Backwards gives the same depth.
        let mut d2 = 0.0;
        AbsorptionOnly { eps: 0.0 }.segment(&mut d2, &tf, 1.0, -1.0, 2.0);
        assert!((d2 - 1.0).abs() < 1e-14);
        // White emission: C = 1 - T.
        let ea = EmissionAbsorption { eps: 0.0 };
        let mut acc = ea.start();
        ea.segment(&mut acc, &tf, -1.0, 1.0, 2.0);
        assert!((acc.t - (-1.0f64).exp()).abs() < 1e-12);
        assert!((acc.colour()[0] - (1.0 - acc.t)).abs() < 1e-12);
    }

    #[test]
    fn emission_only_and_mip() {
        let tf =
            TransferFunction::from_points(&[[0.0, 1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0, 2.0]])
                .unwrap();
        let mut acc = EmissionOnly.start();
        // tau goes 0 -> 2 over length 1: int tau = 1.
        EmissionOnly.segment(&mut acc, &tf, 0.0, 1.0, 1.0);
        assert!((acc[0] - 1.0).abs() < 1e-14);
        let mut m = MaxIntensity.start();
        MaxIntensity.segment(&mut m, &tf, 0.2, 0.7, 1.0);
        MaxIntensity.segment(&mut m, &tf, 0.7, 0.4, 1.0);
        assert_eq!(m.max, 0.7);
        assert_eq!(MaxIntensity.finish(&m)[3], 1.0);
    }
}
