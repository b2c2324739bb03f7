//! `--controller`: which frame controller drives a replay, as a typed clap
//! value whose choices `--help` lists (`fixed:P` and `fixed:L,P` carry
//! numbers, so it is not a plain value enum).

use clap::builder::{PossibleValue, TypedValueParser};
use clap::error::ErrorKind;
use std::ffi::OsStr;

/// Which controller drives the replay.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerKind {
    /// The tetcast scheduler with anytime frames: block frames cut at the
    /// deadline, chosen by least expected error.
    Tetcast,
    /// The tetcast scheduler without cuts: the least error predicted to fit
    /// with its adaptive margin.
    TetcastFit,
    /// VTK's image sample distance rule.
    VtkRule,
    /// Always the same (level, block size).
    Fixed(u8, u8),
}

impl ControllerKind {
    /// Parse `tetcast`, `tetcast-fit`, `vtk-rule`, `fixed:P` (P in 1..=9,
    /// level 0) or `fixed:L,P` (level L of detail).
    pub fn parse(s: &str) -> Result<ControllerKind, String> {
        match s {
            "tetcast" => Ok(ControllerKind::Tetcast),
            "tetcast-fit" => Ok(ControllerKind::TetcastFit),
            "vtk-rule" | "vtk" => Ok(ControllerKind::VtkRule),
            _ => {
                let Some(spec) = s.strip_prefix("fixed:") else {
                    return Err(format!("--controller {s:?}: use tetcast, tetcast-fit, vtk-rule, fixed:P or fixed:L,P (P in 1..=9)"));
                };
                let (l, p) = match spec.split_once(',') {
                    Some((l, p)) => (l.trim(), p.trim()),
                    None => ("0", spec.trim()),
                };
                let Ok(level) = l.parse::<u8>() else {
                    return Err(format!(
                        "--controller {s:?}: the level L of fixed:L,P must be a small integer"
                    ));
                };
                match p.parse::<u8>() {
                    Ok(p) if (1..=9).contains(&p) => Ok(ControllerKind::Fixed(level, p)),
                    _ => Err(format!(
                        "--controller {s:?}: the block P of fixed:P must be in 1..=9"
                    )),
                }
            }
        }
    }

    /// The name as given on the command line.
    pub fn name(self) -> String {
        match self {
            ControllerKind::Tetcast => "tetcast".into(),
            ControllerKind::TetcastFit => "tetcast-fit".into(),
            ControllerKind::VtkRule => "vtk-rule".into(),
            ControllerKind::Fixed(0, p) => format!("fixed:{p}"),
            ControllerKind::Fixed(l, p) => format!("fixed:{l},{p}"),
        }
    }
}

/// The clap parser of `--controller`: [`ControllerKind::parse`], with the
/// choices listed for `--help`.
#[derive(Clone, Copy, Debug)]
pub struct ControllerParser;

impl TypedValueParser for ControllerParser {
    type Value = ControllerKind;

    fn parse_ref(
        &self,
        _cmd: &clap::Command,
        _arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<ControllerKind, clap::Error> {
        let s = value
            .to_str()
            .ok_or_else(|| clap::Error::raw(ErrorKind::InvalidUtf8, "--controller: not UTF-8\n"))?;
        ControllerKind::parse(s).map_err(|e| clap::Error::raw(ErrorKind::InvalidValue, e + "\n"))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        let names = ["tetcast", "tetcast-fit", "vtk-rule", "fixed:P", "fixed:L,P"];
        Some(Box::new(names.into_iter().map(PossibleValue::new)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controllers_parse() {
        assert_eq!(
            ControllerKind::parse("tetcast"),
            Ok(ControllerKind::Tetcast)
        );
        assert_eq!(
            ControllerKind::parse("vtk-rule"),
            Ok(ControllerKind::VtkRule)
        );
        assert_eq!(
            ControllerKind::parse("fixed:4"),
            Ok(ControllerKind::Fixed(0, 4))
        );
        assert_eq!(
            ControllerKind::parse("fixed:2,5"),
            Ok(ControllerKind::Fixed(2, 5))
        );
        assert_eq!(ControllerKind::Fixed(2, 5).name(), "fixed:2,5");
        assert_eq!(ControllerKind::Fixed(0, 5).name(), "fixed:5");
        for bad in ["fixed:0", "fixed:10", "fixed:x", "fixed", "best"] {
            let e = ControllerKind::parse(bad).unwrap_err();
            assert!(e.contains("--controller"), "{e}");
        }
    }

    #[test]
    fn the_parser_takes_every_spelling_and_lists_the_choices() {
        let cmd = clap::Command::new("t");
        for (s, want) in [
            ("tetcast-fit", ControllerKind::TetcastFit),
            ("fixed:1,3", ControllerKind::Fixed(1, 3)),
        ] {
            assert_eq!(
                ControllerParser
                    .parse_ref(&cmd, None, OsStr::new(s))
                    .unwrap(),
                want
            );
        }
        assert!(ControllerParser
            .parse_ref(&cmd, None, OsStr::new("best"))
            .is_err());
        let listed: Vec<String> = ControllerParser
            .possible_values()
            .unwrap()
            .map(|v| v.get_name().to_string())
            .collect();
        assert!(listed.contains(&"fixed:L,P".to_string()), "{listed:?}");
    }
}
