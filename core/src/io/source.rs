//! Random access to a reader's input: a regular file read with positioned
//! reads, or bytes already in memory.
//!
//! A reader that knows where its big arrays are (PLOT3D) asks for them
//! chunk by chunk and decodes each chunk straight into the final array, so
//! the file is never held whole beside the mesh. Positioned reads
//! (`pread`) take `&self`, so the chunks of one array are read and decoded
//! in parallel, each by the thread that writes its part of the output.
//! Bytes in memory (a pipe or device read whole, or a caller's slice) give
//! the same chunks, so one parser serves both.

use std::fs::File;

/// Where a reader's bytes come from.
pub(crate) enum Source<'a> {
    /// Bytes in memory.
    Mem(&'a [u8]),
    /// A regular file of the given length.
    File(&'a File, u64),
}

impl Source<'_> {
    /// The input's length in bytes.
    pub(crate) fn len(&self) -> u64 {
        match self {
            Source::Mem(b) => b.len() as u64,
            Source::File(_, len) => *len,
        }
    }

    /// Fill `buf` with the bytes from `off`; the range must lie within
    /// [`Source::len`] (an input that shrank meanwhile is an error).
    pub(crate) fn read_at(&self, off: u64, buf: &mut [u8]) -> std::io::Result<()> {
        match self {
            Source::Mem(b) => {
                let part = usize::try_from(off)
                    .ok()
                    .and_then(|s| b.get(s..s.checked_add(buf.len())?));
                match part {
                    Some(p) => {
                        buf.copy_from_slice(p);
                        Ok(())
                    }
                    None => Err(std::io::ErrorKind::UnexpectedEof.into()),
                }
            }
            Source::File(f, _) => read_exact_at(f, off, buf),
        }
    }
}

#[cfg(unix)]
fn read_exact_at(f: &File, off: u64, buf: &mut [u8]) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(f, buf, off)
}

#[cfg(windows)]
fn read_exact_at(f: &File, mut off: u64, mut buf: &mut [u8]) -> std::io::Result<()> {
    use std::os::windows::fs::FileExt;
    while !buf.is_empty() {
        match f.seek_read(buf, off) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => {
                buf = std::mem::take(&mut buf).get_mut(n..).unwrap_or_default();
                off += n as u64;
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_and_file_give_the_same_bytes() {
        let bytes: Vec<u8> = (0..=255u8).cycle().take(10_000).collect();
        let p = std::env::temp_dir().join(format!("tetcast-source-{}", std::process::id()));
        std::fs::write(&p, &bytes).unwrap();
        let f = File::open(&p).unwrap();
        for src in [Source::Mem(&bytes), Source::File(&f, bytes.len() as u64)] {
            assert_eq!(src.len(), 10_000);
            let mut buf = [0u8; 7];
            src.read_at(300, &mut buf).unwrap();
            assert_eq!(buf, bytes[300..307]);
            assert!(src.read_at(9_995, &mut buf).is_err());
        }
        std::fs::remove_file(&p).unwrap();
    }
}
