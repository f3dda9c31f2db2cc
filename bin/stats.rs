//! Statistics for comparing methods over a few runs each, as rliable (Agarwal et al., 2021)
//! recommends: the interquartile mean and percentile confidence intervals from a stratified
//! bootstrap (runs resampled within each method), and the probability of improvement (the
//! performance profile is drawn by `skyrs plot`). The bootstrap's generator is seeded from the name of what it
//! estimates, so a report regenerates byte for byte and adding a method leaves the others'
//! intervals as they were.

use rand::RngCore;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

/// Bootstrap resamples per interval.
pub const RESAMPLES: usize = 2000;

/// The interquartile mean: the mean of the middle half of `xs`, cutting ⌊n/4⌋ values at each
/// end (scipy's `trim_mean(xs, 0.25)`, which rliable uses). NaN for no values.
pub fn iqm(xs: &[f64]) -> f64 {
    let mut v: Vec<f64> = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    mean(&v[cut..v.len() - cut])
}

/// The median (the mean of the middle two of an even count); NaN for no values.
pub fn median(xs: &[f64]) -> f64 {
    let mut v: Vec<f64> = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

pub fn mean(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// P(X > Y): the chance that a run of X scores above a run of Y, ties counting one half
/// (the Mann–Whitney U statistic over n·m pairs). NaN if either has no runs.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    if x.is_empty() || y.is_empty() {
        return f64::NAN;
    }
    let mut wins = 0.0;
    for a in x {
        for b in y {
            wins += if a > b {
                1.0
            } else if a == b {
                0.5
            } else {
                0.0
            };
        }
    }
    wins / (x.len() * y.len()) as f64
}

/// A generator for the bootstrap of the estimate named `key` (FNV-1a of the name).
pub fn rng_for(key: &str) -> ChaCha8Rng {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in key.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    ChaCha8Rng::seed_from_u64(h)
}

/// A uniform index below `n` from 64 random bits (multiply-shift; its bias, below n/2⁶⁴, is
/// immaterial). Written out rather than taken from `rand` so that the intervals do not
/// change with that crate's sampling algorithm.
fn index(rng: &mut ChaCha8Rng, n: usize) -> usize {
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}

fn resample(rng: &mut ChaCha8Rng, xs: &[f64], out: &mut Vec<f64>) {
    out.clear();
    out.extend((0..xs.len()).map(|_| xs[index(rng, xs.len())]));
}

/// The 2.5 % and 97.5 % percentiles of `v` (sorted in place), linearly interpolated.
fn percentile_interval(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        let pos = q * (v.len() - 1) as f64;
        let (i, f) = (pos.floor() as usize, pos.fract());
        if i + 1 < v.len() {
            v[i] + f * (v[i + 1] - v[i])
        } else {
            v[i]
        }
    };
    (at(0.025), at(0.975))
}

/// A 95 % percentile-bootstrap interval of `statistic` over `xs`, its runs resampled with
/// replacement `RESAMPLES` times; NaN for no runs.
pub fn bootstrap_ci(xs: &[f64], key: &str, statistic: fn(&[f64]) -> f64) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = rng_for(key);
    let mut sample = Vec::with_capacity(xs.len());
    let mut stats: Vec<f64> = (0..RESAMPLES)
        .map(|_| {
            resample(&mut rng, xs, &mut sample);
            statistic(&sample)
        })
        .collect();
    percentile_interval(&mut stats)
}

/// A 95 % interval of P(X > Y) from the stratified bootstrap: X's and Y's runs resampled
/// independently, each within its own method.
pub fn probability_of_improvement_ci(x: &[f64], y: &[f64], key: &str) -> (f64, f64) {
    if x.is_empty() || y.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = rng_for(key);
    let (mut sx, mut sy) = (Vec::new(), Vec::new());
    let mut stats: Vec<f64> = (0..RESAMPLES)
        .map(|_| {
            resample(&mut rng, x, &mut sx);
            resample(&mut rng, y, &mut sy);
            probability_of_improvement(&sx, &sy)
        })
        .collect();
    percentile_interval(&mut stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interquartile_mean_by_hand() {
        // Ten values: cut 2 at each end, the mean of 3..=8 is 5.5 whatever the outliers.
        let xs = [10.0, 1.0, 9.0, 2.0, 8.0, 3.0, 7.0, 4.0, 6.0, 5.0];
        assert_eq!(iqm(&xs), 5.5);
        assert_eq!(iqm(&[1.0, 2.0, 3.0, 1000.0]), 2.5);
        // Fewer than four values: nothing is cut.
        assert_eq!(iqm(&[-3.0, 100.0, 4.0]), 101.0 / 3.0);
        assert!(iqm(&[]).is_nan());
    }

    #[test]
    fn median_by_hand() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
    }

    #[test]
    fn probability_of_improvement_by_hand() {
        // Pairs (x, y): 3>1, 3>2, 3=3 (1/2), 1<2, 1=1 (1/2), 1<3 → 3 wins of 6.
        assert_eq!(
            probability_of_improvement(&[3.0, 1.0], &[1.0, 2.0, 3.0]),
            0.5
        );
        // Each x beats 1 and 2, loses to 9: 4 of 6.
        assert_eq!(
            probability_of_improvement(&[5.0, 6.0], &[1.0, 2.0, 9.0]),
            4.0 / 6.0
        );
        let (x, y) = ([5.0, 6.0], [1.0, 2.0, 9.0]);
        assert_eq!(
            probability_of_improvement(&x, &y) + probability_of_improvement(&y, &x),
            1.0
        );
    }

    #[test]
    fn bootstrap_is_seeded_by_its_key_and_brackets_the_estimate() {
        let xs = [1.0, 4.0, 2.0, 8.0, 5.0, 7.0, 3.0, 6.0, 9.0, 0.0];
        let a = bootstrap_ci(&xs, "m/91-100/mean", mean);
        assert_eq!(a, bootstrap_ci(&xs, "m/91-100/mean", mean));
        assert_ne!(a, bootstrap_ci(&xs, "other", mean));
        assert!(a.0 < mean(&xs) && mean(&xs) < a.1, "{a:?}");
        // One value: every resample is that value.
        assert_eq!(bootstrap_ci(&[3.0], "k", iqm), (3.0, 3.0));
        // Disjoint methods: every resample has X above Y.
        let p = probability_of_improvement_ci(&[5.0, 6.0], &[1.0, 2.0], "k");
        assert_eq!(p, (1.0, 1.0));
        let q = probability_of_improvement_ci(&[1.0, 6.0], &[2.0, 5.0], "k");
        assert_eq!(
            q,
            probability_of_improvement_ci(&[1.0, 6.0], &[2.0, 5.0], "k")
        );
        assert!(q.0 < 0.5 && q.1 > 0.5, "{q:?}");
    }

    #[test]
    fn percentiles_interpolate() {
        // 41 values 0..=40: 2.5 % at position 1, 97.5 % at position 39.
        let mut v: Vec<f64> = (0..=40).rev().map(f64::from).collect();
        assert_eq!(percentile_interval(&mut v), (1.0, 39.0));
        let mut w = vec![0.0, 10.0];
        assert_eq!(percentile_interval(&mut w), (0.25, 9.75));
    }
}
