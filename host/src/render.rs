//! `tetcast render`: one frame, with its statistics.
//!
//! The command is cut into the steps the Python extension shares: the
//! [`setup`] of a frame from the arguments, the [`frame`] itself on a
//! caller's renderer, and the PNG's pixels ([`display_rgb`]).

use crate::args::{camera_arg, check_parent, check_threads, parse_rgb, parse_size, tf_arg};
use crate::cli::{ReconstructArg, RenderArgs};
use crate::load::load;
use crate::output::{encode_exr, encode_png, Batch};
use anyhow::{bail, Context};
use tetcast_core::render::camera::Camera;
use tetcast_core::render::metrics::{compare, display8};
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{
    FrameStats, Mode, OpticsKind, Output, Quantity, RenderOptions, Renderer, Scene,
};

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
        s.rays_traced, s.pixels, s.rays_hit, s.reentries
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

/// What `tetcast render` decides before it builds the renderer: the frame's
/// size, scene, background and the renderer's options.
pub struct FrameSetup {
    /// Image width and height.
    pub size: (u32, u32),
    /// The scene: camera, transfer function, optics, quantity, eps.
    pub scene: Scene,
    /// The background the PNG is composited over.
    pub background: [f32; 3],
    /// The renderer's options (capacity `size`).
    pub opts: RenderOptions,
}

/// Check `args` beyond the mesh, size, camera and transfer function (given
/// already read, in that order) and make the frame's setup.
pub fn setup(
    args: &RenderArgs,
    (w, h): (u32, u32),
    camera: Camera,
    tf: TransferFunction,
) -> anyhow::Result<FrameSetup> {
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
    check_threads(args.threads)?;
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
        check_parent(out)?;
    }
    Ok(FrameSetup {
        size: (w, h),
        scene,
        background,
        opts,
    })
}

/// Render the frame `args` asks for (exact, block, anytime or adaptive)
/// with `r`, whose capacity holds `s.size`.
pub fn frame(r: &mut Renderer, args: &RenderArgs, s: &FrameSetup) -> anyhow::Result<FrameStats> {
    let (scene, (w, h)) = (&s.scene, s.size);
    let adaptive = args.reconstruct == ReconstructArg::Adaptive;
    let reconstruct = args.reconstruct.reconstruct();
    Ok(match (args.block, args.deadline_ms) {
        (Some(_), Some(_)) => bail!("--block and --deadline-ms are alternatives; give one"),
        (Some(p), None) if adaptive => adaptive_frame(r, scene, (w, h), p, s.background)?,
        (None, _) if adaptive => {
            bail!("--reconstruct adaptive needs --block P (2..=9): the ray budget")
        }
        (Some(p), None) => r.render_mode(scene, w, h, Mode::Block { p, reconstruct })?,
        (None, Some(ms)) => {
            let deadline = crate::args::deadline_after(ms)?;
            let mode = Mode::Anytime {
                deadline,
                restart: true,
                reconstruct,
            };
            r.render_mode(scene, w, h, mode)?
        }
        (None, None) => r.render(scene, w, h)?,
    })
}

/// The 8-bit RGB image of a raw frame, as the PNG holds it: colour over
/// the background, or a quantity as grey normalised by the frame's maximum.
pub fn display_rgb(raw: &[[f32; 4]], quantity: Quantity, background: [f32; 3]) -> Vec<u8> {
    match quantity {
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
    }
}

pub fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let loaded = load(&args.mesh)?;
    let size = parse_size(&args.size)?;
    let camera = camera_arg(args.camera.as_deref(), &loaded)?;
    let tf = tf_arg(args.tf.as_deref(), &loaded)?;
    let s = setup(args, size, camera, tf)?;
    let ((w, h), scene, background) = (s.size, &s.scene, s.background);
    let mut r = Renderer::new(&loaded.mesh, s.opts)
        .with_context(|| format!("preparing {}", loaded.name))?;
    // The frame makes only the images the outputs read: the PNG of a colour
    // frame is its display image; the EXR, the comparison and the
    // diagnostic quantities read raw values.
    let quantity = scene.quantity;
    let needs_raw = args.exr.is_some() || args.compare_exact || quantity != Quantity::Color;
    let png_shown = args.png.is_some() && quantity == Quantity::Color && !args.compare_exact;
    r.set_output(match (needs_raw, png_shown) {
        (false, _) => Output::Display { background },
        (true, true) => Output::Both { background },
        (true, false) => Output::Raw,
    });
    let stats = frame(&mut r, args, &s)?;
    print_stats(&stats);
    if args.deadline_ms.is_some() {
        println!(
            "anytime         {} samples, finest complete grid {}, {}, overrun {:.3} ms",
            stats.rays_traced,
            stats.step,
            if stats.cut {
                "cut at the deadline"
            } else {
                "finished before the deadline"
            },
            stats.overrun * 1e3
        );
    }
    let raw = r.image().to_vec();
    if args.compare_exact {
        let t = r.render(scene, w, h)?;
        let err = compare(r.image(), &raw, background);
        println!("exact           {:.2} ms", t.t_total * 1e3);
        println!("error           {err}");
    }
    let mut out = Batch::default();
    if let Some(png) = &args.png {
        let rgb: Vec<u8> = if png_shown {
            r.display_image()
                .iter()
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect()
        } else {
            display_rgb(&raw, quantity, background)
        };
        out.add(png, &encode_png(w, h, rgb)?)?;
    }
    if let Some(exr) = &args.exr {
        out.add(exr, &encode_exr(w, h, &raw)?)?;
    }
    // Both files are staged before either replaces an older one.
    out.commit()?;
    for p in [&args.png, &args.exr].into_iter().flatten() {
        println!("wrote           {}", p.display());
    }
    if stats.walk_failures > 0 {
        eprintln!(
            "tetcast: warning: {} rays failed to walk",
            stats.walk_failures
        );
    }
    Ok(())
}

/// An adaptive frame of `p`'s ray budget (`--reconstruct adaptive`).
#[cfg(feature = "adaptive")]
fn adaptive_frame(
    r: &mut Renderer,
    scene: &Scene,
    (w, h): (u32, u32),
    p: u32,
    background: [f32; 3],
) -> anyhow::Result<FrameStats> {
    let a = tetcast_core::render::adaptive::render_adaptive(r, scene, w, h, p, background)?;
    Ok(a.frame)
}

/// Without the `adaptive` feature there is no adaptive frame to make.
#[cfg(not(feature = "adaptive"))]
fn adaptive_frame(
    _: &mut Renderer,
    _: &Scene,
    _: (u32, u32),
    _: u32,
    _: [f32; 3],
) -> anyhow::Result<FrameStats> {
    bail!("--reconstruct adaptive: this build leaves adaptive sampling out (its `adaptive` feature, on by default, is off)")
}
