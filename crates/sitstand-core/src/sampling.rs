//! Seeded sampling for Monte Carlo studies. The same seed gives the same numbers on
//! every machine: ChaCha8 from `rand_chacha`, consumed in a fixed order.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Latin hypercube sample of `n` points in `[0, 1)^d`: along every dimension each of
/// the `n` strata `[k/n, (k+1)/n)` holds exactly one point, placed uniformly inside
/// it, and the strata are paired across dimensions by independent random permutations.
/// Returns `n` rows of `d` values.
pub fn latin_hypercube(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = vec![vec![0.0; d]; n];
    let mut perm: Vec<usize> = (0..n).collect();
    for j in 0..d {
        // Fisher-Yates
        for i in (1..n).rev() {
            let k = rng.random_range(0..=i);
            perm.swap(i, k);
        }
        for i in 0..n {
            let u: f64 = rng.random();
            out[i][j] = (perm[i] as f64 + u) / n as f64;
        }
    }
    out
}
