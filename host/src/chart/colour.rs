//! The charts' colours: block size as a dark-to-light ramp (so "coarser"
//! reads as "lighter"), categorical colours for kinds and levels of detail,
//! and the fixed colours of the replay charts' marks.

/// Colour of block size p: dark (p = 1, exact) to light (p = 9, coarsest).
pub fn block_colour(p: u8) -> String {
    const ANCHORS: [[f64; 3]; 4] = [
        [27.0, 42.0, 107.0],
        [38.0, 130.0, 142.0],
        [140.0, 200.0, 90.0],
        [246.0, 226.0, 86.0],
    ];
    let x = (f64::from(p.clamp(1, 9)) - 1.0) / 8.0 * 3.0;
    let i = (x.floor() as usize).min(2);
    let f = x - i as f64;
    let c: Vec<u8> = (0..3)
        .map(|k| (ANCHORS[i][k] + f * (ANCHORS[i + 1][k] - ANCHORS[i][k])).round() as u8)
        .collect();
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Colour of a frame's kind (render, refine, idle; anything else grey).
pub fn kind_colour(kind: &str) -> &'static str {
    match kind {
        "render" => "#4c78a8",
        "refine" => "#54a24b",
        "idle" => "#c9c3bf",
        _ => "#999999",
    }
}

/// Colour of level of detail `l` in the replay timeline.
pub fn level_colour(l: u8) -> &'static str {
    const C: [&str; 6] = [
        "#b07aa1", "#76b7b2", "#edc948", "#9c755f", "#ff9da7", "#59a14f",
    ];
    C[usize::from(l) % C.len()]
}

/// Colour of series `i` of the Pareto chart (one per level of detail).
pub fn series_colour(i: usize) -> &'static str {
    const C: [&str; 8] = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
    ];
    C[i % C.len()]
}

/// The camera was moving.
pub const MOVING: &str = "#f0b35a";
/// The camera was still.
pub const STILL: &str = "#7f9fcf";
/// A missed frame, and the budget line.
pub const MISS: &str = "#d62728";
/// The measured frame time.
pub const ACTUAL: &str = "#1f5fa8";
/// The predicted frame time.
pub const PREDICTED: &str = "#e08a00";
/// The exact image arriving after a stop.
pub const EXACT: &str = "#2ca02c";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_colours_run_dark_to_light() {
        let lum = |p: u8| {
            let c = block_colour(p);
            let v: Vec<f64> = (0..3)
                .map(|k| f64::from(u8::from_str_radix(&c[1 + 2 * k..3 + 2 * k], 16).unwrap()))
                .collect();
            0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2]
        };
        assert_eq!(block_colour(1), "#1b2a6b");
        assert_eq!(block_colour(9), "#f6e256");
        assert!((1..9).all(|p| lum(p) < lum(p + 1)));
    }
}
