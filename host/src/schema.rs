//! The replay report's schema: one type per record, written by `tetcast
//! replay` (JSON and CSV) and read back by `tetcast report`.
//!
//! Reading is lenient, so that a report written by an older or newer
//! `tetcast replay` still loads: every field has a default, unknown fields
//! are ignored, `hit` may be missing (then it is measured against the
//! budget), `cells` may be one number, and a missing summary is recomputed
//! from the frames.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use tetcast_core::render::metrics::ImageError;
use tetcast_scheduler::{FrameKind, FrameRecord, Ticks};

/// One frame's account, as written to the report and the CSV.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct FrameRow {
    /// Frame number.
    pub frame: u64,
    /// Path time shown, seconds.
    pub t: f64,
    /// The camera differs from the previous frame's.
    pub moving: bool,
    /// render, refine or idle (empty in reports that do not say).
    pub kind: String,
    /// Level of detail (0: the mesh as loaded).
    pub level: u8,
    /// Block size p (for idle frames: the one on screen).
    pub block: u8,
    /// Predicted time, ms (none on a cold start and for the baselines).
    pub predicted_ms: Option<f64>,
    /// Measured time, ms.
    pub actual_ms: f64,
    /// Budget, ms.
    pub budget_ms: f64,
    /// Within budget (missing in older reports: see [`FrameRow::hit`]).
    pub hit: Option<bool>,
    /// Rays traced.
    pub rays: u64,
    /// Cut at a deadline.
    pub cut: bool,
    /// A scheduler probe frame.
    pub probe: bool,
    /// The error model's estimate for the image on screen.
    pub error_estimate: f64,
    /// On the frame that put the exact image up after a stop: ms since the
    /// stop.
    pub time_to_exact_ms: Option<f64>,
    /// With --check-exact: mean absolute RGB error of the frame shown
    /// (fraction of full scale, mean of the three channels).
    pub real_mae: Option<f64>,
    /// With --check-exact: PSNR in dB (none when identical to the exact
    /// image).
    pub real_psnr: Option<f64>,
}

impl FrameRow {
    pub fn new(r: &FrameRecord, t: f64, moving: bool, real: Option<&ImageError>) -> FrameRow {
        FrameRow {
            frame: r.frame,
            t,
            moving,
            kind: match r.kind {
                FrameKind::Render => "render",
                FrameKind::Refine => "refine",
                FrameKind::Idle => "idle",
            }
            .to_string(),
            level: r.config.level,
            block: r.config.block,
            predicted_ms: r.predicted.map(Ticks::as_millis_f64),
            actual_ms: r.actual.as_millis_f64(),
            budget_ms: r.budget.as_millis_f64(),
            hit: Some(r.hit()),
            rays: r.rays,
            cut: r.cut,
            probe: r.probe,
            error_estimate: r.error,
            time_to_exact_ms: r.time_to_exact.map(Ticks::as_millis_f64),
            real_mae: real.map(|e| e.mae.iter().sum::<f64>() / 3.0),
            real_psnr: real.map(|e| e.psnr).filter(|p| p.is_finite()),
        }
    }

    /// Within budget, as recorded or else as measured.
    pub fn hit(&self) -> bool {
        self.hit.unwrap_or(self.actual_ms <= self.budget_ms)
    }

    /// The configuration as the summary names it: "render p=3",
    /// "refine L2 p=1" (levels past 0), "idle".
    pub fn config(&self) -> String {
        match (self.kind.as_str(), self.level) {
            ("idle", _) => "idle".into(),
            ("", 0) => format!("p={}", self.block),
            ("", l) => format!("L{l} p={}", self.block),
            (k, 0) => format!("{k} p={}", self.block),
            (k, l) => format!("{k} L{l} p={}", self.block),
        }
    }

    /// The CSV header of [`FrameRow::csv_line`].
    pub const CSV_HEADER: &'static str = "frame,t,moving,kind,level,block,predicted_ms,actual_ms,budget_ms,hit,rays,cut,probe,error_estimate,time_to_exact_ms,real_mae,real_psnr";

    /// The row as one CSV line (no newline).
    pub fn csv_line(&self) -> String {
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.frame,
            self.t,
            self.moving,
            self.kind,
            self.level,
            self.block,
            opt(self.predicted_ms),
            self.actual_ms,
            self.budget_ms,
            self.hit(),
            self.rays,
            self.cut,
            self.probe,
            self.error_estimate,
            opt(self.time_to_exact_ms),
            opt(self.real_mae),
            opt(self.real_psnr),
        )
    }
}

/// A stop of the camera and how long the exact image took after it.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct StopRow {
    /// Path time of the first still frame, seconds.
    pub at: f64,
    /// Time from the stop to the exact image, ms (none: not reached before
    /// the camera moved again or the path ended).
    pub exact_after_ms: Option<f64>,
}

/// The replay's summary ([`ReplaySummary::from_frames`]).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ReplaySummary {
    /// Frames replayed.
    pub frames: u64,
    /// Frames over budget.
    pub misses: u64,
    /// misses / frames.
    pub miss_rate: f64,
    /// Median frame time, ms.
    pub p50_ms: f64,
    /// 95th percentile frame time, ms.
    pub p95_ms: f64,
    /// 99th percentile frame time, ms.
    pub p99_ms: f64,
    /// Longest frame, ms.
    pub max_ms: f64,
    /// Longest run of consecutive misses.
    pub longest_miss_run: u64,
    /// Configuration switches.
    pub switches: u64,
    /// Mean expected error of the images shown (the error model's).
    pub mean_error_estimate: f64,
    /// Share of frames per configuration: "render p=3", "refine p=1", "idle".
    pub configs: BTreeMap<String, f64>,
    /// Each stop of the camera.
    pub stops: Vec<StopRow>,
    /// With --check-exact: mean of the frames' mean absolute RGB error.
    pub real_mae_mean: Option<f64>,
    /// With --check-exact: the worst frame's mean absolute RGB error.
    pub real_mae_worst: Option<f64>,
    /// With --check-exact: mean PSNR over frames not identical to the exact
    /// image, dB.
    pub real_psnr_mean: Option<f64>,
    /// With --check-exact: the worst (lowest) PSNR, dB.
    pub real_psnr_worst: Option<f64>,
}

/// The JSON report.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Report {
    /// The mesh replayed.
    pub mesh: String,
    /// The path (file name or generator).
    pub path: String,
    /// The controller.
    pub controller: String,
    /// Target frame rate.
    pub hz: f64,
    /// Image size.
    pub size: [u32; 2],
    /// Cells of each level of detail replayed (level 0 first; older
    /// reports give one number).
    #[serde(deserialize_with = "one_or_many")]
    pub cells: Vec<u64>,
    /// Scope note: what the controller turns.
    pub note: String,
    /// The summary (reports without one have it recomputed from the
    /// frames: `Report::summary_or_recomputed` in `crate::summary`).
    pub summary: ReplaySummary,
    /// Every frame.
    pub frames: Vec<FrameRow>,
}

impl Report {
    /// The mesh's file name without its folder (the folder is the viewer's
    /// machine's business, not the picture's).
    pub fn mesh_file_name(&self) -> &str {
        std::path::Path::new(&self.mesh)
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or(&self.mesh)
    }
}

#[cfg(test)]
impl FrameRow {
    /// For tests: frame `i`, block 3 at a 33.3 ms budget, 10 ms on a hit
    /// and 50 ms on a miss, with the exact image 120 ms after its stop
    /// when `exact`.
    pub fn sample(i: u64, hit: bool, moving: bool, exact: bool) -> FrameRow {
        FrameRow {
            frame: i,
            moving,
            kind: "render".into(),
            block: 3,
            actual_ms: if hit { 10.0 } else { 50.0 },
            budget_ms: 33.3,
            time_to_exact_ms: exact.then_some(120.0),
            ..FrameRow::default()
        }
    }
}

/// A number or a list of numbers, as a list.
fn one_or_many<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<u64>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OneOrMany {
        One(u64),
        Many(Vec<u64>),
    }
    Ok(match OneOrMany::deserialize(d)? {
        OneOrMany::One(c) => vec![c],
        OneOrMany::Many(v) => v,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_and_partial_reports_load() {
        let v = serde_json::json!({
            "mesh": "m", "cells": 12, "unknown_field": [1, 2],
            "frames": [
                {"frame": 0, "kind": "render", "block": 4, "actual_ms": 10.0, "budget_ms": 33.3},
                {"frame": 1, "block": 4, "level": 2, "actual_ms": 40.0, "budget_ms": 33.3},
            ]
        });
        let r: Report = serde_json::from_value(v).unwrap();
        assert_eq!(r.cells, [12]);
        assert!(r.frames[0].hit() && !r.frames[1].hit());
        assert_eq!(r.frames[0].config(), "render p=4");
        assert_eq!(r.frames[1].config(), "L2 p=4");
        let s = r.summary_or_recomputed();
        assert_eq!((s.frames, s.misses), (2, 1));
        assert!(serde_json::from_value::<Report>(serde_json::json!({"frames": 3})).is_err());
    }

    #[test]
    fn rows_round_trip_through_json() {
        let row = FrameRow {
            frame: 3,
            kind: "refine".into(),
            level: 1,
            block: 2,
            hit: Some(false),
            predicted_ms: Some(1.5),
            ..FrameRow::default()
        };
        let back: FrameRow = serde_json::from_str(&serde_json::to_string(&row).unwrap()).unwrap();
        assert_eq!(back.csv_line(), row.csv_line());
        assert_eq!(row.config(), "refine L1 p=2");
        assert_eq!(
            FrameRow::CSV_HEADER.split(',').count(),
            row.csv_line().split(',').count()
        );
    }
}
