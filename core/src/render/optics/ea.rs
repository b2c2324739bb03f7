//! The emission-absorption integral of a segment, piece by piece: the
//! per-transfer-function-piece closed form, the piece coordinates, the
//! running sums of a run of segments in one piece, and the degree-3
//! polynomials of short pieces. [`super::EmissionAbsorption`] is this
//! module's [`EaAcc::segment`] behind the [`super::Optics`] trait; the
//! other optics need none of it.
//!
//! ## The emission-absorption integral of one linear piece
//! On a piece of length `l` where `tau` and `c` are linear (from `tau0, c0` to
//! `tau1, c1`), with `D(x)` the optical depth from the piece's start,
//! integration by parts gives exactly
//!
//! ```text
//! C = c0 - c1 T + (c1 - c0) J,   T = exp(-D(l)),   J = (1/l) int_0^l exp(-D(x)) dx
//! ```
//!
//! ## Why the hot path looks like this
//! A segment costs the walk's step plus this integral, so the integral is
//! kept to a few dozen instructions for the segments that matter: those
//! whose two ends lie in one transfer-function piece (at the automatic
//! transfer functions, 128², counted by callgrind: all but 0.7% of the
//! Blunt Fin's segments, 4.0% of Combustion's, 2.7% of SPX's and 33% of
//! Post's) and whose optical depth `d = l (tau0 + tau1) / 2` is at most
//! [`FAST_DEPTH`] `= 1/8` (all pieces on the Blunt Fin and Post; all but
//! 85 on Combustion and 99 on SPX).
//! - **Piece coordinates, not colours.** Inside piece `k` colour and
//!   extinction are linear in the piece's own coordinate `w`
//!   ([`PieceRec::coord`]): `c = c0 + dc w`. So a segment's colour is
//!   `g c0 + h dc` with two scalars `g = 1 - T` and
//!   `h = g wa + (J - T)(wb - wa)`, and no colour is evaluated at either end.
//! - **Runs.** The ray keeps `sum tr g` and `sum tr h` for the piece it is
//!   in ([`Run`]) and multiplies the three channels out only when it leaves
//!   the piece (or at [`Optics::finish`](super::Optics::finish)): a segment in one piece adds two
//!   scalars.
//! - **Short polynomials.** For `d <= 1/8`, `T` and `J` come from the
//!   Taylor polynomial of degree 3 of `exp(-x)`, integrated term by term
//!   and collected in `d` and `b = l (tau1 - tau0) / 2` ([`thin_weights`]).
//!   No `exp`, no `sqrt`, no division.
//! - **The end cache.** The walk hands one segment's exit scalar to the next
//!   bit for bit, so the start's piece, coordinate and extinction are those
//!   the previous segment stored ([`EaEnd`]); the exit is looked up in the
//!   start's piece first (two compares).
//! - **Empty space.** A segment in one piece with no extinction at either
//!   end has `d = 0` and costs one more compare; one whose ends lie in
//!   different pieces of one run of zero-extinction pieces
//!   ([`ClearRun`](crate::render::tf::ClearRun), built with the transfer function) is skipped
//!   by one compare of the two run numbers, with no piece loop. The image
//!   model's integrand is `c tau exp(-L)`, zero wherever `tau` is: nothing
//!   is dropped.
//!
//! ## The error bound of the short polynomials
//! With `x >= 0`, `|exp(-x) - (1 - x + x^2/2 - x^3/6)| <= x^4 / 24`. The
//! depth `D(u)` along the piece rises from 0 to `d` (`tau >= 0`), so the
//! polynomial's `T` and `J` are each off by at most `d^4 / 24`, and the
//! piece's colour `c0 - c1 T + (c1 - c0) J` (colours in `[0, 1]`) by at most
//! `d^4 / 12 <= d / 6144` per channel for `d <= 1/8`. Along a ray the error
//! of piece `i` is seen through the transmittance `T_i` before it, and
//! `sum T_i d_i <= (1/8) / (1 - exp(-1/8)) sum T_i (1 - exp(-d_i)) <= 1.065`,
//! so the colour gathered directly is off by at most `1.065 / 6144 = 1.7e-4`.
//! Each piece's `T` is off by a relative `(d^4/24) e^d <= 9.2e-5 d`, so the
//! transmittance after optical depth `L` is off by a relative
//! `9.2e-5 L` at most: opacity by `9.2e-5 L e^-L <= 3.4e-5`, and the colour
//! behind it by at most `9.2e-5 int_0^inf L e^-L dL = 9.2e-5`. A pixel is
//! thus within `2.7e-4` per channel of the exact integral, whatever the
//! number of segments, a seventh of the image model's `2e-3`. The unit and
//! property tests check the per-piece bound against quadrature and a long
//! ray against the closed form.
//!
//! ## Thick pieces
//! A piece with `d > 1/8` (or a non-finite one) takes the closed form
//! ([`ea_piece`]): `J = int_0^1 exp(-(a u + b u^2)) du` with `a = tau0 l`,
//! `b = (tau1 - tau0) l / 2` is evaluated by a short series about the
//! piece's midpoint (see `j_series`), accurate to 3e-8 while the piece's
//! steepest optical slope `m = l max(tau0, tau1)` is at most 1. Thicker
//! pieces keep only their prefix of optical depth 60 (the rest is hidden
//! below `exp(-60)`), cut into at most 121 sub-pieces of slope at most 1
//! (`ea_thick`), so any finite extinction gives a finite colour. Each piece
//! is exact to better than 1e-7; the unit tests check it against
//! quadrature. Its colour is linear in the end colours, so it yields the
//! weights `g` and `h` by taking the end "colours" `(wa, 1)` and `(wb, 1)`.

use crate::render::tf::{PieceRec, TransferFunction};

/// `J(a, b) = int_0^1 exp(-(a u + b u^2)) du` for `max(a, a + 2b) <= m <= 1`.
///
/// Expanded about the midpoint `u = 1/2 + v`: `D = D(1/2) + g v + b v^2` with
/// `g = a + b`, so `J = exp(-D(1/2)) K`, `K = int_{-1/2}^{1/2} exp(-(g v + b v^2)) dv`.
/// Odd powers of `v` integrate to zero, and `|v| <= 1/2` shrinks the
/// parameters to `g/2 <= m/2` and `b/4 <= m/8`, so the series
/// `K = sum over even n of e[n] / (2^n (n + 1))`, with the Taylor coefficients
/// `(n + 1) e[n+1] = -(g e[n] + 2 b e[n-1])`, needs few terms. The slowest
/// tail is the pure `b` one, `(b/4)^k / (k! (2k + 1))`: through `e[4]` for
/// `m <= 1/16` (truncation below 2e-8), `e[6]` for `m <= 1/4` (below 5e-9)
/// and `e[8]` for `m <= 1` (below 3e-8). The unit test checks all three
/// against quadrature.
///
/// `t` is `exp(-(a + b))`, which the caller has already: the midpoint factor
/// is `exp(-(a/2 + b/4)) = sqrt(t) exp(b/4)`, and `|b/4| <= m/8` is small
/// enough for a short polynomial (relative error below 6e-9 at `m = 1`,
/// 2e-12 at `m = 1/4`), which saves a second `exp`.
#[inline(always)]
fn j_series(a: f64, b: f64, m: f64, t: f64) -> f64 {
    let g = a + b;
    let e1 = -g;
    let e2 = -(g * e1 + 2.0 * b) * 0.5;
    let e3 = -(g * e2 + 2.0 * b * e1) * (1.0 / 3.0);
    let e4 = -(g * e3 + 2.0 * b * e2) * 0.25;
    let mut k = 1.0 + e2 * (1.0 / 12.0) + e4 * (1.0 / 80.0);
    if m > 0.0625 {
        let e5 = -(g * e4 + 2.0 * b * e3) * 0.2;
        let e6 = -(g * e5 + 2.0 * b * e4) * (1.0 / 6.0);
        k += e6 * (1.0 / 448.0);
        if m > 0.25 {
            let e7 = -(g * e6 + 2.0 * b * e5) * (1.0 / 7.0);
            let e8 = -(g * e7 + 2.0 * b * e6) * 0.125;
            k += e8 * (1.0 / 2304.0);
        }
    }
    let x = 0.25 * b;
    let exp_x =
        1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0)))));
    t.sqrt() * exp_x * k
}

/// `exp(-x)` for `0 <= x <= 1` (a thin piece's optical depth), without the
/// library call and its error handling: `exp(-1/2) exp(-y)` with
/// `y = x - 1/2`, `|y| <= 1/2`, by its Taylor polynomial of degree 11
/// (relative error below 1e-12), evaluated by Estrin's scheme so the
/// multiplications run in parallel.
#[inline(always)]
fn exp_neg_unit(x: f64) -> f64 {
    const C: [f64; 12] = {
        let mut c = [1.0; 12];
        let mut i = 1;
        while i < 12 {
            c[i] = -c[i - 1] / i as f64;
            i += 1;
        }
        c
    };
    let y = x - 0.5;
    let y2 = y * y;
    let y4 = y2 * y2;
    let y8 = y4 * y4;
    let p01 = C[0] + C[1] * y;
    let p23 = C[2] + C[3] * y;
    let p45 = C[4] + C[5] * y;
    let p67 = C[6] + C[7] * y;
    let p89 = C[8] + C[9] * y;
    let pab = C[10] + C[11] * y;
    let q0 = p01 + p23 * y2;
    let q1 = p45 + p67 * y2;
    let q2 = p89 + pab * y2;
    0.606_530_659_712_633_4 * ((q0 + q1 * y4) + q2 * y8)
}

/// Emission-absorption of one linear piece: returns `(C, T)`.
#[inline(always)]
pub fn ea_piece(tau0: f64, tau1: f64, c0: [f64; 3], c1: [f64; 3], l: f64) -> ([f64; 3], f64) {
    let m = l * tau0.max(tau1);
    // Extinctions are non-negative, so `m > 0` means a non-empty piece with
    // some extinction: the common case, tested first.
    if m > 0.0 && m <= 0.0625 {
        return ea_thin_small(tau0, tau1, c0, c1, l);
    }
    if l <= 0.0 || (tau0 == 0.0 && tau1 == 0.0) {
        return ([0.0; 3], 1.0);
    }
    if m <= 1.0 {
        ea_thin(tau0, tau1, c0, c1, l, m)
    } else {
        ea_thick(tau0, tau1, c0, c1, l)
    }
}

#[inline(always)]
fn ea_thin(tau0: f64, tau1: f64, c0: [f64; 3], c1: [f64; 3], l: f64, m: f64) -> ([f64; 3], f64) {
    let a = tau0 * l;
    let b = (tau1 - tau0) * l * 0.5;
    // a + b = l (tau0 + tau1) / 2 <= m <= 1.
    let t = exp_neg_unit(a + b);
    let j = j_series(a, b, m, t);
    let c = [
        c0[0] - c1[0] * t + (c1[0] - c0[0]) * j,
        c0[1] - c1[1] * t + (c1[1] - c0[1]) * j,
        c0[2] - c1[2] * t + (c1[2] - c0[2]) * j,
    ];
    (c, t)
}

/// [`ea_thin`] for the common `m <= 1/16`, in closed polynomials.
///
/// With `D = a + b <= m` the piece's optical depth, `T = exp(-D)` by its
/// Taylor polynomial of degree 5 (error below `D^6 / 720 < 1e-10`). `J` is
/// the midpoint series of [`j_series`] through `e[4]`, written out in
/// `g = a + b = D` and `b`:
/// `K = 1 + g^2/24 - b/12 + g^4/1920 - b g^2/160 + b^2/160` (truncation below
/// 2e-8), times the midpoint factor `exp(-h)`, `h = a/2 + b/4 <= m/2 <= 1/32`,
/// by its polynomial of degree 4 (relative error below 3e-10).
#[inline(always)]
fn ea_thin_small(tau0: f64, tau1: f64, c0: [f64; 3], c1: [f64; 3], l: f64) -> ([f64; 3], f64) {
    let a = tau0 * l;
    let b = (tau1 - tau0) * l * 0.5;
    let d = a + b;
    let t = 1.0 + d * (-1.0 + d * (0.5 + d * (-1.0 / 6.0 + d * (1.0 / 24.0 + d * (-1.0 / 120.0)))));
    let g2 = d * d;
    let k = 1.0
        + g2 * (1.0 / 24.0 + g2 * (1.0 / 1920.0) - b * (1.0 / 160.0))
        + b * (b * (1.0 / 160.0) - 1.0 / 12.0);
    let h = 0.5 * a + 0.25 * b;
    let e = 1.0 + h * (-1.0 + h * (0.5 + h * (-1.0 / 6.0 + h * (1.0 / 24.0))));
    let j = e * k;
    let c = [
        c0[0] - c1[0] * t + (c1[0] - c0[0]) * j,
        c0[1] - c1[1] * t + (c1[1] - c0[1]) * j,
        c0[2] - c1[2] * t + (c1[2] - c0[2]) * j,
    ];
    (c, t)
}

/// Optical depth past which the rest of a piece is dropped: its
/// transmittance is below `exp(-60)`, far under `f32` resolution.
const OPAQUE_DEPTH: f64 = 60.0;

/// A piece of optical slope above 1: only its prefix of optical depth up to
/// [`OPAQUE_DEPTH`] is integrated (what lies behind it is hidden to below
/// `exp(-60)`), cut into sub-pieces of slope at most 1, composited front to
/// back.
///
/// With `D(x) = tau0 x + q x^2`, `q = (tau1 - tau0) / (2 l)`, the prefix
/// ends at the root `x*` of `D(x*) = 60`, taken in its cancellation-free
/// form `x* = 120 / (tau0 + sqrt(tau0^2 + 240 q))`. The prefix's slope
/// `x* max tau` is at most `2 D(x*) = 120` whatever `tau0`, `tau1` and `l`
/// (`tau` is linear), so at most 120 sub-pieces: a thick piece is bounded
/// work and finite for every finite extinction, where cutting the whole
/// piece into `ceil(m)` sub-pieces took up to `m` of them and, capped, fed
/// the series slopes beyond its range (NaN colour for `tau` of `1e7`).
#[cold]
#[inline(never)]
fn ea_thick(tau0: f64, tau1: f64, c0: [f64; 3], c1: [f64; 3], l: f64) -> ([f64; 3], f64) {
    // The whole piece's optical depth, and where its prefix ends (as a
    // fraction `u_end` of the piece).
    let depth = 0.5 * (tau0 + tau1) * l;
    let (u_end, cut) = if depth <= OPAQUE_DEPTH {
        (1.0, false)
    } else {
        // Scaled by the larger extinction so nothing overflows: with
        // `tau = tmax (a0 + (a1 - a0) x / l)`, `x*/l = y` solves
        // `A y + B y^2 = 60 / (tmax l)` with `A = a0`, `B = (a1 - a0) / 2`.
        let tmax = tau0.max(tau1);
        let (a0, a1) = (tau0 / tmax, tau1 / tmax);
        let rhs = OPAQUE_DEPTH / tmax / l;
        let (a, b) = (a0, 0.5 * (a1 - a0));
        let disc = (a * a + 4.0 * b * rhs).max(0.0);
        let y = 2.0 * rhs / (a + disc.sqrt());
        (
            if y.is_finite() {
                y.clamp(0.0, 1.0)
            } else {
                0.0
            },
            true,
        )
    };
    let lerp = |x: f64, y: f64, u: f64| x + (y - x) * u;
    let len = l * u_end;
    let tau_end = lerp(tau0, tau1, u_end);
    let slope = len * tau0.max(tau_end);
    let resolvable = slope.is_finite() && slope > 0.0 && len > 0.0;
    if !resolvable {
        // Opaque at once (a prefix too short to resolve): the colour where
        // the ray enters.
        return (c0, 0.0);
    }
    let k = slope.ceil().clamp(1.0, 2.0 * OPAQUE_DEPTH + 1.0) as usize;
    let mut acc = [0.0; 3];
    let mut trans = 1.0;
    let sub = len / k as f64;
    for i in 0..k {
        let u0 = u_end * i as f64 / k as f64;
        let u1 = u_end * (i + 1) as f64 / k as f64;
        let ca = [
            lerp(c0[0], c1[0], u0),
            lerp(c0[1], c1[1], u0),
            lerp(c0[2], c1[2], u0),
        ];
        let cb = [
            lerp(c0[0], c1[0], u1),
            lerp(c0[1], c1[1], u1),
            lerp(c0[2], c1[2], u1),
        ];
        let (ta, tb) = (lerp(tau0, tau1, u0), lerp(tau0, tau1, u1));
        let (c, t) = ea_thin(ta, tb, ca, cb, sub, (sub * ta.max(tb)).min(1.0));
        for (a, c) in acc.iter_mut().zip(c) {
            *a += trans * c;
        }
        trans *= t;
    }
    (acc, if cut { 0.0 } else { trans })
}

/// Optical depth up to which a piece takes the short polynomials of
/// [`piece_weights`]; the module doc derives their error bound from it.
pub const FAST_DEPTH: f64 = 0.125;

/// `(1 - T, J - T)` of a piece of optical depth `d <= FAST_DEPTH` and
/// half-difference `b = l (tau1 - tau0) / 2` (`|b| <= d`): the Taylor
/// polynomials of degree 3 of `exp(-x)` inside `T = exp(-d)` and inside
/// `J = int_0^1 exp(-D(u)) du`, collected in `d` and `b`. Each of `T` and
/// `J` is off by at most `d^4 / 24` (module doc).
#[inline(always)]
pub fn thin_weights(d: f64, b: f64) -> (f64, f64) {
    let g = d * (1.0 + d * (-0.5 + d * (1.0 / 6.0)));
    let w1 = d * (0.5 + d * (-1.0 / 3.0 + d * 0.125))
        + b * ((1.0 / 6.0 + d * (-1.0 / 12.0 + d * (1.0 / 40.0)))
            + b * ((1.0 / 60.0 - d * (1.0 / 120.0)) + b * (1.0 / 840.0)));
    (g, w1)
}

/// The weights `(q, k)` of the part of a segment inside one piece, from
/// piece coordinate `wa` (extinction `ta`) to `wb` (`tb`), of length `l`,
/// seen through the transmittance `tr` so far, which it updates.
///
/// The colour is linear in the piece coordinate, `c(w) = c0 + dc w`, so the
/// part's `C = c(wa) (1 - J) + c(wb) (J - T)` is `g c0 + h dc` with
/// `g = 1 - T` and `h = g wa + (J - T) (wb - wa)`: two scalars, no colour
/// evaluated at either end. They come back times `tr`, for the ray's
/// [`Run`]. Zero depth (no extinction) gives zeros; depths beyond
/// [`FAST_DEPTH`] (and non-finite ones) take [`slow_weights`].
#[inline(always)]
fn piece_weights(tr: &mut f64, wa: f64, wb: f64, ta: f64, tb: f64, l: f64) -> (f64, f64) {
    let hl = 0.5 * l;
    let d = hl * (ta + tb);
    if d > 0.0 && d <= FAST_DEPTH {
        let (g, w1) = thin_weights(d, hl * (tb - ta));
        let q = *tr * g;
        let k = *tr * (g * wa + w1 * (wb - wa));
        // `T = 1 - g`, exactly as the polynomial has it.
        *tr -= q;
        return (q, k);
    }
    if d == 0.0 {
        return (0.0, 0.0);
    }
    slow_weights(tr, wa, wb, ta, tb, l)
}

/// [`piece_weights`] for a piece thicker than [`FAST_DEPTH`]: the closed
/// form of [`ea_piece`], whose colour is linear in the two end colours, so
/// the end "colours" `(wa, 1)` and `(wb, 1)` give `h` and `g` at once.
#[cold]
#[inline(never)]
fn slow_weights(tr: &mut f64, wa: f64, wb: f64, ta: f64, tb: f64, l: f64) -> (f64, f64) {
    let (c, t) = ea_piece(ta, tb, [wa, 1.0, 0.0], [wb, 1.0, 0.0], l);
    let (q, k) = (*tr * c[1], *tr * c[0]);
    *tr *= t;
    (q, k)
}

/// Where a segment ends in the transfer function: the scalar, its piece,
/// the piece coordinate and the extinction there. The walk hands the exit
/// scalar of one segment to the next bit for bit, so the next segment's
/// start is this, without a lookup.
#[derive(Clone, Copy, Debug)]
pub struct EaEnd {
    s: f64,
    k: usize,
    w: f64,
    tau: f64,
}

impl EaEnd {
    /// No segment yet: matches no scalar and no piece.
    const NONE: EaEnd = EaEnd {
        s: f64::NAN,
        k: usize::MAX,
        w: 0.0,
        tau: 0.0,
    };

    /// `s` in piece `k`.
    #[inline(always)]
    fn at(tf: &TransferFunction, k: usize, s: f64) -> EaEnd {
        let r = tf.piece_rec(k);
        let w = r.coord(s);
        EaEnd {
            s,
            k,
            w,
            tau: r.tau_at(w),
        }
    }
}

/// The colour a ray has gathered in its current piece, not yet multiplied
/// out: `q c0 + k dc` with that piece's `c0` and `dc` (copied here when the
/// run starts, so [`Optics::finish`] needs no transfer function). Segments
/// in one piece, almost all of them, add two scalars; the three channels
/// are touched once per piece the ray passes through.
#[derive(Clone, Copy, Debug)]
pub struct Run {
    q: f64,
    k: f64,
    c0: [f64; 3],
    dc: [f64; 3],
}

impl Run {
    const EMPTY: Run = Run {
        q: 0.0,
        k: 0.0,
        c0: [0.0; 3],
        dc: [0.0; 3],
    };

    /// The run's colour.
    #[inline(always)]
    fn colour(&self) -> [f64; 3] {
        [0, 1, 2].map(|ch| self.q * self.c0[ch] + self.k * self.dc[ch])
    }
}

/// Accumulator of [`EmissionAbsorption`]: premultiplied colour and
/// transmittance.
#[derive(Clone, Copy, Debug)]
pub struct EaAcc {
    /// Premultiplied colour of the pieces before the current run.
    c: [f64; 3],
    /// Transmittance so far.
    pub t: f64,
    end: EaEnd,
    run: Run,
}

impl EaAcc {
    /// Premultiplied colour so far.
    pub fn colour(&self) -> [f64; 3] {
        let r = self.run.colour();
        [0, 1, 2].map(|ch| self.c[ch] + r[ch])
    }

    /// Close the current run and start one in piece `r`.
    #[inline(never)]
    fn switch(&mut self, r: &PieceRec) {
        self.c = self.colour();
        self.run = Run {
            c0: r.c0,
            dc: r.dc,
            ..Run::EMPTY
        };
    }

    /// Add weights to the current run.
    #[inline(always)]
    fn add(&mut self, (q, k): (f64, f64)) {
        self.run.q += q;
        self.run.k += k;
    }
}

/// The pieces of a segment whose ends lie in different pieces, `a` to `b`,
/// switching the run at each breakpoint crossed.
#[inline(never)]
fn ea_split(acc: &mut EaAcc, tf: &TransferFunction, a: EaEnd, b: EaEnd, len: f64) {
    // Breakpoint `s[k]` is the top of piece `k` and the bottom of piece
    // `k + 1`: going up the segment crosses `s[a.k] .. s[b.k - 1]`, going
    // down `s[a.k - 1]` down to `s[b.k]`.
    let inv = 1.0 / (b.s - a.s);
    let (mut u, mut w, mut t) = (0.0, a.w, a.tau);
    let up = a.k < b.k;
    let (w_end, w_next) = if up { (1.0, 0.0) } else { (0.0, 1.0) };
    let mut piece = a.k;
    while piece != b.k {
        let (k, next) = if up {
            (piece, piece + 1)
        } else {
            (piece - 1, piece - 1)
        };
        let u_k = ((tf.s[k] - a.s) * inv).clamp(0.0, 1.0);
        let t_k = tf.tau[k];
        let wts = piece_weights(&mut acc.t, w, w_end, t, t_k, (u_k - u) * len);
        acc.add(wts);
        acc.switch(tf.piece_rec(next));
        (u, w, t, piece) = (u_k, w_next, t_k, next);
    }
    let wts = piece_weights(&mut acc.t, w, b.w, t, b.tau, (1.0 - u) * len);
    acc.add(wts);
}

impl EaAcc {
    /// Nothing gathered yet: no colour, full transmittance, no piece.
    pub(super) const START: EaAcc = EaAcc {
        c: [0.0; 3],
        t: 1.0,
        end: EaEnd::NONE,
        run: Run::EMPTY,
    };

    /// Integrate one segment, scalar `s0` to `s1` over length `len`: the
    /// start from the end the previous segment stored when it matches, the
    /// common case (both ends in one piece) inline, empty space by one
    /// compare, the rest split at the breakpoints.
    #[inline(always)]
    pub(super) fn segment(&mut self, tf: &TransferFunction, s0: f64, s1: f64, len: f64) {
        let a = if s0 == self.end.s {
            self.end
        } else {
            let a = EaEnd::at(tf, tf.piece(s0), s0);
            if a.k != self.end.k {
                self.switch(tf.piece_rec(a.k));
            }
            a
        };
        let r = tf.piece_rec(a.k);
        if r.holds(s1) {
            // The common case, inline: both ends in one piece.
            let w = r.coord(s1);
            let tau = r.tau_at(w);
            self.end = EaEnd {
                s: s1,
                k: a.k,
                w,
                tau,
            };
            let wts = piece_weights(&mut self.t, a.w, w, a.tau, tau, len);
            self.add(wts);
            return;
        }
        let b = EaEnd::at(tf, tf.piece(s1), s1);
        self.end = b;
        // Empty space: both ends in one run of zero extinction.
        if r.clear.same_run(tf.piece_rec(b.k).clear) {
            self.switch(tf.piece_rec(b.k));
            return;
        }
        ea_split(self, tf, a, b, len);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{for_each_piece, EmissionAbsorption, Optics};
    use super::*;
    use crate::render::tf::ClearRun;

    /// Brute-force midpoint integration of one linear piece.
    fn brute(t0: f64, t1: f64, c0: f64, c1: f64, l: f64) -> (f64, f64) {
        let n = 200_000;
        let h = l / n as f64;
        let (mut c, mut depth) = (0.0, 0.0);
        for i in 0..n {
            let u = (i as f64 + 0.5) / n as f64;
            let tau = t0 + (t1 - t0) * u;
            let col = c0 + (c1 - c0) * u;
            // Transmittance to the midpoint of this step.
            c += col * tau * (-(depth + 0.5 * tau * h)).exp() * h;
            depth += tau * h;
        }
        (c, (-depth).exp())
    }

    #[test]
    fn piece_matches_brute_force() {
        for &(t0, t1, c0, c1, l) in &[
            (0.3, 0.9, 0.2, 0.8, 0.7),
            (2.0, 0.0, 1.0, 0.0, 1.3),
            (0.0, 5.0, 0.0, 1.0, 2.0),
            (40.0, 10.0, 0.5, 0.1, 1.0),
            (1e-6, 2e-6, 1.0, 1.0, 0.01),
            (0.9, 0.05, 1.0, 0.0, 1.0),
            (0.7, 0.7, 0.4, 0.4, 3.0),
        ] {
            let (c, t) = ea_piece(t0, t1, [c0; 3], [c1; 3], l);
            let (bc, bt) = brute(t0, t1, c0, c1, l);
            assert!(
                (c[0] - bc).abs() < 2e-6,
                "C {c:?} vs {bc} for {t0} {t1} {c0} {c1} {l}"
            );
            assert!((t - bt).abs() < 2e-6, "T {t} vs {bt}");
        }
    }

    /// Reference J(a, b) = ∫₀¹ exp(−(a u + b u²)) du by fine midpoint
    /// quadrature.
    fn j_ref(a: f64, b: f64) -> f64 {
        let n = 20_000;
        (0..n)
            .map(|i| {
                let u = (i as f64 + 0.5) / n as f64;
                (-(a * u + b * u * u)).exp()
            })
            .sum::<f64>()
            / n as f64
    }

    #[test]
    fn small_thin_pieces_match_quadrature_tightly() {
        // m = l max(tau0, tau1) <= 1/16 over a grid of shapes, both signs of
        // the slope, against the fine-quadrature J and the library exp.
        let mut worst = 0.0f64;
        for i in 0..=16 {
            for j in 0..=16 {
                let (t0, t1) = (i as f64 / 256.0, j as f64 / 256.0);
                if t0 == 0.0 && t1 == 0.0 {
                    continue;
                }
                let l = 1.0;
                let (a, b) = (t0 * l, (t1 - t0) * l * 0.5);
                let (c0, c1) = ([1.0, 0.0, 0.3], [0.0, 1.0, 0.9]);
                let (c, t) = ea_piece(t0, t1, c0, c1, l);
                let (tw, jw) = ((-(a + b)).exp(), j_ref(a, b));
                assert!((t - tw).abs() < 1e-10, "T {t} vs {tw} at {t0} {t1}");
                for ch in 0..3 {
                    let want = c0[ch] - c1[ch] * tw + (c1[ch] - c0[ch]) * jw;
                    worst = worst.max((c[ch] - want).abs());
                }
            }
        }
        assert!(worst < 3e-8, "C off by {worst}");
    }

    #[test]
    fn short_exp_matches_library() {
        for i in 0..=10_000 {
            let x = i as f64 * 1e-4;
            let (mine, lib) = (exp_neg_unit(x), (-x).exp());
            assert!(((mine - lib) / lib).abs() < 1e-12, "{x}: {mine} vs {lib}");
        }
    }

    #[test]
    fn series_meets_its_error_bound_across_ranges() {
        for &(t0, t1) in &[
            (0.06, 0.0),
            (0.0, 0.06),
            (0.25, 0.1),
            (0.1, 0.25),
            (0.25, 0.0),
            (0.0, 0.25),
            (1.0, 0.0),
            (0.0, 1.0),
            (1.0, 1.0),
            (0.5, 0.7),
        ] {
            let (a, b) = (t0, (t1 - t0) * 0.5);
            let m = f64::max(t0, t1);
            let err = (j_series(a, b, m, (-(a + b)).exp()) - j_ref(a, b)).abs();
            assert!(err < 5e-8, "J({a}, {b}) off by {err}");
        }
    }

    #[test]
    fn constant_medium_closed_form() {
        // Constant tau and c: C = c (1 - exp(-tau l)).
        let (c, t) = ea_piece(1.5, 1.5, [0.25, 0.5, 1.0], [0.25, 0.5, 1.0], 2.0);
        let want_t = (-3.0f64).exp();
        assert!((t - want_t).abs() < 1e-12);
        for (ch, &k) in [0.25, 0.5, 1.0].iter().enumerate() {
            assert!((c[ch] - k * (1.0 - want_t)).abs() < 1e-12);
        }
    }

    /// The old path: the closed form of every piece, composited.
    fn closed_form(tf: &TransferFunction, segs: &[(f64, f64, f64)]) -> ([f64; 3], f64, f64) {
        let (mut col, mut tr, mut bound) = ([0.0; 3], 1.0, 0.0);
        for &(s0, s1, len) in segs {
            for_each_piece(tf, s0, s1, len, |t0, t1, c0, c1, l| {
                let d = 0.5 * l * (t0 + t1);
                if d <= FAST_DEPTH {
                    // Per piece: colour d^4/12, transmittance (d^4/24) e^d
                    // relative, seen by everything behind (colours <= 1).
                    bound += d.powi(4) * (1.0 / 12.0 + FAST_DEPTH.exp() / 24.0);
                }
                let (c, t) = ea_piece(t0, t1, c0, c1, l);
                for (a, c) in col.iter_mut().zip(c) {
                    *a += tr * c;
                }
                tr *= t;
            });
        }
        (col, tr, bound)
    }

    fn ea_ray(tf: &TransferFunction, segs: &[(f64, f64, f64)]) -> ([f64; 3], f64) {
        let ea = EmissionAbsorption { eps: 0.0 };
        let mut acc = ea.start();
        for &(s0, s1, len) in segs {
            ea.segment(&mut acc, tf, s0, s1, len);
        }
        (acc.colour(), acc.t)
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: 64,
            ..proptest::test_runner::Config::default()
        })]

        /// The short polynomials' `T` and `J` are each within `d^4 / 24` of
        /// the exact ones (quadrature), over the whole range they serve.
        #[test]
        fn thin_weights_meet_their_bound(d in 1e-7..=FAST_DEPTH, y in -1.0..=1.0f64) {
            let b = y * d;
            let (g, w1) = thin_weights(d, b);
            let (t, j) = (1.0 - g, w1 + 1.0 - g);
            let bound = d.powi(4) / 24.0 + 1e-10;
            proptest::prop_assert!((t - (-d).exp()).abs() <= bound, "T at d {d} y {y}");
            proptest::prop_assert!((j - j_ref(d - b, b)).abs() <= bound, "J at d {d} y {y}");
        }

        /// A segment across random pieces (zero extinction included) agrees
        /// with the closed form per piece within the derived bound.
        #[test]
        fn segments_agree_with_the_closed_form_within_the_bound(
            taus in proptest::collection::vec(proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0..4.0f64], 2..6),
            cols in proptest::collection::vec(0.0..=1.0f64, 6),
            s0 in -1.0..7.0f64,
            s1 in -1.0..7.0f64,
            len in 0.0..1.5f64,
        ) {
            let pts: Vec<[f64; 5]> = taus
                .iter()
                .enumerate()
                .map(|(i, &t)| [i as f64 * 1.3, cols[i % 6], cols[(i + 2) % 6], cols[(i + 4) % 6], t])
                .collect();
            let tf = TransferFunction::from_points(&pts).unwrap();
            // Two segments, the second starting where the first ended (the
            // walk's hand-over) and going back.
            let segs = [(s0, s1, len), (s1, 0.5 * (s0 + s1), 0.5 * len)];
            let (want, want_t, bound) = closed_form(&tf, &segs);
            let (got, got_t) = ea_ray(&tf, &segs);
            for ch in 0..3 {
                proptest::prop_assert!((got[ch] - want[ch]).abs() <= bound + 1e-6, "{got:?} vs {want:?}");
            }
            proptest::prop_assert!((got_t - want_t).abs() <= bound + 1e-9, "T {got_t} vs {want_t}");
        }
    }

    /// A long ray of thin segments at the worst depth stays within the whole
    /// ray's bound of the module doc (2.7e-4), however many segments.
    #[test]
    fn a_long_ray_stays_within_the_pixel_bound() {
        let tf = TransferFunction::auto(0.0, 1.0, 12.0);
        // Slope 1 per world unit at the top: length 1/8 gives depth 1/8.
        let mut segs = Vec::new();
        let mut s = 0.0;
        for i in 0..4000u32 {
            let next = ((i as f64 * 0.618_034).fract() * 1.1).min(1.05);
            segs.push((s, next, 0.125 / (0.3 + 0.7 * next.min(1.0))));
            s = next;
        }
        let (want, want_t, _) = closed_form(&tf, &segs);
        let (got, got_t) = ea_ray(&tf, &segs);
        for ch in 0..3 {
            assert!((got[ch] - want[ch]).abs() < 2.7e-4, "{got:?} vs {want:?}");
        }
        assert!((got_t - want_t).abs() < 3.4e-5);
    }

    /// Empty space: a segment inside a run of zero-extinction pieces leaves
    /// the accumulator as it was, bit for bit, whether its ends share a
    /// piece or not; leaving the run integrates again.
    #[test]
    fn empty_space_adds_nothing_and_ends_where_it_should() {
        let tf = TransferFunction::from_points(&[
            [-1.0, 1.0, 0.0, 0.0, 2.0],
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 1.0, 0.0],
            [2.0, 1.0, 1.0, 0.0, 0.0],
            [3.0, 0.5, 0.5, 0.5, 1.0],
        ])
        .unwrap();
        // Pieces 2 and 3 ([0, 1] and [1, 2]) have no extinction.
        let runs: Vec<ClearRun> = (0..=tf.len()).map(|k| tf.piece_rec(k).clear).collect();
        assert!(runs[2].same_run(runs[3]) && !runs[2].same_run(runs[1]));
        assert!(!runs[3].same_run(runs[4]) && !runs[0].same_run(runs[0]));
        let ea = EmissionAbsorption { eps: 0.0 };
        let mut acc = ea.start();
        ea.segment(&mut acc, &tf, -0.5, 0.2, 0.3);
        let before = (acc.colour(), acc.t);
        for &(s0, s1) in &[(0.2, 0.7), (0.7, 1.9), (1.9, 0.1), (0.1, 1.99)] {
            ea.segment(&mut acc, &tf, s0, s1, 5.0);
            assert_eq!((acc.colour(), acc.t), before, "{s0} -> {s1}");
        }
        let segs = [
            (-0.5, 0.2, 0.3),
            (0.2, 1.9, 5.0),
            (1.9, 2.6, 0.4),
            (2.6, -0.7, 0.2),
        ];
        let (want, want_t, bound) = closed_form(&tf, &segs);
        let (got, got_t) = ea_ray(&tf, &segs);
        assert!(got_t < before.1);
        for ch in 0..3 {
            assert!((got[ch] - want[ch]).abs() <= bound + 1e-6);
        }
        assert!((got_t - want_t).abs() <= bound + 1e-9);
    }

    /// Extinctions far beyond any fast path stay finite and show the colour
    /// where the ray enters.
    #[test]
    fn thick_pieces_are_finite_and_show_the_entry_colour() {
        for tau in [1e7, 1e300] {
            let tf = TransferFunction::from_points(&[
                [0.0, 0.2, 0.6, 1.0, tau],
                [1.0, 1.0, 0.0, 0.0, tau],
            ])
            .unwrap();
            let (c, t) = ea_ray(&tf, &[(0.25, 0.75, 0.5), (0.75, 0.5, 0.5)]);
            let entry = tf.eval(0.25).0;
            for ch in 0..3 {
                assert!(
                    c[ch].is_finite() && (c[ch] - entry[ch]).abs() < 2e-3,
                    "{tau}: {c:?}"
                );
            }
            assert!(t.is_finite() && t < 1e-20);
        }
    }
}
