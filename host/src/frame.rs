//! One frame of a scheduled loop, shared by `tetcast replay` and `tetcast
//! view`: what a scheduler decision renders, rendering it, and what the
//! frame tells the scheduler back.
//!
//! Scheduler decisions map to frames as follows:
//!
//! * `Render(config)`: a block frame, `Mode::Block { p, Bilinear }` (p = 1:
//!   the exact image), or with a deadline a block anytime frame cut there;
//! * `Refine(step)`: one frame of a run of block anytime frames of the
//!   step's target (`resume`), cut at the step's deadline, the next
//!   continuing where it stopped, until the run completes; the image on
//!   screen stays until then;
//! * `Idle`: nothing rendered; the last image stays on screen.

use anyhow::Context;
use std::time::{Duration, Instant};
use tetcast_core::render::{FrameStats, Mode, Reconstruct, Renderer, Scene};
use tetcast_scheduler::{Decision, Outcome};

/// Block sizes the controllers choose from.
pub const BLOCKS: [u8; 9] = [1, 2, 3, 4, 5, 6, 7, 8, 9];

/// The anytime deadline of the `tetcast` controller's frames, as a share
/// of the budget: the rest is for what follows the deadline (the workers
/// finish the tile in hand, the unfinished tiles are filled in, the image
/// is reconstructed).
pub const DEADLINE_FRACTION: f64 = 0.92;

/// The renderer mode of block size `p` without a deadline (p = 1: the
/// exact image).
pub fn block_mode(p: u8) -> Mode {
    if p <= 1 {
        Mode::Exact
    } else {
        Mode::Block {
            p: u32::from(p),
            reconstruct: Reconstruct::Bilinear,
        }
    }
}

/// What a decision renders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FramePlan {
    /// Level of detail (0: the mesh as loaded).
    pub level: usize,
    /// Block size p.
    pub block: u8,
    /// The renderer mode.
    pub mode: Mode,
}

/// What `decision` renders, or `None` for `Idle` (the image stays). A frame
/// with a deadline (counted from `start`, the frame's start) is a block
/// anytime frame; a refinement step is one of a run, which continues the
/// renderer's last frame when that was of the same block and view.
pub fn decision_frame(decision: &Decision, start: Instant) -> Option<FramePlan> {
    let (config, resume) = match decision {
        Decision::Render(f) => (f.config, false),
        // Every step is a run, shown when complete (a resumed one
        // continues the renderer's last run).
        Decision::Refine(s) => (s.target, true),
        Decision::Idle => return None,
    };
    let p = config.block;
    let mode = match config.deadline {
        Some(d) => Mode::BlockAnytime {
            p: u32::from(p),
            deadline: start + Duration::from_nanos(d.0),
            reconstruct: Reconstruct::Bilinear,
            resume,
        },
        None => block_mode(p),
    };
    Some(FramePlan {
        level: usize::from(config.level),
        block: p,
        mode,
    })
}

/// What a frame tells the scheduler, and whether its image goes on screen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameResult {
    /// The outcome for the scheduler.
    pub outcome: Outcome,
    /// The frame's image replaces the one on screen.
    pub show: bool,
}

/// What a frame of `decision` that did `st` tells the scheduler, and
/// whether its image goes on screen.
///
/// A moving frame is shown, cut or not. A refinement step is shown when it
/// completes; a cut one is not, and reports its rays in the scheduler's
/// count for the step (`step.rays` at the start), scaled by the share of
/// what its run had left that it traced ([`FrameStats::rays_left`]), and kept
/// below the step's count, so that the step completes when the renderer's
/// run does, not before.
pub fn frame_outcome(decision: &Decision, st: &FrameStats) -> FrameResult {
    match decision {
        Decision::Refine(s) if st.cut => {
            let share = st.rays_traced as f64 / (st.rays_traced + st.rays_left).max(1) as f64;
            let rays = ((s.rays as f64 * share).round() as u64).min(s.rays.saturating_sub(1));
            FrameResult {
                outcome: Outcome::cut(rays),
                show: false,
            }
        }
        _ => FrameResult {
            outcome: Outcome {
                rays: st.rays_traced,
                cut: st.cut,
            },
            show: true,
        },
    }
}

/// A frame as rendered: what was planned (none when idle) and its result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// What the decision rendered, `None` for `Idle`.
    pub plan: Option<FramePlan>,
    /// What it tells the scheduler and whether it is shown.
    pub result: FrameResult,
}

/// Render what `decision` asks for (its deadline counted from `start`) with
/// the renderer `pick` gives for the plan's level; `what` names the frame in
/// errors. An idle decision renders nothing.
pub fn render_decision<'r>(
    decision: &Decision,
    start: Instant,
    pick: impl FnOnce(usize) -> anyhow::Result<&'r mut Renderer>,
    scene: &Scene,
    (w, h): (u32, u32),
    what: impl FnOnce() -> String,
) -> anyhow::Result<Frame> {
    let Some(plan) = decision_frame(decision, start) else {
        return Ok(Frame {
            plan: None,
            result: FrameResult {
                outcome: Outcome::complete(0),
                show: false,
            },
        });
    };
    let r = pick(plan.level)?;
    let st = r
        .render_mode(scene, w, h, plan.mode)
        .with_context(|| format!("{} (level {}, block {})", what(), plan.level, plan.block))?;
    Ok(Frame {
        plan: Some(plan),
        result: frame_outcome(decision, &st),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tetcast_scheduler::{Config, RefineStep, RenderFrame, Ticks};

    #[test]
    fn decisions_map_to_frames() {
        assert_eq!(decision_frame(&Decision::Idle, Instant::now()), None);
        assert_eq!(block_mode(1), Mode::Exact);
        assert_eq!(
            block_mode(4),
            Mode::Block {
                p: 4,
                reconstruct: Reconstruct::Bilinear
            }
        );
    }

    #[test]
    fn refinement_runs_report_their_share_and_show_when_complete() {
        let target = Config::new(0, 2).with_deadline(Ticks::from_millis(30));
        let step = |rays: u64| {
            Decision::Refine(RefineStep {
                target,
                target_index: 1,
                base: None,
                rays,
                resume: true,
                predicted: None,
            })
        };
        let st = |rays_traced: u64, rays_left: u64, cut: bool| FrameStats {
            rays_traced,
            rays_left,
            cut,
            ..FrameStats::default()
        };
        let res = |outcome, show| FrameResult { outcome, show };
        // A run cut after 60 of its 300 samples: not shown, 60 rays.
        assert_eq!(
            frame_outcome(&step(300), &st(60, 240, true)),
            res(Outcome::cut(60), false)
        );
        // The scheduler counts 300 where the run has 150 (a nested run):
        // half the run is half the step.
        let r = frame_outcome(&step(300), &st(75, 75, true));
        assert_eq!(r.outcome, Outcome::cut(150));
        // A cut frame that traced all the scheduler thought was left still
        // leaves the step open.
        let r = frame_outcome(&step(50), &st(119, 1, true));
        assert_eq!(r.outcome, Outcome::cut(49));
        // Done: shown, complete.
        assert_eq!(
            frame_outcome(&step(1), &st(1, 0, false)),
            res(Outcome::complete(1), true)
        );
        // A moving frame is shown, cut or not.
        let moving = Decision::Render(RenderFrame {
            config: target,
            index: 1,
            rays: 300,
            predicted: None,
            probe: false,
        });
        assert_eq!(
            frame_outcome(&moving, &st(100, 200, true)),
            res(Outcome::cut(100), true)
        );
    }
}
