//! Neighbour search: particles are sorted by cell of a uniform grid, and a
//! half list of pairs closer than r_i + r_j + skin is built, sorted by (i, j).
//! Contact history (tangential spring, rolling moment) is carried from the
//! old list to the new one by matching pairs, so it survives rebuilds.
//!
//! For the force gather each particle also gets the pairs where it is the
//! second member (`second_*`, in increasing pair index): summing those first
//! and then its own pairs gives, for any thread count, exactly the order of a
//! serial loop over the pairs.

use crate::dem::contact::{ContactHistory, ContactOut};
use crate::dem::particles::{Particles, Vec3};

#[derive(Clone, Debug, Default)]
pub struct Neighbors {
    pub pairs: Vec<[u32; 2]>,
    pub hist: Vec<ContactHistory>,
    pub touch: Vec<bool>,
    pub out: Vec<ContactOut>,
    /// CSR of pairs by first member: pairs first_start[i]..first_start[i+1].
    pub first_start: Vec<u32>,
    /// CSR of pair indices by second member.
    pub second_start: Vec<u32>,
    pub second_idx: Vec<u32>,
    /// Positions at the last rebuild.
    pub x_ref: Vec<Vec3>,
    // scratch, kept to avoid allocating at every rebuild
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    perm: Vec<u32>,
    new_of_old: Vec<u32>,
    carry_start: Vec<u32>,
    carry: Vec<(u32, ContactHistory)>,
    old: Vec<(u32, u32, ContactHistory)>,
    s3: Vec<Vec3>,
    s1: Vec<f64>,
}

impl Neighbors {
    /// Drop particles (keep[i] false) from the lists, keeping history of the
    /// others. The lists must be rebuilt before the next force evaluation.
    pub fn retain(&mut self, keep: &[bool]) {
        let mut map = vec![u32::MAX; keep.len()];
        let mut n = 0u32;
        for (i, &k) in keep.iter().enumerate() {
            if k {
                map[i] = n;
                n += 1;
            }
        }
        let mut w = 0;
        for k in 0..self.pairs.len() {
            let [a, b] = self.pairs[k];
            let (a, b) = (map[a as usize], map[b as usize]);
            if a != u32::MAX && b != u32::MAX {
                self.pairs[w] = [a, b];
                self.hist[w] = self.hist[k];
                self.touch[w] = self.touch[k];
                w += 1;
            }
        }
        self.pairs.truncate(w);
        self.hist.truncate(w);
        self.touch.truncate(w);
        let mut k = 0;
        self.x_ref.retain(|_| {
            k += 1;
            keep[k - 1]
        });
    }

    /// Sort particles by cell and rebuild the pair list. Returns the
    /// permutation applied (new index -> old index).
    pub fn rebuild(&mut self, p: &mut Particles, skin: f64) -> &[u32] {
        let n = p.len();
        // Old contacts with history, by old index.
        self.old.clear();
        for k in 0..self.pairs.len() {
            if self.touch[k] {
                let [a, b] = self.pairs[k];
                self.old.push((a, b, self.hist[k]));
            }
        }
        // Grid.
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        let mut rmax: f64 = 0.0;
        for (x, &r) in p.x.iter().zip(&p.r) {
            lo = lo.inf(x);
            hi = hi.sup(x);
            rmax = rmax.max(r);
        }
        if n == 0 {
            lo = Vec3::zeros();
            hi = Vec3::zeros();
        }
        let mut cell = 2.0 * rmax + skin;
        let ext = hi - lo;
        let max_cells = (8 * n).max(4096) as f64;
        let count = |c: f64| (0..3).map(|k| (ext[k] / c).floor() + 1.0).product::<f64>();
        while count(cell) > max_cells {
            cell *= 1.26;
        }
        let dims = [0, 1, 2].map(|k| (ext[k] / cell).floor() as usize + 1);
        let ncell = dims[0] * dims[1] * dims[2];
        let inv = 1.0 / cell;
        self.cell_of.clear();
        self.cell_of.extend(p.x.iter().map(|x| {
            let c = [0, 1, 2].map(|k| (((x[k] - lo[k]) * inv) as usize).min(dims[k] - 1));
            ((c[2] * dims[1] + c[1]) * dims[0] + c[0]) as u32
        }));
        // Counting sort (stable): perm[new] = old.
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.perm.clear();
        self.perm.resize(n, 0);
        {
            let mut fill = self.cell_start.clone();
            for (i, &c) in self.cell_of.iter().enumerate() {
                self.perm[fill[c as usize] as usize] = i as u32;
                fill[c as usize] += 1;
            }
        }
        p.permute(&self.perm, &mut self.s3, &mut self.s1);
        self.new_of_old.clear();
        self.new_of_old.resize(n, 0);
        for (new, &old) in self.perm.iter().enumerate() {
            self.new_of_old[old as usize] = new as u32;
        }
        // Carried history, bucketed by the lower new index.
        self.carry_start.clear();
        self.carry_start.resize(n + 1, 0);
        for &(a, b, _) in &self.old {
            let (a, b) = (self.new_of_old[a as usize], self.new_of_old[b as usize]);
            self.carry_start[a.min(b) as usize + 1] += 1;
        }
        for i in 0..n {
            self.carry_start[i + 1] += self.carry_start[i];
        }
        self.carry.clear();
        self.carry
            .resize(self.old.len(), (0, ContactHistory::default()));
        {
            let mut fill = self.carry_start.clone();
            for &(a, b, h) in &self.old {
                let (a, b) = (self.new_of_old[a as usize], self.new_of_old[b as usize]);
                let (lo_i, hi_i, h) = if a < b {
                    (a, b, h)
                } else {
                    (b, a, h.flipped())
                };
                self.carry[fill[lo_i as usize] as usize] = (hi_i, h);
                fill[lo_i as usize] += 1;
            }
        }
        // Cell of each particle in the new order.
        let cell_new: Vec<u32> = self
            .perm
            .iter()
            .map(|&o| self.cell_of[o as usize])
            .collect();
        // Pairs.
        self.pairs.clear();
        self.hist.clear();
        self.touch.clear();
        self.first_start.clear();
        self.first_start.reserve(n + 1);
        #[allow(clippy::needless_range_loop)]
        for i in 0..n {
            self.first_start.push(self.pairs.len() as u32);
            let c = cell_new[i] as usize;
            let cx = c % dims[0];
            let cy = (c / dims[0]) % dims[1];
            let cz = c / (dims[0] * dims[1]);
            let xi = p.x[i];
            let ri = p.r[i];
            let carried =
                &self.carry[self.carry_start[i] as usize..self.carry_start[i + 1] as usize];
            for dz in 0..3usize {
                let z = cz + dz;
                if z == 0 || z > dims[2] {
                    continue;
                }
                for dy in 0..3usize {
                    let y = cy + dy;
                    if y == 0 || y > dims[1] {
                        continue;
                    }
                    for dx in 0..3usize {
                        let x = cx + dx;
                        if x == 0 || x > dims[0] {
                            continue;
                        }
                        let c2 = ((z - 1) * dims[1] + (y - 1)) * dims[0] + (x - 1);
                        if c2 < c {
                            continue;
                        }
                        let (s, e) = (
                            self.cell_start[c2] as usize,
                            self.cell_start[c2 + 1] as usize,
                        );
                        let s = if c2 == c { i + 1 } else { s };
                        for j in s..e {
                            let cut = ri + p.r[j] + skin;
                            if (xi - p.x[j]).norm_squared() < cut * cut {
                                let h = carried.iter().find(|(b, _)| *b as usize == j);
                                self.pairs.push([i as u32, j as u32]);
                                self.hist.push(h.map(|x| x.1).unwrap_or_default());
                                self.touch.push(h.is_some());
                            }
                        }
                    }
                }
            }
        }
        self.first_start.push(self.pairs.len() as u32);
        let m = self.pairs.len();
        self.out.clear();
        self.out.resize(m, ContactOut::default());
        // Second-member CSR.
        self.second_start.clear();
        self.second_start.resize(n + 1, 0);
        for pr in &self.pairs {
            self.second_start[pr[1] as usize + 1] += 1;
        }
        for i in 0..n {
            self.second_start[i + 1] += self.second_start[i];
        }
        self.second_idx.clear();
        self.second_idx.resize(m, 0);
        {
            let mut fill = self.second_start.clone();
            for (k, pr) in self.pairs.iter().enumerate() {
                let j = pr[1] as usize;
                self.second_idx[fill[j] as usize] = k as u32;
                fill[j] += 1;
            }
        }
        self.x_ref.clear();
        self.x_ref.extend_from_slice(&p.x);
        &self.perm
    }
}
