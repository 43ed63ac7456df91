//! Union-find (disjoint sets), the one copy: fusion's single-linkage clusters
//! ([`crate::fuse::cluster`]) and the triangulation baseline's cross-view
//! groups ([`crate::triangulate`]) are both its connected components.

/// Disjoint sets over `0..n`, with path compression. Which root a merged set
/// keeps is the caller's choice ([`UnionFind::attach`]) or the smaller one
/// ([`UnionFind::union`]), so results that depend on the root are stable.
#[derive(Debug, Clone)]
pub(crate) struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    /// `n` singleton sets.
    pub(crate) fn new(n: usize) -> Self {
        UnionFind { parent: (0..n).collect() }
    }

    /// The root of `i`'s set; compresses the path on the way.
    pub(crate) fn find(&mut self, i: usize) -> usize {
        let mut r = i;
        while self.parent[r] != r {
            r = self.parent[r];
        }
        let mut k = i;
        while self.parent[k] != r {
            let next = self.parent[k];
            self.parent[k] = r;
            k = next;
        }
        r
    }

    /// Hangs root `child` under root `root` (both must be roots).
    pub(crate) fn attach(&mut self, child: usize, root: usize) {
        debug_assert!(self.parent[child] == child && self.parent[root] == root);
        self.parent[child] = root;
    }

    /// Joins the sets of `a` and `b`; the smaller root stays the root.
    /// Returns false when they were already one set.
    pub(crate) fn union(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        self.attach(ra.max(rb), ra.min(rb));
        true
    }

    /// The sets, each in increasing order, listed by their first member.
    pub(crate) fn groups(&mut self) -> Vec<Vec<usize>> {
        let n = self.parent.len();
        let mut groups: Vec<Vec<usize>> = Vec::new();
        let mut slot = vec![usize::MAX; n];
        for i in 0..n {
            let root = self.find(i);
            if slot[root] == usize::MAX {
                slot[root] = groups.len();
                groups.push(Vec::new());
            }
            groups[slot[root]].push(i);
        }
        groups
    }
}

/// Greedy grouping of items seen by cameras (`camera[i]` of item `i`) that
/// allows at most one item per camera in a group: `pairs` of (cost, i, j),
/// cheapest first, join their groups unless the two share a camera. What
/// cross-view matching needs, where a camera sees each person once.
pub(crate) fn one_per_camera(camera: &[usize], mut pairs: Vec<(f64, usize, usize)>) -> UnionFind {
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut sets = UnionFind::new(camera.len());
    // The cameras each group holds (valid at group roots).
    let mut cameras: Vec<Vec<usize>> = camera.iter().map(|&c| vec![c]).collect();
    for (_, i, j) in pairs {
        let (ri, rj) = (sets.find(i), sets.find(j));
        if ri == rj || cameras[ri].iter().any(|c| cameras[rj].contains(c)) {
            continue;
        }
        sets.attach(rj, ri);
        let moved = std::mem::take(&mut cameras[rj]);
        cameras[ri].extend(moved);
    }
    sets
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_per_camera_joins_cheapest_first_and_never_two_of_a_camera() {
        // Items 0, 1 in camera 0; 2 in camera 1; 3 in camera 2.
        let camera = [0, 0, 1, 2];
        let pairs = vec![(5.0, 1, 2), (1.0, 0, 2), (2.0, 2, 3), (0.5, 0, 1)];
        let mut sets = one_per_camera(&camera, pairs);
        // (0, 1) share camera 0: never joined; 0-2 first, then 2-3; 1-2 is
        // refused because 2's group holds camera 0 already.
        assert_eq!(sets.groups(), vec![vec![0, 2, 3], vec![1]]);
    }

    #[test]
    fn unions_make_components_listed_by_first_member() {
        let mut uf = UnionFind::new(6);
        assert!(uf.union(4, 1));
        assert!(uf.union(5, 3));
        assert!(uf.union(3, 0));
        assert!(!uf.union(0, 5), "already joined");
        assert_eq!(uf.groups(), vec![vec![0, 3, 5], vec![1, 4], vec![2]]);
        // The smaller root is kept.
        assert_eq!(uf.find(5), 0);
        assert_eq!(uf.find(4), 1);
    }

    #[test]
    fn attach_keeps_the_chosen_root_and_compresses_paths() {
        let mut uf = UnionFind::new(5);
        uf.attach(0, 1);
        uf.attach(1, 2);
        uf.attach(2, 4);
        assert_eq!(uf.find(0), 4);
        // After compression every member points at the root directly.
        assert_eq!(uf.parent, vec![4, 4, 4, 3, 4]);
        assert_eq!(uf.groups(), vec![vec![0, 1, 2, 4], vec![3]]);
    }

    #[test]
    fn empty_has_no_groups() {
        assert!(UnionFind::new(0).groups().is_empty());
    }
}
