//! The one geometric predicate of the walk: which side of a directed edge a
//! ray's line passes, exact and with a consistent tie-break.
//!
//! A frame vertex is `(X, Y, W)` in camera coordinates with `W = Z`
//! (perspective) or `W = 1` (orthographic), and a pixel's ray is the line
//! through the homogeneous point `p = (x, y, 1)`. The Plücker product of the
//! ray with the directed edge `A -> B` is then `side = p . (A x B) =
//! det[p; A; B]`; its sign says on which side of the edge the line passes.
//!
//! ## Why the hot loop looks like this: the ray-centric form
//! Subtracting `W_A p` from `A` and `W_B p` from `B` leaves the determinant
//! unchanged and zeroes their third column, so
//! `side = a_u b_v - a_v b_u` with `(a_u, a_v) = (X_A - W_A x, Y_A - W_A y)`:
//! each vertex's offset from the ray ([`Rel`], two products and two
//! differences, computed once per vertex per ray, [`rel`]), and each side a
//! 2D cross product of two offsets (two products, one difference), where
//! the full 3D form took eight products. A walk step brings one new vertex
//! and three sides, so it costs one `rel` and three 2D crosses.
//!
//! ## Why the walk always makes progress
//! 1. *Consistency.* An edge's side is computed from the same stored frame
//!    coordinates (and so the same offsets: [`rel`] is a fixed function of
//!    the vertex and the ray) by every face and cell that shares it, and the
//!    evaluation is exactly antisymmetric (see [`side`]), so all of them see
//!    the same answer for the same ray.
//! 2. *Exactness.* The fast f64 value is trusted only when it exceeds a
//!    per-frame forward error bound ([`tolerance`], derived for this form);
//!    otherwise the sign comes from Shewchuk's adaptive exact `orient3d` on
//!    the stored f64 frame coordinates themselves, not on the offsets. So
//!    every sign the walk sees is the exact sign of `det[p; A; B]` for the
//!    stored coordinates, whichever way it was found, and the filter only
//!    decides how cheaply.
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
//!
//! A side decided by the perturbation alone (the unperturbed ray meets the
//! edge's line, [`through_edge`]) is told apart from one that was merely too
//! close for the filter; both say the ray passes the edge's line within
//! rounding ([`near_edge`]), which the walk uses to give a step between two
//! faces crossed at (within rounding of) the same point of their shared
//! edge its length, zero.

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

/// What a face crossing takes from a vertex: its depth and scalar.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Zs {
    /// Camera Z.
    pub z: f64,
    /// Scalar.
    pub s: f64,
}

impl FVert {
    /// The vertex's depth and scalar.
    #[inline(always)]
    pub fn zs(&self) -> Zs {
        Zs {
            z: self.z,
            s: self.s,
        }
    }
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
/// otherwise a tiny value carrying the exact, perturbed sign with a weight
/// too small to matter (`+-TIE` when the unperturbed product is an exact
/// zero, `+-CLOSE` when it is not zero but too close for the filter); and
/// `0.0` only for an edge on a line through the eye. So the walk's tests are
/// plain `> 0.0` and `< 0.0`, and a face whose three sides were all too close
/// to call gets (near) equal weights: its centroid, which is within rounding
/// of the true crossing.
pub type Side = f64;

/// The magnitude of a side whose unperturbed product is an exact zero: the
/// ray's line meets the edge's line.
const TIE: f64 = f64::MIN_POSITIVE;
/// The magnitude of a side the filter could not decide and the exact
/// product decided, not zero.
const CLOSE: f64 = 2.0 * f64::MIN_POSITIVE;

/// Whether side `s` was decided by the symbolic perturbation alone: the
/// unperturbed ray's line meets the edge's line (or lies along it).
#[inline(always)]
pub fn through_edge(s: Side) -> bool {
    s.abs() <= TIE
}

/// Whether side `s` was too close for the filter: the ray's line meets
/// the edge's line or passes it within the rounding of the frame's
/// coordinates ([`through_edge`], or an exact product that is not zero but
/// below the error bound).
#[inline(always)]
pub fn near_edge(s: Side) -> bool {
    s.abs() <= CLOSE
}

/// A vertex's offset from one ray, `(X - W x, Y - W y)`: the ray-centric
/// coordinates the fast side evaluation works on.
pub type Rel = [f64; 2];

/// The offset of vertex `a` from `ray` (see the module doc).
#[inline(always)]
pub fn rel<P: Proj>(ray: &Ray, a: &FVert) -> Rel {
    let w = P::w(a.z);
    [a.x - w * ray.x, a.y - w * ray.y]
}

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

/// The exact sign of `p . (A x B)`, `A = (ax, ay, aw)`, and whether it
/// came from the perturbation (the unperturbed product is zero).
fn exact(x: f64, y: f64, a: [f64; 3], b: [f64; 3]) -> (i8, bool) {
    let c = |v: [f64; 3]| robust::Coord3D {
        x: v[0],
        y: v[1],
        z: v[2],
    };
    let d = robust::orient3d(c([x, y, 1.0]), c(a), c(b), c([0.0; 3]));
    if d != 0.0 {
        return (sgn(d), false);
    }
    let c2 = |u: f64, v: f64| robust::Coord { x: u, y: v };
    let o = c2(0.0, 0.0);
    // (A x B).x, then .y, then .z.
    let t = robust::orient2d(c2(a[1], a[2]), c2(b[1], b[2]), o);
    if t != 0.0 {
        return (sgn(t), true);
    }
    let t = robust::orient2d(c2(a[2], a[0]), c2(b[2], b[0]), o);
    if t != 0.0 {
        return (sgn(t), true);
    }
    (
        sgn(robust::orient2d(c2(a[0], a[1]), c2(b[0], b[1]), o)),
        true,
    )
}

/// Exact, perturbed sign of `p . (A x B)`, `A = (ax, ay, aw)`.
pub fn exact_sign(x: f64, y: f64, a: [f64; 3], b: [f64; 3]) -> i8 {
    exact(x, y, a, b).0
}

/// The side for a product the filter could not decide: `+-TIE` or
/// `+-CLOSE` (see [`Side`]).
///
/// Its arguments are scalars, passed in registers: a vertex passed by
/// reference must have an address, so the walk's new vertex, loaded into
/// registers, would be stored to the stack and read back on every step
/// (a store-to-load hop on the step's critical path) for a call that
/// almost never happens.
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn exact_side(x: f64, y: f64, ax: f64, ay: f64, aw: f64, bx: f64, by: f64, bw: f64) -> Side {
    let (sign, tie) = exact(x, y, [ax, ay, aw], [bx, by, bw]);
    sign as f64 * if tie { TIE } else { CLOSE }
}

/// Directed side of edge `a -> b` (offsets `ra`, `rb` from [`rel`]),
/// consistent for every face that has it.
///
/// No canonical reordering is needed: every step of the evaluation is exactly
/// antisymmetric in IEEE arithmetic (products commute, `fl(p - q) = -fl(q - p)`,
/// and rounding to nearest is symmetric), the error test is symmetric, and
/// the exact and perturbed signs are antisymmetric by construction. So
/// `side(b, a)` is bit for bit `-side(a, b)`, which a unit test checks.
#[inline(always)]
pub fn side<P: Proj>(ray: &Ray, a: &FVert, ra: Rel, b: &FVert, rb: Rel, tol: f64) -> Side {
    match fast_side(ra, rb, tol) {
        Some(v) => v,
        None => exact_side_of::<P>(ray, a, b),
    }
}

/// The fast product of [`side`], when the error bound `tol` trusts it:
/// the one filter every side goes through.
#[inline(always)]
pub fn fast_side(ra: Rel, rb: Rel, tol: f64) -> Option<Side> {
    let v = ra[0] * rb[1] - ra[1] * rb[0];
    (v.abs() > tol).then_some(v)
}

/// The exact, perturbed side of [`side`], for a product [`fast_side`]
/// could not decide.
#[inline(always)]
pub fn exact_side_of<P: Proj>(ray: &Ray, a: &FVert, b: &FVert) -> Side {
    exact_side(ray.x, ray.y, a.x, a.y, P::w(a.z), b.x, b.y, P::w(b.z))
}

/// A forward error bound for the fast side evaluation: camera coordinates
/// bounded by `m` in magnitude (including `W`), image-plane points by `xy`.
pub fn tolerance(m: f64, xy: f64) -> f64 {
    // With u = 2^-53 and M = m (1 + xy), the bound on an offset: each
    // offset is off by at most u (|W x| + |offset|) <= 2 u M, so each
    // product by at most 5.1 u M^2 (two propagated errors and its own
    // rounding) and the difference by 12.3 u M^2 with its own rounding.
    // 32 u M^2 (`16 f64::EPSILON M^2`) leaves a wide margin.
    let big = m * (1.0 + xy);
    16.0 * f64::EPSILON * big * big
}

/// The crossing of a ray with a face `(p, q, r)` whose directed sides
/// `s(p,q)`, `s(q,r)`, `s(r,p)` are all positive: camera depth `Z` and scalar.
///
/// The weights are the Plücker barycentrics: each vertex is weighted by the
/// side of the edge opposite it.
#[inline(always)]
pub fn hit(p: &FVert, q: &FVert, r: &FVert, spq: f64, sqr: f64, srp: f64) -> (f64, f64) {
    hit_sum(p.zs(), q.zs(), r.zs(), spq, sqr, srp, sqr + srp + spq)
}

/// [`hit`] with the sum of the three sides given (in any order), for a
/// caller that has it already.
#[inline(always)]
pub fn hit_sum(p: Zs, q: Zs, r: Zs, spq: f64, sqr: f64, srp: f64, sum: f64) -> (f64, f64) {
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

    /// The side of `a -> b` through the offsets, as the walk takes it.
    fn sd<P: Proj>(ray: &Ray, a: &FVert, b: &FVert, tol: f64) -> Side {
        side::<P>(ray, a, rel::<P>(ray, a), b, rel::<P>(ray, b), tol)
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
        for (p, q) in [(&a, &b), (&b, &c), (&c, &a)] {
            let s1 = sd::<Ortho>(&ray, p, q, tol);
            let s2 = sd::<Ortho>(&ray, q, p, tol);
            assert_eq!(s1, -s2);
            assert_ne!(s1, 0.0);
        }
        // Edges through A are met by the ray: decided by the tie-break.
        assert!(through_edge(sd::<Ortho>(&ray, &a, &b, tol)));
        assert!(!through_edge(sd::<Ortho>(&ray, &b, &c, tol)));
        // An edge along the view direction (orthographic): both ends project
        // to the same point, so it is the only kind of zero.
        let d = fv(0.0, 0.0, 5.0);
        assert_eq!(sd::<Ortho>(&ray, &a, &d, tol), 0.0);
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
                let ab = sd::<Persp>(&ray, &a, &b, tol);
                let ba = sd::<Persp>(&ray, &b, &a, tol);
                // Bitwise (0 and -0 only for an edge through the eye).
                assert!(ab == -ba && (ab == 0.0 || ab.to_bits() == (-ba).to_bits()));
                let ab = sd::<Ortho>(&ray, &a, &b, tol);
                let ba = sd::<Ortho>(&ray, &b, &a, tol);
                assert!(ab == -ba && (ab == 0.0 || ab.to_bits() == (-ba).to_bits()));
            }
        }
    }

    /// The exact, perturbed sign of `det[p; A; B]` for integer inputs, in
    /// integer arithmetic: an independent truth for the filter.
    fn int_sign(p: [i64; 2], a: [i64; 3], b: [i64; 3]) -> (i64, bool) {
        let c = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        let d = p[0] * c[0] + p[1] * c[1] + c[2];
        if d != 0 {
            return (d.signum(), false);
        }
        (c.iter().find(|&&x| x != 0).map_or(0, |x| x.signum()), true)
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: 4000,
            ..Default::default()
        })]

        /// On a small integer lattice (rays through vertices, along edges
        /// and in face planes are common there), scaled by a power of two so
        /// every input is exact, the filtered side has the exact perturbed
        /// sign, says whether the unperturbed product was zero, and is
        /// bitwise antisymmetric; for both projections.
        #[test]
        fn filtered_side_has_the_exact_perturbed_sign(
            p in proptest::array::uniform2(-6i64..=6),
            a in proptest::array::uniform3(-6i64..=6),
            b in proptest::array::uniform3(-6i64..=6),
            shift in -40i32..40,
        ) {
            let k = 2f64.powi(shift);
            let ray = Ray { x: p[0] as f64, y: p[1] as f64, t_scale: 1.0 };
            let f = |v: [i64; 3]| fv(v[0] as f64 * k, v[1] as f64 * k, v[2] as f64 * k);
            let (fa, fb) = (f(a), f(b));
            let m = 7.0 * k.max(1.0);
            let tol = tolerance(m, 6.0);
            // Perspective: W = Z, so the integer W is the z coordinate; the
            // scale k multiplies the determinant by k^2 only.
            let s = sd::<Persp>(&ray, &fa, &fb, tol);
            let (want, tie) = int_sign(p, a, b);
            proptest::prop_assert_eq!(sgn(s) as i64, want);
            proptest::prop_assert_eq!(through_edge(s), tie);
            let back = sd::<Persp>(&ray, &fb, &fa, tol);
            // Bitwise (0 and -0 only for an edge through the eye).
            proptest::prop_assert!(s == -back && (s == 0.0 || s.to_bits() == (-back).to_bits()));
            // Orthographic: W = 1 for both ends.
            let s = sd::<Ortho>(&ray, &fa, &fb, tol);
            let unit = |v: [i64; 3]| [v[0], v[1], 1];
            let scaled = |v: [i64; 3]| fv(v[0] as f64, v[1] as f64, v[2] as f64);
            let s_unscaled = sd::<Ortho>(&ray, &scaled(a), &scaled(b), tolerance(7.0, 6.0));
            let (want, tie) = int_sign(p, unit(a), unit(b));
            proptest::prop_assert_eq!(sgn(s_unscaled) as i64, want);
            proptest::prop_assert_eq!(through_edge(s_unscaled), tie);
            let back = sd::<Ortho>(&ray, &fb, &fa, tol);
            proptest::prop_assert!(s == -back && (s == 0.0 || s.to_bits() == (-back).to_bits()));
        }

        /// Off the lattice, the filtered sign is `orient3d`'s wherever that
        /// is not zero.
        #[test]
        fn filtered_side_agrees_with_orient3d(
            p in proptest::array::uniform2(-2.0f64..2.0),
            a in proptest::array::uniform3(-3.0f64..3.0),
            b in proptest::array::uniform3(-3.0f64..3.0),
            near in 0u8..3,
        ) {
            let ray = Ray { x: p[0], y: p[1], t_scale: 1.0 };
            let mut fa = fv(a[0], a[1], a[2]);
            let fb = fv(b[0], b[1], b[2]);
            // Put A (nearly) on the ray's line so the filter is exercised.
            if near > 0 {
                fa.x = ray.x * fa.z + if near == 1 { 0.0 } else { 1e-15 };
                fa.y = ray.y * fa.z;
            }
            let s = sd::<Persp>(&ray, &fa, &fb, tolerance(3.0, 2.0));
            let want = exact_sign(ray.x, ray.y, [fa.x, fa.y, fa.z], [fb.x, fb.y, fb.z]);
            proptest::prop_assert_eq!(sgn(s), want);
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
        let spq = sd::<Ortho>(&ray, &p, &q, tol);
        let sqr = sd::<Ortho>(&ray, &q, &r, tol);
        let srp = sd::<Ortho>(&ray, &r, &p, tol);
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
