//! The calibrated error model: what `tetcast replay` and `tetcast view`
//! choose by when no `--errors` table is named.
//!
//! The scheduler compares configurations by expected error, which is a
//! property of the data set, so it is measured, not guessed: on first use
//! of a mesh (with its levels and transfer function) every configuration
//! the controller can choose, each level at blocks 1..=9 with bilinear
//! reconstruction, is rendered on a few views at a reduced size and
//! compared with the exact image of level 0, as `tetcast tradeoff` does
//! (its views, its configurations and its per-frame error are used here
//! as they are). The unit is that of `render --compare-exact`: the mean
//! absolute RGB difference, in percent of full scale.
//!
//! Why it looks as it does:
//!
//! * **Small.** [`SIDE`] (128) pixels on the longer side and half that,
//!   [`VIEWS`] (3) views: `2 x 3 x levels x 9` frames, of which only the
//!   `2 x 3 x levels` exact ones trace every pixel (a block frame traces
//!   1/p² of them), so the rays traced are about 5.8 exact 128² frames per
//!   level, a few tenths of a second on the demo, and a first `replay demo`
//!   stays quick. The frames are rendered by the loop's own renderers (a
//!   frame smaller than their capacity is an ordinary frame), so nothing
//!   more is built.
//! * **Scaled to the loop's size.** A level's error has two parts. Its
//!   p = 1 frame against level 0 is a property of the mesh, the same at
//!   every size (on the demo: 0.3507, 0.3506 and 0.3506 % for level 4 at
//!   128², 256² and 512²), and is kept as measured. The block's part, over
//!   that, falls as the pixels get smaller: as the pixel size to a power α,
//!   1 where sharp features dominate (a block misplaces the pixels within
//!   p/2 of an edge) and 2 for smooth ones (bilinear error goes with the
//!   square of the spacing). α is measured, not assumed: the table is
//!   measured at two sizes, and α is the median over levels and blocks 3..=9
//!   of the block parts' fall from the half size to the full one, clamped
//!   to [1, 2] (the demo's fall from 128² to 256² and 512² gives 1.5 to
//!   1.7). A tie-breaker of 1e-6 % per block step and per level keeps the
//!   order strict where two images are equal (an empty view), as the
//!   scheduler's refinement needs.
//! * **Cached beside the pyramid.** Each table (at its size, before
//!   scaling) is a `level block error` text file, the form
//!   `tetcast tradeoff` writes and `--errors` reads, named after the
//!   pyramid's file (which carries the content key of the mesh and its
//!   field) and a key of everything else it depends on: the transfer
//!   function, the calibration size and views, and each level's size. A
//!   table that does not parse or does not cover the levels is measured
//!   again; a cache folder that cannot be written is warned about and
//!   the loop goes on with the table in memory.

use crate::frame::BLOCKS;
use crate::levels::LoopMeshes;
use crate::output::write_file;
use crate::progress::Reporter;
use crate::tradeoff::{frame_error, level_configs, mean_mae_pct, views, Recon};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tetcast_core::lod::Fnv;
use tetcast_core::progress::Progress;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::metrics::ImageError;
use tetcast_core::render::{Renderer, Scene};
use tetcast_scheduler::{ConfigSet, ErrorModel, ErrorTable};

/// The longer side of the calibration frames, pixels.
pub const SIDE: u32 = 128;

/// Views measured: the framing camera turned by k·360°/VIEWS.
pub const VIEWS: u32 = 3;

/// Tie-breaker per block step and per level, in percent.
const TIE: f64 = 1e-6;

/// Largest cached table read, bytes (one is a few kilobytes).
const MAX_FILE: u64 = 1 << 20;

/// The format of the cached table; a change makes old files stale.
const VERSION: u32 = 1;

/// Where a calibration came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// Read from the cache.
    Cached,
    /// Measured now: frames rendered and rays traced.
    Measured { frames: u64, rays: u64 },
}

/// An error table measured at one size.
#[derive(Clone, Debug)]
pub struct Measured {
    /// `(level, block, error %)` for every level and block 1..=9.
    pub table: ErrorTable,
    /// The frames' size.
    pub size: (u32, u32),
}

impl Measured {
    /// The error of `(level, block)`.
    fn at(&self, level: u8, block: u8) -> Option<f64> {
        self.table
            .entries
            .iter()
            .find(|e| e.level == level && e.block == block)
            .map(|e| e.error)
    }
}

/// The error tables of a loop, at the calibration size and half that.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// At the calibration size.
    pub full: Measured,
    /// At half of it.
    pub half: Measured,
    /// The cache file of `full` (`half`'s is beside it).
    pub file: PathBuf,
    /// Read or measured.
    pub origin: Origin,
}

/// The calibration size of a `w x h` loop: the same aspect, the longer side
/// [`SIDE`] (or the loop's own size when that is smaller).
pub fn calibration_size(w: u32, h: u32) -> (u32, u32) {
    let long = w.max(h);
    if long <= SIDE {
        return (w.max(1), h.max(1));
    }
    let s = f64::from(SIDE) / f64::from(long);
    let side = |x: u32| ((f64::from(x) * s).round() as u32).clamp(1, SIDE);
    (side(w), side(h))
}

/// Half of a calibration size (at least one pixel a side).
fn half_size((w, h): (u32, u32)) -> (u32, u32) {
    ((w / 2).max(1), (h / 2).max(1))
}

/// The key of what a table depends on beyond the pyramid file's name.
fn key(meshes: &LoopMeshes, scene: &Scene, size: (u32, u32)) -> u64 {
    let mut h = Fnv::default();
    h.u32(VERSION);
    h.u32(size.0);
    h.u32(size.1);
    h.u32(VIEWS);
    let levels = meshes.meshes();
    h.u64(levels.len() as u64);
    for m in levels {
        h.u64(m.tet_count() as u64);
        h.u64(m.vertex_count() as u64);
    }
    let tf = &scene.tf;
    h.u64(tf.len() as u64);
    for i in 0..tf.len() {
        h.u64(tf.s[i].to_bits());
        for c in tf.rgb[i] {
            h.u64(c.to_bits());
        }
        h.u64(tf.tau[i].to_bits());
    }
    h.finish()
}

/// The cache file of a table keyed `key` beside `pyramid_file`; `tag`
/// tells the two sizes apart.
fn cache_file(pyramid_file: &Path, key: u64, tag: &str) -> PathBuf {
    let stem = pyramid_file
        .file_stem()
        .map_or_else(|| "mesh".into(), |s| s.to_string_lossy().into_owned());
    pyramid_file.with_file_name(format!("{stem}.errors-{key:016x}{tag}.txt"))
}

/// Whether `table` holds one entry for every level in `0..levels` and block
/// in 1..=9, and nothing else.
fn covers(table: &ErrorTable, levels: usize) -> bool {
    table.entries.len() == levels * BLOCKS.len()
        && (0..levels).all(|l| {
            BLOCKS.iter().all(|&p| {
                table
                    .entries
                    .iter()
                    .filter(|e| usize::from(e.level) == l && e.block == p)
                    .count()
                    == 1
            })
        })
}

/// The cached table in `file`, if it is there and whole; a rejected one is
/// said so on stderr.
fn read_cached(file: &Path, levels: usize) -> Option<ErrorTable> {
    let len = std::fs::metadata(file).ok()?.len();
    let why = if len > MAX_FILE {
        format!("{len} bytes, more than a table has")
    } else {
        match std::fs::read_to_string(file).map(|t| ErrorTable::parse(&t)) {
            Ok(Ok(t)) if covers(&t, levels) => return Some(t),
            Ok(Ok(_)) => format!(
                "it does not cover levels 0..={} at blocks 1..=9",
                levels - 1
            ),
            Ok(Err(e)) => e.to_string(),
            Err(e) => e.to_string(),
        }
    };
    eprintln!(
        "tetcast: warning: {} was rejected ({why}); calibrating again",
        file.display()
    );
    None
}

/// The table's text: a header, then `level block error` lines.
fn table_text(name: &str, size: (u32, u32), levels: usize, table: &ErrorTable) -> String {
    let mut s = format!(
        "# tetcast calibrated error model (format {VERSION}), measured on first use\n\
         # mesh {name}, {levels} levels, {}x{}, {VIEWS} views\n\
         # error: mean absolute RGB error (mean of R, G, B) in percent of full scale,\n\
         # against the exact image of level 0; bilinear reconstruction for p > 1\n\
         # level block error\n",
        size.0, size.1
    );
    for e in &table.entries {
        s.push_str(&format!("{} {} {:.6}\n", e.level, e.block, e.error));
    }
    s
}

/// Measure the table at `size`: every level (`renderers`, level 0 first)
/// at blocks 1..=9 on [`VIEWS`] views of `base`, with `scene`'s transfer
/// function; `rays` counts the rays traced.
fn measure(
    renderers: &mut [Renderer],
    scene: &Scene,
    base: &Camera,
    size: (u32, u32),
    bar: &Reporter,
    rays: &mut u64,
) -> anyhow::Result<Measured> {
    let (w, h) = size;
    let blocks: Vec<u32> = BLOCKS.iter().map(|&p| u32::from(p)).collect();
    let levels = renderers.len();
    let mut scene = scene.clone();
    let npx = (w * h) as usize;
    let (mut reference, mut image) = (vec![[0f32; 4]; npx], vec![[0f32; 4]; npx]);
    let mut errors: Vec<Vec<ImageError>> = vec![Vec::new(); levels * blocks.len()];
    for (v, cam) in views(base, VIEWS).into_iter().enumerate() {
        scene.camera = cam;
        for (l, r) in renderers.iter_mut().enumerate() {
            let note = format!("{w}x{h}, view {}/{VIEWS}, level {l}", v + 1);
            let configs = level_configs(l, &blocks);
            for c in configs.into_iter().filter(|c| c.recon != Recon::Nearest) {
                let st = r
                    .render_mode(&scene, w, h, c.recon.mode(c.p))
                    .with_context(|| format!("calibrating at {w}x{h}: view {v}, {}", c.label()))?;
                *rays += st.rays_traced;
                let slot = l * blocks.len() + (c.p as usize - 1);
                errors[slot].push(frame_error(r, c, &mut reference, &mut image));
                bar.advance(1, &note);
            }
        }
    }
    let mut table = ErrorTable::new();
    for l in 0..levels {
        for &p in &BLOCKS {
            let mae = mean_mae_pct(&errors[l * blocks.len() + usize::from(p) - 1]);
            let level = u8::try_from(l).context("more than 255 levels")?;
            table
                .push(level, p, (mae[0] + mae[1] + mae[2]) / 3.0)
                .map_err(|e| anyhow::anyhow!("calibration table: {e}"))?;
        }
    }
    Ok(Measured { table, size })
}

/// The calibration of a `w x h` loop over `meshes`, rendered by
/// `renderers` (one per level, level 0 first) with `scene`'s transfer
/// function, on views about the framing camera of level 0: read from
/// beside the pyramid's file, or measured and written there.
pub fn calibrate(
    renderers: &mut [Renderer],
    scene: &Scene,
    meshes: &LoopMeshes,
    (w, h): (u32, u32),
) -> anyhow::Result<Calibration> {
    let name = &meshes.loaded.name;
    let sizes = [calibration_size(w, h), half_size(calibration_size(w, h))];
    let k = key(meshes, scene, sizes[0]);
    let files = [
        cache_file(&meshes.pyramid_file, k, ""),
        cache_file(&meshes.pyramid_file, k, "-half"),
    ];
    let levels = renderers.len();
    if let (Some(full), Some(half)) = (
        read_cached(&files[0], levels),
        read_cached(&files[1], levels),
    ) {
        eprintln!("tetcast: error model loaded from {}", files[0].display());
        let [file, _] = files;
        return Ok(Calibration {
            full: Measured {
                table: full,
                size: sizes[0],
            },
            half: Measured {
                table: half,
                size: sizes[1],
            },
            file,
            origin: Origin::Cached,
        });
    }
    let frames = 2 * u64::from(VIEWS) * (levels * BLOCKS.len()) as u64;
    let [(w0, h0), (w1, h1)] = sizes;
    eprintln!(
        "tetcast: calibrating the error model of {name}: {frames} frames at {w0}x{h0} and \
         {w1}x{h1} ({VIEWS} views x {levels} levels x blocks 1..=9), once for this mesh and \
         transfer function"
    );
    let bar = Reporter::new(format!("calibrating {name}"), Duration::ZERO);
    bar.start("frames", frames);
    let base = Camera::framing(&meshes.loaded.mesh);
    let mut rays = 0;
    let full = measure(renderers, scene, &base, sizes[0], &bar, &mut rays)?;
    let half = measure(renderers, scene, &base, sizes[1], &bar, &mut rays)?;
    bar.finish();
    for (m, f) in [&full, &half].into_iter().zip(&files) {
        match write_file(f, table_text(name, m.size, levels, &m.table).as_bytes()) {
            Ok(()) => eprintln!("tetcast: error model written to {}", f.display()),
            Err(e) => eprintln!("tetcast: warning: {e:#}; the error model is not cached"),
        }
    }
    let [file, _] = files;
    Ok(Calibration {
        full,
        half,
        file,
        origin: Origin::Measured { frames, rays },
    })
}

/// Block parts smaller than this (percent) say nothing about their fall.
const TINY: f64 = 1e-4;

impl Calibration {
    /// How the block's part of the error falls with the pixel size: the
    /// median over levels and blocks 3..=9 of its fall from the half size
    /// to the full one, as a power of the sizes' ratio, within [1, 2] (1
    /// where nothing was measurable).
    pub fn alpha(&self) -> f64 {
        let ratio = f64::from(self.full.size.0) / f64::from(self.half.size.0.max(1));
        if ratio <= 1.0 {
            return 1.0;
        }
        let mut falls: Vec<f64> = Vec::new();
        for e in &self.full.table.entries {
            if e.block < 3 {
                continue;
            }
            let (Some(f1), Some(h1), Some(hp)) = (
                self.full.at(e.level, 1),
                self.half.at(e.level, 1),
                self.half.at(e.level, e.block),
            ) else {
                continue;
            };
            let (bf, bh) = (e.error - f1, hp - h1);
            if bf > TINY && bh > TINY {
                falls.push((bh / bf).ln() / ratio.ln());
            }
        }
        if falls.is_empty() {
            return 1.0;
        }
        falls.sort_by(f64::total_cmp);
        falls[falls.len() / 2].clamp(1.0, 2.0)
    }

    /// The expected error of each configuration of `set` (the loop's size),
    /// in percent: the level's own error as measured, the block's part
    /// scaled from the calibration size to the loop's width (see the module
    /// doc).
    pub fn model(&self, set: &ConfigSet) -> anyhow::Result<ErrorModel> {
        let s = (f64::from(self.full.size.0) / f64::from(set.width().max(1))).min(1.0);
        let scale = s.powf(self.alpha());
        let mut scaled = ErrorTable::new();
        for c in set.configs() {
            let (Some(e1), Some(ep)) = (self.full.at(c.level, 1), self.full.at(c.level, c.block))
            else {
                anyhow::bail!(
                    "{}: no error for level {} at block {}",
                    self.file.display(),
                    c.level,
                    c.block
                );
            };
            let tie = TIE * (f64::from(c.block - 1) + f64::from(c.level));
            scaled
                .push(c.level, c.block, e1 + (ep - e1) * scale + tie)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        ErrorModel::from_table(set, &scaled)
            .map_err(|e| anyhow::anyhow!("{}: {e}", self.file.display()))
    }

    /// How it was made, for the printout.
    pub fn describe(&self) -> String {
        let ((w, h), a) = (self.full.size, self.alpha());
        match &self.origin {
            Origin::Cached => format!(
                "calibrated at {w}x{h} on {VIEWS} views (block error falling as pixel size^{a:.2}), {}",
                self.file.display()
            ),
            Origin::Measured { frames, rays } => format!(
                "calibrated now at {w}x{h} on {VIEWS} views (block error falling as pixel size^{a:.2}): \
                 {frames} frames, {rays} rays"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tetcast_scheduler::LevelInfo;

    #[test]
    fn calibration_keeps_the_aspect_at_a_reduced_size() {
        assert_eq!(calibration_size(1920, 1080), (128, 72));
        assert_eq!(calibration_size(1024, 1024), (128, 128));
        assert_eq!(calibration_size(64, 48), (64, 48));
        assert_eq!(calibration_size(4096, 1), (128, 1));
    }

    fn table(levels: u8, f: impl Fn(u8, u8) -> f64) -> ErrorTable {
        let mut t = ErrorTable::new();
        for l in 0..levels {
            for p in BLOCKS {
                t.push(l, p, f(l, p)).unwrap();
            }
        }
        t
    }

    /// A calibration whose block part at the full size is `b(l, p)` and
    /// at the half size `fall` times that; level `l` costs `0.5 l`.
    fn cal(levels: u8, fall: f64, b: impl Fn(u8, u8) -> f64) -> Calibration {
        let at = |k: f64| table(levels, |l, p| 0.5 * f64::from(l) + k * b(l, p));
        Calibration {
            full: Measured {
                table: at(1.0),
                size: (128, 128),
            },
            half: Measured {
                table: at(fall),
                size: (64, 64),
            },
            file: PathBuf::from("t.txt"),
            origin: Origin::Cached,
        }
    }

    #[test]
    fn the_block_part_falls_with_the_pixel_size_as_measured() {
        let step = |_: u8, p: u8| 0.1 * f64::from(p - 1);
        // The block part triples from the full size to the half: α = log2 3.
        let c = cal(2, 3.0, step);
        assert!((c.alpha() - 3f64.log2()).abs() < 1e-9, "{}", c.alpha());
        // Outside [1, 2]: clamped; nothing measurable: 1.
        assert_eq!(cal(2, 1.5, step).alpha(), 1.0);
        assert_eq!(cal(2, 8.0, step).alpha(), 2.0);
        assert_eq!(cal(2, 3.0, |_, _| 0.0).alpha(), 1.0);
        let set = ConfigSet::grid(
            512,
            512,
            &[LevelInfo::new(1000), LevelInfo::new(100)],
            &BLOCKS,
        )
        .unwrap();
        // Four times the size at α = 2: a sixteenth of the block's part.
        let m = cal(2, 4.0, step).model(&set).unwrap();
        let e = |l, p| m.error(set.index_of(l, p).unwrap()).unwrap();
        assert!((e(0, 9) - (0.8 / 16.0 + 8e-6)).abs() < 1e-12, "{}", e(0, 9));
        assert!((e(1, 1) - (0.5 + 1e-6)).abs() < 1e-12);
        assert!((e(1, 5) - (0.5 + 0.4 / 16.0 + 5e-6)).abs() < 1e-12);
        // At the calibration's own size, the table as measured.
        let small = ConfigSet::grid(128, 128, &[LevelInfo::new(1000)], &BLOCKS).unwrap();
        let m = cal(1, 4.0, step).model(&small).unwrap();
        assert!((m.error(small.index_of(0, 9).unwrap()).unwrap() - (0.8 + 8e-6)).abs() < 1e-12);
        // All images equal: still strictly increasing in p, exact first.
        let m0 = cal(1, 4.0, |_, _| 0.0).model(&small).unwrap();
        for p in 2..=9u8 {
            let i = |p| small.index_of(0, p).unwrap();
            assert!(m0.error(i(p)) > m0.error(i(p - 1)));
        }
        assert_eq!(m0.best_index(), small.index_of(0, 1).unwrap());
    }

    #[test]
    fn cached_tables_must_cover_every_level_and_block() {
        let t = table(2, |l, p| f64::from(l + p));
        assert!(covers(&t, 2));
        assert!(!covers(&t, 3));
        let mut short = t.clone();
        short.entries.pop();
        assert!(!covers(&short, 2));
        let mut dup = t.clone();
        dup.entries[1] = dup.entries[0];
        assert!(!covers(&dup, 2));
        // The text written reads back as the same table.
        let text = table_text("demo", (128, 96), 2, &t);
        let back = ErrorTable::parse(&text).unwrap();
        assert!(covers(&back, 2));
        assert_eq!(back.entries[17].error, t.entries[17].error);
    }
}
