//! Weighted undirected graphs in compressed adjacency form and Dijkstra shortest paths on them
//! (the mesh edge graph of the benchmark's cut discrepancy, the dual graph of k-means).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// An undirected graph with non-negative edge weights, adjacency stored compressed
/// (CSR): the neighbours of node `u` are `nbr[start[u]..start[u+1]]` with weights `w[..]`.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    start: Vec<usize>,
    nbr: Vec<u32>,
    w: Vec<f64>,
}

/// A heap entry ordered by smallest distance first (ties: smaller node first, for determinism).
#[derive(Clone, Copy, PartialEq)]
struct Entry {
    d: f64,
    u: u32,
}
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        o.d.total_cmp(&self.d).then_with(|| o.u.cmp(&self.u))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl Graph {
    /// Builds the graph on `n` nodes from undirected `edges` `(u, v, weight)`; each edge is
    /// stored in both directions. Parallel edges are kept (Dijkstra does not mind).
    pub fn from_edges(n: usize, edges: &[(u32, u32, f64)]) -> Self {
        let mut deg = vec![0usize; n + 1];
        for &(u, v, _) in edges {
            deg[u as usize] += 1;
            deg[v as usize] += 1;
        }
        let mut start = vec![0usize; n + 1];
        for i in 0..n {
            start[i + 1] = start[i] + deg[i];
        }
        let mut fill = start.clone();
        let m = start[n];
        let mut nbr = vec![0u32; m];
        let mut w = vec![0.0; m];
        for &(u, v, wt) in edges {
            let (u, v) = (u as usize, v as usize);
            nbr[fill[u]] = v as u32;
            w[fill[u]] = wt;
            fill[u] += 1;
            nbr[fill[v]] = u as u32;
            w[fill[v]] = wt;
            fill[v] += 1;
        }
        Graph { start, nbr, w }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Neighbours of `u` with the edge weights.
    pub fn neighbours(&self, u: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.start[u]..self.start[u + 1];
        self.nbr[r.clone()]
            .iter()
            .zip(&self.w[r])
            .map(|(&v, &w)| (v as usize, w))
    }

    /// Multi-source Dijkstra: `dist[u]` = length of the shortest path from the nearest source
    /// (`unreached` where no path exists); `owner[u]` (if given) = index into `sources` of that
    /// nearest source (ties: the source popped first), `usize::MAX` where unreached.
    ///
    /// - `sources` node ids (duplicates allowed)
    /// - `dist` #nodes, overwritten
    pub fn dijkstra(
        &self,
        sources: &[usize],
        unreached: f64,
        dist: &mut [f64],
        mut owner: Option<&mut [usize]>,
    ) {
        dist.iter_mut().for_each(|d| *d = unreached);
        if let Some(o) = owner.as_deref_mut() {
            o.iter_mut().for_each(|x| *x = usize::MAX);
        }
        let mut heap = BinaryHeap::with_capacity(sources.len().max(16));
        for (k, &s) in sources.iter().enumerate() {
            // A repeated source keeps the first index that named it.
            if dist[s] != 0.0 {
                dist[s] = 0.0;
                if let Some(o) = owner.as_deref_mut() {
                    o[s] = k;
                }
                heap.push(Entry {
                    d: 0.0,
                    u: s as u32,
                });
            }
        }
        while let Some(Entry { d, u }) = heap.pop() {
            let u = u as usize;
            if d > dist[u] {
                continue;
            }
            let ow = owner.as_deref().map(|o| o[u]);
            for (v, w) in self.neighbours(u) {
                let nd = d + w;
                if nd < dist[v] {
                    dist[v] = nd;
                    if let (Some(o), Some(ow)) = (owner.as_deref_mut(), ow) {
                        o[v] = ow;
                    }
                    heap.push(Entry { d: nd, u: v as u32 });
                }
            }
        }
    }

    /// Single-source Dijkstra restricted to the nodes where `allowed` holds (the source must be
    /// one), calling `visit(node, distance)` as each node is settled, in order of distance.
    /// `dist` must be `f64::INFINITY` everywhere on entry and is restored to it on return, so
    /// one buffer serves many calls; `touched` is scratch. Cost: the size of the allowed region.
    pub fn dijkstra_within(
        &self,
        source: usize,
        allowed: impl Fn(usize) -> bool,
        dist: &mut [f64],
        touched: &mut Vec<usize>,
        mut visit: impl FnMut(usize, f64),
    ) {
        let mut heap = BinaryHeap::new();
        touched.clear();
        dist[source] = 0.0;
        touched.push(source);
        heap.push(Entry {
            d: 0.0,
            u: source as u32,
        });
        while let Some(Entry { d, u }) = heap.pop() {
            let u = u as usize;
            if d > dist[u] {
                continue;
            }
            visit(u, d);
            for (v, w) in self.neighbours(u) {
                let nd = d + w;
                if nd < dist[v] && allowed(v) {
                    if dist[v] == f64::INFINITY {
                        touched.push(v);
                    }
                    dist[v] = nd;
                    heap.push(Entry { d: nd, u: v as u32 });
                }
            }
        }
        for &t in touched.iter() {
            dist[t] = f64::INFINITY;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_graph_distances_and_owners() {
        // 0 -1- 1 -2- 2 -1- 3, plus an isolated node 4
        let g = Graph::from_edges(5, &[(0, 1, 1.0), (1, 2, 2.0), (2, 3, 1.0)]);
        let mut d = vec![0.0; 5];
        let mut o = vec![0; 5];
        g.dijkstra(&[0, 3], f64::INFINITY, &mut d, Some(&mut o));
        assert_eq!(&d[..4], &[0.0, 1.0, 1.0, 0.0]);
        assert_eq!(d[4], f64::INFINITY);
        assert_eq!(&o[..4], &[0, 0, 1, 1]);
        assert_eq!(o[4], usize::MAX);
        let allowed = [true, true, true, false, true];
        let mut buf = vec![f64::INFINITY; 5];
        let mut t = Vec::new();
        let mut seen = Vec::new();
        g.dijkstra_within(
            1,
            |v| allowed[v],
            &mut buf,
            &mut t,
            |v, d| seen.push((v, d)),
        );
        assert_eq!(seen, vec![(1, 0.0), (0, 1.0), (2, 2.0)]);
        assert!(buf.iter().all(|x| *x == f64::INFINITY));
    }
}
