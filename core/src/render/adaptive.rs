//! Adaptive sampling: spend rays where neighbouring samples disagree, and
//! rebuild the image from the scattered samples by a Delaunay triangulation
//! (the spade crate) with linear interpolation.
//!
//! With a budget of `B` rays (the count of a uniform `p x p` block frame):
//! 1. a coarse uniform pass on the `2p` grid spends about `B / 4`;
//! 2. every coarse cell (four neighbouring coarse samples) is scored by the
//!    largest displayed-colour difference among its corners, which is large
//!    at silhouettes and sharp fronts;
//! 3. the remaining budget goes, best score first, to the `p` grid points
//!    inside the highest-scoring cells;
//! 4. every pixel is interpolated linearly in the Delaunay triangle of the
//!    samples around it.
//!
//! This is the one mode that allocates per frame: spade builds its
//! triangulation on the heap, and the scores are sorted in a `Vec`. The
//! trace itself reuses the renderer's preallocated buffers
//! ([`Mode::Masked`]).

use super::metrics::display;
use super::{FrameStats, Mode, RenderError, Renderer, Scene};
use spade::{DelaunayTriangulation, FloatTriangulation, HasPosition, Point2, Triangulation};
use std::time::Instant;

struct Sample {
    pos: Point2<f64>,
    value: [f32; 4],
}

impl HasPosition for Sample {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.pos
    }
}

/// What an adaptive frame did.
#[derive(Clone, Copy, Debug, Default)]
pub struct AdaptiveStats {
    /// The two trace passes, summed.
    pub frame: FrameStats,
    /// Seconds building the triangulation and interpolating.
    pub t_reconstruct: f64,
    /// Seconds in the whole adaptive frame.
    pub t_total: f64,
}

/// Render `scene` with about as many rays as a uniform `p x p` block frame,
/// placed adaptively, and reconstruct by Delaunay interpolation. `bg` is the
/// background used to score colour differences.
pub fn render_adaptive(
    r: &mut Renderer,
    scene: &Scene,
    width: u32,
    height: u32,
    p: u32,
    bg: [f32; 3],
) -> Result<AdaptiveStats, RenderError> {
    if !(2..=9).contains(&p) {
        return Err(RenderError::AdaptiveBlock(p));
    }
    // The mask is indexed by the frame's size: check it fits first.
    r.check_size(width, height)?;
    let t0 = Instant::now();
    let budget = (width.div_ceil(p) * height.div_ceil(p)) as usize;
    let c = 2 * p;
    // 1. Coarse pass on the 2p grid.
    {
        let mask = r.mask_mut(width, height);
        mask.iter_mut().for_each(|m| *m = 0);
        for j in (0..height).step_by(c as usize) {
            for i in (0..width).step_by(c as usize) {
                mask[(j * width + i) as usize] = 1;
            }
        }
    }
    let first = r.render_mode(scene, width, height, Mode::Masked)?;
    let mut samples: Vec<Sample> = Vec::with_capacity(budget + 64);
    for j in (0..height).step_by(c as usize) {
        for i in (0..width).step_by(c as usize) {
            samples.push(Sample {
                pos: Point2::new(i as f64, j as f64),
                value: r.samples_at(i, j),
            });
        }
    }
    // 2. Score the coarse cells.
    let (cx, cy) = (width.div_ceil(c), height.div_ceil(c));
    let at = |i: u32, j: u32| samples[(j * cx + i) as usize].value;
    let mut cells: Vec<(f32, u32, u32)> = Vec::with_capacity((cx * cy) as usize);
    for j in 0..cy.saturating_sub(1) {
        for i in 0..cx.saturating_sub(1) {
            let corners =
                [at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)].map(|v| display(v, bg));
            let mut score = 0.0f32;
            for ch in 0..3 {
                let (lo, hi) = corners
                    .iter()
                    .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
                        (a.min(v[ch]), b.max(v[ch]))
                    });
                score = score.max(hi - lo);
            }
            cells.push((score, i, j));
        }
    }
    cells.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
    // 3. Spend the rest of the budget on the p grid inside the best cells.
    let mut left = budget.saturating_sub(samples.len());
    {
        let mask = r.mask_mut(width, height);
        mask.iter_mut().for_each(|m| *m = 0);
        // Best first; cells that agree everywhere come last but still get
        // the leftover rays, so the comparison with uniform blocks is at
        // equal ray counts.
        for &(_, i, j) in &cells {
            if left == 0 {
                break;
            }
            for (di, dj) in [(1, 0), (0, 1), (1, 1), (2, 1), (1, 2)] {
                let (pi, pj) = (i * c + di * p, j * c + dj * p);
                if pi < width && pj < height && mask[(pj * width + pi) as usize] == 0 && left > 0 {
                    mask[(pj * width + pi) as usize] = 1;
                    left -= 1;
                }
            }
        }
    }
    let second = r.render_mode(scene, width, height, Mode::Masked)?;
    {
        // Collect the refined samples (the mask still marks them).
        let mut extra = Vec::new();
        let mask = r.mask_mut(width, height);
        for (idx, &m) in mask.iter().enumerate() {
            if m != 0 {
                extra.push((idx as u32 % width, idx as u32 / width));
            }
        }
        for (i, j) in extra {
            samples.push(Sample {
                pos: Point2::new(i as f64, j as f64),
                value: r.samples_at(i, j),
            });
        }
    }
    // 4. Delaunay interpolation.
    let t_rec = Instant::now();
    let mut tri: DelaunayTriangulation<Sample> = DelaunayTriangulation::new();
    for s in samples {
        // Positions are distinct grid points, so insertion cannot fail.
        let _ = tri.insert(s);
    }
    let interp = tri.barycentric();
    let mut weights = Vec::with_capacity(8);
    for j in 0..height {
        for i in 0..width {
            let q = Point2::new(i as f64, j as f64);
            interp.get_weights(q, &mut weights);
            let v = if weights.is_empty() {
                // Outside the samples' hull: the nearest sample.
                tri.nearest_neighbor(q).map_or([0.0; 4], |n| n.data().value)
            } else {
                let mut o = [0.0f32; 4];
                for &(h, wgt) in &weights {
                    let val = tri.vertex(h).data().value;
                    for ch in 0..4 {
                        o[ch] += val[ch] * wgt as f32;
                    }
                }
                o
            };
            r.set_pixel(i, j, v);
        }
    }
    let t_reconstruct = t_rec.elapsed().as_secs_f64();
    let mut frame = second;
    frame.rays_traced += first.rays_traced;
    frame.segments += first.segments;
    frame.rays_hit += first.rays_hit;
    frame.walk_failures += first.walk_failures;
    frame.t_project += first.t_project;
    frame.t_walk += first.t_walk;
    frame.t_reconstruct = t_reconstruct;
    frame.t_total = t0.elapsed().as_secs_f64();
    Ok(AdaptiveStats {
        frame,
        t_reconstruct,
        t_total: frame.t_total,
    })
}
