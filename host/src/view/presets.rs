//! The transfer functions the viewer's `t` key cycles through, and the
//! JSON it writes them as.

use crate::args::tf_arg;
use crate::load::Loaded;
use anyhow::Context;
use tetcast_core::render::tf::TransferFunction;

/// The transfer functions `t` cycles through, for the active field: the
/// user's (`--tf`, or the automatic ramp), then the built-in presets made
/// from the automatic ramp's range.
pub(super) struct Presets {
    pub(super) items: Vec<(String, TransferFunction)>,
}

impl Presets {
    /// Presets for `loaded`'s active field; `user` is `--tf` (a file is
    /// read once, at start, and kept).
    pub(super) fn new(
        loaded: &Loaded,
        user: Option<&(String, TransferFunction)>,
    ) -> anyhow::Result<Presets> {
        let auto = tf_arg(None, loaded)?;
        let scaled = |k: f64| {
            let pts: Vec<[f64; 5]> = (0..auto.len())
                .map(|i| {
                    let c = auto.rgb[i];
                    [auto.s[i], c[0], c[1], c[2], auto.tau[i] * k]
                })
                .collect();
            TransferFunction::from_points(&pts)
        };
        // The ramp's 1st and 99th percentile and its top extinction.
        let (lo, hi) = (auto.s[0], auto.s[auto.len() - 1]);
        let top = auto.max_tau();
        let at = |f: f64| lo + (hi - lo) * f;
        let band = TransferFunction::from_points(&[
            [at(0.55), 1.0, 0.55, 0.1, 0.0],
            [at(0.7), 1.0, 0.75, 0.3, 3.0 * top],
            [at(0.85), 1.0, 0.55, 0.1, 0.0],
        ]);
        let grey = TransferFunction::from_points(&[
            [lo, 1.0, 1.0, 1.0, 0.0],
            [hi, 1.0, 1.0, 1.0, 0.5 * top],
        ]);
        let mut items = Vec::new();
        match user {
            Some(u) => items.push(u.clone()),
            None => items.push(("auto".to_string(), auto.clone())),
        }
        let built = [
            ("glass", scaled(0.25)),
            ("dense", scaled(3.0)),
            ("band", band),
            ("grey", grey),
        ];
        for (name, tf) in built {
            let tf = tf.with_context(|| format!("building the {name} transfer function"))?;
            items.push((name.to_string(), tf));
        }
        if user.is_some() {
            items.insert(1, ("auto".to_string(), auto));
        }
        Ok(Presets { items })
    }
}

/// The transfer function as the image model's JSON (`{"points": [[s, r, g,
/// b, tau], ...]}`); `TransferFunction::from_json` reads it back exactly.
pub(super) fn tf_json(tf: &TransferFunction) -> String {
    let points: Vec<[f64; 5]> = (0..tf.len())
        .map(|i| {
            let c = tf.rgb[i];
            [tf.s[i], c[0], c[1], c[2], tf.tau[i]]
        })
        .collect();
    serde_json::to_string_pretty(&serde_json::json!({ "points": points })).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn tf_json_round_trips_exactly() {
        let tf = TransferFunction::auto(-0.3, 7.1, 2.9);
        let back = TransferFunction::from_json(&tf_json(&tf)).unwrap();
        assert_eq!(back, tf);
    }

    #[test]
    fn presets_are_distinct_and_valid() {
        let mesh = tetcast_core::demo::demo_mesh_sized(tetcast_core::demo::DemoSize::Small);
        let Ok(mesh) = mesh else {
            panic!("demo mesh");
        };
        let loaded = Loaded {
            mesh,
            name: "demo".into(),
            load_time: Duration::ZERO,
        };
        let p = Presets::new(&loaded, None).unwrap();
        assert_eq!(p.items[0].0, "auto");
        assert_eq!(p.items[0].1, tf_arg(None, &loaded).unwrap());
        for i in 0..p.items.len() {
            for j in 0..i {
                assert_ne!(
                    p.items[i].1, p.items[j].1,
                    "{} {}",
                    p.items[i].0, p.items[j].0
                );
            }
        }
        let user = Some((
            "mine.json".to_string(),
            TransferFunction::auto(0.0, 1.0, 1.0),
        ));
        let p = Presets::new(&loaded, user.as_ref()).unwrap();
        assert_eq!(p.items[0].0, "mine.json");
        assert_eq!(p.items[1].0, "auto");
    }
}
