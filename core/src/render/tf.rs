//! The image model's piecewise-linear transfer function.
//!
//! Stored as structure-of-arrays over its breakpoints: the integrator splits
//! every segment at breakpoints, so it needs `s` alone in a tight array, and
//! colour and extinction only at the few points it lands on.

use serde::Deserialize;

/// Errors from building a transfer function.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TfError {
    /// The JSON did not parse.
    #[error("transfer function JSON: {0}")]
    Json(String),
    /// No points.
    #[error("transfer function has no points")]
    Empty,
    /// Scalars must increase strictly.
    #[error("transfer function point {index}: s = {s} is not greater than the previous point's")]
    NotIncreasing {
        /// Point index.
        index: usize,
        /// Its scalar.
        s: f64,
    },
    /// `opacity_unit_distance` is not a positive number.
    #[error("opacity_unit_distance must be a positive number, got {0}")]
    UnitDistance(f64),
    /// A value out of range.
    #[error("transfer function point {index}: {what}")]
    Value {
        /// Point index.
        index: usize,
        /// What is wrong.
        what: String,
    },
}

/// The JSON as written: its two fields and no other (a misspelt
/// `opacity_unit_distance` is an error, not a different function), points as
/// lists so that a wrong length is named.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TfJson {
    points: Vec<Vec<f64>>,
    #[serde(default)]
    opacity_unit_distance: Option<f64>,
}

/// A piecewise-linear map from scalar to emitted colour and extinction.
#[derive(Clone, Debug, PartialEq)]
pub struct TransferFunction {
    /// Breakpoint scalars, strictly increasing.
    pub s: Vec<f64>,
    /// Emitted colour at each breakpoint.
    pub rgb: Vec<[f64; 3]>,
    /// Extinction per world unit at each breakpoint (after any opacity
    /// conversion).
    pub tau: Vec<f64>,
    /// One record per piece `k` in `0..=len()` (see [`Self::piece`]), so a
    /// lookup and an evaluation are one bounds-checked load.
    rec: Vec<PieceRec>,
}

/// Piece `k` of a transfer function: the scalars `lo <= s < hi` it holds
/// (`s[k-1]`, `s[k]`, infinite at the ends) and its linear colour and
/// extinction `c0 + dc w`, `tau0 + dtau w` with `w = (s - lo) inv_width`.
/// The two end pieces are constant (`inv_width = 0`); `w` is clamped at 0
/// there, which also maps a non-finite scalar to the first point's value, as
/// the scan of [`TransferFunction::piece`] does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceRec {
    /// Lowest scalar of the piece.
    pub lo: f64,
    /// First scalar above the piece.
    pub hi: f64,
    /// `1 / (hi - lo)`, 0 on the end pieces.
    pub inv_width: f64,
    /// Colour at `lo`.
    pub c0: [f64; 3],
    /// Colour change over the piece.
    pub dc: [f64; 3],
    /// Extinction at `lo`.
    pub tau0: f64,
    /// Extinction change over the piece.
    pub dtau: f64,
    /// The run of consecutive pieces with zero extinction throughout that
    /// this piece belongs to ([`ClearRun`]): a segment whose two ends lie in
    /// one run crosses empty space.
    pub clear: ClearRun,
}

/// Which run of zero-extinction pieces a piece belongs to, if any: pieces
/// `k` whose extinction is zero at both ends, numbered by maximal run of
/// consecutive such pieces. Two ends of a segment in the same run mean the
/// whole scalar range between them has zero extinction (the scalar is
/// continuous along a segment, so it passes only through pieces between
/// the two), which the emission-absorption kernel skips with one compare.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClearRun(u32);

impl ClearRun {
    /// Not in a run: some extinction in the piece.
    pub const NONE: ClearRun = ClearRun(u32::MAX);

    /// Whether two pieces lie in one run of zero extinction.
    #[inline(always)]
    pub fn same_run(self, other: ClearRun) -> bool {
        self == other && self != Self::NONE
    }
}

impl PieceRec {
    /// Colour and extinction at `s` in this piece.
    #[inline(always)]
    pub fn eval(&self, s: f64) -> ([f64; 3], f64) {
        let w = self.coord(s);
        (
            [
                self.c0[0] + self.dc[0] * w,
                self.c0[1] + self.dc[1] * w,
                self.c0[2] + self.dc[2] * w,
            ],
            self.tau0 + self.dtau * w,
        )
    }

    /// Whether `s` lies in this piece.
    #[inline(always)]
    pub fn holds(&self, s: f64) -> bool {
        s >= self.lo && s < self.hi
    }

    /// The piece's own coordinate `w` of `s` in `[0, 1]` (0 on the end
    /// pieces, and for non-finite `s` there), as [`Self::eval`] takes it.
    #[inline(always)]
    pub fn coord(&self, s: f64) -> f64 {
        // Also takes NaN (an infinite `s` on an end piece) to 0; written as
        // a select so it is one `maxsd`.
        let w = (s - self.lo) * self.inv_width;
        if w > 0.0 {
            w
        } else {
            0.0
        }
    }

    /// Extinction at piece coordinate `w` ([`Self::coord`]).
    #[inline(always)]
    pub fn tau_at(&self, w: f64) -> f64 {
        self.tau0 + self.dtau * w
    }
}

impl TransferFunction {
    /// Parse the spec's JSON, converting opacities when
    /// `opacity_unit_distance` is given.
    pub fn from_json(text: &str) -> Result<Self, TfError> {
        let j: TfJson = serde_json::from_str(text).map_err(|e| TfError::Json(e.to_string()))?;
        let mut pts = Vec::with_capacity(j.points.len());
        for (index, p) in j.points.iter().enumerate() {
            match **p {
                [s, r, g, b, tau] => pts.push([s, r, g, b, tau]),
                _ => {
                    return Err(TfError::Value {
                        index,
                        what: format!("has {} numbers; a point is [s, r, g, b, tau]", p.len()),
                    })
                }
            }
        }
        if let Some(d) = j.opacity_unit_distance {
            if !(d > 0.0 && d.is_finite()) {
                return Err(TfError::UnitDistance(d));
            }
            for (i, p) in pts.iter_mut().enumerate() {
                if !(0.0..1.0).contains(&p[4]) {
                    return Err(TfError::Value {
                        index: i,
                        what: format!("opacity {} is not in [0, 1)", p[4]),
                    });
                }
                p[4] = -(1.0 - p[4]).ln() / d;
            }
        }
        Self::from_points(&pts)
    }

    /// Build from `[s, r, g, b, tau]` points.
    pub fn from_points(points: &[[f64; 5]]) -> Result<Self, TfError> {
        if points.is_empty() {
            return Err(TfError::Empty);
        }
        for (i, p) in points.iter().enumerate() {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(TfError::Value {
                    index: i,
                    what: "non-finite value".into(),
                });
            }
            if i > 0 && p[0] <= points[i - 1][0] {
                return Err(TfError::NotIncreasing { index: i, s: p[0] });
            }
            if p[1..4].iter().any(|c| !(0.0..=1.0).contains(c)) {
                return Err(TfError::Value {
                    index: i,
                    what: "colour outside [0, 1]".into(),
                });
            }
            if p[4] < 0.0 {
                return Err(TfError::Value {
                    index: i,
                    what: format!("negative extinction {}", p[4]),
                });
            }
        }
        Ok(Self::build(points))
    }

    fn build(points: &[[f64; 5]]) -> Self {
        let s: Vec<f64> = points.iter().map(|p| p[0]).collect();
        let rgb: Vec<[f64; 3]> = points.iter().map(|p| [p[1], p[2], p[3]]).collect();
        let tau: Vec<f64> = points.iter().map(|p| p[4]).collect();
        let n = s.len();
        let mut runs = 0u32;
        let mut prev_clear = false;
        let rec = (0..=n)
            .map(|k| {
                let (a, b) = (k.saturating_sub(1), k.min(n - 1));
                let inner = k > 0 && k < n;
                PieceRec {
                    lo: if k == 0 { f64::NEG_INFINITY } else { s[k - 1] },
                    hi: if k == n { f64::INFINITY } else { s[k] },
                    inv_width: if inner { 1.0 / (s[k] - s[k - 1]) } else { 0.0 },
                    c0: rgb[a],
                    dc: if inner {
                        [
                            rgb[b][0] - rgb[a][0],
                            rgb[b][1] - rgb[a][1],
                            rgb[b][2] - rgb[a][2],
                        ]
                    } else {
                        [0.0; 3]
                    },
                    tau0: tau[a],
                    dtau: if inner { tau[b] - tau[a] } else { 0.0 },
                    clear: if tau[a] == 0.0 && tau[b] == 0.0 {
                        if !prev_clear {
                            runs += 1;
                        }
                        prev_clear = true;
                        ClearRun(runs - 1)
                    } else {
                        prev_clear = false;
                        ClearRun::NONE
                    },
                }
            })
            .collect();
        TransferFunction { s, rgb, tau, rec }
    }

    /// A default for a field with range `[lo, hi]` on a mesh of bounding-box
    /// diagonal `diag`: a blue-to-red ramp whose extinction rises with the
    /// scalar, scaled so a ray crossing half the diagonal at the top value
    /// accumulates an optical depth of about 6.
    pub fn auto(lo: f64, hi: f64, diag: f64) -> Self {
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, lo + 0.5)
        };
        // Scaled by the mesh's own size however small (a mesh 1e-30 across
        // is not black); a box of no or no finite size gets unit scale.
        let k = 12.0
            / if diag > 0.0 && diag.is_finite() {
                diag
            } else {
                1.0
            };
        let at = |f: f64| lo + (hi - lo) * f;
        let pts = [
            [at(0.0), 0.20, 0.35, 1.00, 0.02 * k],
            [at(0.25), 0.15, 0.85, 1.00, 0.12 * k],
            [at(0.5), 0.40, 1.00, 0.35, 0.30 * k],
            [at(0.75), 1.00, 0.85, 0.15, 0.60 * k],
            [at(1.0), 1.00, 0.25, 0.10, 1.00 * k],
        ];
        // The points are valid by construction.
        Self::build(&pts)
    }

    /// A default for a field's `values` on a mesh of diagonal `diag`: the
    /// ramp of [`Self::auto`] over the field's 1st to 99th percentile, so
    /// that a few extreme vertices (a stagnation point, a wall value) do not
    /// squeeze the interesting range into one colour.
    pub fn auto_from_values(values: &[f32], diag: f64) -> Self {
        let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Self::auto(0.0, 1.0, diag);
        }
        let n = v.len();
        let lo_i = n / 100;
        let hi_i = (n - 1) - n / 100;
        let lo = *v.select_nth_unstable_by(lo_i, f32::total_cmp).1 as f64;
        let hi = *v.select_nth_unstable_by(hi_i, f32::total_cmp).1 as f64;
        Self::auto(lo, hi, diag)
    }

    /// Number of breakpoints.
    pub fn len(&self) -> usize {
        self.s.len()
    }

    /// Whether there are no breakpoints (never true once built).
    pub fn is_empty(&self) -> bool {
        self.s.is_empty()
    }

    /// The piece holding `s`: the number of breakpoints `<= s`, so 0 is below
    /// the first point, `len()` above the last, and `k` in between means the
    /// segment `[s[k-1], s[k]]`. A linear scan: transfer functions have a
    /// handful of points, and the walk asks for neighbouring values.
    #[inline(always)]
    pub fn piece(&self, s: f64) -> usize {
        if self.s.len() > 16 {
            return self.s.partition_point(|&x| x <= s);
        }
        let mut k = 0;
        while k < self.s.len() && self.s[k] <= s {
            k += 1;
        }
        k
    }

    /// Colour and extinction at `s`, which lies in piece `k` ([`Self::piece`]).
    #[inline(always)]
    pub fn eval_in(&self, k: usize, s: f64) -> ([f64; 3], f64) {
        self.rec[k.min(self.s.len())].eval(s)
    }

    /// The record of piece `k` ([`Self::piece`]), `k <= len()`.
    #[inline(always)]
    pub fn piece_rec(&self, k: usize) -> &PieceRec {
        &self.rec[k]
    }

    /// Colour and extinction at `s`.
    #[inline]
    pub fn eval(&self, s: f64) -> ([f64; 3], f64) {
        self.eval_in(self.piece(s), s)
    }

    /// The largest extinction anywhere.
    pub fn max_tau(&self) -> f64 {
        self.tau.iter().copied().fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_eval_and_clamp() {
        let tf = TransferFunction::from_json(r#"{"points": [[0, 0, 0, 0, 0], [1, 1, 0.5, 0, 2]]}"#)
            .unwrap();
        let (c, t) = tf.eval(0.5);
        assert_eq!(c, [0.5, 0.25, 0.0]);
        assert_eq!(t, 1.0);
        assert_eq!(tf.eval(-3.0).1, 0.0);
        assert_eq!(tf.eval(7.0).1, 2.0);
    }

    #[test]
    fn piece_records_match_the_points() {
        let tf = TransferFunction::auto(-1.0, 3.0, 2.0);
        let naive = |s: f64| -> ([f64; 3], f64) {
            let n = tf.len();
            let k = tf.piece(s);
            if k == 0 || s.is_nan() {
                return (tf.rgb[0], tf.tau[0]);
            }
            if k >= n {
                return (tf.rgb[n - 1], tf.tau[n - 1]);
            }
            let w = (s - tf.s[k - 1]) / (tf.s[k] - tf.s[k - 1]);
            let (c0, c1) = (tf.rgb[k - 1], tf.rgb[k]);
            (
                [0, 1, 2].map(|i| c0[i] + (c1[i] - c0[i]) * w),
                tf.tau[k - 1] + (tf.tau[k] - tf.tau[k - 1]) * w,
            )
        };
        let mut ss: Vec<f64> = (0..=200).map(|i| -2.0 + i as f64 * 0.03).collect();
        ss.extend(tf.s.iter().copied());
        ss.extend([f64::NEG_INFINITY, f64::INFINITY, f64::NAN, -1e300, 1e300]);
        for s in ss {
            let (c, t) = tf.eval(s);
            let (wc, wt) = naive(s);
            assert!((t - wt).abs() < 1e-12, "{s}: {t} vs {wt}");
            for i in 0..3 {
                assert!((c[i] - wc[i]).abs() < 1e-12, "{s}: {c:?} vs {wc:?}");
            }
            let k = tf.piece(s);
            // `holds` may only miss (a lookup follows); it misses NaN and +inf.
            assert_eq!(tf.piece_rec(k).holds(s), s.is_finite() || s < 0.0);
        }
    }

    #[test]
    fn opacity_unit_distance_converts() {
        let tf = TransferFunction::from_json(
            r#"{"points": [[0, 1, 1, 1, 0.5]], "opacity_unit_distance": 2.0}"#,
        )
        .unwrap();
        assert!((tf.tau[0] - (2.0f64).ln() / 2.0).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_points() {
        assert_eq!(TransferFunction::from_points(&[]), Err(TfError::Empty));
        assert!(matches!(
            TransferFunction::from_points(&[[0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]]),
            Err(TfError::NotIncreasing { index: 1, .. })
        ));
        assert!(TransferFunction::from_points(&[[0.0, 2.0, 0.0, 0.0, 0.0]]).is_err());
        assert!(TransferFunction::from_points(&[[0.0, 0.0, 0.0, 0.0, -1.0]]).is_err());
        assert!(TransferFunction::from_json(
            r#"{"points": [[0,0,0,0,1.0]], "opacity_unit_distance": 1}"#
        )
        .is_err());
        assert!(TransferFunction::from_json("{").is_err());
    }
}
