//! The events of a [`Simulation`]: adding them, and what happens at each root the run loop
//! returns (the actions, the record, the re-initialisation, the pile-up limit).

use super::events::{self, Event, EventRecord};
use super::{RunError, Simulation};
use crate::integrate::roots::{Root, RootFinder};
use crate::integrate::FailReason;
use crate::observe::Observer;

impl Simulation {
    /// Watch `event` from now on: its zeros are located by root finding during the run and
    /// its actions taken there. Events are added before the run starts.
    pub fn add_event(&mut self, event: Event) -> Result<(), RunError> {
        if self.moved {
            return Err(RunError::EventAfterStart { name: event.name });
        }
        event.check_targets(&self.model).map_err(|message| RunError::EventTarget { message })?;
        self.watch(event);
        Ok(())
    }

    /// Add `event` (the run has not started).
    pub(super) fn watch(&mut self, event: Event) {
        self.events.push(event);
        let directions = events::directions(&self.events);
        self.driver.set_roots(RootFinder::new(self.x.len(), directions));
    }

    /// The events that occurred so far, in order.
    pub fn events(&self) -> &[EventRecord] {
        &self.event_log
    }

    /// The event whose `stop` ended the run, if one did.
    pub fn stopped_by(&self) -> Option<&str> {
        self.stopped_by.as_deref()
    }

    /// The actions of the events that occur at `root.t`; `x` holds the state there. An
    /// `observer` gets a row before the actions and one after them when they changed the
    /// state.
    pub(super) fn act_on<'o>(
        &mut self,
        root: &Root,
        mut observer: Option<&mut (dyn Observer + 'o)>,
    ) -> Result<(), RunError> {
        let values = self.driver.roots().map(|r| r.values().to_vec()).unwrap_or_default();
        let mut changed = false;
        let mut any_fired = false;
        let mut first = 0;
        for i in 0..self.events.len() {
            let n = self.events[i].n_roots();
            let signs = &root.signs[first..first + n];
            let fired =
                signs.iter().enumerate().find(|&(k, &s)| s != 0 && self.events[i].occurs(k, &values[first..first + n]));
            first += n;
            let Some((_, &sign)) = fired else { continue };
            if let (Some(o), false) = (observer.as_deref_mut(), any_fired) {
                self.row_now(o, true)?;
            }
            any_fired = true;
            let (stop, change) = self.events[i].act(&mut self.model, root.t, &mut self.x).map_err(|reason| {
                let reason = FailReason::Event(format!("event '{}': {reason}", self.events[i].name));
                let mut e = self.integrator.failure(reason);
                e.t = root.t;
                RunError::Integration(e)
            })?;
            changed |= change;
            let event = &self.events[i];
            if stop && self.stopped_by.is_none() {
                self.stopped_by = Some(event.name.clone());
            }
            let actions = event.actions.iter().map(|a| a.keyword()).collect();
            let record = EventRecord { name: event.name.clone(), t: root.t, sign, actions, values: values.clone() };
            self.event_log.push(record);
            self.check_pile_up(i)?;
        }
        if changed {
            if let Some(o) = observer {
                self.row_now(o, true)?;
            }
        }
        if changed && self.stopped_by.is_none() {
            self.integrator.reinit(root.t, &self.x).map_err(RunError::Integration)?;
            self.driver.restart();
        }
        Ok(())
    }

    /// Events piling up without time advancing end the run with a failure naming the event
    /// (at most [`events::MAX_EVENTS_IN_SPAN`] within [`events::PILE_UP_SPAN`]·max(1, |t|)
    /// seconds).
    fn check_pile_up(&self, event: usize) -> Result<(), RunError> {
        let log = &self.event_log;
        let Some(last) = log.last() else { return Ok(()) };
        if log.len() <= events::MAX_EVENTS_IN_SPAN {
            return Ok(());
        }
        let first = &log[log.len() - 1 - events::MAX_EVENTS_IN_SPAN];
        let span = events::PILE_UP_SPAN * last.t.abs().max(1.0);
        if (last.t - first.t).abs() > span {
            return Ok(());
        }
        let name = &self.events[event].name;
        let reason = FailReason::Event(format!(
            "event '{name}' and others occurred {} times within {span:e} s: events pile up without time advancing \
             (at most {} within {:e}·max(1, |t|) s)",
            events::MAX_EVENTS_IN_SPAN + 1,
            events::MAX_EVENTS_IN_SPAN,
            events::PILE_UP_SPAN
        ));
        let mut e = self.integrator.failure(reason);
        e.t = last.t;
        Err(RunError::Integration(e))
    }
}
