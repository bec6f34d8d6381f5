//! Where a run's time went: consecutive wall-clock stages on the thread that runs the job
//! (probe, device, load, resample, bake, encode, …), each timed on its own, beside the run's
//! total measured from its start, so that time no stage accounts for shows as a gap.

use std::time::Instant;

use serde::Serialize;

/// One timed stage.
#[derive(Clone, Debug, Serialize)]
pub struct Stage {
    /// What ran: "probe", "device", "load", "resample", "bake", "encode", …
    pub stage: String,
    /// Its wall time, milliseconds.
    pub milliseconds: f64,
}

/// The stages of one run, in order, and what it did off the main thread.
#[derive(Clone, Debug, Serialize)]
pub struct Timings {
    /// Consecutive stages on the job's thread; they add up to the total but for untimed gaps.
    pub stages: Vec<Stage>,
    /// Work done on another thread while the stages ran (device open, pipeline builds): shown
    /// for what it cost, not part of the sum, since the main thread's wait for it is a stage.
    pub overlapped: Vec<Stage>,
    /// Wall time from the run's start to the end of its last stage, milliseconds.
    pub total_milliseconds: f64,
    #[serde(skip)]
    origin: Instant,
}

impl Default for Timings {
    fn default() -> Self {
        Timings::since(Instant::now())
    }
}

impl Timings {
    /// Timings of a run that started at `origin` (a process's start, or the call's).
    pub fn since(origin: Instant) -> Timings {
        Timings {
            stages: Vec::new(),
            overlapped: Vec::new(),
            total_milliseconds: 0.0,
            origin,
        }
    }

    /// Runs `f` as stage `name`, timing it alone.
    pub fn time<T>(&mut self, name: &str, f: impl FnOnce() -> T) -> T {
        let start = Instant::now();
        let out = f();
        self.record(name, start.elapsed().as_secs_f64() * 1e3);
        out
    }

    /// Adds a stage timed elsewhere.
    pub fn record(&mut self, name: &str, milliseconds: f64) {
        self.stages.push(Stage {
            stage: name.into(),
            milliseconds,
        });
    }

    /// Adds work done on another thread (not part of the sum).
    pub fn record_overlapped(&mut self, name: &str, milliseconds: f64) {
        self.overlapped.push(Stage {
            stage: name.into(),
            milliseconds,
        });
    }

    /// Sets the total to the time since the run's start.
    pub fn finish(&mut self) {
        self.total_milliseconds = self.origin.elapsed().as_secs_f64() * 1e3;
    }

    /// The sum of the stages, milliseconds.
    pub fn stages_milliseconds(&self) -> f64 {
        self.stages.iter().map(|s| s.milliseconds).sum()
    }

    /// One line: "probe 1 ms · device 80 ms · … = 912 ms of 915 ms".
    pub fn summary(&self) -> String {
        let stages: Vec<String> = self
            .stages
            .iter()
            .map(|s| format!("{} {:.0} ms", s.stage, s.milliseconds))
            .collect();
        let mut line = format!(
            "time: {} = {:.0} of {:.0} ms",
            stages.join(" · "),
            self.stages_milliseconds(),
            self.total_milliseconds
        );
        if !self.overlapped.is_empty() {
            let off: Vec<String> = self
                .overlapped
                .iter()
                .map(|s| format!("{} {:.0} ms", s.stage, s.milliseconds))
                .collect();
            line.push_str(&format!(
                " (meanwhile on another thread: {})",
                off.join(" · ")
            ));
        }
        line
    }
}
