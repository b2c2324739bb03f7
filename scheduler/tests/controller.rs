//! Deterministic controller tests: mock clock, simulated costs (the `sim`
//! harness), fixed seeds.

use tetcast_scheduler::sim::{Load, Motion, Scenario, Trace};
use tetcast_scheduler::{
    Clock, Config, ConfigSet, ControllerParams, Decision, ErrorModel, ErrorTable, FixedConfig,
    FrameKind, FrameRecord, LevelInfo, MockClock, Outcome, Rule, SchedError, Scheduler, Summary,
    Ticks, VtkRule,
};

fn scheduler(sc: &Scenario, params: ControllerParams) -> Scheduler {
    Scheduler::new(sc.set.clone(), sc.errors.clone(), params).unwrap()
}

fn run(sc: &Scenario, s: &mut Scheduler, trace: &Trace) -> Vec<FrameRecord> {
    let mut recs = Vec::new();
    sc.run(s, trace, |r| recs.push(*r)).unwrap();
    recs
}

fn utilisation(sc: &Scenario, r: &FrameRecord, load: f64) -> f64 {
    let i = sc.set.index_of(r.config.level, r.config.block).unwrap();
    sc.true_secs(i, load) / sc.budget.as_secs_f64()
}

#[test]
fn cold_start_converges_to_the_budget_within_a_few_frames() {
    for sc in [
        Scenario::paper_like().unwrap(),
        Scenario::rays_linear().unwrap(),
    ] {
        let mut s = scheduler(&sc, ControllerParams::new(sc.budget));
        let recs = run(&sc, &mut s, &Trace::steady(300));
        assert!(recs.iter().all(FrameRecord::hit), "a cold start missed");
        // From the coarsest configuration to one that uses most of the
        // budget in at most 8 frames, without a miss.
        assert_eq!(recs[0].config, Config::new(4, 9));
        let settled = recs
            .iter()
            .position(|r| utilisation(&sc, r, 1.0) >= 0.65)
            .unwrap();
        assert!(settled <= 8, "settled at frame {settled}");
        for r in &recs[settled..] {
            assert!(utilisation(&sc, r, 1.0) >= 0.65, "{r:?}");
        }
    }
}

#[test]
fn a_step_to_twice_the_load_is_absorbed_and_misses_stay_bounded() {
    let sc = Scenario::paper_like().unwrap();
    let at = 600;
    let trace = Trace::step(1800, at, 2.0).with_noise(0.05, 3);
    let mut s = scheduler(&sc, ControllerParams::new(sc.budget));
    let recs = run(&sc, &mut s, &trace);
    let misses = |from: usize, to: usize| recs[from..to].iter().filter(|r| r.missed()).count();
    // Before the step: within the 1 % target (the margin lets a frame at
    // 95 % of the budget miss on a noisy draw now and then).
    assert!(misses(0, at as usize) <= at as usize / 100);
    // The step itself costs at most a few frames...
    let absorbed = at as usize + 15;
    assert!(
        misses(at as usize, absorbed) <= 3,
        "{} misses",
        misses(at as usize, absorbed)
    );
    // ...after which frames fit the slower machine and still use it.
    assert!(misses(absorbed, recs.len()) <= (recs.len() - absorbed) / 100);
    for r in recs[absorbed..].iter().filter(|r| !r.probe) {
        let u = utilisation(&sc, r, 2.0);
        assert!(
            (0.5..=1.0).contains(&u),
            "frame {} at {u:.2} of budget",
            r.frame
        );
    }
    let summary = Summary::from_records(&recs);
    assert!(summary.miss_rate <= 0.01, "{summary:?}");
    assert!(summary.longest_miss_run <= 3);
    // The shared load factor learnt the step: unmeasured configurations
    // moved with it.
    assert!(
        (s.cost().load() - 2.0).abs() < 0.5,
        "load {}",
        s.cost().load()
    );
}

#[test]
fn no_flicker_under_ten_percent_noise() {
    for sc in [
        Scenario::paper_like().unwrap(),
        Scenario::rays_linear().unwrap(),
    ] {
        for seed in 1..=3 {
            let mut s = scheduler(&sc, ControllerParams::new(sc.budget));
            let recs = run(&sc, &mut s, &Trace::noisy(2000, 0.1, seed));
            let late = Summary::from_records(&recs[300..]);
            assert!(
                late.switches <= 2,
                "seed {seed}: {} switches",
                late.switches
            );
            assert!(late.miss_rate <= 0.01, "seed {seed}: {late:?}");
        }
    }
}

#[test]
fn margin_holds_misses_near_the_target_on_heavy_noise() {
    let sc = Scenario::rays_linear().unwrap();
    let mut s = scheduler(&sc, ControllerParams::new(sc.budget));
    let recs = run(&sc, &mut s, &Trace::noisy(4000, 0.3, 5));
    let summary = Summary::from_records(&recs);
    assert!(summary.miss_rate <= 0.02, "{summary:?}");
    assert!(s.margin() > 1.1, "margin {}", s.margin());
}

#[test]
fn refinement_reaches_exact_on_a_still_camera_and_drops_back_at_once() {
    let sc = Scenario::paper_like().unwrap();
    let trace = Trace::noisy(600, 0.05, 9).with_motion(Motion::Cycle {
        moving: 100,
        still: 100,
    });
    let mut s = scheduler(&sc, ControllerParams::new(sc.budget));
    let recs = run(&sc, &mut s, &trace);
    for cycle in 0..3usize {
        let stop = cycle * 200 + 100;
        let before = recs[stop - 1];
        // Refinement steps, never over budget, until the exact image...
        let exact = recs[stop..stop + 100]
            .iter()
            .position(|r| r.time_to_exact.is_some())
            .unwrap_or_else(|| panic!("cycle {cycle}: exact never reached"));
        let t = recs[stop + exact].time_to_exact.unwrap();
        assert!(t <= Ticks::from_millis(700), "cycle {cycle}: {t:?}");
        assert!(recs[stop + exact].config.is_exact());
        assert_eq!(recs[stop + exact].error, 0.0);
        for r in &recs[stop..stop + exact] {
            assert_eq!(r.kind, FrameKind::Refine);
            assert!(r.hit(), "{r:?}");
        }
        // ...then nothing to do.
        assert!(recs[stop + exact + 1..stop + 100]
            .iter()
            .all(|r| r.kind == FrameKind::Idle));
        // Moving again: back at once to the configuration it had.
        if stop + 100 < recs.len() {
            let again = recs[stop + 100];
            assert_eq!(again.kind, FrameKind::Render);
            assert_eq!(again.config, before.config, "cycle {cycle}");
        }
    }
    assert!(s.last_time_to_exact().is_some());
}

#[test]
fn anytime_frames_cut_instead_of_missing_and_teach_the_model() {
    let sc = Scenario::paper_like().unwrap();
    let mut p = ControllerParams::new(sc.budget);
    // The deadline as the last line of defence only: choose as without it.
    p.rule = Rule::FitWithDeadline;
    let mut s = scheduler(&sc, p);
    // Three times slower from frame 300: the prediction is badly wrong once.
    let recs = run(&sc, &mut s, &Trace::step(600, 300, 3.0));
    assert!(recs.iter().all(FrameRecord::hit), "an anytime frame missed");
    let cut = recs.iter().find(|r| r.cut).unwrap();
    assert!(cut.frame >= 300);
    assert_eq!(cut.actual, sc.budget);
    let planned = cut.config.rays(sc.set.width(), sc.set.height());
    assert!(cut.rays < planned);
    assert!(
        cut.error
            > sc.errors
                .error(sc.set.index_of(cut.config.level, cut.config.block).unwrap())
                .unwrap()
    );
    // It learnt from the cut: the next frames are not cut again and again.
    let cuts = recs.iter().filter(|r| r.cut).count();
    assert!(cuts <= 3, "{cuts} cuts");
    assert!(s.cost().load() > 2.0);
    // Every frame told the host its deadline.
    let d = s.begin_frame(Ticks::from_secs_f64(100.0), true);
    assert_eq!(d.deadline(), Some(sc.budget));
}

/// The hindsight oracle among fixed configurations: the least mean error
/// with at most `max_miss_rate` misses on `trace`, found by running them all.
fn best_fixed(sc: &Scenario, trace: &Trace, max_miss_rate: f64) -> Summary {
    let mut best: Option<Summary> = None;
    for i in 0..sc.set.len() {
        let mut fixed = FixedConfig::at_index(&sc.set, &sc.errors, sc.budget, i);
        let s = sc.run(&mut fixed, trace, |_| {}).unwrap();
        if s.miss_rate <= max_miss_rate && best.as_ref().is_none_or(|b| s.mean_error < b.mean_error)
        {
            best = Some(s);
        }
    }
    best.unwrap()
}

#[test]
fn expected_error_anytime_beats_the_vtk_rule_and_every_fixed_configuration() {
    // The comparison: on the same traces, fewer (or as few) misses
    // and less error than VTK's rule and than the best fixed configuration
    // that keeps misses within 1 % (chosen in hindsight, per trace).
    // One exception, asserted as such: with time linear in rays and no
    // noise at all, the hindsight-best fixed configuration sits at 98 % of
    // the budget and the controller's warm-up and probes leave it within
    // 1 % of that error, not below it.
    for (sc, linear) in [
        (Scenario::paper_like().unwrap(), false),
        (Scenario::rays_linear().unwrap(), true),
    ] {
        for trace in [
            Trace::steady(3000),
            Trace::step(3000, 1500, 2.0),
            Trace::noisy(3000, 0.2, 7),
        ] {
            let mut p = ControllerParams::new(sc.budget);
            p.rule = Rule::ExpectedError;
            let ours = sc.run(&mut scheduler(&sc, p), &trace, |_| {}).unwrap();
            let mut vtk = VtkRule::new(&sc.set, &sc.errors, sc.budget, 0).unwrap();
            let vtk = sc.run(&mut vtk, &trace, |_| {}).unwrap();
            let fixed = best_fixed(&sc, &trace, 0.01);
            assert_eq!(ours.misses, 0, "{trace:?}");
            assert!(ours.misses < vtk.misses, "{trace:?}");
            assert!(ours.mean_error < vtk.mean_error, "{trace:?}");
            assert!(ours.misses <= fixed.misses, "{trace:?}");
            if linear && trace.load == Load::Steady && trace.noise == 0.0 {
                assert!(ours.mean_error < fixed.mean_error * 1.01, "{trace:?}");
                continue;
            }
            assert!(
                ours.mean_error < fixed.mean_error,
                "{trace:?}: {} vs {}",
                ours.mean_error,
                fixed.mean_error
            );
        }
    }
}

#[test]
fn expected_error_selection_does_not_flicker_under_noise() {
    for sc in [
        Scenario::paper_like().unwrap(),
        Scenario::rays_linear().unwrap(),
    ] {
        for seed in 1..=3 {
            let mut p = ControllerParams::new(sc.budget);
            p.rule = Rule::ExpectedError;
            let recs = run(&sc, &mut scheduler(&sc, p), &Trace::noisy(2000, 0.1, seed));
            // Flicker is a configuration that holds for a few frames only:
            // after the warm-up, every run but the last lasts 20 frames
            // (two thirds of a second) or more; probes, single exploratory
            // frames, aside.
            let mut runs: Vec<(Config, usize)> = Vec::new();
            for r in recs[300..].iter().filter(|r| !r.probe) {
                match runs.last_mut() {
                    Some((c, n)) if c.same_knobs(&r.config) => *n += 1,
                    _ => runs.push((r.config, 1)),
                }
            }
            let short = runs[..runs.len() - 1]
                .iter()
                .filter(|(_, n)| *n < 20)
                .count();
            assert_eq!(short, 0, "seed {seed}: runs {runs:?}");
            // Every frame ends by its deadline, cut or not.
            assert!(recs.iter().all(|r| r.actual <= sc.budget));
        }
    }
}

#[test]
fn expected_error_takes_the_cut_into_account() {
    // One level, blocks 1 and 2 (default errors 0 and 1), budget 20 ms;
    // block 2 costs 10 ms. If block 1 costs 40 ms, a frame of it cut at
    // the deadline traces half its rays and looks like block √2 (error
    // 0.41 < 1): the rule takes block 1 and lets every frame be cut. If
    // block 1 costs 100 ms, the cut keeps a fifth of the rays, coarser
    // than block 2: the rule takes block 2, which is never cut.
    let levels = [LevelInfo::new(1000)];
    let set = ConfigSet::grid(64, 64, &levels, &[1, 2]).unwrap();
    let budget = Ticks::from_millis(20);
    let pick = |block1_ms: u64| {
        let mut p = ControllerParams::new(budget);
        p.rule = Rule::ExpectedError;
        let mut s = Scheduler::new(set.clone(), ErrorModel::default_for(&set), p).unwrap();
        let clock = MockClock::new();
        let mut last = None;
        for _ in 0..40 {
            let d = s.begin(&clock, true);
            let Decision::Render(f) = d else {
                panic!("{d:?}")
            };
            let full = Ticks::from_millis(if f.config.block == 1 { block1_ms } else { 10 });
            let (spent, outcome) = if full > budget {
                let share = budget.as_secs_f64() / full.as_secs_f64();
                (budget, Outcome::cut((f.rays as f64 * share) as u64))
            } else {
                (full, Outcome::complete(f.rays))
            };
            clock.advance(spent);
            last = Some(s.end(&clock, outcome).unwrap());
            clock.advance(budget - spent);
        }
        last.unwrap()
    };
    let r = pick(40);
    assert_eq!(r.config.block, 1, "{r:?}");
    assert!(r.cut && r.hit());
    assert!((r.error - (2f64.sqrt() - 1.0)).abs() < 0.01, "{r:?}");
    let r = pick(100);
    assert_eq!(r.config.block, 2, "{r:?}");
    assert!(!r.cut && r.hit());
}

#[test]
fn measured_errors_steer_the_choice() {
    // Two levels, one block each, same cost: the table decides.
    let levels = [LevelInfo::new(1000), LevelInfo::new(1000)];
    let set = ConfigSet::new(64, 64, &levels, [Config::new(0, 2), Config::new(1, 2)]).unwrap();
    let table = ErrorTable::parse("0 2 5.0\n1 2 1.0\n").unwrap();
    let errors = ErrorModel::from_table(&set, &table).unwrap();
    let mut s = Scheduler::new(set, errors, ControllerParams::new(Ticks::from_millis(20))).unwrap();
    let clock = MockClock::new();
    let mut last = None;
    for _ in 0..20 {
        let d = s.begin(&clock, true);
        clock.advance(Ticks::from_millis(5));
        last = Some(s.end(&clock, Outcome::complete(d.rays())).unwrap());
        clock.advance(Ticks::from_millis(15));
    }
    assert_eq!(last.unwrap().config, Config::new(1, 2));
}

#[test]
fn api_errors_and_budget_changes() {
    let sc = Scenario::paper_like().unwrap();
    let mut s = scheduler(&sc, ControllerParams::new(sc.budget));
    assert_eq!(
        s.end_frame(Ticks::ZERO, Outcome::default()).err(),
        Some(SchedError::NoFrameInProgress)
    );
    let mut bad = ControllerParams::new(sc.budget);
    bad.target_miss_rate = 0.0;
    assert_eq!(
        Scheduler::new(sc.set.clone(), sc.errors.clone(), bad).err(),
        Some(SchedError::InvalidParameter {
            name: "target_miss_rate"
        })
    );
    assert!(s.set_budget(Ticks::ZERO).is_err());
    // Half the budget: after a while the frames fit the new one.
    let _ = run(&sc, &mut s, &Trace::steady(100));
    s.set_budget(Ticks::from_secs_f64(sc.budget.as_secs_f64() / 2.0))
        .unwrap();
    let clock = MockClock::new();
    let mut last = None;
    for frame in 0..50 {
        let start = clock.now();
        let d = s.begin(&clock, true);
        let (secs, rays, cut) = sc.execute(&d, 1.0, 1.0, 1.0);
        clock.advance(Ticks::from_secs_f64(secs));
        let rec = s.end(&clock, Outcome { rays, cut }).unwrap();
        assert_eq!(rec.start, start);
        assert_eq!(rec.frame, 100 + frame);
        last = Some(rec);
        clock.advance(Ticks::from_millis(20));
    }
    let last = last.unwrap();
    assert!(last.hit() && last.budget == s.budget(), "{last:?}");
    assert!(matches!(
        s.begin_frame(clock.now(), true),
        Decision::Render(_)
    ));
}

#[test]
fn skipping_refinement_steps_brings_the_exact_image_sooner() {
    // `refine_skip = 1` visits every step (each finer block on the level
    // on screen, then each finer level); the default skips those a finer
    // level's step would soon replace at most twice their cost. Skipping
    // only removes steps, so on the same still periods the exact image is
    // never later, and here it is sooner.
    let sc = Scenario::paper_like().unwrap();
    let trace = Trace::noisy(800, 0.05, 4).with_motion(Motion::Cycle {
        moving: 100,
        still: 100,
    });
    let time_to_exact = |skip: f64| -> Vec<Ticks> {
        let mut p = ControllerParams::new(sc.budget);
        p.rule = Rule::ExpectedError;
        p.refine_skip = skip;
        let recs = run(&sc, &mut scheduler(&sc, p), &trace);
        assert!(recs.iter().all(FrameRecord::hit), "skip {skip}: a miss");
        recs.iter().filter_map(|r| r.time_to_exact).collect()
    };
    let every = time_to_exact(1.0);
    let skipping = time_to_exact(2.0);
    assert_eq!(every.len(), 4, "{every:?}");
    assert_eq!(skipping.len(), 4, "{skipping:?}");
    for (a, b) in skipping.iter().zip(&every) {
        assert!(a <= b, "{skipping:?} vs {every:?}");
    }
    assert!(
        skipping.iter().zip(&every).any(|(a, b)| a < b),
        "{skipping:?} vs {every:?}"
    );
}

#[test]
fn baselines_hand_back_the_record_of_each_frame() {
    use tetcast_scheduler::FrameController;
    let sc = Scenario::paper_like().unwrap();
    let mut fixed = FixedConfig::new(&sc.set, &sc.errors, sc.budget, 2, 3).unwrap();
    assert_eq!(
        fixed.end_frame(Ticks::ZERO, &Outcome::default()).err(),
        Some(SchedError::NoFrameInProgress)
    );
    let i = sc.set.index_of(2, 3).unwrap();
    let d = fixed.begin_frame(Ticks::from_millis(5), true);
    let rec = fixed
        .end_frame(Ticks::from_millis(45), &Outcome::complete(d.rays()))
        .unwrap();
    assert_eq!((rec.frame, rec.config), (0, Config::new(2, 3)));
    assert_eq!(rec.actual, Ticks::from_millis(40));
    assert!(rec.missed() && rec.budget == sc.budget);
    assert_eq!(rec.error, sc.errors.error(i).unwrap());
    // A cut frame shows the coarser image its traced rays make.
    let d = fixed.begin_frame(Ticks::from_millis(50), true);
    let rec = fixed
        .end_frame(Ticks::from_millis(60), &Outcome::cut(d.rays() / 4))
        .unwrap();
    assert_eq!(rec.frame, 1);
    assert_eq!(
        rec.error,
        sc.errors.cut_error(&sc.set, i, d.rays() / 4, d.rays())
    );
    // VTK's rule: the record of a frame twice the budget, and the distance
    // grows by √2.
    let mut vtk = VtkRule::new(&sc.set, &sc.errors, sc.budget, 0).unwrap();
    let d = vtk.begin_frame(Ticks::ZERO, true);
    let twice = Ticks(2 * sc.budget.0);
    let rec = vtk.end_frame(twice, &Outcome::complete(d.rays())).unwrap();
    assert_eq!((rec.config, rec.actual), (Config::new(0, 1), twice));
    assert!((vtk.distance() - 2f64.sqrt()).abs() < 1e-12);
}

/// The Blunt Fin's pyramid at 1024², as issue 13's replay meets it: five
/// levels (cells as built), blocks 1..=9, 30 Hz; time linear in rays with a
/// small fixed part, a ray's cost growing like cells^(1/3); level 4 at
/// p = 4 takes 26 ms of the 33 ms budget (it fits the 92 % deadline with
/// 15 % to spare), p = 5 18 ms. Errors as the calibrated table has them:
/// the block's part falling like p^1.76 (p = 5: 0.237 %, p = 4: 0.160 %),
/// the level's small.
fn bluntfin_1024() -> Scenario {
    let cells = [187_395u64, 174_376, 121_932, 71_614, 41_116];
    let levels = cells.map(LevelInfo::new);
    let set = ConfigSet::grid(1024, 1024, &levels, &[1, 2, 3, 4, 5, 6, 7, 8, 9]).unwrap();
    let rays_ref = 256 * 256;
    let c4 = cells[4] as f64;
    let surface: Vec<(f64, f64)> = cells
        .iter()
        .map(|&c| {
            let s = c as f64 / c4;
            (0.004 * s, 0.022 * s.cbrt())
        })
        .collect();
    let surface = tetcast_scheduler::sim::CostSurface::new(&surface, rays_ref, 1.0).unwrap();
    let mut table = ErrorTable::new();
    for l in 0..5u8 {
        for p in 1..=9u8 {
            let e = 0.160 * (f64::from(p) / 4.0).powf(1.76) + 0.003 * f64::from(l);
            table.push(l, p, e).unwrap();
        }
    }
    let errors = ErrorModel::from_table(&set, &table).unwrap();
    Scenario::new(set, errors, surface, Ticks::from_nanos(1_000_000_000 / 30)).unwrap()
}

#[test]
fn the_expected_error_rule_takes_the_finer_block_that_fits_at_1024() {
    let sc = bluntfin_1024();
    let mut params = ControllerParams::new(sc.budget);
    params.rule = Rule::ExpectedError;
    params.deadline_fraction = 0.92;
    let mut s = scheduler(&sc, params);
    let recs = run(&sc, &mut s, &Trace::steady(900).with_noise(0.05, 11));
    let late = &recs[300..];
    let mut count = std::collections::BTreeMap::new();
    for r in late {
        *count
            .entry((r.config.level, r.config.block))
            .or_insert(0usize) += 1;
    }
    // It takes p <= 4 (whole, or a finer block cut at the deadline, which
    // the error model rates better still), never settling at p = 5 that
    // the real replay showed: there p = 4 did not fit, here it does.
    let fine = late.iter().filter(|r| r.config.block <= 4).count();
    assert!(
        fine * 10 >= late.len() * 8,
        "p <= 4 in {fine} of {}: {count:?}",
        late.len()
    );
    assert!(late.iter().all(FrameRecord::hit), "{count:?}");
}

#[test]
fn the_first_deadline_leaves_room_for_the_measured_overrun() {
    let sc = bluntfin_1024();
    let deadline_with = |seed: Ticks| {
        let mut params = ControllerParams::new(sc.budget);
        params.rule = Rule::ExpectedError;
        params.deadline_fraction = 0.92;
        params.initial_overrun = seed;
        let mut s = scheduler(&sc, params);
        s.begin_frame(Ticks::ZERO, true).deadline()
    };
    let b = sc.budget.as_secs_f64();
    let plain = deadline_with(Ticks::ZERO).unwrap().as_secs_f64();
    assert!((plain - 0.92 * b).abs() < 1e-6, "{plain}");
    // A 3 ms finishing tail measured before the loop: the first deadline
    // is that much earlier, before any cut frame has been seen.
    let seeded = deadline_with(Ticks::from_millis(3)).unwrap().as_secs_f64();
    assert!((plain - seeded - 0.003).abs() < 1e-6, "{plain} {seeded}");
    // An overrun of the whole budget is refused.
    let mut params = ControllerParams::new(sc.budget);
    params.initial_overrun = sc.budget;
    assert!(Scheduler::new(sc.set.clone(), sc.errors.clone(), params).is_err());
}
