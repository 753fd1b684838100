//! Neighbour search: particles are sorted by cell of a uniform grid, and a
//! half list of pairs closer than r_i + r_j + skin is built, sorted by (i, j).
//! Contact history (tangential spring, rolling moment) is carried from the
//! old list to the new one by matching pairs, so it survives rebuilds.
//!
//! The particles (in cell order, so spatially compact runs) are cut into
//! blocks of about equal work whose number depends on the particle count
//! only, never on the thread count. A pair whose members share a block is
//! summed straight into both particles by that block's task; a pair that
//! crosses into a later block ("cross pair") is summed into its first member
//! and its second member's share is parked in `cross_out`, to be added by the
//! second member in increasing pair order. Every particle thus sums its
//! forces in one fixed order, whatever the number of threads.

use crate::dem::contact::ContactHistory;
use crate::dem::particles::{Particles, Vec3};

#[derive(Clone, Debug, Default)]
pub struct Neighbors {
    pub pairs: Vec<[u32; 2]>,
    pub hist: Vec<ContactHistory>,
    pub touch: Vec<bool>,
    /// CSR of pairs by first member: pairs first_start[i]..first_start[i+1].
    pub first_start: Vec<u32>,
    /// Particle ranges of the blocks: block b is block_start[b]..block_start[b+1].
    pub block_start: Vec<u32>,
    /// First `cross_out` slot of each block's cross pairs (slots follow the
    /// pair order).
    pub cross_base: Vec<u32>,
    /// CSR by second member of the cross pairs' slots, in pair order.
    pub cross_start: Vec<u32>,
    pub cross_slot: Vec<u32>,
    /// The second member's share of each cross pair (zero when apart).
    pub cross_out: Vec<CrossShare>,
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

/// Force and torque a cross pair applies to its second member.
#[derive(Clone, Copy, Debug, Default)]
pub struct CrossShare {
    pub f: Vec3,
    pub t: Vec3,
}

/// Particles per block (the block count is the particle count over this,
/// rounded up): small enough to balance two or more threads, large enough
/// that few pairs cross between blocks.
pub const BLOCK_PARTICLES: usize = 1000;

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
        self.cut_blocks(n);
        self.x_ref.clear();
        self.x_ref.extend_from_slice(&p.x);
        &self.perm
    }

    /// Cut the particles into blocks of about equal work (pairs plus a
    /// per-particle share) and index the pairs that cross between blocks.
    fn cut_blocks(&mut self, n: usize) {
        let m = self.pairs.len();
        let nb = n.div_ceil(BLOCK_PARTICLES).max(1);
        // Work of the pair phase up to particle i: a touching pair costs
        // about ten times a pair that is only near (measured on the heap).
        let mut cum = Vec::with_capacity(n + 1);
        cum.push(0usize);
        for i in 0..n {
            let ks = self.first_start[i] as usize..self.first_start[i + 1] as usize;
            let t = self.touch[ks.clone()].iter().filter(|&&t| t).count();
            cum.push(cum[i] + 1 + ks.len() + 9 * t);
        }
        let work = |i: usize| cum[i];
        let total = work(n);
        self.block_start.clear();
        self.block_start.push(0);
        let mut i = 0;
        for b in 1..nb {
            let goal = total * b / nb;
            while i < n && work(i) < goal {
                i += 1;
            }
            if i > *self.block_start.last().unwrap() as usize {
                self.block_start.push(i as u32);
            }
        }
        self.block_start.push(n as u32);
        let nb = self.block_start.len() - 1;
        // Cross pairs: slot numbers in pair order, block by block.
        self.cross_base.clear();
        self.cross_start.clear();
        self.cross_start.resize(n + 1, 0);
        let mut slots = 0u32;
        for b in 0..nb {
            self.cross_base.push(slots);
            let end = self.block_start[b + 1];
            let (ks, ke) = (
                self.first_start[self.block_start[b] as usize] as usize,
                self.first_start[end as usize] as usize,
            );
            for pr in &self.pairs[ks..ke] {
                if pr[1] >= end {
                    self.cross_start[pr[1] as usize + 1] += 1;
                    slots += 1;
                }
            }
        }
        self.cross_base.push(slots);
        for i in 0..n {
            self.cross_start[i + 1] += self.cross_start[i];
        }
        self.cross_slot.clear();
        self.cross_slot.resize(slots as usize, 0);
        let mut fill = self.cross_start.clone();
        let mut slot = 0u32;
        for b in 0..nb {
            let end = self.block_start[b + 1];
            let (ks, ke) = (
                self.first_start[self.block_start[b] as usize] as usize,
                self.first_start[end as usize] as usize,
            );
            for pr in &self.pairs[ks..ke] {
                if pr[1] >= end {
                    let j = pr[1] as usize;
                    self.cross_slot[fill[j] as usize] = slot;
                    fill[j] += 1;
                    slot += 1;
                }
            }
        }
        debug_assert!(slots as usize <= m);
        self.cross_out.clear();
        self.cross_out.resize(slots as usize, CrossShare::default());
    }
}
