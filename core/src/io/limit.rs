//! The memory a mesh file asks for, judged before anything is allocated.
//!
//! A header's counts (points, cells, fields) say how much memory the mesh
//! will hold once loaded. A file that asks for more than this machine has
//! is refused with the numbers, before the first big allocation, instead
//! of being read until the kernel's out-of-memory killer ends the process.
//! The limit is the kernel's `MemAvailable` (`/proc/meminfo`), or the
//! byte count in [`MEMORY_ENV`] when that is set (tests set it small);
//! where neither is known there is no limit.
//!
//! The figures per element are what a loaded mesh keeps resident, renderer
//! included ([`BYTES_PER_TET`] is the target of issue 14's compact layout),
//! so a mesh refused here could not have been rendered either.

use super::error::Problem;

/// Resident bytes per tetrahedron of a loaded mesh ready to render (cells,
/// topology and the renderer's cell table). Adjust it when the layout
/// changes.
pub const BYTES_PER_TET: u64 = 60;

/// Resident bytes per point for its position (three `f32`).
pub const BYTES_PER_POINT: u64 = 12;

/// Resident bytes per point for each field (one `f32`).
pub const BYTES_PER_VALUE: u64 = 4;

/// The environment variable that overrides the limit: a byte count, with
/// an optional `K`, `M`, `G` or `T` (powers of 1024).
pub const MEMORY_ENV: &str = "TETCAST_MAX_MEMORY";

/// What a file's header asks for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Need {
    /// Points.
    pub points: u64,
    /// Tetrahedra (for cell formats, at least one per cell).
    pub tets: u64,
    /// Point fields.
    pub fields: u64,
    /// Bytes held besides the mesh while it is built (a file read whole).
    pub extra: u64,
}

impl Need {
    /// The bytes this asks for (saturating).
    pub fn bytes(&self) -> u64 {
        let per_point = BYTES_PER_POINT.saturating_add(BYTES_PER_VALUE.saturating_mul(self.fields));
        self.points
            .saturating_mul(per_point)
            .saturating_add(self.tets.saturating_mul(BYTES_PER_TET))
            .saturating_add(self.extra)
    }
}

/// The memory limit: bytes, and where the figure comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limit {
    /// Bytes a load may ask for.
    pub bytes: u64,
    /// `MemAvailable` or the environment variable.
    pub from: &'static str,
}

/// Parse a byte count like `4096`, `512M` or `24G`.
pub fn parse_bytes(s: &str) -> Option<u64> {
    let s = s.trim();
    let (digits, shift) = match s.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let shift = match c.to_ascii_uppercase() {
                'K' => 10,
                'M' => 20,
                'G' => 30,
                'T' => 40,
                _ => return None,
            };
            (s.get(..i)?, shift)
        }
        _ => (s, 0),
    };
    digits
        .trim()
        .parse::<u64>()
        .ok()?
        .checked_mul(1u64 << shift)
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb = line.split_whitespace().nth(1)?.parse::<u64>().ok()?;
    kb.checked_mul(1024)
}

/// This process's limit: [`MEMORY_ENV`] if set, else `MemAvailable`, else
/// none. A malformed override is an error, not ignored.
pub fn limit() -> Result<Option<Limit>, Problem> {
    if let Some(v) = std::env::var_os(MEMORY_ENV) {
        let s = v.to_string_lossy();
        return match parse_bytes(&s) {
            Some(bytes) => Ok(Some(Limit {
                bytes,
                from: MEMORY_ENV,
            })),
            None => Err(Problem::Setting(format!(
                "{MEMORY_ENV}={s:?}: expected a byte count like 4096, 512M or 24G"
            ))),
        };
    }
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .as_deref()
        .and_then(mem_available);
    Ok(available.map(|bytes| Limit {
        bytes,
        from: "MemAvailable in /proc/meminfo",
    }))
}

/// Refuse `need` if it exceeds `limit`; `what` says what asks for it.
pub fn check_against(need: Need, what: &str, limit: Option<Limit>) -> Result<(), Problem> {
    let Some(limit) = limit else {
        return Ok(());
    };
    let needed = need.bytes();
    if needed <= limit.bytes {
        return Ok(());
    }
    Err(Problem::Memory {
        needed,
        limit: limit.bytes,
        detail: format!(
            "{what}: {} points, {} tetrahedra, {} fields{} at {BYTES_PER_TET} bytes per \
             tetrahedron, {BYTES_PER_POINT} per point and {BYTES_PER_VALUE} per value; the \
             limit is {} ({})",
            need.points,
            need.tets,
            need.fields,
            if need.extra > 0 {
                format!(", and {} bytes of file held while reading", need.extra)
            } else {
                String::new()
            },
            gib(limit.bytes),
            limit.from,
        ),
    })
}

/// Refuse `need` if it exceeds this process's [`limit`].
pub fn check(need: Need, what: &str) -> Result<(), Problem> {
    check_against(need, what, limit()?)
}

/// Bytes as GiB for messages.
pub(crate) fn gib(bytes: u64) -> String {
    format!("{:.2} GiB", bytes as f64 / (1u64 << 30) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_counts_parse() {
        assert_eq!(parse_bytes("4096"), Some(4096));
        assert_eq!(parse_bytes("512M"), Some(512 << 20));
        assert_eq!(parse_bytes(" 24g "), Some(24 << 30));
        assert_eq!(parse_bytes("1.5G"), None);
        assert_eq!(parse_bytes("G"), None);
        assert_eq!(parse_bytes("3X"), None);
        assert_eq!(parse_bytes("99999999999T"), None);
    }

    #[test]
    fn meminfo_is_read_in_bytes() {
        let m = "MemTotal:       24000000 kB\nMemFree: 1 kB\nMemAvailable:   2048 kB\n";
        assert_eq!(mem_available(m), Some(2048 * 1024));
        assert_eq!(mem_available("MemTotal: 5 kB\n"), None);
    }

    #[test]
    fn a_need_beyond_the_limit_is_refused_with_its_numbers() {
        let need = Need {
            points: 10,
            tets: 10_000_000_000,
            fields: 2,
            extra: 0,
        };
        assert_eq!(need.bytes(), 10 * 20 + 10_000_000_000 * BYTES_PER_TET);
        let limit = Some(Limit {
            bytes: 1 << 30,
            from: "test",
        });
        let e = check_against(need, "header", limit)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("600000000200") && e.contains("10000000000 tetrahedra"),
            "{e}"
        );
        let small = Need {
            points: 4,
            tets: 1,
            ..Need::default()
        };
        assert!(check_against(small, "header", limit).is_ok());
        assert!(check_against(need, "header", None).is_ok());
        // Saturating: no count overflows the estimate.
        let huge = Need {
            points: u64::MAX,
            tets: u64::MAX,
            fields: u64::MAX,
            extra: u64::MAX,
        };
        assert_eq!(huge.bytes(), u64::MAX);
    }
}
