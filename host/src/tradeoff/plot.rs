//! The Pareto frontier of `tetcast tradeoff` and its chart file: which
//! configurations no other beats, and `pareto.svg` drawn by
//! [`crate::chart::pareto_svg`].

use crate::chart::{pareto_svg, Point};
use anyhow::Context;
use std::path::Path;
use tetcast_core::io::write_atomic;

/// Which configurations no other configuration beats: `flags[i]` is true
/// when no `j` has `time[j] <= time[i]` and `error[j] <= error[i]` with one
/// of the two strictly smaller. Equal points are both on the frontier.
pub fn frontier(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, e)| {
            !points
                .iter()
                .any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect()
}

/// Write the chart of `points` as SVG to `svg`.
pub fn write_chart(
    svg: &Path,
    title: &str,
    points: &[Point],
    level_names: &[(usize, String)],
) -> anyhow::Result<()> {
    write_atomic(svg, pareto_svg(title, points, level_names).as_bytes())
        .with_context(|| format!("writing {}", svg.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frontier_by_brute_force_definition() {
        // (time, error): b beats c; a and d trade; e equals d.
        let pts = [(1.0, 5.0), (2.0, 3.0), (3.0, 3.0), (4.0, 0.0), (4.0, 0.0)];
        assert_eq!(frontier(&pts), [true, true, false, true, true]);
        assert!(frontier(&[]).is_empty());
        // Along a diagonal every point is beaten by the first.
        let diag: Vec<(f64, f64)> = (1..6).map(|i| (i as f64, i as f64)).collect();
        assert_eq!(frontier(&diag), [true, false, false, false, false]);
    }
}
