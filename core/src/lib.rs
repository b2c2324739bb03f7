//! # tetcast-core
//!
//! The mesh model, the readers and writers for real data, the embedded demo
//! scene, the exact ray caster with its image-space modes ([`render`]), and
//! levels of detail ([`lod`]), all built on the flat arrays defined here.
//!
//! ## Why the data looks the way it does
//! The frame's hot loop walks a ray from cell to cell through
//! [`Topology::tet_neighbors`] and [`Topology::tet_faces`]. Both are flat
//! `[u32; 4]` arrays indexed by [`TetId`], so one step of the walk is two
//! 16-byte loads and no pointer chasing; faces are unique and carry their one
//! or two cells, so per-face data can be precomputed once and shared by both
//! sides. Everything that can go wrong with input (bad indices, NaN
//! coordinates, non-manifold faces, inverted or flat cells) is settled once in
//! [`Mesh::new`], so the per-frame code needs no checks.

#![warn(missing_docs)]

pub mod demo;
pub mod ids;
pub mod io;
pub mod lod;
pub mod mesh;
pub mod progress;
pub mod render;
pub mod structured;
pub mod synthetic;

pub use ids::{FaceId, TetId, VertId};
pub use mesh::{orient, Field, Mesh, MeshError, MeshParts, MeshReport, Topology, LOCAL_FACES};
