//! A tiny timing harness: the median of repeated runs, so that every benchmark prints its
//! throughput and a ratio against a baseline measured in the same process.

use std::time::Instant;

/// Median wall seconds of `reps` runs of `f` (after one warm-up run).
#[allow(dead_code)]
pub fn median_secs(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

#[allow(dead_code)]
pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}
