//! Assignment of markers (rows) to points (columns): the paper's greedy mapping and an
//! optimal one-to-one assignment with explicit costs for "occluded" and "ghost".
//!
//! A cost matrix is `costs[marker][point]`. Entries that are NaN, infinite or above the
//! `gate` are forbidden: such a pair is never assigned. A row shorter than the first row
//! has its missing entries forbidden (nothing here panics on ragged input).
//!
//! The total cost of an assignment (what [`optimal`] minimises, [`total_cost`] evaluates) is
//! the sum of the assigned entries, plus `occluded_cost` for every marker left without a
//! point, plus `ghost_cost` for every point left without a marker.
//!
//! The optimal assignment pads the problem with one dummy column per marker ("occluded",
//! cost `occluded_cost`) and folds the ghost cost into the real entries (`c − ghost_cost`:
//! a point that gets a marker is no longer a ghost), then solves the rectangular problem
//! with the shortest-augmenting-path Hungarian algorithm (Kuhn 1955, Munkres 1957; the
//! potentials formulation of Jonker & Volgenant 1987) directly in `f64`, in
//! `O(n² (n + m))` for `n` markers and `m` points. This is exactly the classical square
//! padding (dummy rows for ghosts, dummy columns for occlusions, zero dummy–dummy block)
//! with the dummy rows eliminated.

/// The paper's mapping `M` made one-to-one (Lien §4.2): every pair within the gate, taken in
/// increasing order of cost (ties: smaller marker index, then smaller point index), is
/// assigned when both its marker and its point are still free. When no two points have the
/// same nearest marker this is exactly "each new point to the marker of minimum cost"; a
/// conflict is resolved in favour of the cheaper pair. Markers left without a point are the
/// occluded ones; points left without a marker are new (reappearing markers, or ghosts).
///
/// Returns, per marker, the index of its point.
pub fn greedy(costs: &[Vec<f64>], gate: f64) -> Vec<Option<usize>> {
    let m = costs.first().map_or(0, Vec::len);
    let mut pairs = Vec::new();
    let mut out = vec![None; costs.len()];
    let mut point_used = vec![false; m];
    greedy_into(
        costs.len(),
        m,
        |i, j| costs[i].get(j).copied().unwrap_or(f64::INFINITY),
        gate,
        &mut pairs,
        &mut point_used,
        &mut out,
    );
    out
}

pub(crate) fn greedy_into(
    n: usize,
    m: usize,
    cost: impl Fn(usize, usize) -> f64,
    gate: f64,
    pairs: &mut Vec<(f64, usize, usize)>,
    point_used: &mut Vec<bool>,
    out: &mut Vec<Option<usize>>,
) {
    pairs.clear();
    for i in 0..n {
        for j in 0..m {
            let c = cost(i, j);
            if allowed(c, gate) {
                pairs.push((c, i, j));
            }
        }
    }
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    out.clear();
    out.resize(n, None);
    point_used.clear();
    point_used.resize(m, false);
    for &(_, i, j) in pairs.iter() {
        if out[i].is_none() && !point_used[j] {
            out[i] = Some(j);
            point_used[j] = true;
        }
    }
}

#[inline]
fn allowed(c: f64, gate: f64) -> bool {
    c.is_finite() && c <= gate
}

/// The padded problem of [`Hungarian::solve`]: `n` markers, `m` points and `n` dummy
/// columns, its entries reduced by the ghost cost.
struct Padded<C, O> {
    n: usize,
    m: usize,
    cost: C,
    gate: f64,
    occluded_cost: O,
    /// The ghost cost, sanitized.
    ghost: f64,
}

impl<C: Fn(usize, usize) -> f64, O: Fn(usize) -> f64> Padded<C, O> {
    /// A real column's entry: `cost − ghost` inside the gate, else +∞.
    #[inline]
    fn real(&self, i: usize, j: usize) -> f64 {
        let c = (self.cost)(i, j);
        if allowed(c, self.gate) {
            c - self.ghost
        } else {
            f64::INFINITY
        }
    }

    /// Every dummy column's entry of row `i`: its occlusion cost, sanitized.
    #[inline]
    fn dummy(&self, i: usize) -> f64 {
        sanitize_unassigned((self.occluded_cost)(i))
    }
}

/// The optimal one-to-one assignment with the same cost for an occluded marker and for a
/// ghost point (`unassigned_cost`): see [`optimal_with`].
pub fn optimal(costs: &[Vec<f64>], gate: f64, unassigned_cost: f64) -> Vec<Option<usize>> {
    optimal_with(costs, gate, unassigned_cost, unassigned_cost)
}

/// The one-to-one assignment of minimum [`total_cost`]: entries above `gate` (or not finite)
/// are never used; a marker without a point costs `occluded_cost`, a point without a marker
/// `ghost_cost`. So a pair is only made when its cost is below `occluded_cost + ghost_cost`
/// (and the gate), and a conflict is resolved globally. Non-finite or negative unassigned
/// costs are treated as a very large cost (`1e12`) and `0` respectively.
///
/// Returns, per marker, the index of its point.
pub fn optimal_with(
    costs: &[Vec<f64>],
    gate: f64,
    occluded_cost: f64,
    ghost_cost: f64,
) -> Vec<Option<usize>> {
    let m = costs.first().map_or(0, Vec::len);
    let mut h = Hungarian::default();
    let mut out = Vec::new();
    h.solve(
        costs.len(),
        m,
        |i, j| costs[i].get(j).copied().unwrap_or(f64::INFINITY),
        None,
        gate,
        |_| occluded_cost,
        ghost_cost,
        &mut out,
    );
    out
}

/// Per row of a cost matrix, the columns whose entry may be finite (row `i`'s are
/// `cols[start[i]..start[i + 1]]`, ascending); every other entry is +∞. (An identification
/// frame's markers have a point or two inside their gate, of twenty.)
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sparse<'a> {
    pub(crate) start: &'a [usize],
    pub(crate) cols: &'a [usize],
}

/// The columns of a row to visit: all, or a [`Sparse`] row's.
enum Columns<'a> {
    All(std::ops::Range<usize>),
    Listed(std::slice::Iter<'a, usize>),
}

impl Iterator for Columns<'_> {
    type Item = usize;

    #[inline]
    fn next(&mut self) -> Option<usize> {
        match self {
            Columns::All(r) => r.next(),
            Columns::Listed(it) => it.next().copied(),
        }
    }
}

/// The total cost of an assignment (per marker, its point): assigned entries, plus
/// `occluded_cost` per marker without a point, plus `ghost_cost` per point without a marker.
/// A forbidden entry (above the gate, non-finite, or out of range) or a point used twice
/// makes the total infinite.
pub fn total_cost(
    costs: &[Vec<f64>],
    assignment: &[Option<usize>],
    gate: f64,
    occluded_cost: f64,
    ghost_cost: f64,
) -> f64 {
    let m = costs.first().map_or(0, Vec::len);
    let mut used = vec![false; m];
    let mut total = 0.0;
    for (i, a) in assignment.iter().enumerate() {
        match a {
            None => total += occluded_cost,
            Some(j) => {
                let c = costs
                    .get(i)
                    .and_then(|r| r.get(*j))
                    .copied()
                    .unwrap_or(f64::INFINITY);
                if !allowed(c, gate) || *j >= m || used[*j] {
                    return f64::INFINITY;
                }
                used[*j] = true;
                total += c;
            }
        }
    }
    total + ghost_cost * used.iter().filter(|u| !**u).count() as f64
}

fn sanitize_unassigned(c: f64) -> f64 {
    if c.is_nan() || c == f64::INFINITY {
        1e12
    } else {
        c.clamp(0.0, 1e12)
    }
}

/// Reusable buffers of the Hungarian algorithm (no allocation once warmed up).
#[derive(Debug, Clone, Default)]
pub(crate) struct Hungarian {
    a: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    p: Vec<usize>,
    way: Vec<usize>,
    minv: Vec<f64>,
    used: Vec<bool>,
}

impl Hungarian {
    /// Solves the padded problem for `n` markers and `m` points with a per-row occluded
    /// cost; `out[i]` = point of marker `i`. `sparse`: where the finite costs can be (the
    /// same answer, the entries elsewhere not read where a row's minimum decides).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        n: usize,
        m: usize,
        cost: impl Fn(usize, usize) -> f64,
        sparse: Option<Sparse<'_>>,
        gate: f64,
        occluded_cost: impl Fn(usize) -> f64,
        ghost_cost: f64,
        out: &mut Vec<Option<usize>>,
    ) {
        out.clear();
        out.resize(n, None);
        if n == 0 || m == 0 {
            return;
        }
        let cols = m + n;
        let problem = Padded {
            n,
            m,
            cost,
            gate,
            occluded_cost,
            ghost: sanitize_unassigned(ghost_cost),
        };
        if self.row_minima(&problem, sparse, out) {
            return;
        }
        self.fill(&problem);
        if !self.augment(n, cols) {
            return;
        }
        for j in 1..=m {
            let i = self.p[j];
            if i > 0 {
                out[i - 1] = Some(j - 1);
            }
        }
    }

    /// The reduced cost matrix of [`Hungarian::solve`] into `self.a` (`n` rows, `m + n`
    /// columns): a real column costs `cost − ghost` inside the gate, every dummy column the
    /// row's occlusion cost.
    fn fill<C: Fn(usize, usize) -> f64, O: Fn(usize) -> f64>(&mut self, p: &Padded<C, O>) {
        let (n, m) = (p.n, p.m);
        let cols = m + n;
        // 1-based rows and columns as in the classical formulation; row 0 / column 0 are virtual.
        self.a.clear();
        self.a.resize(n * cols, f64::INFINITY);
        for i in 0..n {
            let row = &mut self.a[i * cols..(i + 1) * cols];
            for (j, r) in row.iter_mut().enumerate().take(m) {
                *r = p.real(i, j);
            }
            // Every dummy column is equivalent; giving each marker all of them keeps the
            // problem feasible whatever the gate.
            let occ = p.dummy(i);
            for r in row.iter_mut().skip(m) {
                *r = occ;
            }
        }
    }

    /// The assignment when it is each row's own minimum of the reduced matrix of
    /// [`Hungarian::fill`] (its entries computed here, the matrix not written):
    /// when every row's smallest entry (a real column, or its dummy ones) is below all its
    /// others by more than `1e-9` of the largest finite entry and no two rows' smallest
    /// entries are the same real column, that is the one assignment of least total (any
    /// other has a row above its minimum), so the augmenting passes would return it: into
    /// `out`, `true`. Otherwise `out` is left unassigned and `false`. (The usual unlabeled
    /// frame: every marker nearest to its own point.)
    /// (With `sparse`, only a row's listed columns are read: the others are +∞, which
    /// changes no minimum, second minimum or largest finite entry.)
    fn row_minima<C: Fn(usize, usize) -> f64, O: Fn(usize) -> f64>(
        &mut self,
        p: &Padded<C, O>,
        sparse: Option<Sparse<'_>>,
        out: &mut [Option<usize>],
    ) -> bool {
        let (n, m) = (p.n, p.m);
        self.used.clear();
        self.used.resize(m, false);
        let mut largest = 0.0f64;
        let mut gap = f64::INFINITY;
        let mut unique = true;
        for (i, o) in out.iter_mut().enumerate().take(n) {
            // The dummy columns are all the row's occlusion cost: one candidate.
            let occ = p.dummy(i);
            let mut best = occ;
            let mut second = f64::INFINITY;
            let mut column = None;
            let columns = match sparse {
                Some(s) => Columns::Listed(s.cols[s.start[i]..s.start[i + 1]].iter()),
                None => Columns::All(0..m),
            };
            for j in columns {
                let x = p.real(i, j);
                if x < best {
                    second = best;
                    best = x;
                    column = Some(j);
                } else if x < second {
                    second = x;
                }
                if x.is_finite() {
                    largest = largest.max(x.abs());
                }
            }
            largest = largest.max(occ.abs());
            gap = gap.min(second - best);
            if let Some(j) = column {
                if self.used[j] {
                    unique = false;
                    break;
                }
                self.used[j] = true;
            }
            *o = column;
        }
        // (`gap` is NaN-free: every entry is finite or +∞ and the dummy finite.)
        if unique && gap > 1e-9 * largest.max(1.0) {
            return true;
        }
        out.iter_mut().for_each(|o| *o = None);
        false
    }

    /// The shortest-augmenting-path passes over `self.a` (`n` rows, `cols` columns): the
    /// column of each row into `self.p`. `false` if a row found no column (cannot happen
    /// with finite dummy columns).
    fn augment(&mut self, n: usize, cols: usize) -> bool {
        let inf = f64::INFINITY;
        self.u.clear();
        self.u.resize(n + 1, 0.0);
        self.v.clear();
        self.v.resize(cols + 1, 0.0);
        self.p.clear();
        self.p.resize(cols + 1, 0);
        self.way.clear();
        self.way.resize(cols + 1, 0);
        for i in 1..=n {
            self.p[0] = i;
            let mut j0 = 0usize;
            self.minv.clear();
            self.minv.resize(cols + 1, inf);
            self.used.clear();
            self.used.resize(cols + 1, false);
            loop {
                self.used[j0] = true;
                let i0 = self.p[j0];
                let mut delta = inf;
                let mut j1 = 0usize;
                let arow = &self.a[(i0 - 1) * cols..i0 * cols];
                for j in 1..=cols {
                    if !self.used[j] {
                        let cur = arow[j - 1] - self.u[i0] - self.v[j];
                        if cur < self.minv[j] {
                            self.minv[j] = cur;
                            self.way[j] = j0;
                        }
                        if self.minv[j] < delta {
                            delta = self.minv[j];
                            j1 = j;
                        }
                    }
                }
                if j1 == 0 {
                    // Cannot happen (dummy columns are finite); leave the row unassigned.
                    return false;
                }
                for j in 0..=cols {
                    if self.used[j] {
                        self.u[self.p[j]] += delta;
                        self.v[j] -= delta;
                    } else {
                        self.minv[j] -= delta;
                    }
                }
                j0 = j1;
                if self.p[j0] == 0 {
                    break;
                }
            }
            loop {
                let j1 = self.way[j0];
                self.p[j0] = self.p[j1];
                j0 = j1;
                if j0 == 0 {
                    break;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The padded problem of `costs` with one occlusion cost for every marker.
    fn padded(
        costs: &[Vec<f64>],
        gate: f64,
        occluded: f64,
        ghost: f64,
    ) -> Padded<impl Fn(usize, usize) -> f64 + '_, impl Fn(usize) -> f64> {
        Padded {
            n: costs.len(),
            m: costs[0].len(),
            cost: move |i: usize, j: usize| costs[i][j],
            gate,
            occluded_cost: move |_: usize| occluded,
            ghost: sanitize_unassigned(ghost),
        }
    }

    /// [`Hungarian::solve`] by the augmenting passes alone (no shortcut).
    fn augmented(costs: &[Vec<f64>], gate: f64, occluded: f64, ghost: f64) -> Vec<Option<usize>> {
        let (n, m) = (costs.len(), costs[0].len());
        let mut h = Hungarian::default();
        h.fill(&padded(costs, gate, occluded, ghost));
        let mut out = vec![None; n];
        assert!(h.augment(n, m + n));
        for j in 1..=m {
            if h.p[j] > 0 {
                out[h.p[j] - 1] = Some(j - 1);
            }
        }
        out
    }

    #[test]
    fn row_minima_shortcut_agrees_with_the_augmenting_passes() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut shortcut = 0;
        for case in 0..4000 {
            let n = rng.random_range(1..8);
            let m = rng.random_range(1..10);
            // Mostly a point near each marker (the shortcut's case), sometimes conflicts,
            // ties (integer costs) and forbidden pairs.
            let costs: Vec<Vec<f64>> = (0..n)
                .map(|i| {
                    (0..m)
                        .map(|j| {
                            let c = if case % 3 == 0 {
                                rng.random_range(0..6) as f64
                            } else if i == j {
                                rng.random_range(0.0..3.0)
                            } else {
                                rng.random_range(2.0..40.0)
                            };
                            if rng.random_range(0..10) == 0 {
                                f64::INFINITY
                            } else {
                                c
                            }
                        })
                        .collect()
                })
                .collect();
            let (gate, occ, ghost) = (30.0, rng.random_range(1.0..20.0), 10.0);
            let mut h = Hungarian::default();
            let mut fast = vec![None; n];
            let taken = h.row_minima(&padded(&costs, gate, occ, ghost), None, &mut fast);
            if taken {
                shortcut += 1;
                assert_eq!(fast, augmented(&costs, gate, occ, ghost), "{costs:?}");
            } else {
                assert!(fast.iter().all(Option::is_none));
            }
            // Reading only the finite entries gives the same.
            let mut start = vec![0];
            let mut cols = Vec::new();
            for row in &costs {
                cols.extend((0..m).filter(|&j| row[j].is_finite()));
                start.push(cols.len());
            }
            let sparse = Sparse {
                start: &start,
                cols: &cols,
            };
            let mut listed = vec![None; n];
            let p = padded(&costs, gate, occ, ghost);
            assert_eq!(h.row_minima(&p, Some(sparse), &mut listed), taken);
            assert_eq!(listed, fast);
            assert_eq!(
                optimal_with(&costs, gate, occ, ghost),
                augmented(&costs, gate, occ, ghost)
            );
        }
        assert!(shortcut > 1000, "shortcut taken {shortcut} times");
    }

    #[test]
    fn greedy_and_optimal_differ_on_the_classic_case() {
        // greedy takes (0,0)=1 and is left with (1,1)=10; optimal takes 2 + 2.
        let c = vec![vec![1.0, 2.0], vec![2.0, 10.0]];
        assert_eq!(greedy(&c, 100.0), vec![Some(0), Some(1)]);
        assert_eq!(optimal(&c, 100.0, 50.0), vec![Some(1), Some(0)]);
    }

    #[test]
    fn gate_and_unassigned_costs() {
        let c = vec![vec![5.0, 30.0], vec![25.0, 4.0]];
        assert_eq!(greedy(&c, 10.0), vec![Some(0), Some(1)]);
        assert_eq!(optimal(&c, 10.0, 100.0), vec![Some(0), Some(1)]);
        // a pair costing more than occluded + ghost is not made
        assert_eq!(optimal(&c, 100.0, 1.9), vec![None, None]);
        assert_eq!(optimal(&c, 100.0, 2.1), vec![None, Some(1)]);
        // empty and ragged input
        assert!(optimal(&[], 1.0, 1.0).is_empty());
        assert_eq!(optimal(&[vec![], vec![]], 1.0, 1.0), vec![None, None]);
        let ragged = vec![vec![1.0, 1.0], vec![0.5]];
        assert_eq!(optimal(&ragged, 9.0, 9.0), vec![Some(1), Some(0)]);
        assert_eq!(greedy(&[vec![f64::NAN]], 9.0), vec![None]);
    }
}
