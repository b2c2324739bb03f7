//! Whole files in and out: reading a file into memory with a bound on its
//! size, building the mesh of a parsed file, and writing outputs atomically.
//!
//! Every input goes through one of two readers here, so none can grow
//! without bound on a device or a pipe (`/dev/zero`, `/dev/urandom`):
//! - [`read_text`] for the small text inputs (camera, transfer function,
//!   path, report, error table): at most [`TEXT_LIMIT`] bytes, no NUL byte
//!   (text never holds one, so binary data fails on its first block), a
//!   leading UTF-8 byte-order mark dropped, and UTF-8 checked;
//! - [`read_mesh`] for meshes: the format's header is judged on the first
//!   [`HEAD`] bytes before the rest is read, and a file that is not a regular
//!   file (whose size is not known up front) is read up to [`STREAM_LIMIT`].

use super::error::{At, Fail, Problem, ReadError};
use super::limit::{self, Need};
use super::source::Source;
use crate::mesh::{Mesh, MeshParts};
use crate::progress::Progress;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The most a text input may hold: 64 MiB, far beyond any camera, transfer
/// function, path or report tetcast writes.
pub const TEXT_LIMIT: u64 = 64 << 20;

/// The most a mesh may hold when it is not a regular file (a pipe or a
/// device): 4 GiB.
pub const STREAM_LIMIT: u64 = 4 << 30;

/// The bytes of a mesh file its header is judged on before the rest is read.
pub(crate) const HEAD: u64 = 4096;

/// A judge of each block read, given with its offset.
type Check = dyn Fn(&[u8], usize) -> Result<(), Fail>;

fn io_error(path: &Path, e: std::io::Error) -> ReadError {
    ReadError::new(path, At::File, Problem::Io(e))
}

/// Append up to `limit - out.len()` more bytes of `r` to `out`, in blocks;
/// `check` sees each new block (with its offset) as it arrives. Returns
/// whether the end of the input was reached; when it was not, one byte
/// beyond the limit has been appended.
fn read_into(
    r: &mut impl Read,
    out: &mut Vec<u8>,
    limit: u64,
    check: &Check,
) -> Result<bool, Result<Fail, std::io::Error>> {
    let mut block = [0u8; 1 << 16];
    loop {
        let room = limit.saturating_sub(out.len() as u64);
        if room == 0 {
            // One byte more says whether the input ends here; it is kept,
            // so a caller can read on.
            let mut one = [0u8; 1];
            return loop {
                match r.read(&mut one) {
                    Ok(0) => break Ok(true),
                    Ok(_) => {
                        check(&one, out.len()).map_err(Ok)?;
                        out.push(one[0]);
                        break Ok(false);
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(e) => break Err(Err(e)),
                }
            };
        }
        let want = block.len().min(usize::try_from(room).unwrap_or(usize::MAX));
        let n = match r.read(&mut block[..want]) {
            Ok(0) => return Ok(true),
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(Err(e)),
        };
        let new = &block[..n];
        check(new, out.len()).map_err(Ok)?;
        out.extend_from_slice(new);
    }
}

/// Read a text input whole: at most [`TEXT_LIMIT`] bytes of UTF-8 without a
/// NUL byte; a leading byte-order mark is dropped. Errors name the file and,
/// for bad bytes, their offset.
pub fn read_text(path: &Path) -> Result<String, ReadError> {
    let mut f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    let meta = f.metadata().map_err(|e| io_error(path, e))?;
    let too_large = ReadError::new(path, At::File, Problem::TooLarge { limit: TEXT_LIMIT });
    if meta.is_file() && meta.len() > TEXT_LIMIT {
        return Err(too_large);
    }
    let mut bytes = Vec::new();
    let no_nul = |block: &[u8], at: usize| match block.iter().position(|&b| b == 0) {
        Some(i) => Err((
            At::Byte((at + i) as u64),
            Problem::Syntax("a NUL byte: this is binary data, not text".into()),
        )),
        None => Ok(()),
    };
    let ended = read_into(&mut f, &mut bytes, TEXT_LIMIT, &no_nul).map_err(|e| match e {
        Ok((at, p)) => ReadError::new(path, at, p),
        Err(e) => io_error(path, e),
    })?;
    if !ended {
        return Err(too_large);
    }
    let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    let skipped = bytes.len() - body.len();
    match std::str::from_utf8(body) {
        Ok(s) => Ok(s.to_owned()),
        Err(e) => Err(ReadError::new(
            path,
            At::Byte((skipped + e.valid_up_to()) as u64),
            Problem::Syntax("not UTF-8 text".into()),
        )),
    }
}

/// The first [`HEAD`] bytes of a file (fewer if it is shorter).
pub(crate) fn read_head(path: &Path) -> Result<Vec<u8>, ReadError> {
    let mut f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    let mut bytes = Vec::new();
    read_into(&mut f, &mut bytes, HEAD, &|_, _| Ok(())).map_err(|e| match e {
        Ok((at, p)) => ReadError::new(path, at, p),
        Err(e) => io_error(path, e),
    })?;
    Ok(bytes)
}

/// A mesh file opened after `head` judged its first bytes: a regular file
/// (read later by positioned reads, see `source`), or anything else read
/// whole, up to [`STREAM_LIMIT`] bytes.
pub(crate) enum Input {
    /// A regular file and its length.
    File(std::fs::File, u64),
    /// The bytes of a pipe or device.
    Mem(Vec<u8>),
}

impl Input {
    /// Open `path` and judge its first [`HEAD`] bytes with `head`, so that
    /// a file of another kind fails before it is read.
    pub(crate) fn open(
        path: &Path,
        head: impl Fn(&[u8]) -> Result<(), Fail>,
        progress: &dyn Progress,
    ) -> Result<Input, ReadError> {
        let mut f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
        let meta = f.metadata().map_err(|e| io_error(path, e))?;
        if meta.is_dir() {
            return Err(io_error(
                path,
                std::io::Error::other("it is a folder, not a file"),
            ));
        }
        let mut bytes = Vec::new();
        let map = |e: Result<Fail, std::io::Error>| match e {
            Ok((at, p)) => ReadError::new(path, at, p),
            Err(e) => io_error(path, e),
        };
        let ended = read_into(&mut f, &mut bytes, HEAD, &|_, _| Ok(())).map_err(map)?;
        head(&bytes).map_err(|(at, p)| ReadError::new(path, at, p))?;
        if meta.is_file() {
            return Ok(Input::File(f, meta.len()));
        }
        if !ended && !read_into(&mut f, &mut bytes, STREAM_LIMIT, &|_, _| Ok(())).map_err(map)? {
            return Err(ReadError::new(
                path,
                At::File,
                Problem::TooLarge {
                    limit: STREAM_LIMIT,
                },
            ));
        }
        progress.advance(bytes.len() as u64, "");
        Ok(Input::Mem(bytes))
    }

    /// Random access to the bytes.
    pub(crate) fn source(&self) -> Source<'_> {
        match self {
            Input::File(f, len) => Source::File(f, *len),
            Input::Mem(b) => Source::Mem(b),
        }
    }

    /// The bytes held in memory (a pipe's, read whole).
    pub(crate) fn held(&self) -> u64 {
        match self {
            Input::File(..) => 0,
            Input::Mem(b) => b.len() as u64,
        }
    }

    /// The whole file in memory (a regular file is read now, in blocks,
    /// each reported to `progress`), after checking that holding it fits
    /// the memory limit.
    pub(crate) fn into_bytes(
        self,
        path: &Path,
        progress: &dyn Progress,
    ) -> Result<Vec<u8>, ReadError> {
        let (mut f, len) = match self {
            Input::Mem(b) => return Ok(b),
            Input::File(f, len) => (f, len),
        };
        let need = Need {
            extra: len,
            ..Need::default()
        };
        limit::check(need, "reading the file whole")
            .map_err(|p| ReadError::new(path, At::File, p))?;
        use std::io::Seek;
        f.rewind().map_err(|e| io_error(path, e))?;
        let mut bytes = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
        loop {
            let n = (&mut f)
                .take(READ_BLOCK)
                .read_to_end(&mut bytes)
                .map_err(|e| io_error(path, e))?;
            if n == 0 {
                return Ok(bytes);
            }
            progress.advance(n as u64, "");
        }
    }
}

/// The bytes read between two progress reports when a file is read whole.
const READ_BLOCK: u64 = 8 << 20;

/// Read a mesh file whole, after `head` has judged its first [`HEAD`] bytes
/// (the format's signature or header), so that a file of another kind fails
/// before it is read. A regular file is read to its end; anything else (a
/// pipe, a device) up to [`STREAM_LIMIT`] bytes.
pub(crate) fn read_mesh(
    path: &Path,
    head: impl Fn(&[u8]) -> Result<(), Fail>,
    progress: &dyn Progress,
) -> Result<Vec<u8>, ReadError> {
    Input::open(path, head, progress)?.into_bytes(path, progress)
}

/// The bytes a load will read: the file's length, or 0 when it is not a
/// regular file (unknown up front).
pub(crate) fn size_of(path: &Path) -> u64 {
    std::fs::metadata(path)
        .ok()
        .filter(|m| m.is_file())
        .map_or(0, |m| m.len())
}

/// One load's progress report, from start to finish: finished when
/// dropped, so an error ends it too.
pub(crate) struct Loading<'a>(&'a dyn Progress);

impl<'a> Loading<'a> {
    /// Start reporting the load of `path`, which reads `total` bytes.
    pub(crate) fn start(progress: &'a dyn Progress, path: &Path, total: u64) -> Loading<'a> {
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        progress.start(&format!("loading {name}"), total);
        Loading(progress)
    }

    /// Build the mesh of `parts` (validation and topology: no more bytes),
    /// its stages shown as notes.
    pub(crate) fn building(&self, path: &Path, parts: MeshParts) -> Result<Mesh, ReadError> {
        self.0.advance(0, "building the mesh");
        build_mesh(path, parts, self.0)
    }
}

impl Drop for Loading<'_> {
    fn drop(&mut self) {
        self.0.finish();
    }
}

/// Load a format read whole: read the file (reporting its bytes), parse
/// it, drop the file's bytes, check the parsed counts against the memory
/// limit (the mesh's topology is still to come), and build the mesh.
pub(crate) fn load_whole(
    path: &Path,
    head: impl Fn(&[u8]) -> Result<(), Fail>,
    progress: &dyn Progress,
    parse: impl FnOnce(&[u8]) -> Result<MeshParts, ReadError>,
) -> Result<Mesh, ReadError> {
    let loading = Loading::start(progress, path, size_of(path));
    let bytes = read_mesh(path, head, progress)?;
    let parts = parse(&bytes)?;
    drop(bytes);
    loading.parsed(path, parts)
}

/// Load a format with a streamed reader: open the file, let `stream` read
/// it or hand it back (`None`), in which case read it whole and `parse` it;
/// then check the parsed counts against the memory limit and build the
/// mesh.
pub(crate) fn load_streamed(
    path: &Path,
    head: impl Fn(&[u8]) -> Result<(), Fail>,
    progress: &dyn Progress,
    stream: impl FnOnce(&Input) -> Result<Option<MeshParts>, Fail>,
    parse: impl FnOnce(&Path, &[u8]) -> Result<MeshParts, ReadError>,
) -> Result<Mesh, ReadError> {
    let loading = Loading::start(progress, path, size_of(path));
    let input = Input::open(path, head, progress)?;
    let streamed = stream(&input);
    let parts = streamed_or_whole(path, streamed, || {
        parse(path, &input.into_bytes(path, progress)?)
    })?;
    loading.parsed(path, parts)
}

/// A streamed reader: the parts of a source read in chunks of the given
/// size, or `None` to have it parsed whole.
#[cfg(test)]
type StreamedParse = fn(&Source<'_>, usize, &dyn Progress) -> Result<Option<MeshParts>, Fail>;

/// Parse a file held in memory as it is loaded: `stream` (the streamed
/// reader) on `bytes` in chunks of `chunk` bytes, else `whole` on them.
#[cfg(test)]
pub(crate) fn parse_streamed(
    path: &Path,
    bytes: &[u8],
    chunk: usize,
    stream: StreamedParse,
    whole: fn(&Path, &[u8]) -> Result<MeshParts, ReadError>,
) -> Result<MeshParts, ReadError> {
    let streamed = stream(&Source::Mem(bytes), chunk, &crate::progress::Silent);
    streamed_or_whole(path, streamed, || whole(path, bytes))
}

/// The parts a streamed reader gave (`streamed`: its error located in
/// `path`), or, when it handed the input back (`None`), those of `whole`,
/// the whole-file parse.
pub(crate) fn streamed_or_whole(
    path: &Path,
    streamed: Result<Option<MeshParts>, Fail>,
    whole: impl FnOnce() -> Result<MeshParts, ReadError>,
) -> Result<MeshParts, ReadError> {
    match streamed.map_err(|(at, p)| ReadError::new(path, at, p))? {
        Some(parts) => Ok(parts),
        None => whole(),
    }
}

impl Loading<'_> {
    /// Check the parsed counts against the memory limit (the mesh's
    /// topology is still to come) and build the mesh.
    pub(crate) fn parsed(&self, path: &Path, parts: MeshParts) -> Result<Mesh, ReadError> {
        let need = Need {
            points: parts.positions.len() as u64,
            tets: parts.tets.len() as u64,
            fields: parts.fields.len() as u64,
            extra: 0,
        };
        limit::check(need, "the parsed mesh").map_err(|p| ReadError::new(path, At::File, p))?;
        self.building(path, parts)
    }
}

/// Validate parsed arrays into a [`Mesh`]; a rejection is an error about the
/// file as a whole.
pub(crate) fn build_mesh(
    path: &Path,
    parts: MeshParts,
    progress: &dyn Progress,
) -> Result<Mesh, ReadError> {
    Mesh::new_with(parts, progress).map_err(|e| ReadError::new(path, At::File, Problem::Mesh(e)))
}

/// How [`write_atomic`] creates its temporary and says it is gone. By
/// default it creates a plain file and tells no one; a program that removes
/// its live temporaries on a signal installs its own ([`set_temp_hooks`]),
/// so that the temporary is listed from the moment it exists until it is
/// renamed or removed.
#[derive(Clone, Copy, Debug)]
pub struct TempHooks {
    /// Create the new temporary `path` for writing (it does not exist:
    /// [`write_atomic`] removed any leftover), and list it.
    pub create: fn(&Path) -> std::io::Result<std::fs::File>,
    /// The temporary `path` was renamed or removed: unlist it.
    pub forget: fn(&Path),
}

static TEMP_HOOKS: std::sync::OnceLock<TempHooks> = std::sync::OnceLock::new();

/// Install the hooks of [`write_atomic`]'s temporaries, once per process;
/// false (and nothing changed) when some were installed before.
pub fn set_temp_hooks(hooks: TempHooks) -> bool {
    TEMP_HOOKS.set(hooks).is_ok()
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder,
/// flushed and then renamed over the target, so a failed write never leaves a
/// half-written file where the user's output (or an older good one) was.
/// The temporary goes through the [`TempHooks`] installed, if any.
///
/// A leftover at the temporary's name (a killed process of the same id) is
/// removed first and the temporary made new (`O_EXCL`): whatever sat there,
/// a symlink is never followed (its target is not written) and a fifo is
/// never opened (which would block until a reader came).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    // Named as the host names its temporaries (`.NAME.PID.tetcast-tmp`),
    // so that a later run removes one a killed process left.
    let tmp = dir.join(format!(".{name}.{}.tetcast-tmp", std::process::id()));
    let hooks = TEMP_HOOKS.get();
    let result = (|| {
        match std::fs::remove_file(&tmp) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
        let mut f = match hooks {
            Some(h) => (h.create)(&tmp)?,
            None => create_new(&tmp)?,
        };
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    if let Some(h) = hooks {
        (h.forget)(&tmp);
    }
    result
}

/// Create the file `path`, which must not exist (`O_EXCL`: a symlink or a
/// fifo there is an error, never followed or opened).
pub fn create_new(path: &Path) -> std::io::Result<std::fs::File> {
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("tetcast-file-{}-{name}", std::process::id()))
    }

    #[cfg(unix)]
    #[test]
    fn a_leftover_symlink_at_the_temporary_is_not_followed() {
        // A symlink where write_atomic puts its temporary: the file it
        // points at is someone's, and must come through untouched.
        let dir = temp("leftover");
        std::fs::create_dir_all(&dir).unwrap();
        let victim = dir.join("victim.txt");
        std::fs::write(&victim, b"keep me").unwrap();
        let out = dir.join("out.txt");
        let tmp = dir.join(format!(".out.txt.{}.tetcast-tmp", std::process::id()));
        std::os::unix::fs::symlink(&victim, &tmp).unwrap();
        write_atomic(&out, b"new bytes").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep me");
        assert_eq!(std::fs::read(&out).unwrap(), b"new bytes");
        assert!(!std::fs::symlink_metadata(&out)
            .unwrap()
            .file_type()
            .is_symlink());
        assert!(std::fs::symlink_metadata(&tmp).is_err(), "temporary left");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn text_drops_a_bom_and_refuses_binary() {
        let p = temp("bom.json");
        std::fs::write(&p, b"\xEF\xBB\xBF{}").unwrap();
        assert_eq!(read_text(&p).unwrap(), "{}");
        std::fs::write(&p, b"{\"a\": 1}\0").unwrap();
        let e = read_text(&p).unwrap_err().to_string();
        assert!(e.contains("byte 8") && e.contains("NUL"), "{e}");
        std::fs::write(&p, b"{\"\xFF\"}").unwrap();
        let e = read_text(&p).unwrap_err().to_string();
        assert!(e.contains("byte 2") && e.contains("UTF-8"), "{e}");
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn bounded_reads_stop_at_the_limit() {
        // A reader that never ends, like /dev/zero.
        let mut zeros = std::io::repeat(0);
        let mut out = Vec::new();
        let ended = read_into(&mut zeros, &mut out, 100_000, &|_, _| Ok(()));
        assert!(matches!(ended, Ok(false)));
        assert_eq!(out.len(), 100_001);
        let mut short: &[u8] = b"abc";
        let mut out = Vec::new();
        assert!(matches!(
            read_into(&mut short, &mut out, 3, &|_, _| Ok(())),
            Ok(true)
        ));
        assert_eq!(out, b"abc");
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = std::env::temp_dir().join(format!("tetcast-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(names.len(), 1);
        // A write into a missing folder fails and creates nothing.
        assert!(write_atomic(&dir.join("missing/y.txt"), b"z").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
