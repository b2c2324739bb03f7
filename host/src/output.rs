//! Writing outputs: every file is encoded in memory, then written so that
//! nothing the user had is lost, with the file named in the error.
//!
//! * An output that is a symbolic link is written through it: the link's
//!   target is replaced, atomically, by a temporary in the target's own
//!   folder, and the link stays a link.
//! * An existing regular file (or a new one) is replaced atomically: a
//!   temporary beside it, flushed, given the old file's permissions, then
//!   renamed over it. A failed write leaves the old file as it was.
//! * A character device (`/dev/null`) or a fifo is written directly, never
//!   renamed over; a folder, a block device or a socket is refused.
//! * A temporary is named `.NAME.PID.tetcast-tmp`. SIGINT and SIGTERM
//!   remove the live ones ([`crate::signal`]); after a `kill -9`, the first
//!   output a later run writes into that folder removes those whose process
//!   is dead.
//! * A [`Batch`] writes several files (a PNG and its EXR, a page and its
//!   SVG) to temporaries first and renames them all last, so an
//!   interrupted command never leaves one new file beside a stale partner.
//!
//! Which paths a command may write at all (never one of its inputs, never
//! one path twice) is checked before any work, in [`crate::preflight`].

use crate::signal::{self, Temp};
use anyhow::{bail, Context};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The suffix that marks a temporary file of ours.
const TEMP_SUFFIX: &str = ".tetcast-tmp";

/// `path` with its symbolic links followed (also a dangling one, to the
/// file it would create) and its folder made absolute and canonical. The
/// file itself need not exist; its folder must.
pub fn resolve(path: &Path) -> std::io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    let mut links = 0;
    while std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_symlink()) {
        links += 1;
        if links > 40 {
            return Err(std::io::Error::other("too many levels of symbolic links"));
        }
        let to = std::fs::read_link(&p)?;
        p = match p.parent() {
            Some(dir) => dir.join(to),
            None => to,
        };
    }
    match p.file_name() {
        Some(name) => {
            let dir = match p.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            Ok(std::fs::canonicalize(dir)?.join(name))
        }
        // `.`, `..` or `/`: a folder, which exists or is an error.
        None => std::fs::canonicalize(&p),
    }
}

/// Whether the file at `path` (following links) is a character device,
/// which outputs are written to directly and may share.
pub fn is_char_device(path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        std::fs::metadata(path).is_ok_and(|m| m.file_type().is_char_device())
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        false
    }
}

/// What kind of file an output's resolved target is.
enum Target {
    /// A regular file, or none yet: replaced atomically.
    Replace(Option<std::fs::Permissions>),
    /// A character device or a fifo: written in place.
    Direct,
}

fn target_kind(shown: &Path, target: &Path) -> anyhow::Result<Target> {
    let meta = match std::fs::metadata(target) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Target::Replace(None)),
        Err(e) => return Err(e).with_context(|| format!("writing {}", shown.display())),
    };
    if meta.is_file() {
        return Ok(Target::Replace(Some(meta.permissions())));
    }
    if meta.is_dir() {
        bail!("writing {}: it is a folder, not a file", shown.display());
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_char_device() || t.is_fifo() {
            return Ok(Target::Direct);
        }
    }
    bail!(
        "writing {}: not a regular file, a character device or a fifo; it is left alone",
        shown.display()
    )
}

/// Folders already swept of stale temporaries by this process.
static SWEPT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Whether process `pid` is alive (or may be: we only remove what is
/// certainly dead).
fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else {
            return true;
        };
        // SAFETY: signal 0 only checks that the process exists.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// The process id in a temporary's name `.NAME.PID.tetcast-tmp`.
fn temp_pid(name: &str) -> Option<u32> {
    let stem = name.strip_prefix('.')?.strip_suffix(TEMP_SUFFIX)?;
    let (_, pid) = stem.rsplit_once('.')?;
    pid.parse().ok()
}

/// Remove, once per process and folder, the temporaries that processes no
/// longer alive left in `dir` (a `kill -9` mid-write; also those of
/// `tetcast_core::io::write_atomic`, which names them alike).
pub fn sweep_stale(dir: &Path) {
    {
        let mut swept = SWEPT.lock().unwrap_or_else(|e| e.into_inner());
        if swept.iter().any(|d| d == dir) {
            return;
        }
        swept.push(dir.to_path_buf());
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(temp_pid) else {
            continue;
        };
        if pid != me && !alive(pid) && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The temporary for `target` (an absolute path whose folder exists).
fn temp_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let dir = target.parent().unwrap_or(Path::new("."));
    dir.join(format!(".{name}.{}{TEMP_SUFFIX}", std::process::id()))
}

/// One file of a [`Batch`].
enum Staged {
    /// Written to a temporary, renamed over `target` at the end.
    Temp { temp: Temp, target: PathBuf },
    /// A device or fifo, written at the end.
    Direct { target: PathBuf, bytes: Vec<u8> },
}

/// Files written together: each goes to a temporary as it is added, and
/// [`Batch::commit`] renames them all into place. Dropped uncommitted, it
/// removes its temporaries.
#[derive(Default)]
pub struct Batch {
    staged: Vec<(PathBuf, Staged)>,
}

impl Batch {
    /// Stage `bytes` for `path`.
    pub fn add(&mut self, path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
        let target = resolve(path).with_context(|| format!("writing {}", path.display()))?;
        let staged = match target_kind(path, &target)? {
            Target::Direct => Staged::Direct {
                target,
                bytes: bytes.to_vec(),
            },
            Target::Replace(perm) => {
                let temp = stage(&target, bytes, perm)
                    .with_context(|| format!("writing {}", path.display()))?;
                Staged::Temp { temp, target }
            }
        };
        self.staged.push((path.to_path_buf(), staged));
        Ok(())
    }

    /// Put every staged file in place: devices and fifos first (a write
    /// there may wait for a reader, or fail), then the renames, so that
    /// either every regular file is replaced or none is.
    pub fn commit(self) -> anyhow::Result<()> {
        let (direct, temps): (Vec<_>, Vec<_>) = self
            .staged
            .into_iter()
            .partition(|(_, s)| matches!(s, Staged::Direct { .. }));
        for (shown, s) in direct.into_iter().chain(temps) {
            let result = match s {
                Staged::Temp { temp, target } => temp.persist(&target),
                Staged::Direct { target, bytes } => std::fs::OpenOptions::new()
                    .write(true)
                    .open(&target)
                    .and_then(|mut f| f.write_all(&bytes)),
            };
            result.with_context(|| format!("writing {}", shown.display()))?;
        }
        Ok(())
    }
}

/// Write `bytes` to a new registered temporary beside `target`.
fn stage(target: &Path, bytes: &[u8], perm: Option<std::fs::Permissions>) -> std::io::Result<Temp> {
    if let Some(dir) = target.parent() {
        sweep_stale(dir);
    }
    let path = temp_path(target);
    let (mut f, temp) = match signal::create(path.clone()) {
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            // Left by an earlier process with our id (ids are reused).
            std::fs::remove_file(&path)?;
            signal::create(path)?
        }
        r => r?,
    };
    f.write_all(bytes)?;
    if let Some(p) = perm {
        f.set_permissions(p)?;
    }
    f.sync_all()?;
    Ok(temp)
}

/// Write `bytes` to `path` (see the module doc for how).
pub fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let mut b = Batch::default();
    b.add(path, bytes)?;
    b.commit()
}

/// Encode an RGB8 image as PNG.
pub fn encode_png(w: u32, h: u32, rgb: Vec<u8>) -> anyhow::Result<Vec<u8>> {
    let img = image::RgbImage::from_raw(w, h, rgb).context("image buffer size")?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .context("encoding PNG")?;
    Ok(bytes)
}

/// Encode raw float RGBA as OpenEXR.
pub fn encode_exr(w: u32, h: u32, rgba: &[[f32; 4]]) -> anyhow::Result<Vec<u8>> {
    let flat: Vec<f32> = rgba.iter().flatten().copied().collect();
    let img = image::Rgba32FImage::from_raw(w, h, flat).context("image buffer size")?;
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgba32F(img)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::OpenExr,
        )
        .context("encoding EXR")?;
    Ok(bytes)
}

/// Encode an RGB8 image as PNG and write it.
pub fn write_png(path: &Path, w: u32, h: u32, rgb: Vec<u8>) -> anyhow::Result<()> {
    write_file(path, &encode_png(w, h, rgb)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tetcast-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn temp_names_carry_the_pid() {
        let t = temp_path(Path::new("/x/a.b.png"));
        let name = t.file_name().unwrap().to_str().unwrap();
        assert_eq!(temp_pid(name), Some(std::process::id()));
        assert_eq!(temp_pid(".a.png"), None);
        assert_eq!(temp_pid(".a.png.x.tetcast-tmp"), None);
    }

    #[test]
    fn a_dropped_batch_leaves_nothing_and_a_commit_replaces() {
        let d = dir("batch");
        let (a, b) = (d.join("a.png"), d.join("b.exr"));
        std::fs::write(&a, b"old").unwrap();
        let mut batch = Batch::default();
        batch.add(&a, b"new a").unwrap();
        batch.add(&b, b"new b").unwrap();
        // Both staged, neither in place yet.
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        assert!(!b.exists());
        drop(batch);
        assert_eq!(names(&d), ["a.png"]);
        let mut batch = Batch::default();
        batch.add(&a, b"new a").unwrap();
        batch.add(&b, b"new b").unwrap();
        batch.commit().unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
        assert_eq!(names(&d), ["a.png", "b.exr"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn folders_are_refused_and_missing_folders_fail() {
        let d = dir("kinds");
        let e = format!("{:#}", write_file(&d, b"x").unwrap_err());
        assert!(e.contains("folder"), "{e}");
        assert!(write_file(&d.join("missing/x.png"), b"x").is_err());
        assert_eq!(names(&d), Vec::<String>::new());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
