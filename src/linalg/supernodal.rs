//! A multi-right-hand-side triangular solve kernel for faer's supernodal `LLᵀ` factor.
//!
//! faer's own supernodal solve calls its general triangular-solve and GEMM routines once per
//! supernode; a mesh Laplacian's factor has thousands of tiny supernodes, so that solve is
//! dominated by per-call overhead (≈ 1 GFLOP/s measured). This kernel instead keeps the
//! right-hand sides **row-major** (`B` values per row, contiguous) and runs straight loops
//! over the supernode columns: every update is a `B`-wide vector operation, the factor is
//! streamed once forward and once backward. `B` is a compile-time width (1, 2, 4, 8); the
//! code is compiled twice, for AVX2 and for the baseline, and chosen at run time.
//! No fused multiply-add is used, so both paths give identical results.
//!
//! **Two threads over the elimination tree.** When the supernodal elimination tree splits
//! well ([`TreeSplit`]), the supernodes are divided into two *groups* — disjoint unions of
//! whole subtrees of about equal work — and the *top*, the ancestor-closed rest (the
//! separators near the root). The forward sweep runs the two groups side by side: each
//! writes its own columns of the right-hand sides and collects its updates of the top's
//! rows in a private buffer; the buffers are then added (group 0's first) and the top is
//! swept sequentially. The backward sweep runs the top first, then the two groups side by
//! side (they only read the top's rows). The split depends on the factor's structure alone
//! and the groups run the same operations in the same order with one thread or two, so the
//! result is bit-identical for every thread count. A two-way split by columns of the
//! right-hand sides measured slower (each thread streams the whole factor); this one
//! streams each part of the factor once.

use faer::Par;
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;

/// The supernode structure of a factor, copied out of faer's symbolic object.
#[derive(Clone, Debug)]
pub(crate) struct SupernodePlan {
    /// First column of each supernode, and one past the last (`n_super + 1` entries).
    begin: Vec<usize>,
    /// Offsets into `rows` (`n_super + 1` entries).
    row_ptr: Vec<usize>,
    /// Off-diagonal row pattern of each supernode (rows below its diagonal block).
    rows: Vec<usize>,
    /// Offset of each supernode's column-major value block in the factor values.
    val_ptr: Vec<usize>,
    /// The supernodes in the order of the sequential sweeps (all of them, or the top of
    /// `split`), ascending.
    top: Vec<usize>,
    /// The two-group split of the elimination tree, when it pays.
    split: Option<TreeSplit>,
}

/// Two groups of whole subtrees of the supernodal elimination tree (module docs).
#[derive(Clone, Debug)]
struct TreeSplit {
    /// Supernodes of each group, ascending.
    groups: [Vec<usize>; 2],
    /// Per supernode of a group: how many leading entries of its row pattern lie in its
    /// group (the rest lie in the top).
    inner: Vec<usize>,
    /// The columns of the top supernodes, ascending: the rows of the groups' buffers.
    top_cols: Vec<usize>,
    /// `slot[c]`: position of column c in `top_cols` (`usize::MAX` for group columns).
    slot: Vec<usize>,
}

/// Factors smaller than this (stored values) are solved sequentially: a solve then takes
/// tens of microseconds and the two hand-offs between threads would not pay.
const SPLIT_MIN_VALUES: usize = 1 << 16;
/// The split is used only when its critical path (top + larger group) is at most this
/// fraction of the whole factor's work.
const SPLIT_MAX_RATIO: f64 = 0.8;

impl SupernodePlan {
    pub(crate) fn new(s: &SymbolicSupernodalCholesky<usize>) -> Self {
        let ns = s.n_supernodes();
        let mut begin = s.supernode_begin()[..ns].to_vec();
        begin.push(s.supernode_end()[ns - 1]);
        let rp = s.col_ptr_for_row_idx();
        let row_ptr = rp[..=ns].to_vec();
        let rows = s.row_idx()[..rp[ns]].to_vec();
        let val_ptr = s.col_ptr_for_val()[..=ns].to_vec();
        let n = begin[ns];
        // the solve kernel relies on these (it indexes without bounds checks)
        assert!(
            rows.iter().all(|&r| r < n),
            "supernodal pattern row out of range"
        );
        assert!(
            begin.windows(2).all(|w| w[0] <= w[1]),
            "supernode columns not ordered"
        );
        let mut plan = SupernodePlan {
            begin,
            row_ptr,
            rows,
            val_ptr,
            top: (0..ns).collect(),
            split: None,
        };
        if let Some((top, split)) = plan.tree_split() {
            plan.top = top;
            plan.split = Some(split);
        }
        plan
    }

    /// The two-group split of the elimination tree (module docs) and the top's supernodes,
    /// or `None` when the factor is small or the tree does not split well.
    ///
    /// Work of a supernode = its stored lower-trapezoid values. Greedy: start from the
    /// roots' subtrees, repeatedly move the root of the largest remaining subtree into the
    /// top (its children's subtrees become candidates), and after each move deal the
    /// candidates to two groups by decreasing work (each to the lighter group); keep the
    /// deal with the shortest critical path `top + max(group)`.
    fn tree_split(&self) -> Option<(Vec<usize>, TreeSplit)> {
        let ns = self.begin.len() - 1;
        let n = self.begin[ns];
        let mut sn_of = vec![0usize; n];
        for s in 0..ns {
            sn_of[self.begin[s]..self.begin[s + 1]].fill(s);
        }
        let mut parent = vec![usize::MAX; ns];
        let mut work = vec![0usize; ns];
        for s in 0..ns {
            let np = self.row_ptr[s + 1] - self.row_ptr[s];
            work[s] = self.work(s);
            if np > 0 {
                let p = sn_of[self.rows[self.row_ptr[s]]];
                // the sweeps' ordering argument needs parents after children
                if p <= s {
                    return None;
                }
                parent[s] = p;
            }
        }
        let total: usize = work.iter().sum();
        if total < SPLIT_MIN_VALUES {
            return None;
        }
        let mut subtree = work.clone();
        let mut children = vec![Vec::new(); ns];
        for s in 0..ns {
            if parent[s] != usize::MAX {
                subtree[parent[s]] += subtree[s];
                children[parent[s]].push(s);
            }
        }
        let mut cand: Vec<usize> = (0..ns).filter(|&s| parent[s] == usize::MAX).collect();
        let mut top_work = 0usize;
        let mut moved: Vec<usize> = Vec::new();
        // (critical path, moves into the top, candidate roots, their groups)
        let mut best: Option<(usize, usize, Vec<usize>, Vec<u8>)> = None;
        for _ in 0..256 {
            cand.sort_by(|&a, &b| subtree[b].cmp(&subtree[a]).then(a.cmp(&b)));
            let mut load = [0usize; 2];
            let mut assign = Vec::with_capacity(cand.len());
            for &c in &cand {
                let g = usize::from(load[1] < load[0]);
                load[g] += subtree[c];
                assign.push(g as u8);
            }
            let path = top_work + load[0].max(load[1]);
            if best.as_ref().is_none_or(|b| path < b.0) {
                best = Some((path, moved.len(), cand.clone(), assign));
            }
            let Some(&largest) = cand.first() else { break };
            if top_work >= best.as_ref().map_or(usize::MAX, |b| b.0) / 2 {
                break;
            }
            cand.remove(0);
            top_work += work[largest];
            moved.push(largest);
            cand.extend_from_slice(&children[largest]);
        }
        let (path, n_moved, roots, assign) = best?;
        if n_moved == 0 || path as f64 > SPLIT_MAX_RATIO * total as f64 {
            return None;
        }
        // members of each group: the candidate subtrees, whole
        let mut group_of = vec![u8::MAX; ns];
        let mut stack = Vec::new();
        for (&r, &g) in roots.iter().zip(&assign) {
            stack.push(r);
            while let Some(s) = stack.pop() {
                group_of[s] = g;
                stack.extend_from_slice(&children[s]);
            }
        }
        let groups = [0u8, 1].map(|g| (0..ns).filter(|&s| group_of[s] == g).collect());
        let top: Vec<usize> = (0..ns).filter(|&s| group_of[s] == u8::MAX).collect();
        let mut slot = vec![usize::MAX; n];
        let mut top_cols = Vec::new();
        for &s in &top {
            for c in self.begin[s]..self.begin[s + 1] {
                slot[c] = top_cols.len();
                top_cols.push(c);
            }
        }
        // a group supernode's pattern: its own group's rows (its ancestors inside the
        // subtree, columns before the subtree root's end) first, then the top's
        let mut inner = vec![0usize; ns];
        for s in 0..ns {
            if group_of[s] == u8::MAX {
                continue;
            }
            let pat = &self.rows[self.row_ptr[s]..self.row_ptr[s + 1]];
            let k = pat.partition_point(|&r| slot[r] == usize::MAX);
            if pat[k..].iter().any(|&r| slot[r] == usize::MAX)
                || pat[..k].iter().any(|&r| group_of[sn_of[r]] != group_of[s])
            {
                return None;
            }
            inner[s] = k;
        }
        Some((
            top,
            TreeSplit {
                groups,
                inner,
                top_cols,
                slot,
            },
        ))
    }
}

/// Where the forward sweep of a group sends its updates of the top's rows.
struct TopScatter<'a> {
    inner: &'a [usize],
    slot: &'a [usize],
    /// The group's buffer, `top_cols.len()` rows of `B` values.
    buf: *mut f64,
}

/// A raw pointer to the right-hand sides shared by the two groups, which write disjoint
/// rows (their own columns) and read only rows they own or that no one writes meanwhile.
#[derive(Clone, Copy)]
struct SharedRhs(*mut f64);
// SAFETY: see the type's docs; the sweeps below uphold the disjointness.
unsafe impl Send for SharedRhs {}
unsafe impl Sync for SharedRhs {}
impl SharedRhs {
    fn get(self) -> *mut f64 {
        self.0
    }
}

/// Forward sweep `L y = x` over the supernodes `list` (ascending). With `scatter`, the
/// pattern rows past `inner[s]` (the top's) are updated in the scatter buffer instead of x.
///
/// # Safety
/// `x` holds n·B values; the plan's invariants hold (rows < n); with `scatter`, `buf` holds
/// `top_cols.len()`·B values and `slot` maps every top row to a valid row of it.
#[inline(always)]
unsafe fn forward_generic<const B: usize>(
    plan: &SupernodePlan,
    l: &[f64],
    xp: *mut f64,
    list: &[usize],
    scatter: Option<&TopScatter<'_>>,
) {
    // SAFETY: the caller's contract; `ls` slices are bounds-checked.
    unsafe {
        for &s in list {
            let (c0, nc, pat, ls) = plan.block(l, s);
            let nr = nc + pat.len();
            let k = scatter.map_or(pat.len(), |sc| sc.inner[s]);
            for j in 0..nc {
                let col = &ls[j * nr..(j + 1) * nr];
                let d = 1.0 / col[j];
                let pj = xp.add((c0 + j) * B);
                let mut xj = [0.0; B];
                for c in 0..B {
                    xj[c] = *pj.add(c) * d;
                    *pj.add(c) = xj[c];
                }
                for i in j + 1..nc {
                    let lij = col[i];
                    let pi = xp.add((c0 + i) * B);
                    for c in 0..B {
                        *pi.add(c) -= lij * xj[c];
                    }
                }
                let off = &col[nc..];
                for (r, &row) in pat[..k].iter().enumerate() {
                    let lij = *off.get_unchecked(r);
                    let pi = xp.add(row * B);
                    for c in 0..B {
                        *pi.add(c) -= lij * xj[c];
                    }
                }
                if let Some(sc) = scatter {
                    for (r, &row) in pat.iter().enumerate().skip(k) {
                        let lij = *off.get_unchecked(r);
                        let pi = sc.buf.add(*sc.slot.get_unchecked(row) * B);
                        for c in 0..B {
                            *pi.add(c) -= lij * xj[c];
                        }
                    }
                }
            }
        }
    }
}

/// Backward sweep `Lᵀ z = y` over the supernodes `list` (visited in descending order).
///
/// # Safety
/// `x` holds n·B values; the plan's invariants hold (rows < n).
#[inline(always)]
unsafe fn backward_generic<const B: usize>(
    plan: &SupernodePlan,
    l: &[f64],
    xp: *mut f64,
    list: &[usize],
) {
    // SAFETY: the caller's contract; `ls` slices are bounds-checked.
    unsafe {
        for &s in list.iter().rev() {
            let (c0, nc, pat, ls) = plan.block(l, s);
            let nr = nc + pat.len();
            for j in (0..nc).rev() {
                let col = &ls[j * nr..(j + 1) * nr];
                let mut acc = [0.0; B];
                let off = &col[nc..];
                for (r, &row) in pat.iter().enumerate() {
                    let lij = *off.get_unchecked(r);
                    let pi = xp.add(row * B);
                    for c in 0..B {
                        acc[c] += lij * *pi.add(c);
                    }
                }
                for i in j + 1..nc {
                    let lij = col[i];
                    let pi = xp.add((c0 + i) * B);
                    for c in 0..B {
                        acc[c] += lij * *pi.add(c);
                    }
                }
                let d = 1.0 / col[j];
                let pj = xp.add((c0 + j) * B);
                for c in 0..B {
                    *pj.add(c) = (*pj.add(c) - acc[c]) * d;
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn forward_avx2<const B: usize>(
    plan: &SupernodePlan,
    l: &[f64],
    xp: *mut f64,
    list: &[usize],
    scatter: Option<&TopScatter<'_>>,
) {
    // SAFETY: forwarded contract.
    unsafe { forward_generic::<B>(plan, l, xp, list, scatter) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn backward_avx2<const B: usize>(
    plan: &SupernodePlan,
    l: &[f64],
    xp: *mut f64,
    list: &[usize],
) {
    // SAFETY: forwarded contract.
    unsafe { backward_generic::<B>(plan, l, xp, list) }
}

/// [`forward_generic`], AVX2-compiled when the CPU has it (same results: no FMA).
///
/// # Safety
/// As [`forward_generic`].
unsafe fn forward<const B: usize>(
    plan: &SupernodePlan,
    l: &[f64],
    xp: *mut f64,
    list: &[usize],
    scatter: Option<&TopScatter<'_>>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if super::has_avx2() {
            // SAFETY: the CPU supports AVX2; forwarded contract.
            unsafe { forward_avx2::<B>(plan, l, xp, list, scatter) };
            return;
        }
    }
    // SAFETY: forwarded contract.
    unsafe { forward_generic::<B>(plan, l, xp, list, scatter) }
}

/// [`backward_generic`], AVX2-compiled when the CPU has it.
///
/// # Safety
/// As [`backward_generic`].
unsafe fn backward<const B: usize>(plan: &SupernodePlan, l: &[f64], xp: *mut f64, list: &[usize]) {
    #[cfg(target_arch = "x86_64")]
    {
        if super::has_avx2() {
            // SAFETY: the CPU supports AVX2; forwarded contract.
            unsafe { backward_avx2::<B>(plan, l, xp, list) };
            return;
        }
    }
    // SAFETY: forwarded contract.
    unsafe { backward_generic::<B>(plan, l, xp, list) }
}

fn solve_width<const B: usize>(plan: &SupernodePlan, l: &[f64], x: &mut [f64], par: Par) {
    let ns = plan.begin.len() - 1;
    let n = plan.begin[ns];
    assert!(
        x.len() >= n * B,
        "solve_row_major: right-hand side too short"
    );
    assert!(
        l.len() >= plan.val_ptr[ns],
        "solve_row_major: factor values too short"
    );
    let xp = SharedRhs(x.as_mut_ptr());
    // SAFETY (all sweeps): every row index is < n (checked in `SupernodePlan::new`), so
    // `xp.add(row * B + c)` with c < B stays inside x (length ≥ n·B). The two groups write
    // only their own columns and their own buffer (slots < top_cols.len() for every top
    // row), and read only their own columns (forward) or their own and the top's, which
    // nothing writes while they run (backward).
    unsafe {
        if let Some(sp) = &plan.split {
            let nt = sp.top_cols.len();
            let mut bufs = vec![0.0; 2 * nt * B];
            let (b0, b1) = bufs.split_at_mut(nt * B);
            let (p0, p1) = (SharedRhs(b0.as_mut_ptr()), SharedRhs(b1.as_mut_ptr()));
            let group = |g: usize, buf: SharedRhs| {
                let sc = TopScatter {
                    inner: &sp.inner,
                    slot: &sp.slot,
                    buf: buf.get(),
                };
                forward::<B>(plan, l, xp.get(), &sp.groups[g], Some(&sc));
            };
            super::join(par, || group(0, p0), || group(1, p1));
            for (t, &c) in sp.top_cols.iter().enumerate() {
                for k in 0..B {
                    let v = &mut x[c * B + k];
                    *v = (*v + b0[t * B + k]) + b1[t * B + k];
                }
            }
        }
        let xp = SharedRhs(x.as_mut_ptr());
        forward::<B>(plan, l, xp.get(), &plan.top, None);
        backward::<B>(plan, l, xp.get(), &plan.top);
        if let Some(sp) = &plan.split {
            super::join(
                par,
                || backward::<B>(plan, l, xp.get(), &sp.groups[0]),
                || backward::<B>(plan, l, xp.get(), &sp.groups[1]),
            );
        }
    }
}

/// Solves `L Lᵀ X = X` in place for `b` right-hand sides stored row-major in `x`
/// (`x[i*b + c]`, length n·b), in the factor's (permuted) order. `b` must be 1, 2, 4 or 8.
/// Under `Par::Rayon` the two halves of the elimination tree run on two threads (module
/// docs); the result is the same bits for every `par`.
pub(crate) fn solve_row_major(plan: &SupernodePlan, l: &[f64], x: &mut [f64], b: usize, par: Par) {
    match b {
        1 => solve_width::<1>(plan, l, x, par),
        2 => solve_width::<2>(plan, l, x, par),
        4 => solve_width::<4>(plan, l, x, par),
        8 => solve_width::<8>(plan, l, x, par),
        _ => panic!("solve_row_major: unsupported width {b}"),
    }
}

impl SupernodePlan {
    /// The work of supernode `s`: its stored lower-trapezoid values (#columns·(#columns+1)/2
    /// plus #columns·#pattern rows), what one sweep reads of it.
    fn work(&self, s: usize) -> usize {
        let nc = self.begin[s + 1] - self.begin[s];
        nc * (nc + 1) / 2 + nc * (self.row_ptr[s + 1] - self.row_ptr[s])
    }

    /// The supernode `s` of the factor values `l`: its first column, #columns, row pattern
    /// (below its diagonal block) and column-major value block (#columns + #pattern rows by
    /// #columns).
    #[inline(always)]
    fn block<'a>(&'a self, l: &'a [f64], s: usize) -> (usize, usize, &'a [usize], &'a [f64]) {
        let c0 = self.begin[s];
        let nc = self.begin[s + 1] - c0;
        let pat = &self.rows[self.row_ptr[s]..self.row_ptr[s + 1]];
        let nr = nc + pat.len();
        (c0, nc, pat, &l[self.val_ptr[s]..self.val_ptr[s] + nr * nc])
    }

    /// The work of the top and of the two groups when the solves split the elimination tree
    /// (`None`: sequential).
    pub(crate) fn split_summary(&self) -> Option<(usize, usize, usize)> {
        let sp = self.split.as_ref()?;
        let w = |list: &[usize]| -> usize { list.iter().map(|&s| self.work(s)).sum() };
        Some((w(&self.top), w(&sp.groups[0]), w(&sp.groups[1])))
    }
}
