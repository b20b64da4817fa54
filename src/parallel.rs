//! Mesh-parallel work on the CPU (`-j/--jobs` of `met train` and `met eval`): the meshes of a
//! batch are independent until their gradients are summed, so each worker thread runs whole
//! forward and backward passes of its own meshes, with candle's ops single-threaded inside.
//!
//! Why single-threaded ops: candle's CPU backend splits every large elementwise op over its
//! own thread pool, which waits for the slowest thread at a pure-spin barrier after each op
//! (candle-core 0.11 `utils::BarrierPool`); a worker descheduled by any other process on the
//! machine stalls the others, and two callers serialise on the pool's lock. One pass per core
//! needs no barrier at all. candle reads the thread counts from the environment
//! (`CANDLE_NUM_THREADS` for the barrier pool, once, at its first use; `RAYON_NUM_THREADS`
//! for gemm, at every product), so [`Workers::new`] sets both to 1 before any op runs.
//!
//! Results come back in index order whatever the number of workers, so sums over them (the
//! gradient of a batch) are the same for every `--jobs`.

use crate::error::{Error, Result};
use candle_core::Device;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

/// The worker threads of one command.
pub struct Workers {
    /// None: one job, run on the calling thread.
    pool: Option<rayon::ThreadPool>,
    jobs: usize,
}

impl Workers {
    /// `jobs` threads (None: one per core). Off the CPU the device runs one pass at a time
    /// and keeps its own parallelism: one job, environment untouched.
    pub fn new(jobs: Option<usize>, device: &Device) -> Result<Self> {
        if jobs == Some(0) {
            return Err(Error::invalid("--jobs must be at least 1"));
        }
        if !device.is_cpu() {
            return Ok(Self {
                pool: None,
                jobs: 1,
            });
        }
        single_threaded_ops();
        let jobs =
            jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let pool = if jobs > 1 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(jobs)
                .thread_name(|i| format!("met-worker-{i}"))
                .build()
                .map_err(|e| Error::invalid(format!("cannot start {jobs} worker threads: {e}")))?;
            Some(pool)
        } else {
            None
        };
        Ok(Self { pool, jobs })
    }

    pub fn jobs(&self) -> usize {
        self.jobs
    }

    /// `work(i)` for i in 0..n on the workers; `sink(i, result)` on the calling thread in
    /// index order, as soon as the results up to i are in. After an error from `work` or
    /// `sink` no further work starts and the first error is returned.
    pub fn ordered<T: Send>(
        &self,
        n: usize,
        work: impl Fn(usize) -> Result<T> + Sync,
        mut sink: impl FnMut(usize, T) -> Result<()>,
    ) -> Result<()> {
        let Some(pool) = &self.pool else {
            for i in 0..n {
                sink(i, work(i)?)?;
            }
            return Ok(());
        };
        // The smallest index that failed (in work or sink): later items are skipped, earlier
        // ones still run, so the sink sees every result before the first error.
        let stop = AtomicUsize::new(usize::MAX);
        let (tx, rx) = mpsc::channel::<(usize, Result<T>)>();
        let mut first_err = None;
        pool.in_place_scope(|scope| {
            // Spawned from outside the pool, the jobs queue first in, first out: results
            // arrive nearly in order and the reorder buffer stays about `jobs` long.
            for i in 0..n {
                let (tx, work, stop) = (tx.clone(), &work, &stop);
                scope.spawn(move |_| {
                    if i > stop.load(Ordering::Relaxed) {
                        return;
                    }
                    let out = work(i);
                    if out.is_err() {
                        stop.fetch_min(i, Ordering::Relaxed);
                    }
                    // The receiver outlives the scope; a send cannot fail.
                    let _ = tx.send((i, out));
                });
            }
            drop(tx);
            let mut pending = BTreeMap::new();
            let mut next = 0;
            for (i, out) in rx.iter() {
                pending.insert(i, out);
                while let Some(out) = pending.remove(&next) {
                    next += 1;
                    if first_err.is_some() {
                        continue;
                    }
                    if let Err(e) = out.and_then(|t| sink(next - 1, t)) {
                        stop.fetch_min(next - 1, Ordering::Relaxed);
                        first_err = Some(e);
                    }
                }
            }
            // Every item up to the first failure ran and reported, so the loop above met it;
            // the items left pending all come after it.
            if first_err.is_none() {
                first_err = pending.into_values().find_map(|out| out.err());
            }
        });
        first_err.map_or(Ok(()), Err)
    }

    /// `work(i)` for i in 0..n on the workers, results in index order.
    pub fn map<T: Send>(
        &self,
        n: usize,
        work: impl Fn(usize) -> Result<T> + Sync,
    ) -> Result<Vec<T>> {
        let mut out = Vec::with_capacity(n);
        self.ordered(n, work, |_, t| {
            out.push(t);
            Ok(())
        })?;
        Ok(out)
    }
}

/// Make candle's CPU ops single-threaded in this process (see the module doc). Must run before
/// the first large elementwise op of the process to reach candle's barrier pool; later it
/// still makes matrix products single-threaded.
pub fn single_threaded_ops() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // std's environment lock orders this with candle's `std::env::var` reads.
        std::env::set_var("CANDLE_NUM_THREADS", "1");
        std::env::set_var("RAYON_NUM_THREADS", "1");
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_in_order_and_errors_stop_the_work() {
        for jobs in [1, 3] {
            let w = Workers::new(Some(jobs), &Device::Cpu).unwrap();
            let got = w
                .map(20, |i| {
                    // Later items finish first.
                    std::thread::sleep(std::time::Duration::from_millis((20 - i as u64) % 4));
                    Ok(i * i)
                })
                .unwrap();
            assert_eq!(got, (0..20).map(|i| i * i).collect::<Vec<_>>());
            let mut seen = Vec::new();
            let e = w.ordered(
                50,
                |i| {
                    if i == 7 {
                        Err(Error::invalid("seven"))
                    } else {
                        Ok(i)
                    }
                },
                |i, _| {
                    seen.push(i);
                    Ok(())
                },
            );
            assert!(e.unwrap_err().to_string().contains("seven"));
            assert_eq!(seen, (0..7).collect::<Vec<_>>());
        }
        assert!(Workers::new(Some(0), &Device::Cpu).is_err());
    }
}
