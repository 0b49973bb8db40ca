//! Where the time of a command went, stage by stage (`hydrobench report --timings`,
//! `hydrobench diagnose --timings`): a slow stage shows to the user without a profiler.

use std::time::{Duration, Instant};

/// The stages of a command in the order they ran, each with its wall time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timings {
    stages: Vec<(&'static str, Duration)>,
}

impl Timings {
    /// Runs `f` as the stage `name` and adds its wall time (a stage named twice adds up).
    pub fn time<T>(&mut self, name: &'static str, f: impl FnOnce() -> T) -> T {
        let started = Instant::now();
        let out = f();
        self.add(name, started.elapsed());
        out
    }

    /// Adds `took` to the stage `name`.
    pub fn add(&mut self, name: &'static str, took: Duration) {
        match self.stages.iter_mut().find(|(n, _)| *n == name) {
            Some((_, d)) => *d += took,
            None => self.stages.push((name, took)),
        }
    }

    /// Adds every stage of `other` (a task's stages, summed over tasks).
    pub fn merge(&mut self, other: &Timings) {
        for (name, took) in &other.stages {
            self.add(name, *took);
        }
    }

    /// The stages in the order they first ran.
    pub fn stages(&self) -> &[(&'static str, Duration)] {
        &self.stages
    }

    /// The sum of the stages.
    pub fn total(&self) -> Duration {
        self.stages.iter().map(|(_, d)| *d).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stage_named_twice_adds_up_and_keeps_its_place() {
        let mut t = Timings::default();
        t.add("load", Duration::from_millis(5));
        t.add("fits", Duration::from_millis(7));
        t.add("load", Duration::from_millis(3));
        assert_eq!(
            t.stages(),
            [
                ("load", Duration::from_millis(8)),
                ("fits", Duration::from_millis(7))
            ]
        );
        assert_eq!(t.total(), Duration::from_millis(15));
    }
}
