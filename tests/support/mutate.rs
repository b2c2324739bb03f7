//! Mutations of JSON inputs (cameras, transfer functions, paths) for the
//! property tests: fields dropped, renamed or duplicated, values of the
//! wrong type, huge, tiny or non-finite numbers, lists of the wrong length,
//! and truncated text.
//!
//! A mutation is plain data ([`Edit`]), so a property test draws a list of
//! them and [`apply`] makes the text; a failing case shrinks to the few
//! edits that matter.

use proptest::prelude::*;
use serde_json::{Map, Number, Value};

/// Replacement values: other types, and numbers at the edges of `f64` and
/// of what a frame resolves.
fn pool(k: u8) -> Value {
    let num = |v: f64| Number::from_f64(v).map_or(Value::Null, Value::Number);
    match k % 20 {
        0 => Value::Null,
        1 => Value::Bool(true),
        2 => Value::String("x".into()),
        3 => Value::Array(vec![]),
        4 => Value::Object(Map::new()),
        5 => serde_json::json!([1.0, 2.0]),
        6 => serde_json::json!([1.0, 2.0, 3.0, 4.0]),
        7 => num(0.0),
        8 => num(-1.0),
        9 => num(1e-300),
        10 => num(1e300),
        11 => num(5e-324),
        12 => num(1e30),
        13 => num(-1e30),
        14 => num(3e38),
        15 => num(f64::MAX),
        16 => num(1e7),
        17 => num(0.5),
        18 => num(179.9999),
        _ => num(-0.0),
    }
}

/// One mutation; `at` picks the node (in a depth-first numbering, modulo
/// the node count) and `k` the variant.
#[derive(Clone, Copy, Debug)]
pub enum Edit {
    /// Remove the node from its object or list.
    Drop {
        /// The node.
        at: u32,
    },
    /// Rename an object field (a typo: an `x` appended).
    Rename {
        /// The node.
        at: u32,
    },
    /// Replace the node by a value of the pool.
    Replace {
        /// The node.
        at: u32,
        /// The value.
        k: u8,
    },
    /// Append a value of the pool to a list (one element too many).
    Extend {
        /// The node (a list).
        at: u32,
        /// The value.
        k: u8,
    },
}

/// How many nodes below (and including) `v`.
fn count(v: &Value) -> u32 {
    1 + match v {
        Value::Array(a) => a.iter().map(count).sum(),
        Value::Object(o) => o.values().map(count).sum(),
        _ => 0,
    }
}

/// Apply `f` to the parent of node `n` (depth-first, the root is 0) with the
/// child's position in it; the root itself has no parent and is left alone.
fn at_parent(v: &mut Value, n: u32, f: &mut dyn FnMut(&mut Value, usize)) -> bool {
    let mut left = n;
    fn walk(v: &mut Value, left: &mut u32, f: &mut dyn FnMut(&mut Value, usize)) -> bool {
        let len = match v {
            Value::Array(a) => a.len(),
            Value::Object(o) => o.len(),
            _ => 0,
        };
        for i in 0..len {
            *left -= 1;
            if *left == 0 {
                f(v, i);
                return true;
            }
            let child = match v {
                Value::Array(a) => &mut a[i],
                Value::Object(o) => match o.values_mut().nth(i) {
                    Some(c) => c,
                    None => return false,
                },
                _ => return false,
            };
            let c = count(child) - 1;
            if *left <= c {
                return walk(child, left, f);
            }
            *left -= c;
        }
        false
    }
    left > 0 && walk(v, &mut left, f)
}

fn edit(v: &mut Value, e: Edit) {
    let n = count(v);
    let node = |at: u32| 1 + at % n.saturating_sub(1).max(1);
    match e {
        Edit::Drop { at } => {
            at_parent(v, node(at), &mut |p, i| match p {
                Value::Array(a) => {
                    a.remove(i);
                }
                Value::Object(o) => {
                    if let Some(k) = o.keys().nth(i).cloned() {
                        o.remove(&k);
                    }
                }
                _ => {}
            });
        }
        Edit::Rename { at } => {
            at_parent(v, node(at), &mut |p, i| {
                if let Value::Object(o) = p {
                    if let Some(k) = o.keys().nth(i).cloned() {
                        if let Some(x) = o.remove(&k) {
                            o.insert(format!("{k}x"), x);
                        }
                    }
                }
            });
        }
        Edit::Replace { at, k } => {
            at_parent(v, node(at), &mut |p, i| match p {
                Value::Array(a) => a[i] = pool(k),
                Value::Object(o) => {
                    if let Some(x) = o.values_mut().nth(i) {
                        *x = pool(k);
                    }
                }
                _ => {}
            });
        }
        Edit::Extend { at, k } => {
            at_parent(v, node(at), &mut |p, i| {
                let child = match p {
                    Value::Array(a) => a.get_mut(i),
                    Value::Object(o) => o.values_mut().nth(i),
                    _ => None,
                };
                if let Some(Value::Array(a)) = child {
                    a.push(pool(k));
                }
            });
        }
    }
}

/// Text-level damage that a value tree cannot hold.
#[derive(Clone, Copy, Debug)]
pub enum Damage {
    /// None.
    None,
    /// Cut the text at this fraction (in 1/256) of its length.
    Truncate(u8),
    /// Repeat the first field (a duplicate key).
    DuplicateFirst,
    /// Write a non-finite literal in place of the first number.
    NonFinite(u8),
    /// A number too large for `f64` in place of the first number.
    Overflow,
}

/// `base` after `edits`, as text, with `damage` done to the text.
pub fn apply(base: &Value, edits: &[Edit], damage: Damage) -> String {
    let mut v = base.clone();
    for &e in edits {
        edit(&mut v, e);
    }
    let text = v.to_string();
    let first_number = || {
        text.char_indices()
            .find(|&(_, c)| c.is_ascii_digit() || c == '-')
            .map(|(i, _)| {
                let end = text[i..]
                    .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
                    .map_or(text.len(), |e| i + e);
                (i, end)
            })
    };
    match damage {
        Damage::None => text,
        Damage::Truncate(f) => {
            let mut cut = text.len() * f as usize / 256;
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
        Damage::DuplicateFirst => match v.as_object().and_then(|o| o.iter().next()) {
            Some((k, x)) => format!("{{{}:{x},{}", Value::String(k.clone()), &text[1..]),
            None => text,
        },
        Damage::NonFinite(k) => match first_number() {
            Some((a, b)) => {
                let lit = ["NaN", "Infinity", "-Infinity", "nan", "inf"][k as usize % 5];
                format!("{}{lit}{}", &text[..a], &text[b..])
            }
            None => text,
        },
        Damage::Overflow => match first_number() {
            Some((a, b)) => format!("{}1e400{}", &text[..a], &text[b..]),
            None => text,
        },
    }
}

/// Up to three edits of any kind.
pub fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        any::<u32>().prop_map(|at| Edit::Drop { at }),
        any::<u32>().prop_map(|at| Edit::Rename { at }),
        (any::<u32>(), any::<u8>()).prop_map(|(at, k)| Edit::Replace { at, k }),
        (any::<u32>(), any::<u8>()).prop_map(|(at, k)| Edit::Extend { at, k }),
    ];
    proptest::collection::vec(edit, 0..4)
}

/// No damage half the time, else one kind of it.
pub fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        4 => Just(Damage::None),
        1 => any::<u8>().prop_map(Damage::Truncate),
        1 => Just(Damage::DuplicateFirst),
        1 => any::<u8>().prop_map(Damage::NonFinite),
        1 => Just(Damage::Overflow),
    ]
}

/// The property tests' configuration: 256 cases (`PROPTEST_CASES` raises
/// it for a longer local run), nothing written to the repository.
pub fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256);
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edits_reach_every_node() {
        let base = serde_json::json!({"a": [1.0, 2.0], "b": {"c": 3.0}});
        assert_eq!(count(&base), 6);
        let dropped: Vec<String> = (0..5)
            .map(|at| apply(&base, &[Edit::Drop { at }], Damage::None))
            .collect();
        assert!(dropped.contains(&r#"{"b":{"c":3.0}}"#.to_string()));
        assert!(dropped.contains(&r#"{"a":[1.0],"b":{"c":3.0}}"#.to_string()));
        assert!(dropped.contains(&r#"{"a":[1.0,2.0],"b":{}}"#.to_string()));
        let dup = apply(&base, &[], Damage::DuplicateFirst);
        assert_eq!(dup, r#"{"a":[1.0,2.0],"a":[1.0,2.0],"b":{"c":3.0}}"#);
    }
}
