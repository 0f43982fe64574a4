//! Progress on stderr for the pipeline's [`Progress`] trait: bars on a terminal, about ten
//! plain lines per stage otherwise (logs, batch jobs), nothing with `--quiet`.

use std::io::IsTerminal;
use strandhead_pipeline::Progress;

/// Bars on a terminal, plain lines otherwise, nothing with --quiet.
pub fn make_progress(quiet: bool) -> Box<dyn Progress> {
    if quiet {
        Box::new(strandhead_pipeline::Silent)
    } else if std::io::stderr().is_terminal() {
        Box::new(Bars { bar: None })
    } else {
        Box::new(Lines { total: 0, last: 0 })
    }
}

struct Bars {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress for Bars {
    fn start(&mut self, stage: &str, total: usize) {
        let bar = if total > 0 {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template("{prefix:>9} [{bar:30}] {pos}/{len} eta {eta} {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            b
        } else {
            let b = indicatif::ProgressBar::new_spinner();
            b.enable_steady_tick(std::time::Duration::from_millis(120));
            b
        };
        bar.set_prefix(stage.to_string());
        self.bar = Some(bar);
    }
    fn step(&mut self, done: usize, message: &str) {
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
            b.set_message(message.to_string());
        }
    }
    fn finish(&mut self, stage: &str, seconds: f64) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        eprintln!("{stage:>9} done in {seconds:.1} s");
    }
}

struct Lines {
    total: usize,
    last: usize,
}

impl Progress for Lines {
    fn start(&mut self, stage: &str, total: usize) {
        self.total = total;
        self.last = 0;
        if total > 0 {
            eprintln!("strandhead: {stage}: {total} steps");
        }
    }
    fn step(&mut self, done: usize, message: &str) {
        // About ten lines per stage.
        if self.total > 0 && (done * 10 / self.total > self.last * 10 / self.total || done == self.total) {
            eprintln!("strandhead:   {done}/{} {message}", self.total);
        }
        self.last = done;
    }
    fn finish(&mut self, stage: &str, seconds: f64) {
        eprintln!("strandhead: {stage} done in {seconds:.1} s");
    }
}
