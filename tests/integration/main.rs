mod lod;
mod readers;
mod render;
mod report;
mod tradeoff;
mod view;
