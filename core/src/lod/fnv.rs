//! The 64-bit FNV-1a hash, fed in words: the content key of a pyramid
//! ([`super::content_key`]), the cache file's checksum ([`super::cache`])
//! and the host's calibration key. One small sequential hash, not a fast
//! one: it runs once per build or load over the source's arrays, and
//! its value is part of the cache format, so it must never change.

/// A 64-bit FNV-1a hash, fed in words.
#[derive(Clone, Copy, Debug)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Feed bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Feed a `u32` (little-endian bytes).
    pub fn u32(&mut self, x: u32) {
        self.bytes(&x.to_le_bytes());
    }

    /// Feed a `u64`.
    pub fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes());
    }

    /// The hash so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}
