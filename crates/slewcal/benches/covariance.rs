//! Cost of the covariance filter (`cargo bench -p slewcal --features bench --bench covariance`).
//!
//! Everything runs on the default scenario; the components use the `baseball_stitch` profile.
//! Inputs are realistic: P is the covariance right after a fix a quarter into a calibration
//! (the fix nearest 7.5 s), the step is the first step of the next fix interval and the
//! interval transition is that whole interval composed exactly as the filter does (checked
//! against the filter's own prior at the next fix).
//!
//! Criterion benchmarks:
//!
//! | id | what |
//! |---|---|
//! | `covariance_step/structured` | `propagate_structured` with a one-step transition |
//! | `covariance_step/dense` | `propagate_dense` with the precomputed 33×33 Φ (allocates) |
//! | `covariance_step/dense_prealloc` | `Φ P Φᵀ + Q` by nalgebra `gemm` into preallocated buffers, Φᵀ precomputed |
//! | `covariance_step/dense_faer` | `Φ P Φᵀ + Q` by faer `matmul` (`Par::Seq`) into preallocated buffers, on views of the same storage |
//! | `step/transition` | one `kinematics` + `step_transition` (baseball stitch) |
//! | `step/transition_six_position` | the same on the six-position profile |
//! | `step/compose` | one `NavTransition::compose_after` |
//! | `fix/update` | one position-fix `filter::update::update` (Joseph form) |
//! | `fix/propagate_interval` | one `propagate_structured` with a composed fix interval |
//! | `calibration_30s/baseball_stitch`, `calibration_30s/six_position` | a whole `run_calibration` |
//!
//! After criterion, the same run prints a ratio report measured with its own timing loop,
//! because criterion's estimates are not available programmatically: `Instant` around
//! batches of calls, the median of several batches, in rounds where every component and the
//! whole calibrations are measured back to back; each ratio is the median of its per-round
//! values, so it compares numbers taken under the same machine load. It reports, with the
//! absolute times in µs:
//!
//! * **structured speed-up** `dense / structured`, target **≥ 4**, judged against the
//!   *faster* of the two preallocated dense products (nalgebra `gemm`, faer `matmul`), taken
//!   per round; the speed-up against each, and against the allocating one, is printed too;
//! * **overhead** `calibration / parts` with
//!   `parts = n_steps·(transition + compose) + n_fixes·(propagate_interval + update)`,
//!   target **≤ 1.5**: the whole calibration costs what its parts cost, no hidden work.
//!
//! Propagating or composing in place changes the operand, so repeating one call millions of
//! times would drift P (or the composed Φ) far from anything realistic (the vertical channel
//! is unstable). Those benchmarks therefore alternate the transition with its exact inverse
//! `Φ⁻¹ = [[A⁻¹, −A⁻¹B], [0, I]]`, `Q⁻ = −A⁻¹ Q A⁻ᵀ`, which has the same structure and cost
//! and brings the operand back; every timed call is a genuine call on a realistic operand.
//! Repeated updates only shrink the position block, at a value-independent cost.
//!
//! Under `cargo test --benches` (criterion's test mode) each benchmark runs once and the
//! report is a quick smoke run whose numbers mean nothing.

use criterion::{BenchmarkId, Criterion};
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use nalgebra::DMatrix;
use slewcal::filter::grid::breakpoints;
use slewcal::filter::propagate::{propagate_dense, propagate_structured, PropagateWorkspace};
use slewcal::filter::update::{update, UpdateWorkspace};
use slewcal::filter::System;
use slewcal::filter::{
    prior_covariance, run_calibration, FilterConfig, FilterObserver, NoObserver,
};
use slewcal::maneuver::AttitudeProfile;
use slewcal::model::dynamics::{Mat9, NavTransition, StepWorkspace};
use slewcal::numerics::steps_in_span;
use slewcal::scenario::Scenario;
use std::hint::black_box;
use std::time::{Duration, Instant};

const NAV: usize = 9;
const PROFILES: [&str; 2] = ["baseball_stitch", "six_position"];

/// Records every fix's prior and posterior covariance.
#[derive(Default)]
struct Capture {
    fixes: Vec<(f64, DMatrix<f64>, DMatrix<f64>)>,
}

impl FilterObserver for Capture {
    fn on_update(
        &mut self,
        t_s: f64,
        _meas: &dyn slewcal::model::measurement::Measurement,
        p_prior: &DMatrix<f64>,
        p_post: &DMatrix<f64>,
    ) {
        self.fixes.push((t_s, p_prior.clone(), p_post.clone()));
    }
}

/// Realistic operands for the component benchmarks.
struct Setup {
    system: System,
    cfg: FilterConfig,
    n: usize,
    ni: usize,
    sigma_m: f64,
    /// P right after the chosen fix (start of an interval).
    p_post: DMatrix<f64>,
    /// P before the update at the next fix (the filter's own prior there).
    p_prior_next: DMatrix<f64>,
    /// First step of the interval, and its inverse.
    step: NavTransition,
    step_inv: NavTransition,
    /// The whole interval composed, and its inverse.
    interval: NavTransition,
    interval_inv: NavTransition,
    /// Step length of the interval (s).
    h: f64,
}

/// The exact inverse of `Φ = [[A, B], [0, I]]` with noise `Q`, as a [`NavTransition`]:
/// applying it after `tr` gives back the original covariance.
fn inverse(tr: &NavTransition) -> NavTransition {
    let a_inv: Mat9 = tr.phi_nn().try_inverse().expect("Φ_nn is invertible");
    NavTransition::from_blocks(
        &a_inv,
        &-(a_inv * tr.phi_ni()),
        -(a_inv * tr.q_nn * a_inv.transpose()),
    )
}

fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

fn profile(scenario: &Scenario, system: &System, name: &str) -> Box<dyn AttitudeProfile> {
    scenario
        .profile(name, system)
        .unwrap_or_else(|| panic!("the default scenario has a `{name}` profile"))
}

impl Setup {
    fn new(scenario: &Scenario) -> Self {
        let system = scenario.system().unwrap();
        let cfg = scenario.filter_config();
        let mut prof = profile(scenario, &system, "baseball_stitch");
        let mut cap = Capture::default();
        run_calibration(
            &system,
            prof.as_mut(),
            &cfg,
            prior_covariance(&system),
            &mut cap,
        )
        .expect("the default calibration runs");
        let n = system.model.layout().dim();
        let ni = n - NAV;
        let sigma_m = system.fixture.measurements()[0].sigma();

        // The fix nearest a quarter of the calibration, and the interval after it, rebuilt
        // exactly as `run_calibration` builds it.
        let k = cap
            .fixes
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let d = |t: f64| (t - 0.25 * cfg.duration_s).abs();
                d(a.1 .0).total_cmp(&d(b.1 .0))
            })
            .map(|(k, _)| k)
            .expect("the calibration has fixes");
        assert!(k + 1 < cap.fixes.len(), "a fix follows the chosen one");
        let (t_k, _, p_post) = cap.fixes[k].clone();
        let p_prior_next = cap.fixes[k + 1].1.clone();
        let grid = breakpoints(
            &system.fixture.schedule(cfg.duration_s),
            &prof.events(cfg.duration_s),
            cfg.duration_s,
        );
        let gi = grid
            .iter()
            .position(|g| g.t_s == t_k && !g.measurements.is_empty())
            .expect("the fix is a grid point");
        let mut sws = StepWorkspace::new(ni);
        let mut step = NavTransition::identity(ni);
        let mut interval = NavTransition::identity(ni);
        let mut first: Option<(NavTransition, f64)> = None;
        let mut t = t_k;
        for bp in &grid[gi + 1..] {
            let (t_end, is_fix) = (bp.t_s, !bp.measurements.is_empty());
            let steps = steps_in_span(t_end - t, cfg.step_s);
            let h = (t_end - t) / steps as f64;
            for i in 0..steps {
                let kin = system.kinematics(&*prof, t + (i as f64 + 0.5) * h);
                system.step_transition(&kin, h, &mut sws, &mut step);
                interval.compose_after(&step);
                first.get_or_insert_with(|| (step.clone(), h));
            }
            t = t_end;
            if is_fix {
                break;
            }
        }
        let (step, h) = first.expect("the interval has steps");

        // Checks: the rebuilt interval reproduces the filter, and the inverses undo.
        let mut ws = PropagateWorkspace::new(ni);
        let mut p = p_post.clone();
        propagate_structured(&mut p, &interval, &mut ws);
        assert!(
            rel_err(&p, &p_prior_next) < 1e-12,
            "rebuilt interval does not reproduce the filter's prior"
        );
        let step_inv = inverse(&step);
        let interval_inv = inverse(&interval);
        for (fwd, inv) in [(&step, &step_inv), (&interval, &interval_inv)] {
            let mut p = p_post.clone();
            for _ in 0..1000 {
                propagate_structured(&mut p, fwd, &mut ws);
                propagate_structured(&mut p, inv, &mut ws);
            }
            assert!(rel_err(&p, &p_post) < 1e-9, "inverse does not undo");
        }
        let dense = propagate_dense(&p_post, &step.dense_phi(), &step.q_nn);
        let mut p = p_post.clone();
        propagate_structured(&mut p, &step, &mut ws);
        assert!(rel_err(&p, &dense) < 1e-12, "structured ≠ dense");
        for (name, out) in [
            ("nalgebra", {
                let mut d = DensePrealloc::new(&step);
                d.run(&p_post);
                d.out
            }),
            ("faer", {
                let mut d = DenseFaer::new(&step);
                d.run(&p_post);
                d.out
            }),
        ] {
            assert!(rel_err(&out, &dense) < 1e-12, "dense {name} ≠ dense");
        }

        Self {
            system,
            cfg,
            n,
            ni,
            sigma_m,
            p_post,
            p_prior_next,
            step,
            step_inv,
            interval,
            interval_inv,
            h,
        }
    }
}

/// The dense product into preallocated buffers: `out = (Φ P) Φᵀ + Q` with Φᵀ precomputed.
struct DensePrealloc {
    phi: DMatrix<f64>,
    phi_t: DMatrix<f64>,
    q: Mat9,
    tmp: DMatrix<f64>,
    out: DMatrix<f64>,
}

impl DensePrealloc {
    fn new(tr: &NavTransition) -> Self {
        let phi = tr.dense_phi();
        let n = phi.nrows();
        Self {
            phi_t: phi.transpose(),
            phi,
            q: tr.q_nn,
            tmp: DMatrix::zeros(n, n),
            out: DMatrix::zeros(n, n),
        }
    }

    fn run(&mut self, p: &DMatrix<f64>) {
        self.tmp.gemm(1.0, &self.phi, p, 0.0);
        self.out.gemm(1.0, &self.tmp, &self.phi_t, 0.0);
        let mut nn = self.out.fixed_view_mut::<NAV, NAV>(0, 0);
        nn += &self.q;
    }
}

/// The dense product by faer, `out = (Φ P) Φᵀ + Q` (`Par::Seq`), into preallocated buffers,
/// on faer views of the nalgebra storage; Φᵀ is a transposed view (faer reads either layout).
struct DenseFaer {
    phi: DMatrix<f64>,
    q: Mat9,
    tmp: DMatrix<f64>,
    out: DMatrix<f64>,
}

impl DenseFaer {
    fn new(tr: &NavTransition) -> Self {
        let phi = tr.dense_phi();
        let n = phi.nrows();
        Self {
            phi,
            q: tr.q_nn,
            tmp: DMatrix::zeros(n, n),
            out: DMatrix::zeros(n, n),
        }
    }

    fn run(&mut self, p: &DMatrix<f64>) {
        let n = p.nrows();
        let phi = MatRef::from_column_major_slice(self.phi.as_slice(), n, n);
        let pv = MatRef::from_column_major_slice(p.as_slice(), n, n);
        let tmp = MatMut::from_column_major_slice_mut(self.tmp.as_mut_slice(), n, n);
        matmul(tmp, Accum::Replace, phi, pv, 1.0, Par::Seq);
        let tmp = MatRef::from_column_major_slice(self.tmp.as_slice(), n, n);
        let out = MatMut::from_column_major_slice_mut(self.out.as_mut_slice(), n, n);
        matmul(out, Accum::Replace, tmp, phi.transpose(), 1.0, Par::Seq);
        let mut nn = self.out.fixed_view_mut::<NAV, NAV>(0, 0);
        nn += &self.q;
    }
}

/// Midpoint times of a calibration's steps, cycled: `t ← t + h` modulo the duration.
struct Clock {
    t: f64,
    h: f64,
    end: f64,
}

impl Clock {
    fn new(h: f64, end: f64) -> Self {
        Self { t: 0.5 * h, h, end }
    }
    fn tick(&mut self) -> f64 {
        let t = self.t;
        self.t += self.h;
        if self.t >= self.end {
            self.t -= self.end;
        }
        t
    }
}

/// Component operations, shared by criterion and the report so both time the same code.
struct Ops<'a> {
    s: &'a Setup,
    prof: Box<dyn AttitudeProfile>,
    clock: Clock,
    sws: StepWorkspace,
    step_out: NavTransition,
    p: DMatrix<f64>,
    p_upd: DMatrix<f64>,
    pws: PropagateWorkspace,
    uws: UpdateWorkspace,
    comp: NavTransition,
    dense: DensePrealloc,
    dense_faer: DenseFaer,
    flip: bool,
}

impl<'a> Ops<'a> {
    fn new(s: &'a Setup, prof: Box<dyn AttitudeProfile>) -> Self {
        // A realistic composed interval to compose onto.
        let comp = s.interval.clone();
        Self {
            clock: Clock::new(s.h, s.cfg.duration_s),
            prof,
            sws: StepWorkspace::new(s.ni),
            step_out: NavTransition::identity(s.ni),
            p: s.p_post.clone(),
            p_upd: s.p_prior_next.clone(),
            pws: PropagateWorkspace::new(s.ni),
            uws: UpdateWorkspace::new(s.n),
            comp,
            dense: DensePrealloc::new(&s.step),
            dense_faer: DenseFaer::new(&s.step),
            flip: false,
            s,
        }
    }

    fn toggle(&mut self) -> bool {
        self.flip = !self.flip;
        self.flip
    }

    fn kinematics(&mut self) {
        let t = black_box(self.clock.tick());
        black_box(self.s.system.kinematics(&*self.prof, t));
    }

    fn transition(&mut self) {
        let t = black_box(self.clock.tick());
        let k = self.s.system.kinematics(&*self.prof, t);
        self.s.system.step_transition(
            black_box(&k),
            black_box(self.s.h),
            &mut self.sws,
            &mut self.step_out,
        );
        black_box(&self.step_out);
    }

    fn compose(&mut self) {
        let step = if self.toggle() {
            &self.s.step
        } else {
            &self.s.step_inv
        };
        black_box(&mut self.comp).compose_after(black_box(step));
    }

    fn structured(&mut self) {
        let tr = if self.toggle() {
            &self.s.step
        } else {
            &self.s.step_inv
        };
        propagate_structured(black_box(&mut self.p), black_box(tr), &mut self.pws);
    }

    fn propagate_interval(&mut self) {
        let tr = if self.toggle() {
            &self.s.interval
        } else {
            &self.s.interval_inv
        };
        propagate_structured(black_box(&mut self.p), black_box(tr), &mut self.pws);
    }

    fn dense_alloc(&mut self) {
        let d = &self.dense;
        black_box(propagate_dense(
            black_box(&self.s.p_post),
            black_box(&d.phi),
            black_box(&d.q),
        ));
    }

    fn dense_prealloc(&mut self) {
        self.dense.run(black_box(&self.s.p_post));
        black_box(&self.dense.out);
    }

    fn dense_faer(&mut self) {
        self.dense_faer.run(black_box(&self.s.p_post));
        black_box(&self.dense_faer.out);
    }

    fn update(&mut self) {
        let fix = slewcal::model::measurement::PositionFix {
            sigma_m: black_box(self.s.sigma_m),
        };
        let ok = update(black_box(&mut self.p_upd), &fix, 0.0, &mut self.uws).is_ok();
        assert!(black_box(ok));
    }
}

/// One whole calibration on `prof` (the clone of the prior is part of the call).
fn calibrate(
    system: &System,
    prof: &mut dyn AttitudeProfile,
    cfg: &FilterConfig,
) -> (usize, usize) {
    let p0 = prior_covariance(system);
    let rec = run_calibration(system, prof, black_box(cfg), black_box(p0), &mut NoObserver)
        .expect("the calibration runs");
    black_box(&rec);
    (rec.n_steps, rec.n_fixes)
}

fn criterion_benches(c: &mut Criterion, scenario: &Scenario, s: &Setup) {
    let mut ops = Ops::new(s, profile(scenario, &s.system, "baseball_stitch"));
    let mut ops6 = Ops::new(s, profile(scenario, &s.system, "six_position"));
    let config = |g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>| {
        g.warm_up_time(Duration::from_millis(700))
            .measurement_time(Duration::from_millis(1800))
            .sample_size(50);
    };

    {
        let mut g = c.benchmark_group("covariance_step");
        config(&mut g);
        g.bench_function("structured", |b| b.iter(|| ops.structured()));
        g.bench_function("dense", |b| b.iter(|| ops.dense_alloc()));
        g.bench_function("dense_prealloc", |b| b.iter(|| ops.dense_prealloc()));
        g.bench_function("dense_faer", |b| b.iter(|| ops.dense_faer()));
        g.finish();
    }
    {
        let mut g = c.benchmark_group("step");
        config(&mut g);
        g.bench_function("transition", |b| b.iter(|| ops.transition()));
        g.bench_function("transition_six_position", |b| b.iter(|| ops6.transition()));
        g.bench_function("compose", |b| b.iter(|| ops.compose()));
        g.finish();
    }
    {
        let mut g = c.benchmark_group("fix");
        config(&mut g);
        g.bench_function("update", |b| b.iter(|| ops.update()));
        g.bench_function("propagate_interval", |b| {
            b.iter(|| ops.propagate_interval())
        });
        g.finish();
    }
    {
        let mut g = c.benchmark_group("calibration_30s");
        g.warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(3))
            .sample_size(10);
        for name in PROFILES {
            let mut prof = profile(scenario, &s.system, name);
            g.bench_function(BenchmarkId::from_parameter(name), |b| {
                b.iter(|| calibrate(&s.system, prof.as_mut(), &s.cfg))
            });
        }
        g.finish();
    }
}

/// Median over `batches` batches of the mean time of one call (ns). The batch length is
/// calibrated to about `batch` of wall time after a warm-up.
fn median_ns(batches: usize, batch: Duration, mut f: impl FnMut()) -> f64 {
    let mut iters: u64 = 1;
    loop {
        let t0 = Instant::now();
        for _ in 0..iters {
            f();
        }
        let e = t0.elapsed();
        if e >= batch / 8 || iters >= 1 << 30 {
            let per = e.as_secs_f64() / iters as f64;
            iters = ((batch.as_secs_f64() / per.max(1e-12)) as u64).max(1);
            break;
        }
        iters *= 2;
    }
    let mut v: Vec<f64> = (0..batches)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..iters {
                f();
            }
            t0.elapsed().as_nanos() as f64 / iters as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "OK"
    } else {
        "MISSED"
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One round of the report's measurements (ns), taken back to back so that the ratios
/// compare numbers measured under the same machine load.
struct Round {
    structured: f64,
    dense: f64,
    dense_pre: f64,
    dense_faer: f64,
    kin: f64,
    /// Transition cost per profile (the kinematics depend on it; nothing else does).
    transition: [f64; 2],
    compose: f64,
    prop_int: f64,
    update: f64,
    whole: [f64; 2],
}

impl Round {
    fn parts(&self, i: usize, n_steps: usize, n_fixes: usize) -> (f64, f64) {
        (
            n_steps as f64 * (self.transition[i] + self.compose),
            n_fixes as f64 * (self.prop_int + self.update),
        )
    }
}

fn report(scenario: &Scenario, s: &Setup, quick: bool) {
    let (rounds, batches, batch, cal_batch) = if quick {
        (1, 1, Duration::from_micros(200), Duration::from_micros(1))
    } else {
        (7, 5, Duration::from_millis(10), Duration::from_millis(20))
    };
    let us = |ns: f64| ns / 1e3;
    let mut ops = Ops::new(s, profile(scenario, &s.system, "baseball_stitch"));
    let mut ops6 = Ops::new(s, profile(scenario, &s.system, "six_position"));
    let mut profs: Vec<Box<dyn AttitudeProfile>> = PROFILES
        .iter()
        .map(|name| profile(scenario, &s.system, name))
        .collect();
    let counts: Vec<(usize, usize)> = profs
        .iter_mut()
        .map(|p| calibrate(&s.system, p.as_mut(), &s.cfg))
        .collect();

    let mut all: Vec<Round> = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let m = |f: &mut dyn FnMut()| median_ns(batches, batch, f);
        let structured = m(&mut || ops.structured());
        let dense = m(&mut || ops.dense_alloc());
        let dense_pre = m(&mut || ops.dense_prealloc());
        let dense_faer = m(&mut || ops.dense_faer());
        let kin = m(&mut || ops.kinematics());
        let transition = [m(&mut || ops.transition()), m(&mut || ops6.transition())];
        let compose = m(&mut || ops.compose());
        let prop_int = m(&mut || ops.propagate_interval());
        let update = m(&mut || ops.update());
        let mut whole = [0.0; 2];
        for (w, p) in whole.iter_mut().zip(profs.iter_mut()) {
            *w = median_ns(batches.min(3), cal_batch, || {
                calibrate(&s.system, p.as_mut(), &s.cfg);
            });
        }
        all.push(Round {
            structured,
            dense,
            dense_pre,
            dense_faer,
            kin,
            transition,
            compose,
            prop_int,
            update,
            whole,
        });
    }
    let med = |f: &dyn Fn(&Round) -> f64| median(all.iter().map(f).collect());

    println!();
    println!(
        "== covariance ratio report (own timing: {rounds} rounds × median of {batches} batches; \
         numbers are medians over rounds, ratios medians of per-round ratios) =="
    );
    println!(
        "one covariance step, n = {} (9 nav + {} instrument):",
        s.n, s.ni
    );
    println!(
        "  structured               {:>10.3} µs",
        us(med(&|r| r.structured))
    );
    println!(
        "  dense (allocating)       {:>10.3} µs",
        us(med(&|r| r.dense))
    );
    println!(
        "  dense (nalgebra, prealloc) {:>8.3} µs",
        us(med(&|r| r.dense_pre))
    );
    println!(
        "  dense (faer, prealloc)   {:>10.3} µs",
        us(med(&|r| r.dense_faer))
    );
    let best = |r: &Round| r.dense_pre.min(r.dense_faer);
    let r_best = med(&|r| best(r) / r.structured);
    let r_pre = med(&|r| r.dense_pre / r.structured);
    let r_faer = med(&|r| r.dense_faer / r.structured);
    let r_alloc = med(&|r| r.dense / r.structured);
    let faster = if med(&|r| r.dense_faer - r.dense_pre) < 0.0 {
        "faer"
    } else {
        "nalgebra"
    };
    println!(
        "  speed-up best_dense/structured     = {r_best:.2}×  (best = the faster preallocated dense \
         per round, mostly {faster}; target ≥ 4: {}{})",
        verdict(r_best >= 4.0),
        if r_best >= 4.0 {
            String::new()
        } else {
            format!(
                ", short by {:.2}× — structured would need {:.3} µs",
                4.0 / r_best,
                us(med(&|r| best(r) / 4.0))
            )
        }
    );
    println!("  speed-up dense_faer/structured     = {r_faer:.2}×");
    println!("  speed-up dense_prealloc/structured = {r_pre:.2}×  (nalgebra gemm)");
    println!(
        "  speed-up dense/structured          = {r_alloc:.2}×  (allocating dense, for reference)"
    );
    println!("components:");
    println!(
        "  step kinematics only     {:>10.3} µs  (baseball_stitch)",
        us(med(&|r| r.kin))
    );
    for (i, name) in PROFILES.iter().enumerate() {
        println!(
            "  step transition          {:>10.3} µs  (kinematics + step_transition, {name})",
            us(med(&|r| r.transition[i]))
        );
    }
    println!(
        "  step compose             {:>10.3} µs",
        us(med(&|r| r.compose))
    );
    println!(
        "  fix propagate_interval   {:>10.3} µs",
        us(med(&|r| r.prop_int))
    );
    println!(
        "  fix update               {:>10.3} µs",
        us(med(&|r| r.update))
    );
    // What the filter pays per step for the covariance (compose every step, one propagation
    // per fix interval), against a dense Φ P Φᵀ every step. For reference, not a target.
    let (ns0, nf0) = counts[0];
    let per_step = |r: &Round| r.compose + r.prop_int * nf0 as f64 / ns0 as f64;
    println!(
        "  filter covariance cost per step (compose + propagate_interval·n_fixes/n_steps) = {:.3} µs, \
         best_dense/that = {:.2}× (reference only)",
        us(med(&per_step)),
        med(&|r| best(r) / per_step(r))
    );

    println!(
        "whole 30 s calibration vs parts = n_steps·(transition + compose) + n_fixes·(propagate_interval + update):"
    );
    for (i, name) in PROFILES.iter().enumerate() {
        let (n_steps, n_fixes) = counts[i];
        let steps = med(&|r| r.parts(i, n_steps, n_fixes).0);
        let fixes = med(&|r| r.parts(i, n_steps, n_fixes).1);
        let ratio = med(&|r| {
            let (a, b) = r.parts(i, n_steps, n_fixes);
            r.whole[i] / (a + b)
        });
        println!(
            "  {name:<16} n_steps = {n_steps}, n_fixes = {n_fixes}: whole = {:.1} µs, parts = {:.1} µs \
             (steps {:.1} + fixes {:.1}), ratio = {ratio:.3}  (target ≤ 1.5: {})",
            us(med(&|r| r.whole[i])),
            us(steps + fixes),
            us(steps),
            us(fixes),
            verdict(ratio <= 1.5)
        );
    }
    if quick {
        println!("(test mode: a smoke run, the numbers mean nothing)");
    }
}

fn main() {
    // Criterion's own rule: benchmarks only under `--bench` without `--test`; otherwise
    // (e.g. `cargo test --benches`) each benchmark runs once.
    let args: Vec<String> = std::env::args().collect();
    let has = |a: &str| args.iter().any(|x| x == a);
    let list = has("--list");
    let quick = !has("--bench") || has("--test");

    let scenario = Scenario::default();
    let setup = Setup::new(&scenario);
    let mut c = Criterion::default().configure_from_args();
    criterion_benches(&mut c, &scenario, &setup);
    c.final_summary();
    if !list {
        report(&scenario, &setup, quick);
    }
}
