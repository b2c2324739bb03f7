//! The mesh model: flat arrays of positions, tetrahedra and point fields, and
//! the compact adjacency the ray walk runs on (`topology.rs`).
//!
//! A [`Mesh`] is always valid once constructed: indices are in range,
//! coordinates finite, every tetrahedron positively oriented (or flagged as
//! zero-volume), and its adjacency built (per cell four packed
//! [`Neighbor`]s and the boundary faces; the full face table is built on
//! demand, [`Mesh::face_table`]). Readers produce a [`MeshParts`]
//! and hand it to [`Mesh::new`], so every source goes through the same checks.
//!
//! # Policies
//! - **Orientation** is judged by the exact `orient3d` predicate. Every cell
//!   with negative volume is reoriented (its last two vertices swapped), so
//!   that the walk can rely on positive cells. A cell is counted as
//!   **inverted** when its sign is against the mesh's majority: a generator
//!   that writes every cell left-handed (a left-handed structured grid) is
//!   consistent, not inverted, while the few cells of a folded grid that
//!   disagree with their neighbours are.
//! - **Zero-volume tetrahedra** (exactly flat) are kept, counted, and given the
//!   orientation the majority of the mesh had before reorientation, so that a
//!   structured grid's collapsed hexahedra keep their generator's order. The
//!   walk passes through them with a zero-length segment.
//! - **Tetrahedra that repeat a vertex id** are *dropped with a warning*: they
//!   have no interior and no consistent faces, and dropping them keeps files
//!   from mesh generators that emit a few of them renderable. The count is in
//!   [`MeshReport::dropped_repeated`] and a line is added to
//!   [`MeshReport::warnings`].
//! - **Repeated tetrahedra** (the same four vertex ids twice, in any order)
//!   are *dropped with a warning* too, keeping the first: left in, the two
//!   copies would share all four faces and make every face interior. They
//!   show in the topology (a cell whose four neighbours are one cell, or a
//!   face of three cells), so a mesh without them pays one scan. The count
//!   is in [`MeshReport::dropped_duplicate`].
//! - **Coordinates** must be finite, and the bounding box's diagonal must be
//!   a finite `f32` (coordinates near `3e38` overflow it, and every scale
//!   taken from it with them).
//! - **Field values** may be non-finite in a mesh (`info` counts them); the
//!   field that is rendered must not be ([`Field::check_finite`]).
//! - **A face shared by more than two tetrahedra** is an error
//!   ([`MeshError::NonManifold`]).

use crate::ids::{Neighbor, TetId, VertId};
use crate::progress::{Progress, Silent};
pub use crate::topology::Topology;
use crate::topology::{build_adjacency, face_table, BoundarySlot};
use glam::Vec3;
use rayon::prelude::*;
use std::fmt;
use std::sync::Arc;

/// The local faces of a positively oriented tetrahedron `[a, b, c, d]`.
///
/// Face `i` is opposite vertex `i`, and its vertex order makes
/// `(v1 - v0) x (v2 - v0)` point out of the tetrahedron.
pub const LOCAL_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// The largest tetrahedron count a mesh may have: face slots `4 t + i` must
/// fit a `u32`, and the renderer packs cell ids into 30 bits.
pub const MAX_TETS: usize = 1 << 30;

/// One named point field: one `f32` per vertex.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// Name used by `--field`.
    pub name: String,
    /// One value per vertex.
    pub values: Vec<f32>,
}

impl Field {
    /// Create a field.
    pub fn new(name: impl Into<String>, values: Vec<f32>) -> Self {
        Field {
            name: name.into(),
            values,
        }
    }

    /// The number of NaN and infinite values.
    pub fn non_finite(&self) -> usize {
        self.values.par_iter().filter(|v| !v.is_finite()).count()
    }

    /// Check that every value is finite, naming the first point that is not:
    /// the field about to be rendered, where one NaN spreads to whole rays.
    pub fn check_finite(&self) -> Result<(), MeshError> {
        match self.values.iter().position(|v| !v.is_finite()) {
            Some(vertex) => Err(MeshError::NonFiniteField {
                name: self.name.clone(),
                vertex,
                value: self.values[vertex],
                count: self.non_finite(),
            }),
            None => Ok(()),
        }
    }

    /// Minimum and maximum over finite values, or `None` when there is none.
    pub fn range(&self) -> Option<(f32, f32)> {
        // Min and max are exact, so the parallel reduction is the
        // sequential fold's result.
        let empty = || (f32::INFINITY, f32::NEG_INFINITY);
        let (lo, hi) = self
            .values
            .par_iter()
            .filter(|v| v.is_finite())
            .fold(empty, |(lo, hi), &v| (least(lo, v), most(hi, v)))
            .reduce(empty, |(a, b), (c, d)| (least(a, c), most(b, d)));
        (lo <= hi).then_some((lo, hi))
    }
}

/// The lesser of two finite values, `-0` below `0`, so a parallel
/// reduction gives the same zero whatever its order.
fn least(a: f32, b: f32) -> f32 {
    if b < a || (b == a && b.is_sign_negative()) {
        b
    } else {
        a
    }
}

/// The greater of two finite values, `0` above `-0`.
fn most(a: f32, b: f32) -> f32 {
    if b > a || (b == a && b.is_sign_positive()) {
        b
    } else {
        a
    }
}

/// What a reader produces: unchecked arrays, before validation and topology.
#[derive(Clone, Debug, Default)]
pub struct MeshParts {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Tetrahedra as four vertex ids, in any orientation.
    pub tets: Vec<[VertId; 4]>,
    /// Point fields; each must have one value per vertex.
    pub fields: Vec<Field>,
    /// Warnings from the reader (trailing bytes, ignored sections, ...).
    pub warnings: Vec<String>,
}

/// Errors from [`Mesh::new`].
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    /// The mesh has no tetrahedra.
    #[error("the mesh has no tetrahedra")]
    Empty,
    /// Every tetrahedron repeats a vertex id, so none is left.
    #[error("all {0} tetrahedra repeat a vertex id (a cell needs four distinct vertices), so none is left")]
    AllRepeated(usize),
    /// The bounding box is too large for single precision.
    #[error("the bounding box's diagonal {0:.3e} is beyond single precision (f32 max 3.4e38): scale the coordinates down")]
    Extent(f64),
    /// A field to be rendered holds a NaN or infinite value.
    #[error("field {name:?} is {value} at point {vertex} ({count} non-finite values in all): the rendered field must be finite")]
    NonFiniteField {
        /// Field name.
        name: String,
        /// The first point.
        vertex: usize,
        /// Its value.
        value: f32,
        /// How many values are not finite.
        count: usize,
    },
    /// More vertices or tetrahedra than the `u32` tables can name.
    #[error("too many {what}: {count} (the limit is {} tetrahedra and {} vertices)", MAX_TETS - 1, u32::MAX - 1)]
    TooLarge {
        /// "vertices" or "tetrahedra".
        what: &'static str,
        /// The count found.
        count: usize,
    },
    /// A tetrahedron names a vertex that does not exist.
    #[error("tetrahedron {tet} names vertex {vertex}, but there are only {vertices} vertices")]
    IndexOutOfRange {
        /// The tetrahedron's position in the input.
        tet: usize,
        /// The bad vertex id.
        vertex: u32,
        /// The number of vertices.
        vertices: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate {value:?}")]
    NonFinite {
        /// The vertex.
        vertex: usize,
        /// Its position.
        value: [f32; 3],
    },
    /// A field does not have one value per vertex.
    #[error("field {name:?} has {len} values for {vertices} vertices")]
    FieldLength {
        /// Field name.
        name: String,
        /// Its length.
        len: usize,
        /// Vertex count.
        vertices: usize,
    },
    /// A face is shared by more than two tetrahedra.
    #[error("non-manifold face {face:?}: shared by {count} tetrahedra (first {first:?})")]
    NonManifold {
        /// The face's vertex ids, sorted.
        face: [u32; 3],
        /// How many tetrahedra share it.
        count: usize,
        /// Up to three of them (input positions).
        first: Vec<usize>,
    },
}

/// Counts and warnings from building a mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshReport {
    /// Tetrahedra with exactly zero volume, kept.
    pub zero_volume: usize,
    /// Tetrahedra whose orientation is against the mesh's majority (all
    /// negative cells are reoriented; these are the ones that disagree with
    /// their generator's handedness).
    pub inverted: usize,
    /// Tetrahedra reoriented in all (negative volume), including a whole
    /// left-handed mesh.
    pub reoriented: usize,
    /// Tetrahedra that repeated a vertex id, dropped.
    pub dropped_repeated: usize,
    /// Tetrahedra with the same four vertices as an earlier one, dropped.
    pub dropped_duplicate: usize,
    /// Human-readable warnings, from the reader and from validation.
    pub warnings: Vec<String>,
}

/// A validated tetrahedral mesh with point fields and its adjacency.
///
/// The big arrays are shared (`Arc`), so a renderer reads the mesh's own
/// positions, cells and neighbours instead of copying them, and cloning a
/// mesh copies only its fields.
#[derive(Clone)]
pub struct Mesh {
    positions: Arc<[Vec3]>,
    tets: Arc<[[VertId; 4]]>,
    /// Per cell, the neighbour across each face, with its back-slot: the
    /// walk's whole adjacency and the only per-face data kept.
    neighbors: Arc<[[Neighbor; 4]]>,
    /// The boundary faces in face-id order, as (cell, slot).
    boundary: Vec<BoundarySlot>,
    zero_volume: Vec<bool>,
    fields: Vec<Field>,
    active: usize,
    report: MeshReport,
    /// The bounding box, found while the positions were checked.
    bounds: (Vec3, Vec3),
    /// The sum of the cells' volumes ([`Mesh::volume`]), taken in the
    /// parallel pass that reorients them.
    volume: f64,
}

impl fmt::Debug for Mesh {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Mesh")
            .field("vertices", &self.positions.len())
            .field("tets", &self.tets.len())
            .field("faces", &self.face_count())
            .field("fields", &self.field_names())
            .finish()
    }
}

/// The mesh arrays a renderer shares instead of copying.
pub(crate) struct Shared {
    pub(crate) positions: Arc<[Vec3]>,
    pub(crate) tets: Arc<[[VertId; 4]]>,
    pub(crate) neighbors: Arc<[[Neighbor; 4]]>,
}

/// `6 x` signed volume of `[a, b, c, d]`, exact in sign (Shewchuk's
/// adaptive `orient3d`), positive when `d` is on the side `(b-a) x (c-a)`
/// points to.
pub fn orient(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> f64 {
    let p = |v: Vec3| robust::Coord3D {
        x: v.x as f64,
        y: v.y as f64,
        z: v.z as f64,
    };
    -robust::orient3d(p(a), p(b), p(c), p(d))
}

impl Mesh {
    /// Validate `parts`, reorient inverted cells, drop cells that repeat a
    /// vertex, and build the topology.
    ///
    /// ```
    /// use tetcast_core::{Mesh, MeshParts, VertId, Field};
    /// use glam::Vec3;
    /// let parts = MeshParts {
    ///     positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
    ///     tets: vec![[VertId(0), VertId(2), VertId(1), VertId(3)]], // inverted
    ///     fields: vec![Field::new("s", vec![0.0, 1.0, 2.0, 3.0])],
    ///     warnings: vec![],
    /// };
    /// let mesh = Mesh::new(parts).unwrap();
    /// assert_eq!(mesh.report().reoriented, 1);
    /// // One cell is its own majority: reoriented, but not "inverted".
    /// assert_eq!(mesh.report().inverted, 0);
    /// assert_eq!(mesh.face_count(), 4);
    /// assert_eq!(mesh.boundary().len(), 4);
    /// ```
    pub fn new(parts: MeshParts) -> Result<Mesh, MeshError> {
        Mesh::new_with(parts, &Silent)
    }

    /// [`Mesh::new`], saying to `progress` which stage is under way (a
    /// note on the caller's current work: the checks of the points and
    /// cells, then the topology), so a long load's report moves while the
    /// mesh is built. Only notes are given, no steps.
    pub fn new_with(parts: MeshParts, progress: &dyn Progress) -> Result<Mesh, MeshError> {
        let MeshParts {
            positions,
            mut tets,
            fields,
            warnings,
        } = parts;
        let nv = positions.len();
        if nv >= u32::MAX as usize {
            return Err(MeshError::TooLarge {
                what: "vertices",
                count: nv,
            });
        }
        // Face slots are numbered 4 t + i in a u32 while the topology is built.
        if tets.len() >= MAX_TETS {
            return Err(MeshError::TooLarge {
                what: "tetrahedra",
                count: tets.len(),
            });
        }
        // Every pass below is a parallel map, count or first-position
        // search, so its result does not depend on the thread count.
        progress.advance(0, "checking the points");
        let (lo, hi, finite) = bounds(&positions);
        if !finite {
            let i = positions
                .par_iter()
                .position_first(|p| !p.is_finite())
                .unwrap_or(0);
            return Err(MeshError::NonFinite {
                vertex: i,
                value: positions[i].to_array(),
            });
        }
        let diagonal = (hi.as_dvec3() - lo.as_dvec3()).length();
        if nv > 0 && diagonal > f32::MAX as f64 {
            return Err(MeshError::Extent(diagonal));
        }
        for f in &fields {
            if f.values.len() != nv {
                return Err(MeshError::FieldLength {
                    name: f.name.clone(),
                    len: f.values.len(),
                    vertices: nv,
                });
            }
        }
        let mut report = MeshReport {
            warnings,
            ..MeshReport::default()
        };
        progress.advance(0, "checking the cells");
        // One pass over the cells: indices, repeated vertices and the
        // orientation by the exact predicate; then one tally of the result.
        let mut signs: Vec<Sign> = tets.par_iter().map(|t| Sign::of(t, &positions)).collect();
        let tally = Tally::of(&signs);
        if tally.out_of_range > 0 {
            let i = signs
                .par_iter()
                .position_first(|&s| s == Sign::OutOfRange)
                .unwrap_or(0);
            return Err(MeshError::IndexOutOfRange {
                tet: i,
                vertex: tets[i]
                    .iter()
                    .find(|v| v.idx() >= nv)
                    .map_or(u32::MAX, |v| v.0),
                vertices: nv,
            });
        }
        report.dropped_repeated = tally.repeats;
        // Input positions of the kept cells, for error messages; `None`
        // while they are the identity (no cell dropped), which costs nothing.
        let mut input_index: Option<Vec<u32>> = None;
        if report.dropped_repeated > 0 {
            input_index = Some(
                (0..tets.len() as u32)
                    .filter(|&i| signs[i as usize] != Sign::Repeats)
                    .collect(),
            );
            let keep: Vec<bool> = signs.par_iter().map(|&s| s != Sign::Repeats).collect();
            retain_by(&mut tets, &keep);
            retain_by(&mut signs, &keep);
            report.warnings.push(format!(
                "dropped {} tetrahedra that repeat a vertex id",
                report.dropped_repeated
            ));
        }
        if tets.is_empty() {
            return Err(match report.dropped_repeated {
                0 => MeshError::Empty,
                n => MeshError::AllRepeated(n),
            });
        }
        let (negative, positive) = (tally.negative, tally.positive);
        let flip_flat = negative > positive;
        // Reoriented and summed in one pass, by fixed chunks of cells.
        let mut volume: f64 = tets
            .par_chunks_mut(VOLUME_CHUNK)
            .zip(signs.par_chunks(VOLUME_CHUNK))
            .map(|(ts, ss)| {
                let mut sum = 0.0;
                for (t, &s) in ts.iter_mut().zip(ss) {
                    if s == Sign::Negative || (s == Sign::Flat && flip_flat) {
                        t.swap(2, 3);
                    }
                    sum += signed_volume(&positions, t);
                }
                sum
            })
            .collect::<Vec<f64>>()
            .into_iter()
            .sum();
        let in_input = |e: MeshError, input_index: &Option<Vec<u32>>| match (e, input_index) {
            (MeshError::NonManifold { face, count, first }, Some(ix)) => MeshError::NonManifold {
                face,
                count,
                first: first.iter().map(|&t| ix[t] as usize).collect(),
            },
            (other, _) => other,
        };
        progress.advance(0, "building the topology");
        // Repeated cells show in the adjacency: twins (a cell whose four
        // neighbours are one cell) or, with three copies, a face of three.
        let adjacency = match build_adjacency(nv, &tets) {
            Ok(a) if !has_twins(&a.neighbors) => a,
            first => {
                let keep = first_copies(&tets);
                let dropped = keep.iter().filter(|&&k| !k).count();
                if dropped == 0 {
                    first.map_err(|e| in_input(e, &input_index))?
                } else {
                    let mut ix = input_index.unwrap_or_else(|| (0..tets.len() as u32).collect());
                    retain_by(&mut tets, &keep);
                    retain_by(&mut ix, &keep);
                    retain_by(&mut signs, &keep);
                    volume = total_volume(&positions, &tets);
                    input_index = Some(ix);
                    report.dropped_duplicate = dropped;
                    report.warnings.push(format!(
                        "dropped {dropped} tetrahedra that repeat an earlier one (the same four vertex ids)"
                    ));
                    build_adjacency(nv, &tets).map_err(|e| in_input(e, &input_index))?
                }
            }
        };
        drop(input_index);
        let zero_volume: Vec<bool> = signs.par_iter().map(|&s| s == Sign::Flat).collect();
        let tally = match report.dropped_duplicate {
            0 => tally,
            _ => Tally::of(&signs),
        };
        report.inverted = tally.positive.min(tally.negative);
        report.reoriented = tally.negative;
        report.zero_volume = tally.flat;
        drop(signs);
        Ok(Mesh {
            positions: positions.into(),
            tets: tets.into(),
            neighbors: adjacency.neighbors,
            boundary: adjacency.boundary,
            zero_volume,
            fields,
            active: 0,
            report,
            bounds: (lo, hi),
            volume,
        })
    }

    /// Vertex positions.
    #[inline]
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Tetrahedra, positively oriented (or flat).
    #[inline]
    pub fn tets(&self) -> &[[VertId; 4]] {
        &self.tets
    }

    /// Per tetrahedron: is it exactly flat?
    #[inline]
    pub fn zero_volume(&self) -> &[bool] {
        &self.zero_volume
    }

    /// Per cell, the neighbour across the face opposite each vertex (with
    /// the face's slot in that neighbour), or [`Neighbor::NONE`] on the
    /// boundary.
    #[inline]
    pub fn neighbors(&self) -> &[[Neighbor; 4]] {
        &self.neighbors
    }

    /// The boundary faces, as (cell, slot), in face-id order.
    #[inline]
    pub fn boundary(&self) -> &[BoundarySlot] {
        &self.boundary
    }

    /// The boundary faces' vertices, oriented outward, in face-id order.
    pub fn boundary_triangles(&self) -> impl ExactSizeIterator<Item = [VertId; 3]> + '_ {
        self.boundary.iter().map(|b| b.vertices(&self.tets))
    }

    /// Per vertex: does it lie on a boundary face?
    pub fn boundary_vertex(&self) -> Vec<bool> {
        let mut on = vec![false; self.positions.len()];
        for f in self.boundary_triangles() {
            for v in f {
                on[v.idx()] = true;
            }
        }
        on
    }

    /// Number of vertices on the boundary.
    pub fn boundary_vertex_count(&self) -> usize {
        self.boundary_vertex().iter().filter(|&&b| b).count()
    }

    /// Number of unique faces: each cell has four, an interior face is
    /// shared by two.
    pub fn face_count(&self) -> usize {
        (4 * self.tets.len() + self.boundary.len()) / 2
    }

    /// The full face table (unique faces, their cells, each cell's faces),
    /// built now from the adjacency: linear time, and as large as the
    /// adjacency again, so build it only where faces must be numbered.
    pub fn face_table(&self) -> Topology {
        face_table(self.positions.len(), &self.tets, &self.neighbors)
    }

    /// The shared arrays a renderer reads.
    pub(crate) fn shared(&self) -> Shared {
        Shared {
            positions: Arc::clone(&self.positions),
            tets: Arc::clone(&self.tets),
            neighbors: Arc::clone(&self.neighbors),
        }
    }

    /// What validation found.
    pub fn report(&self) -> &MeshReport {
        &self.report
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of tetrahedra.
    pub fn tet_count(&self) -> usize {
        self.tets.len()
    }

    /// All point fields.
    pub fn fields(&self) -> &[Field] {
        &self.fields
    }

    /// Names of all point fields.
    pub fn field_names(&self) -> Vec<&str> {
        self.fields.iter().map(|f| f.name.as_str()).collect()
    }

    /// The active field, if the mesh has any.
    pub fn active_field(&self) -> Option<&Field> {
        self.fields.get(self.active)
    }

    /// The active scalar, one per vertex, or `None` when the mesh has no field.
    pub fn scalars(&self) -> Option<&[f32]> {
        self.active_field().map(|f| f.values.as_slice())
    }

    /// Make the field called `name` active. Returns `false` (and changes
    /// nothing) when there is no such field.
    pub fn select_field(&mut self, name: &str) -> bool {
        match self.fields.iter().position(|f| f.name == name) {
            Some(i) => {
                self.active = i;
                true
            }
            None => false,
        }
    }

    /// Add a field (replacing one of the same name). Errors if its length is
    /// not the vertex count.
    pub fn add_field(&mut self, field: Field) -> Result<(), MeshError> {
        if field.values.len() != self.positions.len() {
            return Err(MeshError::FieldLength {
                name: field.name,
                len: field.values.len(),
                vertices: self.positions.len(),
            });
        }
        if let Some(i) = self.fields.iter().position(|f| f.name == field.name) {
            self.fields[i] = field;
        } else {
            self.fields.push(field);
        }
        Ok(())
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// Length of the bounding-box diagonal.
    pub fn diagonal(&self) -> f32 {
        let (lo, hi) = self.bounds();
        (hi - lo).length()
    }

    /// The four corner positions of tetrahedron `t`.
    #[inline]
    pub fn tet_points(&self, t: TetId) -> [Vec3; 4] {
        let v = self.tets[t.idx()];
        [
            self.positions[v[0].idx()],
            self.positions[v[1].idx()],
            self.positions[v[2].idx()],
            self.positions[v[3].idx()],
        ]
    }

    /// Signed volume of tetrahedron `t`, in f64.
    pub fn tet_volume(&self, t: TetId) -> f64 {
        signed_volume(&self.positions, &self.tets[t.idx()])
    }

    /// Sum of all tetrahedron volumes, in f64: [`Mesh::tet_volume`] summed
    /// in order within fixed chunks of [`VOLUME_CHUNK`] cells, and the
    /// chunks' sums in order, so the same whatever the thread count (and a
    /// plain sequential sum for a mesh of one chunk). Taken once, when the
    /// mesh is built.
    pub fn volume(&self) -> f64 {
        self.volume
    }
}

/// Cells per chunk of the volume's sum ([`Mesh::volume`]).
pub const VOLUME_CHUNK: usize = 1 << 16;

/// The signed volume of cell `t`, in f64.
#[inline]
fn signed_volume(positions: &[Vec3], t: &[VertId; 4]) -> f64 {
    let [a, b, c, d] = t.map(|v| positions[v.idx()].as_dvec3());
    (b - a).cross(c - a).dot(d - a) / 6.0
}

/// The sum of the cells' volumes, as [`Mesh::volume`] defines it.
fn total_volume(positions: &[Vec3], tets: &[[VertId; 4]]) -> f64 {
    tets.par_chunks(VOLUME_CHUNK)
        .map(|ts| ts.iter().map(|t| signed_volume(positions, t)).sum::<f64>())
        .collect::<Vec<f64>>()
        .into_iter()
        .sum()
}

/// Whether some cell shares all four faces with one other cell (the two have
/// the same vertices).
fn has_twins(neighbors: &[[Neighbor; 4]]) -> bool {
    neighbors.par_iter().any(|n| {
        let c = n[0].cell();
        c.is_some() && n.iter().all(|m| m.cell() == c)
    })
}

/// Per cell, whether it is the first with its set of four vertex ids.
fn first_copies(tets: &[[VertId; 4]]) -> Vec<bool> {
    let key = |t: &[VertId; 4]| {
        let mut k = t.map(|v| v.0);
        k.sort_unstable();
        k
    };
    let mut order: Vec<u32> = (0..tets.len() as u32).collect();
    order.sort_unstable_by_key(|&i| (key(&tets[i as usize]), i));
    let mut keep = vec![true; tets.len()];
    for w in order.windows(2) {
        if key(&tets[w[0] as usize]) == key(&tets[w[1] as usize]) {
            keep[w[1] as usize] = false;
        }
    }
    keep
}

/// Keep the items of `v` whose `keep` is true.
fn retain_by<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = keep.iter();
    v.retain(|_| k.next().copied().unwrap_or(true));
}

/// [`least`] of each coordinate.
fn least3(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(least(a.x, b.x), least(a.y, b.y), least(a.z, b.z))
}

/// [`most`] of each coordinate.
fn most3(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(most(a.x, b.x), most(a.y, b.y), most(a.z, b.z))
}

/// The axis-aligned bounding box of `positions` and whether every
/// coordinate is finite, in one pass. Min and max are exact, and [`least3`]
/// and [`most3`] order `-0` before `0` (where `Vec3::min` may return
/// either), so the parallel reduction is the sequential fold's result bit
/// for bit, whatever the thread count.
fn bounds(positions: &[Vec3]) -> (Vec3, Vec3, bool) {
    let empty = || {
        (
            Vec3::splat(f32::INFINITY),
            Vec3::splat(f32::NEG_INFINITY),
            true,
        )
    };
    positions
        .par_iter()
        .fold(empty, |(lo, hi, ok), &p| {
            (least3(lo, p), most3(hi, p), ok && p.is_finite())
        })
        .reduce(empty, |(a, b, x), (c, d, y)| {
            (least3(a, c), most3(b, d), x && y)
        })
}

/// What the first pass over the cells finds in one: its orientation by
/// the exact predicate, or why it has none.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sign {
    /// Negative volume: reoriented.
    Negative,
    /// Exactly flat: kept, in the majority's orientation.
    Flat,
    /// Positive volume.
    Positive,
    /// Repeats a vertex id: dropped.
    Repeats,
    /// Names a vertex that does not exist: an error.
    OutOfRange,
}

impl Sign {
    #[inline]
    fn of(t: &[VertId; 4], positions: &[Vec3]) -> Sign {
        let [a, b, c, d] = *t;
        let [Some(&pa), Some(&pb), Some(&pc), Some(&pd)] = t.map(|v| positions.get(v.idx())) else {
            return Sign::OutOfRange;
        };
        if a == b || a == c || a == d || b == c || b == d || c == d {
            return Sign::Repeats;
        }
        let v = orient(pa, pb, pc, pd);
        if v > 0.0 {
            Sign::Positive
        } else if v < 0.0 {
            Sign::Negative
        } else {
            Sign::Flat
        }
    }
}

/// How many cells have each [`Sign`].
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    negative: usize,
    flat: usize,
    positive: usize,
    repeats: usize,
    out_of_range: usize,
}

impl Tally {
    fn of(signs: &[Sign]) -> Tally {
        let add = |mut t: Tally, s: &Sign| {
            match s {
                Sign::Negative => t.negative += 1,
                Sign::Flat => t.flat += 1,
                Sign::Positive => t.positive += 1,
                Sign::Repeats => t.repeats += 1,
                Sign::OutOfRange => t.out_of_range += 1,
            }
            t
        };
        signs
            .par_iter()
            .fold(Tally::default, add)
            .reduce(Tally::default, |a, b| Tally {
                negative: a.negative + b.negative,
                flat: a.flat + b.flat,
                positive: a.positive + b.positive,
                repeats: a.repeats + b.repeats,
                out_of_range: a.out_of_range + b.out_of_range,
            })
    }
}

#[cfg(test)]
mod tests;
