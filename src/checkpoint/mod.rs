//! Checkpoints: everything the rest of a run depends on, saved between two steps so that a
//! run resumed from one is the run that never stopped, to the bit.
//!
//! A [`Checkpoint`] holds the simulation's time and state, the integrator's whole history
//! (each integrator saves it through [`crate::integrate::Integrator::save_state`]), the
//! root search, the events that occurred, what objects changed inside themselves during the
//! run (a parted line end, a parameter an event set), and where each output file stands.
//! It is serde-serialisable; [`Checkpoint::to_bytes`] and [`Checkpoint::from_bytes`] give
//! its file format, which `docs/checkpoints.md` documents:
//!
//! | bytes | what |
//! |---|---|
//! | 8 | the magic `FHSIMCKP` |
//! | 4 | the format version, little-endian ([`FORMAT_VERSION`]) |
//! | 4 + k | the fhsim version that wrote it: its length, then its UTF-8 text |
//! | 32 | the model hash ([`crate::Simulation::model_hash`]) |
//! | 8 | the body's length b, little-endian |
//! | b | the body: the [`RunState`] in postcard |
//! | 32 | SHA-256 of everything before it |
//!
//! postcard (a compact, documented and stable serde format: its wire format is frozen at
//! 1.0) writes the body: numbers as their 8 bytes, so every value comes back bit for bit.
//! SHA-256 detects a truncated or damaged file before anything is decoded.

pub mod persist;

pub use persist::{Persist, PersistError, Value};

use crate::observe::OutputPosition;
use crate::simulation::EventRecord;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use thiserror::Error;

/// The first bytes of every checkpoint file.
pub const MAGIC: [u8; 8] = *b"FHSIMCKP";
/// The layout of the file and of its body; a reader accepts only its own.
pub const FORMAT_VERSION: u32 = 1;
/// The fhsim version this library is (written into every checkpoint).
pub const FHSIM_VERSION: &str = env!("CARGO_PKG_VERSION");

/// A checkpoint: the header that says what wrote it, and the state of the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The fhsim version that wrote it.
    pub fhsim_version: String,
    /// The hash of the resolved configuration it was written for.
    pub model_hash: [u8; 32],
    /// The run.
    pub state: RunState,
}

/// The state of a run between two steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    /// The simulation's time ([`crate::Simulation::t`]): the last output time, event or
    /// `advance_to` target reached. The integrator may have stepped past it.
    pub t: f64,
    /// The state at `t`.
    pub x: Vec<f64>,
    /// Whether the run had started.
    pub moved: bool,
    /// The event whose `stop` ended the run, if one did.
    pub stopped_by: Option<String>,
    /// The events that occurred so far.
    pub event_log: Vec<EventRecord>,
    /// The integrator's history.
    pub integrator: Value,
    /// The run loop's: the root search, a root found past the last output time, the steps
    /// since the last output time.
    pub driver: Value,
    /// What the objects changed in themselves during the run.
    pub model: Value,
    /// Where each output file stands (the rows a run loop's observers had written).
    pub outputs: Vec<OutputPosition>,
}

/// Why a checkpoint cannot be read or used.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum CheckpointError {
    /// The magic is missing.
    #[error("not an fhsim checkpoint (its first bytes are not FHSIMCKP)")]
    NotACheckpoint,
    /// The file ends early.
    #[error("truncated: {found} bytes where the header announces {expected}")]
    Truncated {
        /// The file's length.
        found: usize,
        /// The length the header announces.
        expected: usize,
    },
    /// The checksum does not match.
    #[error("corrupted: the SHA-256 checksum does not match its contents")]
    Corrupted,
    /// Another format version.
    #[error("checkpoint format {found}, but this fhsim reads format {expected}")]
    Format {
        /// The file's format version.
        found: u32,
        /// This reader's.
        expected: u32,
    },
    /// Another fhsim version wrote it.
    #[error("written by fhsim {found}, but this is fhsim {expected}")]
    Version {
        /// The writer's version.
        found: String,
        /// This one.
        expected: String,
    },
    /// It was written for another model.
    #[error("written for another model: the resolved configuration's hash is {found}, this model's is {expected}")]
    Model {
        /// The file's model hash, in hex.
        found: String,
        /// This model's.
        expected: String,
    },
    /// The body does not decode.
    #[error("corrupted: the body does not decode ({0})")]
    Decode(String),
    /// The saved state does not fit this simulation.
    #[error("does not fit this simulation: {0}")]
    Mismatch(#[from] PersistError),
}

/// Hex text of a hash.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The bytes of the header before the body's length: magic, format, version, model hash.
fn header_len(version_len: usize) -> usize {
    8 + 4 + 4 + version_len + 32
}

impl Checkpoint {
    /// The file's bytes (see the module documentation).
    pub fn to_bytes(&self) -> Vec<u8> {
        let body = postcard::to_allocvec(&self.state).expect("a run state serialises");
        let version = self.fhsim_version.as_bytes();
        let mut out = Vec::with_capacity(header_len(version.len()) + 8 + body.len() + 32);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(version.len() as u32).to_le_bytes());
        out.extend_from_slice(version);
        out.extend_from_slice(&self.model_hash);
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(&body);
        let sum = Sha256::digest(&out);
        out.extend_from_slice(&sum);
        out
    }

    /// Read a checkpoint's bytes: the magic, the length, the checksum, the format and the
    /// fhsim version are checked in this order, then the body is decoded. The model is
    /// checked when the checkpoint is used ([`crate::Simulation::restore`]).
    pub fn from_bytes(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
        if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
            return Err(CheckpointError::NotACheckpoint);
        }
        let u32_at = |at: usize| bytes.get(at..at + 4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")));
        let too_short = |expected: usize| CheckpointError::Truncated { found: bytes.len(), expected };
        let version_len = u32_at(12).ok_or_else(|| too_short(16))? as usize;
        let head = header_len(version_len);
        let body_len = bytes
            .get(head..head + 8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
            .ok_or_else(|| too_short(head + 8))?;
        let total = usize::try_from(body_len)
            .ok()
            .and_then(|b| b.checked_add(head + 8 + 32))
            .ok_or(CheckpointError::Corrupted)?;
        if bytes.len() < total {
            return Err(too_short(total));
        }
        if bytes.len() > total {
            return Err(CheckpointError::Corrupted);
        }
        let (signed, sum) = bytes.split_at(total - 32);
        if Sha256::digest(signed).as_slice() != sum {
            return Err(CheckpointError::Corrupted);
        }
        let format = u32_at(8).expect("checked above");
        if format != FORMAT_VERSION {
            return Err(CheckpointError::Format { found: format, expected: FORMAT_VERSION });
        }
        let fhsim_version =
            std::str::from_utf8(&bytes[16..16 + version_len]).map_err(|_| CheckpointError::Corrupted)?.to_string();
        if fhsim_version != FHSIM_VERSION {
            return Err(CheckpointError::Version { found: fhsim_version, expected: FHSIM_VERSION.into() });
        }
        let model_hash: [u8; 32] = bytes[16 + version_len..head].try_into().expect("32 bytes");
        let state = postcard::from_bytes(&signed[head + 8..]).map_err(|e| CheckpointError::Decode(e.to_string()))?;
        Ok(Checkpoint { fhsim_version, model_hash, state })
    }

    /// Whether the checkpoint was written for the model of hash `model_hash`.
    pub fn check_model(&self, model_hash: &[u8; 32]) -> Result<(), CheckpointError> {
        if &self.model_hash == model_hash {
            Ok(())
        } else {
            Err(CheckpointError::Model { found: hex(&self.model_hash), expected: hex(model_hash) })
        }
    }
}

/// SHA-256 of a configuration's text with the positions taken out (`Span { line, col }`),
/// so that the same model written with other spacing or comments has the same hash.
pub fn hash_without_spans(debug_text: &str) -> [u8; 32] {
    let mut hasher = Sha256::new();
    let mut rest = debug_text;
    while let Some(at) = rest.find("Span { line: ") {
        hasher.update(&rest.as_bytes()[..at]);
        let after = &rest[at..];
        let end = after.find('}').map_or(after.len(), |k| k + 1);
        rest = &after[end..];
    }
    hasher.update(rest.as_bytes());
    hasher.finalize().into()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        let state = RunState {
            t: 1.5,
            x: vec![0.1 + 0.2, -0.0],
            moved: true,
            stopped_by: None,
            event_log: Vec::new(),
            integrator: Value::Record(vec![("h".into(), Value::F64(1e-3))]),
            driver: Value::empty(),
            model: Value::empty(),
            outputs: vec![OutputPosition { name: "out.csv".into(), rows: 3, bytes: 40 }],
        };
        Checkpoint { fhsim_version: FHSIM_VERSION.into(), model_hash: [7; 32], state }
    }

    #[test]
    fn the_bytes_round_trip_bit_for_bit() {
        let c = sample();
        let back = Checkpoint::from_bytes(&c.to_bytes()).unwrap();
        assert_eq!(back, c);
        assert_eq!(back.state.x[0].to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(back.state.x[1].to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        let bytes = sample().to_bytes();
        assert_eq!(Checkpoint::from_bytes(b"<Contents>"), Err(CheckpointError::NotACheckpoint));
        let cut = &bytes[..bytes.len() - 10];
        assert!(matches!(Checkpoint::from_bytes(cut), Err(CheckpointError::Truncated { .. })));
        let mut flipped = bytes.clone();
        let k = flipped.len() - 40;
        flipped[k] ^= 1;
        assert_eq!(Checkpoint::from_bytes(&flipped), Err(CheckpointError::Corrupted));
        let mut other = sample();
        other.fhsim_version = "0.0.1".into();
        assert!(matches!(Checkpoint::from_bytes(&other.to_bytes()), Err(CheckpointError::Version { .. })));
        let c = Checkpoint::from_bytes(&bytes).unwrap();
        assert!(matches!(c.check_model(&[8; 32]), Err(CheckpointError::Model { .. })));
        assert_eq!(c.check_model(&[7; 32]), Ok(()));
    }

    #[test]
    fn spans_do_not_change_the_hash() {
        let a = "Obj { span: Span { line: 3, col: 4 }, mass: 2.0 }";
        let b = "Obj { span: Span { line: 30, col: 1 }, mass: 2.0 }";
        let c = "Obj { span: Span { line: 3, col: 4 }, mass: 2.5 }";
        assert_eq!(hash_without_spans(a), hash_without_spans(b));
        assert_ne!(hash_without_spans(a), hash_without_spans(c));
    }
}
