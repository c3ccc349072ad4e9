//! The progress bar on stderr (hidden unless `TrainOptions::progress`): position, episodes,
//! ε, the moving average reward and success rate, steps per second and the loop's phase
//! split; validations print a line above it. Display only: nothing here feeds back into
//! training.

use indicatif::ProgressBar;

use super::context::TrainContext;
use super::state::{RunLogs, TrainerState};
use super::timing::PhaseClock;

/// The progress bar of a training invocation.
pub(super) struct ProgressDisplay {
    bar: ProgressBar,
    /// `[label] ` or nothing, before printed lines.
    line_prefix: String,
}

impl ProgressDisplay {
    /// A bar over `total_steps`, at `env_steps`.
    pub(super) fn new(ctx: &TrainContext, env_steps: u64) -> Self {
        let (cfg, opts) = (ctx.cfg, ctx.opts);
        let bar = if opts.progress {
            shopfloor_report::progress::bar(cfg.total_steps, "steps")
        } else {
            ProgressBar::hidden()
        };
        if !opts.label.is_empty() {
            bar.set_prefix(opts.label.clone());
        }
        bar.set_position(env_steps.min(cfg.total_steps));
        let line_prefix = if opts.label.is_empty() {
            String::new()
        } else {
            format!("[{}] ", opts.label)
        };
        Self { bar, line_prefix }
    }

    /// Prints `line` above the bar, after the run's label.
    pub(super) fn println(&self, line: impl AsRef<str>) {
        self.bar
            .println(format!("{}{}", self.line_prefix, line.as_ref()));
    }

    /// Redraws the bar every 64 steps and at the end.
    pub(super) fn update(
        &self,
        ctx: &TrainContext,
        state: &TrainerState,
        logs: &RunLogs,
        clock: &PhaseClock,
    ) {
        let (cfg, env_steps) = (ctx.cfg, state.counters.env_steps);
        if !(env_steps % 64 < state.slots.len() as u64 || env_steps >= cfg.total_steps) {
            return;
        }
        self.bar.set_position(env_steps.min(cfg.total_steps));
        let history = &logs.history;
        let w = cfg.log_window.min(history.len()).max(1);
        let recent = &history[history.len().saturating_sub(w)..];
        let ma = recent.iter().map(|h| h.0).sum::<f64>() / w as f64;
        let sr = recent.iter().filter(|h| h.1).count() as f64 / w as f64;
        let sps = (env_steps - ctx.steps_at_start) as f64 / clock.elapsed().as_secs_f64().max(1e-9);
        self.bar.set_message(format!(
            "ep {} eps {:.2} avg{} {:.2} succ {:.0}% {:.0} steps/s ({})",
            history.len(),
            cfg.exploration.epsilon(env_steps),
            cfg.log_window,
            ma,
            sr * 100.0,
            sps,
            clock.loop_shares()
        ));
    }

    /// Removes the bar.
    pub(super) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
