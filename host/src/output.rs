//! Writing outputs: every file is encoded in memory and written
//! atomically, with the file named in the error.

use anyhow::Context;
use std::path::Path;
use tetcast_core::io::write_atomic;

/// Write `bytes` to `path` atomically.
pub fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Encode an RGB8 image as PNG and write it atomically.
pub fn write_png(path: &Path, w: u32, h: u32, rgb: Vec<u8>) -> anyhow::Result<()> {
    let img = image::RgbImage::from_raw(w, h, rgb).context("image buffer size")?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .context("encoding PNG")?;
    write_file(path, &bytes)
}

/// Encode raw float RGBA as OpenEXR and write it atomically.
pub fn write_exr(path: &Path, w: u32, h: u32, rgba: &[[f32; 4]]) -> anyhow::Result<()> {
    let flat: Vec<f32> = rgba.iter().flatten().copied().collect();
    let img = image::Rgba32FImage::from_raw(w, h, flat).context("image buffer size")?;
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgba32F(img)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::OpenExr,
        )
        .context("encoding EXR")?;
    write_file(path, &bytes)
}
