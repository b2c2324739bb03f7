//! What this CPU runs beyond the target's baseline, found once per
//! renderer: the one decision behind every kernel compiled twice.
//!
//! ## Why it looks like this
//! The x86-64 baseline is SSE2. AVX2 halves the reconstruction's
//! instructions a pixel ([`Oct`](super::px::Oct), eight pixels a register)
//! and gives the walk three-operand instructions (fewer register copies
//! a step), so those two kernels are also compiled with it enabled and
//! chosen by [`Isa`]. A function compiled for AVX2 must only run on a CPU
//! that has it, so each takes an [`Avx2`] token, which only
//! [`Isa::detect`] makes, after asking the CPU. Both compilations run the
//! same IEEE operations (no fused multiply-add is enabled, and the
//! compiler reassociates no floating point), so a frame is the same bit
//! for bit on either; tests render both and compare.

/// Proof that this CPU runs AVX2: made only by [`Isa::detect`] after the
/// CPU said so, and taken by every function compiled for it.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Avx2(());

/// The instruction set the renderer's twice-compiled kernels run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// AVX2, with its token.
    #[cfg(target_arch = "x86_64")]
    Avx2(Avx2),
}

impl Isa {
    /// The widest this CPU runs.
    pub(crate) fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Isa::Avx2(Avx2(()));
        }
        Isa::Baseline
    }
}
