//! `fhsim run --checkpoint FILE [--checkpoint-every …]` and `--resume FILE`: the schedule,
//! the durable write (CSV files synced first, then `FILE.tmp` written, synced and renamed
//! over `FILE`), and the checks and truncation before a resumed run writes anything.

use fhsim::checkpoint::{Checkpoint, CheckpointError};
use fhsim::integrate::StopFlag;
use fhsim::observe::OutputPosition;
use fhsim::simulation::CheckpointSink;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// How often a checkpoint is taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Every {
    /// Seconds of wall time.
    Wall(Duration),
    /// Steps.
    Steps(u64),
    /// Simulated time.
    Simulated(f64),
}

impl std::str::FromStr for Every {
    type Err = String;

    /// `60s`, `5000steps`, `10.0t`.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad =
            || format!("'{s}' is not an interval: write 60s (wall-clock seconds), 5000steps or 10.0t (simulated time)");
        let positive = |v: f64| if v > 0.0 && v.is_finite() { Ok(v) } else { Err(bad()) };
        if let Some(n) = s.strip_suffix("steps") {
            let n: u64 = n.trim().parse().map_err(|_| bad())?;
            return if n > 0 { Ok(Every::Steps(n)) } else { Err(bad()) };
        }
        if let Some(v) = s.strip_suffix('s') {
            let v = positive(v.trim().parse().map_err(|_| bad())?)?;
            return Ok(Every::Wall(Duration::from_secs_f64(v)));
        }
        if let Some(v) = s.strip_suffix('t') {
            return Ok(Every::Simulated(positive(v.trim().parse().map_err(|_| bad())?)?));
        }
        Err(bad())
    }
}

/// What the checkpoints of a run cost, for the summary and `--stats`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Written {
    pub count: u64,
    pub last_bytes: u64,
    pub time: Duration,
}

impl Written {
    /// The `"checkpoints"` object of `--stats`.
    pub fn to_json(self, resumed_at: Option<f64>) -> serde_json::Value {
        serde_json::json!({
            "written": self.count,
            "last_bytes": self.last_bytes,
            "write_s": self.time.as_secs_f64(),
            "resumed_at": resumed_at,
        })
    }
}

/// The CLI's sink: the schedule, the stop flag, and the files.
pub struct FileSink {
    path: PathBuf,
    every: Every,
    stop: StopFlag,
    /// The CSV files in observer order: synced before each checkpoint.
    outputs: Vec<PathBuf>,
    last: Instant,
    steps: u64,
    next_t: f64,
    /// The time of the last step (the checkpoint's).
    t_seen: f64,
    pub written: Written,
}

impl FileSink {
    pub fn new(path: PathBuf, every: Every, stop: StopFlag, outputs: Vec<PathBuf>, t_now: f64) -> Self {
        let next_t = match every {
            Every::Simulated(dt) => t_now + dt,
            _ => f64::INFINITY,
        };
        FileSink {
            path,
            every,
            stop,
            outputs,
            last: Instant::now(),
            steps: 0,
            next_t,
            t_seen: t_now,
            written: Written::default(),
        }
    }

    fn write_durably(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        for p in &self.outputs {
            File::open(p)?.sync_all()?;
        }
        let mut tmp_name = self.path.clone().into_os_string();
        tmp_name.push(".tmp");
        let tmp = PathBuf::from(tmp_name);
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, &self.path)?;
        // The rename itself reaches the disk with the directory.
        let dir = self.path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        File::open(dir)?.sync_all()
    }
}

impl CheckpointSink for FileSink {
    fn due(&mut self, t: f64) -> bool {
        self.steps += 1;
        self.t_seen = t;
        if self.stop.load(Ordering::Relaxed) {
            return true;
        }
        match self.every {
            Every::Wall(d) => self.last.elapsed() >= d,
            Every::Steps(n) => self.steps % n == 0,
            Every::Simulated(_) => t >= self.next_t,
        }
    }

    fn store(&mut self, checkpoint: &Checkpoint) -> std::io::Result<()> {
        let started = Instant::now();
        let bytes = checkpoint.to_bytes();
        self.write_durably(&bytes)?;
        self.written.count += 1;
        self.written.last_bytes = bytes.len() as u64;
        self.written.time += started.elapsed();
        self.last = Instant::now();
        if let Every::Simulated(dt) = self.every {
            while self.next_t <= self.t_seen {
                self.next_t += dt;
            }
        }
        Ok(())
    }
}

/// Why `--resume` cannot go on; printed with the checkpoint's name, exit code 2.
#[derive(Debug)]
pub enum ResumeError {
    Read(std::io::Error),
    Checkpoint(CheckpointError),
    Outputs(String),
}

impl std::fmt::Display for ResumeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ResumeError::Read(e) => write!(f, "cannot read the checkpoint: {e}"),
            ResumeError::Checkpoint(e) => write!(f, "cannot resume from this checkpoint: {e}"),
            ResumeError::Outputs(m) => write!(f, "cannot resume: {m}"),
        }
    }
}

/// Read and decode a checkpoint file (nothing else is touched).
pub fn read(path: &Path) -> Result<Checkpoint, ResumeError> {
    let bytes = std::fs::read(path).map_err(ResumeError::Read)?;
    Checkpoint::from_bytes(&bytes).map_err(ResumeError::Checkpoint)
}

/// Check that every output file holds at least what the checkpoint counts, in observer
/// order, before any is changed.
pub fn check_outputs(positions: &[OutputPosition], paths: &[PathBuf]) -> Result<(), ResumeError> {
    if positions.len() != paths.len() {
        return Err(ResumeError::Outputs(format!(
            "the checkpoint counts {} output files, this run writes {}",
            positions.len(),
            paths.len()
        )));
    }
    for (p, path) in positions.iter().zip(paths) {
        let len = std::fs::metadata(path)
            .map_err(|e| ResumeError::Outputs(format!("output file {}: {e}", path.display())))?
            .len();
        if len < p.bytes {
            return Err(ResumeError::Outputs(format!(
                "output file {} holds {len} bytes, fewer than the {} ({} rows) the checkpoint counts",
                path.display(),
                p.bytes,
                p.rows
            )));
        }
    }
    Ok(())
}

/// An output file cut back to the checkpoint's bytes, open for appending.
pub fn reopen(path: &Path, at: &OutputPosition) -> std::io::Result<File> {
    let f = OpenOptions::new().write(true).open(path)?;
    f.set_len(at.bytes)?;
    f.sync_all()?;
    drop(f);
    OpenOptions::new().append(true).open(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_parse_in_their_three_units() {
        assert_eq!("60s".parse(), Ok(Every::Wall(Duration::from_secs(60))));
        assert_eq!("0.5s".parse(), Ok(Every::Wall(Duration::from_millis(500))));
        assert_eq!("5000steps".parse(), Ok(Every::Steps(5000)));
        assert_eq!("10.0t".parse(), Ok(Every::Simulated(10.0)));
        for bad in ["", "60", "0steps", "-1s", "xt", "1e400t"] {
            assert!(bad.parse::<Every>().is_err(), "{bad}");
        }
    }
}
