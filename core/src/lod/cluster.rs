//! Interior simplification: the paper's region clustering, and the search
//! for the radius that gives a target number of regions.
//!
//! ## Design record
//! - **Semantics.** Points are inserted in the order given (the file order
//!   of the interior vertices). A point joins an existing region when its
//!   distance to that region's *centre* is strictly smaller than `R`; the
//!   centre is the first point of the region and never moves (it is not the
//!   running average). When several regions qualify, the nearest centre wins,
//!   ties to the lower region id, so the result does not depend on hashing
//!   or traversal order. Otherwise the point founds a region. Each region
//!   outputs the average position and the average of *every* field over all
//!   its points.
//! - **A uniform hash grid of cell size `R`** replaces the paper's kd-tree:
//!   every centre within `R` of a point is in the 27 cells around the point's
//!   cell, and the grid is indifferent to the many points of structured data
//!   that share a coordinate (which degrade kd-trees built by median splits).
//!   Cells are keyed by their three `i64` indices through a small
//!   multiplicative hash in an open-addressing table, rebuilt per radius.
//! - **The radius search** is the paper's search made convergent. The paper
//!   starts at `R = D/2` and steps `R ± R/2`, which can oscillate forever
//!   between two counts; we keep its start and its direction rule (too many
//!   regions: larger `R`; too few: smaller) but bisect the bracket
//!   `[lo, hi]`, starting from `[0, D]`. It stops when the count is within
//!   1% of the target, or when the bracket no longer changes in `f64` (the
//!   count of this greedy scheme is not monotone in `R` and can jump), and
//!   returns the closest count seen.
//! - **All levels search at once** ([`find_radii`]): each search is a state
//!   machine, and a round counts the radii the unfinished ones try next, in
//!   parallel and each radius once (every search starts at `D/2`, and the
//!   first few halvings are often shared). A count only asks whether some
//!   centre is in range, so its look-up stops at the first one, starting in
//!   the point's own cell; the final clustering looks for the nearest.

/// The result of clustering at one radius.
#[derive(Clone, Debug, PartialEq)]
pub struct Clusters {
    /// The radius used.
    pub radius: f64,
    /// Averaged position per region.
    pub positions: Vec<[f64; 3]>,
    /// Per field, the averaged value per region.
    pub fields: Vec<Vec<f32>>,
    /// Per input point, its region.
    pub region_of: Vec<u32>,
}

impl Clusters {
    /// Number of regions.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are no regions.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// What the radius search did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Search {
    /// The target region count `S`.
    pub target: usize,
    /// The count reached.
    pub reached: usize,
    /// Radii tried.
    pub iterations: usize,
    /// Whether the count is within 1% of the target.
    pub within_tolerance: bool,
}

/// Count the regions at radius `r` (no averaging). Only whether some
/// centre is within `r` matters here, not which is nearest, so each point's
/// look-up stops at the first one found.
pub fn count_regions(points: &[[f64; 3]], r: f64) -> usize {
    let mut g = Grid::new(r, points.len());
    let mut centres: Vec<[f64; 3]> = Vec::new();
    for p in points {
        if !g.any_within(p, &centres) {
            g.insert(p, centres.len() as u32);
            centres.push(*p);
        }
    }
    centres.len()
}

/// Cluster `points` at radius `r`, averaging positions and `fields` (each
/// one value per point).
pub fn cluster(points: &[[f64; 3]], fields: &[&[f32]], r: f64) -> Clusters {
    let mut g = Grid::new(r, points.len());
    let mut centres: Vec<[f64; 3]> = Vec::new();
    let mut region_of = Vec::with_capacity(points.len());
    for p in points {
        let id = match g.nearest(p, &centres) {
            Some(id) => id,
            None => {
                let id = centres.len() as u32;
                g.insert(p, id);
                centres.push(*p);
                id
            }
        };
        region_of.push(id);
    }
    let n = centres.len();
    let mut count = vec![0u32; n];
    let mut sum = vec![[0.0f64; 3]; n];
    for (p, &id) in points.iter().zip(&region_of) {
        let i = id as usize;
        count[i] += 1;
        for a in 0..3 {
            sum[i][a] += p[a];
        }
    }
    let positions = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| s.map(|x| x / c as f64))
        .collect();
    let fields = fields
        .iter()
        .map(|f| {
            let mut acc = vec![0.0f64; n];
            for (&v, &id) in f.iter().zip(&region_of) {
                acc[id as usize] += v as f64;
            }
            acc.iter()
                .zip(&count)
                .map(|(&s, &c)| (s / c as f64) as f32)
                .collect()
        })
        .collect();
    Clusters {
        radius: r,
        positions,
        fields,
        region_of,
    }
}

/// Find the radius whose region count is within 1% of `target` by the
/// convergent form of the paper's search (see the module notes). Returns
/// the radius and what the search reached.
pub fn find_radius(points: &[[f64; 3]], target: usize, diagonal: f64) -> (f64, Search) {
    let mut one = find_radii(points, &[target], diagonal, &mut |_, _| {});
    one.pop()
        .unwrap_or_else(|| Bisection::new(points.len(), target, diagonal).result())
}

/// [`find_radius`] for several targets at once, each giving the radius and
/// search that [`find_radius`] gives it alone. The searches run in rounds:
/// each round counts the radii the unfinished searches try next (in
/// parallel, each radius once), so the radii the searches share (they all
/// start at `diagonal / 2`) are counted once, and the searches of different
/// targets run side by side. `round` hears each round's number and how many
/// radii it counted.
pub fn find_radii(
    points: &[[f64; 3]],
    targets: &[usize],
    diagonal: f64,
    round: &mut dyn FnMut(usize, usize),
) -> Vec<(f64, Search)> {
    use rayon::prelude::*;
    let mut searches: Vec<Bisection> = targets
        .iter()
        .map(|&t| Bisection::new(points.len(), t, diagonal))
        .collect();
    // Every radius counted so far, by its bits: a count is a function of
    // the radius alone, so a search never counts one twice.
    let mut counted: std::collections::HashMap<u64, usize> = Default::default();
    for n in 1.. {
        let mut want: Vec<f64> = searches
            .iter()
            .filter_map(Bisection::next_radius)
            .filter(|r| !counted.contains_key(&r.to_bits()))
            .collect();
        want.sort_by(f64::total_cmp);
        want.dedup();
        if want.is_empty() && searches.iter().all(|s| s.next_radius().is_none()) {
            break;
        }
        let counts: Vec<usize> = want
            .par_iter()
            .with_max_len(1)
            .map(|&r| count_regions(points, r))
            .collect();
        round(n, want.len());
        counted.extend(want.iter().map(|r| r.to_bits()).zip(counts));
        for s in &mut searches {
            if let Some(r) = s.next_radius() {
                if let Some(&c) = counted.get(&r.to_bits()) {
                    s.record(c);
                }
            }
        }
    }
    searches.iter().map(Bisection::result).collect()
}

/// One target's radius search (see the module notes) as a state machine:
/// [`Bisection::next_radius`] is the radius it tries next, or `None` once
/// it has stopped; [`Bisection::record`] gives it that radius's count.
#[derive(Clone, Debug)]
struct Bisection {
    n: usize,
    target: usize,
    tol: usize,
    lo: f64,
    hi: f64,
    r: f64,
    /// The closest count seen: (its error, its radius, the count).
    best: (usize, f64, usize),
    iterations: usize,
    done: bool,
}

impl Bisection {
    fn new(n: usize, target: usize, diagonal: f64) -> Bisection {
        let target = target.clamp(1, n.max(1));
        Bisection {
            n,
            target,
            tol: (target as f64 * 0.01).floor() as usize,
            lo: 0.0,
            hi: diagonal.max(f64::MIN_POSITIVE),
            r: diagonal / 2.0,
            best: (usize::MAX, diagonal / 2.0, n),
            iterations: 0,
            // Radius 0: nothing is strictly closer than 0, every point is
            // a region.
            done: target >= n,
        }
    }

    fn next_radius(&self) -> Option<f64> {
        (!self.done).then_some(self.r)
    }

    fn record(&mut self, c: usize) {
        self.iterations += 1;
        let err = c.abs_diff(self.target);
        if err < self.best.0 {
            self.best = (err, self.r, c);
        }
        if err <= self.tol || self.iterations >= 200 {
            self.done = true;
            return;
        }
        if c > self.target {
            self.lo = self.r;
        } else {
            self.hi = self.r;
        }
        let mid = 0.5 * (self.lo + self.hi);
        if mid <= self.lo || mid >= self.hi {
            self.done = true;
            return;
        }
        self.r = mid;
    }

    fn result(&self) -> (f64, Search) {
        if self.target >= self.n {
            return (
                0.0,
                Search {
                    target: self.target,
                    ..Search::empty(self.n)
                },
            );
        }
        let (err, r, reached) = self.best;
        (
            r,
            Search {
                target: self.target,
                reached,
                iterations: self.iterations,
                within_tolerance: err <= self.tol,
            },
        )
    }
}

impl Search {
    /// The search of radius 0, where every point is a region.
    fn empty(n: usize) -> Search {
        Search {
            target: n,
            reached: n,
            iterations: 0,
            within_tolerance: true,
        }
    }
}

/// Open-addressing hash grid of region centres.
struct Grid {
    inv: f64,
    keys: Vec<[i64; 3]>,
    // Per slot, the head of its list in `next`/`ids`.
    heads: Vec<u32>,
    next: Vec<u32>,
    ids: Vec<u32>,
    used: usize,
    r2: f64,
}

const EMPTY: u32 = u32::MAX;

impl Grid {
    fn new(r: f64, n: usize) -> Grid {
        let cap = (n * 2).next_power_of_two().max(64);
        Grid {
            inv: if r > 0.0 { 1.0 / r } else { 0.0 },
            keys: vec![[0; 3]; cap],
            heads: vec![EMPTY; cap],
            next: Vec::new(),
            ids: Vec::new(),
            used: 0,
            r2: r * r,
        }
    }

    fn cell(&self, p: &[f64; 3]) -> [i64; 3] {
        p.map(|x| (x * self.inv).floor() as i64)
    }

    fn slot(&self, k: [i64; 3]) -> (usize, bool) {
        let h = (k[0] as u64)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add((k[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
            .wrapping_add((k[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9));
        let mask = self.heads.len() - 1;
        let mut i = ((h ^ (h >> 29)) as usize) & mask;
        loop {
            if self.heads[i] == EMPTY {
                return (i, false);
            }
            if self.keys[i] == k {
                return (i, true);
            }
            i = (i + 1) & mask;
        }
    }

    fn insert(&mut self, p: &[f64; 3], id: u32) {
        if self.inv == 0.0 {
            return;
        }
        if 2 * (self.used + 1) > self.heads.len() {
            self.grow();
        }
        let k = self.cell(p);
        let (i, found) = self.slot(k);
        if !found {
            self.keys[i] = k;
            self.used += 1;
        }
        self.next.push(self.heads[i]);
        self.ids.push(id);
        self.heads[i] = (self.ids.len() - 1) as u32;
    }

    fn grow(&mut self) {
        let old_keys = std::mem::take(&mut self.keys);
        let old_heads = std::mem::take(&mut self.heads);
        let cap = old_heads.len() * 2;
        self.keys = vec![[0; 3]; cap];
        self.heads = vec![EMPTY; cap];
        for (k, h) in old_keys.into_iter().zip(old_heads) {
            if h != EMPTY {
                let (i, _) = self.slot(k);
                self.keys[i] = k;
                self.heads[i] = h;
            }
        }
    }

    /// Whether some centre is strictly within `R` of `p` (the point's own
    /// cell first, where one most often is).
    fn any_within(&self, p: &[f64; 3], centres: &[[f64; 3]]) -> bool {
        if self.inv == 0.0 {
            return false;
        }
        let c = self.cell(p);
        let near = |k: [i64; 3]| {
            let (i, found) = self.slot(k);
            if !found {
                return false;
            }
            let mut e = self.heads[i];
            while e != EMPTY {
                let q = centres[self.ids[e as usize] as usize];
                let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                if d2 < self.r2 {
                    return true;
                }
                e = self.next[e as usize];
            }
            false
        };
        if near(c) {
            return true;
        }
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if (dx, dy, dz) != (0, 0, 0) && near([c[0] + dx, c[1] + dy, c[2] + dz]) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// The nearest centre strictly within `R` of `p`, ties to the lower id.
    fn nearest(&self, p: &[f64; 3], centres: &[[f64; 3]]) -> Option<u32> {
        if self.inv == 0.0 {
            return None;
        }
        let c = self.cell(p);
        let mut best: Option<(f64, u32)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let (i, found) = self.slot([c[0] + dx, c[1] + dy, c[2] + dz]);
                    if !found {
                        continue;
                    }
                    let mut e = self.heads[i];
                    while e != EMPTY {
                        let id = self.ids[e as usize];
                        let q = centres[id as usize];
                        let d2 =
                            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                        if d2 < self.r2 {
                            let better = match best {
                                None => true,
                                Some((bd, bid)) => d2 < bd || (d2 == bd && id < bid),
                            };
                            if better {
                                best = Some((d2, id));
                            }
                        }
                        e = self.next[e as usize];
                    }
                }
            }
        }
        best.map(|b| b.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The definition, by brute force.
    fn brute(points: &[[f64; 3]], r: f64) -> Vec<u32> {
        let mut centres: Vec<[f64; 3]> = Vec::new();
        let mut out = Vec::new();
        for p in points {
            let mut best: Option<(f64, u32)> = None;
            for (i, q) in centres.iter().enumerate() {
                let d2 = (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>();
                if d2 < r * r && best.is_none_or(|b| d2 < b.0) {
                    best = Some((d2, i as u32));
                }
            }
            out.push(match best {
                Some(b) => b.1,
                None => {
                    centres.push(*p);
                    (centres.len() - 1) as u32
                }
            });
        }
        out
    }

    fn grid_points() -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        for i in 0..20 {
            for j in 0..15 {
                for k in 0..10 {
                    v.push([i as f64 * 0.1, j as f64 * 0.1, k as f64 * 0.2]);
                }
            }
        }
        v
    }

    #[test]
    fn grid_matches_brute_force() {
        let pts = grid_points();
        for r in [0.05, 0.1, 0.15, 0.2, 0.33, 0.7] {
            let c = cluster(&pts, &[], r);
            assert_eq!(c.region_of, brute(&pts, r), "r = {r}");
        }
    }

    #[test]
    fn averages_all_fields() {
        let pts = vec![[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [5.0, 0.0, 0.0]];
        let a = [1.0f32, 3.0, 7.0];
        let b = [10.0f32, 20.0, 30.0];
        let c = cluster(&pts, &[&a, &b], 1.0);
        assert_eq!(c.len(), 2);
        assert_eq!(c.fields[0], vec![2.0, 7.0]);
        assert_eq!(c.fields[1], vec![15.0, 30.0]);
        assert!((c.positions[0][0] - 0.05).abs() < 1e-15);
    }

    #[test]
    fn search_reaches_target_within_one_percent() {
        // Scattered points (the counts of grid points jump, see below).
        let mut s = 99u64;
        let mut f = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<[f64; 3]> = (0..3000)
            .map(|_| [2.0 * f(), 1.5 * f(), 2.0 * f()])
            .collect();
        for frac in [0.75, 0.5, 0.25, 0.1] {
            let target = (pts.len() as f64 * frac).round() as usize;
            let (r, s) = find_radius(&pts, target, 3.0);
            assert_eq!(count_regions(&pts, r), s.reached);
            assert!(s.within_tolerance, "{frac}: {s:?}");
            assert!(s.reached.abs_diff(target) as f64 <= 0.01 * target as f64);
        }
    }

    #[test]
    fn counting_agrees_with_clustering() {
        // The count stops at the first centre in range, the clustering
        // looks for the nearest: the same regions either way.
        let pts = grid_points();
        for r in [0.05, 0.1, 0.12, 0.2, 0.33, 0.7, 3.0] {
            assert_eq!(
                count_regions(&pts, r),
                cluster(&pts, &[], r).len(),
                "r = {r}"
            );
        }
    }

    #[test]
    fn a_joint_search_finds_what_each_search_finds_alone() {
        let mut s = 7u64;
        let mut f = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pts: Vec<[f64; 3]> = (0..2000).map(|_| [f(), 2.0 * f(), f()]).collect();
        pts.extend(grid_points());
        let n = pts.len();
        // Targets that share their first radii, one met at radius 0 and a
        // repeated one.
        let targets = [n * 3 / 4, n / 2, n / 4, n / 10, n, n / 2];
        let mut rounds = 0;
        let joint = find_radii(&pts, &targets, 3.5, &mut |_, _| rounds += 1);
        assert_eq!(joint.len(), targets.len());
        let mut alone_iterations = 0;
        for (&t, (r, s)) in targets.iter().zip(&joint) {
            let (ra, sa) = find_radius(&pts, t, 3.5);
            assert_eq!((r.to_bits(), s), (ra.to_bits(), &sa), "target {t}");
            assert_eq!(count_regions(&pts, *r), s.reached);
            alone_iterations += sa.iterations;
        }
        assert!(rounds < alone_iterations, "{rounds} rounds");
    }

    #[test]
    fn regular_grid_reports_closest_count() {
        // On an exactly regular grid the count jumps (every point's axis
        // neighbours join at once): the search returns the closest count it
        // saw and says it is outside the tolerance.
        let pts = grid_points();
        let target = pts.len() * 3 / 4;
        let (r, s) = find_radius(&pts, target, 3.0);
        assert_eq!(count_regions(&pts, r), s.reached);
        assert!(s.within_tolerance == (s.reached.abs_diff(target) <= target / 100));
    }
}
