//! Small sample statistics shared by the pipeline (GoDec's stall stop), the benchmarks and the
//! evaluations: Pearson correlation, top-fraction overlap, median.

/// Pearson correlation of two equally long samples (0 when either is constant).
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x, y) = (a[i] - ma, b[i] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        0.0
    }
}

/// Share of the top-`frac` vertices of `a` that are also among the top-`frac` of `b`.
pub fn top_overlap(a: &[f64], b: &[f64], frac: f64) -> f64 {
    let n = a.len().min(b.len());
    let k = ((n as f64 * frac).round() as usize).clamp(1, n.max(1));
    if n == 0 {
        return 0.0;
    }
    let top = |x: &[f64]| {
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&i, &j| x[j].total_cmp(&x[i]).then(i.cmp(&j)));
        let mut mark = vec![false; n];
        for &i in &idx[..k] {
            mark[i] = true;
        }
        mark
    };
    let (ta, tb) = (top(a), top(b));
    (0..n).filter(|&i| ta[i] && tb[i]).count() as f64 / k as f64
}

/// Median of a non-empty sample (mean of the middle two for an even count).
pub fn median(x: &mut [f64]) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}
