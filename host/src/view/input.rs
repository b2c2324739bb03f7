//! The viewer's input: what each key does ([`Action`]), the presses
//! collected between frames ([`KeyPresses`], from minifb's callback, so a
//! tap between two frames is not lost) and one frame's input
//! ([`FrameInput`], fixed size, so polling allocates nothing), from the
//! window or a script alike.

use minifb::{Key, MouseButton, MouseMode, Window};
use std::cell::Cell;
use std::rc::Rc;

/// Target rates the `+` and `-` keys step through, Hz.
const RATES: [f64; 12] = [
    5.0, 10.0, 15.0, 20.0, 24.0, 30.0, 40.0, 50.0, 60.0, 75.0, 90.0, 120.0,
];

/// What a key does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Make the next field active.
    NextField,
    /// Switch to the next transfer-function preset.
    NextTf,
    /// Next higher target rate.
    RateUp,
    /// Next lower target rate.
    RateDown,
    /// Target rate 10 k Hz for digit k.
    Rate(u8),
    /// Back to the initial camera.
    Reset,
    /// Switch the overlay off or on.
    Overlay,
    /// Print the keys.
    Help,
    /// End the session.
    Quit,
}

impl Action {
    /// The action of a key name in scripts.
    pub fn from_name(s: &str) -> Option<Action> {
        Some(match s {
            "f" => Action::NextField,
            "t" => Action::NextTf,
            "plus" | "+" => Action::RateUp,
            "minus" | "-" => Action::RateDown,
            "r" => Action::Reset,
            "o" => Action::Overlay,
            "h" => Action::Help,
            "q" | "esc" => Action::Quit,
            d if d.len() == 1 && ("1"..="9").contains(&d) => Action::Rate(d.as_bytes()[0] - b'0'),
            _ => return None,
        })
    }
}

/// Keys and what they do.
const KEYS: [(Key, Action); 20] = [
    (Key::F, Action::NextField),
    (Key::T, Action::NextTf),
    (Key::Equal, Action::RateUp),
    (Key::NumPadPlus, Action::RateUp),
    (Key::Minus, Action::RateDown),
    (Key::NumPadMinus, Action::RateDown),
    (Key::R, Action::Reset),
    (Key::O, Action::Overlay),
    (Key::H, Action::Help),
    (Key::Q, Action::Quit),
    (Key::Escape, Action::Quit),
    (Key::Key1, Action::Rate(1)),
    (Key::Key2, Action::Rate(2)),
    (Key::Key3, Action::Rate(3)),
    (Key::Key4, Action::Rate(4)),
    (Key::Key5, Action::Rate(5)),
    (Key::Key6, Action::Rate(6)),
    (Key::Key7, Action::Rate(7)),
    (Key::Key8, Action::Rate(8)),
    (Key::Key9, Action::Rate(9)),
];

// One bit per key in `KeyPresses`.
const _: () = assert!(KEYS.len() <= 32);

pub(super) const HELP: &str =
    "keys: drag = orbit, wheel = zoom, f = next field, t = next transfer function, \
+/- or 1..9 = target rate (10..90 Hz), r = reset view, o = overlay, q/Esc = quit";

/// Most actions kept per frame (more key presses in one frame are dropped).
const MAX_ACTIONS: usize = 8;

/// One frame's input, from the window or a script; fixed size, so polling
/// allocates nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameInput {
    /// Pointer position in pixels, if in the window.
    pub pos: Option<(f64, f64)>,
    /// Left button down.
    pub down: bool,
    /// Wheel notches this frame (positive: closer).
    pub wheel: f64,
    actions: [Option<Action>; MAX_ACTIONS],
    n: usize,
}

impl FrameInput {
    /// Add a key action (dropped past `MAX_ACTIONS`).
    pub fn push(&mut self, a: Action) {
        if self.n < MAX_ACTIONS {
            self.actions[self.n] = Some(a);
            self.n += 1;
        }
    }

    /// The key actions of the frame, in order.
    pub fn actions(&self) -> impl Iterator<Item = Action> + '_ {
        self.actions[..self.n].iter().flatten().copied()
    }

    /// Read the window's pointer, button and wheel, and the key presses
    /// `keys` collected since the last frame.
    pub(super) fn poll(window: &Window, keys: &KeyPresses) -> FrameInput {
        let mut input = FrameInput {
            pos: window
                .get_mouse_pos(MouseMode::Discard)
                .map(|(x, y)| (x as f64, y as f64)),
            down: window.get_mouse_down(MouseButton::Left),
            wheel: window.get_scroll_wheel().map_or(0.0, |(_, y)| y as f64),
            ..FrameInput::default()
        };
        let pressed = keys.0.replace(0);
        for (i, (_, action)) in KEYS.iter().enumerate() {
            if pressed & (1 << i) != 0 {
                input.push(*action);
            }
        }
        input
    }
}

/// Key presses since the last frame, one bit per entry of `KEYS`, set from
/// minifb's key callback. Polling key levels once a frame would miss a tap
/// pressed and released between two frames; the callback sees every press.
#[derive(Clone, Default)]
pub(super) struct KeyPresses(Rc<Cell<u32>>);

impl minifb::InputCallback for KeyPresses {
    fn add_char(&mut self, _: u32) {}

    fn set_key_state(&mut self, key: Key, down: bool) {
        if down {
            if let Some(i) = KEYS.iter().position(|(k, _)| *k == key) {
                self.0.set(self.0.get() | 1 << i);
            }
        }
    }
}

/// The rate after `a` from `hz`.
pub(super) fn next_rate(hz: f64, a: Action) -> f64 {
    match a {
        Action::RateUp => RATES.iter().copied().find(|&r| r > hz).unwrap_or(hz),
        Action::RateDown => RATES.iter().rev().copied().find(|&r| r < hz).unwrap_or(hz),
        Action::Rate(k) => 10.0 * f64::from(k),
        _ => hz,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_step_and_digits_set() {
        assert_eq!(next_rate(30.0, Action::RateUp), 40.0);
        assert_eq!(next_rate(30.0, Action::RateDown), 24.0);
        assert_eq!(next_rate(120.0, Action::RateUp), 120.0);
        assert_eq!(next_rate(5.0, Action::RateDown), 5.0);
        assert_eq!(next_rate(33.0, Action::RateDown), 30.0);
        assert_eq!(next_rate(30.0, Action::Rate(6)), 60.0);
        assert_eq!(Action::from_name("7"), Some(Action::Rate(7)));
        assert_eq!(Action::from_name("0"), None);
        assert_eq!(Action::from_name("esc"), Some(Action::Quit));
    }
}
