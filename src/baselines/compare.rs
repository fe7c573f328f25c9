//! Comparing saliency maps: rank correlation (Pearson and top-fraction overlap are
//! [`crate::saliency::pearson`] and [`crate::saliency::top_overlap`]).

use crate::saliency::pearson;

/// Ranks of `x` (1-based, ties get their average rank).
///
/// - `x`  #V values (finite)
/// - returns #V ranks
pub fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i + 1;
        while j < idx.len() && x[idx[j]] == x[idx[i]] {
            j += 1;
        }
        let avg = (i + j + 1) as f64 / 2.0; // mean of the 1-based ranks i+1 ..= j
        for &k in &idx[i..j] {
            r[k] = avg;
        }
        i = j;
    }
    r
}

/// Spearman rank correlation: the Pearson correlation of the (tie-averaged) ranks.
///
/// - `a`, `b`  #V values each
/// - returns ρ ∈ [−1, 1]; 0 when either is constant; NaN when either holds a non-finite value
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    if a.iter().chain(b).any(|x| !x.is_finite()) {
        return f64::NAN;
    }
    pearson(&ranks(a), &ranks(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert_eq!(ranks(&[3.0, 1.0, 2.0, 2.0]), vec![4.0, 1.0, 2.5, 2.5]);
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        let b = [1.0, 4.0, 9.0, 16.0, 25.0];
        assert!((spearman(&a, &b) - 1.0).abs() < 1e-15);
        assert!(pearson(&a, &b) < 1.0);
        let c = [5.0, 4.0, 3.0, 2.0, 1.0];
        assert!((spearman(&a, &c) + 1.0).abs() < 1e-15);
        // scipy.stats.spearmanr([1,2,3,4,5],[2,1,4,3,5]) = 0.8
        assert!((spearman(&a, &[2.0, 1.0, 4.0, 3.0, 5.0]) - 0.8).abs() < 1e-12);
        assert_eq!(spearman(&a, &[1.0; 5]), 0.0);
        assert!(spearman(&a, &[1.0, f64::NAN, 0.0, 2.0, 3.0]).is_nan());
    }
}
