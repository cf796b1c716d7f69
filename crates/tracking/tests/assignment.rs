//! Assignment: the optimal one-to-one assignment against brute force and greedy; gates.

use handpose_tracking::assign::{greedy, optimal, optimal_with, total_cost};
use proptest::prelude::*;

/// Minimum total cost over every partial one-to-one assignment (small problems).
fn brute_force(costs: &[Vec<f64>], gate: f64, occ: f64, ghost: f64) -> f64 {
    #[allow(clippy::too_many_arguments)]
    fn rec(
        i: usize,
        costs: &[Vec<f64>],
        used: &mut Vec<bool>,
        a: &mut Vec<Option<usize>>,
        best: &mut f64,
        gate: f64,
        occ: f64,
        ghost: f64,
    ) {
        if i == costs.len() {
            *best = best.min(total_cost(costs, a, gate, occ, ghost));
            return;
        }
        a.push(None);
        rec(i + 1, costs, used, a, best, gate, occ, ghost);
        a.pop();
        for j in 0..used.len() {
            if !used[j] {
                used[j] = true;
                a.push(Some(j));
                rec(i + 1, costs, used, a, best, gate, occ, ghost);
                a.pop();
                used[j] = false;
            }
        }
    }
    let m = costs.first().map_or(0, Vec::len);
    let mut best = f64::INFINITY;
    rec(
        0,
        costs,
        &mut vec![false; m],
        &mut Vec::new(),
        &mut best,
        gate,
        occ,
        ghost,
    );
    best
}

fn problem() -> impl Strategy<Value = Vec<Vec<f64>>> {
    (0usize..5, 0usize..5)
        .prop_flat_map(|(n, m)| prop::collection::vec(prop::collection::vec(0.0f64..50.0, m), n))
}

proptest! {
    #[test]
    fn optimal_equals_brute_force_and_beats_greedy(
        costs in problem(), gate in 1.0f64..60.0, occ in 0.0f64..30.0, ghost in 0.0f64..30.0,
    ) {
        let a = optimal_with(&costs, gate, occ, ghost);
        prop_assert_eq!(a.len(), costs.len());
        let opt = total_cost(&costs, &a, gate, occ, ghost);
        prop_assert!(opt.is_finite(), "optimal used a forbidden pair: {:?}", a);
        let bf = brute_force(&costs, gate, occ, ghost);
        prop_assert!((opt - bf).abs() < 1e-9, "optimal {opt} vs brute force {bf}");
        let g = total_cost(&costs, &greedy(&costs, gate), gate, occ, ghost);
        prop_assert!(opt <= g + 1e-9, "optimal {opt} vs greedy {g}");
    }

    #[test]
    fn gate_is_respected(costs in problem(), gate in 0.0f64..50.0, u in 0.0f64..100.0) {
        for a in [optimal(&costs, gate, u), greedy(&costs, gate)] {
            let mut used = std::collections::HashSet::new();
            for (i, p) in a.iter().enumerate() {
                if let Some(j) = p {
                    prop_assert!(costs[i][*j] <= gate);
                    prop_assert!(used.insert(*j), "point {j} used twice");
                }
            }
        }
    }
}

#[test]
fn more_points_than_markers_and_forbidden_entries() {
    let inf = f64::INFINITY;
    let costs = vec![vec![inf, 3.0, 9.0, f64::NAN], vec![2.0, 2.5, inf, 1.0]];
    assert_eq!(optimal(&costs, 10.0, 20.0), vec![Some(1), Some(3)]);
    assert_eq!(greedy(&costs, 10.0), vec![Some(1), Some(3)]);
    // nothing within the gate
    assert_eq!(optimal(&costs, 0.5, 20.0), vec![None, None]);
}

proptest! {
    /// Cross-check against pathfinding's integer Kuhn–Munkres: with a prohibitive
    /// occluded cost and no ghost cost, every marker must take a point (rows ≤ columns).
    #[test]
    fn agrees_with_pathfinding_kuhn_munkres(
        (n, extra) in (1usize..7, 0usize..4),
        seed in prop::collection::vec(0i64..1000, 70),
    ) {
        let m = n + extra;
        let weights: Vec<i64> = (0..n * m).map(|k| seed[k % seed.len()] * (k as i64 % 7 + 1)).collect();
        let matrix = pathfinding::matrix::Matrix::from_vec(n, m, weights.clone()).unwrap();
        let (best, _) = pathfinding::kuhn_munkres::kuhn_munkres_min(&matrix);
        let costs: Vec<Vec<f64>> = (0..n).map(|i| (0..m).map(|j| weights[i * m + j] as f64).collect()).collect();
        let a = optimal_with(&costs, f64::INFINITY, 1e9, 0.0);
        prop_assert!(a.iter().all(Option::is_some));
        let total: f64 = a.iter().enumerate().map(|(i, j)| costs[i][j.unwrap()]).sum();
        prop_assert_eq!(total, best as f64);
    }
}
