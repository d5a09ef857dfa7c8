//! A persistent pool of worker threads for batched steps: one hand-off per batch, not one per env.
//!
//! Handing a job to rayon's sleeping workers costs 70-100 µs on a loaded 2-core machine, as much as
//! stepping a 256-env batch. Here workers spin for a short while after each job (a training loop calls
//! `step` again within microseconds) and only then park on a condvar. The caller takes part in every
//! job, so a pool of `T` threads starts `T - 1` workers, and a 1-thread pool runs jobs inline.
//!
//! A job splits `0..len` into contiguous ranges (cache locality: an env's state and its output rows are
//! touched by one thread), claimed dynamically so a slow or descheduled thread does not hold up the
//! batch: the caller finishes whatever nobody has claimed, and waits only for ranges already claimed.

use std::cell::UnsafeCell;
use std::marker::PhantomData;
use std::ops::Range;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long an idle worker waits before parking: longer than the gap between two `step` calls of a
/// Python training loop, short enough not to burn a core when the batch is left alone. It busy-spins
/// for the first `BUSY`, then yields the core to whatever else is runnable (a policy's forward pass).
const SPIN: Duration = Duration::from_micros(200);
const BUSY: Duration = Duration::from_micros(30);
/// Ranges per thread: one large contiguous range each, so a thread's envs and output rows are one
/// block and only one row boundary is shared between threads. The envs of one batch cost about the
/// same (a reset is cheaper than a step), so finer ranges buy little balance; a thread that is late
/// still loses its range to the caller, which claims whatever is left.
const CHUNKS_PER_THREAD: usize = 1;

/// The job being run, erased to `'static`: it lives on the caller's stack, and the caller does not
/// return before every claimed range is done (see [`WorkerPool::run`]).
type Job = *const (dyn Fn(Range<usize>) + Sync + 'static);

/// The state word packs `epoch (32 bits) | ranges (16) | next unclaimed range (16)`, so that a claim
/// (one compare-exchange) checks that the job it claims from is still the current one.
fn pack(epoch: u64, ranges: u64, next: u64) -> u64 {
    (epoch << 32) | (ranges << 16) | next
}

fn unpack(s: u64) -> (u64, u64, u64) {
    (s >> 32, (s >> 16) & 0xffff, s & 0xffff)
}

/// Range `k` of `0..len` split into `parts` contiguous, nearly equal ranges.
fn part(len: usize, parts: usize, k: usize) -> Range<usize> {
    (k * len / parts)..((k + 1) * len / parts)
}

struct Shared {
    state: AtomicU64,
    /// Written by the caller before it publishes an epoch, read by a thread only after it claimed a
    /// range of that epoch (so while the caller still waits): the two never overlap.
    job: UnsafeCell<(Option<Job>, usize)>,
    done: AtomicUsize,
    panicked: AtomicBool,
    shutdown: AtomicBool,
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
}

// SAFETY: `job` is accessed under the protocol documented on the field; everything else is atomic or
// a lock.
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

impl Shared {
    /// Claims and runs ranges of job `epoch` until none is left.
    fn work(&self, epoch: u64) {
        loop {
            let s = self.state.load(Ordering::Acquire);
            let (e, ranges, next) = unpack(s);
            if e != epoch || next >= ranges {
                return;
            }
            if self
                .state
                .compare_exchange_weak(s, s + 1, Ordering::AcqRel, Ordering::Acquire)
                .is_err()
            {
                continue;
            }
            // SAFETY: we hold a claimed range of the current epoch, so the caller is still waiting
            // and the job it published (before the Release store we acquired) is alive.
            let (job, len) = unsafe { *self.job.get() };
            let job = unsafe { &*job.expect("a published job") };
            let range = part(len, ranges as usize, next as usize);
            if panic::catch_unwind(AssertUnwindSafe(|| job(range))).is_err() {
                self.panicked.store(true, Ordering::Relaxed);
            }
            self.done.fetch_add(1, Ordering::Release);
        }
    }

    fn worker_loop(&self) {
        let mut seen = unpack(self.state.load(Ordering::Acquire)).0;
        loop {
            let start = Instant::now();
            let mut spins = 0u32;
            let epoch = loop {
                if self.shutdown.load(Ordering::Acquire) {
                    return;
                }
                let e = unpack(self.state.load(Ordering::Acquire)).0;
                if e != seen {
                    break e;
                }
                spins = spins.wrapping_add(1);
                if spins % 64 == 0 {
                    let waited = start.elapsed();
                    if waited > SPIN {
                        if let Some(e) = self.park(seen) {
                            break e;
                        }
                        return;
                    }
                    if waited > BUSY {
                        std::thread::yield_now();
                        continue;
                    }
                }
                std::hint::spin_loop();
            };
            seen = epoch;
            self.work(epoch);
        }
    }

    /// Sleeps until the epoch moves past `seen` (returns it) or the pool shuts down (`None`).
    fn park(&self, seen: u64) -> Option<u64> {
        let mut guard = self.lock.lock().unwrap_or_else(|p| p.into_inner());
        // Announce the sleep before the last check: the caller publishes, then reads `sleepers`, so
        // either we see its epoch here or it sees us and notifies (under the lock we hold until wait).
        self.sleepers.fetch_add(1, Ordering::SeqCst);
        let result = loop {
            if self.shutdown.load(Ordering::SeqCst) {
                break None;
            }
            let e = unpack(self.state.load(Ordering::SeqCst)).0;
            if e != seen {
                break Some(e);
            }
            guard = self.wake.wait(guard).unwrap_or_else(|p| p.into_inner());
        };
        self.sleepers.fetch_sub(1, Ordering::SeqCst);
        result
    }
}

/// `threads` threads (the caller and `threads - 1` workers) that run jobs over index ranges.
pub struct WorkerPool {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
    threads: usize,
    epoch: u64,
}

impl WorkerPool {
    pub fn new(threads: usize) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            state: AtomicU64::new(0),
            job: UnsafeCell::new((None, 0)),
            done: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
        });
        let mut pool = WorkerPool {
            shared,
            workers: Vec::with_capacity(threads.saturating_sub(1)),
            threads: threads.max(1),
            epoch: 0,
        };
        for k in 1..pool.threads {
            let shared = Arc::clone(&pool.shared);
            let handle = std::thread::Builder::new()
                .name(format!("geta-vector-{k}"))
                .spawn(move || shared.worker_loop())?;
            pool.workers.push(handle);
        }
        Ok(pool)
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Calls `f` on contiguous ranges that together cover `0..len` exactly once, on the pool's threads,
    /// and returns when all are done. A panic in `f` is re-raised here, after every range has finished.
    pub fn run(&mut self, len: usize, f: &(dyn Fn(Range<usize>) + Sync)) {
        let ranges = len.min(self.threads * CHUNKS_PER_THREAD).min(0xffff);
        if self.workers.is_empty() || ranges <= 1 {
            f(0..len);
            return;
        }
        let shared = &*self.shared;
        // SAFETY: erasing the lifetime is sound because this function does not return (nor unwind)
        // before every claimed range has run, and no range can be claimed after that: the state word
        // says all are claimed, and the next epoch replaces the job.
        let job: Job = unsafe {
            std::mem::transmute::<
                *const (dyn Fn(Range<usize>) + Sync + '_),
                *const (dyn Fn(Range<usize>) + Sync + 'static),
            >(f)
        };
        // SAFETY: no thread reads `job` now: the previous epoch's ranges are all claimed and done.
        unsafe { *shared.job.get() = (Some(job), len) };
        shared.done.store(0, Ordering::Relaxed);
        self.epoch = (self.epoch + 1) & 0xffff_ffff;
        shared.state.store(
            pack(self.epoch, ranges as u64, 0),
            Ordering::SeqCst, // also orders the `sleepers` load below (see `Shared::park`)
        );
        if shared.sleepers.load(Ordering::SeqCst) > 0 {
            drop(shared.lock.lock().unwrap_or_else(|p| p.into_inner()));
            shared.wake.notify_all();
        }
        shared.work(self.epoch);
        let mut spins = 0u32;
        while shared.done.load(Ordering::Acquire) < ranges {
            spins = spins.wrapping_add(1);
            if spins > 1 << 12 {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
        if shared.panicked.swap(false, Ordering::Relaxed) {
            panic!("a vector-env worker panicked while stepping its envs");
        }
    }
}

impl Drop for WorkerPool {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::SeqCst);
        drop(self.shared.lock.lock().unwrap_or_else(|p| p.into_inner()));
        self.shared.wake.notify_all();
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

/// A slice whose disjoint row ranges the pool's jobs borrow mutably, one range per thread at a time.
pub struct Rows<'a, T> {
    ptr: *mut T,
    rows: usize,
    width: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: `Rows` hands out `&mut [T]` of disjoint ranges to different threads, as `par_chunks_mut`.
unsafe impl<T: Send> Sync for Rows<'_, T> {}

impl<'a, T> Rows<'a, T> {
    /// `data` seen as `rows` rows of `width` values; `None` if its length is not `rows * width`.
    pub fn new(data: &'a mut [T], rows: usize, width: usize) -> Option<Self> {
        (data.len() == rows * width).then_some(Rows {
            ptr: data.as_mut_ptr(),
            rows,
            width,
            _borrow: PhantomData,
        })
    }

    /// Rows `range`, as one slice.
    ///
    /// # Safety
    /// No two live borrows may overlap; ranges handed out by one [`WorkerPool::run`] never do.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get(&self, range: Range<usize>) -> &'a mut [T] {
        assert!(range.start <= range.end && range.end <= self.rows);
        // SAFETY: in bounds (checked above); exclusive by the caller's contract.
        unsafe {
            std::slice::from_raw_parts_mut(
                self.ptr.add(range.start * self.width),
                range.len() * self.width,
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn ranges_cover_every_index_once() {
        for threads in 1..=3 {
            let mut pool = WorkerPool::new(threads).unwrap();
            for len in [0, 1, 2, 7, 16, 255, 256, 1000] {
                for _ in 0..20 {
                    let hits: Vec<AtomicU32> = (0..len).map(|_| AtomicU32::new(0)).collect();
                    pool.run(len, &|r: Range<usize>| {
                        for i in r {
                            hits[i].fetch_add(1, Ordering::Relaxed);
                        }
                    });
                    assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1));
                }
            }
        }
    }

    #[test]
    fn rows_are_written_in_place() {
        let mut pool = WorkerPool::new(2).unwrap();
        let mut data = vec![0u64; 3 * 300];
        let rows = Rows::new(&mut data, 300, 3).unwrap();
        pool.run(300, &|r: Range<usize>| {
            let start = r.start;
            // SAFETY: the pool's ranges are disjoint.
            let chunk = unsafe { rows.get(r) };
            for (k, row) in chunk.chunks_mut(3).enumerate() {
                row.fill((start + k) as u64);
            }
        });
        for (i, row) in data.chunks(3).enumerate() {
            assert_eq!(row, [i as u64; 3]);
        }
    }

    #[test]
    fn parked_workers_wake_for_the_next_job() {
        let mut pool = WorkerPool::new(2).unwrap();
        let count = AtomicUsize::new(0);
        for _ in 0..3 {
            std::thread::sleep(SPIN * 5); // let the worker park
            pool.run(64, &|r: Range<usize>| {
                count.fetch_add(r.len(), Ordering::Relaxed);
            });
        }
        assert_eq!(count.load(Ordering::Relaxed), 3 * 64);
    }

    #[test]
    fn a_panic_in_a_job_reaches_the_caller() {
        let mut pool = WorkerPool::new(2).unwrap();
        let result = panic::catch_unwind(AssertUnwindSafe(|| {
            pool.run(64, &|r: Range<usize>| assert!(!r.contains(&40)));
        }));
        assert!(result.is_err());
        // The pool still works afterwards.
        let count = AtomicUsize::new(0);
        pool.run(64, &|r: Range<usize>| {
            count.fetch_add(r.len(), Ordering::Relaxed);
        });
        assert_eq!(count.load(Ordering::Relaxed), 64);
    }
}
