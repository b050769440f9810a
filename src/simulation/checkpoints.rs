//! Checkpoints of a [`Simulation`]: taking one, restoring one into a simulation built from
//! the same configuration, and the sink a run hands them to (see [`crate::checkpoint`]).

use super::{RunError, Simulation};
use crate::checkpoint::{Checkpoint, CheckpointError, Persist, RunState, FHSIM_VERSION};
use crate::integrate::FailReason;
use crate::observe::Observer;

/// Where a run's checkpoints go (`fhsim run --checkpoint`): asked after every step whether
/// one is due, and handed each one taken.
pub trait CheckpointSink {
    /// Whether to take a checkpoint after the step that reached `t` (called once per step;
    /// also true when the run is to stop, so that the stop keeps its checkpoint).
    fn due(&mut self, t: f64) -> bool;

    /// Keep `checkpoint`. Every output row it counts has been flushed to the writers.
    fn store(&mut self, checkpoint: &Checkpoint) -> std::io::Result<()>;
}

impl Simulation {
    /// The hash of the resolved configuration, positions in the file left out: a checkpoint
    /// is restored only into a simulation of the same hash.
    pub fn model_hash(&self) -> [u8; 32] {
        self.model_hash
    }

    /// Everything the rest of the run depends on, at the last step taken. Its output
    /// positions are empty: a run with checkpoints ([`Simulation::run_with_checkpoints`])
    /// fills them from its observers.
    pub fn checkpoint(&self) -> Checkpoint {
        let state = RunState {
            t: self.t,
            x: self.x.clone(),
            moved: self.moved,
            stopped_by: self.stopped_by.clone(),
            event_log: self.event_log.clone(),
            integrator: self.integrator.save_state(),
            driver: self.driver.save(),
            model: self.model.save(),
            outputs: Vec::new(),
        };
        Checkpoint { fhsim_version: FHSIM_VERSION.into(), model_hash: self.model_hash, state }
    }

    /// Continue from `checkpoint`, taken from a simulation of the same configuration (and
    /// with the same events added in code): afterwards this simulation is the saved one, and
    /// runs on to the same bits. Checked first: the fhsim version and the model hash. After
    /// an error past those checks the simulation is unusable; build a fresh one.
    pub fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), CheckpointError> {
        if checkpoint.fhsim_version != FHSIM_VERSION {
            return Err(CheckpointError::Version {
                found: checkpoint.fhsim_version.clone(),
                expected: FHSIM_VERSION.into(),
            });
        }
        checkpoint.check_model(&self.model_hash)?;
        let s = &checkpoint.state;
        if s.x.len() != self.x.len() {
            let reason = format!("{} states where this model has {}", s.x.len(), self.x.len());
            return Err(crate::checkpoint::PersistError::new(reason).within("x").into());
        }
        self.model.load(&s.model).map_err(|e| e.within("model"))?;
        self.driver.load(&s.driver).map_err(|e| e.within("driver"))?;
        self.integrator.restore_state(&mut self.model, &s.integrator).map_err(|e| e.within("integrator"))?;
        self.t = s.t;
        self.x.copy_from_slice(&s.x);
        self.moved = s.moved;
        self.stopped_by = s.stopped_by.clone();
        self.event_log = s.event_log.clone();
        Ok(())
    }

    /// A checkpoint with the observers' positions, handed to `sink`; then the run stops if
    /// the stop flag is set.
    pub(super) fn take_checkpoint(
        &mut self,
        sink: &mut dyn CheckpointSink,
        observer: &mut dyn Observer,
    ) -> Result<(), RunError> {
        let mut checkpoint = self.checkpoint();
        observer.sync(&mut checkpoint.state.outputs)?;
        let t = self.integrator.t();
        sink.store(&checkpoint).map_err(|source| RunError::Checkpoint { t, source })?;
        if self.driver.stop_requested() {
            let mut e = self.integrator.failure(FailReason::Interrupted);
            e.stats.root_evals = self.driver.roots().map_or(0, |r| r.evals);
            return Err(RunError::Integration(e));
        }
        Ok(())
    }
}
