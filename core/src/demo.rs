//! The embedded demo scene: a thick U-shaped duct that needs no files.
//!
//! [`demo_mesh`] builds it at the default size (200,000 tetrahedra),
//! [`demo_mesh_sized`] at any [`DemoSize`], and [`demo_parts`] returns the
//! unvalidated [`MeshParts`] for callers that want to add or change something
//! before [`Mesh::new`].
//!
//! # Shape
//! A curvilinear structured grid of a duct with a rectangular cross-section
//! whose centre line is a U in the plane `z = 0`:
//!
//! - **leg A**, straight, from `(L, -R, 0)` to `(0, -R, 0)` (direction `-x`);
//! - **the bend**, a half torus about the `z` axis through the origin, centre-
//!   line radius `R`, from `(0, -R, 0)` through `(-R, 0, 0)` to `(0, R, 0)`;
//! - **leg B**, straight, from `(0, R, 0)` to `(L, R, 0)` (direction `+x`).
//!
//! With `s` the arc length along the centre line (`0` at the open end of
//! leg A, `S = 2L + πR` at the open end of leg B), `C(s)` the centre-line
//! point and `n(s)` the in-plane unit normal pointing away from the U's axis
//! (`-y` on leg A, `(cos φ, sin φ, 0)` in the bend, `+y` on leg B), the duct
//! is `C(s) + u n(s) + v ẑ` for `|u| <= w`, `|v| <= h`.
//!
//! | parameter | constant | value |
//! |---|---|---|
//! | leg length `L` | [`LEG_LENGTH`] | 0.95 |
//! | centre-line bend radius `R` | [`BEND_RADIUS`] | 0.60 |
//! | half width `w` (in the U's plane) | [`HALF_WIDTH`] | 0.35 |
//! | half height `h` (along `z`) | [`HALF_HEIGHT`] | 0.45 |
//!
//! So the inner wall of the bend has radius `R - w = 0.25`, the gap between
//! the legs is `2 (R - w) = 0.5` wide, and the bounding box is exactly
//! `[-0.95, 0.95] x [-0.95, 0.95] x [-0.45, 0.45]`: centred on the origin,
//! diagonal `sqrt(1.9² + 1.9² + 0.9²) ≈ 2.834`.
//!
//! # Grid
//! Grid index `i` runs along the centre line (`leg` cells on each leg, `bend`
//! cells on the bend, uniform in arc length on each piece, so the cells are
//! about the same length everywhere), `j` across the width (`u` from `-w` to
//! `w`, so `j` increases outward) and `k` across the height (`v` from `-h` to
//! `h`). Point `(i, j, k)` has id [`structured::point_id`] (`i` fastest) and
//! the cells are split by [`structured::split`], the pinned conforming split.
//! The frame `(dC/ds, n, ẑ)` is right-handed and the map has a positive
//! Jacobian everywhere (its smallest stretch factor is `1 - w/R ≈ 0.42`, at
//! the inner wall of the bend), so every tetrahedron is non-degenerate. The
//! split's tables are positively oriented on a right-handed unit grid, so
//! that every tetrahedron comes out positive, with [`Mesh::new`] reporting
//! no reoriented and no zero-volume cells, is a check that the map does not
//! fold.
//!
//! | size | cells (leg, bend, width, height) | points | vertices | tetrahedra | faces | boundary faces |
//! |---|---|---|---|---|---|---|
//! | [`DemoSize::Small`] | 10, 20, 8, 8 | 41 x 9 x 9 | 3,321 | 12,800 | 27,008 | 2,816 |
//! | [`DemoSize::Default`] | 25, 50, 20, 20 | 101 x 21 x 21 | 44,541 | 200,000 | 408,800 | 17,600 |
//!
//! Faces are `(4 T + B) / 2`, and the boundary is two triangles per boundary
//! quad: `B = 4 ((ni-1)(nj-1) + (ni-1)(nk-1) + (nj-1)(nk-1))`.
//!
//! # Why it is non-convex
//! The two legs are separated by a gap of width 0.5 that is outside the mesh:
//! the segment between the centres of the two open ends, `(L, -R, 0)` and
//! `(L, R, 0)`, has its midpoint `(L, 0, 0)` in the gap. A ray along `y`
//! through the gap, or a three-quarter-view ray such as direction `(1, 1, 1)`
//! through `(0.47, -0.03, 0.02)`, crosses leg A, leaves the mesh and enters
//! leg B: the legs are tall (0.9) and long (0.95) compared with the gap, so
//! from diagonal views they overlap on screen. The bend likewise overlaps
//! itself and the legs from most directions.
//!
//! # Volume
//! The continuous duct has volume `4wh (2L + πR) ≈ 2.384522` (legs: area
//! times length; bend: Pappus, area times the half circle `πR` its centroid
//! travels). Each grid cell has planar faces (the bend's cells are prisms on
//! chord trapezoids), so the tetrahedra fill the polygonal bend exactly and
//! the mesh volume is `4wh (2L + R nb sin(π/nb))`, below the continuous one by
//! a relative `≤ (π/nb)² / 6` of the bend's share: 0.20% for `Small`, 0.03%
//! for `Default`.
//!
//! # Fields
//! Four point fields, `f32`, closed-form (no randomness), each clamped to
//! `[0, 1]`; the first, `"flow"`, is the active one. With `d = s / S`,
//! `ξ = u / w`, `η = v / h` (both in `[-1, 1]`), `p` the vertex position,
//! `ρ = sqrt(u² + v²)`, `θ = atan2(v, u)`:
//!
//! ```text
//! shock(s, ξ, η) = (1 + tanh((s - s_f) / δ)) / 2,
//!                  s_f = 0.5 L + 0.08 ξ - 0.06 η²,  δ = 0.015
//!     a steep, slightly tilted and bowed front across leg A at x ≈ 0.475
//!     (0 upstream, 1 downstream); its width 2δ is below one cell.
//! hot(p)         = exp(-|p - c_hot|² / σ_hot²),
//!                  c_hot = (0.52, 0.80, -0.25),  σ_hot = 0.12
//!     a blob in leg B near its outer wall (y = 0.95), below mid-height.
//! swirl          = E(s) (1 - (1 - G) (1 - min(V, 1) A))
//!     E(s) = exp(-((s - s_mid) / 1.0)⁶), s_mid = L + πR/2 (centre of bend)
//!     x = ρ / r_c, r_c = 0.15             (Lamb–Oseen vortex, core r_c)
//!     G = exp(-x²)                        (Gaussian vorticity core)
//!     V = (1 - exp(-x²)) / (0.638173 x)   (swirl speed, peak 1 at x ≈ 1.12)
//!     Ω = (1 - exp(-x²)) / x²             (angular speed, Ω(0) = 1)
//!     A = (1 + cos(2 (θ - 3π b Ω))) / 2,  b = (s - L) / (πR)
//!     a vortex about the centre line in the bend: a bright core and two
//!     spiral arms that wind up (1.5 turns at the core) from bend entry to
//!     exit; E fades it out along the legs.
//! distance       = d
//! flow           = 1 - (1 - base) (1 - 0.9 swirl) (1 - hot),
//!                  base = 0.05 + 0.3 shock
//! temperature    = 1 - (1 - g) (1 - hot),  g = 0.6 (1 - d) + 0.1 (1 + η)
//! ```
//!
//! `flow` is 0.05 upstream of the shock and 0.35 downstream, rises to about
//! 0.94 in the vortex and towards 1 at the hot spot's centre (the nearest
//! `Default` vertex has 0.97; `Small` samples the blob too coarsely to see
//! it well, and its `flow` peaks in the vortex at 0.935). The values are
//! bit-for-bit reproducible on one platform (the transcendental functions of
//! `std` may differ in the last bit between platforms).

use crate::mesh::{Field, Mesh, MeshError, MeshParts};
use crate::structured;
use glam::DVec3;
use std::f64::consts::PI;

/// Length `L` of each straight leg, along `x`.
pub const LEG_LENGTH: f64 = 0.95;
/// Radius `R` of the centre line in the bend.
pub const BEND_RADIUS: f64 = 0.6;
/// Half the duct's width `w`, in the U's plane (grid direction `j`).
pub const HALF_WIDTH: f64 = 0.35;
/// Half the duct's height `h`, along `z` (grid direction `k`).
pub const HALF_HEIGHT: f64 = 0.45;

/// Field names, in the order [`demo_parts`] stores them.
pub const FIELD_NAMES: [&str; 4] = ["flow", "temperature", "swirl", "distance"];

// Shock: centre station, tilt across the width, bow across the height, width.
const SHOCK_STATION: f64 = 0.5 * LEG_LENGTH;
const SHOCK_TILT: f64 = 0.08;
const SHOCK_BOW: f64 = 0.06;
const SHOCK_WIDTH: f64 = 0.015;
// Hot spot.
const HOT_CENTRE: DVec3 = DVec3::new(0.52, 0.80, -0.25);
const HOT_RADIUS: f64 = 0.12;
// Vortex: core radius, turns at the core over the bend, envelope half-length.
const VORTEX_CORE: f64 = 0.15;
const VORTEX_TURNS: f64 = 1.5;
const VORTEX_ENVELOPE: f64 = 1.0;
/// Maximum of `(1 - exp(-x²)) / x`, reached at `x ≈ 1.1209`.
const LAMB_OSEEN_PEAK: f64 = 0.638_172_686_338_951_5;

/// Total centre-line length `S = 2L + πR`.
pub const CENTRE_LINE_LENGTH: f64 = 2.0 * LEG_LENGTH + PI * BEND_RADIUS;

/// Resolution of the demo grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum DemoSize {
    /// 40 x 8 x 8 cells, 12,800 tetrahedra: for tests.
    Small,
    /// 100 x 20 x 20 cells, 200,000 tetrahedra: the default scene.
    #[default]
    Default,
}

/// Cell counts of a demo grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DemoCells {
    /// Cells along each straight leg.
    pub leg: usize,
    /// Cells along the bend.
    pub bend: usize,
    /// Cells across the width (grid direction `j`).
    pub width: usize,
    /// Cells across the height (grid direction `k`).
    pub height: usize,
}

impl DemoCells {
    /// Cells along the whole centre line (grid direction `i`).
    pub const fn along(self) -> usize {
        2 * self.leg + self.bend
    }

    /// Grid points per direction, `[ni, nj, nk]`.
    pub const fn dims(self) -> [usize; 3] {
        [self.along() + 1, self.width + 1, self.height + 1]
    }

    /// Number of vertices, `ni nj nk`.
    pub const fn vertex_count(self) -> usize {
        let [ni, nj, nk] = self.dims();
        ni * nj * nk
    }

    /// Number of tetrahedra, five per cell.
    pub const fn tet_count(self) -> usize {
        5 * self.along() * self.width * self.height
    }
}

impl DemoSize {
    /// The cell counts of this size.
    pub const fn cells(self) -> DemoCells {
        match self {
            DemoSize::Small => DemoCells {
                leg: 10,
                bend: 20,
                width: 8,
                height: 8,
            },
            DemoSize::Default => DemoCells {
                leg: 25,
                bend: 50,
                width: 20,
                height: 20,
            },
        }
    }
}

/// A grid station along the centre line.
struct Station {
    /// Arc length from the open end of leg A.
    s: f64,
    /// Centre-line point.
    centre: DVec3,
    /// In-plane unit normal, away from the U's axis (grid direction `j`).
    outward: DVec3,
}

/// Station `i` of a grid with `cells`. Each piece of the centre line is
/// sampled uniformly in arc length, with the pieces' end stations computed by
/// the straight-leg formulas so that they are exact.
fn station(cells: DemoCells, i: usize) -> Station {
    let (leg, bend) = (cells.leg, cells.bend);
    if i <= leg {
        let s = LEG_LENGTH * i as f64 / leg as f64;
        Station {
            s,
            centre: DVec3::new(LEG_LENGTH - s, -BEND_RADIUS, 0.0),
            outward: DVec3::NEG_Y,
        }
    } else if i < leg + bend {
        // Angle turned since the start of the bend; the bend runs clockwise
        // seen from +z, from phi = -π/2 through -π to -3π/2.
        let turned = PI * (i - leg) as f64 / bend as f64;
        let phi = -0.5 * PI - turned;
        let e = DVec3::new(phi.cos(), phi.sin(), 0.0);
        Station {
            s: LEG_LENGTH + BEND_RADIUS * turned,
            centre: BEND_RADIUS * e,
            outward: e,
        }
    } else {
        let along = LEG_LENGTH * (i - leg - bend) as f64 / leg as f64;
        Station {
            s: LEG_LENGTH + PI * BEND_RADIUS + along,
            centre: DVec3::new(along, BEND_RADIUS, 0.0),
            outward: DVec3::Y,
        }
    }
}

/// The shock front's step, 0 upstream and 1 downstream.
fn shock(s: f64, xi: f64, eta: f64) -> f64 {
    let front = SHOCK_STATION + SHOCK_TILT * xi - SHOCK_BOW * eta * eta;
    0.5 * (1.0 + ((s - front) / SHOCK_WIDTH).tanh())
}

/// The hot spot's Gaussian.
fn hot(p: DVec3) -> f64 {
    (-(p - HOT_CENTRE).length_squared() / (HOT_RADIUS * HOT_RADIUS)).exp()
}

/// The vortex in the bend, at arc length `s` and cross-section offset
/// `(u, v)`.
fn swirl(s: f64, u: f64, v: f64) -> f64 {
    let s_mid = LEG_LENGTH + 0.5 * PI * BEND_RADIUS;
    let envelope = (-((s - s_mid) / VORTEX_ENVELOPE).powi(6)).exp();
    let x = u.hypot(v) / VORTEX_CORE;
    let x2 = x * x;
    let core = (-x2).exp();
    // 1 - exp(-x²), accurate for small x.
    let one_minus = -(-x2).exp_m1();
    let (speed, angular) = if x2 < 1e-12 {
        (x / LAMB_OSEEN_PEAK, 1.0)
    } else {
        (one_minus / (LAMB_OSEEN_PEAK * x), one_minus / x2)
    };
    let b = (s - LEG_LENGTH) / (PI * BEND_RADIUS);
    let twist = 2.0 * PI * VORTEX_TURNS * b * angular;
    let theta = v.atan2(u);
    let arms = 0.5 * (1.0 + (2.0 * (theta - twist)).cos());
    envelope * (1.0 - (1.0 - core) * (1.0 - speed.min(1.0) * arms))
}

/// All four fields at one point, in [`FIELD_NAMES`] order.
fn sample(s: f64, u: f64, v: f64, p: DVec3) -> [f64; 4] {
    let (xi, eta) = (u / HALF_WIDTH, v / HALF_HEIGHT);
    let d = s / CENTRE_LINE_LENGTH;
    let hot = hot(p);
    let swirl = swirl(s, u, v);
    let base = 0.05 + 0.3 * shock(s, xi, eta);
    let flow = 1.0 - (1.0 - base) * (1.0 - 0.9 * swirl) * (1.0 - hot);
    let gradient = 0.6 * (1.0 - d) + 0.1 * (1.0 + eta);
    let temperature = 1.0 - (1.0 - gradient) * (1.0 - hot);
    [flow, temperature, swirl, d].map(|f| f.clamp(0.0, 1.0))
}

/// The demo duct at `size`, unvalidated: positions (`i` fastest), the pinned
/// split with every tetrahedron positively oriented, and the four fields
/// (see the [module documentation](self)).
///
/// [`Mesh::new`] accepts it; [`demo_mesh_sized`] does that step.
pub fn demo_parts(size: DemoSize) -> MeshParts {
    let cells = size.cells();
    let dims = cells.dims();
    let stations: Vec<Station> = (0..dims[0]).map(|i| station(cells, i)).collect();
    let n = cells.vertex_count();
    let mut positions = Vec::with_capacity(n);
    let mut values: [Vec<f32>; 4] = std::array::from_fn(|_| Vec::with_capacity(n));
    for k in 0..dims[2] {
        let v = HALF_HEIGHT * (2.0 * k as f64 / cells.height as f64 - 1.0);
        for j in 0..dims[1] {
            let u = HALF_WIDTH * (2.0 * j as f64 / cells.width as f64 - 1.0);
            for st in &stations {
                let p = st.centre + u * st.outward + v * DVec3::Z;
                positions.push(p.as_vec3());
                for (field, f) in values.iter_mut().zip(sample(st.s, u, v, p)) {
                    field.push(f as f32);
                }
            }
        }
    }
    let tets = structured::split(dims);
    let fields = FIELD_NAMES
        .iter()
        .zip(values)
        .map(|(name, v)| Field::new(*name, v))
        .collect();
    MeshParts {
        positions,
        tets,
        fields,
        warnings: Vec::new(),
    }
}

/// The demo duct at `size`, validated, with `"flow"` active.
///
/// The parts are valid by construction, so this returns `Ok` in practice;
/// the `Result` is only [`Mesh::new`]'s, passed on rather than unwrapped.
pub fn demo_mesh_sized(size: DemoSize) -> Result<Mesh, MeshError> {
    Mesh::new(demo_parts(size))
}

/// The default demo scene: the duct at [`DemoSize::Default`], 200,000
/// tetrahedra, `"flow"` active. See [`demo_mesh_sized`] about the `Result`.
pub fn demo_mesh() -> Result<Mesh, MeshError> {
    demo_mesh_sized(DemoSize::Default)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TetId;

    fn small() -> Mesh {
        demo_mesh_sized(DemoSize::Small).unwrap()
    }

    fn vol6(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
        (b - a).cross(c - a).dot(d - a)
    }

    /// Brute force: is `p` in (or on) any tetrahedron?
    fn contains(mesh: &Mesh, p: DVec3) -> bool {
        (0..mesh.tet_count()).any(|t| {
            let [a, b, c, d] = mesh.tet_points(TetId(t as u32)).map(|q| q.as_dvec3());
            let v = vol6(a, b, c, d);
            let tol = -1e-9 * v.abs();
            vol6(p, b, c, d) >= tol
                && vol6(a, p, c, d) >= tol
                && vol6(a, b, p, d) >= tol
                && vol6(a, b, c, p) >= tol
        })
    }

    /// Number of separate stretches of the line `origin + t dir`,
    /// `t in [t0, t1]`, found inside the mesh by sampling at `step`.
    fn inside_runs(mesh: &Mesh, origin: DVec3, dir: DVec3, t0: f64, t1: f64, step: f64) -> usize {
        let n = ((t1 - t0) / step) as usize;
        let mut runs = 0;
        let mut was_inside = false;
        for i in 0..=n {
            let inside = contains(mesh, origin + (t0 + i as f64 * step) * dir);
            if inside && !was_inside {
                runs += 1;
            }
            was_inside = inside;
        }
        runs
    }

    fn quads(dims: [usize; 3]) -> usize {
        let [a, b, c] = dims.map(|d| d - 1);
        2 * (a * b + a * c + b * c)
    }

    #[test]
    fn demo_needs_no_reorientation() {
        // The split's tables are positive on a right-handed grid and the duct
        // map preserves orientation: nothing is reoriented.
        let m = demo_mesh_sized(DemoSize::Small).unwrap();
        assert_eq!(m.report().reoriented, 0);
    }

    #[test]
    fn demo_counts_as_designed() {
        let expect = [
            (DemoSize::Small, 3_321, 12_800, 27_008, 2_816),
            (DemoSize::Default, 44_541, 200_000, 408_800, 17_600),
        ];
        for (size, verts, tets, faces, boundary) in expect {
            let m = demo_mesh_sized(size).unwrap();
            let cells = size.cells();
            assert_eq!(m.vertex_count(), verts, "{size:?}");
            assert_eq!(cells.vertex_count(), verts);
            assert_eq!(m.tet_count(), tets, "{size:?}");
            assert_eq!(cells.tet_count(), tets);
            assert_eq!(structured::tet_count(cells.dims()), tets);
            assert_eq!(m.face_count(), faces, "{size:?}");
            assert_eq!(m.boundary().len(), boundary, "{size:?}");
            assert_eq!(2 * quads(cells.dims()), boundary);
        }
        assert_eq!(DemoSize::default(), DemoSize::Default);
    }

    #[test]
    fn demo_has_no_inverted_or_flat_tets() {
        for size in [DemoSize::Small, DemoSize::Default] {
            let m = demo_mesh_sized(size).unwrap();
            let r = m.report();
            assert_eq!(r.inverted, 0, "{size:?}");
            assert_eq!(r.zero_volume, 0, "{size:?}");
            assert_eq!(r.dropped_repeated, 0, "{size:?}");
            assert!(r.warnings.is_empty());
            // Not merely non-zero: no sliver far below the typical cell.
            let min = (0..m.tet_count())
                .map(|t| m.tet_volume(TetId(t as u32)))
                .fold(f64::INFINITY, f64::min);
            let mean = m.volume() / m.tet_count() as f64;
            assert!(min > 0.1 * mean, "{size:?}: min {min}, mean {mean}");
        }
    }

    #[test]
    fn demo_is_conforming() {
        for size in [DemoSize::Small, DemoSize::Default] {
            let m = demo_mesh_sized(size).unwrap();
            let topo = m.face_table();
            let (t, b) = (m.tet_count(), topo.boundary_faces.len());
            assert_eq!(topo.faces.len(), (4 * t + b) / 2);
            let mut interior = 0;
            for cells in &topo.face_cells {
                assert!(!cells[0].is_none());
                if !cells[1].is_none() {
                    interior += 1;
                    assert_ne!(cells[0], cells[1]);
                }
            }
            assert_eq!(interior + b, topo.faces.len());
            assert_eq!(2 * interior + b, 4 * t);
            assert!(topo.tet_faces.iter().flatten().all(|f| !f.is_none()));
            // The boundary vertices are exactly the grid's surface points.
            let [ni, nj, nk] = size.cells().dims();
            let surface = ni * nj * nk - (ni - 2) * (nj - 2) * (nk - 2);
            assert_eq!(topo.boundary_vertex_count(), surface);
        }
    }

    #[test]
    fn demo_fields_in_unit_range_and_varied() {
        for size in [DemoSize::Small, DemoSize::Default] {
            let m = demo_mesh_sized(size).unwrap();
            assert_eq!(m.field_names(), FIELD_NAMES.to_vec());
            assert_eq!(m.active_field().unwrap().name, "flow");
            for f in m.fields() {
                assert_eq!(f.values.len(), m.vertex_count());
                assert!(f.values.iter().all(|v| v.is_finite()));
                let (lo, hi) = f.range().unwrap();
                assert!(lo >= 0.0 && hi <= 1.0, "{}: [{lo}, {hi}]", f.name);
                assert!(hi - lo > 0.5, "{} nearly constant: [{lo}, {hi}]", f.name);
            }
            let (lo, hi) = m.fields()[3].range().unwrap();
            assert_eq!((lo, hi), (0.0, 1.0));
        }
    }

    #[test]
    fn demo_field_features_where_documented() {
        let size = DemoSize::Default;
        let m = demo_mesh_sized(size).unwrap();
        let cells = size.cells();
        let dims = cells.dims();
        let (jc, kc) = (cells.width / 2, cells.height / 2);
        let at = |f: usize, i: usize, j: usize, k: usize| {
            m.fields()[f].values[structured::point_id(dims, i, j, k)]
        };
        // Flow on the centre line of leg A: 0.05 before the shock, 0.35 after,
        // with the whole jump within two cells of the front.
        let front = (SHOCK_STATION / LEG_LENGTH * cells.leg as f64) as usize;
        assert!((at(0, 0, jc, kc) - 0.05).abs() < 1e-3);
        assert!((at(0, front - 1, jc, kc) - 0.05).abs() < 0.01);
        assert!((at(0, front + 2, jc, kc) - 0.35).abs() < 0.01);
        // Swirl: strong in the middle of the bend, gone at the open ends.
        let mid = cells.leg + cells.bend / 2;
        assert!(at(2, mid, jc, kc) > 0.99);
        for i in [0, cells.along()] {
            for k in 0..dims[2] {
                for j in 0..dims[1] {
                    assert!(at(2, i, j, k) < 1e-3);
                }
            }
        }
        // The hottest vertex is in leg B, outer half, lower half.
        let temp = &m.fields()[1].values;
        let hottest = (0..temp.len())
            .max_by(|&a, &b| temp[a].total_cmp(&temp[b]))
            .unwrap();
        let p = m.positions()[hottest];
        assert!(p.x > 0.0 && p.y > BEND_RADIUS as f32 && p.z < 0.0, "{p}");
        assert!(temp[hottest] > 0.9);
    }

    #[test]
    fn demo_bounding_box_as_documented() {
        for size in [DemoSize::Small, DemoSize::Default] {
            let m = demo_mesh_sized(size).unwrap();
            let (lo, hi) = m.bounds();
            let half = glam::Vec3::new(0.95, 0.95, 0.45);
            assert!((lo + half).abs().max_element() < 1e-6, "{lo}");
            assert!((hi - half).abs().max_element() < 1e-6, "{hi}");
            assert!((LEG_LENGTH - 0.95).abs() < 1e-12);
            assert!((BEND_RADIUS + HALF_WIDTH - 0.95).abs() < 1e-12);
            assert!((HALF_HEIGHT - 0.45).abs() < 1e-12);
            let centre = (lo + hi) * 0.5;
            assert!(centre.length() < 1e-6, "{centre}");
            assert!((m.diagonal() - 2.834).abs() < 1e-3);
        }
    }

    #[test]
    fn demo_is_deterministic() {
        for size in [DemoSize::Small, DemoSize::Default] {
            let (a, b) = (demo_parts(size), demo_parts(size));
            assert_eq!(a.tets, b.tets);
            let bits = |p: &MeshParts| -> Vec<u32> {
                p.positions
                    .iter()
                    .flat_map(|v| v.to_array())
                    .chain(p.fields.iter().flat_map(|f| f.values.iter().copied()))
                    .map(f32::to_bits)
                    .collect()
            };
            assert_eq!(bits(&a), bits(&b));
            assert_eq!(a.fields, b.fields);
        }
    }

    #[test]
    fn demo_is_not_convex() {
        let size = DemoSize::Small;
        let m = small();
        let cells = size.cells();
        let dims = cells.dims();
        let (jc, kc) = (cells.width / 2, cells.height / 2);
        // The centres of the two open ends are mesh vertices ...
        let end_a = m.positions()[structured::point_id(dims, 0, jc, kc)].as_dvec3();
        let end_b = m.positions()[structured::point_id(dims, cells.along(), jc, kc)].as_dvec3();
        assert!((end_a - DVec3::new(LEG_LENGTH, -BEND_RADIUS, 0.0)).length() < 1e-6);
        assert!((end_b - DVec3::new(LEG_LENGTH, BEND_RADIUS, 0.0)).length() < 1e-6);
        // ... and the point-in-mesh test works near them ...
        assert!(contains(&m, end_a.lerp(end_b, 0.1)));
        assert!(contains(&m, end_a.lerp(end_b, 0.9)));
        // ... but the midpoint of the segment between them is outside, which
        // a convex set cannot have.
        assert!(!contains(&m, end_a.lerp(end_b, 0.5)));
    }

    #[test]
    fn demo_rays_leave_and_reenter() {
        let m = small();
        // Along y through the gap: leg A, gap, leg B.
        let runs = inside_runs(&m, DVec3::new(0.5, 0.0, 0.013), DVec3::Y, -1.2, 1.2, 0.0101);
        assert_eq!(runs, 2);
        // A three-quarter view, direction (1, 1, 1): the legs overlap.
        let runs = inside_runs(
            &m,
            DVec3::new(0.47, -0.03, 0.02),
            DVec3::ONE,
            -1.0,
            1.0,
            0.0051,
        );
        assert_eq!(runs, 2);
        // And from the other diagonal side, through the bend and leg B.
        let runs = inside_runs(
            &m,
            DVec3::new(-0.2, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.3),
            -1.5,
            1.5,
            0.0051,
        );
        assert_eq!(runs, 2);
    }

    #[test]
    fn demo_volume_matches_pappus() {
        let area = 4.0 * HALF_WIDTH * HALF_HEIGHT;
        let legs = area * 2.0 * LEG_LENGTH;
        let bend = area * PI * BEND_RADIUS;
        let continuous = legs + bend;
        assert!((continuous - 2.384_522).abs() < 1e-6);
        for size in [DemoSize::Small, DemoSize::Default] {
            let m = demo_mesh_sized(size).unwrap();
            let v = m.volume();
            let nb = size.cells().bend as f64;
            let step = PI / nb;
            // Planar-faced cells: the polygonal bend, exactly (up to the f32
            // rounding of the coordinates).
            let polygonal = legs + area * BEND_RADIUS * nb * step.sin();
            assert!(
                (v - polygonal).abs() < 1e-5 * polygonal,
                "{size:?}: {v} vs {polygonal}"
            );
            // The chord error: 0 <= π - nb sin(π/nb) <= π (π/nb)² / 6.
            let bound = bend * step * step / 6.0;
            let deficit = continuous - v;
            assert!(
                deficit > 0.0 && deficit <= bound + 1e-5,
                "{size:?}: deficit {deficit}, bound {bound}"
            );
            assert!(deficit / continuous < 0.01);
        }
    }
}
