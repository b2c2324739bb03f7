//! Scripted input for `tetcast view --script`: synthetic pointer, wheel and
//! key events by frame number, so the viewer can be driven without a person
//! (tests, demonstrations, recordings).
//!
//! A script is text, one event per line, `FRAME ACTION ARGS...`; `#` starts
//! a comment. Frames count from 0. Pointer coordinates are fractions of the
//! window's width and height, so one script serves every `--size`.
//!
//! ```text
//! 0  move 0.3 0.5              # pointer to (0.3 w, 0.5 h)
//! 2  drag 0.3 0.5 0.6 0.4 10   # press at (0.3, 0.5), move over 10 frames, release
//! 20 wheel 1                   # one notch closer
//! 25 key t                     # next transfer function
//! 60 quit
//! ```
//!
//! Actions: `move X Y`, `down`, `up` (the left button), `drag X0 Y0 X1 Y1 N`,
//! `wheel NOTCHES`, `key NAME` (one of `f`, `t`, `r`, `o`, `plus`, `minus`,
//! `1`..`9`, `q`, `esc`), `quit`. Events are expanded into per-frame input
//! up front, so playing a script allocates nothing.

use super::{Action, FrameInput};
use anyhow::{bail, Context};

/// The built-in script: a drag of a third of the window, a wheel notch, a
/// transfer-function change, then forty still frames for the scheduler to
/// refine to the exact image.
pub const BUILTIN: &str = "\
# tetcast view --script builtin
0  move 0.30 0.50
2  drag 0.30 0.50 0.62 0.42 10
16 wheel 1
18 key t
60 quit
";

/// One event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// The pointer moves to this fraction of the window.
    Move(f64, f64),
    /// The left button goes down.
    Down,
    /// The left button goes up.
    Up,
    /// Wheel notches (positive: closer).
    Wheel(f64),
    /// A key press.
    Key(Action),
    /// End the session.
    Quit,
}

/// A parsed script: events sorted by frame (stable, so events of one frame
/// keep their order).
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    events: Vec<(u64, Event)>,
}

/// Longest drag, in frames.
const MAX_DRAG_FRAMES: u64 = 100_000;

impl Script {
    /// Parse script text; `name` (the file, or `builtin`) is named in errors.
    pub fn parse(text: &str, name: &str) -> anyhow::Result<Script> {
        let mut events = Vec::new();
        for (ln, line) in text.lines().enumerate() {
            let at = || format!("{name}:{}", ln + 1);
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let words: Vec<&str> = line.split_whitespace().collect();
            let frame: u64 = words[0]
                .parse()
                .with_context(|| format!("{}: {:?} is not a frame number", at(), words[0]))?;
            let args = &words[2.min(words.len())..];
            let Some(&action) = words.get(1) else {
                bail!("{}: a frame number without an action", at());
            };
            let nums = |n: usize| -> anyhow::Result<Vec<f64>> {
                if args.len() != n {
                    bail!("{}: {action} takes {n} numbers, got {}", at(), args.len());
                }
                args.iter()
                    .map(|a| match a.parse::<f64>() {
                        Ok(v) if v.is_finite() => Ok(v),
                        _ => bail!("{}: {a:?} is not a number", at()),
                    })
                    .collect()
            };
            let frac = |v: f64| -> anyhow::Result<f64> {
                if !(0.0..=1.0).contains(&v) {
                    bail!(
                        "{}: pointer coordinate {v} is not a fraction of the window in [0, 1]",
                        at()
                    );
                }
                Ok(v)
            };
            match action {
                "move" => {
                    let v = nums(2)?;
                    events.push((frame, Event::Move(frac(v[0])?, frac(v[1])?)));
                }
                "down" | "up" | "quit" => {
                    nums(0)?;
                    let e = match action {
                        "down" => Event::Down,
                        "up" => Event::Up,
                        _ => Event::Quit,
                    };
                    events.push((frame, e));
                }
                "wheel" => events.push((frame, Event::Wheel(nums(1)?[0]))),
                "drag" => {
                    let v = nums(5)?;
                    let (x0, y0, x1, y1) = (frac(v[0])?, frac(v[1])?, frac(v[2])?, frac(v[3])?);
                    if !(v[4] >= 1.0 && v[4] <= MAX_DRAG_FRAMES as f64 && v[4].fract() == 0.0) {
                        bail!(
                            "{}: the drag's frame count {} must be a whole number in 1..={MAX_DRAG_FRAMES}",
                            at(),
                            v[4]
                        );
                    }
                    let n = v[4] as u64;
                    events.push((frame, Event::Move(x0, y0)));
                    events.push((frame, Event::Down));
                    for k in 1..=n {
                        let s = k as f64 / n as f64;
                        events.push((
                            frame + k,
                            Event::Move(x0 + (x1 - x0) * s, y0 + (y1 - y0) * s),
                        ));
                    }
                    events.push((frame + n, Event::Up));
                }
                "key" => {
                    if args.len() != 1 {
                        bail!("{}: key takes one key name", at());
                    }
                    let Some(a) = Action::from_name(args[0]) else {
                        bail!(
                            "{}: unknown key {:?} (use f, t, r, o, plus, minus, 1..9, q or esc)",
                            at(),
                            args[0]
                        );
                    };
                    events.push((frame, Event::Key(a)));
                }
                other => bail!(
                    "{}: unknown action {other:?} (use move, down, up, drag, wheel, key or quit)",
                    at()
                ),
            }
        }
        events.sort_by_key(|e| e.0);
        Ok(Script { events })
    }

    /// Read a script file, or the built-in one for `builtin`.
    pub fn load(arg: &str) -> anyhow::Result<Script> {
        if arg == "builtin" {
            return Script::parse(BUILTIN, "builtin");
        }
        let text = std::fs::read_to_string(arg).with_context(|| format!("reading script {arg}"))?;
        Script::parse(&text, arg)
    }

    /// The frame the script ends on: its first `quit`, else two seconds
    /// (at `hz`) after its last event, for the view to settle.
    pub fn end(&self, hz: f64) -> u64 {
        if let Some((f, _)) = self.events.iter().find(|e| e.1 == Event::Quit) {
            return *f;
        }
        let last = self.events.last().map_or(0, |e| e.0);
        last + (2.0 * hz).ceil() as u64
    }
}

/// Plays a script frame by frame.
#[derive(Clone, Debug)]
pub struct Player {
    script: Script,
    next: usize,
    pos: (f64, f64),
    down: bool,
}

impl Player {
    /// A player at frame 0, the pointer in the window's centre, the button
    /// up.
    pub fn new(script: Script) -> Player {
        Player {
            script,
            next: 0,
            pos: (0.5, 0.5),
            down: false,
        }
    }

    /// The input of `frame` (frames must be asked for in increasing order)
    /// in a `w x h` window.
    pub fn input(&mut self, frame: u64, w: u32, h: u32) -> FrameInput {
        let mut input = FrameInput::default();
        while let Some(&(f, e)) = self.script.events.get(self.next) {
            if f > frame {
                break;
            }
            self.next += 1;
            match e {
                Event::Move(x, y) => self.pos = (x, y),
                Event::Down => self.down = true,
                Event::Up => self.down = false,
                Event::Wheel(n) => input.wheel += n,
                Event::Key(a) => input.push(a),
                Event::Quit => input.push(Action::Quit),
            }
        }
        input.pos = Some((self.pos.0 * w as f64, self.pos.1 * h as f64));
        input.down = self.down;
        input
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drags_expand_to_per_frame_motion() {
        let s = Script::parse("3 drag 0 0 1 0.5 4\n9 key t # comment\n", "t").unwrap();
        assert_eq!(s.end(30.0), 9 + 60);
        let mut p = Player::new(s);
        let (w, h) = (100, 80);
        let mut seen = Vec::new();
        for f in 0..10 {
            let i = p.input(f, w, h);
            seen.push((i.pos.unwrap(), i.down, i.actions().collect::<Vec<_>>()));
        }
        assert_eq!(seen[0], ((50.0, 40.0), false, vec![]));
        assert_eq!(seen[3], ((0.0, 0.0), true, vec![]));
        assert_eq!(seen[5], ((50.0, 20.0), true, vec![]));
        // The last step of the drag and the release are on one frame.
        assert_eq!(seen[7], ((100.0, 40.0), false, vec![]));
        assert_eq!(seen[9].2, vec![Action::NextTf]);
    }

    #[test]
    fn builtin_parses_and_quits() {
        let s = Script::load("builtin").unwrap();
        assert_eq!(s.end(30.0), 60);
        let mut p = Player::new(s);
        let quit = (0..=60).any(|f| p.input(f, 10, 10).actions().any(|a| a == Action::Quit));
        assert!(quit);
    }

    #[test]
    fn errors_name_the_line() {
        for (text, want) in [
            ("x move 0 0", "t:1: \"x\" is not a frame"),
            ("\n1 move 0 2", "t:2: pointer coordinate 2"),
            ("1 drag 0 0 1 1 0", "frame count 0"),
            ("1 key z", "unknown key \"z\""),
            ("1 jump", "unknown action \"jump\""),
            ("1 wheel", "wheel takes 1 numbers"),
            ("1", "without an action"),
            ("1 wheel nan", "\"nan\" is not a number"),
        ] {
            let e = format!("{:#}", Script::parse(text, "t").unwrap_err());
            assert!(e.contains(want), "{text:?}: {e}");
        }
        let e = format!("{:#}", Script::load("/nonexistent/s.txt").unwrap_err());
        assert!(e.contains("/nonexistent/s.txt"), "{e}");
    }
}
