//! The brute-force f64 reference of the image model.
//!
//! For one world ray `o + t d` (`|d| = 1`, `t >= 0`) it clips the ray against
//! **every** tetrahedron's four face planes (Cyrus–Beck: each plane bounds
//! `t` from below where the ray enters its inner half-space and from above
//! where it leaves), keeps the `t >= 0` part, interpolates the scalar at both
//! ends barycentrically (ratios of signed volumes), sorts the segments by
//! entry and integrates the emission–absorption integral by quadrature: each
//! segment is cut where the scalar crosses a transfer-function breakpoint,
//! each piece into steps of optical depth at most 0.2, and each step takes a
//! 5-point Gauss–Legendre rule of `c(s(t)) tau(s(t)) exp(-L(t))` with the
//! transfer function evaluated at every node and `L` integrated exactly
//! (tau is linear on a piece). That is accurate to about 1e-9, far inside the
//! image model's 2e-3, and shares no code or formula with the renderer's
//! series evaluation or its Plücker walk.
//!
//! A tetrahedron's axis-aligned box is tested first only to skip work; every
//! tetrahedron is still considered for every ray.

use crate::vec::{orient6, V3};
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::Mesh;

/// One tetrahedron's piece of a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seg {
    /// Entry parameter (world distance from the origin, `>= 0`).
    pub t0: f64,
    /// Exit parameter.
    pub t1: f64,
    /// Scalar at entry.
    pub s0: f64,
    /// Scalar at exit.
    pub s1: f64,
    /// Which tetrahedron.
    pub tet: u32,
}

impl Seg {
    /// Length.
    pub fn len(&self) -> f64 {
        self.t1 - self.t0
    }

    /// Whether the segment has zero length.
    pub fn is_empty(&self) -> bool {
        self.t1 <= self.t0
    }
}

/// The image model's transfer function, evaluated from its points alone.
#[derive(Clone, Debug)]
pub struct RefTf {
    /// `[s, r, g, b, tau]`, `s` strictly increasing, `tau` per world unit.
    pub points: Vec<[f64; 5]>,
}

impl RefTf {
    /// From `[s, r, g, b, tau]` points.
    pub fn new(points: &[[f64; 5]]) -> RefTf {
        assert!(!points.is_empty());
        assert!(points.windows(2).all(|w| w[0][0] < w[1][0]));
        RefTf {
            points: points.to_vec(),
        }
    }

    /// The same points as a renderer transfer function (its stored data is
    /// the input both sides share).
    pub fn from_core(tf: &TransferFunction) -> RefTf {
        let points: Vec<[f64; 5]> = (0..tf.s.len())
            .map(|k| [tf.s[k], tf.rgb[k][0], tf.rgb[k][1], tf.rgb[k][2], tf.tau[k]])
            .collect();
        RefTf::new(&points)
    }

    /// Colour and extinction at `s`: linear between points, the end values
    /// held outside.
    pub fn eval(&self, s: f64) -> ([f64; 3], f64) {
        let p = &self.points;
        let first = p[0];
        let last = p[p.len() - 1];
        let pick = |q: [f64; 5]| ([q[1], q[2], q[3]], q[4]);
        if s <= first[0] {
            return pick(first);
        }
        if s >= last[0] {
            return pick(last);
        }
        for w in p.windows(2) {
            let (a, b) = (w[0], w[1]);
            if s >= a[0] && s <= b[0] {
                let u = (s - a[0]) / (b[0] - a[0]);
                let l = |k: usize| a[k] + (b[k] - a[k]) * u;
                return ([l(1), l(2), l(3)], l(4));
            }
        }
        unreachable!("s = {s} not bracketed")
    }

    /// Breakpoint scalars.
    pub fn breaks(&self) -> impl Iterator<Item = f64> + '_ {
        self.points.iter().map(|p| p[0])
    }
}

/// The optical model to integrate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RefOptics {
    /// The image model's emission and absorption: `(C, A)`.
    EmissionAbsorption,
    /// `C = 0`, `A = 1 - exp(-L)`.
    Absorption,
    /// `C = int c tau dt`, `A = 0`.
    Emission,
    /// The colour of the largest scalar met; `A = 1` where the ray meets the
    /// mesh.
    MaxIntensity,
}

/// What the reference finds along one ray.
#[derive(Clone, Debug)]
pub struct RayRef {
    /// Segments of positive length, sorted by entry.
    pub segs: Vec<Seg>,
    /// Sum of segment lengths.
    pub thickness: f64,
    /// Shortest segment of positive length (infinity when none).
    pub min_len: f64,
    /// Segments overlap by more than rounding: the ray passes through a fold
    /// (inverted cells), where the integral is not defined.
    pub overlap: bool,
}

impl RayRef {
    /// Segments longer than `tiny`.
    pub fn crossings(&self, tiny: f64) -> usize {
        self.segs.iter().filter(|s| s.len() > tiny).count()
    }
}

/// A mesh in f64 for the reference: positions and the active scalar.
#[derive(Clone, Debug)]
pub struct RefMesh {
    /// Positions.
    pub pos: Vec<V3>,
    /// Tetrahedra.
    pub tets: Vec<[u32; 4]>,
    /// Scalar per vertex.
    pub scalar: Vec<f64>,
    /// Per tetrahedron, its bounding box.
    boxes: Vec<[V3; 2]>,
    /// Bounding box of the mesh.
    pub lo: V3,
    /// Bounding box of the mesh.
    pub hi: V3,
}

impl RefMesh {
    /// From a mesh's positions, tetrahedra and active scalar.
    pub fn from_mesh(m: &Mesh) -> RefMesh {
        let pos: Vec<V3> = m
            .positions()
            .iter()
            .map(|p| V3::from_f32(p.x, p.y, p.z))
            .collect();
        let tets: Vec<[u32; 4]> = m.tets().iter().map(|t| t.map(|v| v.0)).collect();
        let scalar: Vec<f64> = m
            .scalars()
            .expect("the mesh has an active field")
            .iter()
            .map(|&s| s as f64)
            .collect();
        RefMesh::new(pos, tets, scalar)
    }

    /// From raw arrays.
    pub fn new(pos: Vec<V3>, tets: Vec<[u32; 4]>, scalar: Vec<f64>) -> RefMesh {
        let boxes = tets
            .iter()
            .map(|t| {
                let p = t.map(|v| pos[v as usize]);
                [
                    p[0].min(p[1]).min(p[2]).min(p[3]),
                    p[0].max(p[1]).max(p[2]).max(p[3]),
                ]
            })
            .collect();
        let mut lo = V3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for p in &pos {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        RefMesh {
            pos,
            tets,
            scalar,
            boxes,
            lo,
            hi,
        }
    }

    /// Bounding-box diagonal.
    pub fn diag(&self) -> f64 {
        (self.hi - self.lo).len()
    }

    /// Clip the ray against tetrahedron `t`: the `t >= 0` part, or `None`.
    pub fn clip(&self, t: usize, o: V3, d: V3) -> Option<Seg> {
        let v = self.tets[t];
        let p = v.map(|i| self.pos[i as usize]);
        let vol = orient6(p[0], p[1], p[2], p[3]);
        if vol == 0.0 {
            return None;
        }
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        for k in 0..4 {
            let q = [p[(k + 1) % 4], p[(k + 2) % 4], p[(k + 3) % 4]];
            let mut n = (q[1] - q[0]).cross(q[2] - q[0]);
            // Outward: the opposite vertex on the negative side.
            if n.dot(p[k] - q[0]) > 0.0 {
                n = -n;
            }
            let num = n.dot(o - q[0]);
            let den = n.dot(d);
            if den == 0.0 {
                if num > 0.0 {
                    return None;
                }
                continue;
            }
            let th = -num / den;
            if den > 0.0 {
                hi = hi.min(th);
            } else {
                lo = lo.max(th);
            }
        }
        if hi <= lo || hi.is_nan() || lo.is_nan() {
            return None;
        }
        let s_at = |tt: f64| {
            let x = o + tt * d;
            let l0 = orient6(x, p[1], p[2], p[3]) / vol;
            let l1 = orient6(p[0], x, p[2], p[3]) / vol;
            let l2 = orient6(p[0], p[1], x, p[3]) / vol;
            let l3 = orient6(p[0], p[1], p[2], x) / vol;
            let s = v.map(|i| self.scalar[i as usize]);
            l0 * s[0] + l1 * s[1] + l2 * s[2] + l3 * s[3]
        };
        Some(Seg {
            t0: lo,
            t1: hi,
            s0: s_at(lo),
            s1: s_at(hi),
            tet: t as u32,
        })
    }

    /// Whether the ray can meet box `b` at some `t >= 0`.
    fn box_hit(b: &[V3; 2], o: V3, d: V3, slack: f64) -> bool {
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        for k in 0..3 {
            let (bl, bh) = (b[0][k] - slack, b[1][k] + slack);
            if d[k] == 0.0 {
                if o[k] < bl || o[k] > bh {
                    return false;
                }
                continue;
            }
            let (a, c) = ((bl - o[k]) / d[k], (bh - o[k]) / d[k]);
            let (a, c) = if a < c { (a, c) } else { (c, a) };
            lo = lo.max(a);
            hi = hi.min(c);
            if hi < lo {
                return false;
            }
        }
        true
    }

    /// All segments of the ray, sorted by entry.
    pub fn trace(&self, o: V3, d: V3) -> RayRef {
        let slack = 1e-9 * self.diag().max(1e-300);
        self.trace_among(self.candidates(o, d, slack).into_iter(), o, d)
    }

    /// The tetrahedra whose bounding box, grown by `slack`, the ray meets:
    /// every tetrahedron any ray within `slack` of this one can meet.
    pub fn candidates(&self, o: V3, d: V3, slack: f64) -> Vec<u32> {
        (0..self.tets.len() as u32)
            .filter(|&t| Self::box_hit(&self.boxes[t as usize], o, d, slack))
            .collect()
    }

    /// All segments of the ray through the tetrahedra `cands` (a superset
    /// of those it meets), sorted by entry.
    pub fn trace_among(&self, cands: impl Iterator<Item = u32>, o: V3, d: V3) -> RayRef {
        let mut segs: Vec<Seg> = cands.filter_map(|t| self.clip(t as usize, o, d)).collect();
        segs.sort_by(|a, b| a.t0.total_cmp(&b.t0).then(a.t1.total_cmp(&b.t1)));
        let tol = 1e-9 * self.diag();
        let overlap = segs.windows(2).any(|w| w[1].t0 < w[0].t1 - tol);
        let thickness = segs.iter().map(|s| s.len()).sum();
        let min_len = segs.iter().map(|s| s.len()).fold(f64::INFINITY, f64::min);
        RayRef {
            segs,
            thickness,
            min_len,
            overlap,
        }
    }
}

/// 5-point Gauss–Legendre nodes and weights on `[0, 1]`.
const GL5: [(f64, f64); 5] = [
    (0.046_910_077_030_668_004, 0.118_463_442_528_094_54),
    (0.230_765_344_947_158_45, 0.239_314_335_249_683_23),
    (0.5, 0.284_444_444_444_444_45),
    (0.769_234_655_052_841_6, 0.239_314_335_249_683_23),
    (0.953_089_922_969_332, 0.118_463_442_528_094_54),
];

/// Integrate `segs` (sorted, non-overlapping) with `tf`: `[C_r, C_g, C_b, A]`.
pub fn integrate(segs: &[Seg], tf: &RefTf, optics: RefOptics) -> [f64; 4] {
    if optics == RefOptics::MaxIntensity {
        let m = segs
            .iter()
            .map(|s| s.s0.max(s.s1))
            .fold(f64::NEG_INFINITY, f64::max);
        if m == f64::NEG_INFINITY {
            return [0.0; 4];
        }
        let c = tf.eval(m).0;
        return [c[0], c[1], c[2], 1.0];
    }
    let mut col = [0.0f64; 3];
    let mut depth = 0.0f64; // optical depth so far
    for sg in segs {
        let len = sg.len();
        if len <= 0.0 {
            continue;
        }
        // Cut where the scalar crosses a breakpoint, in ray order.
        let mut us: Vec<f64> = vec![0.0, 1.0];
        if sg.s1 != sg.s0 {
            for b in tf.breaks() {
                let u = (b - sg.s0) / (sg.s1 - sg.s0);
                if u > 0.0 && u < 1.0 {
                    us.push(u);
                }
            }
        }
        us.sort_by(f64::total_cmp);
        let s_of = |u: f64| sg.s0 + (sg.s1 - sg.s0) * u;
        for w in us.windows(2) {
            let (ua, ub) = (w[0], w[1]);
            let h = (ub - ua) * len;
            if h <= 0.0 {
                continue;
            }
            let tau_a = tf.eval(s_of(ua)).1;
            let tau_b = tf.eval(s_of(ub)).1;
            if optics == RefOptics::Absorption {
                depth += 0.5 * (tau_a + tau_b) * h;
                continue;
            }
            let n = ((tau_a.max(tau_b) * h / 0.2).ceil() as usize).clamp(1, 1_000_000);
            let hs = h / n as f64;
            let d0 = depth;
            // Optical depth from the piece's start to distance x (tau is
            // linear on the piece, so this is exact).
            let d_at = |x: f64| d0 + tau_a * x + (tau_b - tau_a) * x * x / (2.0 * h);
            for k in 0..n {
                for &(xg, wg) in &GL5 {
                    let x = (k as f64 + xg) * hs;
                    let (c, tau) = tf.eval(s_of(ua + (ub - ua) * x / h));
                    let att = if optics == RefOptics::Emission {
                        1.0
                    } else {
                        (-d_at(x)).exp()
                    };
                    for ch in 0..3 {
                        col[ch] += wg * hs * c[ch] * tau * att;
                    }
                }
            }
            depth = d_at(h);
        }
    }
    match optics {
        RefOptics::EmissionAbsorption => [col[0], col[1], col[2], 1.0 - (-depth).exp()],
        RefOptics::Absorption => [0.0, 0.0, 0.0, 1.0 - (-depth).exp()],
        RefOptics::Emission => [col[0], col[1], col[2], 0.0],
        RefOptics::MaxIntensity => unreachable!(),
    }
}

/// A segment list for a ray through a medium whose scalar is linear along
/// the ray, `s(t) = s_at0 + slope t`, and which occupies the `t` intervals
/// `ivals` (sorted, disjoint).
pub fn linear_segments(ivals: &[(f64, f64)], s_at0: f64, slope: f64) -> Vec<Seg> {
    ivals
        .iter()
        .map(|&(t0, t1)| Seg {
            t0,
            t1,
            s0: s_at0 + slope * t0,
            s1: s_at0 + slope * t1,
            tet: u32::MAX,
        })
        .collect()
}
