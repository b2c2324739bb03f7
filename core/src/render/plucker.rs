//! The one geometric predicate of the walk: which side of a directed edge a
//! ray's line passes, exact and with a consistent tie-break.
//!
//! A frame vertex is `(X, Y, W)` in camera coordinates with `W = Z`
//! (perspective) or `W = 1` (orthographic), and a pixel's ray is the line
//! through the homogeneous point `p = (x, y, 1)`. The Plücker product of the
//! ray with the directed edge `A -> B` is then `side = p . (A x B)`; its sign
//! says on which side of the edge the line passes.
//!
//! ## Why the walk always makes progress
//! 1. *Consistency.* An edge's side is computed from the same stored frame
//!    coordinates by every face and cell that shares it, and the evaluation
//!    is exactly antisymmetric (see [`side`]), so all of them see the same
//!    answer for the same ray.
//! 2. *Exactness.* A fast f64 evaluation is trusted only when it exceeds a
//!    per-frame forward error bound; otherwise the sign comes from Shewchuk's
//!    adaptive exact `orient3d` on the same f64 inputs.
//! 3. *Symbolic perturbation.* An exact zero (the ray through a vertex, along
//!    an edge, or in a face's plane: the common case for axis-aligned views of
//!    structured grids) is broken by perturbing the ray to
//!    `p + (e, e^2, e^3)` for an infinitesimal `e`: the sign is then the sign of
//!    the first non-zero of `(A x B).x`, `(A x B).y`, `(A x B).z`, each again
//!    exact. Only an edge lying on a line through the eye (`A x B = 0`) stays
//!    at zero, and every face containing such an edge projects to a segment,
//!    which the perturbed ray cannot pass through.
//!
//! Together these make every decision of a ray the decision of one real line
//! in general position through the frame's (rounded) geometry. A line in
//! general position that passes through one face of a tetrahedron (flat ones
//! included) passes through exactly one other, so the exit face always exists
//! and is unique; each step crosses a face into the cell on its other side,
//! exactly as the perturbed line does, and cannot skip a cell, count one
//! twice, or stall at a vertex or edge.

/// A vertex in frame coordinates, with its scalar.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FVert {
    /// Camera X.
    pub x: f64,
    /// Camera Y.
    pub y: f64,
    /// Camera Z (depth along the view direction).
    pub z: f64,
    /// Scalar.
    pub s: f64,
}

/// A projection, as a type, so the walk is monomorphised per projection.
pub trait Proj: Copy + Send + Sync + 'static {
    /// Whether rays share the eye as origin.
    const PERSPECTIVE: bool;
    /// The homogeneous coordinate of a vertex at depth `z`.
    fn w(z: f64) -> f64;
}

/// Perspective projection: `W = Z`.
#[derive(Clone, Copy, Debug)]
pub struct Persp;
impl Proj for Persp {
    const PERSPECTIVE: bool = true;
    #[inline(always)]
    fn w(z: f64) -> f64 {
        z
    }
}

/// Orthographic projection: `W = 1`.
#[derive(Clone, Copy, Debug)]
pub struct Ortho;
impl Proj for Ortho {
    const PERSPECTIVE: bool = false;
    #[inline(always)]
    fn w(_: f64) -> f64 {
        1.0
    }
}

/// One pixel's ray: its image-plane point and the factor from camera depth
/// to distance along the ray.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Image-plane x.
    pub x: f64,
    /// Image-plane y.
    pub y: f64,
    /// `t = Z * t_scale`: `|(x, y, 1)|` for perspective, 1 for orthographic.
    pub t_scale: f64,
}

/// A directed side: the Plücker product when the fast evaluation is trusted;
/// otherwise `+-f64::MIN_POSITIVE`, carrying the exact, perturbed sign with
/// a weight too small to matter; and `0.0` only for an edge on a line
/// through the eye. So the walk's tests are plain `> 0.0` and `< 0.0`, and a
/// face whose three sides were all too close to call gets equal weights:
/// its centroid, which is within rounding of the true crossing.
pub type Side = f64;

#[inline(always)]
fn sgn(v: f64) -> i8 {
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

/// Exact, perturbed sign of `p . (A x B)`, `A = (ax, ay, aw)`.
#[cold]
#[inline(never)]
pub fn exact_sign(x: f64, y: f64, a: [f64; 3], b: [f64; 3]) -> i8 {
    let c = |v: [f64; 3]| robust::Coord3D {
        x: v[0],
        y: v[1],
        z: v[2],
    };
    let d = robust::orient3d(c([x, y, 1.0]), c(a), c(b), c([0.0; 3]));
    if d != 0.0 {
        return sgn(d);
    }
    let c2 = |u: f64, v: f64| robust::Coord { x: u, y: v };
    let o = c2(0.0, 0.0);
    // (A x B).x, then .y, then .z.
    let t = robust::orient2d(c2(a[1], a[2]), c2(b[1], b[2]), o);
    if t != 0.0 {
        return sgn(t);
    }
    let t = robust::orient2d(c2(a[2], a[0]), c2(b[2], b[0]), o);
    if t != 0.0 {
        return sgn(t);
    }
    sgn(robust::orient2d(c2(a[0], a[1]), c2(b[0], b[1]), o))
}

/// Side of the directed edge `A -> B` for `ray`.
#[inline(always)]
fn canonical<P: Proj>(ray: &Ray, a: &FVert, b: &FVert, tol: f64) -> Side {
    let (aw, bw) = (P::w(a.z), P::w(b.z));
    let cx = a.y * bw - aw * b.y;
    let cy = aw * b.x - a.x * bw;
    let cz = a.x * b.y - a.y * b.x;
    let v = ray.x * cx + ray.y * cy + cz;
    if v.abs() > tol {
        v
    } else {
        f64::MIN_POSITIVE * exact_sign(ray.x, ray.y, [a.x, a.y, aw], [b.x, b.y, bw]) as f64
    }
}

/// Directed side of edge `ia -> ib`, consistent for every face that has it.
///
/// No canonical reordering is needed: every step of the evaluation is exactly
/// antisymmetric in IEEE arithmetic (products commute, `fl(p - q) = -fl(q - p)`,
/// and rounding to nearest is symmetric), the error test is symmetric, and
/// the exact and perturbed signs are antisymmetric by construction. So
/// `side(b, a)` is bit for bit `side(a, b).neg()`, which a unit test checks.
/// The ids are kept in the signature for the debug check of that identity.
#[inline(always)]
pub fn side<P: Proj>(ray: &Ray, _ia: u32, a: &FVert, _ib: u32, b: &FVert, tol: f64) -> Side {
    let s = canonical::<P>(ray, a, b, tol);
    debug_assert_eq!(s, -canonical::<P>(ray, b, a, tol));
    s
}

/// A forward error bound for the fast side evaluation: coordinates bounded by
/// `m` in magnitude (including `W`), image-plane points by `xy`.
pub fn tolerance(m: f64, xy: f64) -> f64 {
    // |side| <= (|x| + |y| + 1) * 2 m^2; the evaluation's rounding error is a
    // small multiple of u = 2^-53 times that. 16 u leaves a wide margin.
    16.0 * f64::EPSILON * 0.5 * (2.0 * xy + 1.0) * 2.0 * m * m
}

/// The crossing of a ray with a face `(p, q, r)` whose directed sides
/// `s(p,q)`, `s(q,r)`, `s(r,p)` are all positive: camera depth `Z` and scalar.
///
/// The weights are the Plücker barycentrics: each vertex is weighted by the
/// side of the edge opposite it.
#[inline(always)]
pub fn hit(p: &FVert, q: &FVert, r: &FVert, spq: f64, sqr: f64, srp: f64) -> (f64, f64) {
    hit_sum(p, q, r, spq, sqr, srp, sqr + srp + spq)
}

/// [`hit`] with the sum of the three sides given (in any order), for a
/// caller that has it already.
#[inline(always)]
pub fn hit_sum(
    p: &FVert,
    q: &FVert,
    r: &FVert,
    spq: f64,
    sqr: f64,
    srp: f64,
    sum: f64,
) -> (f64, f64) {
    let (wp, wq, wr) = (sqr, srp, spq);
    // Sides of a crossed face are all positive (see [`Side`]), so the sum is.
    debug_assert!(sum > 0.0);
    let inv = 1.0 / sum;
    (
        (wp * p.z + wq * q.z + wr * r.z) * inv,
        (wp * p.s + wq * q.s + wr * r.s) * inv,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fv(x: f64, y: f64, z: f64) -> FVert {
        FVert { x, y, z, s: 0.0 }
    }

    /// Uniform in `[-r, r)` from a 64-bit LCG.
    fn uniform(seed: &mut u64, r: f64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 * r - r
    }

    #[test]
    fn exact_sign_matches_determinant_off_degenerate() {
        let mut seed = 12345u64;
        let mut rnd = || uniform(&mut seed, 1.0);
        for _ in 0..2000 {
            let (x, y) = (rnd(), rnd());
            let a = [rnd(), rnd(), rnd() + 2.0];
            let b = [rnd(), rnd(), rnd() + 2.0];
            let cx = a[1] * b[2] - a[2] * b[1];
            let cy = a[2] * b[0] - a[0] * b[2];
            let cz = a[0] * b[1] - a[1] * b[0];
            let v = x * cx + y * cy + cz;
            if v.abs() > 1e-9 {
                assert_eq!(exact_sign(x, y, a, b), sgn(v));
            }
        }
    }

    #[test]
    fn ties_break_consistently_and_antisymmetrically() {
        // Orthographic ray exactly through vertex A and along no edge.
        let ray = Ray {
            x: 0.0,
            y: 0.0,
            t_scale: 1.0,
        };
        let a = fv(0.0, 0.0, 1.0);
        let b = fv(1.0, 0.0, 1.0);
        let c = fv(0.0, 1.0, 2.0);
        let tol = tolerance(2.0, 1.0);
        for (i, j, p, q) in [(0, 1, &a, &b), (1, 2, &b, &c), (2, 0, &c, &a)] {
            let s1 = side::<Ortho>(&ray, i, p, j, q, tol);
            let s2 = side::<Ortho>(&ray, j, q, i, p, tol);
            assert_eq!(s1, -s2);
            assert_ne!(s1, 0.0);
        }
        // An edge along the view direction (orthographic): both ends project
        // to the same point, so it is the only kind of zero.
        let d = fv(0.0, 0.0, 5.0);
        assert_eq!(side::<Ortho>(&ray, 0, &a, 3, &d, tol), 0.0);
    }

    #[test]
    fn evaluation_is_bitwise_antisymmetric() {
        let mut seed = 99u64;
        let mut rnd = || uniform(&mut seed, 2.0);
        for _ in 0..20_000 {
            let ray = Ray {
                x: rnd(),
                y: rnd(),
                t_scale: 1.0,
            };
            let a = fv(rnd(), rnd(), rnd());
            let b = fv(rnd(), rnd(), rnd());
            for tol in [0.0, 1e-3] {
                let ab = canonical::<Persp>(&ray, &a, &b, tol);
                let ba = canonical::<Persp>(&ray, &b, &a, tol);
                // Bitwise (0 and -0 only for an edge through the eye).
                assert!(ab == -ba && (ab == 0.0 || ab.to_bits() == (-ba).to_bits()));
                let ab = canonical::<Ortho>(&ray, &a, &b, tol);
                let ba = canonical::<Ortho>(&ray, &b, &a, tol);
                assert!(ab == -ba && (ab == 0.0 || ab.to_bits() == (-ba).to_bits()));
            }
        }
    }

    #[test]
    fn hit_interpolates_barycentrically() {
        let p = FVert {
            x: 0.0,
            y: 0.0,
            z: 1.0,
            s: 0.0,
        };
        let q = FVert {
            x: 1.0,
            y: 0.0,
            z: 2.0,
            s: 1.0,
        };
        let r = FVert {
            x: 0.0,
            y: 1.0,
            z: 3.0,
            s: 2.0,
        };
        let ray = Ray {
            x: 0.25,
            y: 0.25,
            t_scale: 1.0,
        };
        let tol = tolerance(4.0, 1.0);
        let spq = side::<Ortho>(&ray, 0, &p, 1, &q, tol);
        let sqr = side::<Ortho>(&ray, 1, &q, 2, &r, tol);
        let srp = side::<Ortho>(&ray, 2, &r, 0, &p, tol);
        assert!(spq.signum() == sqr.signum() && sqr.signum() == srp.signum());
        let (z, s) = if spq > 0.0 {
            hit(&p, &q, &r, spq, sqr, srp)
        } else {
            hit(&p, &r, &q, -srp, -sqr, -spq)
        };
        // Barycentrics (0.5, 0.25, 0.25).
        assert!((z - (0.5 + 0.5 + 0.75)).abs() < 1e-12);
        assert!((s - 0.75).abs() < 1e-12);
    }
}
