//! Placing point labels so they overlap neither the points nor each
//! other: a greedy search over a few positions around each point.

/// A box in pixels: x0, y0, x1, y1.
pub type Rect = (i32, i32, i32, i32);

/// A placed label: the top left of its text, and a leader line (from the
/// point to the label) when it sits away from its point.
pub type Placed = ((i32, i32), Option<((i32, i32), (i32, i32))>);

/// The area two boxes share.
fn overlap(a: Rect, b: Rect) -> i64 {
    let w = (a.2.min(b.2) - a.0.max(b.0)).max(0);
    let h = (a.3.min(b.3) - a.1.max(b.1)).max(0);
    i64::from(w) * i64::from(h)
}

/// Where to write the labels of points at pixels `at` with box `sizes`,
/// inside `area`: for each, the top left of its text and, when it had to
/// move away from its point, a leader line. Greedy in the given order: the
/// first candidate position, nearest first, that overlaps no point
/// (labelled or among `others`) and no label placed before it; failing
/// that, the one that overlaps least.
pub fn place_labels(
    at: &[(i32, i32)],
    sizes: &[(i32, i32)],
    others: &[(i32, i32)],
    area: Rect,
) -> Vec<Placed> {
    let mut taken: Vec<Rect> = at
        .iter()
        .map(|&(x, y)| (x - 9, y - 9, x + 9, y + 9))
        .collect();
    taken.extend(others.iter().map(|&(x, y)| (x - 5, y - 5, x + 5, y + 5)));
    let mut out = Vec::with_capacity(at.len());
    for (&(x, y), &(w, h)) in at.iter().zip(sizes) {
        let mut best: Option<(i64, i32, Rect)> = None;
        'search: for r in [12, 24, 40, 60, 85] {
            for (dx, dy) in [
                (1, -1),
                (1, 1),
                (-1, -1),
                (-1, 1),
                (1, 0),
                (-1, 0),
                (0, -1),
                (0, 1),
            ] {
                let x0 = match dx {
                    1 => x + r,
                    -1 => x - r - w,
                    _ => x - w / 2,
                };
                let y0 = match dy {
                    1 => y + r,
                    -1 => y - r - h,
                    _ => y - h / 2,
                };
                let b = (x0, y0, x0 + w, y0 + h);
                let outside = b.0 < area.0 || b.1 < area.1 || b.2 > area.2 || b.3 > area.3;
                let cost = taken.iter().map(|&t| overlap(t, b)).sum::<i64>()
                    + if outside { 1 << 40 } else { 0 };
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, r, b));
                }
                if cost == 0 {
                    break 'search;
                }
            }
        }
        let Some((_, r, b)) = best else {
            continue;
        };
        taken.push(b);
        let leader = (r > 12).then(|| {
            let to = (x.clamp(b.0, b.2), y.clamp(b.1, b.3));
            ((x, y), to)
        });
        out.push(((b.0, b.1), leader));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_do_not_overlap_when_there_is_room() {
        // Ten points on a tight diagonal, room all around.
        let at: Vec<(i32, i32)> = (0..10).map(|i| (300 + 6 * i, 300 - 5 * i)).collect();
        let sizes = vec![(60, 12); 10];
        let placed = place_labels(&at, &sizes, &[(500, 500)], (0, 0, 800, 600));
        assert_eq!(placed.len(), 10);
        let boxes: Vec<Rect> = placed
            .iter()
            .map(|&((x, y), _)| (x, y, x + 60, y + 12))
            .collect();
        for (i, a) in boxes.iter().enumerate() {
            for (j, b) in boxes.iter().enumerate().skip(i + 1) {
                assert_eq!(overlap(*a, *b), 0, "labels {i} and {j}");
            }
            for (k, &(x, y)) in at.iter().enumerate() {
                assert_eq!(
                    overlap(*a, (x - 9, y - 9, x + 9, y + 9)),
                    0,
                    "label {i}, point {k}"
                );
            }
        }
    }
}
