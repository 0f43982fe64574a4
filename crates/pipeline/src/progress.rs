//! Progress reporting: the pipeline says which stage runs and how far it is; the caller
//! decides how to show it (a bar on a terminal, plain lines in a log, nothing).

/// Receives stage progress.
pub trait Progress {
    /// A stage starts; `total` steps (0 when it has no steps).
    fn start(&mut self, stage: &str, total: usize);
    /// `done` of the stage's steps are done; `message` is a short status.
    fn step(&mut self, done: usize, message: &str);
    /// The stage ended after `seconds`.
    fn finish(&mut self, stage: &str, seconds: f64);
}

/// Shows nothing.
pub struct Silent;

impl Progress for Silent {
    fn start(&mut self, _: &str, _: usize) {}
    fn step(&mut self, _: usize, _: &str) {}
    fn finish(&mut self, _: &str, _: f64) {}
}
