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
    /// A value out of range.
    #[error("transfer function point {index}: {what}")]
    Value {
        /// Point index.
        index: usize,
        /// What is wrong.
        what: String,
    },
}

#[derive(Deserialize)]
struct TfJson {
    points: Vec<[f64; 5]>,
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
}

impl TransferFunction {
    /// Parse the spec's JSON, converting opacities when
    /// `opacity_unit_distance` is given.
    pub fn from_json(text: &str) -> Result<Self, TfError> {
        let j: TfJson = serde_json::from_str(text).map_err(|e| TfError::Json(e.to_string()))?;
        if let Some(d) = j.opacity_unit_distance {
            if !(d > 0.0 && d.is_finite()) {
                return Err(TfError::Value {
                    index: 0,
                    what: format!("opacity_unit_distance must be positive, got {d}"),
                });
            }
            let mut pts = j.points.clone();
            for (i, p) in pts.iter_mut().enumerate() {
                if !(0.0..1.0).contains(&p[4]) {
                    return Err(TfError::Value {
                        index: i,
                        what: format!("opacity {} is not in [0, 1)", p[4]),
                    });
                }
                p[4] = -(1.0 - p[4]).ln() / d;
            }
            Self::from_points(&pts)
        } else {
            Self::from_points(&j.points)
        }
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
        Ok(TransferFunction {
            s: points.iter().map(|p| p[0]).collect(),
            rgb: points.iter().map(|p| [p[1], p[2], p[3]]).collect(),
            tau: points.iter().map(|p| p[4]).collect(),
        })
    }

    /// A default for a field with range `[lo, hi]` on a mesh of bounding-box
    /// diagonal `diag`: a blue-to-red ramp whose extinction rises with the
    /// scalar, scaled so a ray crossing the whole mesh at the top value
    /// accumulates an optical depth of about 4.
    pub fn auto(lo: f64, hi: f64, diag: f64) -> Self {
        let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 0.5, lo + 0.5) };
        let k = 4.0 / diag.max(1e-12);
        let at = |f: f64| lo + (hi - lo) * f;
        let pts = [
            [at(0.0), 0.10, 0.20, 0.80, 0.0],
            [at(0.25), 0.10, 0.60, 0.90, 0.15 * k],
            [at(0.5), 0.30, 0.90, 0.30, 0.35 * k],
            [at(0.75), 0.95, 0.80, 0.10, 0.7 * k],
            [at(1.0), 0.95, 0.15, 0.05, 1.2 * k],
        ];
        // The points are valid by construction.
        TransferFunction {
            s: pts.iter().map(|p| p[0]).collect(),
            rgb: pts.iter().map(|p| [p[1], p[2], p[3]]).collect(),
            tau: pts.iter().map(|p| p[4]).collect(),
        }
    }

    /// Number of breakpoints.
    pub fn len(&self) -> usize {
        self.s.len()
    }

    /// Whether there are no breakpoints (never true once built).
    pub fn is_empty(&self) -> bool {
        self.s.is_empty()
    }

    /// Colour and extinction at `s`.
    #[inline]
    pub fn eval(&self, s: f64) -> ([f64; 3], f64) {
        let n = self.s.len();
        if s <= self.s[0] {
            return (self.rgb[0], self.tau[0]);
        }
        if s >= self.s[n - 1] {
            return (self.rgb[n - 1], self.tau[n - 1]);
        }
        // First breakpoint strictly above s; the piece is [k-1, k].
        let k = self.s.partition_point(|&x| x <= s);
        let (s0, s1) = (self.s[k - 1], self.s[k]);
        let w = (s - s0) / (s1 - s0);
        let c0 = self.rgb[k - 1];
        let c1 = self.rgb[k];
        (
            [
                c0[0] + (c1[0] - c0[0]) * w,
                c0[1] + (c1[1] - c0[1]) * w,
                c0[2] + (c1[2] - c0[2]) * w,
            ],
            self.tau[k - 1] + (self.tau[k] - self.tau[k - 1]) * w,
        )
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
        let tf = TransferFunction::from_json(
            r#"{"points": [[0, 0, 0, 0, 0], [1, 1, 0.5, 0, 2]]}"#,
        )
        .unwrap();
        let (c, t) = tf.eval(0.5);
        assert_eq!(c, [0.5, 0.25, 0.0]);
        assert_eq!(t, 1.0);
        assert_eq!(tf.eval(-3.0).1, 0.0);
        assert_eq!(tf.eval(7.0).1, 2.0);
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
        assert!(TransferFunction::from_json(r#"{"points": [[0,0,0,0,1.0]], "opacity_unit_distance": 1}"#).is_err());
        assert!(TransferFunction::from_json("{").is_err());
    }
}
