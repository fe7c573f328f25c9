//! The multi-scale shape context (Eq. 3): iso-contours of one biharmonic distance field,
//! their perimeters and length-weighted histograms, for BOTH levels (the original model V and
//! the low-frequency model V^m of Eq. 1) in one pass.
//!
//! For a source vertex i with distance field `d = D(i,·)` (#V), the levels are
//! `t_j = j·Dmax/40`, j = 1..10 ([`ShapeContextParams`]). Conventions (DESIGN.md §1):
//!
//! - a vertex is *inside* level t iff `d < t`;
//! - a face with inside and outside vertices gives one segment between the points on its two
//!   mixed edges, taken in the edge order (0,1), (1,2), (2,0):
//!   `p = X_a + s (X_b − X_a)`, `s = (t − d_a)/(d_b − d_a)` for the edge (a, b);
//! - all loops of a level are one contour; perimeter `p_j` = total length / R (R of the model);
//! - histogram `pd_j`: the distances of both endpoints of every segment to the length-weighted
//!   barycentre `Σ l·mid / Σ l`, each endpoint weighted l/2, divided by their maximum, in 15
//!   equal bins on [0,1] (last bin closed, numpy's binning), normalised to sum 1;
//! - an empty contour gives p = 0 and an all-zero histogram.
//!
//! Both models share the faces, the distance field and so the crossing parameters s; only the
//! positions (and R) differ.
//!
//! Per vertex, the *level index* `ℓ(v) = #{j : t_j ≤ d(v)}` (0..=10) encodes all inside tests
//! at once: v is inside level j iff `ℓ(v) < j`, so a face crosses exactly the levels j with
//! `min ℓ < j ≤ max ℓ`. [`Contours`] visits each face once for all its levels.

// Small fixed-size loops over coordinates (k < 3) and models (m < 2) read best as index loops.
#![allow(clippy::needless_range_loop)]

use crate::{Error, Result};

/// The parameters of Eq. 3 (paper values as defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeContextParams {
    /// Number of iso-contours k (paper: 10).
    pub levels: usize,
    /// Level spacing divisor: `t_j = j·Dmax/level_divisor` (paper: 40).
    pub level_divisor: f64,
    /// Histogram bins per contour (paper: 15).
    pub bins: usize,
}

impl Default for ShapeContextParams {
    fn default() -> Self {
        ShapeContextParams {
            levels: 10,
            level_divisor: 40.0,
            bins: 15,
        }
    }
}

impl ShapeContextParams {
    /// Checks the parameters (levels 1..=254, bins ≥ 1, divisor finite and > 0).
    pub fn validate(&self) -> Result<()> {
        if self.levels == 0 || self.levels > 254 {
            return Err(Error::usage(format!(
                "shape context: {} levels (expected 1..=254)",
                self.levels
            )));
        }
        if self.bins == 0 {
            return Err(Error::usage("shape context: 0 histogram bins"));
        }
        if !(self.level_divisor.is_finite() && self.level_divisor > 0.0) {
            return Err(Error::usage(format!(
                "shape context: level divisor {} (expected > 0)",
                self.level_divisor
            )));
        }
        Ok(())
    }
    /// Values per contour: the perimeter and the histogram, `1 + bins` (16).
    pub fn per_level(&self) -> usize {
        1 + self.bins
    }
    /// Length of one level's feature vector f_i: `1 + levels·(1 + bins)` (161).
    pub fn dim(&self) -> usize {
        1 + self.levels * self.per_level()
    }
    /// The levels `t_j = (Dmax·j)/level_divisor`, j = 1..levels, ascending.
    pub fn level_values(&self, dmax: f64) -> Vec<f64> {
        (1..=self.levels)
            .map(|j| dmax * j as f64 / self.level_divisor)
            .collect()
    }
}

/// The level index `ℓ = #{j : t_j ≤ d}` of a distance d for ascending levels `t`.
#[inline(always)]
pub fn level_index(d: f64, levels: &[f64]) -> u8 {
    let mut l = 0u8;
    for &t in levels {
        l += (d >= t) as u8;
    }
    l
}

/// The level indices `l[i] = level_index(d[i], t)` of a row of distances, for ascending `t`
/// (at most 254 levels, so every index fits a byte; NaN is at level 0).
///
/// - `d`  #v distances
/// - `t`  the levels
/// - `l`  #v level indices (output)
///
/// Counted 8 distances at a time as integer compare masks (AVX2 when the CPU has it: 2 compares
/// and 2 subtractions per level, one narrowing to bytes per 8 distances).
#[inline(always)]
pub(crate) fn level_indices(d: &[f64], t: &[f64], l: &mut [u8]) {
    assert!(t.len() <= 254 && l.len() == d.len());
    #[cfg(target_arch = "x86_64")]
    if crate::linalg::has_avx2() {
        // SAFETY: the CPU has AVX2; the lengths are checked
        unsafe { level_indices_avx2(d, t, l) };
        return;
    }
    level_indices_tail(d, t, l);
}

/// The portable form of [`level_indices`] (and the tail of its AVX2 form).
#[inline(always)]
fn level_indices_tail(d: &[f64], t: &[f64], l: &mut [u8]) {
    for (l, &x) in l.iter_mut().zip(d) {
        *l = level_index(x, t);
    }
}

/// [`level_indices`] with AVX2: per 8 distances, the masks of `x ≥ t_j` (all ones, i.e. −1, as
/// 64-bit integers) subtracted from two counters, which are then narrowed to 8 bytes.
///
/// # Safety
/// The CPU has AVX2; `l.len() == d.len()`, `t.len() ≤ 254`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn level_indices_avx2(d: &[f64], t: &[f64], l: &mut [u8]) {
    use std::arch::x86_64::*;
    let n8 = d.len() / 8 * 8;
    // the i32 lanes [c0, c4, c1, c5 | c2, c6, c3, c7] of (c0..3) | (c4..7) << 32, in order
    let order = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    let mut i = 0;
    while i < n8 {
        // SAFETY: i + 8 ≤ d.len() = l.len()
        unsafe {
            let x0 = _mm256_loadu_pd(d.as_ptr().add(i));
            let x1 = _mm256_loadu_pd(d.as_ptr().add(i + 4));
            let (mut c0, mut c1) = (_mm256_setzero_si256(), _mm256_setzero_si256());
            for &tj in t {
                let tv = _mm256_set1_pd(tj);
                let m0 = _mm256_castpd_si256(_mm256_cmp_pd::<_CMP_GE_OQ>(x0, tv));
                let m1 = _mm256_castpd_si256(_mm256_cmp_pd::<_CMP_GE_OQ>(x1, tv));
                c0 = _mm256_sub_epi64(c0, m0);
                c1 = _mm256_sub_epi64(c1, m1);
            }
            // counts ≤ 254: one i32 lane each, then bytes
            let c = _mm256_or_si256(c0, _mm256_slli_epi64::<32>(c1));
            let c = _mm256_permutevar8x32_epi32(c, order);
            let w = _mm_packus_epi32(_mm256_castsi256_si128(c), _mm256_extracti128_si256::<1>(c));
            let b = _mm_packus_epi16(w, w);
            _mm_storel_epi64(l.as_mut_ptr().add(i) as *mut __m128i, b);
        }
        i += 8;
    }
    level_indices_tail(&d[n8..], t, &mut l[n8..]);
}

/// For eight values x, the number of thresholds `t` with `x ≥ t` each (NaN reaches none):
/// [`level_index`] eight at a time when `t` are the levels. Counted in 64-bit integer lanes
/// (a compare mask subtracted per threshold), so the loop vectorizes and the counts narrow to
/// bytes without a float conversion.
#[inline(always)]
pub(crate) fn count_reached8(x: &[f64; 8], t: &[f64]) -> [u64; 8] {
    let mut cnt = [0u64; 8];
    for &t in t {
        for k in 0..8 {
            cnt[k] += (x[k] >= t) as u64;
        }
    }
    cnt
}

/// The histogram bin of x ∈ [0,1] among `bins` equal bins, exactly as `numpy.histogram`
/// (range (0,1)): last bin closed, edge corrections; `None` outside [0,1] or NaN.
#[inline]
pub fn histogram_bin(x: f64, bins: usize) -> Option<usize> {
    if !(0.0..=1.0).contains(&x) || bins == 0 {
        return None;
    }
    Some(bin_in(x, &bin_edges(bins)))
}

/// `numpy.linspace(0, 1, bins + 1)`: `k·(1/bins)`, the last edge exactly 1.
pub fn bin_edges(bins: usize) -> Vec<f64> {
    let step = 1.0 / bins as f64;
    let mut e: Vec<f64> = (0..=bins).map(|k| k as f64 * step).collect();
    e[bins] = 1.0;
    e
}

/// numpy's bin of x ∈ [0,1] for the edges of [`bin_edges`] (`edges.len()` = bins + 1).
#[inline(always)]
fn bin_in(x: f64, edges: &[f64]) -> usize {
    let bins = edges.len() - 1;
    debug_assert!((0.0..=1.0).contains(&x));
    // SAFETY: x ∈ [0, 1] (every caller checks), so x·bins is finite and in [0, bins]
    let mut i = unsafe { (x * bins as f64).to_int_unchecked::<u32>() as usize }.min(bins - 1);
    if x < edges[i] {
        i -= 1;
    }
    if i != bins - 1 && x >= edges[i + 1] {
        i += 1;
    }
    i
}

/// The segments of one level, one model: endpoints p0 = (x0, y0, z0), p1 = (x1, y1, z1),
/// structure of arrays.
#[derive(Clone, Debug, Default)]
struct Poly {
    c: [Vec<f64>; 6],
}

impl Poly {
    #[inline(always)]
    fn push(&mut self, p0: [f64; 3], p1: [f64; 3]) {
        self.c[0].push(p0[0]);
        self.c[1].push(p0[1]);
        self.c[2].push(p0[2]);
        self.c[3].push(p1[0]);
        self.c[4].push(p1[1]);
        self.c[5].push(p1[2]);
    }
    fn len(&self) -> usize {
        self.c[0].len()
    }
}

/// The contour kernel of the stream: per-source accumulator of the iso-contours of all levels
/// on both models, visiting each face once for all its levels and storing each crossing
/// point once per (edge, level) (a face that crosses one level recomputes, to the same bits,
/// the points its edges already have rather than branch on it: [`Contours::add_face`]).
///
/// A crossing point lies on an edge; it is the endpoint of the segments of the (one or two)
/// faces that share the edge, so its histogram weight is the sum of their half lengths. The
/// barycentre `Σ l·mid / Σ l` and the perimeter are summed per level while the segments are
/// added; [`Contours::finish`] makes one pass over the points for their distances to the
/// barycentre, grouping them (distance and weight, per model) by level with each level's
/// creation order kept — so every bin sums the same terms in the same order as a pass over
/// the points would — and then, per level and model, a contiguous pass for the max distance
/// and one for the histogram, binned without a square root or a division per point (see
/// `histogram_sq`). Points are computed along each edge from its lower to its higher vertex
/// index. Same numbers as the per-face form of [`source_contours`] up to rounding.
///
/// Use: [`Contours::begin`] per source, [`Contours::add_face`] per face,
/// [`Contours::finish`].
#[derive(Clone, Debug)]
pub struct Contours {
    levels: Vec<f64>,
    bin_edges: Vec<f64>,
    /// per edge: [the source stamp when its points were made, the first point's index]
    slots: Vec<[u32; 2]>,
    cur: u32,
    /// crossing points of the current source (all levels)
    pts: Vec<Point>,
    /// per level and model: perimeter and barycentre sums
    acc: Vec<[LevelSums; 2]>,
    /// per level: number of segments
    nseg: Vec<u32>,
    /// per level: number of crossing points
    npts: Vec<u32>,
    /// finish scratch: per model, the points' squared distances to their level's barycentre and
    /// their histogram weights, grouped by level (level j at `start[j]..start[j + 1]`), each level in
    /// creation order
    r: [Vec<f64>; 2],
    w: [Vec<f64>; 2],
    start: Vec<usize>,
    /// per level and model: barycentre, unit-weights flag (finish scratch)
    cen: Vec<[[f64; 3]; 2]>,
    uniform: Vec<[bool; 2]>,
    /// the inner bin thresholds of one level and model in squared-distance space (finish
    /// scratch, bins + 1)
    thr: Vec<f64>,
    /// the bins of one level's points (finish scratch)
    gbuf: Vec<u32>,
}

/// A crossing point on both models, with its histogram weights (Σ of the incident segments'
/// half lengths on V and on V^m), incident segment count and level (1-based).
#[derive(Clone, Copy, Debug, Default)]
struct Point {
    p: [[f64; 3]; 2],
    w: [f64; 2],
    cnt: f64,
    lvl: u8,
}

/// Per level and model: total length and `Σ l·(p0 + p1)` over the segments.
#[derive(Clone, Copy, Debug, Default)]
struct LevelSums {
    tot: f64,
    num: [f64; 3],
}

/// For the inside flags of a crossing face's corners as a 3-bit mask, its two mixed edges in
/// edge order (0,1), (1,2), (2,0) (edge k joins corners k and k+1).
const MIXED: [(u8, u8); 8] = [
    (0, 0), // no crossing (never used)
    (0, 2), // corner 0 alone inside
    (0, 1), // corner 1 alone
    (1, 2), // corners 0, 1
    (1, 2), // corner 2 alone
    (0, 1), // corners 0, 2
    (0, 2), // corners 1, 2
    (0, 0), // no crossing (never used)
];

impl Contours {
    /// For ascending `levels` (t_1..t_k, k ≤ 254), `bins` (≥ 1) histogram bins and a mesh of
    /// `n_edges` undirected edges (edge ids as given to [`Contours::add_face`]).
    pub fn new(levels: &[f64], bins: usize, n_edges: usize) -> Contours {
        Contours {
            levels: levels.to_vec(),
            bin_edges: bin_edges(bins.max(1)),
            slots: vec![[0; 2]; n_edges],
            cur: 0,
            pts: Vec::new(),
            acc: vec![Default::default(); levels.len()],
            nseg: vec![0; levels.len()],
            npts: vec![0; levels.len()],
            r: Default::default(),
            w: Default::default(),
            start: vec![0; levels.len() + 1],
            cen: vec![Default::default(); levels.len()],
            uniform: vec![Default::default(); levels.len()],
            thr: vec![0.0; bins.max(1) + 1],
            gbuf: Vec::new(),
        }
    }
    /// The levels t_j.
    pub fn levels(&self) -> &[f64] {
        &self.levels
    }
    /// Starts a new source (forgets the previous one's contours).
    pub fn begin(&mut self) {
        if self.cur == u32::MAX {
            self.slots.fill([0; 2]);
            self.cur = 0;
        }
        self.cur += 1;
        self.pts.clear();
        self.acc.fill(Default::default());
        self.nseg.fill(0);
        self.npts.fill(0);
    }
    /// Number of segments of the current source (all levels).
    pub fn n_segments(&self) -> usize {
        self.nseg.iter().map(|&x| x as usize).sum()
    }
    /// Number of crossing points of the current source (all levels).
    pub fn n_points(&self) -> usize {
        self.pts.len()
    }

    /// The offset `o` of the crossing points of edge `e` = (a, b): its point on level j is
    /// `pts[o + j]` (wrapping arithmetic; j ∈ min(la, lb)+1 ..= max(la, lb)). Makes the
    /// edge's points on its first visit for the current source.
    #[inline(always)]
    fn edge_offset(
        &mut self,
        e: u32,
        (a, b): (usize, usize),
        (la, lb): (u8, u8),
        dist: &impl Fn(usize) -> f64,
        (xh, xl): (&[[f64; 3]], &[[f64; 3]]),
    ) -> usize {
        let lo = la.min(lb);
        let slot = &mut self.slots[e as usize];
        if slot[0] == self.cur {
            return (slot[1] as usize).wrapping_sub(lo as usize + 1);
        }
        let first = self.pts.len();
        *slot = [self.cur, first as u32];
        let (p, q) = (a.min(b), a.max(b));
        let (dp, dq) = (dist(p), dist(q));
        let hi = la.max(lb);
        for j in lo + 1..hi + 1 {
            let pp = self.crossing(j, (p, q), (dp, dq), (xh, xl));
            self.npts[j as usize - 1] += 1;
            self.pts.push(Point {
                p: pp,
                w: [0.0; 2],
                cnt: 0.0,
                lvl: j,
            });
        }
        first.wrapping_sub(lo as usize + 1)
    }

    /// Where level j crosses the edge (p, q) (p < q, distances `dp`, `dq`), on both models:
    /// `lerp(x_p, x_q, (t_j − dp) / (dq − dp))` — the one formula of every crossing point, so a
    /// point computed twice has the same bits.
    #[inline(always)]
    fn crossing(
        &self,
        j: u8,
        (p, q): (usize, usize),
        (dp, dq): (f64, f64),
        (xh, xl): (&[[f64; 3]], &[[f64; 3]]),
    ) -> [[f64; 3]; 2] {
        let s = (self.levels[j as usize - 1] - dp) / (dq - dp);
        [lerp(xh[p], xh[q], s), lerp(xl[p], xl[q], s)]
    }

    /// The crossing point on level j of an edge `e` = (a, b) that crosses only that level
    /// (|ℓ(a) − ℓ(b)| = 1), on both models, and its index in `pts`, without a branch: the
    /// point is computed ([`Contours::crossing`], as by [`Contours::edge_offset`]) and written past the
    /// end of `pts`, which grows by it only on the edge's first visit for the current source.
    /// `pts` must have room for one more point.
    #[inline(always)]
    fn edge_point1(
        &mut self,
        e: u32,
        (a, b): (usize, usize),
        j: u8,
        dist: &impl Fn(usize) -> f64,
        (xh, xl): (&[[f64; 3]], &[[f64; 3]]),
    ) -> ([[f64; 3]; 2], usize) {
        let slot = self.slots[e as usize];
        let new = slot[0] != self.cur;
        let first = self.pts.len();
        let (p, q) = (a.min(b), a.max(b));
        let pp = self.crossing(j, (p, q), (dist(p), dist(q)), (xh, xl));
        self.pts.spare_capacity_mut()[0].write(Point {
            p: pp,
            w: [0.0; 2],
            cnt: 0.0,
            lvl: j,
        });
        // SAFETY: the slot past the end was just initialised
        unsafe { self.pts.set_len(first + new as usize) };
        self.slots[e as usize] = if new { [self.cur, first as u32] } else { slot };
        self.npts[j as usize - 1] += new as u32;
        (pp, if new { first } else { slot[1] as usize })
    }

    /// Adds the segment (a, b) of level j: its lengths on both models to the level's sums,
    /// half of them to the weights of its endpoints `pts[ia]`, `pts[ib]`.
    #[inline(always)]
    fn add_segment(
        &mut self,
        j: u8,
        (a, b): ([[f64; 3]; 2], [[f64; 3]; 2]),
        (ia, ib): (usize, usize),
    ) {
        let acc = &mut self.acc[j as usize - 1];
        let mut l = [0.0; 2];
        for m in 0..2 {
            l[m] = dist3(a[m], b[m]);
            let s = &mut acc[m];
            s.tot += l[m];
            for k in 0..3 {
                s.num[k] += l[m] * (a[m][k] + b[m][k]);
            }
        }
        self.nseg[j as usize - 1] += 1;
        for q in [ia, ib] {
            let pt = &mut self.pts[q];
            pt.w[0] += 0.5 * l[0];
            pt.w[1] += 0.5 * l[1];
            pt.cnt += 1.0;
        }
    }

    /// Adds the segments of one face for every level it crosses.
    ///
    /// - `v`     the face's vertex indices (corner order as stored)
    /// - `e`     the ids of its edges (v0,v1), (v1,v2), (v2,v0)
    /// - `lv`    the level indices ℓ of its vertices
    /// - `dist`  the distance D(source, v) of a vertex
    /// - `xh`, `xl`  #V by 3 positions of the two models (V and V^m)
    ///
    /// The points of the face's crossing edges are looked up (or made) once per face, the
    /// two mixed edges of level min ℓ + 1 first (in edge order), then the third one. A face
    /// that crosses one level only (nearly all of them) takes a branch-free path
    /// ([`Contours::edge_point1`]): whether an edge is new to the source is as good as random,
    /// too costly a branch to mispredict.
    #[inline(always)]
    pub fn add_face(
        &mut self,
        v: [usize; 3],
        e: [u32; 3],
        lv: [u8; 3],
        dist: &impl Fn(usize) -> f64,
        xh: &[[f64; 3]],
        xl: &[[f64; 3]],
    ) {
        let lo = lv[0].min(lv[1]).min(lv[2]);
        let hi = lv[0].max(lv[1]).max(lv[2]);
        if lo == hi {
            return;
        }
        let mixed = |j: u8| {
            MIXED[(lv[0] < j) as usize | ((lv[1] < j) as usize) << 1 | ((lv[2] < j) as usize) << 2]
        };
        const NEXT: [usize; 3] = [1, 2, 0];
        if hi - lo == 1 {
            // two mixed edges, one point each
            let (k0, k1) = mixed(hi);
            let (k0, k1) = (k0 as usize, k1 as usize);
            self.pts.reserve(2);
            let (a, ia) = self.edge_point1(e[k0], (v[k0], v[NEXT[k0]]), hi, dist, (xh, xl));
            let (b, ib) = self.edge_point1(e[k1], (v[k1], v[NEXT[k1]]), hi, dist, (xh, xl));
            self.add_segment(hi, (a, b), (ia, ib));
            return;
        }
        // offsets of the crossing edges' points, made in the order of their first use
        let mut off = [0usize; 3];
        let (k0, k1) = mixed(lo + 1);
        let k2 = 3 - k0 - k1;
        for k in [k0, k1, k2] {
            let k = k as usize;
            let kn = NEXT[k];
            if lv[k] != lv[kn] {
                off[k] = self.edge_offset(e[k], (v[k], v[kn]), (lv[k], lv[kn]), dist, (xh, xl));
            }
        }
        for j in lo + 1..hi + 1 {
            let (k0, k1) = mixed(j);
            let p0 = off[k0 as usize].wrapping_add(j as usize);
            let p1 = off[k1 as usize].wrapping_add(j as usize);
            let (a, b) = (self.pts[p0].p, self.pts[p1].p);
            self.add_segment(j, (a, b), (p0, p1));
        }
    }

    /// The contour descriptors of the current source.
    ///
    /// - `rh`, `rl`      model radii R of V and V^m (perimeters are divided by them)
    /// - `out_h`, `out_l`  levels·(1+bins) values each: `[p_1, pd_1(bins), …, p_k, pd_k]`
    #[inline(always)]
    pub fn finish(&mut self, rh: f64, rl: f64, out_h: &mut [f64], out_l: &mut [f64]) {
        let per = self.bin_edges.len();
        let nl = self.levels.len();
        assert!(out_h.len() >= nl * per && out_l.len() >= nl * per);
        out_h[..nl * per].fill(0.0);
        out_l[..nl * per].fill(0.0);
        // barycentres: Σ (l/2)(p0 + p1) / Σ l, or with unit weights if every length is 0
        let (cen, uniform) = (&mut self.cen, &mut self.uniform);
        let mut any_uniform = false;
        for j in 0..nl {
            for m in 0..2 {
                let s = &self.acc[j][m];
                let u = s.tot.is_nan() || s.tot <= 0.0;
                uniform[j][m] = u;
                any_uniform |= u && self.nseg[j] > 0;
                for k in 0..3 {
                    cen[j][m][k] = 0.5 * s.num[k] / s.tot;
                }
            }
        }
        if any_uniform {
            // Σ_segments (p0 + p1)/2 / #segments = Σ_points cnt·p / Σ cnt
            for c in cen.iter_mut() {
                *c = [[0.0; 3]; 2];
            }
            for pt in &self.pts {
                let j = pt.lvl as usize - 1;
                for m in 0..2 {
                    for k in 0..3 {
                        cen[j][m][k] += pt.cnt * pt.p[m][k];
                    }
                }
            }
            for j in 0..nl {
                let c2 = 2.0 * self.nseg[j] as f64;
                for m in 0..2 {
                    for k in 0..3 {
                        cen[j][m][k] = if uniform[j][m] {
                            cen[j][m][k] / c2
                        } else {
                            0.5 * self.acc[j][m].num[k] / self.acc[j][m].tot
                        };
                    }
                }
            }
        }
        // the points' distances to their barycentre and their weights, grouped by level (each
        // level keeps the creation order, so every bin sums the same terms in the same order)
        let start = &mut self.start;
        start[0] = 0;
        for j in 0..nl {
            start[j + 1] = start[j] + self.npts[j] as usize;
        }
        let np = self.pts.len();
        debug_assert_eq!(start[nl], np);
        let [r0, r1] = &mut self.r;
        let [w0, w1] = &mut self.w;
        for v in [&mut *r0, &mut *r1, &mut *w0, &mut *w1] {
            v.resize(np, 0.0);
        }
        self.gbuf.resize(np, 0);
        let fill = &mut start[..nl];
        for pt in &self.pts {
            let j = pt.lvl as usize - 1;
            let q = fill[j];
            fill[j] += 1;
            let (c, u) = (&cen[j], uniform[j]);
            r0[q] = sq_dist3(pt.p[0], c[0]);
            r1[q] = sq_dist3(pt.p[1], c[1]);
            w0[q] = if u[0] { 0.5 * pt.cnt } else { pt.w[0] };
            w1[q] = if u[1] { 0.5 * pt.cnt } else { pt.w[1] };
        }
        // `fill` now holds each level's end, i.e. the start of the next one
        let edges = &self.bin_edges;
        for j in 0..nl {
            if self.nseg[j] == 0 {
                continue;
            }
            let lv = if j == 0 { 0 } else { start[j - 1] }..start[j];
            for (m, out, radius) in [(0usize, &mut *out_h, rh), (1, &mut *out_l, rl)] {
                let o = &mut out[j * per..(j + 1) * per];
                let (r, w) = (&self.r[m][lv.clone()], &self.w[m][lv.clone()]);
                histogram_sq(r, w, edges, &mut self.thr, &mut self.gbuf, &mut o[1..]);
                let hs: f64 = o[1..].iter().sum();
                if hs > 0.0 {
                    for x in o[1..].iter_mut() {
                        *x /= hs;
                    }
                }
                o[0] = self.acc[j][m].tot / radius;
            }
        }
    }
}

/// The histogram of one contour on one model from the points' SQUARED distances to the
/// barycentre: `h[bin(r / rmax)] += w` over its points in order, with `r = fl(√q)`,
/// rmax = max r, numpy's bin of x = r/rmax (or of x = r when rmax = 0), x outside [0, 1] or NaN
/// skipped — exactly the bins of the distances r, without a square root or a division per
/// point.
///
/// - `q`, `w`  the points' squared distances to the barycentre and their weights (same length)
/// - `edges`   the bin edges ([`bin_edges`]), `thr` scratch of the same length
/// - `gbuf`    scratch, at least `q.len()`
/// - `h`       the bins (added to)
///
/// Since `fl(√·)` is monotone, rmax = `fl(√max q)`. With a finite rmax > 0: x = fl(r/rmax) is
/// monotone in r, so "x ≥ e_k" is "r ≥ T_k" for the least double T_k with fl(T_k/rmax) ≥ e_k
/// ([`bin_threshold`]), which is "q ≥ Q_k" for the least double Q_k with fl(√Q_k) ≥ T_k
/// ([`sq_threshold`]); numpy's bin (the number of inner edges ≤ x) is then the number of inner
/// thresholds Q_k ≤ q, counted 8 points at a time (branch-free, in f64 lanes).
#[inline(always)]
fn histogram_sq(
    q: &[f64],
    w: &[f64],
    edges: &[f64],
    thr: &mut [f64],
    gbuf: &mut [u32],
    h: &mut [f64],
) {
    let bins = edges.len() - 1;
    let w = &w[..q.len()];
    let h = &mut h[..bins];
    // max in four lanes (max is exact, so any order gives the same value; NaN is ignored, as
    // by a max over the square roots)
    let mut mx = [0.0f64; 4];
    let mut ch = q.chunks_exact(4);
    for c in &mut ch {
        for k in 0..4 {
            mx[k] = mx[k].max(c[k]);
        }
    }
    for &x in ch.remainder() {
        mx[0] = mx[0].max(x);
    }
    let rmax = mx[0].max(mx[1]).max(mx[2].max(mx[3])).sqrt();
    let sc = bins as f64 / rmax;
    if !(rmax > 0.0 && rmax.is_finite() && sc.is_finite()) {
        // rmax = 0 (x = r), or a degenerate scale: the plain formula
        let inv = rmax > 0.0;
        for (&q, &w) in q.iter().zip(w) {
            let r = q.sqrt();
            let x = if inv { r / rmax } else { r };
            if (0.0..=1.0).contains(&x) {
                h[bin_in(x, edges)] += w;
            }
        }
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if bins <= 16
        && !h.iter().any(|x| x.to_bits() == (-0.0f64).to_bits())
        && crate::linalg::has_avx2()
    {
        // SAFETY: the CPU has AVX2; bins ≤ 16, w.len() = q.len(), h.len() = bins
        unsafe { histogram_sq_avx2(q, w, edges, rmax, h) };
        return;
    }
    // the inner thresholds Q_1..Q_{bins-1} in squared-distance space
    let inner = &mut thr[..bins - 1];
    for (k, t) in inner.iter_mut().enumerate() {
        *t = sq_threshold(bin_threshold(edges[k + 1], rmax));
    }
    let inner = &*inner;
    // the bins first (independent per point), then the sums: the adds' addresses are then
    // known early, and only the adds to one bin wait on each other. q ≤ max q, so the count is
    // at most bins − 1 (the last bin is closed); NaN has no bin (`bins`)
    let gb = &mut gbuf[..q.len()];
    let mut qch = q.chunks_exact(8);
    let mut gch = gb.chunks_exact_mut(8);
    for (qc, gc) in (&mut qch).zip(&mut gch) {
        let x: [f64; 8] = qc.try_into().unwrap();
        let cnt = count_reached8(&x, inner);
        for k in 0..8 {
            gc[k] = if x[k].is_nan() {
                bins as u32
            } else {
                cnt[k] as u32
            };
        }
    }
    for (g, &x) in gch.into_remainder().iter_mut().zip(qch.remainder()) {
        let cnt = inner.iter().filter(|&&t| x >= t).count();
        *g = if x.is_nan() { bins as u32 } else { cnt as u32 };
    }
    for (&g, &w) in gb.iter().zip(w) {
        if let Some(x) = h.get_mut(g as usize) {
            *x += w;
        }
    }
}

/// [`histogram_sq`] for at most 16 bins with AVX2, after the max (a finite `rmax > 0` whose
/// scale `bins / rmax` is finite), the same bits: the inner thresholds of [`bin_threshold`] and
/// [`sq_threshold`] four at a time (each the least double with its property, so the lanes
/// find the same values), then the bins held in four registers, lane b the sum of bin b. Per
/// point, the lanes b with `Q_b ≤ q < Q_{b+1}` (Q_0 = −∞, Q_bins = +∞: numpy's bin, the
/// number of inner thresholds ≤ q, as the thresholds ascend; NaN is in none) add `w`, the
/// others `+0.0`, which leaves every value but −0.0 unchanged (the caller keeps bins that are
/// −0.0 off this path): each bin sums its points' weights in point order, as the plain pass.
///
/// # Safety
/// The CPU has AVX2; `edges.len() = h.len() + 1 ≤ 17`, `w.len() = q.len()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn histogram_sq_avx2(q: &[f64], w: &[f64], edges: &[f64], rmax: f64, h: &mut [f64]) {
    use std::arch::x86_64::*;
    let bins = edges.len() - 1;
    debug_assert!(bins <= 16 && h.len() == bins && w.len() == q.len());
    // lane k: the inner edge e_{k+1} (1.0 past the last one: a valid input, unused)
    let mut e = [1.0f64; 16];
    e[..bins - 1].copy_from_slice(&edges[1..bins]);
    let mut thr = [0.0f64; 16];
    let rv = _mm256_set1_pd(rmax);
    for j in 0..4 {
        // SAFETY: 4j + 4 ≤ 16
        let ev = unsafe { _mm256_loadu_pd(e.as_ptr().add(4 * j)) };
        // bin_threshold: the least c ≥ 0 with fl(c / rmax) ≥ e (from c = e·rmax > 0 or +0)
        // SAFETY: the CPU has AVX2
        let c = unsafe { least_reaching(_mm256_mul_pd(ev, rv), ev, |c| _mm256_div_pd(c, rv)) };
        // sq_threshold: the least x ≥ 0 with fl(√x) ≥ c (from x = c·c ≥ +0, c ≤ rmax)
        // SAFETY: the CPU has AVX2
        let x = unsafe { least_reaching(_mm256_mul_pd(c, c), c, |x| _mm256_sqrt_pd(x)) };
        // SAFETY: 4j + 4 ≤ 16
        unsafe { _mm256_storeu_pd(thr.as_mut_ptr().add(4 * j), x) };
    }
    // bin b = [lo_b, hi_b): lo = (−∞, Q_1, …, Q_{bins−1}), hi = (Q_1, …, Q_{bins−1}, +∞);
    // lanes past the bins NaN (in no bin)
    let (mut lo, mut hi) = ([f64::NAN; 16], [f64::NAN; 16]);
    lo[0] = f64::NEG_INFINITY;
    lo[1..bins].copy_from_slice(&thr[..bins - 1]);
    hi[..bins - 1].copy_from_slice(&thr[..bins - 1]);
    hi[bins - 1] = f64::INFINITY;
    let mut acc = [0.0f64; 16];
    acc[..bins].copy_from_slice(h);
    // SAFETY: every load and store is of 4 lanes at 4j, j < 4, of 16-lane arrays
    unsafe {
        let ld = |a: &[f64; 16], j: usize| _mm256_loadu_pd(a.as_ptr().add(4 * j));
        let (lo0, lo1, lo2, lo3) = (ld(&lo, 0), ld(&lo, 1), ld(&lo, 2), ld(&lo, 3));
        let (hi0, hi1, hi2, hi3) = (ld(&hi, 0), ld(&hi, 1), ld(&hi, 2), ld(&hi, 3));
        let (mut a0, mut a1, mut a2, mut a3) = (ld(&acc, 0), ld(&acc, 1), ld(&acc, 2), ld(&acc, 3));
        let add = |a: __m256d, qv: __m256d, wv: __m256d, lo: __m256d, hi: __m256d| {
            let m = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GE_OQ>(qv, lo),
                _mm256_cmp_pd::<_CMP_LT_OQ>(qv, hi),
            );
            _mm256_add_pd(a, _mm256_and_pd(m, wv))
        };
        for (&qi, &wi) in q.iter().zip(w) {
            let (qv, wv) = (_mm256_set1_pd(qi), _mm256_set1_pd(wi));
            a0 = add(a0, qv, wv, lo0, hi0);
            a1 = add(a1, qv, wv, lo1, hi1);
            a2 = add(a2, qv, wv, lo2, hi2);
            a3 = add(a3, qv, wv, lo3, hi3);
        }
        let st = |a: &mut [f64; 16], j: usize, v: __m256d| {
            _mm256_storeu_pd(a.as_mut_ptr().add(4 * j), v)
        };
        st(&mut acc, 0, a0);
        st(&mut acc, 1, a1);
        st(&mut acc, 2, a2);
        st(&mut acc, 3, a3);
    }
    h.copy_from_slice(&acc[..bins]);
}

/// Per lane, the least double `x ≥ 0` with `f(x) ≥ target`, for an `f` monotone on x ≥ 0,
/// starting from a finite `x ≥ +0` near it: up one double while `f(x) < target`, then down one
/// while `x > 0` and `f(next down) ≥ target` — the four-lane form of the loops of
/// [`bin_threshold`] (f = ·/rmax) and [`sq_threshold`] (f = √·), so each lane finds their
/// value.
///
/// # Safety
/// The CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn least_reaching(
    mut x: std::arch::x86_64::__m256d,
    target: std::arch::x86_64::__m256d,
    f: impl Fn(std::arch::x86_64::__m256d) -> std::arch::x86_64::__m256d,
) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_pd();
    let one = _mm256_set1_epi64x(1);
    // the next double up / down (x ≥ +0 / x > 0: the bits ± 1)
    let up = |x: __m256d| _mm256_castsi256_pd(_mm256_add_epi64(_mm256_castpd_si256(x), one));
    let down = |x: __m256d| _mm256_castsi256_pd(_mm256_sub_epi64(_mm256_castpd_si256(x), one));
    loop {
        let m = _mm256_cmp_pd::<_CMP_LT_OQ>(f(x), target);
        if _mm256_movemask_pd(m) == 0 {
            break;
        }
        x = _mm256_blendv_pd(x, up(x), m);
    }
    loop {
        let dn = down(x);
        let m = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GT_OQ>(x, zero),
            _mm256_cmp_pd::<_CMP_GE_OQ>(f(dn), target),
        );
        if _mm256_movemask_pd(m) == 0 {
            break;
        }
        x = _mm256_blendv_pd(x, dn, m);
    }
    x
}

/// The least double `q ≥ 0` with `fl(√q) ≥ t`, for a finite `t ≥ 0` at most `fl(√f64::MAX)`:
/// since `q ↦ fl(√q)` is monotone, `fl(√x) ≥ t ⟺ x ≥ q`.
#[inline]
fn sq_threshold(t: f64) -> f64 {
    let mut q = t * t;
    while q.sqrt() < t {
        q = next_up(q);
    }
    while q > 0.0 && next_down(q).sqrt() >= t {
        q = next_down(q);
    }
    q
}

/// The least double `c ≥ 0` with `fl(c / rmax) ≥ e`, for `e ∈ (0, 1]` and a finite
/// `rmax > 0`: since `c ↦ fl(c / rmax)` is monotone, `fl(r / rmax) ≥ e ⟺ r ≥ c`.
#[inline]
fn bin_threshold(e: f64, rmax: f64) -> f64 {
    let mut c = e * rmax;
    while c / rmax < e {
        c = next_up(c);
    }
    while c > 0.0 && next_down(c) / rmax >= e {
        c = next_down(c);
    }
    c
}

/// The next double above a finite `c ≥ 0` (`f64::next_up` is newer than the MSRV).
#[inline]
fn next_up(c: f64) -> f64 {
    f64::from_bits(if c == 0.0 { 1 } else { c.to_bits() + 1 })
}

/// The next double below a finite `c > 0`.
#[inline]
fn next_down(c: f64) -> f64 {
    f64::from_bits(c.to_bits() - 1)
}

/// The Euclidean distance `‖b − a‖` (the square root of [`sq_dist3`]).
#[inline(always)]
fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    sq_dist3(a, b).sqrt()
}

/// The squared distance `(b₀−a₀)² + (b₁−a₁)² + (b₂−a₂)²`, summed in that order.
#[inline(always)]
fn sq_dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (dx, dy, dz) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    dx * dx + dy * dy + dz * dz
}

/// The literal per-face form of the contour kernel (the oracle's algorithm: every segment
/// stores its own two endpoints), kept as the reference path of [`source_contours`].
#[derive(Clone, Debug)]
struct SegmentContours {
    levels: Vec<f64>,
    edges: Vec<f64>,
    /// per level: the polyline on V and on V^m
    segs: Vec<[Poly; 2]>,
    len: Vec<f64>,
    r: Vec<f64>,
}

impl SegmentContours {
    /// For ascending `levels` (t_1..t_k) and `bins` (≥ 1) histogram bins.
    fn new(levels: &[f64], bins: usize) -> SegmentContours {
        SegmentContours {
            levels: levels.to_vec(),
            edges: bin_edges(bins.max(1)),
            segs: vec![Default::default(); levels.len()],
            len: Vec::new(),
            r: Vec::new(),
        }
    }

    /// Adds the segments of one face for every level it crosses.
    ///
    /// - `v`   the face's vertex indices (corner order as stored: edges (0,1),(1,2),(2,0))
    /// - `lv`  their level indices ℓ, `d` their distances
    /// - `xh`, `xl`  #V by 3 positions of the two models (V and V^m)
    #[inline(always)]
    fn add_face(
        &mut self,
        v: [usize; 3],
        lv: [u8; 3],
        d: [f64; 3],
        xh: &[[f64; 3]],
        xl: &[[f64; 3]],
    ) {
        let lo = lv[0].min(lv[1]).min(lv[2]);
        let hi = lv[0].max(lv[1]).max(lv[2]);
        for j in lo + 1..=hi {
            let t = self.levels[j as usize - 1];
            let ins = [lv[0] < j, lv[1] < j, lv[2] < j];
            // the two mixed edges, in edge order (0,1), (1,2), (2,0)
            let (e0, e1) = if ins[0] != ins[1] {
                if ins[1] != ins[2] {
                    ((0, 1), (1, 2))
                } else {
                    ((0, 1), (2, 0))
                }
            } else {
                ((1, 2), (2, 0))
            };
            let s0 = (t - d[e0.0]) / (d[e0.1] - d[e0.0]);
            let s1 = (t - d[e1.0]) / (d[e1.1] - d[e1.0]);
            let (a0, b0, a1, b1) = (v[e0.0], v[e0.1], v[e1.0], v[e1.1]);
            let [ph, pl] = &mut self.segs[j as usize - 1];
            ph.push(lerp(xh[a0], xh[b0], s0), lerp(xh[a1], xh[b1], s1));
            pl.push(lerp(xl[a0], xl[b0], s0), lerp(xl[a1], xl[b1], s1));
        }
    }

    /// The contour descriptors of the collected segments.
    ///
    /// - `rh`, `rl`      model radii R of V and V^m (perimeters are divided by them)
    /// - `out_h`, `out_l`  levels·(1+bins) values each: `[p_1, pd_1(bins), …, p_k, pd_k]`
    #[inline(always)]
    fn finish(&mut self, rh: f64, rl: f64, out_h: &mut [f64], out_l: &mut [f64]) {
        let per = self.edges.len();
        assert!(out_h.len() >= self.levels.len() * per && out_l.len() >= self.levels.len() * per);
        for q in 0..self.levels.len() {
            for (model, out, r) in [(0usize, &mut *out_h, rh), (1, &mut *out_l, rl)] {
                describe(
                    &self.segs[q][model],
                    r,
                    &self.edges,
                    &mut self.len,
                    &mut self.r,
                    &mut out[q * per..(q + 1) * per],
                );
            }
        }
    }
}

#[inline(always)]
fn lerp(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [
        a[0] + s * (b[0] - a[0]),
        a[1] + s * (b[1] - a[1]),
        a[2] + s * (b[2] - a[2]),
    ]
}

/// Sum in four interleaved lanes, then (l0 + l1) + (l2 + l3): a fixed order that vectorizes.
#[inline(always)]
fn sum4(x: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut ch = x.chunks_exact(4);
    for c in &mut ch {
        for k in 0..4 {
            acc[k] += c[k];
        }
    }
    for (k, &v) in ch.remainder().iter().enumerate() {
        acc[k] += v;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `Σ_e w_e (a_e + b_e)` in four lanes (see [`sum4`]).
#[inline(always)]
fn wsum4(w: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let n = w.len();
    let m = n - n % 4;
    let mut e = 0;
    while e < m {
        for k in 0..4 {
            acc[k] += w[e + k] * (a[e + k] + b[e + k]);
        }
        e += 4;
    }
    for k in 0..n - m {
        acc[k] += w[m + k] * (a[m + k] + b[m + k]);
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Perimeter and histogram of one contour on one model (Eq. 3; conventions in the module
/// documentation). `out`: `[p, pd(bins)]`.
#[inline(always)]
fn describe(
    poly: &Poly,
    radius: f64,
    edges: &[f64],
    len: &mut Vec<f64>,
    rbuf: &mut Vec<f64>,
    out: &mut [f64],
) {
    out.fill(0.0);
    let m = poly.len();
    if m == 0 {
        return;
    }
    let [x0, y0, z0, x1, y1, z1] = &poly.c;
    let (x0, y0, z0, x1, y1, z1) = (&x0[..m], &y0[..m], &z0[..m], &x1[..m], &y1[..m], &z1[..m]);
    len.clear();
    len.extend((0..m).map(|e| {
        let (dx, dy, dz) = (x1[e] - x0[e], y1[e] - y0[e], z1[e] - z0[e]);
        (dx * dx + dy * dy + dz * dz).sqrt()
    }));
    let tot = sum4(len);
    if tot.is_nan() || tot <= 0.0 {
        // all segments of zero length: uniform weights
        len.iter_mut().for_each(|l| *l = 1.0);
    }
    let w = &len[..m];
    let wsum = sum4(w);
    // length-weighted barycentre Σ (l/2)(p0 + p1) / Σ l
    let c = [
        0.5 * wsum4(w, x0, x1) / wsum,
        0.5 * wsum4(w, y0, y1) / wsum,
        0.5 * wsum4(w, z0, z1) / wsum,
    ];
    rbuf.clear();
    for (xs, ys, zs) in [(x0, y0, z0), (x1, y1, z1)] {
        rbuf.extend((0..m).map(|e| {
            let (dx, dy, dz) = (xs[e] - c[0], ys[e] - c[1], zs[e] - c[2]);
            (dx * dx + dy * dy + dz * dz).sqrt()
        }));
    }
    let rm = rbuf.iter().fold(0.0f64, |a, &x| a.max(x));
    let inv = rm > 0.0;
    let h = &mut out[1..];
    for half in rbuf.chunks_exact(m) {
        for (&r, &l) in half.iter().zip(w) {
            let x = if inv { r / rm } else { r };
            if (0.0..=1.0).contains(&x) {
                h[bin_in(x, edges)] += 0.5 * l;
            }
        }
    }
    let hs: f64 = h.iter().sum();
    if hs > 0.0 {
        for x in h.iter_mut() {
            *x /= hs;
        }
    }
    out[0] = tot / radius;
}

/// The contour features of one source on both models from its full distance field — the
/// plain reference path: the oracle's algorithm literally (every face visited, every segment
/// with its own two endpoints). The stream of [`crate::descriptor`] (with [`Contours`]) gives
/// the same numbers up to rounding.
///
/// - `faces`   #F by 3 vertex indices
/// - `d`       #V distances D(i,·) of Eq. 2 from the source
/// - `xh`, `xl` #V by 3 positions of V and V^m; `rh`, `rl` their radii R
/// - `levels`  ascending t_1..t_k; `bins` histogram bins
/// - returns   `(f^h[1..], f^l[1..])`, k·(1+bins) values each: `[p_1, pd_1, …, p_k, pd_k]`
#[allow(clippy::too_many_arguments)]
pub fn source_contours(
    faces: &[[usize; 3]],
    d: &[f64],
    xh: &[[f64; 3]],
    xl: &[[f64; 3]],
    rh: f64,
    rl: f64,
    levels: &[f64],
    bins: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut c = SegmentContours::new(levels, bins);
    let lv: Vec<u8> = d.iter().map(|&x| level_index(x, levels)).collect();
    for f in faces {
        c.add_face(
            *f,
            [lv[f[0]], lv[f[1]], lv[f[2]]],
            [d[f[0]], d[f[1]], d[f[2]]],
            xh,
            xl,
        );
    }
    let per = 1 + bins;
    let mut oh = vec![0.0; levels.len() * per];
    let mut ol = vec![0.0; levels.len() * per];
    c.finish(rh, rl, &mut oh, &mut ol);
    (oh, ol)
}

/// Undirected edge ids of a face list (for [`Contours::add_face`]): per face the ids of
/// (v0,v1), (v1,v2), (v2,v0), and the number of edges. Ids follow the sorted (min, max)
/// vertex pairs.
///
/// - `faces`  #F by 3 vertex indices
/// - returns  (#F by 3 edge ids, #E)
pub fn edge_ids(faces: &[[u32; 3]]) -> (Vec<[u32; 3]>, usize) {
    let mut keys: Vec<(u64, u32)> = Vec::with_capacity(3 * faces.len());
    for (fi, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            let key = ((a.min(b) as u64) << 32) | a.max(b) as u64;
            keys.push((key, (3 * fi + k) as u32));
        }
    }
    keys.sort_unstable();
    let mut out = vec![[0u32; 3]; faces.len()];
    let mut id = 0u32;
    for (i, &(key, slot)) in keys.iter().enumerate() {
        if i > 0 && key != keys[i - 1].0 {
            id += 1;
        }
        out[slot as usize / 3][slot as usize % 3] = id;
    }
    let n = if keys.is_empty() { 0 } else { id as usize + 1 };
    (out, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_match_numpy_edges() {
        // np.histogram([0, 1/15, 0.5, 14/15, 1.0], bins=15, range=(0,1)) puts 1/15 in bin 1,
        // 14/15 in bin 14 and 1.0 in bin 14 (closed last bin).
        assert_eq!(histogram_bin(0.0, 15), Some(0));
        assert_eq!(histogram_bin(1.0 / 15.0, 15), Some(1));
        assert_eq!(histogram_bin(0.5, 15), Some(7));
        assert_eq!(histogram_bin(14.0 / 15.0, 15), Some(14));
        assert_eq!(histogram_bin(1.0, 15), Some(14));
        assert_eq!(histogram_bin(f64::NAN, 15), None);
        assert_eq!(histogram_bin(1.0000001, 15), None);
        // every edge k/15 opens bin k
        for k in 0..15 {
            assert_eq!(
                histogram_bin(k as f64 * (1.0 / 15.0), 15),
                Some(k),
                "edge {k}"
            );
        }
    }

    /// A xorshift64 stream of uniform doubles in [0, 1) from `seed` (≠ 0).
    fn uniform01(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The root- and division-free binning of [`histogram_sq`] against numpy's formula
    /// `bin_in(√q / rmax)`, on random squared distances and on those at and next to every
    /// bin threshold (in squared-distance space).
    #[test]
    fn histogram_thresholds_match_division() {
        let mut rnd = uniform01(0x9e3779b97f4a7c15u64);
        for bins in [1usize, 2, 3, 7, 15, 16, 40] {
            let edges = bin_edges(bins);
            let mut thr = vec![0.0; bins + 1];
            for trial in 0..200 {
                let scale = [1e-300, 1e-3, 0.7, 1.0, 3.0, 1e5, 1e300, 5e-320][trial % 8];
                let mut q: Vec<f64> = (0..50).map(|_| rnd() * scale).collect();
                let qmax = q.iter().fold(0.0f64, |a, &x| a.max(x));
                let rmax = qmax.sqrt();
                // squared distances at, just below and just above every threshold
                for k in 1..bins {
                    let t = sq_threshold(bin_threshold(edges[k], rmax));
                    for x in [next_down(t), t, next_up(t)] {
                        if (0.0..=qmax).contains(&x) {
                            q.push(x);
                        }
                    }
                }
                q.push(qmax);
                q.push(0.0);
                q.push(f64::NAN);
                let w: Vec<f64> = (0..q.len()).map(|i| 1.0 + i as f64).collect();
                let mut want = vec![0.0; bins];
                for (&x, &wi) in q.iter().zip(&w) {
                    let x = x.sqrt() / rmax;
                    if (0.0..=1.0).contains(&x) {
                        want[bin_in(x, &edges)] += wi;
                    }
                }
                let mut got = vec![0.0; bins];
                histogram_sq(&q, &w, &edges, &mut thr, &mut vec![0; q.len()], &mut got);
                assert_eq!(got, want, "bins {bins} scale {scale}");
            }
        }
        // rmax = 0: x = r
        let edges = bin_edges(15);
        let mut h = vec![0.0; 15];
        histogram_sq(
            &[0.0, 0.0],
            &[1.0, 2.0],
            &edges,
            &mut [0.0; 16],
            &mut [0; 2],
            &mut h,
        );
        assert_eq!(h[0], 3.0);
    }

    /// [`histogram_sq`] (its register-bins form for ≤ 16 bins with AVX2, the counted form
    /// otherwise) against the plain formula, bit for bit, from the same starting bins: NaN and
    /// infinite weights, −0.0 weights and bins, NaN distances, all-equal points, one point,
    /// rmax = 0.
    #[test]
    fn histogram_sq_matches_plain_bits() {
        fn plain(q: &[f64], w: &[f64], edges: &[f64], h: &mut [f64]) {
            let rmax = q.iter().fold(0.0f64, |a, &x| a.max(x)).sqrt();
            for (&x, &wi) in q.iter().zip(w) {
                let r = x.sqrt();
                let x = if rmax > 0.0 { r / rmax } else { r };
                if (0.0..=1.0).contains(&x) {
                    h[bin_in(x, edges)] += wi;
                }
            }
        }
        let bits = |h: &[f64]| h.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut rnd = uniform01(0x2545f4914f6cdd1du64);
        for bins in 1..=17usize {
            let edges = bin_edges(bins);
            for case in 0..12 {
                let n = [0, 1, 2, 7, 8, 9, 33, 100, 5, 64, 1, 40][case];
                let mut q: Vec<f64> = (0..n).map(|_| rnd() * 4.0).collect();
                let mut w: Vec<f64> = (0..n).map(|_| rnd()).collect();
                match case {
                    4 => q.fill(2.5), // all equal: the last bin
                    5 => q.iter_mut().step_by(3).for_each(|x| *x = f64::NAN),
                    6 => {
                        w[0] = f64::NAN;
                        w[5] = f64::INFINITY;
                        w[9] = -0.0;
                    }
                    7 => q.fill(0.0), // rmax = 0
                    9 => q.iter_mut().for_each(|x| *x = (*x * 3.0).floor()), // on the edges
                    11 => w.fill(1.0),
                    _ => {}
                }
                for h0 in [0.0, -0.0, 1.5] {
                    let mut want = vec![h0; bins];
                    want[0] = 0.0;
                    let mut got = want.clone();
                    plain(&q, &w, &edges, &mut want);
                    histogram_sq(
                        &q,
                        &w,
                        &edges,
                        &mut vec![0.0; bins + 1],
                        &mut vec![0; n],
                        &mut got,
                    );
                    assert_eq!(bits(&got), bits(&want), "bins {bins} case {case} h0 {h0}");
                }
            }
        }
    }

    /// [`sq_threshold`] is the least double whose rounded square root reaches t.
    #[test]
    fn sq_threshold_is_least() {
        for t in [
            0.0, 5e-324, 1e-310, 1e-160, 0.3, 1.0, 2.0, 7.5, 1e100, 1e154,
        ] {
            let q = sq_threshold(t);
            assert!(q.sqrt() >= t, "{t}");
            assert!(q == 0.0 || next_down(q).sqrt() < t, "{t}");
        }
    }

    /// [`level_indices`] (AVX2 when present) is [`level_index`] per distance: on the levels,
    /// next to them, NaN, ±∞, −0.0, for row lengths around multiples of 8 and up to 254 levels.
    #[test]
    fn level_indices_match_level_index() {
        for nl in [1usize, 2, 10, 33, 254] {
            let t: Vec<f64> = (1..=nl).map(|j| j as f64 * 0.37).collect();
            let mut d: Vec<f64> = Vec::new();
            for &x in &t {
                d.extend([next_down(x), x, next_up(x)]);
            }
            d.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, 0.0, 1e300]);
            for n in [0, 1, 7, 8, 9, 16, 17, d.len()] {
                let d = &d[d.len() - n.min(d.len())..];
                let mut l = vec![7u8; d.len()];
                level_indices(d, &t, &mut l);
                let want: Vec<u8> = d.iter().map(|&x| level_index(x, &t)).collect();
                assert_eq!(l, want, "{nl} levels, {n} distances");
            }
        }
    }

    #[test]
    fn level_index_is_inside_count() {
        let t = ShapeContextParams::default().level_values(40.0);
        assert_eq!(t[0], 1.0);
        assert_eq!(level_index(0.0, &t), 0);
        assert_eq!(level_index(0.999, &t), 0);
        assert_eq!(level_index(1.0, &t), 1); // d == t is outside
        assert_eq!(level_index(9.5, &t), 9);
        assert_eq!(level_index(1e9, &t), 10);
    }

    #[test]
    fn square_ring_contour() {
        // A 3x3 grid of unit squares, distance = Chebyshev-like field: centre vertex inside.
        // Vertices (x, y) for x, y in 0..4; the field is |x-1.5| + |y-1.5| (diamond).
        let mut v = Vec::new();
        let mut d = Vec::new();
        for y in 0..4 {
            for x in 0..4 {
                v.push([x as f64, y as f64, 0.0]);
                d.push((x as f64 - 1.5).abs() + (y as f64 - 1.5).abs());
            }
        }
        let mut f = Vec::new();
        for y in 0..3 {
            for x in 0..3 {
                let i = y * 4 + x;
                f.push([i, i + 1, i + 5]);
                f.push([i, i + 5, i + 4]);
            }
        }
        let levels = [2.0];
        let (h, l) = source_contours(&f, &d, &v, &v, 1.0, 2.0, &levels, 15);
        // the level-2 set of the diamond field crosses the grid in a closed polygon around
        // the 4 centre vertices (d = 1): every crossing point is at distance ≤ the max, and the
        // low model (same positions, R = 2) has half the perimeter.
        assert!(h[0] > 0.0);
        assert!((l[0] - h[0] / 2.0).abs() < 1e-15);
        let s: f64 = h[1..].iter().sum();
        assert!((s - 1.0).abs() < 1e-12);
        assert_eq!(&h[1..], &l[1..]);
        // symmetric contour about the centre (1.5, 1.5): the farthest points normalise to 1
        assert!(h[15] > 0.0, "{h:?}");
    }

    /// The stream's kernel ([`Contours`]) against the per-face reference on a grid with a
    /// radial field, including a low model collapsed to a point (every segment of length 0:
    /// unit weights).
    #[test]
    fn edge_kernel_matches_segment_kernel() {
        let k = 12;
        let mut v = Vec::new();
        let mut d = Vec::new();
        for y in 0..k {
            for x in 0..k {
                let (fx, fy) = (x as f64 * 0.7 + 0.1 * y as f64, y as f64 * 0.6);
                v.push([fx, fy, 0.05 * (fx * fy).sin()]);
                d.push(((fx - 3.0).powi(2) + (fy - 3.3).powi(2)).sqrt());
            }
        }
        let mut f = Vec::new();
        for y in 0..k - 1 {
            for x in 0..k - 1 {
                let i = y * k + x;
                f.push([i, i + 1, i + k + 1]);
                f.push([i, i + k + 1, i + k]);
            }
        }
        let levels: Vec<f64> = (1..=10).map(|j| 0.45 * j as f64).collect();
        let f32s: Vec<[u32; 3]> = f.iter().map(|t| t.map(|x| x as u32)).collect();
        let (fe, ne) = edge_ids(&f32s);
        let collapsed = vec![[1.0, 2.0, 3.0]; v.len()];
        for low in [&v, &collapsed] {
            let (rh, rl) = (2.0, 3.0);
            let (sh, sl) = source_contours(&f, &d, &v, low, rh, rl, &levels, 15);
            let mut c = Contours::new(&levels, 15, ne);
            for _ in 0..2 {
                // twice: the second source must not see the first one's points
                c.begin();
                let lv: Vec<u8> = d.iter().map(|&x| level_index(x, &levels)).collect();
                for (t, e) in f.iter().zip(&fe) {
                    c.add_face(*t, *e, [lv[t[0]], lv[t[1]], lv[t[2]]], &|i| d[i], &v, low);
                }
                let mut oh = vec![0.0; 160];
                let mut ol = vec![0.0; 160];
                c.finish(rh, rl, &mut oh, &mut ol);
                for q in 0..160 {
                    assert!((oh[q] - sh[q]).abs() < 1e-12, "h {q}: {} {}", oh[q], sh[q]);
                    assert!((ol[q] - sl[q]).abs() < 1e-12, "l {q}: {} {}", ol[q], sl[q]);
                }
            }
            assert!(c.n_segments() > 100 && c.n_points() > 100);
            if std::ptr::eq(low, &collapsed) {
                // zero perimeter, but a histogram with unit weights
                assert_eq!(sl[0], 0.0);
                assert!((sl[1..16].iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn empty_contour_is_zero() {
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let (h, _) = source_contours(&[[0, 1, 2]], &[5.0, 6.0, 7.0], &v, &v, 1.0, 1.0, &[1.0], 15);
        assert!(h.iter().all(|&x| x == 0.0));
    }
}
