//! Wall time per trainer phase, as rapier counts its pipeline stages: each phase runs inside
//! [`PhaseClock::time`], which adds the time it took to that phase's total. The figures are
//! for `summary.json` and the progress bar only; nothing in training ever reads them, so a run
//! stays a function of its seed and config.

use std::time::{Duration, Instant};

use super::summary::PhaseSeconds;

/// A phase of the trainer (see the module doc of [`super`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Phase {
    Setup,
    Collect,
    Update,
    Validate,
    Checkpoint,
    Finish,
}

impl Phase {
    const COUNT: usize = 6;
    /// The phases of the loop, in the order they run in an iteration.
    const LOOP: [Phase; 4] = [
        Phase::Collect,
        Phase::Update,
        Phase::Validate,
        Phase::Checkpoint,
    ];

    fn short_name(self) -> &'static str {
        match self {
            Phase::Setup => "setup",
            Phase::Collect => "collect",
            Phase::Update => "update",
            Phase::Validate => "val",
            Phase::Checkpoint => "ckpt",
            Phase::Finish => "finish",
        }
    }
}

/// The invocation's start and the time spent so far in each phase.
#[derive(Debug)]
pub(super) struct PhaseClock {
    started: Instant,
    spent: [Duration; Phase::COUNT],
}

impl PhaseClock {
    /// A clock started now.
    pub(super) fn start() -> Self {
        Self {
            started: Instant::now(),
            spent: [Duration::ZERO; Phase::COUNT],
        }
    }

    /// Runs `f`, adding its wall time to `phase`.
    pub(super) fn time<T>(&mut self, phase: Phase, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let out = f();
        self.spent[phase as usize] += t.elapsed();
        out
    }

    /// Adds the time since the clock started to `phase` (for the first phase, run before the
    /// clock could be handed to a closure).
    pub(super) fn charge_since_start(&mut self, phase: Phase) {
        self.spent[phase as usize] += self.started.elapsed();
    }

    /// Time since the clock started.
    pub(super) fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// The split in seconds, with `total` the invocation's wall time.
    pub(super) fn seconds(&self, total: Duration) -> PhaseSeconds {
        let s = |p: Phase| self.spent[p as usize].as_secs_f64();
        PhaseSeconds {
            setup: s(Phase::Setup),
            collect: s(Phase::Collect),
            update: s(Phase::Update),
            validate: s(Phase::Validate),
            checkpoint: s(Phase::Checkpoint),
            finish: s(Phase::Finish),
            total: total.as_secs_f64(),
        }
    }

    /// The loop phases' shares of the loop's time so far, e.g. `collect 61% update 35% val 3%
    /// ckpt 1%`.
    pub(super) fn loop_shares(&self) -> String {
        let total: Duration = Phase::LOOP.iter().map(|&p| self.spent[p as usize]).sum();
        let total = total.as_secs_f64().max(1e-9);
        Phase::LOOP
            .iter()
            .map(|&p| {
                format!(
                    "{} {:.0}%",
                    p.short_name(),
                    100.0 * self.spent[p as usize].as_secs_f64() / total
                )
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_add_up_to_at_most_the_total() {
        let mut clock = PhaseClock::start();
        clock.charge_since_start(Phase::Setup);
        let x = clock.time(Phase::Collect, || {
            std::thread::sleep(Duration::from_millis(2));
            7
        });
        assert_eq!(x, 7, "time returns what the phase returned");
        clock.time(Phase::Update, || {
            std::thread::sleep(Duration::from_millis(1))
        });
        let s = clock.seconds(clock.elapsed());
        assert!(s.collect >= 0.002 && s.update >= 0.001, "{s:?}");
        assert_eq!((s.validate, s.checkpoint, s.finish), (0.0, 0.0, 0.0));
        let sum = s.setup + s.collect + s.update + s.validate + s.checkpoint + s.finish;
        assert!(sum <= s.total + 1e-9, "{s:?}");
        assert!(
            clock.loop_shares().starts_with("collect "),
            "{}",
            clock.loop_shares()
        );
    }
}
