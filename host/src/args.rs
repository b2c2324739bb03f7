//! Reading what the user gave: sizes, colours, the camera and transfer
//! function arguments, and the checks several commands share (the target
//! rate, the thread count, the folder of an output file), each written
//! once so that every command words its errors alike.

use crate::load::Loaded;
use anyhow::{bail, Context};
use std::path::Path;
use tetcast_core::render::camera::Camera;
use tetcast_core::render::tf::TransferFunction;
use tetcast_core::render::{size_in_range, MAX_SIDE};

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
    if !size_in_range(w, h) {
        bail!("--size {s:?}: each side must be in 1..={MAX_SIDE}");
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
    let (camera, name) = match arg {
        None | Some("auto") => (Camera::framing(&loaded.mesh), "auto"),
        Some(path) => {
            let text =
                tetcast_core::io::read_text(Path::new(path)).context("reading the camera")?;
            let camera = Camera::from_json(&text).with_context(|| format!("camera {path}"))?;
            (camera, path)
        }
    };
    let (lo, hi) = loaded.mesh.bounds();
    camera
        .check_resolves(lo.as_dvec3().to_array(), hi.as_dvec3().to_array())
        .with_context(|| format!("camera {name} on {}", loaded.name))?;
    Ok(camera)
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
            let text = tetcast_core::io::read_text(Path::new(path))
                .context("reading the transfer function")?;
            TransferFunction::from_json(&text).with_context(|| path.to_string())
        }
    }
}

/// The slowest target rate: a budget of at most 1000 s per frame (a lower
/// rate's budget would not be a frame budget, and the clock's ticks would
/// overflow near 1e-10 Hz).
pub const MIN_HZ: f64 = 1e-3;
/// The fastest target rate.
pub const MAX_HZ: f64 = 1000.0;

/// Check `--hz`: a target frame rate in [`MIN_HZ`, `MAX_HZ`].
pub fn check_hz(hz: f64) -> anyhow::Result<()> {
    if !(hz.is_finite() && (MIN_HZ..=MAX_HZ).contains(&hz)) {
        bail!("--hz {hz}: must be in [{MIN_HZ}, {MAX_HZ}] (a budget of 1 ms to 1000 s per frame)");
    }
    Ok(())
}

/// The longest `--deadline-ms`: one hour.
pub const MAX_DEADLINE_MS: f64 = 3_600_000.0;

/// The instant `--deadline-ms ms` after now; `ms` in [0, [`MAX_DEADLINE_MS`]].
pub fn deadline_after(ms: f64) -> anyhow::Result<std::time::Instant> {
    if !(ms.is_finite() && (0.0..=MAX_DEADLINE_MS).contains(&ms)) {
        bail!("--deadline-ms {ms}: must be a number of milliseconds in [0, {MAX_DEADLINE_MS}] (one hour)");
    }
    let budget = std::time::Duration::from_secs_f64(ms / 1e3);
    std::time::Instant::now()
        .checked_add(budget)
        .with_context(|| format!("--deadline-ms {ms}: beyond the clock's range"))
}

/// Check `--threads`: at most four per core (and 64 on any machine).
pub fn check_threads(threads: usize) -> anyhow::Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if threads > 4 * cores.max(16) {
        bail!(
            "--threads {threads}: at most {} on this machine",
            4 * cores.max(16)
        );
    }
    Ok(())
}

/// Check that the folder an output file `p` goes into exists (before any
/// work is done for it).
pub fn check_parent(p: &Path) -> anyhow::Result<()> {
    if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            bail!(
                "{}: the folder {} does not exist",
                p.display(),
                dir.display()
            );
        }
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

    #[test]
    fn rates_and_deadlines_are_bounded() {
        for hz in [MIN_HZ, 30.0, MAX_HZ] {
            check_hz(hz).unwrap();
        }
        for hz in [0.0, 1e-12, MIN_HZ / 2.0, 1000.5, f64::NAN, f64::INFINITY] {
            let e = format!("{:#}", check_hz(hz).unwrap_err());
            assert!(e.contains("--hz") && e.contains("1000"), "{e}");
        }
        let before = std::time::Instant::now();
        assert!(deadline_after(5.0).unwrap() >= before + std::time::Duration::from_millis(5));
        assert!(deadline_after(MAX_DEADLINE_MS).is_ok());
        for ms in [-1.0, 1e22, MAX_DEADLINE_MS * 1.01, f64::NAN] {
            let e = format!("{:#}", deadline_after(ms).unwrap_err());
            assert!(e.contains("--deadline-ms") && e.contains("3600000"), "{e}");
        }
    }
}
