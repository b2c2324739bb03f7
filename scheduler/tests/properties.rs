//! Property tests over random cost surfaces.
//!
//! The selection property, stated precisely: on every frame that is not a
//! probe, let m be the margin and P(i) the prediction (seconds) of
//! configuration i that the decision used. If the chosen configuration c
//! has P(c)·m > budget, then P(c) = min_i P(i): the controller exceeds the
//! budget by prediction only when nothing is predicted cheaper. With
//! probing off, this holds on every frame.

use proptest::prelude::*;
use tetcast_scheduler::sim::{CostSurface, Scenario, SplitMix64, Trace};
use tetcast_scheduler::{
    ConfigSet, ControllerParams, Decision, ErrorModel, FrameRecord, History, LevelInfo, Outcome,
    Rule, Scheduler, Summary, Ticks,
};

fn random_scenario(seed: u64, budget_ms: f64, beta: f64) -> Scenario {
    let mut rng = SplitMix64::new(seed);
    let n = 2 + (rng.next_u64() % 4) as usize;
    let mut cells = 1_000_000u64;
    let mut levels = Vec::new();
    let mut costs = Vec::new();
    for _ in 0..n {
        levels.push(LevelInfo::new(cells));
        let fixed = rng.uniform(0.0, 0.02) * (cells as f64 / 1e6);
        let rays = rng.uniform(0.02, 0.3) * (cells as f64 / 1e6).cbrt();
        costs.push((fixed, rays));
        cells = (cells as f64 * rng.uniform(0.2, 0.9)) as u64 + 1;
    }
    let blocks: Vec<u8> = (1..=9).filter(|_| rng.next_f64() < 0.7).collect();
    let blocks = if blocks.is_empty() {
        vec![1, 4]
    } else {
        blocks
    };
    let set = ConfigSet::grid(256, 192, &levels, &blocks).unwrap();
    let surface = CostSurface::new(&costs, 256 * 192, beta).unwrap();
    let errors = ErrorModel::default_for(&set);
    Scenario::new(set, errors, surface, Ticks::from_secs_f64(budget_ms / 1e3)).unwrap()
}

/// Drive `s` through `frames` frames of random load and check the
/// selection property on each non-probe frame; returns how many frames
/// were chosen over budget (so the property had something to check) and
/// how many were probes.
fn check_selection(
    sc: &Scenario,
    s: &mut Scheduler,
    frames: u64,
    seed: u64,
    noise: f64,
) -> (usize, usize) {
    let (mut over, mut probes) = (0, 0);
    let mut rng = SplitMix64::new(seed ^ 0xABCD);
    let mut now = Ticks::ZERO;
    let budget = sc.budget.as_secs_f64();
    for f in 0..frames {
        let load = if f > frames / 2 {
            rng.uniform(1.0, 3.0)
        } else {
            1.0
        };
        let d = s.begin_frame(now, true);
        let m = s.margin();
        if let Decision::Render(r) = d {
            probes += usize::from(r.probe);
            if !r.probe {
                if let Some(p) = s.predictions().get(r.index) {
                    if p * m > budget {
                        over += 1;
                        let min = (0..sc.set.len())
                            .filter_map(|i| s.predictions().get(i))
                            .fold(f64::INFINITY, f64::min);
                        assert_eq!(p, min, "frame {f}: over budget while cheaper exists");
                    }
                }
            }
        }
        let k = 1.0 + noise * (2.0 * rng.next_f64() - 1.0);
        let (secs, rays, cut) = sc.execute(&d, load, 1.0, k);
        let end = now + Ticks::from_secs_f64(secs);
        s.end_frame(end, Outcome { rays, cut }).unwrap();
        now = end + sc.budget;
    }
    (over, probes)
}

#[test]
fn the_property_is_exercised_when_nothing_fits() {
    // A budget below the cheapest frame once the load triples.
    let sc = random_scenario(7, 4.0, 0.7);
    let mut s = Scheduler::new(
        sc.set.clone(),
        sc.errors.clone(),
        ControllerParams::new(sc.budget),
    )
    .unwrap();
    assert!(check_selection(&sc, &mut s, 400, 7, 0.1).0 > 0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn never_over_budget_while_a_cheaper_configuration_exists(
        seed in any::<u64>(),
        budget_ms in 5.0f64..80.0,
        beta in 0.4f64..1.0,
        noise in 0.0f64..0.3,
        anytime in any::<bool>(),
    ) {
        let sc = random_scenario(seed, budget_ms, beta);
        let mut p = ControllerParams::new(sc.budget);
        // The property is that of the fitting rule; the expected-error rule
        // chooses frames over budget on purpose (they are cut) and has its
        // own property below.
        p.rule = if anytime { Rule::FitWithDeadline } else { Rule::Fit };
        let mut s = Scheduler::new(sc.set.clone(), sc.errors.clone(), p).unwrap();
        check_selection(&sc, &mut s, 400, seed, noise);
    }

    #[test]
    fn expected_error_rule_misses_no_more_than_the_fitting_rule(
        seed in any::<u64>(),
        budget_ms in 20.0f64..80.0,
        beta in 0.5f64..1.0,
        noise in 0.0f64..0.3,
    ) {
        // The expected-error rule chooses frames over budget on purpose
        // and relies on the cut; what it must not do is miss more than the
        // rule that chooses frames to fit. (Its error is compared with the
        // fitting rule's in the named scenarios of the controller tests and
        // the simulation bench; on random surfaces it is not always lower:
        // the cut model assumes rays proportional to time within a frame.)
        let sc = random_scenario(seed, budget_ms, beta);
        // Steady load with noise. (Under a step to 2.5x the load on a
        // surface whose fixed costs dominate, floor-cut frames can inflate
        // the shared load so far that the cheapest configuration is never
        // tried again and every frame misses: a known weakness, see
        // ARCHITECTURE.md, "Scheduler".)
        let trace = Trace::noisy(400, noise, seed);
        let mut p = ControllerParams::new(sc.budget);
        p.rule = Rule::ExpectedError;
        let mut fitting = p;
        fitting.rule = Rule::FitWithDeadline;
        let ours = sc.run(
            &mut Scheduler::new(sc.set.clone(), sc.errors.clone(), p).unwrap(),
            &trace,
            |_| {},
        ).unwrap();
        let fit = sc.run(
            &mut Scheduler::new(sc.set.clone(), sc.errors.clone(), fitting).unwrap(),
            &trace,
            |_| {},
        ).unwrap();
        // Where the load makes every frame miss, neither rule is defined.
        // (Time falls at least like the square root of the rays here, β ≥
        // 1/2: the floor assumption, `cut_floor_time`. Below that the floor
        // costs more than assumed, cut frames inflate the shared load, and
        // the rule can sit on a configuration whose floor overruns. Budgets
        // from 20 ms: below, the random fixed costs dominate whole frames.)
        prop_assume!(fit.miss_rate <= 0.02);
        // Choosing frames that will be cut costs no misses over the rule
        // that chooses frames to fit, bar a few: a cut frame's floor (its
        // first sixteenth of rays) can cost more than assumed (time falling
        // slower than the square root of the rays, or a fixed cost not yet
        // separated), which the controller learns from the frame that
        // overran.
        prop_assert!(
            ours.misses <= fit.misses + trace.frames / 100 + 3,
            "{} vs {} misses", ours.misses, fit.misses
        );
    }

    #[test]
    fn with_probing_off_the_property_holds_on_every_frame(
        seed in any::<u64>(),
        budget_ms in 5.0f64..80.0,
        noise in 0.0f64..0.3,
    ) {
        let sc = random_scenario(seed, budget_ms, 0.7);
        let mut p = ControllerParams::new(sc.budget);
        p.probe_share = 0.0;
        let mut s = Scheduler::new(sc.set.clone(), sc.errors.clone(), p).unwrap();
        let (_, probes) = check_selection(&sc, &mut s, 300, seed, noise);
        prop_assert_eq!(probes, 0);
    }

    #[test]
    fn predictions_stay_positive_and_finite(
        seed in any::<u64>(),
        budget_ms in 5.0f64..80.0,
        noise in 0.0f64..0.5,
    ) {
        let sc = random_scenario(seed, budget_ms, 0.8);
        let p = ControllerParams::new(sc.budget);
        let mut s = Scheduler::new(sc.set.clone(), sc.errors.clone(), p).unwrap();
        sc.run(&mut s, &Trace::noisy(200, noise, seed), |_| {}).unwrap();
        for i in 0..sc.set.len() {
            let t = s.predict(i).unwrap();
            prop_assert!(t.is_finite() && t > 0.0);
        }
    }

    #[test]
    fn history_summary_matches_the_tail_of_all_records(seed in any::<u64>(), noise in 0.0f64..0.4) {
        let sc = random_scenario(seed, 30.0, 0.8);
        let mut s = Scheduler::new(sc.set.clone(), sc.errors.clone(), ControllerParams::new(sc.budget)).unwrap();
        let mut all: Vec<FrameRecord> = Vec::new();
        let mut hist: History<64> = History::new();
        sc.run(&mut s, &Trace::noisy(300, noise, seed), |r| {
            all.push(*r);
            hist.push(*r);
        })
        .unwrap();
        prop_assert_eq!(hist.summary(), Summary::from_records(&all[all.len() - 64..]));
    }
}

#[test]
fn identical_traces_for_every_controller() {
    // The trace's randomness does not depend on the controller: a fixed
    // configuration sees the same frame times whichever controller ran
    // before it, and two runs of the scheduler are bit-identical.
    let sc = Scenario::paper_like().unwrap();
    let trace = Trace::noisy(500, 0.2, 42).with_view(0.3, 100);
    let mk = || {
        Scheduler::new(
            sc.set.clone(),
            sc.errors.clone(),
            ControllerParams::new(sc.budget),
        )
        .unwrap()
    };
    let mut a = Vec::new();
    let mut b = Vec::new();
    sc.run(&mut mk(), &trace, |r| a.push(*r)).unwrap();
    sc.run(&mut mk(), &trace, |r| b.push(*r)).unwrap();
    assert_eq!(a, b);
    let mut f1 = Vec::new();
    let mut f2 = Vec::new();
    let fixed = tetcast_scheduler::FixedConfig::new(&sc.set, &sc.errors, sc.budget, 2, 3).unwrap();
    sc.run(&mut fixed.clone(), &trace, |r| f1.push(r.actual))
        .unwrap();
    let mut vtk = tetcast_scheduler::VtkRule::new(&sc.set, &sc.errors, sc.budget, 0).unwrap();
    sc.run(&mut vtk, &trace, |_| {}).unwrap();
    sc.run(&mut fixed.clone(), &trace, |r| f2.push(r.actual))
        .unwrap();
    assert_eq!(f1, f2);
}
