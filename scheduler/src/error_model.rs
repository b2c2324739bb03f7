//! Expected image error of each configuration.
//!
//! The error of a configuration (its image against the exact image) depends
//! on the data set and is measured offline; the host loads it into an
//! [`ErrorTable`] (a plain list of `(level, block, error)`) and turns it into
//! an [`ErrorModel`] aligned with its [`ConfigSet`]. Without a table the
//! [`ErrorModel::default_for`] ordering is used: it only has to rank
//! configurations, and it ranks coarser blocks and coarser levels as worse.
//!
//! The controller only compares errors, so any unit will do, as long as one
//! table uses one unit.

#[cfg(not(feature = "std"))]
use crate::math::Float;
use crate::{ConfigSet, SchedError, MAX_CONFIGS};
use heapless::Vec;

/// One measured error: the configuration `(level, block)` and its expected
/// error against the exact image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorEntry {
    /// Level of detail.
    pub level: u8,
    /// Block size.
    pub block: u8,
    /// Expected error (any non-negative unit, e.g. mean RGB difference).
    pub error: f64,
}

/// Measured errors as the host loads them: a plain list the host can fill
/// from any file format, or read from the simple text form with
/// [`ErrorTable::parse`].
#[derive(Clone, Debug, Default)]
pub struct ErrorTable {
    /// The entries, in any order.
    pub entries: Vec<ErrorEntry, MAX_CONFIGS>,
}

impl ErrorTable {
    /// An empty table.
    pub fn new() -> ErrorTable {
        ErrorTable::default()
    }

    /// Add an entry.
    pub fn push(&mut self, level: u8, block: u8, error: f64) -> Result<(), SchedError> {
        self.entries
            .push(ErrorEntry {
                level,
                block,
                error,
            })
            .map_err(|_| SchedError::TooManyConfigs)
    }

    /// Read the text form: one `level block error` triple per line,
    /// whitespace separated; blank lines and `#` comments are skipped.
    ///
    /// ```
    /// use tetcast_scheduler::ErrorTable;
    /// let t = ErrorTable::parse("# level block error\n0 1 0.0\n0 3 2.5 # coarse\n").unwrap();
    /// assert_eq!(t.entries.len(), 2);
    /// assert_eq!(t.entries[1].error, 2.5);
    /// ```
    pub fn parse(text: &str) -> Result<ErrorTable, SchedError> {
        let mut table = ErrorTable::new();
        for (i, raw) in text.lines().enumerate() {
            let line_no = u32::try_from(i + 1).unwrap_or(u32::MAX);
            let bad = SchedError::Parse { line: line_no };
            let line = match raw.find('#') {
                Some(k) => &raw[..k],
                None => raw,
            };
            let mut parts = line.split_whitespace();
            let Some(first) = parts.next() else {
                continue;
            };
            let level: u8 = first.parse().map_err(|_| bad)?;
            let block: u8 = parts.next().ok_or(bad)?.parse().map_err(|_| bad)?;
            let error: f64 = parts.next().ok_or(bad)?.parse().map_err(|_| bad)?;
            if parts.next().is_some() || !(error.is_finite() && error >= 0.0) {
                return Err(bad);
            }
            table.push(level, block, error)?;
        }
        Ok(table)
    }
}

/// Where an [`ErrorModel`]'s numbers came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorSource {
    /// From a measured [`ErrorTable`].
    Measured,
    /// The monotone default ([`ErrorModel::default_error`]).
    Default,
}

/// Expected error per configuration, aligned with a [`ConfigSet`]'s indices.
#[derive(Clone, Debug)]
pub struct ErrorModel {
    errors: Vec<f64, MAX_CONFIGS>,
    source: ErrorSource,
}

impl ErrorModel {
    /// The default error of `(level, block)` in `set`:
    ///
    /// `(block − 1) + ((cells₀ / cells_level)^(1/3) − 1) + 1e-6·level`.
    ///
    /// Both terms are in units of the sample spacing: a block of p pixels
    /// samples p times more coarsely than the exact image, and a level with
    /// c cells has edges about (c₀/c)^(1/3) times longer than level 0. It is
    /// a guess at the ranking only, strictly increasing in block and in
    /// level (the tiny level term breaks ties between levels with equal cell
    /// counts); measured tables replace it.
    pub fn default_error(set: &ConfigSet, level: u8, block: u8) -> f64 {
        let c0 = set.cells(0).unwrap_or(1) as f64;
        let cl = set.cells(level).unwrap_or(1).max(1) as f64;
        let lod = (c0 / cl).cbrt() - 1.0;
        (f64::from(block) - 1.0).max(0.0) + lod.max(0.0) + 1e-6 * f64::from(level)
    }

    /// The default model for `set`.
    pub fn default_for(set: &ConfigSet) -> ErrorModel {
        let mut errors = Vec::new();
        for c in set.configs() {
            // Cannot fail: the set holds at most MAX_CONFIGS configurations.
            let _ = errors.push(Self::default_error(set, c.level, c.block));
        }
        ErrorModel {
            errors,
            source: ErrorSource::Default,
        }
    }

    /// A model from a measured table, which must hold exactly one finite,
    /// non-negative entry for every configuration of `set`.
    pub fn from_table(set: &ConfigSet, table: &ErrorTable) -> Result<ErrorModel, SchedError> {
        let mut errors: Vec<f64, MAX_CONFIGS> = Vec::new();
        let mut seen: Vec<bool, MAX_CONFIGS> = Vec::new();
        for _ in 0..set.len() {
            errors.push(0.0).map_err(|_| SchedError::TooManyConfigs)?;
            seen.push(false).map_err(|_| SchedError::TooManyConfigs)?;
        }
        for e in &table.entries {
            let (level, block) = (e.level, e.block);
            let i = set
                .index_of(level, block)
                .ok_or(SchedError::UnexpectedError { level, block })?;
            if !(e.error.is_finite() && e.error >= 0.0) {
                return Err(SchedError::InvalidErrorValue { level, block });
            }
            match (seen.get_mut(i), errors.get_mut(i)) {
                (Some(s), Some(slot)) if !*s => {
                    *s = true;
                    *slot = e.error;
                }
                _ => return Err(SchedError::UnexpectedError { level, block }),
            }
        }
        for (i, s) in seen.iter().enumerate() {
            if !*s {
                let (level, block) = set.config(i).map_or((0, 0), |c| (c.level, c.block));
                return Err(SchedError::MissingError { level, block });
            }
        }
        Ok(ErrorModel {
            errors,
            source: ErrorSource::Measured,
        })
    }

    /// The measured model if a table is given, else the default.
    pub fn from_table_or_default(
        set: &ConfigSet,
        table: Option<&ErrorTable>,
    ) -> Result<ErrorModel, SchedError> {
        match table {
            Some(t) => Self::from_table(set, t),
            None => Ok(Self::default_for(set)),
        }
    }

    /// Where the numbers came from.
    pub fn source(&self) -> ErrorSource {
        self.source
    }

    /// Number of configurations covered.
    pub fn len(&self) -> usize {
        self.errors.len()
    }

    /// True if no configuration is covered (never, for a model built from
    /// a valid set).
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// Expected error of the configuration at `index`.
    pub fn error(&self, index: usize) -> Option<f64> {
        self.errors.get(index).copied()
    }

    /// The largest expected error.
    pub fn worst(&self) -> f64 {
        self.errors.iter().copied().fold(0.0, f64::max)
    }

    /// Index of the configuration with the least expected error (the first
    /// on ties): where refinement ends.
    pub fn best_index(&self) -> usize {
        let mut best = 0;
        for (i, &e) in self.errors.iter().enumerate() {
            if e < self.errors.get(best).copied().unwrap_or(f64::INFINITY) {
                best = i;
            }
        }
        best
    }

    /// Expected error of a frame of configuration `index` that was cut off
    /// after tracing `traced` of its `planned` rays.
    ///
    /// This assumes the anytime renderer traces in progressive
    /// (coarse-to-fine) order, so that a cut image looks like the same
    /// level at the effective block p' = p·√(planned/traced): the error is
    /// interpolated linearly in block size between the level's
    /// configurations around p'. Beyond the level's coarsest block, or with
    /// no ray traced (the host shows a stale image), it is the worst error
    /// of the model.
    pub fn cut_error(&self, set: &ConfigSet, index: usize, traced: u64, planned: u64) -> f64 {
        let (Some(own), Some(c)) = (self.error(index), set.config(index)) else {
            return self.worst();
        };
        if traced >= planned {
            return own;
        }
        if traced == 0 {
            return self.worst();
        }
        let p_eff = f64::from(c.block) * (planned as f64 / traced as f64).sqrt();
        // The nearest blocks of the level at or below, and at or above, p'.
        let mut below: Option<(f64, f64)> = None;
        let mut above: Option<(f64, f64)> = None;
        for i in set.indices_at_level(c.level) {
            let (Some(o), Some(e)) = (set.config(i), self.error(i)) else {
                continue;
            };
            let b = f64::from(o.block);
            if b <= p_eff && below.is_none_or(|(bb, _)| b > bb) {
                below = Some((b, e));
            }
            if b >= p_eff && above.is_none_or(|(ba, _)| b < ba) {
                above = Some((b, e));
            }
        }
        let e = match (below, above) {
            (Some((b0, e0)), Some((b1, e1))) if b1 > b0 => {
                e0 + (e1 - e0) * (p_eff - b0) / (b1 - b0)
            }
            (_, Some((_, e1))) => e1,
            _ => self.worst(),
        };
        e.max(own)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::LevelInfo;

    fn set() -> ConfigSet {
        ConfigSet::grid(
            90,
            90,
            &[LevelInfo::new(8000), LevelInfo::new(1000)],
            &[1, 2, 3, 9],
        )
        .unwrap()
    }

    #[test]
    fn default_is_monotone_in_block_and_level() {
        let s = set();
        let m = ErrorModel::default_for(&s);
        let e = |l, b| m.error(s.index_of(l, b).unwrap()).unwrap();
        assert_eq!(e(0, 1), 0.0);
        assert!(e(0, 1) < e(0, 2) && e(0, 2) < e(0, 3) && e(0, 3) < e(0, 9));
        for b in [1, 2, 3, 9] {
            assert!(e(0, b) < e(1, b));
        }
        assert!((e(1, 1) - 1.0).abs() < 1e-5); // (8000/1000)^(1/3) - 1 = 1
        assert_eq!(m.best_index(), s.index_of(0, 1).unwrap());
        assert_eq!(m.source(), ErrorSource::Default);
    }

    #[test]
    fn table_must_cover_the_set_exactly() {
        let s = set();
        let mut t = ErrorTable::new();
        for c in s.configs() {
            t.push(c.level, c.block, f64::from(c.block)).unwrap();
        }
        let m = ErrorModel::from_table(&s, &t).unwrap();
        assert_eq!(m.source(), ErrorSource::Measured);
        assert_eq!(m.error(s.index_of(1, 9).unwrap()), Some(9.0));

        let mut short = t.clone();
        short.entries.pop();
        assert_eq!(
            ErrorModel::from_table(&s, &short).err(),
            Some(SchedError::MissingError { level: 1, block: 9 })
        );
        let mut extra = t.clone();
        extra.entries[0].block = 5;
        assert_eq!(
            ErrorModel::from_table(&s, &extra).err(),
            Some(SchedError::UnexpectedError { level: 0, block: 5 })
        );
        let mut dup = t.clone();
        dup.entries[1] = dup.entries[0];
        assert_eq!(
            ErrorModel::from_table(&s, &dup).err(),
            Some(SchedError::UnexpectedError { level: 0, block: 1 })
        );
        let mut nan = t;
        nan.entries[0].error = f64::NAN;
        assert_eq!(
            ErrorModel::from_table(&s, &nan).err(),
            Some(SchedError::InvalidErrorValue { level: 0, block: 1 })
        );
        assert_eq!(
            ErrorModel::from_table_or_default(&s, None)
                .unwrap()
                .source(),
            ErrorSource::Default
        );
    }

    #[test]
    fn parse_reports_line() {
        assert_eq!(
            ErrorTable::parse("0 1 0\n\n0 x 1\n").err(),
            Some(SchedError::Parse { line: 3 })
        );
        assert_eq!(
            ErrorTable::parse("0 1 0 7").err(),
            Some(SchedError::Parse { line: 1 })
        );
    }

    #[test]
    fn cut_error_looks_coarser() {
        let s = set();
        let m = ErrorModel::default_for(&s);
        let i = s.index_of(0, 1).unwrap();
        let r = s.rays(i).unwrap();
        assert_eq!(m.cut_error(&s, i, r, r), 0.0);
        // A quarter of the rays looks like block 2.
        assert!((m.cut_error(&s, i, r / 4, r) - 1.0).abs() < 1e-9);
        // A third of the rays: block 1.73, between blocks 1 and 2.
        let e = m.cut_error(&s, i, r / 3, r);
        assert!((e - 0.732).abs() < 1e-3, "{e}");
        // Coarser than block 9: the worst.
        assert_eq!(m.cut_error(&s, i, 0, r), m.worst());
        assert_eq!(m.cut_error(&s, i, 1, r), m.worst());
    }
}
