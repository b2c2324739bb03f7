//! Progress of long work on stderr: the host's [`Progress`] sink.
//!
//! On a terminal it is an indicatif bar (with a steady spinner and the
//! elapsed time, so a long stage still shows life); otherwise plain lines,
//! at most one a second plus a last one, which logs and CI keep readable.
//! A report can be held back for a while (`delay`): work that finishes
//! sooner (a small load) shows nothing at all.
//!
//! Core code reports through [`Progress`] (`tetcast_core::progress`); the
//! level-of-detail build does, and loads and calibrations can take a
//! `&Reporter` the same way.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};
use tetcast_core::progress::Progress;

/// Plain lines are at least this far apart (but the last).
const LINE_EVERY: Duration = Duration::from_secs(1);

/// How reports are shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A progress bar redrawn in place (stderr is a terminal).
    Bar,
    /// Plain lines (stderr is a file or a pipe).
    Lines,
}

impl Style {
    /// The style for this process's stderr.
    pub fn for_stderr() -> Style {
        if std::io::stderr().is_terminal() {
            Style::Bar
        } else {
            Style::Lines
        }
    }
}

/// What a report shows now: the current work and how far it is.
#[derive(Debug)]
struct Work {
    task: String,
    total: u64,
    done: u64,
    note: String,
    started: Instant,
    /// Where it is shown, once it is.
    shown: Option<Shown>,
}

/// A report on screen.
#[derive(Debug)]
enum Shown {
    Bar(ProgressBar),
    /// Lines, with when the last one was written.
    Lines(Instant),
}

/// Shows progress reports on stderr (see the module notes).
#[derive(Debug)]
pub struct Reporter {
    prefix: String,
    style: Style,
    delay: Duration,
    work: Mutex<Option<Work>>,
}

impl Reporter {
    /// A reporter whose lines start with `prefix`, in the style of stderr,
    /// showing work only once it has run for `delay`.
    pub fn new(prefix: impl Into<String>, delay: Duration) -> Reporter {
        Reporter::with_style(prefix, delay, Style::for_stderr())
    }

    /// A reporter in a given style.
    pub fn with_style(prefix: impl Into<String>, delay: Duration, style: Style) -> Reporter {
        Reporter {
            prefix: prefix.into(),
            style,
            delay,
            work: Mutex::new(None),
        }
    }

    fn line(&self, w: &Work) {
        let total = if w.total > 0 {
            format!("/{}", w.total)
        } else {
            String::new()
        };
        let note = if w.note.is_empty() {
            String::new()
        } else {
            format!(" {}", w.note)
        };
        eprintln!(
            "tetcast: {}: {} {}{total}{note} ({:.1} s)",
            self.prefix,
            w.task,
            w.done,
            w.started.elapsed().as_secs_f64()
        );
    }

    /// Show `w` if it is due, and update what is shown.
    fn update(&self, w: &mut Work) {
        if w.shown.is_none() && w.started.elapsed() >= self.delay {
            w.shown = Some(match self.style {
                Style::Bar => {
                    let bar = ProgressBar::new(w.total);
                    bar.set_style(
                        ProgressStyle::with_template(
                            "{spinner} {prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})",
                        )
                        .unwrap_or_else(|_| ProgressStyle::default_bar())
                        .progress_chars("=> "),
                    );
                    bar.set_prefix(format!("{}: {}", self.prefix, w.task));
                    bar.enable_steady_tick(Duration::from_millis(200));
                    Shown::Bar(bar)
                }
                Style::Lines => {
                    self.line(w);
                    Shown::Lines(Instant::now())
                }
            });
            if let Some(Shown::Bar(bar)) = &w.shown {
                bar.set_position(w.done);
                bar.set_message(w.note.clone());
            }
            return;
        }
        match &mut w.shown {
            Some(Shown::Bar(bar)) => {
                bar.set_position(w.done);
                bar.set_message(w.note.clone());
            }
            Some(Shown::Lines(last)) if last.elapsed() >= LINE_EVERY => {
                *last = Instant::now();
                let w: &Work = w;
                self.line(w);
            }
            _ => {}
        }
    }
}

impl Progress for Reporter {
    fn start(&self, task: &str, total: u64) {
        let mut g = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let mut w = Work {
            task: task.to_string(),
            total,
            done: 0,
            note: String::new(),
            started: Instant::now(),
            shown: None,
        };
        self.update(&mut w);
        *g = Some(w);
    }

    fn advance(&self, steps: u64, note: &str) {
        let mut g = self.work.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(w) = g.as_mut() {
            w.done = w.done.saturating_add(steps);
            if !note.is_empty() {
                w.note = note.to_string();
            }
            self.update(w);
        }
    }

    fn finish(&self) {
        let mut g = self.work.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(mut w) = g.take() {
            match w.shown.take() {
                Some(Shown::Bar(bar)) => bar.finish_and_clear(),
                Some(Shown::Lines(_)) => {
                    w.note = "done".into();
                    self.line(&w);
                }
                None => {}
            }
        }
    }
}
