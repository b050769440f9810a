//! Root finding during integration: the zeros of event functions g(t, y) located on the
//! interpolant of each step, as CVODE 6.4.1 does it (`src/cvode/cvode.c`: `cvRcheck1`,
//! `cvRcheck2`, `cvRcheck3` and `cvRootfind`, the Illinois variant of the secant method of
//! Hiebert and Shampine, SAND80-0180). The search needs only what every [`Integrator`] gives:
//! the state anywhere inside the last step and a nudge along the derivative, so BDF, the
//! Runge–Kutta family and `BackwardEuler_i` share it. It runs with CVODE's `CV_ONE_STEP`
//! semantics: each step is searched whole, so the roots found do not depend on the output
//! times.

use super::{IntegrationError, Integrator, OdeSystem};

/// CVODE's `HUNDRED`: the root tolerance is 100·uround·(|t| + |h|) (`cvRcheck3`).
const TTOL_FACTOR: f64 = 100.0;

/// The system an integrator steps, seen as the `dyn OdeSystem` its methods take: the
/// model itself (sized) or a trait object, so the search is generic over both.
pub trait AsOde {
    /// `self` as the integrators take it.
    fn as_ode(&mut self) -> &mut dyn OdeSystem;
}

impl<T: OdeSystem> AsOde for T {
    fn as_ode(&mut self) -> &mut dyn OdeSystem {
        self
    }
}

impl AsOde for dyn OdeSystem + '_ {
    fn as_ode(&mut self) -> &mut dyn OdeSystem {
        self
    }
}

/// The event functions g(t, y) a root search watches.
pub trait RootFunctions<S: ?Sized> {
    /// g(t, y) into `g` (one value per function the finder was built for); `sys` is the model, for outputs the functions read.
    fn eval(&mut self, sys: &mut S, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), RootError>;
    /// Function `i`'s name, for errors.
    fn name(&self, i: usize) -> String {
        format!("event function {i}")
    }
}

/// Which crossings of a function count (`CVodeSetRootDirection`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Both directions (CVODE's 0).
    Either,
    /// g increasing through zero (CVODE's +1).
    Rising,
    /// g decreasing through zero (CVODE's −1).
    Falling,
}

impl Direction {
    fn sign(self) -> f64 {
        match self {
            Direction::Either => 0.0,
            Direction::Rising => 1.0,
            Direction::Falling => -1.0,
        }
    }
}

/// Why a root search stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum RootError {
    /// An event function gave a value that is not finite (CVODE's `CV_RTFUNC_FAIL`).
    NonFinite {
        /// The event function's name.
        function: String,
        /// Where it was evaluated.
        t: f64,
    },
    /// Two zeros closer than the time tolerance (CVODE's `CLOSERT`, an illegal input there).
    CloseRoots {
        /// The event function's name.
        function: String,
        /// The time of the last root.
        t: f64,
    },
    /// The integrator's interpolation failed (an RHS evaluation of the Hermite interpolant).
    Integration(Box<IntegrationError>),
}

impl std::fmt::Display for RootError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RootError::NonFinite { function, t } => write!(f, "'{function}' is not finite at t = {t}"),
            RootError::CloseRoots { function, t } => {
                write!(f, "two zeros of '{function}' closer than the root tolerance at t = {t}")
            }
            RootError::Integration(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RootError {}

/// A root located in the last step.
#[derive(Clone, Debug, PartialEq)]
pub struct Root {
    /// The located time (CVODE's `trout`: the end of the final bracket, within the tolerance).
    pub t: f64,
    /// For each function: +1 it rose through zero there, −1 it fell, 0 no root
    /// (`CVodeGetRootInfo`).
    pub signs: Vec<i32>,
}

/// What the search keeps between steps (CVODE's root-finding memory).
#[derive(Clone, Debug)]
pub struct RootFinder {
    direction: Vec<Direction>,
    active: Vec<bool>,
    iroots: Vec<i32>,
    glo: Vec<f64>,
    ghi: Vec<f64>,
    grout: Vec<f64>,
    tlo: f64,
    thi: f64,
    trout: f64,
    ttol: f64,
    /// The last return was a root (CVODE's `irfnd`).
    irfnd: bool,
    /// The last time returned to the caller (CVODE's `tretlast`): a root or the step's end.
    tretlast: f64,
    /// Evaluations of g (CVODE's `nge`, `CVodeGetNumGEvals`).
    pub evals: u64,
    y: Vec<f64>,
    started: bool,
}

// The directions come from the events; the rest is the search's memory between steps.
crate::persist_fields!(RootFinder {
    active,
    iroots,
    glo,
    ghi,
    grout,
    tlo,
    thi,
    trout,
    ttol,
    irfnd,
    tretlast,
    evals,
    y,
    started
});

impl RootFinder {
    /// The number of root functions.
    pub fn n_functions(&self) -> usize {
        self.direction.len()
    }

    /// A finder for `direction.len()` functions over `n` states.
    pub fn new(n: usize, direction: Vec<Direction>) -> Self {
        let m = direction.len();
        RootFinder {
            active: vec![true; m],
            iroots: vec![0; m],
            glo: vec![0.0; m],
            ghi: vec![0.0; m],
            grout: vec![0.0; m],
            direction,
            tlo: 0.0,
            thi: 0.0,
            trout: 0.0,
            ttol: 0.0,
            irfnd: false,
            tretlast: 0.0,
            evals: 0,
            y: vec![0.0; n],
            started: false,
        }
    }

    /// The number of functions watched.
    pub fn len(&self) -> usize {
        self.direction.len()
    }

    /// Whether no function is watched.
    pub fn is_empty(&self) -> bool {
        self.direction.is_empty()
    }

    /// The functions' values at the last root returned (or at the end of the last search).
    pub fn values(&self) -> &[f64] {
        &self.glo
    }

    /// The state at the last root returned.
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// Start (again) at the integrator's current point, once it has its first step size:
    /// `cvRcheck1`. Functions exactly zero there, and still zero a small step on, are left out
    /// until they move away from zero. Called at the start and after every re-initialisation.
    pub fn start<S: AsOde + ?Sized>(
        &mut self,
        integ: &mut dyn Integrator,
        sys: &mut S,
        g: &mut dyn RootFunctions<S>,
    ) -> Result<(), RootError> {
        self.iroots.fill(0);
        self.active.fill(true);
        self.irfnd = false;
        let (t, h) = (integ.t(), integ.h());
        self.tlo = t;
        self.tretlast = t;
        self.ttol = (t.abs() + h.abs()) * f64::EPSILON * TTOL_FACTOR;
        integ.state(&mut self.y);
        self.eval(g, sys, t, Side::Lo)?;
        self.started = true;
        let mut zroot = false;
        for i in 0..self.len() {
            if self.glo[i].abs() == 0.0 {
                zroot = true;
                self.active[i] = false;
            }
        }
        if !zroot {
            return Ok(());
        }
        // cvRcheck1: y(t0) + hratio·zn[1] with hratio = max(ttol/|h|, 0.1).
        let hratio = (self.ttol / h.abs()).max(0.1);
        let tplus = t + hratio * h;
        integ.nudge(sys.as_ode(), &mut self.y, hratio * h).map_err(|e| RootError::Integration(Box::new(e)))?;
        self.eval(g, sys, tplus, Side::Hi)?;
        for i in 0..self.len() {
            if !self.active[i] && self.ghi[i].abs() != 0.0 {
                self.active[i] = true;
                self.glo[i] = self.ghi[i];
            }
        }
        Ok(())
    }

    /// Whether [`RootFinder::start`] has run since construction or the last restart.
    pub fn started(&self) -> bool {
        self.started
    }

    /// After a re-initialisation of the integrator: the next search starts with
    /// [`RootFinder::start`] at its new point (`cvRcheck1` after `CVodeReInit`).
    pub fn restart(&mut self) {
        self.started = false;
    }

    /// After the integrator took a step, or after a root was returned: the next root in the
    /// step, if any (CVode's stop tests: `cvRcheck2` after a root return, then `cvRcheck3`
    /// over the rest of the step). `Ok(None)` when the step holds no further root.
    pub fn next_root<S: AsOde + ?Sized>(
        &mut self,
        integ: &mut dyn Integrator,
        sys: &mut S,
        g: &mut dyn RootFunctions<S>,
    ) -> Result<Option<Root>, RootError> {
        let (tn, h) = (integ.t(), integ.h());
        if self.irfnd && self.check_after_root(integ, sys, g)? {
            self.tretlast = self.tlo;
            return Ok(Some(Root { t: self.tlo, signs: self.iroots.clone() }));
        }
        let troundoff = TTOL_FACTOR * f64::EPSILON * (tn.abs() + h.abs());
        if (tn - self.tretlast).abs() <= troundoff {
            return Ok(None);
        }
        if self.search_step(integ, sys, g, tn, h)? {
            self.irfnd = true;
            self.tretlast = self.tlo;
            Ok(Some(Root { t: self.tlo, signs: self.iroots.clone() }))
        } else {
            self.irfnd = false;
            self.tretlast = tn;
            Ok(None)
        }
    }

    /// `cvRcheck2`: a zero at the last root `tlo` is looked at again a small step on; a
    /// function still zero there is a new root (or, if it was one at `tlo` too, two close
    /// roots).
    fn check_after_root<S: AsOde + ?Sized>(
        &mut self,
        integ: &mut dyn Integrator,
        sys: &mut S,
        g: &mut dyn RootFunctions<S>,
    ) -> Result<bool, RootError> {
        let tlo = self.tlo;
        self.interpolate(integ, sys, tlo)?;
        self.eval(g, sys, tlo, Side::Lo)?;
        self.iroots.fill(0);
        let mut zroot = false;
        for i in 0..self.len() {
            if self.active[i] && self.glo[i].abs() == 0.0 {
                zroot = true;
                self.iroots[i] = 1;
            }
        }
        if !zroot {
            return Ok(false);
        }
        let (tn, h) = (integ.t(), integ.h());
        self.ttol = (tn.abs() + h.abs()) * f64::EPSILON * TTOL_FACTOR;
        let smallh = if h > 0.0 { self.ttol } else { -self.ttol };
        let tplus = tlo + smallh;
        if (tplus - tn) * h >= 0.0 {
            integ.nudge(sys.as_ode(), &mut self.y, smallh).map_err(|e| RootError::Integration(Box::new(e)))?;
        } else {
            self.interpolate(integ, sys, tplus)?;
        }
        self.eval(g, sys, tplus, Side::Hi)?;
        let mut zroot = false;
        for i in 0..self.len() {
            if !self.active[i] {
                continue;
            }
            if self.ghi[i].abs() == 0.0 {
                if self.iroots[i] == 1 {
                    return Err(RootError::CloseRoots { function: g.name(i), t: tlo });
                }
                zroot = true;
                self.iroots[i] = 1;
            } else if self.iroots[i] == 1 {
                self.glo[i] = self.ghi[i];
            }
        }
        Ok(zroot)
    }

    /// `cvRcheck3` with `CV_ONE_STEP`: search (tlo, tn] for the first root.
    fn search_step<S: AsOde + ?Sized>(
        &mut self,
        integ: &mut dyn Integrator,
        sys: &mut S,
        g: &mut dyn RootFunctions<S>,
        tn: f64,
        h: f64,
    ) -> Result<bool, RootError> {
        self.thi = tn;
        integ.state(&mut self.y);
        self.eval(g, sys, tn, Side::Hi)?;
        // Most steps cross nothing: every function is active and keeps its nonzero sign,
        // `cvRootfind` finds nothing and the bracket moves on to tn. The same result as the
        // search below, without it (`grout` and `trout` are written before they are read
        // again).
        let signs_kept = self.ghi.iter().zip(&self.glo).zip(&self.active).all(|((&hi, &lo), &a)| a && hi * lo > 0.0);
        if signs_kept {
            self.tlo = tn;
            std::mem::swap(&mut self.glo, &mut self.ghi);
            return Ok(false);
        }
        self.ttol = (tn.abs() + h.abs()) * f64::EPSILON * TTOL_FACTOR;
        let found = self.rootfind(integ, sys, g)?;
        for i in 0..self.len() {
            if !self.active[i] && self.grout[i] != 0.0 {
                self.active[i] = true;
            }
        }
        self.tlo = self.trout;
        self.glo.copy_from_slice(&self.grout);
        if found {
            let t = self.trout;
            self.interpolate(integ, sys, t)?;
        }
        Ok(found)
    }

    /// Whether function `i` changes sign between `glo` and `values`, in a direction it
    /// watches, and the fraction of the bracket on the high side (`cvRootfind`'s gfrac).
    fn crossing(&self, i: usize, value: f64) -> Option<f64> {
        let (lo, dir) = (self.glo[i], self.direction[i].sign());
        (lo * value < 0.0 && dir * lo <= 0.0).then(|| (value / (value - lo)).abs())
    }

    /// The function of the largest `gfrac` among those that change sign, and whether some
    /// watched function is exactly zero at `values`.
    fn scan(&self, side: Side) -> (Option<usize>, bool) {
        let values = match side {
            Side::Lo => &self.glo,
            Side::Hi => &self.ghi,
            Side::Rout => &self.grout,
        };
        let (mut imax, mut maxfrac, mut zroot) = (None, 0.0, false);
        for (i, &v) in values.iter().enumerate() {
            if !self.active[i] {
                continue;
            }
            if v.abs() == 0.0 {
                zroot |= self.direction[i].sign() * self.glo[i] <= 0.0;
            } else if let Some(frac) = self.crossing(i, v) {
                if frac > maxfrac {
                    maxfrac = frac;
                    imax = Some(i);
                }
            }
        }
        (imax, zroot)
    }

    /// `cvRootfind`: the Illinois search of (tlo, thi]; the root closest to tlo.
    fn rootfind<S: AsOde + ?Sized>(
        &mut self,
        integ: &mut dyn Integrator,
        sys: &mut S,
        g: &mut dyn RootFunctions<S>,
    ) -> Result<bool, RootError> {
        let (first, zroot) = self.scan(Side::Hi);
        let Some(mut imax) = first else {
            self.trout = self.thi;
            self.grout.copy_from_slice(&self.ghi);
            if !zroot {
                return Ok(false);
            }
            self.set_iroots(false);
            return Ok(true);
        };
        // CVODE's side: 1 the low half of the bracket kept the sign change, 2 the high half.
        let (mut alph, mut side, mut sideprev) = (1.0, 0i8, -1i8);
        loop {
            if (self.thi - self.tlo).abs() <= self.ttol {
                break;
            }
            // Illinois: the weight doubles (high side twice) or halves (low side twice).
            alph = if sideprev == side {
                if side == 2 {
                    alph * 2.0
                } else {
                    alph * 0.5
                }
            } else {
                1.0
            };
            let (tlo, thi, ttol) = (self.tlo, self.thi, self.ttol);
            let mut tmid = thi - (thi - tlo) * self.ghi[imax] / (self.ghi[imax] - alph * self.glo[imax]);
            // Too close to an end: moved inward by a fraction between 0.1 and 0.5.
            let inward = || {
                let fracint = (thi - tlo).abs() / ttol;
                if fracint > 5.0 {
                    0.1
                } else {
                    0.5 / fracint
                }
            };
            if (tmid - tlo).abs() < 0.5 * ttol {
                tmid = tlo + inward() * (thi - tlo);
            }
            if (thi - tmid).abs() < 0.5 * ttol {
                tmid = thi - inward() * (thi - tlo);
            }
            self.interpolate(integ, sys, tmid)?;
            self.eval(g, sys, tmid, Side::Rout)?;
            sideprev = side;
            let (next, zroot) = self.scan(Side::Rout);
            if let Some(i) = next {
                // The sign change is in (tlo, tmid).
                imax = i;
                self.thi = tmid;
                self.ghi.copy_from_slice(&self.grout);
                side = 1;
                if (self.thi - self.tlo).abs() <= self.ttol {
                    break;
                }
                continue;
            }
            if zroot {
                self.thi = tmid;
                self.ghi.copy_from_slice(&self.grout);
                break;
            }
            // The sign change is in (tmid, thi).
            self.tlo = tmid;
            self.glo.copy_from_slice(&self.grout);
            side = 2;
            if (self.thi - self.tlo).abs() <= self.ttol {
                break;
            }
        }
        self.trout = self.thi;
        self.grout.copy_from_slice(&self.ghi);
        self.set_iroots(true);
        Ok(true)
    }

    /// CVODE's iroots at the end of a search: ±1 for a zero at trout or (`bracket`) a sign
    /// change across the final bracket, in a watched direction.
    fn set_iroots(&mut self, bracket: bool) {
        for i in 0..self.len() {
            self.iroots[i] = 0;
            if !self.active[i] {
                continue;
            }
            let (lo, hi, dir) = (self.glo[i], self.ghi[i], self.direction[i].sign());
            let watched = dir * lo <= 0.0;
            if (hi.abs() == 0.0 && watched) || (bracket && lo * hi < 0.0 && watched) {
                self.iroots[i] = if lo > 0.0 { -1 } else { 1 };
            }
        }
    }

    fn interpolate<S: AsOde + ?Sized>(
        &mut self,
        integ: &mut dyn Integrator,
        sys: &mut S,
        t: f64,
    ) -> Result<(), RootError> {
        integ.interpolate(sys.as_ode(), t, &mut self.y).map_err(|e| RootError::Integration(Box::new(e)))
    }

    fn eval<S: ?Sized>(
        &mut self,
        g: &mut dyn RootFunctions<S>,
        sys: &mut S,
        t: f64,
        side: Side,
    ) -> Result<(), RootError> {
        let out = match side {
            Side::Lo => &mut self.glo,
            Side::Hi => &mut self.ghi,
            Side::Rout => &mut self.grout,
        };
        self.evals += 1;
        g.eval(sys, t, &self.y, out)?;
        match out.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(RootError::NonFinite { function: g.name(i), t }),
            None => Ok(()),
        }
    }
}

#[derive(Clone, Copy)]
enum Side {
    Lo,
    Hi,
    Rout,
}
