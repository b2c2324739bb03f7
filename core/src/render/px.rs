//! [`Px`]: one pixel's four `f32` channels, `(R, G, B, A)`, held in a
//! register through the reconstruction, from the sample loads through the
//! bilinear blend to the 8-bit display value or the raw store.
//!
//! ## Why it looks like this
//! The reconstruction is the one pass over every pixel of a frame, so its
//! few operations per pixel are the frame's `c`. Blending in `[f32; 4]`
//! arrays and converting from them made the compiler move each pixel
//! through the stack between the two (about a quarter of the pass's
//! instructions); a value of this type stays in one SSE register on x86-64
//! (SSE2 is part of the x86-64 baseline) and its operations are single
//! instructions. Elsewhere it is the array and the same operations run
//! per channel.
//!
//! Each operation is the scalar `f32` operation lane by lane: no fused
//! multiply-add, the same roundings, so a blend written with these is bit
//! for bit the scalar blend. [`Px::display`] is bit for bit
//! [`display_rgba8`](super::metrics::display_rgba8), which rounds
//! `x = 255 v` (`v` clamped to `[0, 1]`) half up as `trunc(f64(x) + 0.5)`;
//! here that is `t + (x - t >= 0.5)` with `t = trunc(x)`, whose subtraction
//! is exact (`t` is an integer at most `x < 256`, so `x - t` is `x`'s
//! fractional bits), so both are `floor(x + 0.5)` of the same `x`.
//!
//! [`Quad`] is four pixels *channel-major* (one register per channel, a
//! lane per pixel), for the bilinear band's display rows: one pixel per
//! register left a quarter of each conversion idle in the alpha lane and
//! paid the packing, the move out and the store per pixel (26 instructions
//! a pixel in the band's loop). Four at a time, `1 - A` is one operation
//! for four pixels, and the 8-bit words are assembled from the channels'
//! integer lanes by shifts (each in `0..=255` after the clamp and the
//! rounding) and stored as 16 bytes. Each lane sees the very operations of
//! [`Px::lerp`] and [`Px::display`], so the bits are the same; tests check
//! it per pixel. The band transposes its top and bottom blends to quads
//! once per tile column; every row of the band reads them.
//!
//! [`Oct`] is eight pixels channel-major in AVX2 registers, for CPUs that
//! have them ([`Isa`](super::cpu::Isa), found once per renderer): the
//! band's display rows then blend and convert eight pixels per
//! instruction, half the instructions of the quads. AVX2 is not in the
//! x86-64 baseline, so its operations are `#[target_feature]` functions,
//! callable only with an [`Avx2`](super::cpu::Avx2) token.
//! The operations are those of [`Quad`] lane by lane (the 256-bit forms of
//! the same instructions: no fused multiply-add, the same roundings and
//! the same NaN rule of `maxps`), so the bits are the same; tests check
//! the two against each other and against `display_rgba8`.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// One pixel's `(R, G, B, A)` in a register (module doc).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Px(__m128);

/// One pixel's `(R, G, B, A)` (module doc; no SIMD on this target).
#[cfg(not(target_arch = "x86_64"))]
#[derive(Clone, Copy)]
pub(crate) struct Px([f32; 4]);

#[cfg(target_arch = "x86_64")]
impl Px {
    /// The pixel `v`.
    #[inline(always)]
    pub(crate) fn load(v: &[f32; 4]) -> Px {
        // SAFETY: SSE2 is in the x86-64 baseline; the load reads the four
        // `f32`s of `v`.
        Px(unsafe { _mm_loadu_ps(v.as_ptr()) })
    }

    /// `x` in every channel.
    #[inline(always)]
    pub(crate) fn splat(x: f32) -> Px {
        // SAFETY: SSE2 is in the x86-64 baseline.
        Px(unsafe { _mm_set1_ps(x) })
    }

    /// Write the pixel to `out`.
    #[inline(always)]
    pub(crate) fn store(self, out: &mut [f32; 4]) {
        // SAFETY: SSE2 is in the x86-64 baseline; the store writes the
        // four `f32`s of `out`.
        unsafe { _mm_storeu_ps(out.as_mut_ptr(), self.0) }
    }

    /// `self - o`, per channel.
    #[inline(always)]
    pub(crate) fn sub(self, o: Px) -> Px {
        // SAFETY: SSE2 is in the x86-64 baseline.
        Px(unsafe { _mm_sub_ps(self.0, o.0) })
    }

    /// `self + d * f`, per channel (two roundings, as the scalar code).
    #[inline(always)]
    pub(crate) fn lerp(self, d: Px, f: Px) -> Px {
        // SAFETY: SSE2 is in the x86-64 baseline.
        Px(unsafe { _mm_add_ps(self.0, _mm_mul_ps(d.0, f.0)) })
    }

    /// The 8-bit display value over `bg` (0 in the alpha lane): bit for
    /// bit [`display_rgba8`](super::metrics::display_rgba8) (module doc).
    #[inline(always)]
    pub(crate) fn display(self, bg: Px) -> [u8; 4] {
        // SAFETY: SSE2 is in the x86-64 baseline; register operations only.
        let word = unsafe {
            let p = self.0;
            let a = _mm_shuffle_ps::<0xFF>(p, p);
            // c + (1 - A) bg
            let one = _mm_set1_ps(1.0);
            let v = _mm_add_ps(p, _mm_mul_ps(_mm_sub_ps(one, a), bg.0));
            // Clamp to [0, 1]: a NaN or -0 becomes +0, which rounds as
            // they do (`maxps` returns its second operand on a NaN).
            let v = _mm_min_ps(_mm_max_ps(v, _mm_setzero_ps()), one);
            let x = _mm_mul_ps(v, _mm_set1_ps(255.0));
            // floor(x + 0.5) = t + (x - t >= 0.5), t = trunc(x) (module doc).
            let t = _mm_cvttps_epi32(x);
            let up = _mm_cmpge_ps(_mm_sub_ps(x, _mm_cvtepi32_ps(t)), _mm_set1_ps(0.5));
            // The mask is -1 where the fraction rounds up.
            let n = _mm_sub_epi32(t, _mm_castps_si128(up));
            let bytes = _mm_packus_epi16(_mm_packs_epi32(n, n), _mm_setzero_si128());
            _mm_cvtsi128_si32(bytes) as u32
        };
        let [r, g, b, _] = word.to_le_bytes();
        [r, g, b, 255]
    }
}

/// Four pixels, channel-major (module doc): lane `k` of channel `c` is
/// channel `c` of pixel `k`.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Quad([__m128; 4]);

/// Four pixels (no SIMD on this target: pixel-major, each a [`Px`]).
#[cfg(not(target_arch = "x86_64"))]
#[derive(Clone, Copy)]
pub(crate) struct Quad([Px; 4]);

#[cfg(target_arch = "x86_64")]
impl Quad {
    /// Pixels `p[0..4]` (`p` holds at least four).
    #[inline(always)]
    pub(crate) fn from_pixels(p: &[Px; 4]) -> Quad {
        // SAFETY: SSE2 is in the x86-64 baseline; register operations only.
        // A 4x4 transpose: rows are pixels, columns channels.
        unsafe {
            let t0 = _mm_unpacklo_ps(p[0].0, p[1].0);
            let t1 = _mm_unpacklo_ps(p[2].0, p[3].0);
            let t2 = _mm_unpackhi_ps(p[0].0, p[1].0);
            let t3 = _mm_unpackhi_ps(p[2].0, p[3].0);
            Quad([
                _mm_movelh_ps(t0, t1),
                _mm_movehl_ps(t1, t0),
                _mm_movelh_ps(t2, t3),
                _mm_movehl_ps(t3, t2),
            ])
        }
    }

    /// `self + d * f`, per pixel and channel: [`Px::lerp`] of each pixel.
    #[inline(always)]
    pub(crate) fn lerp(self, d: Quad, f: Px) -> Quad {
        // SAFETY: SSE2 is in the x86-64 baseline.
        Quad([0, 1, 2, 3].map(|c| unsafe { _mm_add_ps(self.0[c], _mm_mul_ps(d.0[c], f.0)) }))
    }

    /// The four pixels' 8-bit display values over `bg` (a quad of the
    /// background pixel) into `out`: bit for bit [`Px::display`] of each,
    /// the same operations lane by lane.
    #[inline(always)]
    pub(crate) fn display(self, bg: &Quad, out: &mut [[u8; 4]; 4]) {
        // SAFETY: SSE2 is in the x86-64 baseline; the store writes the 16
        // bytes of `out`.
        unsafe {
            let one = _mm_set1_ps(1.0);
            let ia = _mm_sub_ps(one, self.0[3]);
            let ch = |c: usize| {
                let v = _mm_add_ps(self.0[c], _mm_mul_ps(ia, bg.0[c]));
                let v = _mm_min_ps(_mm_max_ps(v, _mm_setzero_ps()), one);
                let x = _mm_mul_ps(v, _mm_set1_ps(255.0));
                let t = _mm_cvttps_epi32(x);
                let up = _mm_cmpge_ps(_mm_sub_ps(x, _mm_cvtepi32_ps(t)), _mm_set1_ps(0.5));
                _mm_sub_epi32(t, _mm_castps_si128(up))
            };
            // Each channel's lanes are integers in 0..=255, so a pixel's
            // little-endian word is `r | g << 8 | b << 16 | 255 << 24`.
            let (r, g, b) = (
                ch(0),
                _mm_slli_epi32::<8>(ch(1)),
                _mm_slli_epi32::<16>(ch(2)),
            );
            let alpha = _mm_set1_epi32(0xFF00_0000_u32 as i32);
            let u = _mm_or_si128(_mm_or_si128(r, g), _mm_or_si128(b, alpha));
            _mm_storeu_si128(out.as_mut_ptr().cast::<__m128i>(), u);
        }
    }
}

/// Eight pixels, channel-major in AVX2 registers (module doc): lane `k`
/// of channel `c` is channel `c` of pixel `k`.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Oct([__m256; 4]);

#[cfg(target_arch = "x86_64")]
impl Oct {
    /// Pixels `lo` then `hi`.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn from_quads(lo: &Quad, hi: &Quad) -> Oct {
        // Written out, not an array `map`: its closure is a function of its
        // own without AVX, which the intrinsics would not inline into.
        let c = |k: usize| _mm256_set_m128(hi.0[k], lo.0[k]);
        Oct([c(0), c(1), c(2), c(3)])
    }

    /// `self + d * f`, per pixel and channel: [`Quad::lerp`] of each half.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn lerp(self, d: Oct, f: Px) -> Oct {
        let f = _mm256_broadcastss_ps(f.0);
        let c = |k: usize| _mm256_add_ps(self.0[k], _mm256_mul_ps(d.0[k], f));
        Oct([c(0), c(1), c(2), c(3)])
    }

    /// The eight pixels' 8-bit display values over `bg` (eight of the
    /// background pixel) into `out`: [`Quad::display`] of each half.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn display(self, bg: &Oct, out: &mut [[u8; 4]; 8]) {
        let one = _mm256_set1_ps(1.0);
        let ia = _mm256_sub_ps(one, self.0[3]);
        let ch = |c: usize| {
            let v = _mm256_add_ps(self.0[c], _mm256_mul_ps(ia, bg.0[c]));
            let v = _mm256_min_ps(_mm256_max_ps(v, _mm256_setzero_ps()), one);
            let x = _mm256_mul_ps(v, _mm256_set1_ps(255.0));
            let t = _mm256_cvttps_epi32(x);
            let frac = _mm256_sub_ps(x, _mm256_cvtepi32_ps(t));
            // `cmpge_ps`'s predicate: greater or equal, ordered.
            let up = _mm256_cmp_ps::<_CMP_GE_OS>(frac, _mm256_set1_ps(0.5));
            _mm256_sub_epi32(t, _mm256_castps_si256(up))
        };
        let (r, g, b) = (
            ch(0),
            _mm256_slli_epi32::<8>(ch(1)),
            _mm256_slli_epi32::<16>(ch(2)),
        );
        let alpha = _mm256_set1_epi32(0xFF00_0000_u32 as i32);
        let u = _mm256_or_si256(_mm256_or_si256(r, g), _mm256_or_si256(b, alpha));
        // SAFETY: the store writes the 32 bytes of `out`.
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast::<__m256i>(), u) }
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl Quad {
    /// Pixels `p[0..4]`.
    #[inline(always)]
    pub(crate) fn from_pixels(p: &[Px; 4]) -> Quad {
        Quad(*p)
    }

    /// `self + d * f`, per pixel and channel.
    #[inline(always)]
    pub(crate) fn lerp(self, d: Quad, f: Px) -> Quad {
        Quad([0, 1, 2, 3].map(|k| self.0[k].lerp(d.0[k], f)))
    }

    /// The four pixels' 8-bit display values over `bg` into `out`.
    #[inline(always)]
    pub(crate) fn display(self, bg: &Quad, out: &mut [[u8; 4]; 4]) {
        for (o, p) in out.iter_mut().zip(self.0) {
            *o = p.display(bg.0[0]);
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl Px {
    /// The pixel `v`.
    #[inline(always)]
    pub(crate) fn load(v: &[f32; 4]) -> Px {
        Px(*v)
    }

    /// `x` in every channel.
    #[inline(always)]
    pub(crate) fn splat(x: f32) -> Px {
        Px([x; 4])
    }

    /// Write the pixel to `out`.
    #[inline(always)]
    pub(crate) fn store(self, out: &mut [f32; 4]) {
        *out = self.0;
    }

    /// `self - o`, per channel.
    #[inline(always)]
    pub(crate) fn sub(self, o: Px) -> Px {
        Px([0, 1, 2, 3].map(|c| self.0[c] - o.0[c]))
    }

    /// `self + d * f`, per channel.
    #[inline(always)]
    pub(crate) fn lerp(self, d: Px, f: Px) -> Px {
        Px([0, 1, 2, 3].map(|c| self.0[c] + d.0[c] * f.0[c]))
    }

    /// The 8-bit display value over `bg` (0 in the alpha lane).
    #[inline(always)]
    pub(crate) fn display(self, bg: Px) -> [u8; 4] {
        super::metrics::display_rgba8(self.0, [bg.0[0], bg.0[1], bg.0[2]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::cpu::Isa;
    use crate::render::metrics::display_rgba8;

    fn check(px: [f32; 4], bg: [f32; 3]) {
        let got = Px::load(&px).display(Px::load(&[bg[0], bg[1], bg[2], 0.0]));
        assert_eq!(got, display_rgba8(px, bg), "{px:?} over {bg:?}");
    }

    #[test]
    fn display_rounds_as_display_rgba8_at_every_half_step() {
        // Every value whose 255 v lies at, just below and just above each
        // k + 1/2 (where half-up and other roundings differ), the ends,
        // tiny, negative, huge and non-finite values, over black and grey.
        let mut vs = vec![0.0f32, -0.0, 1.0, 1e-30, -1e-30, 2.0, -3.0, f32::NAN];
        vs.extend([f32::INFINITY, f32::NEG_INFINITY, f32::MIN_POSITIVE, 1e-45]);
        for k in 0..=255u32 {
            let v = (k as f32 + 0.5) / 255.0;
            vs.extend([v, v.next_down(), v.next_up(), k as f32 / 255.0]);
        }
        for &v in &vs {
            for a in [0.0, 0.25, 1.0, v] {
                for bg in [[0.0; 3], [0.5, 0.25, 1.0]] {
                    check([v, v * 0.5, 1.0 - v, a], bg);
                }
            }
        }
    }

    fn check_quad(px: [[f32; 4]; 4], bg: [f32; 3], d: [[f32; 4]; 4], f: f32) {
        let bgp = Px::load(&[bg[0], bg[1], bg[2], 0.0]);
        let q = Quad::from_pixels(&px.map(|p| Px::load(&p)));
        let mut got = [[0u8; 4]; 4];
        q.display(&Quad::from_pixels(&[bgp; 4]), &mut got);
        assert_eq!(got, px.map(|p| display_rgba8(p, bg)), "{px:?} over {bg:?}");
        let l = q.lerp(Quad::from_pixels(&d.map(|p| Px::load(&p))), Px::splat(f));
        l.display(&Quad::from_pixels(&[bgp; 4]), &mut got);
        let want = [0, 1, 2, 3].map(|k| {
            let mut v = [0.0f32; 4];
            Px::load(&px[k])
                .lerp(Px::load(&d[k]), Px::splat(f))
                .store(&mut v);
            display_rgba8(v, bg)
        });
        assert_eq!(got, want, "{px:?} + {d:?} * {f}");
    }

    #[test]
    fn quad_display_is_display_rgba8_per_pixel_at_every_half_step() {
        // The values of `display_rounds_as_display_rgba8_at_every_half_step`,
        // four at a time in every channel and pixel position.
        let mut vs = vec![0.0f32, -0.0, 1.0, 1e-30, 2.0, -3.0, f32::NAN, f32::INFINITY];
        for k in 0..=255u32 {
            let v = (k as f32 + 0.5) / 255.0;
            vs.extend([v, v.next_down(), v.next_up()]);
        }
        for (n, w) in vs.windows(4).enumerate() {
            let px = [0, 1, 2, 3].map(|k| [w[k], w[(k + 1) % 4], w[(k + 2) % 4], w[(k + n) % 4]]);
            let d = px.map(|p| p.map(|x| x * 0.5));
            for bg in [[0.0; 3], [0.5, 0.25, 1.0]] {
                check_quad(px, bg, d, 0.375);
            }
        }
    }

    /// Eight pixels through [`Oct`] are the two quads through [`Quad`], bit
    /// for bit, blend and display (when this CPU has AVX2).
    #[cfg(target_arch = "x86_64")]
    fn check_oct(px: [[f32; 4]; 8], d: [[f32; 4]; 8], f: f32, bg: [f32; 3]) {
        let Isa::Avx2(_) = Isa::detect() else {
            return;
        };
        let bgp = Px::load(&[bg[0], bg[1], bg[2], 0.0]);
        let bg4 = Quad::from_pixels(&[bgp; 4]);
        let quad = |a: &[[f32; 4]; 8], k: usize| {
            Quad::from_pixels(&[0, 1, 2, 3].map(|i| Px::load(&a[4 * k + i])))
        };
        let mut want = [[0u8; 4]; 8];
        for k in 0..2 {
            let mut half = [[0u8; 4]; 4];
            quad(&px, k)
                .lerp(quad(&d, k), Px::splat(f))
                .display(&bg4, &mut half);
            want[4 * k..4 * k + 4].copy_from_slice(&half);
        }
        let mut got = [[0u8; 4]; 8];
        // SAFETY: `detect` found AVX2.
        unsafe {
            let o = Oct::from_quads(&quad(&px, 0), &quad(&px, 1));
            let od = Oct::from_quads(&quad(&d, 0), &quad(&d, 1));
            o.lerp(od, Px::splat(f))
                .display(&Oct::from_quads(&bg4, &bg4), &mut got);
        }
        assert_eq!(got, want, "{px:?} + {d:?} * {f} over {bg:?}");
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn oct_display_is_quad_display_at_every_half_step() {
        if Isa::detect() == Isa::Baseline {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        let mut vs = vec![0.0f32, -0.0, 1.0, 1e-30, 2.0, -3.0, f32::NAN, f32::INFINITY];
        for k in 0..=255u32 {
            let v = (k as f32 + 0.5) / 255.0;
            vs.extend([v, v.next_down(), v.next_up()]);
        }
        for (n, w) in vs.windows(8).enumerate() {
            let px = [0, 1, 2, 3, 4, 5, 6, 7]
                .map(|k| [w[k], w[(k + 1) % 8], w[(k + 2) % 8], w[(k + n) % 8]]);
            let d = px.map(|p| p.map(|x| x * 0.5));
            for bg in [[0.0; 3], [0.5, 0.25, 1.0]] {
                check_oct(px, d, 0.0, bg);
                check_oct(px, d, 0.375, bg);
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn display_is_display_rgba8(
            c in proptest::array::uniform4(proptest::num::f32::ANY),
            bg in proptest::array::uniform3(0.0f32..=1.0),
        ) {
            check(c, bg);
        }

        #[test]
        fn quad_display_and_lerp_are_those_of_each_pixel(
            px in proptest::array::uniform4(proptest::array::uniform4(proptest::num::f32::ANY)),
            d in proptest::array::uniform4(proptest::array::uniform4(-1e3f32..1e3)),
            bg in proptest::array::uniform3(0.0f32..=1.0),
            f in 0.0f32..=1.0,
        ) {
            check_quad(px, bg, d, f);
        }

        #[cfg(target_arch = "x86_64")]
        #[test]
        fn oct_display_and_lerp_are_those_of_the_quads(
            px in proptest::array::uniform8(proptest::array::uniform4(proptest::num::f32::ANY)),
            d in proptest::array::uniform8(proptest::array::uniform4(-1e3f32..1e3)),
            bg in proptest::array::uniform3(0.0f32..=1.0),
            f in 0.0f32..=1.0,
        ) {
            check_oct(px, d, f, bg);
        }

        #[test]
        fn lerp_and_sub_are_the_scalar_operations(
            a in proptest::array::uniform4(-1e3f32..1e3),
            d in proptest::array::uniform4(-1e3f32..1e3),
            f in 0.0f32..=1.0,
        ) {
            let mut got = [0.0f32; 4];
            Px::load(&a).lerp(Px::load(&d).sub(Px::load(&a)), Px::splat(f)).store(&mut got);
            let want = [0, 1, 2, 3].map(|c| a[c] + (d[c] - a[c]) * f);
            proptest::prop_assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits));
        }
    }
}
