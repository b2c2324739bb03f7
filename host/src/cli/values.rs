//! The value enums of `tetcast render`'s options, as clap value types (so
//! `--help` lists them), and what each means to the renderer.

use clap::ValueEnum;
use tetcast_core::render::{OpticsKind, Quantity, Reconstruct};

/// `--optics`: the optical model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OpticsArg {
    // Emission and absorption (`ea` for short).
    #[value(alias = "ea")]
    EmissionAbsorption,
    // Absorption only: what the volume takes from the background.
    Absorption,
    // Emission only.
    Emission,
    // Maximum intensity projection.
    Mip,
}

impl OpticsArg {
    /// The renderer's optics.
    pub fn kind(self) -> OpticsKind {
        match self {
            OpticsArg::EmissionAbsorption => OpticsKind::EmissionAbsorption,
            OpticsArg::Absorption => OpticsKind::Absorption,
            OpticsArg::Emission => OpticsKind::Emission,
            OpticsArg::Mip => OpticsKind::MaxIntensity,
        }
    }
}

/// `--quantity`: what a ray accumulates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum QuantityArg {
    // The colour of the optical model (`colour` too).
    #[value(alias = "colour")]
    Color,
    // The length of the ray inside the mesh.
    Thickness,
    // The number of cells the ray crosses.
    Crossings,
}

impl QuantityArg {
    /// The renderer's quantity.
    pub fn quantity(self) -> Quantity {
        match self {
            QuantityArg::Color => Quantity::Color,
            QuantityArg::Thickness => Quantity::Thickness,
            QuantityArg::Crossings => Quantity::Crossings,
        }
    }
}

/// `--reconstruct`: how block and anytime frames rebuild the full image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ReconstructArg {
    // The nearest sample.
    Nearest,
    // Bilinear interpolation of the samples.
    Bilinear,
    // Adaptive sampling under the ray budget of `--block P`, nearest
    // reconstruction of what it traced.
    Adaptive,
}

impl ReconstructArg {
    /// The renderer's reconstruction (adaptive frames reconstruct nearest).
    pub fn reconstruct(self) -> Reconstruct {
        match self {
            ReconstructArg::Nearest | ReconstructArg::Adaptive => Reconstruct::Nearest,
            ReconstructArg::Bilinear => Reconstruct::Bilinear,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_keep_their_spellings_and_aliases() {
        let optics = |s| OpticsArg::from_str(s, false).map(OpticsArg::kind);
        assert_eq!(
            optics("emission-absorption"),
            Ok(OpticsKind::EmissionAbsorption)
        );
        assert_eq!(optics("ea"), Ok(OpticsKind::EmissionAbsorption));
        assert_eq!(optics("mip"), Ok(OpticsKind::MaxIntensity));
        assert!(optics("xray").is_err());
        let q = |s| QuantityArg::from_str(s, false).map(QuantityArg::quantity);
        assert_eq!(q("colour"), Ok(Quantity::Color));
        assert_eq!(q("crossings"), Ok(Quantity::Crossings));
        let r = |s| ReconstructArg::from_str(s, false).map(ReconstructArg::reconstruct);
        assert_eq!(r("adaptive"), Ok(Reconstruct::Nearest));
        assert_eq!(r("bilinear"), Ok(Reconstruct::Bilinear));
    }
}
