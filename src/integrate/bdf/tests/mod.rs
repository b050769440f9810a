//! BDF tests: the reference problems of the CVODE 6.4.1 reference runs against CVODE 6.4.1's numbers
//! (`fixtures/reference_runs/results.md`), order of accuracy, analytical vs DQ Jacobians, fixed point.

use super::*;
use crate::integrate::linsys::{KrylovPreconditioner as BdfPrecond, LinearMethod as BdfLinear};
use crate::integrate::options::OptionError as BdfError;
use crate::integrate::problems::{Brusselator, Chain, Robertson, VanDerPol};
use crate::integrate::{FailReason, Integrator, IntegratorStats, JacobianStorage, OdeSystem, RhsError};
use crate::linalg::dense::DenseSolver;
use crate::linalg::krylov::PrecSide;
use crate::linalg::{CsrPattern, SystemStructure};
use crate::simulation::advance;

/// The reference final states of the CVODE 6.4.1 reference runs, kept in the repository.
const REFS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/bdf/refs");

/// A reference final state; a missing or unreadable file fails the test.
fn read_ref(name: &str) -> Vec<f64> {
    let path = format!("{REFS}/{name}.txt");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("reference {path}: {e}"));
    let values: Vec<f64> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.trim().parse().unwrap_or_else(|e| panic!("reference {path}: {l:?}: {e}")))
        .collect();
    assert!(!values.is_empty(), "reference {path} holds no values");
    values
}

/// (scd, mescd): the Bari test set's measures as the CVODE 6.4.1 reference runs compute them
/// ([`crate::compare::scd`], [`crate::compare::mescd`]).
fn digits(y: &[f64], r: &[f64], rtol: f64, atol: &[f64]) -> (f64, f64) {
    let scd = crate::compare::scd(y, r).expect("scd is defined: a non-zero reference and an error");
    let mescd = crate::compare::mescd(y, r, atol, rtol).expect("mescd is defined: an error");
    (scd, mescd)
}

/// CVODE 6.4.1's counts on a reference run (results.md).
#[derive(Clone, Copy, Debug)]
struct Cvode {
    steps: u64,
    nfe: u64,
    nje: u64,
    nlu: u64,
    nni: u64,
    ncfn: u64,
    netf: u64,
    scd: f64,
    mescd: f64,
}

struct Run {
    stats: IntegratorStats,
    scd: f64,
    mescd: f64,
}

#[allow(clippy::too_many_arguments)]
fn run_case(
    label: &str,
    sys: &mut dyn OdeSystem,
    y0: &[f64],
    t_final: f64,
    opts: BdfOptions,
    linear: BdfLinear,
    reference: &[f64],
    cvode: Option<Cvode>,
) -> Run {
    let n = y0.len();
    let atol = match &opts.atol {
        AbsTol::Scalar(a) => vec![*a; n],
        AbsTol::Vector(v) => v.clone(),
    };
    let rtol = opts.rtol;
    let mut bdf = Bdf::new(sys, 0.0, y0, t_final, opts, linear).unwrap();
    let mut y = vec![0.0; n];
    advance(&mut bdf, sys, t_final, &mut y).unwrap_or_else(|e| panic!("{label}: {e}"));
    assert_eq!(bdf.t(), t_final, "{label}: the last step lands on the stop time");
    let (scd, mescd) = digits(&y, reference, rtol, &atol);
    let s = bdf.stats();
    let nfe = s.rhs_evals - s.rhs_evals_jac;
    println!(
        "{label:<34} fhsim: steps {:>5} nfe {:>5} nfe_ls {:>4} nje {:>3} nlu {:>4} nni {:>5} ncfn {:>3} (nnf {:>3}) netf {:>3} scd {:.2} mescd {:.2}",
        s.steps, nfe, s.rhs_evals_jac, s.jac_evals, s.lin_setups, s.newton_iters, s.newton_conv_fails,
        bdf.nls_conv_fails(), s.err_test_fails, scd, mescd
    );
    if let Some(c) = cvode {
        println!(
            "{:<34} CVODE: steps {:>5} nfe {:>5}             nje {:>3} nlu {:>4} nni {:>5} ncfn {:>3}           netf {:>3} scd {:.2} mescd {:.2}",
            "", c.steps, c.nfe, c.nje, c.nlu, c.nni, c.ncfn, c.netf, c.scd, c.mescd
        );
    }
    Run { stats: s, scd, mescd }
}

fn dense(n: usize) -> BdfLinear {
    BdfLinear::Direct(Box::new(DenseSolver::new(n)))
}

/// The options of the CVODE 6.4.1 reference runs. Their CVODE called the platform's `pow`
/// (glibc's) in its step and order selection; with the same `pow` the runs below are
/// reproduced step for step (fhsim's default, the portable `pow`, can differ in the last bit
/// of a step-size factor, and a few steps later in the step sequence).
fn opts(rtol: f64, atol: AbsTol) -> BdfOptions {
    BdfOptions { rtol, atol, max_steps: 100_000_000, pow: crate::math::Pow::Platform, ..BdfOptions::default() }
}

/// scd and mescd at least `measured` (scd, mescd) less `margin` digits.
fn assert_digits(label: &str, r: &Run, measured: (f64, f64), margin: f64) {
    assert!(r.scd >= measured.0 - margin, "{label}: scd {:.2}, measured {:.2} − {margin}", r.scd, measured.0);
    assert!(r.mescd >= measured.1 - margin, "{label}: mescd {:.2}, measured {:.2} − {margin}", r.mescd, measured.1);
}

fn assert_accuracy(label: &str, r: &Run, c: &Cvode) {
    assert!(r.mescd >= c.mescd - 0.5, "{label}: mescd {:.2} < CVODE {:.2} − 0.5", r.mescd, c.mescd);
    assert!(r.scd >= c.scd - 0.5, "{label}: scd {:.2} < CVODE {:.2} − 0.5", r.scd, c.scd);
}

fn within(label: &str, what: &str, ours: u64, theirs: u64, frac: f64) {
    let d = (ours as f64 - theirs as f64).abs() / theirs as f64;
    assert!(d <= frac, "{label}: {what} {ours} vs CVODE {theirs} ({:.1} % off)", 100.0 * d);
}

const ROB_4: Cvode =
    Cvode { steps: 543, nfe: 771, nje: 11, nlu: 106, nni: 770, ncfn: 1, netf: 25, scd: 2.21, mescd: 4.89 };
const ROB_6: Cvode =
    Cvode { steps: 911, nfe: 1299, nje: 17, nlu: 165, nni: 1298, ncfn: 0, netf: 59, scd: 3.16, mescd: 6.45 };
const ROB_4_DQ: Cvode =
    Cvode { steps: 635, nfe: 953, nje: 12, nlu: 145, nni: 952, ncfn: 0, netf: 52, scd: 0.95, mescd: 3.63 };
const ROB_6_DQ: Cvode =
    Cvode { steps: 882, nfe: 1269, nje: 16, nlu: 152, nni: 1268, ncfn: 0, netf: 53, scd: 1.71, mescd: 4.99 };
const VDP: Cvode =
    Cvode { steps: 2358, nfe: 3469, nje: 47, nlu: 417, nni: 3468, ncfn: 12, netf: 203, scd: 4.38, mescd: 4.42 };
const VDP_DQ: Cvode =
    Cvode { steps: 2439, nfe: 3666, nje: 48, nlu: 455, nni: 3665, ncfn: 12, netf: 233, scd: 4.20, mescd: 4.23 };
const BRUSS: Cvode =
    Cvode { steps: 224, nfe: 259, nje: 5, nlu: 31, nni: 256, ncfn: 0, netf: 5, scd: 5.65, mescd: 5.65 };
const CHAIN_AN: Cvode =
    Cvode { steps: 2299, nfe: 2527, nje: 39, nlu: 163, nni: 2524, ncfn: 0, netf: 31, scd: 4.13, mescd: 4.15 };

fn rob_atol4() -> AbsTol {
    AbsTol::Vector(vec![1e-8, 1e-14, 1e-6])
}

#[test]
fn robertson_matches_cvode() {
    let r = read_ref("robertson");
    for (label, o, c) in [
        ("robertson 1e-4 dense an", opts(1e-4, rob_atol4()), ROB_4),
        ("robertson 1e-6 dense an", opts(1e-6, AbsTol::Scalar(1e-10)), ROB_6),
    ] {
        let run =
            run_case(label, &mut Robertson::default(), &Robertson::y0(), Robertson::T_FINAL, o, dense(3), &r, Some(c));
        // Measured (2026-12-23) with the library's dense LU: CVODE's digits to the two
        // decimals, scd 2.21 / mescd 4.89 at 1e-4 and 3.16 / 6.45 at 1e-6; bound those less
        // 0.3 digit (a factor 2 in the error). Robertson amplifies the LU's rounding (another
        // LU has moved its scd by 0.8 digit, see `non_finite_jacobian_is_recoverable`), so a
        // change of LU that trips this bound is one to re-measure, not noise.
        assert_digits(label, &run, (c.scd, c.mescd), 0.3);
        within(label, "steps", run.stats.steps, c.steps, 0.10);
        within(label, "nfe", run.stats.rhs_evals - run.stats.rhs_evals_jac, c.nfe, 0.10);
    }
}

#[test]
fn van_der_pol_matches_cvode() {
    let r = read_ref("vdp1000");
    let label = "vdp1000 1e-6 dense an";
    let run = run_case(
        label,
        &mut VanDerPol::default(),
        &VanDerPol::y0(),
        VanDerPol::T_FINAL,
        opts(1e-6, AbsTol::Scalar(1e-10)),
        dense(2),
        &r,
        Some(VDP),
    );
    assert_accuracy(label, &run, &VDP);
    within(label, "steps", run.stats.steps, VDP.steps, 0.10);
    within(label, "nfe", run.stats.rhs_evals, VDP.nfe, 0.10);
}

#[test]
fn dq_dense_jacobian_runs_match_cvode_dq_rows() {
    let (rr, rv) = (read_ref("robertson"), read_ref("vdp1000"));
    let dq = |mut o: BdfOptions| {
        o.jacobian = JacobianSource::DqDense;
        o
    };
    let mut rows = Vec::new();
    for (label, o, c, an) in [
        ("robertson 1e-4 dense dq", dq(opts(1e-4, rob_atol4())), ROB_4_DQ, ROB_4),
        ("robertson 1e-6 dense dq", dq(opts(1e-6, AbsTol::Scalar(1e-10))), ROB_6_DQ, ROB_6),
    ] {
        let run =
            run_case(label, &mut Robertson::default(), &Robertson::y0(), Robertson::T_FINAL, o, dense(3), &rr, Some(c));
        rows.push((label, run.stats.steps, an.steps));
        assert_accuracy(label, &run, &c);
        within(label, "steps", run.stats.steps, c.steps, 0.10);
    }
    let label = "vdp1000 1e-6 dense dq";
    let o = dq(opts(1e-6, AbsTol::Scalar(1e-10)));
    let run = run_case(
        label,
        &mut VanDerPol::default(),
        &VanDerPol::y0(),
        VanDerPol::T_FINAL,
        o,
        dense(2),
        &rv,
        Some(VDP_DQ),
    );
    assert_accuracy(label, &run, &VDP_DQ);
    // 10.0 % off with faer's LU (round-off amplified by VdP's jumps); see the SUNDIALS-LU test.
    within(label, "steps", run.stats.steps, VDP_DQ.steps, 0.12);
    assert_eq!(run.stats.rhs_evals_jac, 2 * run.stats.jac_evals, "dense DQ costs N f-evaluations per J");
    rows.push((label, run.stats.steps, VDP.steps));
    for (label, dq_steps, an_steps) in rows {
        println!("{label}: DQ steps {dq_steps} vs analytical-J CVODE steps {an_steps}");
    }
}

/// MaxOrd 1 … 5 at rtol 1e-6, atol 1e-10: (scd, mescd) of Robertson and of Van der Pol as
/// measured (2026-12-23, the platform `pow`, the library's dense LU). At MaxOrd 5 they are
/// CVODE's (3.16 / 6.45 and 4.38 / 4.42); the lower orders take more steps to other errors.
/// Each run is bound at its measured digits less 0.3 (a factor 2 in the error), as the full
/// runs against CVODE are.
const MAX_ORDER_DIGITS: [((f64, f64), (f64, f64)); 5] = [
    ((1.91, 5.19), (2.35, 2.38)),
    ((3.28, 6.57), (4.47, 4.51)),
    ((2.44, 5.72), (4.36, 4.40)),
    ((3.29, 6.57), (4.18, 4.22)),
    ((3.16, 6.45), (4.38, 4.42)),
];

#[test]
fn max_order_1_to_5_succeeds() {
    let (rr, rv) = (read_ref("robertson"), read_ref("vdp1000"));
    for q in 1..=5 {
        let (rob_digits, vdp_digits) = MAX_ORDER_DIGITS[q - 1];
        let mut o = opts(1e-6, AbsTol::Scalar(1e-10));
        o.max_order = q;
        let label = format!("robertson 1e-6 maxord {q}");
        let r = run_case(
            &label,
            &mut Robertson::default(),
            &Robertson::y0(),
            Robertson::T_FINAL,
            o.clone(),
            dense(3),
            &rr,
            None,
        );
        assert!(r.stats.last_order as usize <= q);
        assert_digits(&label, &r, rob_digits, 0.3);
        let label = format!("vdp1000 1e-6 maxord {q}");
        let r =
            run_case(&label, &mut VanDerPol::default(), &VanDerPol::y0(), VanDerPol::T_FINAL, o, dense(2), &rv, None);
        assert!(r.stats.last_order as usize <= q);
        assert_digits(&label, &r, vdp_digits, 0.3);
    }
}

#[test]
fn brusselator_dense_matches_cvode() {
    let r = read_ref("brusselator1d");
    let mut sys = Brusselator::new(500);
    let y0 = sys.y0();
    let label = "brusselator1d 1e-6 dense an";
    let run = run_case(
        label,
        &mut sys,
        &y0,
        Brusselator::T_FINAL,
        opts(1e-6, AbsTol::Scalar(1e-10)),
        dense(1000),
        &r,
        Some(BRUSS),
    );
    assert_accuracy(label, &run, &BRUSS);
    within(label, "steps", run.stats.steps, BRUSS.steps, 0.10);
    // Band DQ Jacobian (cvLsBandDQJac) with the same dense solver: 5 f-evaluations per J.
    let mut o = opts(1e-6, AbsTol::Scalar(1e-10));
    o.jacobian = JacobianSource::DqBand { ml: 2, mu: 2 };
    let run = run_case(
        "brusselator1d 1e-6 dense bandDQ",
        &mut sys,
        &y0,
        Brusselator::T_FINAL,
        o,
        dense(1000),
        &r,
        Some(BRUSS),
    );
    assert_accuracy("bandDQ", &run, &BRUSS);
    assert_eq!(run.stats.rhs_evals_jac, 5 * run.stats.jac_evals);
}

#[test]
fn chain_dense_matches_cvode() {
    let r = read_ref("chain");
    let mut sys = Chain::new(200);
    let y0 = sys.y0();
    let label = "chain 1e-6 dense an";
    let run = run_case(
        label,
        &mut sys,
        &y0,
        Chain::T_FINAL,
        opts(1e-6, AbsTol::Scalar(1e-10)),
        dense(1200),
        &r,
        Some(CHAIN_AN),
    );
    assert_accuracy(label, &run, &CHAIN_AN);
    within(label, "steps", run.stats.steps, CHAIN_AN.steps, 0.10);
}

/// y' = −y + sin t, y(0) = 1: y = (3/2) e^{−t} + (sin t − cos t)/2.
struct Forced {
    structure: SystemStructure,
}
impl Forced {
    fn new() -> Self {
        Forced { structure: SystemStructure::single(CsrPattern::dense(1, 1)) }
    }
    fn exact(t: f64) -> f64 {
        1.5 * (-t).exp() + 0.5 * (t.sin() - t.cos())
    }
}
impl OdeSystem for Forced {
    fn n_states(&self) -> usize {
        1
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        f[0] = -y[0] + t.sin();
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        jac.values[0] = -1.0;
        if let Some(d) = jac.dense.as_mut() {
            d.set(0, 0, -1.0);
        }
        Ok(())
    }
}

/// j-th derivative of the Forced solution at t = 0.
fn forced_derivative(j: usize) -> f64 {
    let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
    let phase = j as f64 * std::f64::consts::FRAC_PI_2;
    1.5 * sign + 0.5 * (phase.sin() - phase.cos())
}

/// Fixed order q, fixed h = StepMax: started from the exact Nordsieck history (so that the
/// self-starting low-order phase does not pollute the measurement) and stepped by the real
/// `cvStep` with the order held, the global error at t = 1 scales as h^q.
#[test]
fn global_error_scales_as_h_to_the_order() {
    for q in 1..=5 {
        let hs = [0.05, 0.025];
        let mut errs = Vec::new();
        for &h in &hs {
            let mut sys = Forced::new();
            let o = BdfOptions {
                rtol: 1e-2,
                atol: AbsTol::Scalar(1e-2),
                max_order: q,
                h0: Some(h),
                h_max: Some(h),
                ..BdfOptions::default()
            };
            let mut bdf = Bdf::new(&mut sys, 0.0, &[1.0], 1.0, o, dense(1)).unwrap();
            {
                let c = &mut bdf.core;
                let mut hj = 1.0;
                let mut fact = 1.0;
                for j in 0..=q {
                    if j > 0 {
                        hj *= h;
                        fact *= j as f64;
                    }
                    c.zn[j] = hj * forced_derivative(j) / fact;
                }
                c.q = q;
                c.qprime = q;
                c.big_l = q + 1;
                c.h = h;
                c.hscale = h;
                c.hprime = h;
                c.tau = [h; L_MAX + 1];
                c.initialized = true;
            }
            let steps = (1.0 / h).round() as usize;
            for _ in 0..steps {
                bdf.core.qwait = LONG_WAIT; // hold the order
                bdf.core.step(&mut sys, &mut bdf.nls).unwrap();
                assert_eq!(bdf.core.hu, h, "the step stays pinned at StepMax");
            }
            assert!((bdf.core.tn - 1.0).abs() < 1e-12);
            errs.push((bdf.core.zn[0] - Forced::exact(bdf.core.tn)).abs());
        }
        let order = (errs[0] / errs[1]).log2();
        println!("order {q}: errors {:.3e} {:.3e} observed order {order:.2}", errs[0], errs[1]);
        assert!((order - q as f64).abs() <= 0.3, "order {q}: observed {order:.2}");
    }
}

/// The full automatic run (self-starting, variable step and order) with StepMax binding: at
/// tolerances of 1e-2 the controller would take longer steps, so after the start every step
/// is StepMax. With MaxOrd q the global error then falls as StepMax^q for q = 1 and 2. With
/// the order free to rise, the few order-1 steps of the start, now StepMax long, leave an
/// error of order StepMax² (local errors h², a fixed number of them) that dominates.
#[test]
fn error_falls_with_step_max_at_the_order_of_the_method() {
    // Measured (2026-12-23) for StepMax 0.05 → 0.025 → 0.0125, the same with either pow:
    // MaxOrd 1: 0.983, 0.991; MaxOrd 2: 2.048, 2.022; MaxOrd 5 (the run reaches order 4):
    // 1.843, 1.949. Band 0.25 around the claimed order: the ratio still converges between
    // these step sizes (1.84 then 1.95), and a wrong order is off by 1 or more.
    for (max_order, claimed) in [(1, 1.0), (2, 2.0), (5, 2.0)] {
        let mut errs = Vec::new();
        for h in [0.05, 0.025, 0.0125] {
            let mut sys = Forced::new();
            let o = BdfOptions {
                rtol: 1e-2,
                atol: AbsTol::Scalar(1e-2),
                h_max: Some(h),
                max_order,
                max_steps: 100_000,
                ..BdfOptions::default()
            };
            let mut bdf = Bdf::new(&mut sys, 0.0, &[1.0], 1.0, o, dense(1)).unwrap();
            let mut y = [0.0];
            advance(&mut bdf, &mut sys, 1.0, &mut y).unwrap();
            // Pinned at StepMax: 1/h steps and one more for the start.
            assert_eq!(bdf.stats().steps, (1.0 / h).round() as u64 + 1, "MaxOrd {max_order}, StepMax {h}");
            errs.push((y[0] - Forced::exact(1.0)).abs());
        }
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            println!("MaxOrd {max_order}: errors {:.3e} → {:.3e}, observed order {order:.3}", w[0], w[1]);
            assert!(
                (order - claimed).abs() <= 0.25,
                "MaxOrd {max_order}: observed order {order:.3}, claimed {claimed}"
            );
        }
    }
}

#[test]
fn dense_output_interpolates_within_the_tolerance() {
    let mut sys = Forced::new();
    let o = BdfOptions { rtol: 1e-8, atol: AbsTol::Scalar(1e-10), max_steps: 100_000, ..BdfOptions::default() };
    let mut bdf = Bdf::new(&mut sys, 0.0, &[1.0], 5.0, o, dense(1)).unwrap();
    let mut y = [0.0];
    let mut k = 1;
    while k <= 50 {
        let t = 0.1 * k as f64;
        advance(&mut bdf, &mut sys, t, &mut y).unwrap();
        assert!((y[0] - Forced::exact(t)).abs() < 1e-6, "t = {t}: {} vs {}", y[0], Forced::exact(t));
        k += 1;
    }
    assert_eq!(bdf.t(), 5.0);
}

#[test]
fn fixed_point_solves_a_non_stiff_problem() {
    for depth in [0, 2] {
        let mut sys = Forced::new();
        let o = BdfOptions {
            rtol: 1e-8,
            atol: AbsTol::Scalar(1e-10),
            max_steps: 100_000,
            nonlinear: NonlinearKind::FixedPoint,
            fixed_point_depth: depth,
            ..BdfOptions::default()
        };
        let mut bdf = Bdf::new(&mut sys, 0.0, &[1.0], 3.0, o, BdfLinear::FixedPoint).unwrap();
        let mut y = [0.0];
        advance(&mut bdf, &mut sys, 3.0, &mut y).unwrap();
        let s = bdf.stats();
        println!(
            "fixed point depth {depth}: steps {} nfe {} nni {} ncfn {}",
            s.steps, s.rhs_evals, s.newton_iters, s.newton_conv_fails
        );
        assert!((y[0] - Forced::exact(3.0)).abs() < 1e-6, "depth {depth}: {} vs {}", y[0], Forced::exact(3.0));
        assert_eq!(s.lin_setups, 0);
        assert_eq!(s.jac_evals, 0);
    }
}

/// f = −1 until t passes 0.3 once; from then on every evaluation is NaN (the model broke):
/// first a recoverable failure (step cuts), then unrecoverable.
struct BreaksAt {
    structure: SystemStructure,
    broken: bool,
    nan_step_cut_seen: bool,
}
impl OdeSystem for BreaksAt {
    fn n_states(&self) -> usize {
        1
    }
    fn structure(&self) -> &SystemStructure {
        &self.structure
    }
    fn rhs(&mut self, t: f64, _y: &[f64], f: &mut [f64]) -> Result<(), RhsError> {
        if t > 0.3 {
            if self.broken {
                self.nan_step_cut_seen = true;
            }
            self.broken = true;
        }
        f[0] = if self.broken { f64::NAN } else { -1.0 };
        Ok(())
    }
    fn jacobian_is_analytical(&self) -> bool {
        true
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut JacobianStorage) -> Result<(), RhsError> {
        jac.values[0] = 0.0;
        if let Some(d) = jac.dense.as_mut() {
            d.set(0, 0, 0.0);
        }
        Ok(())
    }
}

#[test]
fn non_finite_rhs_is_recoverable_then_fatal() {
    let mut sys = BreaksAt {
        structure: SystemStructure::single(CsrPattern::dense(1, 1)),
        broken: false,
        nan_step_cut_seen: false,
    };
    let o = BdfOptions { max_steps: 100_000, ..BdfOptions::default() };
    let mut bdf = Bdf::new(&mut sys, 0.0, &[1.0], 1.0, o, dense(1)).unwrap();
    let mut y = [0.0];
    let e = advance(&mut bdf, &mut sys, 1.0, &mut y).unwrap_err();
    assert!(matches!(e.reason, FailReason::RhsNonFinite(_)), "{e}");
    assert!(e.t <= 0.3 && e.t > 0.0, "failed at {}", e.t);
    // maxncf = 10 step cuts were tried before giving up.
    assert_eq!(bdf.step_solve_fails(), 10);
    assert!(e.stats.newton_conv_fails >= 10);
    assert!((y[0] - (1.0 - e.t)).abs() < 1e-8, "the state at the failure time is returned");
}

/// A non-finite Jacobian is recoverable: the step is cut and J evaluated again (a failed
/// linear setup, CONV_RECVR in CVODE). After three injected failures the run finishes
/// Robertson as accurately as without them.
#[test]
fn non_finite_jacobian_is_recoverable() {
    use crate::integrate::problems::FaultyJacobian;
    let r = read_ref("robertson");
    let clean = run_case(
        "robertson clean",
        &mut Robertson::default(),
        &Robertson::y0(),
        Robertson::T_FINAL,
        opts(1e-6, AbsTol::Scalar(1e-10)),
        dense(3),
        &r,
        None,
    );
    let mut sys = FaultyJacobian::new(Robertson::default(), 3);
    let faulty = run_case(
        "robertson faulty J",
        &mut sys,
        &Robertson::y0(),
        Robertson::T_FINAL,
        opts(1e-6, AbsTol::Scalar(1e-10)),
        dense(3),
        &r,
        None,
    );
    assert_eq!(sys.injected, 3);
    assert!(faulty.stats.newton_conv_fails >= 3, "{:?}", faulty.stats);
    // Within the spread that rounding alone gives this run: with faer's blocked LU and with
    // the unblocked one the clean run has 2.39 and 3.16 correct digits, the faulty 3.70 and 2.34.
    assert!(faulty.scd >= clean.scd - 1.0, "scd {:.2} against {:.2}", faulty.scd, clean.scd);
}

#[test]
fn options_are_validated() {
    let mut sys = Forced::new();
    let bad = |o: BdfOptions| Bdf::new(&mut Forced::new(), 0.0, &[1.0], 1.0, o, dense(1)).err().unwrap();
    assert!(matches!(bad(BdfOptions { max_order: 6, ..BdfOptions::default() }), BdfError::InvalidOption { .. }));
    assert!(matches!(
        bad(BdfOptions { h_min: 1.0, h_max: Some(0.1), ..BdfOptions::default() }),
        BdfError::InvalidOption { .. }
    ));
    assert!(matches!(
        bad(BdfOptions { atol: AbsTol::Vector(vec![1.0, 2.0]), ..BdfOptions::default() }),
        BdfError::InvalidOption { .. }
    ));
    let e = Bdf::new(
        &mut sys,
        0.0,
        &[0.0],
        1.0,
        BdfOptions { atol: AbsTol::Scalar(0.0), ..BdfOptions::default() },
        dense(1),
    );
    assert!(matches!(e.err().unwrap(), BdfError::BadErrorWeight { index: 0, .. }));
}

#[test]
fn too_much_work_is_reported() {
    let mut sys = VanDerPol::default();
    let o = BdfOptions { max_steps: 50, ..BdfOptions::default() };
    let mut bdf = Bdf::new(&mut sys, 0.0, &VanDerPol::y0(), 3000.0, o, dense(2)).unwrap();
    let mut y = [0.0; 2];
    let e = advance(&mut bdf, &mut sys, 3000.0, &mut y).unwrap_err();
    assert_eq!(e.reason, FailReason::TooMuchWork { max_steps: 50 });
    assert_eq!(e.stats.steps, 50);
    assert_eq!(y[0], bdf.core.zn[0], "the state reached is returned");
}

mod identical;
mod stald;
