//! The levels of detail of a scheduled loop, shared by `tetcast replay` and
//! `tetcast view`: the meshes (the mesh as loaded, then its pyramid's
//! levels), the configurations the controller chooses from, and one
//! renderer per level, all made before the first frame.
//!
//! Both loops render the same knobs, so they are built here once: a viewer
//! that built its levels differently from replay would be scheduled on a
//! different set than the one replay measures. Both also [`warm`] every
//! renderer before the first timed frame: a level's first frame would
//! otherwise pay for faulting in its buffers and growing its bins, and
//! miss its budget for that alone.

use crate::cli::MeshArgs;
use crate::frame::BLOCKS;
use crate::load::{load, Loaded};
use crate::pyramid::{default_path, load_pyramid};
use anyhow::Context;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tetcast_core::lod::LodOptions;
use tetcast_core::render::{Mode, Reconstruct, RenderOptions, Renderer, Scene};
use tetcast_core::Mesh;
use tetcast_scheduler::{ConfigSet, LevelInfo, Ticks};

/// The meshes of a loop.
pub struct LoopMeshes {
    /// The mesh as loaded (level 0).
    pub loaded: Loaded,
    /// Levels 1.. of its pyramid (empty without levels).
    pub levels: Vec<Mesh>,
    /// The pyramid's file: the one named by --lod-file, else the one in
    /// the cache folder (which need not exist when the levels are left
    /// out). The calibrated error table is cached beside it.
    pub pyramid_file: PathBuf,
}

impl LoopMeshes {
    /// Load the mesh `args` names and, unless `no_levels` (or `--lod N`,
    /// which renders that one level), its pyramid: from `--lod-file`,
    /// else the cache folder, built there when missing.
    pub fn load(args: &MeshArgs, no_levels: bool) -> anyhow::Result<LoopMeshes> {
        let loaded = load(&Self::level0_args(args, no_levels))?;
        Self::with_loaded(loaded, args, no_levels)
    }

    /// What level 0 is loaded from: with the levels in the loop,
    /// `--lod-file` names the pyramid of the levels, not one level.
    pub fn level0_args(args: &MeshArgs, no_levels: bool) -> MeshArgs {
        let mut mesh_args = args.clone();
        if Self::with_levels(args, no_levels) {
            mesh_args.lod_file = None;
        }
        mesh_args
    }

    /// Whether the pyramid's levels are in the loop.
    fn with_levels(args: &MeshArgs, no_levels: bool) -> bool {
        !no_levels && args.lod == 0
    }

    /// The loop's meshes with `loaded` (from [`LoopMeshes::level0_args`])
    /// as level 0.
    pub fn with_loaded(
        loaded: Loaded,
        args: &MeshArgs,
        no_levels: bool,
    ) -> anyhow::Result<LoopMeshes> {
        let cached = || default_path(&loaded.mesh, &loaded.name, &LodOptions::default());
        let (levels, pyramid_file) = if Self::with_levels(args, no_levels) {
            let file = match &args.lod_file {
                Some(f) => f.clone(),
                None => cached()?,
            };
            let p = load_pyramid(&loaded.mesh, &loaded.name, args.lod_file.as_deref())?;
            (p.into_meshes(), file)
        } else {
            (Vec::new(), cached()?)
        };
        Ok(LoopMeshes {
            loaded,
            levels,
            pyramid_file,
        })
    }

    /// Every level's mesh, level 0 first.
    pub fn meshes(&self) -> Vec<&Mesh> {
        std::iter::once(&self.loaded.mesh)
            .chain(&self.levels)
            .collect()
    }

    /// Cells of each level, level 0 first (at least 1 each).
    pub fn cells(&self) -> Vec<u64> {
        self.meshes()
            .iter()
            .map(|m| (m.tets().len() as u64).max(1))
            .collect()
    }

    /// The configurations of a `w x h` loop: blocks 1..=9 on every level.
    pub fn config_set(&self, (w, h): (u32, u32)) -> anyhow::Result<ConfigSet> {
        let infos: Vec<LevelInfo> = self.cells().into_iter().map(LevelInfo::new).collect();
        ConfigSet::grid(w, h, &infos, &BLOCKS)
            .map_err(|e| anyhow::anyhow!("configurations for {w}x{h}: {e}"))
    }

    /// One renderer per level, level 0 first.
    pub fn renderers(&self, opts: RenderOptions) -> anyhow::Result<Vec<Renderer>> {
        let mut renderers = Vec::with_capacity(self.levels.len() + 1);
        for (l, m) in self.meshes().into_iter().enumerate() {
            renderers.push(
                Renderer::new(m, opts)
                    .with_context(|| format!("preparing level {l} of {}", self.loaded.name))?,
            );
        }
        Ok(renderers)
    }
}

/// What warming the renderers of a loop found.
#[derive(Clone, Copy, Debug)]
pub struct Warmed {
    /// How long warming took.
    pub took: Duration,
    /// What a cut frame at this size takes after its deadline: the fill of
    /// its unfinished tiles and the reconstruction, which grow with the
    /// pixels (the least of three frames of the first renderer cut at
    /// once). The scheduler's deadline leaves room for it from the first
    /// frame on ([`ControllerParams::initial_overrun`](tetcast_scheduler::ControllerParams::initial_overrun)).
    pub tail: Ticks,
}

/// Block size of the frames that measure [`Warmed::tail`]: the cut frames
/// at display sizes are of blocks 4 to 6, and the fill is larger for
/// smaller blocks.
const TAIL_BLOCK: u32 = 4;

/// Warm `renderers` (each level's, and any other a loop renders with) for
/// `w x h` frames of `scene` before the timed loop starts
/// ([`Renderer::warm`]: one untimed block 9 frame each, all on the shared
/// workers), and measure what a cut frame takes after its deadline.
pub fn warm(
    renderers: &mut [&mut Renderer],
    scene: &Scene,
    (w, h): (u32, u32),
) -> anyhow::Result<Warmed> {
    let Some(workers) = renderers.first().map(|r| r.workers()) else {
        return Ok(Warmed {
            took: Duration::ZERO,
            tail: Ticks::ZERO,
        });
    };
    let t0 = Instant::now();
    let tail = workers.install(|| {
        for (l, r) in renderers.iter_mut().enumerate() {
            r.warm(scene, w, h)
                .with_context(|| format!("warming renderer {l} for {w}x{h}"))?;
        }
        let mut tail = f64::INFINITY;
        if let Some(r) = renderers.first_mut() {
            for _ in 0..3 {
                let mode = Mode::BlockAnytime {
                    p: TAIL_BLOCK,
                    deadline: Instant::now(),
                    reconstruct: Reconstruct::Bilinear,
                    resume: false,
                };
                let st = r
                    .render_mode(scene, w, h, mode)
                    .with_context(|| format!("measuring a cut frame at {w}x{h}"))?;
                tail = tail.min(st.t_reconstruct);
            }
        }
        anyhow::Ok(tail)
    })?;
    Ok(Warmed {
        took: t0.elapsed(),
        tail: Ticks::from_secs_f64(if tail.is_finite() { tail } else { 0.0 }),
    })
}
