//! Scheduler simulation: tetcast's controller (the fitting rule, and the
//! expected-error rule with anytime frames) against the baselines, VTK's
//! image sample distance rule and fixed configurations
//! (`tetcast_scheduler::baseline`), on identical simulated load traces
//! (`tetcast_scheduler::sim`), for two cost surfaces. Prints a table per
//! surface; then times the controller's per-frame work with criterion.
//!
//! Run: `cargo bench -p tetcast-benches --bench scheduler_sim`
//! (`-- --table-only` skips the timing).

use criterion::Criterion;
use std::hint::black_box;
use tetcast_scheduler::sim::{Motion, Scenario, Trace};
use tetcast_scheduler::{
    Config, ControllerParams, FixedConfig, FrameController, Outcome, Rule, SchedError, Scheduler,
    Summary, Ticks, VtkRule,
};

const FRAMES: u64 = 3000;

fn traces() -> Vec<(&'static str, Trace)> {
    vec![
        ("steady", Trace::steady(FRAMES)),
        ("step", Trace::step(FRAMES, FRAMES / 2, 2.0)),
        ("noisy", Trace::noisy(FRAMES, 0.2, 7)),
        ("orbit", Trace::noisy(FRAMES, 0.1, 11).with_view(0.3, 400)),
        (
            "still",
            Trace::noisy(FRAMES, 0.05, 13).with_motion(Motion::Cycle {
                moving: 120,
                still: 60,
            }),
        ),
    ]
}

fn ours(sc: &Scenario, rule: Rule) -> Scheduler {
    let mut p = ControllerParams::new(sc.budget);
    p.rule = rule;
    match Scheduler::new(sc.set.clone(), sc.errors.clone(), p) {
        Ok(s) => s,
        Err(e) => panic!("scheduler: {e}"),
    }
}

/// The summary of a simulated run (a run of a controller that begins
/// every frame it ends cannot fail).
fn summary(run: Result<Summary, SchedError>) -> Summary {
    match run {
        Ok(s) => s,
        Err(e) => panic!("run: {e}"),
    }
}

fn ms(t: Ticks) -> f64 {
    t.as_millis_f64()
}

fn row(trace: &str, name: &str, s: &Summary) {
    let exact = match s.mean_time_to_exact {
        Some(t) => format!("{:6.0}", ms(t)),
        None => format!("{:>6}", "-"),
    };
    println!(
        "{trace:<7} {name:<22} {:>6.2}% {:>5} {:>5} {:>6.3} {:>6.3} {:>6.1} {:>6.1} {:>6.1} {:>6} {exact}",
        100.0 * s.miss_rate,
        s.longest_miss_run,
        s.cuts,
        s.mean_error,
        s.worst_error,
        ms(s.p50),
        ms(s.p95),
        ms(s.p99),
        s.switches,
    );
}

/// The least-error fixed configuration that keeps misses at or under 1 %
/// on `trace`, found by running every configuration on it: an oracle no
/// real system has, the strongest fixed baseline.
fn hindsight(sc: &Scenario, trace: &Trace) -> usize {
    let mut best: Option<(usize, f64)> = None;
    for i in 0..sc.set.len() {
        let mut fixed = FixedConfig::at_index(&sc.set, &sc.errors, sc.budget, i);
        let s = summary(sc.run(&mut fixed, trace, |_| {}));
        if s.miss_rate <= 0.01 && best.is_none_or(|(_, e)| s.mean_error < e) {
            best = Some((i, s.mean_error));
        }
    }
    best.map_or(0, |(i, _)| i)
}

fn label(sc: &Scenario, prefix: &str, i: usize) -> String {
    let c = sc.set.config(i).unwrap_or(Config::new(0, 0));
    format!("{prefix} L{}p{}", c.level, c.block)
}

fn table(title: &str, sc: &Scenario) {
    let nominal = sc.best_fitting(1.0, 0.8);
    println!();
    println!(
        "== {title}: 512x512, 5 levels (1M..100k cells), blocks 1..9, budget {:.1} ms, {FRAMES} frames per trace",
        ms(sc.budget)
    );
    println!(
        "{:<7} {:<22} {:>7} {:>5} {:>5} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6}",
        "trace",
        "controller",
        "miss",
        "run",
        "cuts",
        "err",
        "worst",
        "p50",
        "p95",
        "p99",
        "switch",
        "exact"
    );
    for (name, trace) in traces() {
        let mut controllers: Vec<(String, Box<dyn FrameController>)> = vec![
            ("tetcast".into(), Box::new(ours(sc, Rule::Fit))),
            (
                "tetcast+anytime".into(),
                Box::new(ours(sc, Rule::ExpectedError)),
            ),
        ];
        match VtkRule::new(&sc.set, &sc.errors, sc.budget, 0) {
            Ok(v) => controllers.push(("vtk rule (level 0)".into(), Box::new(v))),
            Err(e) => eprintln!("vtk rule: {e}"),
        }
        controllers.push((
            label(sc, "fixed-80%", nominal),
            Box::new(FixedConfig::at_index(
                &sc.set, &sc.errors, sc.budget, nominal,
            )),
        ));
        let best = hindsight(sc, &trace);
        controllers.push((
            label(sc, "fixed-best", best),
            Box::new(FixedConfig::at_index(&sc.set, &sc.errors, sc.budget, best)),
        ));
        for (cname, ctl) in controllers.iter_mut() {
            let s = summary(sc.run(ctl.as_mut(), &trace, |_| {}));
            row(name, cname, &s);
        }
    }
}

fn timing(sc: &Scenario) {
    let mut c = Criterion::default().configure_from_args();
    for (name, rule) in [
        (
            "scheduler/frame (decide + learn), 45 configs, fitting rule",
            Rule::Fit,
        ),
        (
            "scheduler/frame (decide + learn), 45 configs, expected-error rule",
            Rule::ExpectedError,
        ),
    ] {
        let mut s = ours(sc, rule);
        // Warm the model up on a steady run.
        summary(sc.run(&mut s, &Trace::steady(200), |_| {}));
        let mut now = Ticks::from_secs_f64(100.0);
        c.bench_function(name, |b| {
            b.iter(|| {
                let d = s.begin_frame(now, true);
                now += Ticks::from_millis(30);
                let r = s.end_frame(now, Outcome::complete(d.rays()));
                now += Ticks::from_millis(3);
                black_box(r.is_ok())
            })
        });
    }
    c.final_summary();
}

fn main() {
    let (sc, linear) = match (Scenario::paper_like(), Scenario::rays_linear()) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => panic!("scenario: {e}"),
    };
    println!("miss: frames over budget; run: longest run of misses; cuts: anytime/refinement frames cut at the deadline;");
    println!("err: mean expected error of the image on screen (default error model), worst: its maximum; p50..p99: frame time (ms);");
    println!(
        "switch: configuration changes; exact: mean time from camera stop to exact image (ms)."
    );
    println!("tetcast: fitting rule (least error predicted to fit with the adaptive margin); tetcast+anytime: frames cut at the deadline,");
    println!("         expected-error rule (least error expected over the noise, cut frames counted as the coarser image they make).");
    println!("vtk rule: distance *= sqrt(t_last/t_budget), clamped to [1,10], p = round, level 0 (no LOD).");
    println!("fixed-80%: least-error config fitting 80% of the budget at load 1; fixed-best: least-error config with <= 1% misses on the trace (hindsight oracle).");
    println!("traces: steady = load 1; step = load 2 from mid-run; noisy = +-20% per-frame noise;");
    println!("        orbit = +-10% noise and per-ray cost swinging +-30% over 400 frames; still = +-5% noise, camera still 60 of every 180 frames.");
    table("paper-like (time ~ 1/p as in Table 4)", &sc);
    table("rays-linear (time ~ rays)", &linear);
    if std::env::args().any(|a| a == "--table-only") {
        return;
    }
    timing(&sc);
}
