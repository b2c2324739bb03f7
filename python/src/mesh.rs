//! A loaded mesh: read by the host's loader (the command line's messages),
//! or built from arrays through the same gate every reader goes through
//! (`Mesh::new`, and for VTK cells the readers' own split,
//! `io::cells::tetrahedralize`).
//!
//! Arrays arrive contiguous and of one dtype (float32 points and fields,
//! int64 ids; the Python package converts them), are copied into the
//! mesh's own flat arrays while the GIL is held (numpy's borrow), and the
//! mesh is then built with the GIL released.

use crate::errors::guard;
use anyhow::{anyhow, bail, Context};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use tetcast::cli::MeshArgs;
use tetcast::load::{load, select_field, Loaded};
use tetcast_core::ids::VertId;
use tetcast_core::io::cells::tetrahedralize;
use tetcast_core::io::Problem;
use tetcast_core::mesh::{Field, MeshParts};
use tetcast_core::Mesh as CoreMesh;

/// A loaded mesh (immutable; shared by the renderers made from it).
#[pyclass(module = "tetcast._tetcast", frozen)]
pub struct Mesh {
    pub loaded: Arc<Loaded>,
}

/// Named float32 fields, one value per vertex.
type Fields<'py> = Vec<(String, PyReadonlyArray1<'py, f32>)>;

fn copy_fields(fields: &Fields<'_>) -> PyResult<Vec<Field>> {
    fields
        .iter()
        .map(|(n, a)| Ok(Field::new(n.clone(), a.as_slice()?.to_vec())))
        .collect()
}

/// Point ids as `VertId`s; an id outside `u32` gets the mesh's own
/// out-of-range wording (ids inside it are checked by `Mesh::new`).
fn vert_ids(name: &str, ids: &[i64], npoints: usize) -> anyhow::Result<Vec<VertId>> {
    ids.iter()
        .enumerate()
        .map(|(i, &v)| match u32::try_from(v) {
            Ok(v) => Ok(VertId(v)),
            Err(_) => bail!(
                "{name}: {}",
                Problem::Value(format!(
                    "tetrahedron {} names vertex {v}, but there are only {npoints} vertices",
                    i / 4
                ))
            ),
        })
        .collect()
}

impl Mesh {
    fn new(loaded: Loaded) -> Mesh {
        Mesh {
            loaded: Arc::new(loaded),
        }
    }

    /// Build from parts as a reader does, select `field`, and name it `name`.
    fn build(
        name: String,
        parts: MeshParts,
        field: Option<String>,
        start: Instant,
    ) -> anyhow::Result<Loaded> {
        let mut mesh = CoreMesh::new(parts).map_err(|e| anyhow!("{name}: {}", Problem::Mesh(e)))?;
        if let Some(f) = field {
            select_field(&mut mesh, &name, &f)?;
        }
        Ok(Loaded {
            mesh,
            name,
            load_time: start.elapsed(),
        })
    }
}

fn positions(points: &PyReadonlyArray2<'_, f32>) -> PyResult<Vec<glam::Vec3>> {
    Ok(points
        .as_slice()?
        .chunks_exact(3)
        .map(|p| glam::Vec3::new(p[0], p[1], p[2]))
        .collect())
}

#[pymethods]
impl Mesh {
    /// Load a mesh file (`.vtk`, `.vtu`, `.off`, PLOT3D XYZ) or `demo`.
    #[staticmethod]
    #[pyo3(signature = (path, field=None, q=None))]
    fn read(
        py: Python<'_>,
        path: String,
        field: Option<String>,
        q: Option<PathBuf>,
    ) -> PyResult<Mesh> {
        let args = MeshArgs {
            mesh: path,
            field,
            q,
            lod: 0,
            lod_file: None,
        };
        py.allow_threads(|| guard(|| load(&args))).map(Mesh::new)
    }

    /// A mesh of points (N, 3), tetrahedra (M, 4) and fields.
    #[staticmethod]
    #[pyo3(signature = (name, points, tets, fields, field=None))]
    fn from_arrays(
        py: Python<'_>,
        name: String,
        points: PyReadonlyArray2<'_, f32>,
        tets: PyReadonlyArray2<'_, i64>,
        fields: Fields<'_>,
        field: Option<String>,
    ) -> PyResult<Mesh> {
        let start = Instant::now();
        let positions = positions(&points)?;
        let ids = tets.as_slice()?;
        let fields = copy_fields(&fields)?;
        py.allow_threads(|| {
            guard(|| {
                let ids = vert_ids(&name, ids, positions.len())?;
                let tets = ids
                    .chunks_exact(4)
                    .map(|t| [t[0], t[1], t[2], t[3]])
                    .collect();
                let parts = MeshParts {
                    positions,
                    tets,
                    fields,
                    warnings: Vec::new(),
                };
                Mesh::build(name, parts, field, start)
            })
        })
        .map(Mesh::new)
    }

    /// A mesh of VTK cells (types, offsets with one more entry than types,
    /// connectivity), split into tetrahedra as the VTK readers split them.
    #[staticmethod]
    #[pyo3(signature = (name, points, types, offsets, connectivity, fields, field=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_cells(
        py: Python<'_>,
        name: String,
        points: PyReadonlyArray2<'_, f32>,
        types: PyReadonlyArray1<'_, i64>,
        offsets: PyReadonlyArray1<'_, i64>,
        connectivity: PyReadonlyArray1<'_, i64>,
        fields: Fields<'_>,
        field: Option<String>,
    ) -> PyResult<Mesh> {
        let start = Instant::now();
        let positions = positions(&points)?;
        let (types, offsets, conn) = (
            types.as_slice()?,
            offsets.as_slice()?,
            connectivity.as_slice()?,
        );
        let fields = copy_fields(&fields)?;
        py.allow_threads(|| {
            guard(|| {
                let offsets = offsets
                    .iter()
                    .map(|&o| usize::try_from(o))
                    .collect::<Result<Vec<usize>, _>>()
                    .map_err(|_| {
                        anyhow!(
                            "{name}: {}",
                            Problem::Value("a cell offset is negative".into())
                        )
                    })?;
                let split = tetrahedralize(positions.len(), types, &offsets, conn)
                    .map_err(|p| anyhow!("{name}: {p}"))?;
                let parts = MeshParts {
                    positions,
                    tets: split.tets,
                    fields,
                    warnings: split.warnings,
                };
                Mesh::build(name, parts, field, start)
            })
        })
        .map(Mesh::new)
    }

    /// What the mesh was called (the file, `demo`, or the arrays' name).
    #[getter]
    fn name(&self) -> &str {
        &self.loaded.name
    }

    /// The number of vertices.
    #[getter]
    fn vertex_count(&self) -> usize {
        self.loaded.mesh.vertex_count()
    }

    /// The number of tetrahedra.
    #[getter]
    fn tet_count(&self) -> usize {
        self.loaded.mesh.tet_count()
    }

    /// Vertex positions, float32 (N, 3).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let flat: Vec<f32> = self
            .loaded
            .mesh
            .positions()
            .iter()
            .flat_map(|p| p.to_array())
            .collect();
        PyArray1::from_vec(py, flat).reshape([self.loaded.mesh.vertex_count(), 3])
    }

    /// Tetrahedra, uint32 (M, 4), positively oriented.
    #[getter]
    fn tets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let flat: Vec<u32> = self
            .loaded
            .mesh
            .tets()
            .iter()
            .flatten()
            .map(|v| v.0)
            .collect();
        PyArray1::from_vec(py, flat).reshape([self.loaded.mesh.tet_count(), 4])
    }

    /// The point fields, in order, as (name, float32 values).
    #[getter]
    fn fields<'py>(&self, py: Python<'py>) -> Vec<(String, Bound<'py, PyArray1<f32>>)> {
        self.loaded
            .mesh
            .fields()
            .iter()
            .map(|f| (f.name.clone(), PyArray1::from_slice(py, &f.values)))
            .collect()
    }

    /// The active field's name.
    #[getter]
    fn active_field(&self) -> Option<String> {
        self.loaded.mesh.active_field().map(|f| f.name.clone())
    }

    /// The warnings of building the mesh (dropped cells, skipped cells).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.loaded.mesh.report().warnings.clone()
    }

    /// Seconds the mesh took to load or build.
    #[getter]
    fn load_time(&self) -> f64 {
        self.loaded.load_time.as_secs_f64()
    }

    /// The `tetcast info` counts, as JSON.
    fn info_json(&self) -> PyResult<String> {
        guard(|| {
            serde_json::to_string(&tetcast::info::Counts::of(&self.loaded.mesh))
                .context("encoding the counts")
        })
    }

    /// Write the mesh as `.vtu` (every field) or `.off` (the active field).
    fn convert(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.allow_threads(|| guard(|| tetcast::info::write_mesh(&self.loaded.mesh, &path)))
    }

    /// Level `lod` of the mesh's level-of-detail pyramid (0: the mesh
    /// itself), from `lod_file` or the cache folder (built there when
    /// missing).
    #[pyo3(signature = (lod, lod_file=None))]
    fn level(&self, py: Python<'_>, lod: usize, lod_file: Option<PathBuf>) -> PyResult<Mesh> {
        let l = &self.loaded;
        py.allow_threads(|| {
            guard(|| {
                let start = Instant::now();
                let mesh =
                    tetcast::pyramid::load_level(&l.mesh, &l.name, lod, lod_file.as_deref())?;
                Ok(Loaded {
                    mesh,
                    name: l.name.clone(),
                    load_time: start.elapsed(),
                })
            })
        })
        .map(Mesh::new)
    }
}
