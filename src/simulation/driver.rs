//! The one run loop every method shares: step until an output time is passed, then
//! interpolate; between steps, the root search of the events, the step limit between two
//! output times and the interrupt flag. It follows `CVode`'s loop (CVODE 6.4.1,
//! `src/cvode/cvode.c`): the stop time is the integrator's own, a root inside the last step is
//! returned before the output times after it, and a step's roots are searched over the whole
//! step (`CV_ONE_STEP`), so neither the roots nor the steps depend on the output times.

use crate::integrate::roots::{AsOde, Root, RootError, RootFinder, RootFunctions};
use crate::integrate::{stop_requested, FailReason, IntegrationError, Integrator, StopFlag};

/// Where [`Driver::advance`] stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Reached {
    /// The output time asked for; the state there is in `y`.
    Time,
    /// A root of the event functions at or before the output time; the state at the root is
    /// in `y`.
    Root(Root),
    /// After a step, because the caller's `pause` asked (a checkpoint is due); `y` is left
    /// as it was. Calling again with the same output time goes on as if there had been no
    /// pause.
    Paused,
}

/// The loop's own state between calls: the stop flag, and the root search with a root it
/// found past the output time asked for (returned by a later call).
#[derive(Default)]
pub struct Driver {
    stop: Option<StopFlag>,
    roots: Option<RootFinder>,
    pending: Option<Root>,
    /// Steps taken toward the current output time (for `MaxSteps`), kept over a pause.
    steps: u64,
    /// The last call returned [`Reached::Paused`].
    paused: bool,
}

/// The root search's memory, a root found past the last output time, and the steps toward
/// the current one.
impl crate::checkpoint::Persist for Driver {
    fn save(&self) -> crate::checkpoint::Value {
        use crate::checkpoint::Value;
        let pending = self.pending.as_ref().map_or(Value::None, |r| {
            Value::Some(Box::new(Value::Record(vec![("t".into(), r.t.save()), ("signs".into(), r.signs.save())])))
        });
        Value::Record(vec![
            ("roots".into(), self.roots.save()),
            ("pending".into(), pending),
            ("steps".into(), self.steps.save()),
            ("paused".into(), self.paused.save()),
        ])
    }

    fn load(&mut self, v: &crate::checkpoint::Value) -> Result<(), crate::checkpoint::PersistError> {
        use crate::checkpoint::{persist::Fields, PersistError, Value};
        let mut f = Fields::of(v, &["roots", "pending", "steps", "paused"])?;
        f.load_into(&mut self.roots)?;
        let (name, pending) = f.next_value();
        self.pending = match pending {
            Value::None => None,
            Value::Some(root) => {
                let functions = self.roots.as_ref().map_or(0, |r| r.n_functions());
                let mut r = Root { t: 0.0, signs: vec![0; functions] };
                let mut parts = Fields::of(root, &["t", "signs"]).map_err(|e| e.within(name))?;
                parts.load_into(&mut r.t).map_err(|e| e.within(name))?;
                parts.load_into(&mut r.signs).map_err(|e| e.within(name))?;
                Some(r)
            }
            _ => return Err(PersistError::new("expected an optional root").within(name)),
        };
        f.load_into(&mut self.steps)?;
        f.load_into(&mut self.paused)
    }
}

impl Driver {
    /// A loop without events.
    pub fn new() -> Self {
        Driver::default()
    }

    /// Watch event functions with `finder` (built for their number and directions).
    pub fn set_roots(&mut self, finder: RootFinder) {
        self.roots = Some(finder);
        self.pending = None;
    }

    /// A flag another thread (a signal handler) may set: the loop then ends with
    /// [`FailReason::Interrupted`] after the step it is taking.
    pub fn set_stop_flag(&mut self, flag: StopFlag) {
        self.stop = Some(flag);
    }

    /// Whether the stop flag is set.
    pub fn stop_requested(&self) -> bool {
        stop_requested(&self.stop)
    }

    /// The root search, when there are events.
    pub fn roots(&self) -> Option<&RootFinder> {
        self.roots.as_ref()
    }

    /// The integrator was re-initialised (a state reset at an event): the search starts
    /// again at its new point (`cvRcheck1` after `CVodeReInit`), and no root is pending.
    pub fn restart(&mut self) {
        self.pending = None;
        self.paused = false;
        if let Some(r) = &mut self.roots {
            r.restart();
        }
    }

    /// Advance `integ` so that the state at `tout` (clamped to its stop time) is known, and
    /// write it into `y`, unless a root of `g` comes first (then the state at the root).
    /// `g` must be given exactly when the driver was built with roots. After each step,
    /// `pause` (when given) is asked with the time reached whether to return
    /// [`Reached::Paused`] there.
    pub fn advance<'g, S: AsOde + ?Sized>(
        &mut self,
        integ: &mut dyn Integrator,
        sys: &mut S,
        mut g: Option<&mut (dyn RootFunctions<S> + 'g)>,
        tout: f64,
        y: &mut [f64],
        mut pause: Option<&mut dyn FnMut(f64) -> bool>,
    ) -> Result<Reached, IntegrationError> {
        let tstop = integ.stop_time();
        let dir = if tstop >= integ.t() { 1.0 } else { -1.0 };
        let tout = if dir * (tout - tstop) > 0.0 { tstop } else { tout };
        if !integ.started() {
            if tout == integ.t() && self.roots.is_none() {
                integ.state(y);
                return Ok(Reached::Time);
            }
            integ.start(sys.as_ode())?;
        }
        if let (Some(finder), Some(g)) = (&mut self.roots, g.as_deref_mut()) {
            if !finder.started() {
                finder.start(integ, sys, g).map_err(|e| event_failure(integ, e))?;
            }
        }
        let max_steps = integ.max_steps();
        let mut steps = if std::mem::take(&mut self.paused) { self.steps } else { 0 };
        loop {
            if let Some(root) = self.next_root(integ, sys, g.as_deref_mut())? {
                if dir * (root.t - tout) <= 0.0 {
                    y.copy_from_slice(self.roots.as_ref().map_or(&[][..], |r| r.state()));
                    return Ok(Reached::Root(root));
                }
                self.pending = Some(root);
            }
            if integ.reached(tout) {
                integ.interpolate(sys.as_ode(), tout, y)?;
                return Ok(Reached::Time);
            }
            if max_steps > 0 && steps >= max_steps {
                integ.state(y);
                return Err(integ.failure(FailReason::TooMuchWork { max_steps }));
            }
            if let Err(e) = integ.step(sys.as_ode()) {
                integ.state(y);
                return Err(e);
            }
            steps += 1;
            if pause.as_mut().is_some_and(|p| p(integ.t())) {
                (self.steps, self.paused) = (steps, true);
                return Ok(Reached::Paused);
            }
            if stop_requested(&self.stop) {
                integ.state(y);
                return Err(integ.failure(FailReason::Interrupted));
            }
        }
    }

    /// The pending root, or the next one in the last step.
    fn next_root<'g, S: AsOde + ?Sized>(
        &mut self,
        integ: &mut dyn Integrator,
        sys: &mut S,
        g: Option<&mut (dyn RootFunctions<S> + 'g)>,
    ) -> Result<Option<Root>, IntegrationError> {
        if let Some(root) = self.pending.take() {
            return Ok(Some(root));
        }
        match (&mut self.roots, g) {
            (Some(finder), Some(g)) => finder.next_root(integ, sys, g).map_err(|e| event_failure(integ, e)),
            _ => Ok(None),
        }
    }
}

fn event_failure(integ: &dyn Integrator, e: RootError) -> IntegrationError {
    match e {
        RootError::Integration(e) => *e,
        e => integ.failure(FailReason::Event(e.to_string())),
    }
}

/// One call of the loop without events or a stop flag: advance `integ` to `tout` and write
/// the state there into `y` (tests, benches, and embedders driving an integrator directly).
pub fn advance(
    integ: &mut dyn Integrator,
    sys: &mut dyn crate::integrate::OdeSystem,
    tout: f64,
    y: &mut [f64],
) -> Result<(), IntegrationError> {
    Driver::new().advance::<dyn crate::integrate::OdeSystem>(integ, sys, None, tout, y, None).map(|_| ())
}
