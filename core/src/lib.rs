//! # tetcast-core
//!
//! The mesh model, the readers and writers for real data, the embedded demo
//! scene, the exact ray caster with its image-space modes ([`render`]), and
//! levels of detail ([`lod`]), all built on the flat arrays defined here.
//!
//! ## Why the data looks the way it does
//! The frame's hot loop walks a ray from cell to cell through the mesh's
//! own [`Mesh::tets`] and [`Mesh::neighbors`]: flat 16-byte records indexed
//! by [`TetId`], each neighbour packed with the slot of the shared face on
//! its side ([`Neighbor`]), so one step of the walk is two 16-byte loads and
//! no pointer chasing, and the renderer shares these arrays instead of
//! copying them. The full face table ([`Topology`]) is built on demand. Everything that can go wrong with input (bad indices, NaN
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
pub mod topology;

pub use ids::{FaceId, Neighbor, TetId, VertId};
pub use mesh::{orient, Field, Mesh, MeshError, MeshParts, MeshReport, Topology, LOCAL_FACES};
