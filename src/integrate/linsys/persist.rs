//! Checkpoints of the linear system: the reuse state, the kept J (and its dense copy), the
//! Jacobi preconditioner, a solver's history and the counters are saved; the factorization
//! of `I − γ_p J` is rebuilt from them on restore.

use super::{ConvFail, Linear, LinearStats, LinearSystem, Precon};
use crate::checkpoint::persist::Fields;
use crate::checkpoint::{Persist, PersistError, Value};
use crate::integrate::OdeSystem;
use crate::linalg::{LinearSolver, LinearSolverStats};

crate::persist_enum!(ConvFail { NoFailures, BadJ, Other });

/// `a + sign·b`, counter by counter (wrapping: a base may be "negative").
pub(super) fn add_solver_stats(a: LinearSolverStats, b: LinearSolverStats, sign: i64) -> LinearSolverStats {
    let f = |x: u64, y: u64| if sign > 0 { x.wrapping_add(y) } else { x.wrapping_sub(y) };
    LinearSolverStats {
        factorizations: f(a.factorizations, b.factorizations),
        solves: f(a.solves, b.solves),
        iterations: f(a.iterations, b.iterations),
        conv_fails: f(a.conv_fails, b.conv_fails),
        prec_solves: f(a.prec_solves, b.prec_solves),
    }
}

crate::persist_fields!(LinearStats {
    jac_evals,
    setups,
    rhs_evals_dq,
    lin_iters,
    lin_conv_fails,
    prec_solves,
    prec_evals,
    jtimes_evals,
    bad_j_retries
});
crate::persist_fields!(LinearSolverStats { factorizations, solves, iterations, conv_fails, prec_solves });

/// The reuse state, the kept J (and its dense copy), the Jacobi preconditioner and the
/// counters; the factorization itself is rebuilt from J and γ_p on load.
impl Persist for LinearSystem {
    fn save(&self) -> Value {
        let dense = self.jac.dense.as_ref().map(|d| d.as_slice().to_vec());
        let jacobi = match &self.linear {
            Linear::Spgmr { precond: Precon::Jacobi(j), .. } => Some((j.pinv.clone(), j.warned)),
            _ => None,
        };
        let history = match &self.linear {
            Linear::Direct(s) | Linear::Spgmr { precond: Precon::Solver(s), .. } => s.save_history(),
            _ => Value::empty(),
        };
        Value::Record(vec![
            ("gammap".into(), self.gammap.save()),
            ("nstlp".into(), self.nstlp.save()),
            ("nstlj".into(), self.nstlj.save()),
            ("jcur".into(), self.jcur.save()),
            ("factored".into(), self.factored.save()),
            ("stats".into(), self.stats.save()),
            ("jacobian".into(), self.jac.values.save()),
            ("dense".into(), dense.map_or(Value::None, |d| Value::Some(Box::new(Value::F64s(d))))),
            (
                "jacobi".into(),
                jacobi.map_or(Value::None, |(p, w)| {
                    Value::Some(Box::new(Value::Record(vec![("pinv".into(), p.save()), ("warned".into(), w.save())])))
                }),
            ),
            ("solver".into(), history),
            ("solver_stats".into(), self.solver_stats().save()),
        ])
    }

    fn load(&mut self, v: &Value) -> Result<(), PersistError> {
        let names = [
            "gammap",
            "nstlp",
            "nstlj",
            "jcur",
            "factored",
            "stats",
            "jacobian",
            "dense",
            "jacobi",
            "solver",
            "solver_stats",
        ];
        let mut f = Fields::of(v, &names)?;
        f.load_into(&mut self.gammap)?;
        f.load_into(&mut self.nstlp)?;
        f.load_into(&mut self.nstlj)?;
        f.load_into(&mut self.jcur)?;
        f.load_into(&mut self.factored)?;
        f.load_into(&mut self.stats)?;
        f.load_into(&mut self.jac.values)?;
        let (name, x) = f.next_value();
        match (x, self.jac.dense.as_mut()) {
            (Value::None, None) => {}
            (Value::Some(d), Some(dense)) => dense.as_mut_slice().load(d).map_err(|e| e.within(name))?,
            _ => return Err(PersistError::new("a dense Jacobian in one run only").within(name)),
        }
        let (name, x) = f.next_value();
        let jacobi = match &mut self.linear {
            Linear::Spgmr { precond: Precon::Jacobi(j), .. } => Some(j),
            _ => None,
        };
        match (x, jacobi) {
            (Value::None, None) => {}
            (Value::Some(inner), Some(j)) => {
                let mut parts = Fields::of(inner, &["pinv", "warned"]).map_err(|e| e.within(name))?;
                parts.load_into(&mut j.pinv).map_err(|e| e.within(name))?;
                parts.load_into(&mut j.warned).map_err(|e| e.within(name))?;
            }
            _ => return Err(PersistError::new("a Jacobi preconditioner in one run only").within(name)),
        }
        let (name, x) = f.next_value();
        match self.structured_solver() {
            Some(s) => s.load_history(x).map_err(|e| e.within(name))?,
            None => Fields::of(x, &[]).map(|_| ()).map_err(|e| e.within(name))?,
        }
        let mut solver_stats = LinearSolverStats::default();
        f.load_into(&mut solver_stats)?;
        self.pending_solver_stats = Some(solver_stats);
        Ok(())
    }
}

impl LinearSystem {
    /// After [`Persist::load`] (the integrators' restore): factorize the kept matrix again.
    pub fn after_load(&mut self, sys: &dyn OdeSystem) -> Result<(), PersistError> {
        let stats = self.pending_solver_stats.take().unwrap_or_default();
        self.refactor(sys, stats)
    }

    /// The solver behind `M` or the preconditioner, if there is one.
    fn structured_solver(&mut self) -> Option<&mut Box<dyn LinearSolver>> {
        match &mut self.linear {
            Linear::Direct(s) | Linear::Spgmr { precond: Precon::Solver(s), .. } => Some(s),
            _ => None,
        }
    }

    /// After [`Persist::load`]: factorize `I − γ_p J` again from the restored J, so that
    /// the next solve is the one the saved run made. The solver's counters are not moved by
    /// this factorization.
    fn refactor(&mut self, sys: &dyn OdeSystem, solver_stats: LinearSolverStats) -> Result<(), PersistError> {
        let structure = sys.structure();
        let (factored, gammap) = (self.factored, self.gammap);
        let view = self.jac.view(structure);
        let live = match &mut self.linear {
            Linear::Direct(s) | Linear::Spgmr { precond: Precon::Solver(s), .. } => {
                if factored {
                    s.factorize(gammap, &view).map_err(|e| PersistError::new(format!("refactorization: {e}")))?;
                }
                s.stats()
            }
            _ => LinearSolverStats::default(),
        };
        self.solver_stats_base = if matches!(self.linear, Linear::Direct(_)) {
            add_solver_stats(solver_stats, live, -1)
        } else {
            LinearSolverStats::default()
        };
        Ok(())
    }
}
