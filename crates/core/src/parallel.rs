//! Chunked parallel loops over disjoint output slices. With the `parallel` feature they run
//! on the solver's rayon pool; without it (wasm) sequentially. Each element is computed by
//! the same code either way, so results are bit-identical for any thread count.

/// Elements per task: large enough to amortise scheduling, small enough to balance 2–16 cores.
pub const CHUNK: usize = 256;
// The region loops hand whole lane groups to each task.
const _: () = assert!(CHUNK.is_multiple_of(crate::lanes::MAX_LANES));

#[cfg(feature = "parallel")]
#[derive(Clone)]
pub struct Pool(Option<std::sync::Arc<rayon::ThreadPool>>);

#[cfg(not(feature = "parallel"))]
#[derive(Clone)]
pub struct Pool;

impl Pool {
    /// `threads == 0` uses every core; `threads == 1` runs inline.
    pub fn new(threads: usize) -> Result<Self, String> {
        #[cfg(feature = "parallel")]
        {
            if threads == 1 {
                return Ok(Pool(None));
            }
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| e.to_string())?;
            Ok(Pool(Some(std::sync::Arc::new(pool))))
        }
        #[cfg(not(feature = "parallel"))]
        {
            let _ = threads;
            Ok(Pool)
        }
    }

    pub fn threads(&self) -> usize {
        #[cfg(feature = "parallel")]
        {
            self.0.as_ref().map_or(1, |p| p.current_num_threads())
        }
        #[cfg(not(feature = "parallel"))]
        {
            1
        }
    }

    /// Runs `f` on one of the pool's threads, so that the loops inside it fork from within
    /// the pool instead of each being injected from outside: an injection wakes a thread
    /// and parks the caller, and the pool's injection queue allocates a block every 64
    /// jobs. A frame run this way hands over between threads only at its loops' joins and
    /// allocates nothing (`tests/allocation.rs`).
    pub fn run<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        #[cfg(feature = "parallel")]
        if let Some(pool) = &self.0 {
            return pool.install(f);
        }
        f()
    }

    /// Calls `f(first_index, chunk)` for consecutive chunks of `out` (inline inside `run`:
    /// `install` on the pool's own thread calls straight through).
    pub fn for_chunks<T: Send, F>(&self, out: &mut [T], f: F)
    where
        F: Fn(usize, &mut [T]) + Sync,
    {
        #[cfg(feature = "parallel")]
        if let Some(pool) = &self.0 {
            use rayon::prelude::*;
            pool.install(|| out.par_chunks_mut(CHUNK).enumerate().for_each(|(k, c)| f(k * CHUNK, c)));
            return;
        }
        for (k, c) in out.chunks_mut(CHUNK).enumerate() {
            f(k * CHUNK, c);
        }
    }
}
