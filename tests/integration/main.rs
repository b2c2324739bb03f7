mod lod;
mod readers;
mod render;
