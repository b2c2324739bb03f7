//! [`Renderer`]: built once per mesh and image capacity, it owns every
//! buffer a frame needs and runs the frame's steps in order.
//!
//! A frame is: the sample state's transition for the mode
//! ([`Samples`]), setup (epoch, eye nudge, the frame's constants),
//! projection and near cells (skipped when a run continues on the view it
//! projected), the item loop (`frame.rs`) over the mode's [`Plan`], the
//! reconstruction, and the statistics. Every step reuses the renderer's
//! buffers, so a warm frame allocates nothing. The threads and their
//! scratch are the process's [`Workers`], shared with every other renderer
//! of the same thread count.
//!
//! ## What a frame shows
//! The reconstruction writes what [`Renderer::set_output`] asks for: the
//! raw `(C, A)` image ([`Renderer::image`], the default), the 8-bit RGBA
//! display image over a background ([`Renderer::display_image`], what a
//! window shows), or both. A viewer asks for the display image alone, so a
//! frame makes no full-size `f32` image at all; outputs that read raw
//! values (EXR, comparisons, diagnostic quantities) ask for the raw one.

use super::camera::View;
use super::cells::{self, BFace, Cells, MAX_CELLS};
use super::cpu::Isa;
use super::frame::{trace_items, Traced};
use super::metrics::display_rgba8;
use super::mode::{plan, Finish, Plan, LEVELS};
use super::near::{eye_on_skeleton, Near};
use super::optics::{self, Optics};
use super::plucker::{self, Ortho, Persp, Proj};
use super::pool::Workers;
use super::project::Bins;
use super::reconstruct::{blank_tiles, fill_unfinished_tiles, reconstruct, Rebuild, Target};
use super::stats::{Counters, FrameStats};
use super::store::{cell_of, Projected, Run, SampleStore, Samples, Shading, TileBits, Tiles};
use super::tf::TransferFunction;
use super::tile::TileCtx;
use super::types::{
    size_in_range, Mode, OpticsKind, Output, Quantity, Reconstruct, RenderError, RenderOptions,
    Scene,
};
use super::vcache::{FrameK, VertexCache};
use super::walk::Walker;
use crate::mesh::Mesh;
use glam::DVec3;
use std::sync::Arc;
use std::time::Instant;

/// An exact ray caster for one mesh, owning every buffer a frame needs.
pub struct Renderer {
    pub(super) cells: Cells,
    pub(super) bfaces: Vec<BFace>,
    /// Vertices, scalars and their frame coordinates.
    pub(super) vcache: VertexCache,
    pub(super) lo: DVec3,
    pub(super) hi: DVec3,
    pub(super) epoch: u32,
    pub(super) opts: RenderOptions,
    /// Face boxes and tile bins, reused per frame.
    pub(super) bins: Bins,
    pub(super) near: Near,
    pub(super) grows_pending: u64,
    /// The traced samples, row-major.
    pub(super) sample_store: SampleStore,
    /// The reconstructed raw image, row-major: what [`Renderer::image`]
    /// returns (empty unless the output asks for it).
    pub(super) raw: Vec<[f32; 4]>,
    /// The reconstructed display image, row-major: what
    /// [`Renderer::display_image`] returns (empty unless asked for).
    pub(super) rgba: Vec<[u8; 4]>,
    /// What the reconstruction writes.
    pub(super) output: Output,
    /// The empty ray's value of the last frame, which the blank tiles hold.
    pub(super) empty: [f32; 4],
    /// Per tile of the frame, whether the reconstruction may fill it with
    /// the empty value, and scratch to compute it.
    pub(super) blank: Vec<bool>,
    pub(super) blank_tmp: Vec<bool>,
    /// Which tiles the images hold blank, and for what ([`HeldBlank`]).
    pub(super) shown_blank: HeldBlank,
    /// What the twice-compiled kernels run on this CPU, found once.
    pub(super) isa: Isa,
    /// Pixels to trace in [`Mode::Masked`] frames, row-major.
    pub(super) mask: Vec<u8>,
    /// Per tile of the frame, the levels of its plan traced.
    pub(super) tile_bits: TileBits,
    /// What `sample_store` and `tile_bits` hold for the next frame.
    pub(super) held: Samples,
    /// The scene's shading, which `held` is tagged with.
    pub(super) shading: Shading,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) workers: Arc<Workers>,
}

impl Renderer {
    /// Build a renderer for `mesh`'s active field.
    pub fn new(mesh: &Mesh, opts: RenderOptions) -> Result<Renderer, RenderError> {
        let scalars = mesh.scalars().ok_or(RenderError::NoField)?;
        if mesh.tet_count() >= MAX_CELLS as usize {
            return Err(RenderError::TooLarge(mesh.tet_count()));
        }
        if !size_in_range(opts.max_width, opts.max_height) {
            return Err(RenderError::Capacity {
                w: opts.max_width,
                h: opts.max_height,
            });
        }
        // The mesh's positions, cells and neighbours are shared, not copied.
        let cells = Cells::of(mesh);
        let bfaces = cells::boundary_faces(mesh);
        let pos = mesh.shared().positions;
        let (lo, hi) = mesh.bounds();
        let workers = Workers::shared(opts.threads)?;
        let capacity = Tiles::of(opts.max_width, opts.max_height);
        let ntiles = capacity.count();
        let pixels = (opts.max_width * opts.max_height) as usize;
        Ok(Renderer {
            vcache: VertexCache::new(pos, scalars.to_vec(), cells.len(), opts.lazy),
            bins: Bins::new(bfaces.len(), ntiles),
            cells,
            bfaces,
            near: Near::new(),
            grows_pending: 0,
            lo: lo.as_dvec3(),
            hi: hi.as_dvec3(),
            epoch: 0,
            opts,
            sample_store: SampleStore::new(capacity),
            raw: vec![[0.0; 4]; pixels],
            rgba: Vec::new(),
            output: Output::Raw,
            empty: [0.0; 4],
            blank: vec![false; ntiles],
            blank_tmp: vec![false; ntiles],
            shown_blank: HeldBlank {
                key: None,
                tiles: vec![false; ntiles],
            },
            isa: Isa::detect(),
            mask: vec![0; pixels],
            tile_bits: TileBits::new(ntiles),
            held: Samples::Stale,
            shading: Shading::new(),
            width: 0,
            height: 0,
            workers,
        })
    }

    /// Replace the rendered scalar (one value per vertex).
    pub fn set_scalars(&mut self, s: &[f32]) -> Result<(), RenderError> {
        if s.len() != self.vcache.scalar.len() {
            return Err(RenderError::NoField);
        }
        self.vcache.scalar.copy_from_slice(s);
        // Cached records carry the scalar: invalidate them, and the samples
        // shaded with the old scalars.
        self.epoch = self.epoch.wrapping_add(1);
        self.shading.scalars_changed();
        Ok(())
    }

    /// Run `f` on one of the renderer's own worker threads.
    ///
    /// A frame started from outside the pool hands rayon one job through its
    /// global queue, and that queue allocates a block every 63 jobs. Frames
    /// rendered inside a session start on a worker, whose own deque is reused,
    /// so a warm session allocates nothing at all. Frame loops (replay, the
    /// viewer) run their frames inside one session.
    /// Frames of other renderers on the same [`Workers`] (every renderer
    /// of the same thread count) start on a worker too, so a loop over
    /// several levels of detail runs inside one session of any of them, or
    /// inside [`Workers::install`].
    pub fn session<R: Send>(&mut self, f: impl FnOnce(&mut Renderer) -> R + Send) -> R {
        let workers = Arc::clone(&self.workers);
        workers.install(|| f(self))
    }

    /// The workers this renderer's frames run on.
    pub fn workers(&self) -> Arc<Workers> {
        Arc::clone(&self.workers)
    }

    /// Number of worker threads.
    pub fn threads(&self) -> usize {
        self.workers.threads()
    }

    /// Ask the next frames to make `output`: the raw image, the display
    /// image, or both. Between frames only: it allocates an image that was
    /// not made before (to the renderer's capacity) and frees one no
    /// longer asked for. Until the next frame the images are those of the
    /// last frame made under the old output (an image newly asked for is
    /// blank).
    pub fn set_output(&mut self, output: Output) {
        let pixels = (self.opts.max_width * self.opts.max_height) as usize;
        if output.raw() != self.output.raw() {
            self.raw = if output.raw() {
                vec![[0.0; 4]; pixels]
            } else {
                Vec::new()
            };
        }
        match output.display() {
            None => self.rgba = Vec::new(),
            Some(_) if self.rgba.len() != pixels => self.rgba = vec![[0, 0, 0, 255]; pixels],
            Some(_) => {}
        }
        self.output = output;
        self.shown_blank.key = None;
    }

    /// What frames make ([`Renderer::set_output`]).
    pub fn output(&self) -> Output {
        self.output
    }

    /// Width and height of the last frame.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Raw value `(C, A)` (or the quantity in R) of pixel `(i, j)` of the last
    /// frame, after reconstruction.
    /// Outside the frame, or when the output makes no raw image, it is
    /// transparent black.
    #[inline]
    pub fn pixel(&self, i: u32, j: u32) -> [f32; 4] {
        if i >= self.width || j >= self.height {
            return [0.0; 4];
        }
        self.raw
            .get((j * self.width + i) as usize)
            .copied()
            .unwrap_or([0.0; 4])
    }

    /// The last frame, row-major, `width * height` raw values; empty when
    /// the output makes no raw image ([`Renderer::set_output`]).
    pub fn image(&self) -> &[[f32; 4]] {
        let n = (self.width * self.height) as usize;
        self.raw.get(..n).unwrap_or(&[])
    }

    /// The last frame as shown: row-major, `width * height` 8-bit RGBA
    /// pixels over the output's background ([`Output`]); empty when the
    /// output makes no display image.
    pub fn display_image(&self) -> &[[u8; 4]] {
        let n = (self.width * self.height) as usize;
        self.rgba.get(..n).unwrap_or(&[])
    }

    /// Copy the last frame into `out` in row-major order (`out.len()` must be
    /// at least `width * height`).
    pub fn copy_rows(&self, out: &mut [[f32; 4]]) {
        let img = self.image();
        let n = img.len().min(out.len());
        out[..n].copy_from_slice(&img[..n]);
    }

    /// The sample mask for [`Mode::Masked`] frames: `width * height` bytes,
    /// row-major for the size of the next frame; non-zero marks a pixel to
    /// trace.
    pub fn mask_mut(&mut self, width: u32, height: u32) -> &mut [u8] {
        let n = (width.min(self.opts.max_width) * height.min(self.opts.max_height)) as usize;
        &mut self.mask[..n]
    }

    /// The traced sample at pixel `(i, j)` of the last frame (meaningful
    /// only where that frame traced it; zeros off a block frame's grid and
    /// outside the frame).
    pub fn samples_at(&self, i: u32, j: u32) -> [f32; 4] {
        if i >= self.width || j >= self.height {
            return [0.0; 4];
        }
        self.sample_store.get_any(i, j).unwrap_or([0.0; 4])
    }

    /// Check that a `width x height` frame fits the renderer's capacity.
    pub fn check_size(&self, width: u32, height: u32) -> Result<(), RenderError> {
        if width == 0 || height == 0 || width > self.opts.max_width || height > self.opts.max_height
        {
            return Err(self.too_large(width, height));
        }
        Ok(())
    }

    fn too_large(&self, w: u32, h: u32) -> RenderError {
        RenderError::ImageTooLarge {
            w,
            h,
            max_w: self.opts.max_width,
            max_h: self.opts.max_height,
        }
    }

    /// Write a reconstructed pixel of the last frame's images (raw value
    /// `v`; the display image, if made, gets its display value).
    pub fn set_pixel(&mut self, i: u32, j: u32, v: [f32; 4]) {
        if i >= self.width || j >= self.height {
            return;
        }
        let idx = (j * self.width + i) as usize;
        self.shown_blank.key = None;
        if let Some(p) = self.raw.get_mut(idx) {
            *p = v;
        }
        if let (Some(p), Some(bg)) = (self.rgba.get_mut(idx), self.output.display()) {
            *p = display_rgba8(v, bg);
        }
    }

    /// Make the first timed frame of a loop at `width x height` as warm as
    /// the ones after it: one untimed block 9 frame of `scene` (a loop's
    /// start camera), which writes a sample in every tile of the store
    /// (a tile's samples are one page) and every pixel of the images the
    /// output makes, grows the face bins and near-cell lists to that view,
    /// and runs the workers' deques through a frame of that size; and the
    /// mask of that size written once. Afterwards the first frame at that
    /// size allocates nothing and faults in no page of the renderer's
    /// buffers (`tests/integration/alloc.rs`). The sample state is left as
    /// a block frame leaves it: nothing to build on.
    pub fn warm(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<FrameStats, RenderError> {
        self.check_size(width, height)?;
        self.mask_mut(width, height).fill(0);
        let mode = Mode::Block {
            p: 9,
            reconstruct: Reconstruct::Bilinear,
        };
        self.render_mode(scene, width, height, mode)
    }

    /// Render one exact frame of `scene` at `width x height`.
    pub fn render(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<FrameStats, RenderError> {
        self.render_mode(scene, width, height, Mode::Exact)
    }

    /// Render one frame of `scene` at `width x height` in `mode`.
    pub fn render_mode(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        mode: Mode,
    ) -> Result<FrameStats, RenderError> {
        if width > self.opts.max_width || height > self.opts.max_height {
            return Err(self.too_large(width, height));
        }
        let view = scene.camera.view(width, height)?;
        if let Mode::Block { p, .. } | Mode::BlockAnytime { p, .. } = mode {
            if !(1..=9).contains(&p) {
                return Err(RenderError::Block(p));
            }
        }
        let shading = self.shading.observe(scene);
        let start = self.begin(mode, view, shading);
        let eps = scene.eps.unwrap_or(0.0);
        let tf = &scene.tf;
        let reuse = start.reuse;
        macro_rules! go {
            ($o:expr) => {
                match (view.perspective, self.opts.lazy) {
                    (true, true) => self.frame::<Persp, _, true>(view, tf, $o, mode, reuse),
                    (true, false) => self.frame::<Persp, _, false>(view, tf, $o, mode, reuse),
                    (false, true) => self.frame::<Ortho, _, true>(view, tf, $o, mode, reuse),
                    (false, false) => self.frame::<Ortho, _, false>(view, tf, $o, mode, reuse),
                }
            };
        }
        let (mut stats, projected) = match (scene.quantity, scene.optics) {
            (Quantity::Thickness, _) => go!(optics::Thickness),
            (Quantity::Crossings, _) => go!(optics::Crossings),
            (Quantity::Color, OpticsKind::EmissionAbsorption) => {
                go!(optics::EmissionAbsorption { eps })
            }
            (Quantity::Color, OpticsKind::Absorption) => go!(optics::AbsorptionOnly { eps }),
            (Quantity::Color, OpticsKind::Emission) => go!(optics::EmissionOnly),
            (Quantity::Color, OpticsKind::MaxIntensity) => go!(optics::MaxIntensity),
        };
        stats.resumed = reuse.is_some();
        if let Mode::BlockAnytime { p, .. } = mode {
            let rays_left = if stats.cut {
                start.run_left.saturating_sub(stats.rays_traced)
            } else {
                0
            };
            stats.rays_left = rays_left;
            self.held = Samples::BlockRun(Run {
                p,
                view,
                shading,
                rays_left,
                projected,
            });
        }
        Ok(stats)
    }

    /// The sample state's transition for a frame of `mode` on `view` shaded
    /// as `shading` ([`Shading`]): reset the tile bits unless the frame
    /// builds on what they record, samples of the same view and shading.
    fn begin(&mut self, mode: Mode, view: View, shading: u64) -> Start {
        let tiles = Tiles::of(view.width, view.height);
        let resized = (view.width, view.height) != (self.width, self.height);
        let last = std::mem::replace(&mut self.held, Samples::Stale);
        // The store's layout (`store::cell_of`): the same for a run of `p`
        // and the runs of `2p` and `4p` it may build on, so every held
        // sample a frame reuses below is where it was written.
        let cell = match mode {
            Mode::Block { p, .. } | Mode::BlockAnytime { p, .. } => cell_of(p),
            _ => 1,
        };
        self.sample_store.set_cell(cell);
        match mode {
            // These frames overwrite the samples a refinement relies on.
            Mode::Exact | Mode::Block { .. } | Mode::Masked => Start::fresh(),
            Mode::BlockAnytime { p, resume, .. } => {
                let run = match last {
                    Samples::BlockRun(run) if run.shading == shading => run,
                    _ => {
                        self.tile_bits.reset(tiles, 0);
                        return Start::run(None, grid(view, p));
                    }
                };
                if resume && run.view == view && run.p == p {
                    // Continue the run: the tile bits say what is done.
                    return Start::run(Some(run.projected), run.rays_left);
                }
                // A finished run of 2p or 4p on this view holds the samples
                // of this run's first two levels or its first.
                let nested = if !resume || run.view != view || run.rays_left != 0 {
                    None
                } else if run.p == 2 * p {
                    Some(0b011)
                } else if run.p == 4 * p {
                    Some(0b001)
                } else {
                    None
                };
                match nested {
                    Some(levels) => {
                        self.tile_bits.reset(tiles, levels);
                        let left = grid(view, p) - grid(view, run.p);
                        Start::run(Some(run.projected), left)
                    }
                    None => {
                        self.tile_bits.reset(tiles, 0);
                        Start::run(None, grid(view, p))
                    }
                }
            }
            Mode::Refine { restart, .. } | Mode::Anytime { restart, .. } => {
                if restart || resized || last != (Samples::Progressive { shading }) {
                    // Only the tiles of this frame are read.
                    self.tile_bits.reset(tiles, 0);
                }
                self.held = Samples::Progressive { shading };
                Start::fresh()
            }
        }
    }

    /// One frame: setup, projection, the items, reconstruction, statistics.
    /// With `reuse`, the frame continues a run on the view it projected.
    fn frame<P: Proj, O: Optics, const LAZY: bool>(
        &mut self,
        view: View,
        tf: &TransferFunction,
        optics: O,
        mode: Mode,
        reuse: Option<Projected>,
    ) -> (FrameStats, Projected) {
        let t0 = Instant::now();
        let mut stats = FrameStats {
            width: view.width,
            height: view.height,
            ..FrameStats::default()
        };
        self.width = view.width;
        self.height = view.height;
        let (k, projected) = self.setup::<P>(view, reuse);
        stats.eye_nudged = projected.nudged;
        let mut counters = Counters::default();
        if reuse.is_none() {
            self.project::<P, LAZY>(&k, &mut counters);
        }
        stats.near_cells = self.near.cells.len() as u64;
        let t1 = Instant::now();
        stats.t_project = (t1 - t0).as_secs_f64();

        let tiles = Tiles::of(view.width, view.height);
        let plan = plan(mode, || {
            (0..LEVELS.len())
                .find(|&l| !self.tile_bits.all_have(tiles, l))
                .unwrap_or(LEVELS.len())
        });
        // The empty ray's value, once a frame: the tiles no ray of which
        // meets the mesh get it, and the reconstruction's blank tiles.
        self.empty = optics.finish(&optics.start());
        let traced = self.trace::<P, O, LAZY>(k, tf, optics, &plan, tiles);
        stats.cut = traced.cut;
        stats.overrun = traced.overrun;
        counters.add(&traced.counters);
        // Reconstruction from the finest complete grid.
        let t_rec = Instant::now();
        stats.step = self.finish(&plan, tiles, traced.cut);
        stats.t_reconstruct = t_rec.elapsed().as_secs_f64();
        let t2 = Instant::now();
        stats.pixels = view.width as u64 * view.height as u64;
        stats.rays_traced = counters.rays_traced;
        stats.rays_hit = counters.rays_hit;
        stats.segments = counters.segments;
        stats.entries = counters.entries;
        stats.reentries = counters.reentries;
        stats.vertices_transformed = counters.verts;
        stats.cells_transformed = counters.cells;
        stats.walk_failures = counters.failures;
        stats.list_fallbacks = counters.fallbacks;
        stats.grows = self.grows_pending;
        self.grows_pending = 0;
        stats.t_walk = (t2 - t1).as_secs_f64() - stats.t_reconstruct;
        stats.t_total = (t2 - t0).as_secs_f64();
        (stats, projected)
    }

    /// Bump the epoch (unless the frame reuses the last projection), move a
    /// perspective eye off the mesh skeleton, and fix the frame's
    /// constants.
    fn setup<P: Proj>(&mut self, view: View, reuse: Option<Projected>) -> (FrameK, Projected) {
        // A resumed frame sees the view the previous frame projected: its
        // transformed vertices (tagged with the same epoch), tile bins and
        // near cells all still hold, so it goes straight to the tiles.
        if reuse.is_none() {
            self.epoch = self.epoch.wrapping_add(1);
        }
        if self.epoch >= (u32::MAX >> 1) - 1 {
            self.vcache.clear_tags();
            self.epoch = 1;
        }
        // A perspective eye exactly on a mesh edge or vertex puts every edge
        // through it on a line through the eye, where the walk's symbolic
        // perturbation (of the ray direction, not the origin) cannot break
        // the tie. Move the eye off it by 1e-9 of the diagonal along a fixed
        // generic direction: far below the image model's tolerances, and
        // counted in the statistics.
        let projected = match reuse {
            Some(p) => p,
            None => self.nudge::<P>(view),
        };
        let view = projected.view;
        // Bound on camera coordinates: the farthest bounding-box corner.
        let mut m: f64 = 1.0;
        for c in 0..8 {
            let p = DVec3::new(
                if c & 1 == 0 { self.lo.x } else { self.hi.x },
                if c & 2 == 0 { self.lo.y } else { self.hi.y },
                if c & 4 == 0 { self.lo.z } else { self.hi.z },
            );
            m = m.max((p - view.eye).length() * 1.001);
        }
        let k = FrameK {
            view,
            tol: plucker::tolerance(m, view.a.max(view.b) * 1.001),
            epoch: self.epoch,
            step_limit: self.opts.step_limit,
            diag: (self.hi - self.lo).length(),
        };
        (k, projected)
    }

    /// `view` with a perspective eye moved off the mesh skeleton.
    fn nudge<P: Proj>(&self, mut view: View) -> Projected {
        let mut nudged = false;
        if P::PERSPECTIVE {
            let diag = (self.hi - self.lo).length();
            let dir = DVec3::new(0.5377, 0.2833, 0.7941).normalize();
            for attempt in 1..=3 {
                if !eye_on_skeleton(&self.cells, &self.vcache.pos, (self.lo, self.hi), view.eye) {
                    break;
                }
                view.eye += dir * (1e-9 * diag * attempt as f64);
                nudged = true;
            }
        }
        Projected { view, nudged }
    }

    /// Transform the vertices (eager mode), project and bin the boundary
    /// faces, and find the near cells.
    fn project<P: Proj, const LAZY: bool>(&mut self, k: &FrameK, counters: &mut Counters) {
        if !LAZY {
            let vcache = &mut self.vcache;
            self.workers.install(|| vcache.transform_all(k));
            counters.verts = self.vcache.len() as u64;
            counters.cells = self.cells.len() as u64;
        }
        let diag = (self.hi - self.lo).length();
        let (bins, grows) = (&mut self.bins, &mut self.grows_pending);
        let (bfaces, vcache) = (&self.bfaces, &self.vcache);
        self.workers
            .install(|| bins.project::<P, LAZY>(bfaces, vcache, k, diag, counters, grows));
        self.near.find::<P, LAZY>(
            &self.cells,
            &self.vcache,
            (self.lo, self.hi),
            k,
            counters,
            &mut self.grows_pending,
        );
    }

    /// Run the item loop of `plan` on the frame's tiles.
    fn trace<P: Proj, O: Optics, const LAZY: bool>(
        &mut self,
        k: FrameK,
        tf: &TransferFunction,
        optics: O,
        plan: &Plan,
        tiles: Tiles,
    ) -> Traced {
        let ctx = TileCtx {
            walker: Walker {
                cells: self.cells.slices(),
                bfaces: &self.bfaces,
                vc: &self.vcache,
                near: &self.near,
                k,
                tf,
                isa: self.isa,
            },
            bins: &self.bins,
            mask: &self.mask,
            tiles,
            empty: self.empty,
        };
        let out = self.sample_store.writer();
        let (scratch, bits) = (&self.workers.scratch, &self.tile_bits);
        self.workers
            .install(|| trace_items::<P, O, LAZY>(&ctx, scratch, plan, bits, optics, &out))
    }

    /// Rebuild the image after the items as `plan` says; returns the
    /// spacing of the finest complete grid (0: none, or not shown).
    fn finish(&mut self, plan: &Plan, tiles: Tiles, cut: bool) -> u32 {
        let Plan::Levels(levels) = plan else {
            // Masked: the caller reconstructs from the traced samples.
            return 0;
        };
        let (w, h) = (self.width, self.height);
        // How far a pixel's value may come from: a filled tile's samples
        // come from the 2p and 4p grids (reconstruct::blank_tiles).
        let mut reach = 0;
        let step = match levels.finish {
            Finish::Grid(p) => p,
            Finish::Finest => (0..LEVELS.len())
                .rev()
                .find(|&l| self.tile_bits.all_have(tiles, l))
                .map_or(0, |l| LEVELS[l].step),
            Finish::BlockAnytime { p, .. } if !cut => p,
            // Not shown: the image stays as it was.
            Finish::BlockAnytime { run: true, .. } => return 0,
            Finish::BlockAnytime { p, run: false } => {
                // Level 1 from the 4p grid, then level 2 from the 2p grid,
                // complete by then.
                let (store, bits) = (&mut self.sample_store, &self.tile_bits);
                self.workers.install(|| {
                    fill_unfinished_tiles(store, bits, (w, h), 2 * p, 1);
                    fill_unfinished_tiles(store, bits, (w, h), p, 2);
                });
                reach = 6 * p;
                p
            }
        };
        if step > 0 {
            self.reconstruct_frame(tiles, step, reach + step, levels.recon);
        } else {
            // Not even the coarsest level finished: a blank frame, counted.
            let n = (w * h) as usize;
            self.shown_blank.key = None;
            if let Some(raw) = self.raw.get_mut(..n) {
                raw.fill([0.0; 4]);
            }
            if let (Some(px), Some(bg)) = (self.rgba.get_mut(..n), self.output.display()) {
                px.fill(display_rgba8([0.0; 4], bg));
            }
        }
        step
    }

    /// Rebuild the full image from the samples on the `step` grid, each
    /// pixel's value coming from at most `reach` pixels away, into the
    /// images the output asks for.
    fn reconstruct_frame(&mut self, tiles: Tiles, step: u32, reach: u32, recon: Reconstruct) {
        let n = tiles.count();
        let blank = &mut self.blank[..n];
        if self.near.cells.is_empty() {
            let bins = &self.bins;
            let empty = |t: usize| bins.faces(t).is_empty();
            blank_tiles(tiles, reach, empty, &mut self.blank_tmp[..n], blank);
        } else {
            // A ray may start inside the mesh anywhere.
            blank.fill(false);
        }
        self.rebuild(step, recon);
    }

    /// Rebuild the last frame from the samples on the `step` grid as they
    /// stand, no tile blank (tests that set samples by hand).
    #[cfg(test)]
    pub(super) fn reconstruct(&mut self, step: u32, recon: Reconstruct) {
        let n = Tiles::of(self.width, self.height).count();
        self.blank[..n].fill(false);
        self.rebuild(step, recon);
    }

    /// Rebuild from the `step` grid, the tiles `self.blank` marks given the
    /// empty value.
    fn rebuild(&mut self, step: u32, recon: Reconstruct) {
        let (w, h) = (self.width, self.height);
        let mut empty = self.empty;
        if recon == Reconstruct::Bilinear && step > 1 {
            // What blending equal samples gives (`x + 0`: -0 becomes +0).
            empty = empty.map(|x| x + 0.0);
        }
        let key = HeldKey {
            width: w,
            height: h,
            output: self.output,
            empty: empty.map(f32::to_bits),
        };
        let n = Tiles::of(w, h).count();
        let held = &mut self.shown_blank;
        let known = held.key == Some(key);
        let how = Rebuild {
            step,
            recon,
            blank: &self.blank,
            empty,
            held: known.then_some(&held.tiles[..n]),
            isa: self.isa,
        };
        let store = &self.sample_store;
        let target = match (self.output, &mut self.raw, &mut self.rgba) {
            (Output::Raw, raw, _) => Target::Raw(raw),
            (Output::Display { background }, _, rgba) => Target::Display(rgba, background),
            (Output::Both { background }, raw, rgba) => Target::Both(raw, rgba, background),
        };
        self.workers
            .install(|| reconstruct(store, target, (w, h), how));
        // Every blank tile now holds `empty`; every other tile was written.
        held.tiles[..n].copy_from_slice(&self.blank[..n]);
        held.key = Some(key);
    }
}

/// What the images hold blank: the tiles the last rebuild left blank, for
/// the size, output and empty value in `key`. `key` is `None` when nothing
/// is known (before the first rebuild, or after anything else wrote the
/// images: a blank frame, a pixel set by hand, a change of output).
pub(super) struct HeldBlank {
    pub(super) key: Option<HeldKey>,
    pub(super) tiles: Vec<bool>,
}

/// What a [`HeldBlank`]'s tiles were left blank with.
#[derive(Clone, Copy, PartialEq)]
pub(super) struct HeldKey {
    width: u32,
    height: u32,
    output: Output,
    /// The empty value's bits (so `-0` and `+0` differ, as the pixels do).
    empty: [u32; 4],
}

/// Samples in the `p` grid of `view`.
fn grid(view: View, p: u32) -> u64 {
    u64::from(view.width.div_ceil(p)) * u64::from(view.height.div_ceil(p))
}

/// How a frame starts from the sample state.
#[derive(Clone, Copy)]
struct Start {
    /// The projection to reuse: the frame continues (or builds on) the last
    /// run on this view.
    reuse: Option<Projected>,
    /// Samples the run has still to trace before this frame.
    run_left: u64,
}

impl Start {
    fn fresh() -> Start {
        Start {
            reuse: None,
            run_left: 0,
        }
    }

    fn run(reuse: Option<Projected>, run_left: u64) -> Start {
        Start { reuse, run_left }
    }
}
