//! Levels of detail (placeholder during development).
pub mod cluster;
pub mod delaunay;
