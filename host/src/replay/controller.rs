//! The controllers a replay can run under (`--controller`) and the error
//! model they choose by (`--errors`: calibrated by default, see
//! [`crate::calibrate`]; also the viewer's).

use crate::calibrate::calibrate;
use crate::cli::{ControllerKind, ErrorsArg};
use crate::frame::DEADLINE_FRACTION;
use crate::levels::LoopMeshes;
use anyhow::{bail, Context};
use std::path::Path;
use tetcast_core::render::{Renderer, Scene};
use tetcast_scheduler::{
    ConfigSet, ControllerParams, ErrorModel, ErrorTable, FixedConfig, FrameController, Rule,
    Scheduler, Ticks, VtkRule,
};

/// The parameters of the `tetcast` controller (the expected-error rule,
/// block frames cut at the deadline) for `budget`, with `tail` measured
/// for what a cut frame takes past its deadline
/// ([`Warmed::tail`](crate::levels::Warmed::tail), at most half the
/// budget): replay's and the viewer's.
pub fn tetcast_params(budget: Ticks, tail: Ticks) -> ControllerParams {
    let mut p = ControllerParams::new(budget);
    p.rule = Rule::ExpectedError;
    p.deadline_fraction = DEADLINE_FRACTION;
    p.initial_overrun = tail.min(Ticks(budget.0 / 2));
    p
}

/// The error model a loop chooses by, with what to print about it.
pub struct Errors {
    /// The model, aligned with the loop's configurations.
    pub model: ErrorModel,
    /// Where it came from, for the printout.
    pub what: String,
    /// Its unit is that of `render --compare-exact`, the mean absolute RGB
    /// difference in percent (calibrated and `tetcast tradeoff` tables);
    /// false for the default ordering, a ranking without unit.
    pub percent: bool,
}

impl Errors {
    /// An expected error, as printed.
    pub fn show(&self, e: f64) -> String {
        if self.percent {
            format!("{e:.3}% mean abs RGB")
        } else {
            format!("{e:.4} (default ordering, no unit)")
        }
    }
}

/// The error model `arg` names for `set`: calibrated (measured on the
/// loop's `renderers` over `meshes` with `scene`'s transfer function, or
/// read from its cache), a table file, or the default ordering.
pub fn choose_errors(
    arg: &ErrorsArg,
    set: &ConfigSet,
    renderers: &mut [Renderer],
    scene: &Scene,
    meshes: &LoopMeshes,
) -> anyhow::Result<Errors> {
    Ok(match arg {
        ErrorsArg::Default => Errors {
            model: ErrorModel::default_for(set),
            what: "the default ordering".into(),
            percent: false,
        },
        ErrorsArg::File(f) => Errors {
            model: error_model(f, set)?,
            what: format!("table {}", f.display()),
            percent: true,
        },
        ErrorsArg::Calibrated => {
            let cal = calibrate(renderers, scene, meshes, (set.width(), set.height()))?;
            Errors {
                model: cal.model(set)?,
                what: cal.describe(),
                percent: true,
            }
        }
    })
}

/// Build the controller `kind` over `set` for `budget`.
pub fn build_controller(
    kind: ControllerKind,
    set: &ConfigSet,
    errors: &ErrorModel,
    budget: Ticks,
    tail: Ticks,
) -> anyhow::Result<Box<dyn FrameController + Send>> {
    Ok(match kind {
        ControllerKind::Tetcast | ControllerKind::TetcastFit => {
            let p = match kind {
                ControllerKind::Tetcast => tetcast_params(budget, tail),
                _ => ControllerParams::new(budget),
            };
            Box::new(
                Scheduler::new(set.clone(), errors.clone(), p)
                    .map_err(|e| anyhow::anyhow!("scheduler: {e}"))?,
            )
        }
        ControllerKind::VtkRule => Box::new(
            VtkRule::new(set, errors, budget, 0).map_err(|e| anyhow::anyhow!("vtk-rule: {e}"))?,
        ),
        ControllerKind::Fixed(l, p) => {
            if usize::from(l) >= set.levels().len() {
                bail!(
                    "--controller fixed:{l},{p}: level {l} is not replayed (levels 0..={})",
                    set.levels().len() - 1
                );
            }
            Box::new(
                FixedConfig::new(set, errors, budget, l, p)
                    .map_err(|e| anyhow::anyhow!("fixed:{l},{p}: {e}"))?,
            )
        }
    })
}

/// The error model for `set` from the `level block error` table in `file`
/// (from `tetcast tradeoff`): entries for configurations not in `set` are
/// left out, and every configuration of `set` must have one.
pub fn error_model(file: &Path, set: &ConfigSet) -> anyhow::Result<ErrorModel> {
    let text = tetcast_core::io::read_text(file).context("reading the error table")?;
    let table = ErrorTable::parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let mut kept = ErrorTable::new();
    for e in &table.entries {
        if set.index_of(e.level, e.block).is_some() {
            kept.push(e.level, e.block, e.error)
                .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
        }
    }
    ErrorModel::from_table(set, &kept).map_err(|e| {
        anyhow::anyhow!(
            "{}: {e} (the table must cover levels 0..={} and blocks 1..=9 at {}x{})",
            file.display(),
            set.levels().len() - 1,
            set.width(),
            set.height()
        )
    })
}
