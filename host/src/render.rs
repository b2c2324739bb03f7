//! `tetcast render`: one frame, with its statistics.

use crate::cli::{ReconstructArg, RenderArgs};
use crate::load::{load, Loaded};
use anyhow::{bail, Context};
use std::path::Path;
use tetcast_core::io::write_atomic;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::metrics::{compare, display8};
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{
    FrameStats, Mode, OpticsKind, Quantity, RenderOptions, Renderer, Scene,
};

/// Parse `WxH`.
pub fn parse_size(s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s:?}: expected WxH, e.g. 512x512"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("--size {s:?}: bad width"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("--size {s:?}: bad height"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        bail!("--size {s:?}: each side must be in 1..=16384");
    }
    Ok((w, h))
}

/// Parse `r,g,b` in [0, 1].
pub fn parse_rgb(s: &str) -> anyhow::Result<[f32; 3]> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--background {s:?}: expected r,g,b"))?;
    if v.len() != 3 || v.iter().any(|c| !(0.0..=1.0).contains(c)) {
        bail!("--background {s:?}: expected three values in [0, 1]");
    }
    Ok([v[0], v[1], v[2]])
}

/// The camera a user named: `auto` or a JSON file.
pub fn camera_arg(arg: Option<&str>, loaded: &Loaded) -> anyhow::Result<Camera> {
    match arg {
        None | Some("auto") => Ok(Camera::framing(&loaded.mesh)),
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("reading camera {path}"))?;
            Camera::from_json(&text).with_context(|| format!("camera {path}"))
        }
    }
}

/// The transfer function a user named: `auto` or a JSON file.
pub fn tf_arg(arg: Option<&str>, loaded: &Loaded) -> anyhow::Result<TransferFunction> {
    match arg {
        None | Some("auto") => {
            let f = loaded
                .mesh
                .active_field()
                .with_context(|| format!("{}: the mesh has no field to render", loaded.name))?;
            if f.range().is_none() {
                bail!("{}: field {:?} has no finite values", loaded.name, f.name);
            }
            Ok(TransferFunction::auto_from_values(
                &f.values,
                loaded.mesh.diagonal() as f64,
            ))
        }
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading transfer function {path}"))?;
            TransferFunction::from_json(&text).with_context(|| path.to_string())
        }
    }
}

/// Peak resident set size of this process so far, in MiB (Linux), or `None`.
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Print a frame's statistics, one line each.
pub fn print_stats(s: &FrameStats) {
    println!("frame           {}x{}", s.width, s.height);
    println!(
        "time            {:.2} ms (projection {:.2} ms, tiles {:.2} ms, reconstruction {:.2} ms)",
        s.t_total * 1e3,
        s.t_project * 1e3,
        s.t_walk * 1e3,
        s.t_reconstruct * 1e3
    );
    println!(
        "rays            {} traced for {} pixels ({} hit, {} re-entered)",
        s.samples, s.rays, s.rays_hit, s.reentries
    );
    println!(
        "segments        {} ({:.1} per hit ray)",
        s.segments,
        s.segments as f64 / s.rays_hit.max(1) as f64
    );
    println!("entries         {}", s.entries);
    println!(
        "transformed     {} vertices, {} cells",
        s.vertices_transformed, s.cells_transformed
    );
    println!("walk failures   {}", s.walk_failures);
    if let Some(mb) = peak_rss_mib() {
        println!("peak RSS        {mb:.1} MiB");
    }
    if s.list_fallbacks > 0 || s.grows > 0 || s.near_cells > 0 {
        println!("fallbacks       {} tiles scanned per pixel, {} capacity growths, {} cells hold the eye", s.list_fallbacks, s.grows, s.near_cells);
    }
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
    write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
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
    write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
}

pub fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let loaded = load(&args.mesh)?;
    let (w, h) = parse_size(&args.size)?;
    let camera = camera_arg(args.camera.as_deref(), &loaded)?;
    let tf = tf_arg(args.tf.as_deref(), &loaded)?;
    let optics = args.optics.kind();
    let quantity = args.quantity.quantity();
    let background = match &args.background {
        Some(s) => parse_rgb(s)?,
        // Absorption alone shows only what it takes from the background.
        None if optics == OpticsKind::Absorption => [1.0; 3],
        None => [0.0; 3],
    };
    if let Some(e) = args.eps {
        if !(e > 0.0 && e < 1.0) {
            bail!("--eps {e}: must be in (0, 1)");
        }
    }
    let scene = Scene {
        camera,
        tf,
        optics,
        quantity,
        eps: args.eps,
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if args.threads > 4 * cores.max(16) {
        bail!(
            "--threads {}: at most {} on this machine",
            args.threads,
            4 * cores.max(16)
        );
    }
    let opts = RenderOptions {
        lazy: args.lazy,
        threads: args.threads,
        max_width: w,
        max_height: h,
        ..RenderOptions::default()
    };
    if args.compare_exact && quantity != Quantity::Color {
        bail!("--compare-exact compares colour images; drop --quantity");
    }
    for out in [&args.png, &args.exr].into_iter().flatten() {
        if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !dir.is_dir() {
                bail!(
                    "{}: the folder {} does not exist",
                    out.display(),
                    dir.display()
                );
            }
        }
    }
    let adaptive = args.reconstruct == ReconstructArg::Adaptive;
    let reconstruct = args.reconstruct.reconstruct();
    let mut r =
        Renderer::new(&loaded.mesh, opts).with_context(|| format!("preparing {}", loaded.name))?;
    let stats = match (args.block, args.deadline_ms) {
        (Some(_), Some(_)) => bail!("--block and --deadline-ms are alternatives; give one"),
        (Some(p), None) if adaptive => {
            let a = tetcast_core::render::adaptive::render_adaptive(
                &mut r, &scene, w, h, p, background,
            )?;
            a.frame
        }
        (None, _) if adaptive => {
            bail!("--reconstruct adaptive needs --block P (2..=9): the ray budget")
        }
        (Some(p), None) => r.render_mode(&scene, w, h, Mode::Block { p, reconstruct })?,
        (None, Some(ms)) => {
            if !(ms.is_finite() && ms >= 0.0) {
                bail!("--deadline-ms {ms}: must be a non-negative number");
            }
            let Ok(budget) = std::time::Duration::try_from_secs_f64(ms / 1e3) else {
                bail!("--deadline-ms {ms}: too large");
            };
            let deadline = std::time::Instant::now() + budget;
            let mode = Mode::Anytime {
                deadline,
                restart: true,
                reconstruct,
            };
            r.render_mode(&scene, w, h, mode)?
        }
        (None, None) => r.render(&scene, w, h)?,
    };
    print_stats(&stats);
    if args.deadline_ms.is_some() {
        println!(
            "anytime         {} samples, finest complete grid {}, {}, overrun {:.3} ms",
            stats.samples,
            stats.step,
            if stats.cut {
                "cut at the deadline"
            } else {
                "finished before the deadline"
            },
            stats.overrun * 1e3
        );
    }
    let mut raw = vec![[0f32; 4]; (w * h) as usize];
    r.copy_rows(&mut raw);
    if args.compare_exact {
        let t = r.render(&scene, w, h)?;
        let err = compare(r.image(), &raw, background);
        println!("exact           {:.2} ms", t.t_total * 1e3);
        println!("error           {err}");
    }
    if let Some(png) = &args.png {
        let rgb: Vec<u8> = match quantity {
            Quantity::Color => raw.iter().flat_map(|&p| display8(p, background)).collect(),
            _ => {
                // Diagnostics: grey scale normalised by the frame's maximum.
                let max = raw.iter().map(|p| p[0]).fold(0.0f32, f32::max).max(1e-30);
                raw.iter()
                    .flat_map(|p| {
                        let g = ((p[0] / max).clamp(0.0, 1.0) * 255.0).round() as u8;
                        [g, g, g]
                    })
                    .collect()
            }
        };
        write_png(png, w, h, rgb)?;
        println!("wrote           {}", png.display());
    }
    if let Some(exr) = &args.exr {
        write_exr(exr, w, h, &raw)?;
        println!("wrote           {}", exr.display());
    }
    if stats.walk_failures > 0 {
        eprintln!(
            "tetcast: warning: {} rays failed to walk",
            stats.walk_failures
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_colours_parse() {
        assert_eq!(parse_size("512x256").unwrap(), (512, 256));
        assert!(parse_size("0x5").is_err());
        assert!(parse_size("12").is_err());
        assert_eq!(parse_rgb("1,0.5,0").unwrap(), [1.0, 0.5, 0.0]);
        assert!(parse_rgb("1,2,3").is_err());
    }
}
