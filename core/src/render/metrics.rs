//! Image error against the exact image: one function for tests, benches and
//! the host.
//!
//! Errors are measured on what a user sees: the displayed value
//! `P = C + (1 - A) background`, clamped to `[0, 1]` (the image model). The
//! paper reports the mean absolute error per RGB channel as a percentage of
//! full scale (e.g. 3.53%, 2.43%, 23.38%); [`ImageError::mae`] is that
//! fraction.

/// Display value of a raw `(C, A)` pixel over `bg`, clamped to `[0, 1]`.
#[inline]
pub fn display(px: [f32; 4], bg: [f32; 3]) -> [f32; 3] {
    let f = |c: f32, b: f32| (c + (1.0 - px[3]) * b).clamp(0.0, 1.0);
    [f(px[0], bg[0]), f(px[1], bg[1]), f(px[2], bg[2])]
}

/// 8-bit display value, as PNG output writes it: `round(255 * P)`.
#[inline]
pub fn display8(px: [f32; 4], bg: [f32; 3]) -> [u8; 3] {
    display(px, bg).map(round255)
}

/// 8-bit display value with an opaque alpha, `[r, g, b, 255]`: what
/// [`Renderer::display_image`](super::Renderer::display_image) holds.
#[inline]
pub fn display_rgba8(px: [f32; 4], bg: [f32; 3]) -> [u8; 4] {
    let [r, g, b] = display8(px, bg);
    [r, g, b, 255]
}

/// `(255 v).round() as u8` for `v` in `[0, 1]` (or NaN), without a call to
/// `roundf` (x86-64 has no rounding instruction in its baseline): for
/// `x = 255 v >= 0`, rounding half away from zero is `floor(x + 0.5)`, and
/// in f64 `x + 0.5` is exact wherever it decides the result (an f32 below
/// 256 has at most 24 significant bits; only a tiny `x` is inexact, and
/// its sum stays in `[0.5, 1)`); `as u8` truncates, which for a
/// non-negative value is the floor, and sends NaN to 0 as `round` does.
#[inline(always)]
fn round255(v: f32) -> u8 {
    (f64::from(v * 255.0) + 0.5) as u8
}

/// How far an image is from the exact one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImageError {
    /// Mean absolute error per RGB channel, as a fraction of full scale.
    pub mae: [f64; 3],
    /// Root mean square error over all channels, fraction of full scale.
    pub rmse: f64,
    /// Peak signal-to-noise ratio in dB (infinite for identical images).
    pub psnr: f64,
    /// Largest absolute channel difference, fraction of full scale.
    pub max: f64,
    /// Fraction of pixels whose 8-bit value differs by more than 2 levels in
    /// some channel.
    pub frac_over_2: f64,
    /// Pixels compared.
    pub pixels: usize,
}

/// Compare `approx` with `exact` (raw `(C, A)` pixels, same layout) as
/// displayed over `bg`.
///
/// ```
/// use tetcast_core::render::metrics::compare;
/// let exact = vec![[0.5f32, 0.5, 0.5, 1.0]; 4];
/// let mut approx = exact.clone();
/// approx[0] = [0.6, 0.5, 0.5, 1.0];
/// let e = compare(&exact, &approx, [0.0; 3]);
/// assert!((e.mae[0] - 0.025).abs() < 1e-6);
/// assert_eq!(e.mae[1], 0.0);
/// assert_eq!(e.frac_over_2, 0.25);
/// ```
pub fn compare(exact: &[[f32; 4]], approx: &[[f32; 4]], bg: [f32; 3]) -> ImageError {
    let n = exact.len().min(approx.len());
    if n == 0 {
        return ImageError::default();
    }
    let mut sum = [0.0f64; 3];
    let mut sq = 0.0f64;
    let mut max = 0.0f64;
    let mut over = 0usize;
    for (e, a) in exact[..n].iter().zip(&approx[..n]) {
        let (pe, pa) = (display(*e, bg), display(*a, bg));
        let (qe, qa) = (display8(*e, bg), display8(*a, bg));
        let mut off = false;
        for ch in 0..3 {
            let d = (pe[ch] as f64 - pa[ch] as f64).abs();
            sum[ch] += d;
            sq += d * d;
            max = max.max(d);
            off |= (qe[ch] as i32 - qa[ch] as i32).abs() > 2;
        }
        over += off as usize;
    }
    let rmse = (sq / (3 * n) as f64).sqrt();
    ImageError {
        mae: sum.map(|s| s / n as f64),
        rmse,
        psnr: if rmse > 0.0 {
            -20.0 * rmse.log10()
        } else {
            f64::INFINITY
        },
        max,
        frac_over_2: over as f64 / n as f64,
        pixels: n,
    }
}

impl std::fmt::Display for ImageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "mean abs RGB ({:.2}%, {:.2}%, {:.2}%), RMSE {:.4}, PSNR {:.1} dB, max {:.3}, {:.2}% of pixels off by > 2/255",
            self.mae[0] * 100.0,
            self.mae[1] * 100.0,
            self.mae[2] * 100.0,
            self.rmse,
            self.psnr,
            self.max,
            self.frac_over_2 * 100.0
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_have_no_error() {
        let a = vec![[0.1f32, 0.2, 0.3, 0.4]; 10];
        let e = compare(&a, &a, [1.0; 3]);
        assert_eq!(e.mae, [0.0; 3]);
        assert_eq!(e.psnr, f64::INFINITY);
        assert_eq!(e.frac_over_2, 0.0);
    }

    #[test]
    fn analytic_errors() {
        // Every pixel off by 0.1 in red: MAE 0.1, RMSE sqrt(0.01 / 3), max 0.1.
        let a = vec![[0.2f32, 0.0, 0.0, 1.0]; 8];
        let b = vec![[0.3f32, 0.0, 0.0, 1.0]; 8];
        let e = compare(&a, &b, [0.0; 3]);
        assert!((e.mae[0] - 0.1).abs() < 1e-6);
        assert!((e.rmse - (0.01f64 / 3.0).sqrt()).abs() < 1e-6);
        assert!((e.max - 0.1).abs() < 1e-6);
        assert_eq!(e.frac_over_2, 1.0);
        // The background shows through transparent pixels.
        assert_eq!(
            display([0.0, 0.0, 0.0, 0.0], [0.5, 0.25, 1.0]),
            [0.5, 0.25, 1.0]
        );
        assert_eq!(display8([0.0, 0.0, 0.0, 0.5], [1.0; 3]), [128; 3]);
        assert_eq!(
            display_rgba8([0.25, 0.5, 1.0, 1.0], [1.0; 3]),
            [64, 128, 255, 255]
        );
    }

    #[test]
    fn the_fast_rounding_is_rounding() {
        let truth = |v: f32| (v * 255.0).round() as u8;
        // Every f32 in [0, 1] on a stride, and the few ulps around each
        // value where 255 v is a half-integer (the ties and their
        // neighbours).
        let one = 1.0f32.to_bits();
        let strided = (0..=one).step_by(97).map(f32::from_bits);
        let ties = (0..255u32).flat_map(|k| {
            let t = ((k as f32 + 0.5) / 255.0).to_bits();
            (t - 16..=t + 16).map(f32::from_bits)
        });
        for v in strided.chain(ties).chain([0.0, 1.0, f32::NAN]) {
            assert_eq!(round255(v), truth(v), "{v:e}");
        }
    }
}
