//! Test support: a streamed reader checked against its whole-file parser.

use super::ReadError;
use crate::mesh::MeshParts;
use std::path::Path;

/// A parse's outcome as text: the parts (floats by their bits) or the
/// error's message.
pub(crate) fn describe(r: Result<MeshParts, ReadError>) -> String {
    match r {
        Ok(p) => {
            let pos: Vec<[u32; 3]> = p
                .positions
                .iter()
                .map(|v| v.to_array().map(f32::to_bits))
                .collect();
            let fields: Vec<(String, Vec<u32>)> = p
                .fields
                .iter()
                .map(|f| {
                    (
                        f.name.clone(),
                        f.values.iter().map(|v| v.to_bits()).collect(),
                    )
                })
                .collect();
            format!("{pos:?} {:?} {fields:?} {:?}", p.tets, p.warnings)
        }
        Err(e) => format!("error: {e}"),
    }
}

/// The streamed parse of `f` (`streamed`) gives the whole-file parse's
/// (`whole`) parts or error, with chunks small enough to cross every
/// boundary.
pub(crate) fn same_as_whole(
    path: &Path,
    f: &[u8],
    whole: fn(&Path, &[u8]) -> Result<MeshParts, ReadError>,
    streamed: fn(&Path, &[u8], usize) -> Result<MeshParts, ReadError>,
) {
    let want = describe(whole(path, f));
    for chunk in [1, 3, 7, 64, 1 << 20] {
        let got = describe(streamed(path, f, chunk));
        assert_eq!(got, want, "chunk {chunk}\n{}", String::from_utf8_lossy(f));
    }
}
