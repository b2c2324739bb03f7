//! Configurations: the knobs the scheduler turns, and the set it chooses
//! from.
//!
//! A [`Config`] is a level of detail `level` (0 = the full mesh, larger =
//! coarser), a block size `block` (one ray per `block`×`block` pixels, after
//! the paper's multi-resolution images) and an optional anytime `deadline`.
//! The set of configurations and the per-level cell counts are supplied by
//! the host once, validated once, and never change afterwards.

use crate::{SchedError, Ticks};
use heapless::Vec;

/// Most configurations a [`ConfigSet`] holds.
pub const MAX_CONFIGS: usize = 64;
/// Most levels of detail a [`ConfigSet`] holds.
pub const MAX_LEVELS: usize = 16;

/// One setting of the renderer's knobs.
///
/// In a [`ConfigSet`] the deadline is always `None`: the deadline is not a
/// choice among alternatives but a guard the controller attaches to the
/// configuration it hands to the host (see
/// [`Rule::anytime`](crate::Rule::anytime)).
///
/// ```
/// use tetcast_scheduler::Config;
/// let c = Config::new(0, 3);
/// assert_eq!(c.rays(512, 512), 171 * 171);
/// assert!(Config::new(0, 1).is_exact());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Config {
    /// Level of detail: 0 is the original mesh; larger is coarser.
    pub level: u8,
    /// Block size p: one ray per p×p pixel block (1 = every pixel).
    pub block: u8,
    /// If set, the frame must be cut off at this duration after its start
    /// (an anytime frame), whether or not all rays were traced.
    pub deadline: Option<Ticks>,
}

impl Config {
    /// A configuration without deadline.
    pub const fn new(level: u8, block: u8) -> Config {
        Config {
            level,
            block,
            deadline: None,
        }
    }

    /// The same knobs with an anytime deadline.
    pub const fn with_deadline(self, deadline: Ticks) -> Config {
        Config {
            level: self.level,
            block: self.block,
            deadline: Some(deadline),
        }
    }

    /// Rays traced for a `width`×`height` image: ⌈w/p⌉·⌈h/p⌉ (0 for
    /// block 0).
    pub fn rays(&self, width: u32, height: u32) -> u64 {
        rays_for_block(width, height, self.block)
    }

    /// Level 0 at block 1: the exact image.
    pub fn is_exact(&self) -> bool {
        self.level == 0 && self.block == 1
    }

    /// Same level and block (ignoring the deadline).
    pub fn same_knobs(&self, other: &Config) -> bool {
        self.level == other.level && self.block == other.block
    }
}

/// Rays for a `width`×`height` image at block size `block`:
/// ⌈w/p⌉·⌈h/p⌉, or 0 when `block` is 0.
pub fn rays_for_block(width: u32, height: u32, block: u8) -> u64 {
    if block == 0 {
        return 0;
    }
    let p = u32::from(block);
    u64::from(width.div_ceil(p)) * u64::from(height.div_ceil(p))
}

/// What the scheduler knows of one level of detail: its cell count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct LevelInfo {
    /// Number of cells (tetrahedra) in the level's mesh.
    pub cells: u64,
}

impl LevelInfo {
    /// A level with `cells` cells.
    pub const fn new(cells: u64) -> LevelInfo {
        LevelInfo { cells }
    }
}

/// The validated, fixed set of configurations the scheduler chooses from,
/// with the image size and the levels' cell counts.
///
/// Invariants (checked by [`ConfigSet::new`]): a non-empty image; 1 to
/// [`MAX_LEVELS`] levels with non-zero cell counts that do not increase with
/// the level index; 1 to [`MAX_CONFIGS`] distinct configurations, each with
/// a known level, a block of at least 1 and no deadline.
#[derive(Clone, Debug)]
pub struct ConfigSet {
    width: u32,
    height: u32,
    levels: Vec<LevelInfo, MAX_LEVELS>,
    configs: Vec<Config, MAX_CONFIGS>,
    rays: Vec<u64, MAX_CONFIGS>,
}

impl ConfigSet {
    /// Validate and build a set.
    ///
    /// ```
    /// use tetcast_scheduler::{Config, ConfigSet, LevelInfo};
    /// let levels = [LevelInfo::new(1000), LevelInfo::new(300)];
    /// let set = ConfigSet::new(64, 64, &levels, [Config::new(0, 1), Config::new(1, 2)]).unwrap();
    /// assert_eq!(set.len(), 2);
    /// assert_eq!(set.index_of(1, 2), Some(1));
    /// ```
    pub fn new<I>(
        width: u32,
        height: u32,
        levels: &[LevelInfo],
        configs: I,
    ) -> Result<ConfigSet, SchedError>
    where
        I: IntoIterator<Item = Config>,
    {
        if width == 0 || height == 0 {
            return Err(SchedError::EmptyImage);
        }
        if levels.is_empty() {
            return Err(SchedError::NoLevels);
        }
        let mut lv: Vec<LevelInfo, MAX_LEVELS> = Vec::new();
        for (i, l) in levels.iter().enumerate() {
            let level = u8::try_from(i).map_err(|_| SchedError::TooManyLevels)?;
            if l.cells == 0 {
                return Err(SchedError::ZeroCells { level });
            }
            if let Some(prev) = lv.last() {
                if l.cells > prev.cells {
                    return Err(SchedError::LevelsNotCoarsening { level });
                }
            }
            lv.push(*l).map_err(|_| SchedError::TooManyLevels)?;
        }
        let mut cs: Vec<Config, MAX_CONFIGS> = Vec::new();
        let mut rays: Vec<u64, MAX_CONFIGS> = Vec::new();
        for c in configs {
            if usize::from(c.level) >= lv.len() {
                return Err(SchedError::UnknownLevel { level: c.level });
            }
            if c.block == 0 {
                return Err(SchedError::InvalidBlock {
                    level: c.level,
                    block: c.block,
                });
            }
            if c.deadline.is_some() {
                return Err(SchedError::DeadlineInSet {
                    level: c.level,
                    block: c.block,
                });
            }
            if cs.iter().any(|o| o.same_knobs(&c)) {
                return Err(SchedError::DuplicateConfig {
                    level: c.level,
                    block: c.block,
                });
            }
            cs.push(c).map_err(|_| SchedError::TooManyConfigs)?;
            rays.push(c.rays(width, height))
                .map_err(|_| SchedError::TooManyConfigs)?;
        }
        if cs.is_empty() {
            return Err(SchedError::EmptyConfigSet);
        }
        Ok(ConfigSet {
            width,
            height,
            levels: lv,
            configs: cs,
            rays,
        })
    }

    /// Every combination of every level with every block in `blocks`.
    ///
    /// ```
    /// use tetcast_scheduler::{ConfigSet, LevelInfo};
    /// let levels = [LevelInfo::new(1000), LevelInfo::new(300), LevelInfo::new(90)];
    /// let set = ConfigSet::grid(128, 128, &levels, &[1, 2, 3, 5, 7, 9]).unwrap();
    /// assert_eq!(set.len(), 18);
    /// ```
    pub fn grid(
        width: u32,
        height: u32,
        levels: &[LevelInfo],
        blocks: &[u8],
    ) -> Result<ConfigSet, SchedError> {
        let n = u8::try_from(levels.len()).map_err(|_| SchedError::TooManyLevels)?;
        Self::new(
            width,
            height,
            levels,
            (0..n).flat_map(|l| blocks.iter().map(move |&b| Config::new(l, b))),
        )
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Number of configurations (at least 1).
    pub fn len(&self) -> usize {
        self.configs.len()
    }
    /// Always false: a set holds at least one configuration.
    pub fn is_empty(&self) -> bool {
        self.configs.is_empty()
    }
    /// The configurations, in the order given.
    pub fn configs(&self) -> &[Config] {
        &self.configs
    }
    /// The configuration at `index`.
    pub fn config(&self, index: usize) -> Option<Config> {
        self.configs.get(index).copied()
    }
    /// Rays traced by the configuration at `index`.
    pub fn rays(&self, index: usize) -> Option<u64> {
        self.rays.get(index).copied()
    }
    /// The levels of detail.
    pub fn levels(&self) -> &[LevelInfo] {
        &self.levels
    }
    /// Cell count of `level`.
    pub fn cells(&self, level: u8) -> Option<u64> {
        self.levels.get(usize::from(level)).map(|l| l.cells)
    }
    /// Index of the configuration with these knobs.
    pub fn index_of(&self, level: u8, block: u8) -> Option<usize> {
        self.configs
            .iter()
            .position(|c| c.level == level && c.block == block)
    }
    /// Rays for an arbitrary block size on this set's image.
    pub fn rays_for_block(&self, block: u8) -> u64 {
        rays_for_block(self.width, self.height, block)
    }
    /// Indices of the configurations at `level`.
    pub fn indices_at_level(&self, level: u8) -> impl Iterator<Item = usize> + '_ {
        self.configs
            .iter()
            .enumerate()
            .filter(move |(_, c)| c.level == level)
            .map(|(i, _)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn levels() -> [LevelInfo; 2] {
        [LevelInfo::new(100), LevelInfo::new(50)]
    }

    #[test]
    fn rays_round_up() {
        assert_eq!(rays_for_block(10, 7, 3), 4 * 3);
        assert_eq!(rays_for_block(10, 7, 1), 70);
        assert_eq!(rays_for_block(10, 7, 0), 0);
        assert_eq!(rays_for_block(1, 1, 9), 1);
    }

    #[test]
    fn validation_rejects_bad_sets() {
        let l = levels();
        assert_eq!(
            ConfigSet::new(0, 5, &l, [Config::new(0, 1)]).err(),
            Some(SchedError::EmptyImage)
        );
        assert_eq!(
            ConfigSet::new(5, 5, &[], [Config::new(0, 1)]).err(),
            Some(SchedError::NoLevels)
        );
        assert_eq!(
            ConfigSet::new(5, 5, &l, core::iter::empty()).err(),
            Some(SchedError::EmptyConfigSet)
        );
        assert_eq!(
            ConfigSet::new(5, 5, &l, [Config::new(2, 1)]).err(),
            Some(SchedError::UnknownLevel { level: 2 })
        );
        assert_eq!(
            ConfigSet::new(5, 5, &l, [Config::new(0, 0)]).err(),
            Some(SchedError::InvalidBlock { level: 0, block: 0 })
        );
        assert_eq!(
            ConfigSet::new(5, 5, &l, [Config::new(0, 1), Config::new(0, 1)]).err(),
            Some(SchedError::DuplicateConfig { level: 0, block: 1 })
        );
        assert_eq!(
            ConfigSet::new(
                5,
                5,
                &l,
                [Config::new(0, 1).with_deadline(Ticks::from_millis(1))]
            )
            .err(),
            Some(SchedError::DeadlineInSet { level: 0, block: 1 })
        );
        assert_eq!(
            ConfigSet::new(
                5,
                5,
                &[LevelInfo::new(5), LevelInfo::new(9)],
                [Config::new(0, 1)]
            )
            .err(),
            Some(SchedError::LevelsNotCoarsening { level: 1 })
        );
        assert_eq!(
            ConfigSet::new(5, 5, &[LevelInfo::new(0)], [Config::new(0, 1)]).err(),
            Some(SchedError::ZeroCells { level: 0 })
        );
        let many = (0..65u32).map(|b| Config::new(0, (b + 1) as u8));
        assert_eq!(
            ConfigSet::new(5, 5, &l, many).err(),
            Some(SchedError::TooManyConfigs)
        );
    }

    #[test]
    fn lookups() {
        let set = ConfigSet::grid(20, 10, &levels(), &[1, 2]).unwrap();
        assert_eq!(set.len(), 4);
        assert_eq!(set.index_of(1, 1), Some(2));
        assert_eq!(set.rays(3), Some(50));
        assert_eq!(set.cells(1), Some(50));
        assert_eq!(set.cells(2), None);
        assert_eq!(set.indices_at_level(1).count(), 2);
    }
}
