//! From a [`Mode`] to a frame's plan: the sample grids its (level, tile)
//! items trace, in order, when the frame may stop, and how the image is
//! rebuilt afterwards.
//!
//! Every mode is served by the one item loop (`frame.rs`); a mode is only
//! a [`Plan`]. A level is a sample grid ([`Level`]): the pixels whose
//! coordinates are multiples of `step` and not of `skip`.
//! - [`Mode::Exact`]: `(1, 0)`; [`Mode::Block`] `{ p }`: `(p, 0)`.
//! - [`Mode::Refine`]: the next level of [`LEVELS`] not yet complete.
//! - [`Mode::Anytime`]: all of [`LEVELS`], cut at the deadline after the
//!   first.
//! - [`Mode::BlockAnytime`] `{ p }`: `(4p, 0), (2p, 4p), (p, 2p)`, cut at
//!   the deadline after the first, or in a run after one item per worker.
//! - [`Mode::Masked`]: the pixels of the caller's mask, one pass.

use super::types::{Mode, Reconstruct};
use std::time::Instant;

/// A sample grid: the pixels on the `step` grid that are not on the `skip`
/// grid (`skip` 0: none left out).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Level {
    /// Grid spacing.
    pub step: u32,
    /// Spacing of the coarser grid already traced, 0 for none.
    pub skip: u32,
}

const fn level(step: u32, skip: u32) -> Level {
    Level { step, skip }
}

/// The progressive hierarchy of [`Mode::Refine`] and [`Mode::Anytime`]:
/// the `8` grid, then what the `4` grid adds, then `2`, then `1`.
pub const LEVELS: [Level; 4] = [level(8, 0), level(4, 8), level(2, 4), level(1, 2)];

/// The pixels one item traces in its tile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pixels {
    /// The pixels of a sample grid.
    Grid(Level),
    /// The pixels marked in the renderer's mask.
    Masked,
}

/// What always completes before a frame looks at its deadline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Floor {
    /// The plan's first level, on every tile: the frame is a full image.
    FirstLevel,
    /// One item per worker (a frame of a run, which is shown only when the
    /// run completes): each frame makes progress, so a run ends.
    OneItemPerWorker,
}

/// How the image is rebuilt after the items.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Finish {
    /// From the plan's one grid.
    Grid(u32),
    /// From the finest level of [`LEVELS`] complete on every tile.
    Finest,
    /// A [`Mode::BlockAnytime`] frame of block `p`: block `p` when not cut;
    /// cut, the unfinished tiles are filled from the coarser grids, or, in a
    /// run, the image is left as it was.
    BlockAnytime {
        /// Block size.
        p: u32,
        /// A frame of a run.
        run: bool,
    },
}

/// Passes (levels) a plan has at most.
pub(crate) const MAX_PASSES: usize = 4;

/// The levels a frame traces, one pass of items per level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Levels {
    grids: [Level; MAX_PASSES],
    count: usize,
    /// The tile bit of the first level (its index in the hierarchy), or
    /// `None` when the frame keeps no tile bits.
    pub(crate) first_bit: Option<usize>,
    /// When to stop: `None` traces every item.
    pub(crate) deadline: Option<(Instant, Floor)>,
    /// Reconstruction.
    pub(crate) recon: Reconstruct,
    /// How the image is rebuilt.
    pub(crate) finish: Finish,
}

impl Levels {
    /// The grids, in order.
    #[cfg(test)]
    pub(crate) fn grids(&self) -> &[Level] {
        &self.grids[..self.count]
    }
}

/// A frame's plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Plan {
    /// One pass over the mask's pixels; the caller reconstructs.
    Masked,
    /// Sample grids traced in order, then the image rebuilt.
    Levels(Levels),
}

impl Plan {
    /// Passes of items (each over every tile).
    pub(crate) fn passes(&self) -> usize {
        match self {
            Plan::Masked => 1,
            Plan::Levels(l) => l.count,
        }
    }

    /// What pass `li` traces.
    #[inline]
    pub(crate) fn pixels(&self, li: usize) -> Pixels {
        match self {
            Plan::Masked => Pixels::Masked,
            Plan::Levels(l) => Pixels::Grid(l.grids[li]),
        }
    }

    /// The tile bit recording pass `li`, if the frame keeps tile bits.
    #[inline]
    pub(crate) fn tile_bit(&self, li: usize) -> Option<usize> {
        match self {
            Plan::Masked => None,
            Plan::Levels(l) => l.first_bit.map(|b| b + li),
        }
    }

    /// The deadline and the floor, if the frame may stop early.
    pub(crate) fn deadline(&self) -> Option<(Instant, Floor)> {
        match self {
            Plan::Masked => None,
            Plan::Levels(l) => l.deadline,
        }
    }
}

/// The plan of a frame in `mode`. `next_refine` gives the first level of
/// [`LEVELS`] not yet complete on every tile (4 when all are); only
/// [`Mode::Refine`] asks for it.
pub(crate) fn plan(mode: Mode, next_refine: impl FnOnce() -> usize) -> Plan {
    let levels = |grids: &[Level], first_bit, deadline, recon, finish| {
        let mut l = Levels {
            grids: [level(1, 0); MAX_PASSES],
            count: grids.len(),
            first_bit,
            deadline,
            recon,
            finish,
        };
        l.grids[..grids.len()].copy_from_slice(grids);
        Plan::Levels(l)
    };
    match mode {
        Mode::Masked => Plan::Masked,
        Mode::Exact => levels(
            &[level(1, 0)],
            None,
            None,
            Reconstruct::Nearest,
            Finish::Grid(1),
        ),
        Mode::Block { p, reconstruct } => {
            levels(&[level(p, 0)], None, None, reconstruct, Finish::Grid(p))
        }
        Mode::Refine { reconstruct, .. } => {
            let next = next_refine().min(LEVELS.len());
            let grids = &LEVELS[next..(next + 1).min(LEVELS.len())];
            levels(grids, Some(next), None, reconstruct, Finish::Finest)
        }
        Mode::Anytime {
            deadline,
            reconstruct,
            ..
        } => levels(
            &LEVELS,
            Some(0),
            Some((deadline, Floor::FirstLevel)),
            reconstruct,
            Finish::Finest,
        ),
        Mode::BlockAnytime {
            p,
            deadline,
            reconstruct,
            resume,
        } => levels(
            &[level(4 * p, 0), level(2 * p, 4 * p), level(p, 2 * p)],
            Some(0),
            Some((
                deadline,
                if resume {
                    Floor::OneItemPerWorker
                } else {
                    Floor::FirstLevel
                },
            )),
            reconstruct,
            Finish::BlockAnytime { p, run: resume },
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn levels_of(plan: Plan) -> Levels {
        match plan {
            Plan::Levels(l) => l,
            Plan::Masked => panic!("a masked plan"),
        }
    }

    /// Every pixel of a `w x h` image is traced exactly once by the grids.
    fn covers_once(grids: &[Level], w: u32, h: u32) -> bool {
        (0..h).all(|j| {
            (0..w).all(|i| {
                grids
                    .iter()
                    .filter(|l| {
                        i % l.step == 0
                            && j % l.step == 0
                            && (l.skip == 0 || i % l.skip != 0 || j % l.skip != 0)
                    })
                    .count()
                    == 1
            })
        })
    }

    #[test]
    fn exact_and_block_frames_trace_one_grid() {
        let l = levels_of(plan(Mode::Exact, || unreachable!()));
        assert_eq!(l.grids(), &[level(1, 0)]);
        assert_eq!(
            (l.first_bit, l.deadline, l.finish),
            (None, None, Finish::Grid(1))
        );
        for p in 1..=9 {
            let reconstruct = Reconstruct::Bilinear;
            let l = levels_of(plan(Mode::Block { p, reconstruct }, || unreachable!()));
            assert_eq!(l.grids(), &[level(p, 0)]);
            assert_eq!((l.first_bit, l.deadline), (None, None));
            assert_eq!((l.recon, l.finish), (reconstruct, Finish::Grid(p)));
        }
    }

    #[test]
    fn the_hierarchy_traces_every_pixel_once_and_refine_takes_the_next_level() {
        assert_eq!(LEVELS, [level(8, 0), level(4, 8), level(2, 4), level(1, 2)]);
        assert!(covers_once(&LEVELS, 37, 29));
        let refine = Mode::Refine {
            restart: false,
            reconstruct: Reconstruct::Nearest,
        };
        for (next, &want) in LEVELS.iter().enumerate() {
            let l = levels_of(plan(refine, || next));
            assert_eq!(l.grids(), &[want]);
            assert_eq!(l.first_bit, Some(next));
            assert_eq!((l.deadline, l.finish), (None, Finish::Finest));
        }
        // All levels complete: nothing left to trace.
        let l = levels_of(plan(refine, || LEVELS.len()));
        assert!(l.grids().is_empty());
    }

    #[test]
    fn anytime_frames_trace_the_hierarchy_with_the_first_level_as_floor() {
        let deadline = Instant::now();
        let mode = Mode::Anytime {
            deadline,
            restart: true,
            reconstruct: Reconstruct::Bilinear,
        };
        let l = levels_of(plan(mode, || unreachable!()));
        assert_eq!(l.grids(), &LEVELS);
        assert_eq!(l.first_bit, Some(0));
        assert_eq!(l.deadline, Some((deadline, Floor::FirstLevel)));
        assert_eq!(l.finish, Finish::Finest);
    }

    #[test]
    fn block_anytime_frames_trace_4p_then_2p_then_p() {
        let deadline = Instant::now();
        for p in 1..=9 {
            for resume in [false, true] {
                let mode = Mode::BlockAnytime {
                    p,
                    deadline,
                    reconstruct: Reconstruct::Nearest,
                    resume,
                };
                let l = levels_of(plan(mode, || unreachable!()));
                assert_eq!(
                    l.grids(),
                    &[level(4 * p, 0), level(2 * p, 4 * p), level(p, 2 * p)]
                );
                // Together they are the p grid, each sample once.
                let on_p: Vec<Level> = l
                    .grids()
                    .iter()
                    .map(|g| level(g.step / p, g.skip / p))
                    .collect();
                assert!(covers_once(&on_p, 23, 19), "p {p}");
                let floor = if resume {
                    Floor::OneItemPerWorker
                } else {
                    Floor::FirstLevel
                };
                assert_eq!(l.first_bit, Some(0));
                assert_eq!(l.deadline, Some((deadline, floor)));
                assert_eq!(l.finish, Finish::BlockAnytime { p, run: resume });
            }
        }
    }

    #[test]
    fn masked_frames_are_one_pass_over_the_mask_without_tile_bits() {
        let plan = plan(Mode::Masked, || unreachable!());
        assert_eq!(plan, Plan::Masked);
        assert_eq!(plan.passes(), 1);
        assert_eq!(plan.pixels(0), Pixels::Masked);
        assert_eq!((plan.tile_bit(0), plan.deadline()), (None, None));
    }
}
