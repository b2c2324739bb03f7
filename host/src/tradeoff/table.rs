//! The tradeoff's numbers: measurements per configuration, aggregated into
//! rows over views, and the table, CSV and error-model files made of them.

use super::plot::frontier;
use super::{Config, Recon};
use tetcast_core::render::metrics::ImageError;

/// A configuration measured on every view.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The configuration.
    pub config: Config,
    /// Cells of its level.
    pub cells: u64,
    /// Per view: median of the timed frames, ms.
    pub times_ms: Vec<f64>,
    /// Per view: error against the exact image of level 0.
    pub errors: Vec<ImageError>,
    /// Rays that failed to walk, over all frames.
    pub walk_failures: u64,
}

/// One line of the table: a configuration's numbers over views.
#[derive(Clone, Debug)]
pub struct Row {
    /// The configuration.
    pub config: Config,
    /// Cells of its level.
    pub cells: u64,
    /// Median over views of the per-view median time, ms.
    pub time_ms: f64,
    /// Smallest per-view time, ms.
    pub time_min_ms: f64,
    /// Largest per-view time, ms.
    pub time_max_ms: f64,
    /// Exact time (level 0, p = 1) over this configuration's, same run.
    pub speedup: f64,
    /// Mean absolute error per channel, percent, mean over views.
    pub mae_pct: [f64; 3],
    /// Mean of the three channels' MAE, percent: the chart's error.
    pub mae_mean_pct: f64,
    /// Root of the mean over views of the squared RMSE (fraction).
    pub rmse: f64,
    /// PSNR from that RMSE, dB (infinite when identical).
    pub psnr: f64,
    /// On the Pareto frontier of (time_ms, mae_mean_pct).
    pub pareto: bool,
}

pub(super) fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => 0.0,
        n if n % 2 == 1 => s[n / 2],
        n => (s[n / 2 - 1] + s[n / 2]) / 2.0,
    }
}

/// The mean over `errors` (one per view) of the mean absolute error per
/// RGB channel, in percent of full scale (zero for no views).
pub fn mean_mae_pct(errors: &[ImageError]) -> [f64; 3] {
    let n = errors.len().max(1) as f64;
    let mut mae = [0.0; 3];
    for e in errors {
        for (acc, v) in mae.iter_mut().zip(e.mae) {
            *acc += v * 100.0 / n;
        }
    }
    mae
}

/// Aggregate measurements into rows (in the same order) and mark the
/// frontier. `measured` must hold the exact configuration (level 0, p = 1).
pub fn rows(measured: &[Measured]) -> Vec<Row> {
    let exact_ms = measured
        .iter()
        .find(|m| m.config.level == 0 && m.config.p == 1)
        .map_or(f64::NAN, |m| median(&m.times_ms));
    let mut rows: Vec<Row> = measured
        .iter()
        .map(|m| {
            let n = m.errors.len().max(1) as f64;
            let mae = mean_mae_pct(&m.errors);
            let rmse = (m.errors.iter().map(|e| e.rmse * e.rmse).sum::<f64>() / n).sqrt();
            let time_ms = median(&m.times_ms);
            Row {
                config: m.config,
                cells: m.cells,
                time_ms,
                time_min_ms: m.times_ms.iter().copied().fold(f64::INFINITY, f64::min),
                time_max_ms: m.times_ms.iter().copied().fold(0.0, f64::max),
                speedup: exact_ms / time_ms,
                mae_pct: mae,
                mae_mean_pct: (mae[0] + mae[1] + mae[2]) / 3.0,
                rmse,
                psnr: if rmse > 0.0 {
                    -20.0 * rmse.log10()
                } else {
                    f64::INFINITY
                },
                pareto: false,
            }
        })
        .collect();
    let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.time_ms, r.mae_mean_pct)).collect();
    for (r, f) in rows.iter_mut().zip(frontier(&pts)) {
        r.pareto = f;
    }
    rows
}

/// The CSV header of `tradeoff.csv`.
pub const CSV_HEADER: &str = "level,cells,block,reconstruction,time_ms_median,time_ms_min,time_ms_max,speedup,mae_r_pct,mae_g_pct,mae_b_pct,mae_mean_pct,rmse,psnr_db,pareto";

/// `tradeoff.csv`: full precision, so the frontier can be recomputed.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.config.level,
            r.cells,
            r.config.p,
            r.config.recon.name(),
            r.time_ms,
            r.time_min_ms,
            r.time_max_ms,
            r.speedup,
            r.mae_pct[0],
            r.mae_pct[1],
            r.mae_pct[2],
            r.mae_mean_pct,
            r.rmse,
            if r.psnr.is_finite() {
                r.psnr.to_string()
            } else {
                "inf".into()
            },
            r.pareto
        ));
    }
    s
}

/// What a run was, for the headers.
#[derive(Clone, Debug)]
pub struct RunInfo {
    /// The mesh as named.
    pub mesh: String,
    /// Its active field.
    pub field: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Number of views.
    pub views: u32,
    /// Timed frames per configuration and view.
    pub repeats: u32,
    /// Worker threads.
    pub threads: usize,
    /// The command line that measured it (without --out).
    pub command: String,
}

/// "1 view", "3 views".
pub(super) fn n_views(n: u32) -> String {
    if n == 1 {
        "1 view".into()
    } else {
        format!("{n} views")
    }
}

pub(super) fn psnr_text(p: f64) -> String {
    if p.is_finite() {
        format!("{p:.1}")
    } else {
        "inf".into()
    }
}

/// `tradeoff.md`.
pub fn markdown(info: &RunInfo, rows: &[Row]) -> String {
    let mut s = format!(
        "# Accuracy against time: {}\n\n\
         `{}`: field `{}`, {} around the mesh, \
         {} threads; time is the median of {} timed frames per view after one warm-up frame \
         (frames taken in rounds over all configurations, so load drift falls on all alike), \
         then the median (min to max) over views; error is against the exact image of \
         level 0 (p = 1) of the same view, the mean over views of the mean absolute error \
         per RGB channel in percent of full scale, with the PSNR of the RMSE over views. \
         Speedup is against the exact frame of the same run. Pareto marks the frontier \
         of time against the mean of the three channels' error.\n\n",
        info.mesh,
        info.command,
        info.field,
        n_views(info.views),
        info.threads,
        info.repeats
    );
    s.push_str("| level | cells | p | reconstruction | time ms (min to max) | speedup | MAE R, G, B % | PSNR dB | Pareto |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.2} ({:.2} to {:.2}) | {:.1} | {:.3}, {:.3}, {:.3} | {} | {} |\n",
            r.config.level,
            r.cells,
            r.config.p,
            r.config.recon.name(),
            r.time_ms,
            r.time_min_ms,
            r.time_max_ms,
            r.speedup,
            r.mae_pct[0],
            r.mae_pct[1],
            r.mae_pct[2],
            psnr_text(r.psnr),
            if r.pareto { "yes" } else { "" }
        ));
    }
    s.push_str("\nThe Pareto frontier, fastest first:\n\n");
    let mut front: Vec<&Row> = rows.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| a.time_ms.total_cmp(&b.time_ms));
    for r in front {
        s.push_str(&format!(
            "- {}: {:.2} ms, {:.1} x faster than exact, mean error {:.3}%\n",
            r.config.label(),
            r.time_ms,
            r.speedup,
            r.mae_mean_pct
        ));
    }
    s
}

/// `errors.txt`: the scheduler's error table (see the module doc).
pub fn error_table(info: &RunInfo, rows: &[Row]) -> String {
    let mut s = format!(
        "# tetcast error model, written by `tetcast tradeoff`\n\
         # mesh {}, field {}, {}x{}, {}\n\
         # error: mean absolute RGB error (mean of R, G, B) in percent of full scale,\n\
         # against the exact image of level 0; bilinear reconstruction for p > 1\n\
         # level block error\n",
        info.mesh,
        info.field,
        info.width,
        info.height,
        n_views(info.views)
    );
    for r in rows {
        if matches!(r.config.recon, Recon::None | Recon::Bilinear) {
            s.push_str(&format!(
                "{} {} {:.6}\n",
                r.config.level, r.config.p, r.mae_mean_pct
            ));
        }
    }
    s
}
