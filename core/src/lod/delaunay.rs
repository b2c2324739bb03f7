//! Incremental 3D Delaunay tetrahedralization (Bowyer–Watson) with exact
//! predicates and symbolic perturbation.
//!
//! ## Design record
//! - **Exact predicates.** Every geometric decision is a sign of Shewchuk's
//!   adaptive `orient3d` or `insphere` from the `robust` crate, evaluated on
//!   the `f64` images of the input coordinates. No epsilon appears anywhere.
//! - **Co-spherical points (grids).** `insphere == 0` is resolved by the
//!   classic symbolic perturbation of the lifting map: point `i` is lifted to
//!   `|p_i|² + ε^(N-i)` (a larger id gets a larger lift). The determinant is
//!   linear in the lift column, so the perturbed sign is the sign of the
//!   first non-zero cofactor taken in decreasing id order: if that id is the
//!   query point it is *outside*; if it is a tetrahedron vertex `v`, the sign
//!   is `orient3d` of the tetrahedron with `v` replaced by the query point.
//!   The perturbed point set is in general position for spheres, so its
//!   Delaunay triangulation is unique, the conflict region of a new point is
//!   a topological ball strictly star-shaped from it, and no flat tetrahedron
//!   can be created from co-spherical or coplanar grid points. (This is the
//!   scheme of Devillers and Teillaud's "Perturbations and vertex removal in
//!   a 3D Delaunay triangulation"; the code is written from the algebra.)
//! - **The outside is an infinite vertex**, not a big super-tetrahedron: a
//!   finite super-tetrahedron leaves a non-convex region after its removal,
//!   and the result must be exactly the convex hull. An infinite cell
//!   `(a, b, c, ∞)` stands on hull facet `abc`; it is in conflict with `p`
//!   when `p` is strictly beyond the facet's plane, and, when `p` is on that
//!   plane, exactly when the finite cell across the facet is (the plane cuts
//!   every circumsphere through `abc` in the facet's circumcircle, so this is
//!   the 2D Delaunay rule on the hull, perturbed the same way).
//! - **Orientation convention.** A finite cell `[a, b, c, d]` has
//!   `orient(a, b, c, d) > 0` (the mesh's convention, [`crate::orient`]).
//!   An infinite cell is stored so that replacing `∞` by any point strictly
//!   outside its facet gives a positive cell. Neighbour `i` is across the face
//!   opposite vertex `i`; so a new cell made by replacing vertex `i` of a
//!   cavity cell by the new point keeps the convention by construction.
//! - **Insertion order** is a BRIO (biased randomized insertion order: rounds
//!   of geometrically growing size, each sorted along a Morton curve), so the
//!   walk from the last created cell is short and the randomness keeps the
//!   expected cavity sizes constant. The seed is fixed: the output is
//!   deterministic.
//! - **Point location** is a visibility walk from the last created cell,
//!   with the order in which faces are tried rotated by a cheap generator
//!   (the stochastic walk, which terminates on Delaunay/regular
//!   triangulations); it stops on entering an infinite cell. A step limit
//!   falls back to a scan, which is never expected to run.
//! - **Duplicates** are found at location time (the located cell has the
//!   point as a vertex), skipped, and mapped to the existing vertex.
//! - **Storage** is two flat `[u32; 4]` arrays (vertices, neighbours) with a
//!   free list; cavity and boundary buffers are reused between insertions.
//!   The new cells around the new point are linked to each other through a
//!   small hash table of the cavity boundary's edges (each edge met twice),
//!   reused too: sorting the edge list instead cost more than the
//!   in-sphere tests.

use std::fmt;

/// The id of the infinite vertex in cell arrays.
pub const INFINITE: u32 = u32::MAX;
const NONE: u32 = u32::MAX;

/// Why a tetrahedralization could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DelaunayError {
    /// Fewer than four distinct points.
    #[error("need at least four distinct points, got {0}")]
    TooFew(usize),
    /// All points lie in one plane.
    #[error("all {0} points are coplanar")]
    Coplanar(usize),
    /// A coordinate is NaN or infinite.
    #[error("point {0} has a non-finite coordinate")]
    NonFinite(usize),
    /// More points than `u32` ids can name.
    #[error("too many points: {0}")]
    TooLarge(usize),
}

/// Exact orientation: `6 x` signed volume, positive when `d` is on the side
/// `(b - a) x (c - a)` points to (the sign of [`crate::orient`]).
#[inline]
pub fn orient(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    -robust::orient3d(co(a), co(b), co(c), co(d))
}

/// Exact in-sphere test for a positively oriented `[a, b, c, d]` (see
/// [`orient`]): positive when `e` is strictly inside the circumsphere,
/// negative outside, zero on it.
#[inline]
pub fn insphere(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3], e: [f64; 3]) -> f64 {
    // robust's insphere wants its own positive orientation, the opposite of
    // ours; the swap of the sign restores "positive inside".
    -robust::insphere(co(a), co(b), co(c), co(d), co(e))
}

#[inline]
fn co(p: [f64; 3]) -> robust::Coord3D<f64> {
    robust::Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// A Delaunay tetrahedralization of a point set, with its convex hull.
pub struct Delaunay {
    pts: Vec<[f64; 3]>,
    map: Vec<u32>,
    tv: Vec<[u32; 4]>,
    tn: Vec<[u32; 4]>,
    alive: Vec<bool>,
    free: Vec<u32>,
    mark: Vec<u32>,
    epoch: u32,
    last: u32,
    rng: u64,
    duplicates: usize,
    // Scratch, reused per insertion.
    cavity: Vec<u32>,
    stack: Vec<u32>,
    boundary: Vec<(u32, u8, u32)>,
    edges: EdgeTable,
}

impl fmt::Debug for Delaunay {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Delaunay")
            .field("points", &self.pts.len())
            .field("duplicates", &self.duplicates)
            .finish()
    }
}

impl Delaunay {
    /// Tetrahedralize `points`. Vertex ids in the result are indices into
    /// `points`; a duplicate maps to the first copy inserted
    /// ([`Delaunay::vertex_of`]).
    pub fn new(points: &[[f64; 3]]) -> Result<Delaunay, DelaunayError> {
        let n = points.len();
        if n >= (u32::MAX - 1) as usize {
            return Err(DelaunayError::TooLarge(n));
        }
        if let Some(i) = points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(DelaunayError::NonFinite(i));
        }
        let mut d = Delaunay {
            pts: points.to_vec(),
            map: (0..n as u32).collect(),
            tv: Vec::with_capacity(7 * n + 16),
            tn: Vec::with_capacity(7 * n + 16),
            alive: Vec::with_capacity(7 * n + 16),
            free: Vec::new(),
            mark: Vec::with_capacity(7 * n + 16),
            epoch: 0,
            last: 0,
            rng: 0x9E37_79B9_7F4A_7C15,
            duplicates: 0,
            cavity: Vec::new(),
            stack: Vec::new(),
            boundary: Vec::new(),
            edges: EdgeTable::default(),
        };
        let order = brio_order(points);
        let first = d.initial(&order)?;
        for &v in &order {
            if first.contains(&v) {
                continue;
            }
            d.insert(v);
        }
        Ok(d)
    }

    /// Number of input points.
    pub fn point_count(&self) -> usize {
        self.pts.len()
    }

    /// Input points skipped as exact duplicates of an earlier one.
    pub fn duplicates(&self) -> usize {
        self.duplicates
    }

    /// The vertex input point `i` is represented by (itself unless it is a
    /// duplicate).
    pub fn vertex_of(&self, i: usize) -> u32 {
        self.map[i]
    }

    /// The finite tetrahedra, positively oriented (see [`orient`]).
    pub fn tets(&self) -> impl Iterator<Item = [u32; 4]> + '_ {
        self.tv
            .iter()
            .zip(&self.alive)
            .filter(|(t, &a)| a && !t.contains(&INFINITE))
            .map(|(t, _)| *t)
    }

    /// The convex hull's triangles, ordered so that `(v1 - v0) x (v2 - v0)`
    /// points outward.
    pub fn hull_faces(&self) -> Vec<[u32; 3]> {
        let mut out = Vec::new();
        for (t, &a) in self.tv.iter().zip(&self.alive) {
            if !a {
                continue;
            }
            if let Some(k) = t.iter().position(|&v| v == INFINITE) {
                let f = crate::mesh::LOCAL_FACES[k];
                // LOCAL_FACES points away from the infinite vertex, i.e. into
                // the hull: reverse it.
                out.push([t[f[0]], t[f[2]], t[f[1]]]);
            }
        }
        out
    }

    /// Per input point: is it a vertex of a hull triangle? Points in the
    /// relative interior of a (coplanar) hull facet or on a hull edge are
    /// vertices of the hull triangulation too, so this is "on the hull".
    /// Duplicates report their representative's answer.
    pub fn on_hull(&self) -> Vec<bool> {
        let mut on = vec![false; self.pts.len()];
        for f in self.hull_faces() {
            for v in f {
                on[v as usize] = true;
            }
        }
        for i in 0..on.len() {
            on[i] = on[self.map[i] as usize];
        }
        on
    }

    /// Check the structure by its definitions: every finite cell positively
    /// oriented, neighbours mutual, every interior face locally Delaunay by
    /// the unperturbed exact `insphere` (`<= 0`), and every distinct point
    /// used. Returns a description of the first violation.
    pub fn check(&self) -> Result<(), String> {
        let mut used = vec![false; self.pts.len()];
        for (t, (v, n)) in self.tv.iter().zip(&self.tn).enumerate() {
            if !self.alive[t] {
                continue;
            }
            for (k, &m) in n.iter().enumerate() {
                if m == NONE || !self.alive[m as usize] {
                    return Err(format!("cell {t} has a dead or missing neighbour {k}"));
                }
                let back = self.tn[m as usize]
                    .iter()
                    .filter(|&&x| x == t as u32)
                    .count();
                if back != 1 {
                    return Err(format!("cell {t}: neighbour {m} does not point back once"));
                }
            }
            if v.contains(&INFINITE) {
                continue;
            }
            for &x in v {
                used[x as usize] = true;
            }
            let p = v.map(|x| self.pts[x as usize]);
            if orient(p[0], p[1], p[2], p[3]) <= 0.0 {
                return Err(format!("cell {t} {v:?} is not positively oriented"));
            }
            for &m in n {
                let w = self.tv[m as usize];
                if w.contains(&INFINITE) {
                    continue;
                }
                for &x in &w {
                    if !v.contains(&x)
                        && insphere(p[0], p[1], p[2], p[3], self.pts[x as usize]) > 0.0
                    {
                        return Err(format!(
                            "cell {t} {v:?}: vertex {x} of neighbour {m} is inside its circumsphere"
                        ));
                    }
                }
            }
        }
        for (i, &u) in used.iter().enumerate() {
            if self.map[i] as usize == i && !u {
                return Err(format!("point {i} is in no cell"));
            }
        }
        Ok(())
    }

    // ------------------------------------------------------------ building

    fn initial(&mut self, order: &[u32]) -> Result<[u32; 4], DelaunayError> {
        let n = order.len();
        let p = |i: u32| self.pts[i as usize];
        let a = *order.first().ok_or(DelaunayError::TooFew(0))?;
        let b = order
            .iter()
            .copied()
            .find(|&i| p(i) != p(a))
            .ok_or(DelaunayError::TooFew(1))?;
        let c = order
            .iter()
            .copied()
            .find(|&i| !collinear(p(a), p(b), p(i)))
            .ok_or(DelaunayError::Coplanar(n))?;
        let d = order
            .iter()
            .copied()
            .find(|&i| orient(p(a), p(b), p(c), p(i)) != 0.0)
            .ok_or(DelaunayError::Coplanar(n))?;
        let (c, d) = if orient(p(a), p(b), p(c), p(d)) > 0.0 {
            (c, d)
        } else {
            (d, c)
        };
        let t0 = [a, b, c, d];
        let root = self.alloc(t0);
        let mut inf = [0u32; 4];
        for (k, slot) in inf.iter_mut().enumerate() {
            let mut t = t0;
            t[k] = INFINITE;
            // Replacing `∞` by a point beyond face k gives a negative cell;
            // swap two finite vertices to make it positive.
            let (i, j) = match k {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            t.swap(i, j);
            *slot = self.alloc(t);
        }
        self.tn[root as usize] = inf;
        // Infinite cells: neighbour across the facet is the root; the others
        // are found by matching shared faces.
        let cells = [root, inf[0], inf[1], inf[2], inf[3]];
        for &x in &cells[1..] {
            for k in 0..4 {
                let fx = face_key(self.tv[x as usize], k);
                for &y in &cells {
                    if y == x {
                        continue;
                    }
                    let vy = self.tv[y as usize];
                    if (0..4).any(|ky| face_key(vy, ky) == fx) {
                        self.tn[x as usize][k] = y;
                    }
                }
            }
        }
        self.last = root;
        Ok(t0)
    }

    fn alloc(&mut self, v: [u32; 4]) -> u32 {
        if let Some(t) = self.free.pop() {
            let i = t as usize;
            self.tv[i] = v;
            self.tn[i] = [NONE; 4];
            self.alive[i] = true;
            t
        } else {
            self.tv.push(v);
            self.tn.push([NONE; 4]);
            self.alive.push(true);
            self.mark.push(0);
            (self.tv.len() - 1) as u32
        }
    }

    #[inline]
    fn next_rand(&mut self) -> u64 {
        // xorshift64*
        let mut x = self.rng;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.rng = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// `orient` of cell `t` with its vertex in slot `k` replaced by `p`.
    #[inline]
    fn orient_sub(&self, t: u32, k: usize, p: [f64; 3]) -> f64 {
        let v = self.tv[t as usize];
        let mut q = [[0.0; 3]; 4];
        for j in 0..4 {
            q[j] = if j == k { p } else { self.pts[v[j] as usize] };
        }
        orient(q[0], q[1], q[2], q[3])
    }

    /// Locate `p`: a finite cell whose closure holds it, or an infinite cell
    /// whose facet it is strictly beyond.
    fn locate(&mut self, p: [f64; 3]) -> u32 {
        let mut t = self.last;
        if !self.alive[t as usize] || self.tv[t as usize].contains(&INFINITE) {
            t = self.any_finite();
        }
        let limit = 4 * self.tv.len() + 64;
        let mut steps = 0usize;
        'walk: loop {
            steps += 1;
            if steps > limit {
                return self.scan(p);
            }
            let r = (self.next_rand() >> 62) as usize;
            for j in 0..4 {
                let k = (j + r) & 3;
                if self.orient_sub(t, k, p) < 0.0 {
                    t = self.tn[t as usize][k];
                    if self.tv[t as usize].contains(&INFINITE) {
                        return t;
                    }
                    continue 'walk;
                }
            }
            return t;
        }
    }

    fn any_finite(&self) -> u32 {
        self.tv
            .iter()
            .zip(&self.alive)
            .position(|(v, &a)| a && !v.contains(&INFINITE))
            .map_or(0, |i| i as u32)
    }

    /// Fallback location by scanning every cell (never expected).
    fn scan(&self, p: [f64; 3]) -> u32 {
        for (t, (v, &a)) in self.tv.iter().zip(&self.alive).enumerate() {
            if !a {
                continue;
            }
            if let Some(k) = v.iter().position(|&x| x == INFINITE) {
                if self.orient_sub(t as u32, k, p) > 0.0 {
                    return t as u32;
                }
            } else if (0..4).all(|k| self.orient_sub(t as u32, k, p) >= 0.0) {
                return t as u32;
            }
        }
        self.last
    }

    /// Perturbed conflict test of cell `t` with point `pi`.
    fn conflict(&self, t: u32, pi: u32) -> bool {
        let v = self.tv[t as usize];
        let p = self.pts[pi as usize];
        if let Some(k) = v.iter().position(|&x| x == INFINITE) {
            let o = self.orient_sub(t, k, p);
            if o != 0.0 {
                return o > 0.0;
            }
            return self.conflict(self.tn[t as usize][k], pi);
        }
        let q = v.map(|x| self.pts[x as usize]);
        let s = insphere(q[0], q[1], q[2], q[3], p);
        if s != 0.0 {
            return s > 0.0;
        }
        // Symbolic perturbation: decreasing id order.
        let mut ids = [v[0], v[1], v[2], v[3], pi];
        ids.sort_unstable_by(|a, b| b.cmp(a));
        for id in ids {
            if id == pi {
                return false;
            }
            let k = v.iter().position(|&x| x == id).unwrap_or(0);
            let o = self.orient_sub(t, k, p);
            if o != 0.0 {
                return o > 0.0;
            }
        }
        false
    }

    fn insert(&mut self, pi: u32) {
        let p = self.pts[pi as usize];
        let start = self.locate(p);
        let sv = self.tv[start as usize];
        if let Some(&dup) = sv
            .iter()
            .find(|&&x| x != INFINITE && self.pts[x as usize] == p)
        {
            self.map[pi as usize] = dup;
            self.duplicates += 1;
            return;
        }
        debug_assert!(self.conflict(start, pi), "located cell not in conflict");
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.mark.iter_mut().for_each(|m| *m = u32::MAX);
            self.epoch = 1;
        }
        let ep = self.epoch;
        let mut cavity = std::mem::take(&mut self.cavity);
        let mut stack = std::mem::take(&mut self.stack);
        let mut boundary = std::mem::take(&mut self.boundary);
        let mut edges = std::mem::take(&mut self.edges);
        cavity.clear();
        stack.clear();
        boundary.clear();
        // Marks: ep = in cavity, ep ^ 0x8000_0000 = tested, not in conflict.
        let outside = ep ^ 0x8000_0000;
        self.mark[start as usize] = ep;
        stack.push(start);
        while let Some(t) = stack.pop() {
            cavity.push(t);
            for k in 0..4 {
                let m = self.tn[t as usize][k];
                let mk = self.mark[m as usize];
                if mk == ep {
                    continue;
                }
                if mk != outside && self.conflict(m, pi) {
                    self.mark[m as usize] = ep;
                    stack.push(m);
                } else {
                    self.mark[m as usize] = outside;
                    boundary.push((t, k as u8, m));
                }
            }
        }
        // New cells: one per boundary face; each of its three faces through
        // `pi` is shared with the new cell of the boundary face across the
        // edge, three edges per boundary face, each met twice.
        edges.reset(3 * boundary.len());
        let mut first_finite = NONE;
        for &(t, k, m) in &boundary {
            let mut v = self.tv[t as usize];
            v[k as usize] = pi;
            let nt = self.alloc(v);
            if first_finite == NONE && !v.contains(&INFINITE) {
                first_finite = nt;
            }
            #[cfg(debug_assertions)]
            if !v.contains(&INFINITE) {
                let q = v.map(|x| self.pts[x as usize]);
                debug_assert!(
                    orient(q[0], q[1], q[2], q[3]) > 0.0,
                    "flat or inverted cell"
                );
            }
            self.tn[nt as usize][k as usize] = m;
            if let Some(s) = self.tn[m as usize].iter().position(|&x| x == t) {
                self.tn[m as usize][s] = nt;
            }
            for j in 0..4u8 {
                if j == k {
                    continue;
                }
                let mut e = [0u32; 2];
                let mut n = 0;
                for (s, &x) in v.iter().enumerate() {
                    if s != j as usize && s != k as usize {
                        e[n] = x;
                        n += 1;
                    }
                }
                let (lo, hi) = if e[0] < e[1] {
                    (e[0], e[1])
                } else {
                    (e[1], e[0])
                };
                if let Some((other, oj)) = edges.pair(((lo as u64) << 32) | hi as u64, nt, j) {
                    self.tn[nt as usize][j as usize] = other;
                    self.tn[other as usize][oj as usize] = nt;
                }
            }
        }
        debug_assert_eq!(edges.open, 0, "cavity boundary is not closed");
        for &t in &cavity {
            self.alive[t as usize] = false;
            self.free.push(t);
        }
        if first_finite != NONE {
            self.last = first_finite;
        }
        self.cavity = cavity;
        self.stack = stack;
        self.boundary = boundary;
        self.edges = edges;
    }
}

/// The edges of a cavity's boundary, met once per new cell on either side:
/// an open-addressing table keyed by the edge's two vertex ids (lower
/// first), which pairs the two faces through an edge in one probe each. It
/// replaced a sort of the edge list, the insertion's largest cost; the links
/// it makes are the same, since each edge is met exactly twice.
#[derive(Default)]
struct EdgeTable {
    keys: Vec<u64>,
    cells: Vec<(u32, u8)>,
    mask: usize,
    /// Edges met once so far.
    open: usize,
}

impl EdgeTable {
    const EMPTY: u64 = u64::MAX;

    /// Empty the table for up to `edges` edges, at most half full.
    fn reset(&mut self, edges: usize) {
        let size = (2 * edges).next_power_of_two().max(16);
        if self.keys.len() < size {
            self.keys.resize(size, Self::EMPTY);
            self.cells.resize(size, (0, 0));
        }
        self.keys[..size].fill(Self::EMPTY);
        self.mask = size - 1;
        self.open = 0;
    }

    /// Meet edge `key` at face `j` of cell `t`: the cell and face met
    /// before, or `None` (and the edge is kept) on its first meeting.
    #[inline]
    fn pair(&mut self, key: u64, t: u32, j: u8) -> Option<(u32, u8)> {
        let mut i = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize & self.mask;
        loop {
            let k = self.keys[i];
            if k == key {
                // Met twice: no third meeting comes, the slot stays as it is
                // (so later probes pass over it).
                self.open -= 1;
                return Some(self.cells[i]);
            }
            if k == Self::EMPTY {
                self.keys[i] = key;
                self.cells[i] = (t, j);
                self.open += 1;
                return None;
            }
            i = (i + 1) & self.mask;
        }
    }
}

fn face_key(v: [u32; 4], k: usize) -> [u32; 3] {
    let f = crate::mesh::LOCAL_FACES[k];
    let mut key = [v[f[0]], v[f[1]], v[f[2]]];
    key.sort_unstable();
    key
}

fn collinear(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> bool {
    let o = |i: usize, j: usize| {
        robust::orient2d(
            robust::Coord { x: a[i], y: a[j] },
            robust::Coord { x: b[i], y: b[j] },
            robust::Coord { x: c[i], y: c[j] },
        )
    };
    o(0, 1) == 0.0 && o(1, 2) == 0.0 && o(2, 0) == 0.0
}

/// A biased randomized insertion order: each point goes to round
/// `r = min(trailing_zeros(random), R)` (round `R` is the first, with about
/// `n / 2^R` points), and each round is sorted along a Morton curve.
fn brio_order(points: &[[f64; 3]]) -> Vec<u32> {
    let key = morton_keys(points);
    let rounds = ((points.len().max(2) as f64).log2() / 3.0).ceil().max(1.0) as u32;
    let mut rng = 0x2545_F491_4F6C_DD1Du64;
    let mut keys: Vec<(u32, u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            // Round 0 is inserted first and is the smallest; with three
            // trailing zero bits per round each round is ~8x the previous.
            let tz = (rng.trailing_zeros() / 3).min(rounds);
            let round = rounds - tz;
            (round, key(p), i as u32)
        })
        .collect();
    keys.sort_unstable();
    keys.into_iter().map(|k| k.2).collect()
}

fn spread(mut x: u64) -> u64 {
    x &= 0x1f_ffff;
    x = (x | x << 32) & 0x1f_0000_0000_ffff;
    x = (x | x << 16) & 0x1f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

fn morton(c: [u64; 3]) -> u64 {
    spread(c[0]) | spread(c[1]) << 1 | spread(c[2]) << 2
}

/// The Morton key of a point on a 21-bit grid over `points`' bounding box.
fn morton_keys(points: &[[f64; 3]]) -> impl Fn(&[f64; 3]) -> u64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let scale: [f64; 3] = std::array::from_fn(|a| {
        let e = hi[a] - lo[a];
        if e > 0.0 {
            ((1u64 << 21) - 1) as f64 / e
        } else {
            0.0
        }
    });
    move |p| morton(std::array::from_fn(|a| ((p[a] - lo[a]) * scale[a]) as u64))
}

/// Sort cells along a Morton curve of their centroids (ties by vertex ids).
/// In parallel: the keys are distinct (ties broken by index), so the order
/// is the one a sequential sort gives.
pub fn sort_spatially(points: &[[f64; 3]], cells: &mut [[u32; 4]]) {
    use rayon::prelude::*;
    let cent: Vec<[f64; 3]> = cells
        .par_iter()
        .map(|t| {
            std::array::from_fn(|a| t.iter().map(|&v| points[v as usize][a]).sum::<f64>() * 0.25)
        })
        .collect();
    let key = morton_keys(&cent);
    let mut keys: Vec<(u64, u32)> = cent
        .par_iter()
        .enumerate()
        .map(|(i, p)| (key(p), i as u32))
        .collect();
    drop(cent);
    keys.par_sort_unstable();
    let sorted: Vec<[u32; 4]> = keys.par_iter().map(|&(_, i)| cells[i as usize]).collect();
    cells.copy_from_slice(&sorted);
}

/// Volume of the convex hull from its facets: the sum of the cones from the
/// first hull vertex (independent of the cells).
pub fn hull_volume(points: &[[f64; 3]], faces: &[[u32; 3]]) -> f64 {
    let Some(o) = faces.first().map(|f| points[f[0] as usize]) else {
        return 0.0;
    };
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    faces
        .iter()
        .map(|f| {
            let a = sub(points[f[0] as usize], o);
            let b = sub(points[f[1] as usize], o);
            let c = sub(points[f[2] as usize], o);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}

/// Sum of the finite cells' volumes.
pub fn cells_volume(points: &[[f64; 3]], cells: impl Iterator<Item = [u32; 4]>) -> f64 {
    cells
        .map(|t| {
            let p = t.map(|x| points[x as usize]);
            let a = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
            let b = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
            let c = [p[3][0] - p[0][0], p[3][1] - p[0][1], p[3][2] - p[0][2]];
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rng(u64);
    impl Rng {
        fn f(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn check_all(pts: &[[f64; 3]], hull_vol: Option<f64>) -> Delaunay {
        let d = Delaunay::new(pts).unwrap();
        d.check().unwrap();
        let hv = hull_volume(pts, &d.hull_faces());
        let cv = cells_volume(pts, d.tets());
        assert!(
            (hv - cv).abs() <= 1e-9 * hv.abs().max(1.0),
            "hull {hv} cells {cv}"
        );
        if let Some(v) = hull_vol {
            assert!((cv - v).abs() <= 1e-9 * v, "cells {cv} expected {v}");
        }
        // Hull faces point away from the centroid of the points.
        let n = pts.len() as f64;
        let c: [f64; 3] = std::array::from_fn(|a| pts.iter().map(|p| p[a]).sum::<f64>() / n);
        for f in d.hull_faces() {
            let q = f.map(|v| pts[v as usize]);
            assert!(orient(q[0], q[1], q[2], c) < 0.0);
        }
        d
    }

    #[test]
    fn predicate_signs() {
        let o = [0.0; 3];
        let x = [1.0, 0.0, 0.0];
        let y = [0.0, 1.0, 0.0];
        let z = [0.0, 0.0, 1.0];
        assert!(orient(o, x, y, z) > 0.0);
        assert!(insphere(o, x, y, z, [0.1, 0.1, 0.1]) > 0.0);
        assert!(insphere(o, x, y, z, [2.0, 2.0, 2.0]) < 0.0);
        assert_eq!(insphere(o, x, y, z, [1.0, 1.0, 1.0]), 0.0);
    }

    #[test]
    fn random_points() {
        let mut r = Rng(12345);
        let pts: Vec<[f64; 3]> = (0..3000).map(|_| [r.f(), r.f(), r.f()]).collect();
        check_all(&pts, None);
    }

    #[test]
    fn grid_points_cospherical_and_coplanar() {
        let mut pts = Vec::new();
        for i in 0..9 {
            for j in 0..7 {
                for k in 0..6 {
                    pts.push([i as f64, j as f64 * 0.5, k as f64 * 2.0]);
                }
            }
        }
        check_all(&pts, Some(8.0 * 3.0 * 10.0));
    }

    #[test]
    fn duplicates_map_to_first() {
        let mut pts = Vec::new();
        for i in 0..4 {
            for j in 0..4 {
                for k in 0..4 {
                    pts.push([i as f64, j as f64, k as f64]);
                }
            }
        }
        let n = pts.len();
        pts.extend_from_within(0..n);
        let d = check_all(&pts, Some(27.0));
        assert_eq!(d.duplicates(), n);
        for i in 0..n {
            let a = d.vertex_of(i);
            let b = d.vertex_of(i + n);
            assert_eq!(a, b);
        }
        assert!(d
            .tets()
            .all(|t| t.iter().all(|&v| d.vertex_of(v as usize) == v)));
    }

    #[test]
    fn cospherical_points() {
        // Points exactly on the unit sphere (coordinates with exact squares).
        let mut pts = Vec::new();
        for &(a, b, c) in &[
            (1.0, 0.0, 0.0),
            (0.6, 0.8, 0.0),
            (0.0, 0.6, 0.8),
            (0.8, 0.0, 0.6),
        ] {
            for s in 0..8 {
                let sx = if s & 1 == 0 { 1.0 } else { -1.0 };
                let sy = if s & 2 == 0 { 1.0 } else { -1.0 };
                let sz = if s & 4 == 0 { 1.0 } else { -1.0 };
                for p in [[a, b, c], [b, c, a], [c, a, b]] {
                    pts.push([sx * p[0], sy * p[1], sz * p[2]]);
                }
            }
        }
        let d = check_all(&pts, None);
        assert!(d.duplicates() > 0);
        // Every point is on the hull.
        let on = d.on_hull();
        assert!(on.iter().all(|&b| b));
    }

    #[test]
    fn coplanar_input_is_an_error() {
        let pts = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        assert!(matches!(
            Delaunay::new(&pts),
            Err(DelaunayError::Coplanar(_))
        ));
        assert!(matches!(
            Delaunay::new(&pts[..1]),
            Err(DelaunayError::TooFew(_))
        ));
    }

    #[test]
    fn on_hull_of_cube_grid() {
        let mut pts = Vec::new();
        for i in 0..5 {
            for j in 0..5 {
                for k in 0..5 {
                    pts.push([i as f64, j as f64, k as f64]);
                }
            }
        }
        let d = check_all(&pts, Some(64.0));
        let on = d.on_hull();
        for (p, &o) in pts.iter().zip(&on) {
            let b = p.iter().any(|&c| c == 0.0 || c == 4.0);
            assert_eq!(o, b, "{p:?}");
        }
    }
}
