//! Axes: linear and logarithmic maps from data to pixels, and tick values
//! a reader can add up (1, 2 or 5 times a power of ten).

/// A linear map from a data interval `[d0, d1]` to a pixel interval
/// `[r0, r1]` (r1 < r0 for a y axis pointing up).
#[derive(Clone, Copy, Debug)]
pub struct Scale {
    /// Data start.
    pub d0: f64,
    /// Data end.
    pub d1: f64,
    /// Pixel of `d0`.
    pub r0: f64,
    /// Pixel of `d1`.
    pub r1: f64,
}

impl Scale {
    /// The pixel of data value `v` (the interval's start when it is empty).
    pub fn map(&self, v: f64) -> f64 {
        if self.d1 == self.d0 {
            return self.r0;
        }
        self.r0 + (v - self.d0) / (self.d1 - self.d0) * (self.r1 - self.r0)
    }
}

/// A logarithmic map: a [`Scale`] over the base-10 logarithm of positive
/// data, so equal ratios take equal lengths.
#[derive(Clone, Copy, Debug)]
pub struct LogScale(Scale);

impl LogScale {
    /// Data `[d0, d1]` (both positive) onto pixels `[r0, r1]`.
    pub fn new(d0: f64, d1: f64, r0: f64, r1: f64) -> LogScale {
        LogScale(Scale {
            d0: d0.log10(),
            d1: d1.log10(),
            r0,
            r1,
        })
    }

    /// The pixel of data value `v > 0`.
    pub fn map(&self, v: f64) -> f64 {
        self.0.map(v.log10())
    }

    /// Tick values inside the data interval: 1, 2 and 5 times each power
    /// of ten when the interval spans at most three decades, the powers of
    /// ten alone when it spans more. Empty for an interval that is not
    /// positive.
    pub fn ticks(&self) -> Vec<f64> {
        let (lo, hi) = (self.0.d0.min(self.0.d1), self.0.d0.max(self.0.d1));
        if !(lo.is_finite() && hi.is_finite()) {
            return Vec::new();
        }
        let mantissas: &[f64] = if hi - lo > 3.0 {
            &[1.0]
        } else {
            &[1.0, 2.0, 5.0]
        };
        let mut out = Vec::new();
        for k in (lo.floor() as i32)..=(hi.ceil() as i32) {
            for &m in mantissas {
                let v = m * 10f64.powi(k);
                let l = v.log10();
                if l >= lo - 1e-9 && l <= hi + 1e-9 {
                    out.push(v);
                }
            }
        }
        out
    }
}

/// The tick step for an axis from 0 to `top`: 1, 2 or 5 times a power of
/// ten, the smallest that needs at most `max_ticks` intervals.
pub fn nice_step(top: f64, max_ticks: usize) -> f64 {
    if !(top.is_finite() && top > 0.0) {
        return 1.0;
    }
    let raw = top / max_ticks.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0] {
        if m * mag >= raw * (1.0 - 1e-12) {
            return m * mag;
        }
    }
    10.0 * mag
}

/// Ticks 0, step, 2 step, ... up to the first multiple of the step at or
/// above `top` (so the last tick covers the data).
pub fn ticks(top: f64, max_ticks: usize) -> Vec<f64> {
    let step = nice_step(top, max_ticks);
    let n = if top > 0.0 && top.is_finite() {
        ((top / step) - 1e-9).ceil().max(1.0) as usize
    } else {
        1
    };
    (0..=n).map(|i| i as f64 * step).collect()
}

/// A tick label with as many decimals as the step needs.
pub fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10()).ceil().max(0.0) as usize
    };
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_1_2_5_and_cover() {
        assert_eq!(nice_step(10.0, 5), 2.0);
        assert_eq!(nice_step(33.3, 6), 10.0);
        assert_eq!(nice_step(0.7, 7), 0.1);
        assert_eq!(nice_step(120.0, 10), 20.0);
        assert_eq!(nice_step(0.0, 5), 1.0);
        assert_eq!(nice_step(f64::NAN, 5), 1.0);
        // Against the definition: for many tops, the step is m * 10^k with
        // m in {1, 2, 5}, at most max intervals cover the top, and the next
        // smaller nice step would need more.
        let mut top = 0.013;
        while top < 1e5 {
            for max in [3, 6, 10] {
                let s = nice_step(top, max);
                let k = s.log10().floor();
                let m = s / 10f64.powf(k);
                assert!(
                    [1.0, 2.0, 5.0].iter().any(|x| (m - x).abs() < 1e-9),
                    "{top} {max}: {s}"
                );
                assert!(top / s <= max as f64 + 1e-9, "{top} {max}: {s}");
                let smaller = match m.round() as i32 {
                    1 => 0.5 * s,
                    2 => 0.5 * s,
                    _ => 0.4 * s,
                };
                assert!(top / smaller > max as f64 - 1e-9, "{top} {max}: {s}");
            }
            top *= 1.37;
        }
    }

    #[test]
    fn ticks_start_at_zero_and_end_at_or_above_top() {
        assert_eq!(ticks(10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks(35.0, 6), vec![0.0, 10.0, 20.0, 30.0, 40.0]);
        assert_eq!(ticks(0.0, 5), vec![0.0, 1.0]);
        for top in [0.3, 1.0, 7.7, 33.3, 99.9, 1234.5] {
            let t = ticks(top, 6);
            let step = t[1] - t[0];
            assert_eq!(t[0], 0.0);
            assert!(*t.last().unwrap() >= top - 1e-9, "{top}: {t:?}");
            assert!(t[t.len() - 2] < top, "{top}: {t:?}");
            assert!(t.windows(2).all(|w| (w[1] - w[0] - step).abs() < 1e-9));
        }
        assert_eq!(tick_label(20.0, 10.0), "20");
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
        assert_eq!(tick_label(0.05, 0.05), "0.05");
    }

    #[test]
    fn scales_map_ends_and_midpoints() {
        let scale = |d0, d1, r0, r1| Scale { d0, d1, r0, r1 };
        let y = scale(0.0, 40.0, 258.0, 34.0);
        assert_eq!(y.map(0.0), 258.0);
        assert_eq!(y.map(40.0), 34.0);
        assert_eq!(y.map(20.0), 146.0);
        // An empty data interval maps to the start.
        assert_eq!(scale(1.0, 1.0, 5.0, 9.0).map(1.0), 5.0);
    }

    #[test]
    fn log_scales_give_ratios_equal_lengths() {
        let x = LogScale::new(1.0, 1000.0, 100.0, 400.0);
        assert!((x.map(1.0) - 100.0).abs() < 1e-9);
        assert!((x.map(1000.0) - 400.0).abs() < 1e-9);
        assert!((x.map(10.0) - 200.0).abs() < 1e-9);
        assert!((x.map(6.0) - x.map(3.0) - (x.map(200.0) - x.map(100.0))).abs() < 1e-9);
    }

    #[test]
    fn log_ticks_are_1_2_5_inside_the_interval() {
        let close = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9 * y)
        };
        let cases: [((f64, f64), &[f64]); 3] = [
            ((1.6, 86.0), &[2.0, 5.0, 10.0, 20.0, 50.0]),
            (
                (0.5, 200.0),
                &[0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0],
            ),
            // Over more than three decades: the powers of ten only.
            ((0.05, 900.0), &[0.1, 1.0, 10.0, 100.0]),
        ];
        for ((lo, hi), want) in cases {
            let t = LogScale::new(lo, hi, 0.0, 1.0).ticks();
            assert!(close(&t, want), "{lo} {hi}: {t:?}");
        }
        assert!(LogScale::new(0.0, 1.0, 0.0, 1.0).ticks().is_empty());
    }
}
