//! Optimal assignment of rows to columns of a cost matrix (the Hungarian
//! algorithm with potentials): how the tracker matches a frame's poses to
//! its live tracks (see [`super`]).

/// Optimal assignment: for a cost matrix (`costs[r][c]`, rows of equal
/// length, finite or `f64::INFINITY` for a forbidden pair), the column of each
/// row (`None` for rows left out) that minimises the total cost over the
/// allowed pairs, with as many pairs as possible. Hungarian algorithm with
/// potentials, O(n² m).
pub fn assign(costs: &[Vec<f64>]) -> Vec<Option<usize>> {
    let rows = costs.len();
    let cols = costs.first().map_or(0, Vec::len);
    if rows == 0 || cols == 0 {
        return vec![None; rows];
    }
    // Forbidden pairs get a cost above any sum of allowed ones, so the optimum
    // takes one only where nothing else is possible; such pairs are dropped.
    let finite_max =
        costs.iter().flatten().filter(|c| c.is_finite()).fold(0.0f64, |m, &c| m.max(c));
    let big = (finite_max + 1.0) * (rows.max(cols) as f64 + 1.0);
    let cost = |r: usize, c: usize| if costs[r][c].is_finite() { costs[r][c] } else { big };
    // The algorithm below wants rows <= columns; transpose otherwise.
    let transposed = rows > cols;
    let (n, m) = if transposed { (cols, rows) } else { (rows, cols) };
    let at = |i: usize, j: usize| if transposed { cost(j, i) } else { cost(i, j) };
    // 1-based with a virtual column 0, as the potentials method is usually set.
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut row_of = vec![0usize; m + 1]; // row matched to column j (0 = none)
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        row_of[0] = i;
        let mut j0 = 0;
        let mut min_to = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = row_of[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if used[j] {
                    continue;
                }
                let reduced = at(i0 - 1, j - 1) - u[i0] - v[j];
                if reduced < min_to[j] {
                    min_to[j] = reduced;
                    way[j] = j0;
                }
                if min_to[j] < delta {
                    delta = min_to[j];
                    j1 = j;
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[row_of[j]] += delta;
                    v[j] -= delta;
                } else {
                    min_to[j] -= delta;
                }
            }
            j0 = j1;
            if row_of[j0] == 0 {
                break;
            }
        }
        // Flip the augmenting path.
        loop {
            let j1 = way[j0];
            row_of[j0] = row_of[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![None; rows];
    for (j, &i) in row_of.iter().enumerate().skip(1) {
        if i == 0 {
            continue;
        }
        let (r, c) = if transposed { (j - 1, i - 1) } else { (i - 1, j - 1) };
        if costs[r][c].is_finite() {
            out[r] = Some(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn brute_force(costs: &[Vec<f64>]) -> f64 {
        // Best total over assignments with the most allowed pairs.
        fn go(
            costs: &[Vec<f64>],
            r: usize,
            used: &mut Vec<bool>,
            pairs: usize,
            sum: f64,
            best: &mut (usize, f64),
        ) {
            if r == costs.len() {
                if pairs > best.0 || (pairs == best.0 && sum < best.1) {
                    *best = (pairs, sum);
                }
                return;
            }
            go(costs, r + 1, used, pairs, sum, best);
            for c in 0..costs[r].len() {
                if !used[c] && costs[r][c].is_finite() {
                    used[c] = true;
                    go(costs, r + 1, used, pairs + 1, sum + costs[r][c], best);
                    used[c] = false;
                }
            }
        }
        let mut best = (0, 0.0);
        let cols = costs.first().map_or(0, Vec::len);
        go(costs, 0, &mut vec![false; cols], 0, 0.0, &mut best);
        best.1
    }

    #[test]
    fn assignment_is_optimal_on_random_matrices() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for _ in 0..300 {
            let rows = rng.random_range(0..5);
            let cols = rng.random_range(1..5);
            let costs: Vec<Vec<f64>> = (0..rows)
                .map(|_| {
                    (0..cols)
                        .map(|_| {
                            if rng.random_bool(0.25) {
                                f64::INFINITY
                            } else {
                                rng.random_range(0.0..100.0)
                            }
                        })
                        .collect()
                })
                .collect();
            let a = assign(&costs);
            assert_eq!(a.len(), rows);
            let mut seen = vec![false; cols];
            let mut total = 0.0;
            for (r, c) in a.iter().enumerate() {
                if let Some(c) = *c {
                    assert!(!seen[c], "column {c} used twice");
                    seen[c] = true;
                    assert!(costs[r][c].is_finite(), "a forbidden pair was kept");
                    total += costs[r][c];
                }
            }
            assert!((total - brute_force(&costs)).abs() < 1e-9, "{costs:?} -> {a:?}");
        }
        assert_eq!(assign(&[]), Vec::<Option<usize>>::new());
        assert_eq!(assign(&[vec![], vec![]]), vec![None, None]);
    }
}
