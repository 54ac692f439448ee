//! Many closed-loop runs in parallel on worker threads: for tuning and robustness studies.
//!
//! [`Batch::start`] validates every scenario first (a bad one is refused with its index), then
//! starts the workers; each takes the next run not yet started, so long and short runs share
//! the threads evenly. Results are taken one by one as they finish ([`Batch::take`]), so a
//! caller that summarizes and drops each log keeps memory bounded by the runs in flight.
//! Dropping the batch cancels the runs not yet started and waits for those under way.

use std::collections::VecDeque;
use std::string::{String, ToString};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
use std::vec::Vec;

use super::{Scenario, Simulation};
use crate::controller::supervisor::Event;
use crate::error::{Error, Result};
use crate::model::Model;

/// What one finished run gives: its log (row-major, [`super::log_columns`]) and the
/// supervisor's events, or the error that ended it.
pub type RunResult = core::result::Result<(Vec<f64>, Vec<Event>), String>;

struct Shared {
    models: Vec<Model>,
    /// Each run's machine from its own platform file (`plant.platform`), if it names one.
    plants: Vec<Option<Model>>,
    scenarios: Vec<Scenario>,
    next: AtomicUsize,
    cancel: AtomicBool,
    /// Finished runs, under one lock with their count; `finished` is signalled on each.
    progress: Mutex<Progress>,
    finished: Condvar,
}

struct Progress {
    done: usize,
    results: Vec<Option<RunResult>>,
    /// Indices of finished runs not yet taken, in the order they finished.
    ready: VecDeque<usize>,
}

/// Runs in flight on worker threads.
pub struct Batch {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
    total: usize,
}

impl core::fmt::Debug for Batch {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Batch")
            .field("total", &self.total)
            .field("threads", &self.workers.len())
            .finish()
    }
}

impl Batch {
    /// Starts `scenarios[i]` on `models[i]` (one model each: runs may use different platforms)
    /// on `threads` workers (0: one per available core, never more than there are runs).
    /// Refuses mismatched lengths and invalid scenarios before anything runs.
    pub fn start(models: Vec<Model>, scenarios: Vec<Scenario>, threads: usize) -> Result<Self> {
        let plants = (0..models.len()).map(|_| None).collect();
        Self::start_on_plants(models, plants, scenarios, threads)
    }

    /// As [`Batch::start`], each run's machine from `plants[i]` where given (the model of the
    /// file its `plant.platform` names, [`Simulation::on_plant`]), else from `models[i]`.
    pub fn start_on_plants(
        models: Vec<Model>,
        plants: Vec<Option<Model>>,
        scenarios: Vec<Scenario>,
        threads: usize,
    ) -> Result<Self> {
        if models.len() != scenarios.len() || plants.len() != scenarios.len() {
            return Err(Error::InvalidInput {
                what: "batch",
                rule: "needs one platform per scenario (and one machine model or none for each)",
            });
        }
        for (i, s) in scenarios.iter().enumerate() {
            s.validate()
                .and_then(|()| {
                    s.plant_params(&models[i].params, plants[i].as_ref().map(|m| &m.params))
                })
                .map_err(|e| Error::File {
                    path: std::format!("scenario {i}"),
                    message: e.to_string(),
                })?;
        }
        let total = scenarios.len();
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        }
        .min(total.max(1));
        let shared = Arc::new(Shared {
            models,
            plants,
            scenarios,
            next: AtomicUsize::new(0),
            cancel: AtomicBool::new(false),
            progress: Mutex::new(Progress {
                done: 0,
                results: (0..total).map(|_| None).collect(),
                ready: VecDeque::with_capacity(total),
            }),
            finished: Condvar::new(),
        });
        let workers = (0..threads)
            .map(|_| {
                let shared = Arc::clone(&shared);
                std::thread::spawn(move || work(&shared))
            })
            .collect();
        Ok(Self {
            shared,
            workers,
            total,
        })
    }

    /// Runs in all.
    pub fn total(&self) -> usize {
        self.total
    }

    /// Worker threads.
    pub fn threads(&self) -> usize {
        self.workers.len()
    }

    /// Runs finished so far (successfully or not).
    pub fn finished(&self) -> usize {
        lock(&self.shared.progress).done
    }

    /// Waits until every run finished or `timeout` passed; returns the runs finished.
    pub fn wait(&self, timeout: Duration) -> usize {
        let progress = lock(&self.shared.progress);
        let (progress, _) = self
            .shared
            .finished
            .wait_timeout_while(progress, timeout, |p| p.done < self.total)
            .unwrap_or_else(|e| e.into_inner());
        progress.done
    }

    /// The result of run `i` if it finished and was not taken yet (it is then released).
    pub fn take(&self, i: usize) -> Option<RunResult> {
        lock(&self.shared.progress)
            .results
            .get_mut(i)
            .and_then(Option::take)
    }

    /// The next finished run not yet taken, `(index, result)`, waiting up to `timeout` for
    /// one; None if none finished meanwhile (or all were taken).
    pub fn take_next(&self, timeout: Duration) -> Option<(usize, RunResult)> {
        let progress = lock(&self.shared.progress);
        let total = self.total;
        let (mut progress, _) = self
            .shared
            .finished
            .wait_timeout_while(progress, timeout, |p| p.ready.is_empty() && p.done < total)
            .unwrap_or_else(|e| e.into_inner());
        while let Some(i) = progress.ready.pop_front() {
            // Skipped if `take(i)` got it first.
            if let Some(r) = progress.results[i].take() {
                return Some((i, r));
            }
        }
        None
    }

    /// Runs not yet started will not start.
    pub fn cancel(&self) {
        self.shared.cancel.store(true, Ordering::SeqCst);
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        self.cancel();
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A worker that panicked cannot leave the counters inconsistent: keep going.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn work(shared: &Shared) {
    loop {
        if shared.cancel.load(Ordering::SeqCst) {
            return;
        }
        let i = shared.next.fetch_add(1, Ordering::SeqCst);
        if i >= shared.scenarios.len() {
            return;
        }
        let run = || -> Result<(Vec<f64>, Vec<Event>)> {
            let scenario = shared.scenarios[i].clone();
            let mut sim =
                Simulation::with_machine(&shared.models[i], shared.plants[i].as_ref(), scenario)?;
            sim.advance_to(f64::INFINITY)?;
            let events = sim.supervisor().events().copied().collect();
            Ok((sim.into_log(), events))
        };
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(run))
            .map_err(|_| "the run panicked (a bug: please report it)".to_string())
            .and_then(|r| r.map_err(|e| e.to_string()));
        {
            let mut progress = lock(&shared.progress);
            progress.results[i] = Some(result);
            progress.ready.push_back(i);
            progress.done += 1;
        }
        shared.finished.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHORT: &str = r#"{
      "duration": 0.2,
      "controller": {"period": 0.001},
      "plant": {"step": 0.0001, "seed": 1},
      "impedance": {"mass": [20,20,20,20,20,20], "damping": [300,300,300,300,300,300], "stiffness": [500,500,500,500,500,500]},
      "wrench": [{"start": 0.05, "end": 0.15, "value": [100, 0, 0, 0, 0, 0]}]
    }"#;

    fn model() -> Model {
        crate::platform_file::model_from_toml(include_str!("../../../../presets/reference.toml"))
            .unwrap()
    }

    #[test]
    fn parallel_runs_give_the_same_logs_as_one_after_another() {
        let n = 5;
        let scenarios: Vec<Scenario> = (0..n)
            .map(|k| {
                Scenario::from_json(&SHORT.replace("\"seed\": 1", &std::format!("\"seed\": {k}")))
                    .unwrap()
            })
            .collect();
        let batch = Batch::start(vec![model(); n], scenarios.clone(), 2).unwrap();
        assert_eq!(batch.wait(Duration::from_secs(60)), n);
        for (k, s) in scenarios.into_iter().enumerate() {
            let (log, events) = batch.take(k).unwrap().unwrap();
            let mut alone = Simulation::new(&model(), s).unwrap();
            alone.advance_to(f64::INFINITY).unwrap();
            assert_eq!(log, alone.log(), "run {k}");
            assert!(!events.is_empty());
            assert!(batch.take(k).is_none(), "taken once");
        }
    }

    #[test]
    fn take_next_hands_out_every_run_once_in_finishing_order() {
        let scenarios: Vec<Scenario> = (0..4)
            .map(|_| Scenario::from_json(SHORT).unwrap())
            .collect();
        let batch = Batch::start(vec![model(); 4], scenarios, 2).unwrap();
        let mut seen = std::vec::Vec::new();
        while seen.len() < 4 {
            if let Some((i, r)) = batch.take_next(Duration::from_secs(60)) {
                assert!(r.is_ok());
                seen.push(i);
            }
        }
        seen.sort_unstable();
        assert_eq!(seen, [0, 1, 2, 3]);
        assert!(batch.take_next(Duration::from_millis(1)).is_none());
    }

    #[test]
    fn a_bad_scenario_is_refused_with_its_index_before_anything_runs() {
        let good = Scenario::from_json(SHORT).unwrap();
        let mut bad = good.clone();
        bad.duration = -1.0;
        let err = Batch::start(vec![model(); 2], vec![good, bad], 0).unwrap_err();
        assert!(std::format!("{err}").contains("scenario 1"), "{err}");
        let err = Batch::start(vec![model()], vec![], 0).unwrap_err();
        assert!(std::format!("{err}").contains("one platform per scenario"));
    }
}
