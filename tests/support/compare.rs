//! The reference per pixel, the image model's tolerances, and a tally that
//! collects mismatches and reports them all at once.

use crate::camera::SpecView;
use crate::reference::{integrate, RayRef, RefMesh, RefOptics, RefTf};
use crate::silhouette::Boundary;
use crate::vec::V3;
use tetcast_core::Mesh;

/// Absolute tolerance on raw `C` (per channel) and `A` (image model).
pub const COLOR_TOL: f64 = 2e-3;
/// Relative tolerance on thickness (image model).
pub const THICKNESS_REL: f64 = 1e-5;
/// The thickness tolerance's floor, relative to the bounding-box diagonal
/// (image model: grazing rays, since inputs are `f32`).
pub const THICKNESS_DIAG: f64 = 1e-7;
/// Distance from a silhouette edge, relative to the bounding-box diagonal,
/// inside which pixels are not compared (image model).
pub const SILHOUETTE_REL: f64 = 1e-6;

/// Whether `got` is the thickness `want` to the image model's tolerance:
/// `1e-5` relative, or `1e-7` of the bounding-box diagonal where that is
/// larger.
pub fn thickness_ok(got: f64, want: f64, diag: f64) -> bool {
    (got - want).abs() <= (THICKNESS_REL * want.abs()).max(THICKNESS_DIAG * diag)
}

/// Why a pixel is not compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Excluded {
    /// Its ray passes within the margin of a silhouette edge.
    Silhouette,
    /// Its ray passes through overlapping (inverted) cells, where the
    /// integral is not defined.
    Fold,
}

/// The reference for a whole mesh: cells and boundary.
#[derive(Clone, Debug)]
pub struct Reference {
    /// The cells.
    pub mesh: RefMesh,
    /// The boundary, for the silhouette rule.
    pub boundary: Boundary,
}

/// The reference value of one pixel.
#[derive(Clone, Debug)]
pub struct PixelRef {
    /// The ray.
    pub ray: (V3, V3),
    /// The traced segments.
    pub trace: RayRef,
    /// Set when the pixel is not to be compared.
    pub excluded: Option<Excluded>,
}

impl Reference {
    /// Build from a mesh's active field.
    pub fn new(m: &Mesh) -> Reference {
        let mesh = RefMesh::from_mesh(m);
        let boundary = Boundary::new(&mesh.pos, &mesh.tets);
        Reference { mesh, boundary }
    }

    /// The image model's silhouette margin for this mesh.
    pub fn margin(&self) -> f64 {
        SILHOUETTE_REL * self.mesh.diag()
    }

    /// Trace pixel `(i, j)` of `view`.
    pub fn pixel(&self, view: &SpecView, i: u32, j: u32) -> PixelRef {
        let (o, d) = view.ray(i, j);
        let trace = self.mesh.trace(o, d);
        let excluded = if self
            .boundary
            .near_silhouette(o, d, view.eye_point(), self.margin())
        {
            Some(Excluded::Silhouette)
        } else if trace.overlap {
            Some(Excluded::Fold)
        } else {
            None
        };
        PixelRef {
            ray: (o, d),
            trace,
            excluded,
        }
    }

    /// Bounds `(lo, hi)` on the crossing count of pixel `(i, j)` under the
    /// renderer's symbolic perturbation: the ray moved by `(delta, delta *
    /// 1e-3)` in the image plane, the direction `(e, e^2)` along the image
    /// axes that the renderer's tie-break follows. `lo` counts its pieces
    /// longer than `1e3 delta` (those that do not vanish as the move does),
    /// `hi` all its pieces. A renderer that drops no segment and counts none
    /// twice lies in between; where the unmoved ray runs through a vertex or
    /// an edge the pieces that vanish have zero length in exact arithmetic,
    /// and whether the renderer's rounded depths give them a positive length
    /// is not specified.
    pub fn perturbed_crossings(
        &self,
        view: &SpecView,
        i: u32,
        j: u32,
        delta: f64,
    ) -> (usize, usize) {
        let (o, d) = view.ray_shifted(i, j, delta, delta * 1e-3);
        let tr = self.mesh.trace(o, d);
        (tr.crossings(1e3 * delta), tr.crossings(0.0))
    }

    /// Bounds `(lo, hi)` on the crossing count of the ray `(o, d)` that hold
    /// for every line next to it: the ray itself and copies moved by `delta`
    /// in eight directions across it (and, for rays from an eye, with the
    /// origin moved by `delta` along it both ways). `lo` is their common
    /// count of pieces longer than `1e3 delta`: no renderer may drop one.
    /// `hi` is the number of distinct cells any of them meets: a line meets a
    /// cell at most once, and which of the cells that only touch the ray
    /// (at a vertex or edge it passes through) a renderer's rounded geometry
    /// gives a positive length is not specified. `None` when the counts of
    /// long pieces disagree (the ray is not stable at this scale) or a trace
    /// passes through overlapping cells.
    pub fn stable_crossings(&self, o: V3, d: V3, delta: f64) -> Option<(usize, usize)> {
        let a = if d.x.abs() < 0.9 {
            V3::new(1.0, 0.0, 0.0)
        } else {
            V3::new(0.0, 1.0, 0.0)
        };
        let e1 = d.cross(a).unit();
        let e2 = d.cross(e1);
        let mut rays = vec![(o, d), (o + d * delta, d), (o - d * delta, d)];
        for k in 0..8 {
            let th = k as f64 * std::f64::consts::FRAC_PI_4;
            let s = (e1 * th.cos() + e2 * th.sin()) * delta;
            rays.push((o + s, d));
            rays.push((o, (d + s).unit()));
        }
        // Every moved ray stays within `delta (1 + t)` of this one, and t is
        // at most the distance to the far side of the bounding box.
        let (lo_b, hi_b) = (self.mesh.lo, self.mesh.hi);
        let far = (o - (lo_b + hi_b) * 0.5).len() + self.mesh.diag();
        let cands = self
            .mesh
            .candidates(o, d, 4.0 * delta * (1.0 + far) + 1e-9 * self.mesh.diag());
        let mut lo = None;
        let mut met: Vec<u32> = Vec::new();
        for (ro, rd) in rays {
            let tr = self.mesh.trace_among(cands.iter().copied(), ro, rd);
            if tr.overlap {
                return None;
            }
            let n = tr.crossings(1e3 * delta);
            if *lo.get_or_insert(n) != n {
                return None;
            }
            met.extend(tr.segs.iter().map(|s| s.tet));
        }
        met.sort_unstable();
        met.dedup();
        lo.map(|l| (l, met.len()))
    }
}

impl PixelRef {
    /// The integral of this pixel's ray.
    pub fn value(&self, tf: &RefTf, optics: RefOptics) -> [f64; 4] {
        integrate(&self.trace.segs, tf, optics)
    }
}

/// A tally of comparisons: counts, worst errors and failure messages.
#[derive(Debug, Default)]
pub struct Tally {
    /// What is compared.
    pub label: String,
    /// Pixels compared.
    pub compared: usize,
    /// Pixels left out by the silhouette rule.
    pub silhouette: usize,
    /// Pixels left out because of folds.
    pub folds: usize,
    /// Worst colour error seen (absolute).
    pub worst_color: f64,
    /// Worst thickness error seen (relative).
    pub worst_thickness: f64,
    /// Failures (first few kept in full).
    pub failures: Vec<String>,
    /// Failures in all.
    pub failed: usize,
}

impl Tally {
    /// A new tally.
    pub fn new(label: impl Into<String>) -> Tally {
        Tally {
            label: label.into(),
            ..Default::default()
        }
    }

    /// Count an excluded pixel.
    pub fn exclude(&mut self, why: Excluded) {
        match why {
            Excluded::Silhouette => self.silhouette += 1,
            Excluded::Fold => self.folds += 1,
        }
    }

    /// Record a failure unless `ok`.
    pub fn check(&mut self, ok: bool, msg: impl FnOnce() -> String) {
        if !ok {
            self.failed += 1;
            if self.failures.len() < 12 {
                self.failures.push(msg());
            }
        }
    }

    /// Compare a raw pixel `(C, A)` with the reference.
    pub fn color(&mut self, at: (u32, u32), got: [f32; 4], want: [f64; 4]) {
        self.compared += 1;
        let err = (0..4)
            .map(|c| (got[c] as f64 - want[c]).abs())
            .fold(0.0, f64::max);
        self.worst_color = self.worst_color.max(err);
        self.check(err <= COLOR_TOL, || {
            format!("pixel {at:?}: got {got:?}, want {want:?} (error {err:.3e})")
        });
    }

    /// Compare a thickness with the reference.
    pub fn thickness(&mut self, at: (u32, u32), got: f32, want: f64, diag: f64) {
        self.compared += 1;
        let got = got as f64;
        let rel = (got - want).abs() / want.abs().max(1e-300);
        if want != 0.0 {
            self.worst_thickness = self.worst_thickness.max(rel);
        }
        self.check(thickness_ok(got, want, diag), || {
            format!("pixel {at:?}: thickness {got}, want {want} (relative error {rel:.3e})")
        });
    }

    /// Compare a crossing count with bounds `(lo, hi)` (equal for rays in
    /// general position).
    pub fn crossings(&mut self, at: (u32, u32), got: f32, (lo, hi): (usize, usize)) {
        self.compared += 1;
        let ok = got >= lo as f32 && got <= hi as f32 && got.fract() == 0.0;
        self.check(ok, || {
            format!("pixel {at:?}: crossings {got}, want {lo}..={hi}")
        });
    }

    /// Print a summary and panic if anything failed.
    pub fn finish(&self) {
        eprintln!(
            "{}: {} compared, {} near silhouettes, {} in folds, worst colour error {:.2e}, worst thickness error {:.2e}",
            self.label, self.compared, self.silhouette, self.folds, self.worst_color, self.worst_thickness
        );
        assert!(self.compared > 0, "{}: nothing was compared", self.label);
        assert!(
            self.failed == 0,
            "{}: {} of {} comparisons failed:\n{}",
            self.label,
            self.failed,
            self.compared,
            self.failures.join("\n")
        );
    }
}
