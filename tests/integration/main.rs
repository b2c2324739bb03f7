mod lod;
mod readers;
mod render;
mod view;
