//! `tetcast tradeoff`: what accuracy costs in time.
//!
//! Every configuration the renderer offers a time-critical loop (level of
//! detail ℓ × block size p × reconstruction nearest or bilinear) is
//! measured on a few views for time and for error against the exact image,
//! which is level 0 at p = 1 of the same view. The output is the analogue
//! of the paper's Table 4 with levels added, the Pareto chart of error
//! against time (SVG), a montage of one view at a few configurations (the
//! paper's Figures 6 and 7) and the error table the scheduler loads.
//!
//! Why it looks as it does:
//!
//! * Level 0 and block 1 are always measured, whatever `--levels` and
//!   `--blocks` say: they give the reference image and the time every
//!   speedup is relative to. At p = 1 there is no reconstruction, so that
//!   configuration appears once (reconstruction `none`), rendered as
//!   `Mode::Exact` as replay does.
//! * Each level has its own `Renderer`, all built up front and reused for
//!   every frame. All levels share level 0's camera and transfer function,
//!   so their images differ only by the mesh.
//! * A configuration's time on a view is the median of `--repeats` timed
//!   frames after one untimed warm-up frame (wall clock around
//!   `render_mode`, as replay measures); over views the table gives the
//!   median, minimum and maximum. The frames are taken in rounds: every
//!   configuration of every level once per round, level 0 at p = 1 first
//!   (its last frame is the view's reference image). On a shared machine
//!   the load drifts; in rounds the drift falls on every configuration
//!   alike instead of on whichever level was measured during it. Frames
//!   are started from outside the renderers' pools (no `session`): the few
//!   small allocations that costs are the same for every configuration. Errors are the mean over views of
//!   `metrics::compare`'s per-channel MAE; RMSE is the root of the mean
//!   square over views, and PSNR is computed from it.
//! * The Pareto frontier is computed on exactly the numbers written to the
//!   CSV (median time, mean of the R, G, B MAE in percent), so it can be
//!   recomputed from the file.
//! * Views: view 0 is the auto camera (`Camera::framing`); view k is it
//!   rotated by k·360°/N about the vertical axis through its target.
//! * The montage shows view 0 at, when measured: the exact image, level 0
//!   at p = 3 nearest, level 0 at the largest p nearest and bilinear, the
//!   coarsest level at p = 1 and at the largest p bilinear; tiles are the
//!   frame size, side by side, under a label strip.
//! * `errors.txt` holds, per (level, block), the mean MAE in percent of the
//!   configuration replay renders: bilinear for p > 1, the p = 1 frame
//!   otherwise, in the text form of `tetcast_scheduler::ErrorTable`.

mod plot;
mod table;

pub use table::mean_mae_pct;
use table::{csv, error_table, markdown, median, n_views, psnr_text, rows, Measured, Row, RunInfo};

use crate::args::{check_threads, parse_size, tf_arg};
use crate::chart;
use crate::cli::{MeshArgs, TradeoffArgs};
use crate::font;
use crate::load::{load, Loaded};
use crate::output::{write_file, write_png};
use anyhow::{bail, Context};
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tetcast_core::lod::Pyramid;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::metrics::{compare, display8, ImageError};
use tetcast_core::render::{
    Mode, OpticsKind, Quantity, Reconstruct, RenderOptions, Renderer, Scene,
};
use tetcast_core::Mesh;

/// The montage's and the errors' background (frames over black).
const BACKGROUND: [f32; 3] = [0.0; 3];

/// Parse a list of integers in `lo..=hi`: comma-separated items, each a
/// number or a range `a..b` / `a..=b` (both ends included). Sorted, no
/// duplicates.
pub fn parse_list(s: &str, flag: &str, lo: u32, hi: u32) -> anyhow::Result<Vec<u32>> {
    let num = |x: &str| -> anyhow::Result<u32> {
        x.trim()
            .parse::<u32>()
            .with_context(|| format!("{flag} {s:?}: {x:?} is not a whole number"))
    };
    let mut v = Vec::new();
    for item in s.split(',') {
        let item = item.trim();
        if item.is_empty() {
            bail!("{flag} {s:?}: empty item");
        }
        let (a, b) = match item.split_once("..") {
            Some((a, b)) => (num(a)?, num(b.strip_prefix('=').unwrap_or(b))?),
            None => (num(item)?, num(item)?),
        };
        if a > b {
            bail!("{flag} {s:?}: the range {item} is empty");
        }
        if a < lo || b > hi {
            bail!("{flag} {s:?}: values must be in {lo}..={hi}");
        }
        v.extend(a..=b);
    }
    v.sort_unstable();
    v.dedup();
    Ok(v)
}

/// How a configuration rebuilds the full image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recon {
    /// p = 1: every pixel traced, nothing to rebuild.
    None,
    /// Nearest sample.
    Nearest,
    /// Bilinear interpolation.
    Bilinear,
}

impl Recon {
    /// The name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Recon::None => "none",
            Recon::Nearest => "nearest",
            Recon::Bilinear => "bilinear",
        }
    }

    pub fn mode(self, p: u32) -> Mode {
        match self {
            Recon::None => Mode::Exact,
            Recon::Nearest => Mode::Block {
                p,
                reconstruct: Reconstruct::Nearest,
            },
            Recon::Bilinear => Mode::Block {
                p,
                reconstruct: Reconstruct::Bilinear,
            },
        }
    }
}

/// One configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Config {
    /// Level of detail.
    pub level: usize,
    /// Block size.
    pub p: u32,
    /// Reconstruction (`None` exactly when p = 1).
    pub recon: Recon,
}

impl Config {
    /// Short name: `L0 p1`, `L2 p9 b`.
    pub fn label(&self) -> String {
        match self.recon {
            Recon::None => format!("L{} p1", self.level),
            Recon::Nearest => format!("L{} p{} n", self.level, self.p),
            Recon::Bilinear => format!("L{} p{} b", self.level, self.p),
        }
    }
}

/// The configurations of one level: p = 1, then each larger block nearest
/// and bilinear.
pub fn level_configs(level: usize, blocks: &[u32]) -> Vec<Config> {
    let mut v = vec![Config {
        level,
        p: 1,
        recon: Recon::None,
    }];
    for &p in blocks.iter().filter(|&&p| p > 1) {
        for recon in [Recon::Nearest, Recon::Bilinear] {
            v.push(Config { level, p, recon });
        }
    }
    v
}

/// The montage's configurations among `measured` (see the module doc).
pub fn montage_configs(levels: &[usize], blocks: &[u32]) -> Vec<Config> {
    let pmax = blocks.iter().copied().max().unwrap_or(1);
    let coarse = levels.iter().copied().max().unwrap_or(0);
    let mut v: Vec<Config> = Vec::new();
    let mut add = |level: usize, p: u32, recon: Recon| {
        let c = Config { level, p, recon };
        if !v.contains(&c) {
            v.push(c);
        }
    };
    add(0, 1, Recon::None);
    if blocks.contains(&3) {
        add(0, 3, Recon::Nearest);
    }
    if pmax > 1 {
        add(0, pmax, Recon::Nearest);
        add(0, pmax, Recon::Bilinear);
    }
    if coarse > 0 {
        add(coarse, 1, Recon::None);
        if pmax > 1 {
            add(coarse, pmax, Recon::Bilinear);
        }
    }
    v
}

/// The views: `base`, then `base` rotated about the vertical (+z) axis
/// through its target by k·360°/n.
pub fn views(base: &Camera, n: u32) -> Vec<Camera> {
    let c = DVec3::from(base.target);
    let rel = DVec3::from(base.eye) - c;
    (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / f64::from(n);
            let (s, co) = a.sin_cos();
            let r = DVec3::new(rel.x * co - rel.y * s, rel.x * s + rel.y * co, rel.z);
            Camera {
                eye: (c + r).to_array(),
                ..*base
            }
        })
        .collect()
}

/// The montage: tiles side by side under a label strip.
pub fn montage(
    w: u32,
    h: u32,
    tiles: &[(Vec<[u8; 3]>, Vec<String>)],
) -> anyhow::Result<(u32, u32, Vec<u8>)> {
    let scale = if w >= 200 { 2 } else { 1 };
    let lines = tiles.iter().map(|t| t.1.len()).max().unwrap_or(0) as u32;
    let line_h = (font::GLYPH_H + 3) as u32 * scale as u32;
    let strip = lines * line_h + 4 * scale as u32;
    let mw = w
        .checked_mul(tiles.len() as u32)
        .filter(|&x| x <= 65_535)
        .context("montage too wide")?;
    let mh = h + strip;
    let mut rgb = vec![255u8; (mw * mh * 3) as usize];
    for (k, (img, labels)) in tiles.iter().enumerate() {
        let x0 = k as u32 * w;
        for y in 0..h {
            for x in 0..w {
                let src = img[(y * w + x) as usize];
                let i = 3 * ((strip + y) * mw + x0 + x) as usize;
                rgb[i..i + 3].copy_from_slice(&src);
            }
        }
        for (j, line) in labels.iter().enumerate() {
            font::draw_text(
                &mut rgb,
                (mw, mh),
                (
                    (x0 + 2 * scale as u32) as i32,
                    (2 * scale as u32 + j as u32 * line_h) as i32,
                ),
                line,
                scale,
                [0, 0, 0],
            );
        }
        // A thin separator between tiles.
        if k > 0 {
            for y in 0..mh {
                let i = 3 * (y * mw + x0) as usize;
                rgb[i..i + 3].copy_from_slice(&[128, 128, 128]);
            }
        }
    }
    Ok((mw, mh, rgb))
}

/// Labels of a montage tile: the long form if it fits in `w` pixels.
fn tile_labels(c: &Config, ms: f64, mae_pct: f64, w: u32) -> Vec<String> {
    let scale = if w >= 200 { 2 } else { 1 };
    let fits = |s: &str| font::text_width(s, scale) + 4 * scale <= w as i32;
    let what = match c.recon {
        Recon::None if c.level == 0 => "EXACT".to_string(),
        Recon::None => "P=1".to_string(),
        Recon::Nearest => format!("P={} NEAREST", c.p),
        Recon::Bilinear => format!("P={} BILINEAR", c.p),
    };
    let long = format!("LEVEL {} {what}", c.level);
    let line1 = if fits(&long) {
        long
    } else {
        c.label().to_uppercase()
    };
    let long2 = format!("{mae_pct:.2}% ERR, {ms:.1} MS");
    let line2 = if fits(&long2) {
        long2
    } else {
        format!("{mae_pct:.2}%")
    };
    vec![line1, line2]
}

/// The blocks and levels a run measures, checked before anything is built.
struct Plan {
    size: (u32, u32),
    /// Block sizes, always with 1.
    blocks: Vec<u32>,
    /// The levels asked for (`None`: all of the pyramid's).
    want_levels: Option<Vec<u32>>,
}

/// Check the arguments (the levels against the default pyramid too, when
/// no pyramid file is named).
fn plan(a: &TradeoffArgs) -> anyhow::Result<Plan> {
    let size = parse_size(&a.size)?;
    if !(1..=64).contains(&a.views) {
        bail!("--views {}: must be in 1..=64", a.views);
    }
    if !(1..=100).contains(&a.repeats) {
        bail!("--repeats {}: must be in 1..=100", a.repeats);
    }
    let mut blocks = parse_list(&a.blocks, "--blocks", 1, 9)?;
    if !blocks.contains(&1) {
        blocks.insert(0, 1);
    }
    let want_levels: Option<Vec<u32>> = match a.levels.trim() {
        "all" => None,
        s => Some(parse_list(s, "--levels", 0, 255)?),
    };
    check_threads(a.threads)?;
    if a.out.exists() && !a.out.is_dir() {
        bail!("--out {}: exists and is not a folder", a.out.display());
    }
    let defaults = tetcast_core::lod::LodOptions::default().levels.len();
    if let (Some(lv), None) = (&want_levels, &a.lod_file) {
        if let Some(&bad) = lv.iter().find(|&&l| l as usize > defaults) {
            bail!("--levels: level {bad}: the default pyramid has levels 0..={defaults}");
        }
    }
    Ok(Plan {
        size,
        blocks,
        want_levels,
    })
}

/// The mesh and the levels measured: level 0 always, the others from its
/// pyramid.
struct Levels {
    loaded: Loaded,
    pyramid: Option<Pyramid>,
    /// The levels measured, 0 first.
    levels: Vec<usize>,
}

impl Levels {
    /// Load the mesh and, when a level past 0 is measured, its pyramid.
    fn load(a: &TradeoffArgs, want: Option<&[u32]>) -> anyhow::Result<Levels> {
        let loaded = load(&MeshArgs {
            mesh: a.mesh.clone(),
            field: a.field.clone(),
            q: a.q.clone(),
            lod: 0,
            lod_file: None,
        })?;
        let need_pyramid = match want {
            None => true,
            Some(lv) => lv.iter().any(|&l| l > 0),
        };
        let pyramid = if need_pyramid {
            Some(crate::pyramid::load_pyramid(
                &loaded.mesh,
                &loaded.name,
                a.lod_file.as_deref(),
            )?)
        } else {
            None
        };
        let nlevels = pyramid.as_ref().map_or(1, |p| p.len());
        let mut levels: Vec<usize> = match want {
            None => (0..nlevels).collect(),
            Some(lv) => lv.iter().map(|&l| l as usize).collect(),
        };
        if let Some(&bad) = levels.iter().find(|&&l| l >= nlevels) {
            bail!(
                "--levels: level {bad}: the pyramid has levels 0..={}",
                nlevels - 1
            );
        }
        if !levels.contains(&0) {
            levels.insert(0, 0);
        }
        Ok(Levels {
            loaded,
            pyramid,
            levels,
        })
    }

    /// The mesh of level `l`.
    fn mesh(&self, l: usize) -> &Mesh {
        match (&self.pyramid, l) {
            (Some(p), l) if l > 0 => &p.levels()[l - 1].mesh,
            _ => &self.loaded.mesh,
        }
    }

    /// The renderer slot of level `l`.
    fn slot(&self, level: usize) -> usize {
        self.levels.iter().position(|&l| l == level).unwrap_or(0)
    }
}

/// What the measurement gives: every configuration measured, the images of
/// the montage's configurations on view 0, and the renderers' threads.
struct Measurement {
    measured: Vec<Measured>,
    shots: Vec<(Config, Vec<[f32; 4]>)>,
    threads: usize,
}

/// Measure every configuration of every level on every view (see the
/// module doc for the rounds).
fn measure(
    a: &TradeoffArgs,
    lv: &Levels,
    scene: &mut Scene,
    blocks: &[u32],
    (w, h): (u32, u32),
) -> anyhow::Result<Measurement> {
    let cams = views(&scene.camera, a.views);
    let opts = RenderOptions {
        threads: a.threads,
        max_width: w,
        max_height: h,
        ..RenderOptions::default()
    };
    let selected = montage_configs(&lv.levels, blocks);
    let npx = (w * h) as usize;
    let mut renderers = Vec::with_capacity(lv.levels.len());
    let mut measured: Vec<Measured> = Vec::new();
    for &level in &lv.levels {
        let mesh = lv.mesh(level);
        let r = Renderer::new(mesh, opts)
            .with_context(|| format!("preparing level {level} of {}", lv.loaded.name))?;
        renderers.push(r);
        let cells = mesh.tets().len() as u64;
        measured.extend(
            level_configs(level, blocks)
                .into_iter()
                .map(|config| Measured {
                    config,
                    cells,
                    times_ms: Vec::new(),
                    errors: Vec::new(),
                    walk_failures: 0,
                }),
        );
    }
    let threads = renderers.first().map_or(0, Renderer::threads);
    eprintln!(
        "tetcast: tradeoff {}: {} configurations x {} x {} frames at {w}x{h}",
        lv.loaded.name,
        measured.len(),
        n_views(a.views),
        a.repeats + 1
    );
    let mut reference = vec![[0f32; 4]; npx];
    let mut image = vec![[0f32; 4]; npx];
    let mut shots: Vec<(Config, Vec<[f32; 4]>)> = Vec::new();
    let mut times = vec![Vec::with_capacity(a.repeats as usize); measured.len()];
    for (v, cam) in cams.iter().enumerate() {
        let started = Instant::now();
        scene.camera = *cam;
        for t in &mut times {
            t.clear();
        }
        // Round 0 warms every configuration up; rounds 1..=repeats are
        // timed. Configurations take turns within a round, so a change in
        // the machine's load falls on all of them alike.
        for round in 0..=a.repeats {
            for (m, t) in measured.iter_mut().zip(&mut times) {
                let c = m.config;
                let r = &mut renderers[lv.slot(c.level)];
                let t0 = Instant::now();
                let st = r
                    .render_mode(scene, w, h, c.recon.mode(c.p))
                    .with_context(|| format!("level {}, view {v}, {}", c.level, c.label()))?;
                let dt = t0.elapsed().as_secs_f64() * 1e3;
                m.walk_failures += st.walk_failures;
                if round == 0 {
                    continue;
                }
                t.push(dt);
                if round < a.repeats {
                    continue;
                }
                // The last round: the image. Level 0 at p = 1 comes first.
                m.errors.push(frame_error(r, c, &mut reference, &mut image));
                if v == 0 && selected.contains(&c) {
                    shots.push((c, image.clone()));
                }
            }
        }
        for (m, t) in measured.iter_mut().zip(&times) {
            m.times_ms.push(median(t));
        }
        eprintln!(
            "tetcast: view {}/{} measured in {:.1} s",
            v + 1,
            cams.len(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(Measurement {
        measured,
        shots,
        threads,
    })
}

/// The error of the frame `r` just rendered of configuration `c`, against
/// `reference`, the exact image of the same view; the frame's image is left
/// in `image`. Level 0 at p = 1 is the exact image: it becomes `reference`,
/// so it must be rendered before the view's other configurations.
pub fn frame_error(
    r: &Renderer,
    c: Config,
    reference: &mut [[f32; 4]],
    image: &mut [[f32; 4]],
) -> ImageError {
    r.copy_rows(image);
    if c.level == 0 && c.p == 1 {
        reference.copy_from_slice(image);
    }
    compare(reference, image, BACKGROUND)
}

/// The Pareto chart (SVG) of `rows`.
fn write_chart(
    a: &TradeoffArgs,
    lv: &Levels,
    rows: &[Row],
    (w, h): (u32, u32),
) -> anyhow::Result<PathBuf> {
    let points: Vec<chart::Point> = rows
        .iter()
        .map(|r| chart::Point {
            time_ms: r.time_ms,
            error_pct: r.mae_mean_pct,
            level: r.config.level,
            marker: match r.config.recon {
                Recon::None => chart::Marker::Exact,
                Recon::Nearest => chart::Marker::Nearest,
                Recon::Bilinear => chart::Marker::Bilinear,
            },
            label: r.config.label(),
            frontier: r.pareto,
        })
        .collect();
    let level_names: Vec<(usize, String)> = lv
        .levels
        .iter()
        .map(|&l| (l, format!("level {l}: {} cells", lv.mesh(l).tets().len())))
        .collect();
    let name = &lv.loaded.name;
    let title = format!(
        "{}: error against time, {w}x{h}, {}",
        Path::new(name)
            .file_name()
            .map_or(name.clone(), |s| s.to_string_lossy().into_owned()),
        n_views(a.views)
    );
    let svg = a.out.join("pareto.svg");
    plot::write_chart(&svg, &title, &points, &level_names)?;
    Ok(svg)
}

/// The montage of the selected configurations on view 0.
fn write_montage(
    a: &TradeoffArgs,
    m: &Measurement,
    selected: &[Config],
    (w, h): (u32, u32),
) -> anyhow::Result<PathBuf> {
    let tiles: Vec<(Vec<[u8; 3]>, Vec<String>)> = selected
        .iter()
        .filter_map(|c| {
            let img = &m.shots.iter().find(|s| s.0 == *c)?.1;
            let mc = m.measured.iter().find(|mc| mc.config == *c)?;
            let e = mc.errors.first()?;
            let mae = (e.mae[0] + e.mae[1] + e.mae[2]) / 3.0 * 100.0;
            let rgb = img.iter().map(|&p| display8(p, BACKGROUND)).collect();
            Some((rgb, tile_labels(c, mc.times_ms[0], mae, w)))
        })
        .collect();
    let (mw, mh, rgb) = montage(w, h, &tiles)?;
    let mpath = a.out.join("montage.png");
    write_png(&mpath, mw, mh, rgb)?;
    Ok(mpath)
}

/// Run `tetcast tradeoff`.
pub fn run(a: &TradeoffArgs) -> anyhow::Result<()> {
    let plan = plan(a)?;
    let (w, h) = plan.size;
    let lv = Levels::load(a, plan.want_levels.as_deref())?;
    let field = lv
        .loaded
        .mesh
        .active_field()
        .map(|f| f.name.clone())
        .unwrap_or_default();
    let mut scene = Scene {
        camera: Camera::framing(&lv.loaded.mesh),
        tf: tf_arg(a.tf.as_deref(), &lv.loaded)?,
        optics: OpticsKind::EmissionAbsorption,
        quantity: Quantity::Color,
        eps: None,
    };
    let m = measure(a, &lv, &mut scene, &plan.blocks, plan.size)?;
    let failures: u64 = m.measured.iter().map(|m| m.walk_failures).sum();
    if failures > 0 {
        eprintln!("tetcast: warning: {failures} rays failed to walk over all frames");
    }

    let rows = rows(&m.measured);
    let info = RunInfo {
        mesh: lv.loaded.name.clone(),
        field,
        width: w,
        height: h,
        views: a.views,
        repeats: a.repeats,
        threads: m.threads,
        command: format!(
            "tetcast tradeoff {} --size {w}x{h} --views {} --levels {} --blocks {} --repeats {}",
            lv.loaded.name, a.views, a.levels, a.blocks, a.repeats
        ),
    };
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut written: Vec<PathBuf> = Vec::new();
    for (name, text) in [
        ("tradeoff.md", markdown(&info, &rows)),
        ("tradeoff.csv", csv(&rows)),
        ("errors.txt", error_table(&info, &rows)),
    ] {
        let p = a.out.join(name);
        write_file(&p, text.as_bytes())?;
        written.push(p);
    }
    written.push(write_chart(a, &lv, &rows, plan.size)?);
    let selected = montage_configs(&lv.levels, &plan.blocks);
    written.push(write_montage(a, &m, &selected, plan.size)?);

    print_summary(&rows);
    for p in &written {
        println!("wrote           {}", p.display());
    }
    Ok(())
}

fn print_summary(rows: &[Row]) {
    println!(
        "{:<10} {:>9} {:>10} {:>8} {:>10} {:>8}  pareto",
        "config", "cells", "time ms", "speedup", "error %", "PSNR"
    );
    let mut front: Vec<&Row> = rows.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| a.time_ms.total_cmp(&b.time_ms));
    for r in &front {
        println!(
            "{:<10} {:>9} {:>10.2} {:>8.1} {:>10.3} {:>8}  *",
            r.config.label(),
            r.cells,
            r.time_ms,
            r.speedup,
            r.mae_mean_pct,
            psnr_text(r.psnr)
        );
    }
    println!(
        "{} configurations measured, {} on the Pareto frontier (shown); all in tradeoff.md",
        rows.len(),
        front.len()
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use tetcast_scheduler::{ConfigSet, ErrorModel, ErrorTable, LevelInfo};

    #[test]
    fn lists_parse() {
        assert_eq!(
            parse_list("1..9", "--blocks", 1, 9).unwrap(),
            (1..=9).collect::<Vec<_>>()
        );
        assert_eq!(
            parse_list("9,1..=3, 3", "--blocks", 1, 9).unwrap(),
            [1, 2, 3, 9]
        );
        for bad in ["0", "10", "3..2", "x", "1,,2", ""] {
            let e = parse_list(bad, "--blocks", 1, 9).unwrap_err().to_string();
            assert!(e.contains("--blocks"), "{bad}: {e}");
        }
    }

    #[test]
    fn views_keep_distance_and_height() {
        let base = Camera::auto([0.0; 3], [2.0, 1.0, 1.0]);
        let v = views(&base, 4);
        let d = |c: &Camera| (DVec3::from(c.eye) - DVec3::from(c.target)).length();
        assert_eq!(v[0], base);
        for c in &v {
            assert!((d(c) - d(&base)).abs() < 1e-12);
            assert!((c.eye[2] - base.eye[2]).abs() < 1e-12);
            assert_eq!(c.target, base.target);
        }
        // A quarter turn: (x, y) -> (-y, x) about the target.
        let rel = |c: &Camera, i: usize| c.eye[i] - c.target[i];
        assert!((rel(&v[1], 0) + rel(&base, 1)).abs() < 1e-12);
        assert!((rel(&v[1], 1) - rel(&base, 0)).abs() < 1e-12);
    }

    #[test]
    fn montage_picks_and_sizes() {
        let all: Vec<u32> = (1..=9).collect();
        let labels: Vec<String> = montage_configs(&[0, 1, 2], &all)
            .iter()
            .map(Config::label)
            .collect();
        assert_eq!(
            labels,
            ["L0 p1", "L0 p3 n", "L0 p9 n", "L0 p9 b", "L2 p1", "L2 p9 b"]
        );
        assert_eq!(montage_configs(&[0], &[1]).len(), 1);
        let tile = (vec![[7u8, 8, 9]; 12], vec!["A".to_string()]);
        let (mw, mh, rgb) = montage(4, 3, &[tile.clone(), tile]).unwrap();
        assert_eq!(mw, 8);
        assert_eq!(rgb.len(), (mw * mh * 3) as usize);
        // The last pixel is the tile's last pixel.
        assert_eq!(&rgb[rgb.len() - 3..], &[7, 8, 9]);
    }

    /// The whole pipeline on the small demo mesh, level 0: p = 1 is exact,
    /// and the error table written is accepted by the scheduler for the
    /// set replay builds (level 0, blocks 1..=9).
    #[test]
    fn error_table_fits_the_replay_set() {
        let mesh =
            tetcast_core::demo::demo_mesh_sized(tetcast_core::demo::DemoSize::Small).unwrap();
        let (w, h) = (24u32, 20u32);
        let blocks: Vec<u32> = (1..=9).collect();
        let f = mesh.active_field().unwrap();
        let scene = Scene {
            camera: Camera::framing(&mesh),
            tf: tetcast_core::render::tf::TransferFunction::auto_from_values(
                &f.values,
                mesh.diagonal() as f64,
            ),
            optics: OpticsKind::EmissionAbsorption,
            quantity: Quantity::Color,
            eps: None,
        };
        let mut r = Renderer::new(
            &mesh,
            RenderOptions {
                threads: 1,
                max_width: w,
                max_height: h,
                ..RenderOptions::default()
            },
        )
        .unwrap();
        r.render(&scene, w, h).unwrap();
        let exact = r.image().to_vec();
        let measured: Vec<Measured> = level_configs(0, &blocks)
            .into_iter()
            .map(|c| {
                r.render_mode(&scene, w, h, c.recon.mode(c.p)).unwrap();
                Measured {
                    config: c,
                    cells: mesh.tets().len() as u64,
                    times_ms: vec![1.0 / f64::from(c.p)],
                    errors: vec![compare(&exact, r.image(), [0.0; 3])],
                    walk_failures: 0,
                }
            })
            .collect();
        let rows = rows(&measured);
        assert_eq!(rows[0].mae_mean_pct, 0.0);
        assert!(rows.iter().skip(1).any(|r| r.mae_mean_pct > 0.0));
        let info = RunInfo {
            mesh: "small".into(),
            field: f.name.clone(),
            width: w,
            height: h,
            views: 1,
            repeats: 1,
            threads: 1,
            command: String::new(),
        };
        let text = error_table(&info, &rows);
        let table = ErrorTable::parse(&text).unwrap();
        assert_eq!(table.entries.len(), 9);
        let replay_blocks: Vec<u8> = (1..=9).collect();
        let set = ConfigSet::grid(
            w,
            h,
            &[LevelInfo::new(mesh.tets().len() as u64)],
            &replay_blocks,
        )
        .unwrap();
        let model = ErrorModel::from_table(&set, &table).unwrap();
        assert_eq!(model.error(set.index_of(0, 1).unwrap()), Some(0.0));
        // The table carries the bilinear rows' errors.
        let b9 = rows
            .iter()
            .find(|r| r.config.p == 9 && r.config.recon == Recon::Bilinear)
            .unwrap();
        let m9 = model.error(set.index_of(0, 9).unwrap()).unwrap();
        assert!((m9 - b9.mae_mean_pct).abs() < 1e-6);
    }
}
