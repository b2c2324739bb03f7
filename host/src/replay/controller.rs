//! The controllers a replay can run under (`--controller`) and the error
//! model they choose by (`--errors`).

use crate::cli::ControllerKind;
use crate::frame::DEADLINE_FRACTION;
use anyhow::{bail, Context};
use std::path::Path;
use tetcast_scheduler::{
    ConfigSet, ControllerParams, ErrorModel, ErrorTable, FixedConfig, FrameController, Rule,
    Scheduler, Ticks, VtkRule,
};

/// Build the controller `kind` over `set` for `budget`.
pub fn build_controller(
    kind: ControllerKind,
    set: &ConfigSet,
    errors: &ErrorModel,
    budget: Ticks,
) -> anyhow::Result<Box<dyn FrameController + Send>> {
    Ok(match kind {
        ControllerKind::Tetcast | ControllerKind::TetcastFit => {
            let mut p = ControllerParams::new(budget);
            if kind == ControllerKind::Tetcast {
                p.rule = Rule::ExpectedError;
                p.deadline_fraction = DEADLINE_FRACTION;
            }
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
