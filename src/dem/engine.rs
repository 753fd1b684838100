//! The stepping engine: state of one simulation and the step, monomorphised
//! over the contact model's parts. One step is, in a fixed order:
//! half kick + drift (and the displacement check), neighbour rebuild when
//! needed, pair forces block by block (in parallel; see neighbor.rs for the
//! blocks and the pairs that cross between them), then per particle: the
//! shares of its cross pairs in pair order, its wall contacts, gravity and
//! the second half kick. The blocks depend on the particle count only, so
//! the result is identical for any thread count.

use crate::dem::contact::{
    Cohesion, ContactGeom, ContactHistory, ContactOut, Rolling, Tangential, contact_force,
};
use crate::dem::guard::{FailureCause, Guards, SimFailure};
use crate::dem::material::PairTable;
use crate::dem::neighbor::{CrossShare, Neighbors};
use crate::dem::particles::{Particles, Vec3};
use crate::dem::walls::{Feature, Hit, Wall};
use rayon::prelude::*;
use std::ops::Range;

/// A wall in the simulation.
#[derive(Clone, Debug)]
pub struct WallSlot {
    pub wall: Wall,
    pub material: u32,
    pub enabled: bool,
}

/// One (particle, wall part) within reach, with its contact history.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallContact {
    pub wall: u32,
    pub sub: u32,
    pub hist: ContactHistory,
    /// Whether the contact touched in the last evaluation.
    pub touch: bool,
    /// Transient: this step's hit (meshes need all hits before deduplication).
    hit: Option<Hit>,
}

#[derive(Clone, Debug)]
pub struct World {
    pub p: Particles,
    pub walls: Vec<WallSlot>,
    pub table: PairTable,
    pub densities: Vec<f64>,
    pub gravity: Vec3,
    pub dt: f64,
    pub skin: f64,
    pub guards: Guards,
    pub nl: Neighbors,
    pub wc_start: Vec<u32>,
    pub wc: Vec<WallContact>,
    wc_spare_start: Vec<u32>,
    wc_spare: Vec<WallContact>,
    pub need_rebuild: bool,
    pub forces_valid: bool,
    pub time: f64,
    pub step: u64,
    pub particle_steps: u64,
    pub rebuilds: u64,
    /// (reference mechanical energy, scale) of the energy guard.
    pub energy_ref: Option<(f64, f64)>,
    pub next_id: u64,
}

/// Shared mutable access to per-particle arrays from parallel chunks that
/// touch disjoint indices.
#[derive(Clone, Copy)]
struct Ptr<T>(*mut T);
unsafe impl<T> Send for Ptr<T> {}
unsafe impl<T> Sync for Ptr<T> {}
impl<T> Ptr<T> {
    fn new(v: &mut [T]) -> Self {
        Ptr(v.as_mut_ptr())
    }
    /// # Safety
    /// `i` in bounds, and no other live reference to element `i`.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    unsafe fn at(&self, i: usize) -> &mut T {
        unsafe { &mut *self.0.add(i) }
    }
}

/// Run `f` over `0..n` in chunks, in parallel when the current rayon pool has
/// more than one thread, and combine the chunk results with `comb` (which
/// must be exactly commutative and associative, like max and or). The
/// chunking does not change results: each index is handled alone.
fn chunks<R: Send + Sync + Copy>(
    n: usize,
    size: usize,
    id: R,
    f: impl Fn(Range<usize>) -> R + Sync + Send,
    comb: impl Fn(R, R) -> R + Sync + Send,
) -> R {
    if n <= size || rayon::current_num_threads() == 1 {
        return if n == 0 { id } else { f(0..n) };
    }
    over_blocks(
        n.div_ceil(size),
        id,
        |c| f(c * size..((c + 1) * size).min(n)),
        comb,
    )
}

/// Run `f` for every block, in parallel when the current rayon pool has
/// more than one thread, combining with `comb` (exactly commutative and
/// associative). Which thread does which block does not change results.
fn over_blocks<R: Send + Sync + Copy>(
    nb: usize,
    id: R,
    f: impl Fn(usize) -> R + Sync + Send,
    comb: impl Fn(R, R) -> R + Sync + Send,
) -> R {
    if nb <= 1 || rayon::current_num_threads() == 1 {
        return (0..nb).map(&f).fold(id, &comb);
    }
    (0..nb).into_par_iter().map(&f).reduce(|| id, &comb)
}

const CHUNK_P: usize = 256;

/// The worst overlap beyond the guard in one evaluation: ratio to the
/// smaller radius (0 when none) and the particle's index.
#[derive(Clone, Copy, Debug)]
struct Worst {
    ratio: f64,
    particle: u32,
}

impl Worst {
    const NONE: Worst = Worst {
        ratio: 0.0,
        particle: u32::MAX,
    };
    fn at(ratio: f64, particle: usize) -> Self {
        Worst {
            ratio,
            particle: particle as u32,
        }
    }
    /// Larger ratio, ties to the lower index: a total order, so the result
    /// does not depend on how the blocks were split among threads.
    fn max(self, o: Worst) -> Worst {
        if self.ratio > o.ratio || (self.ratio == o.ratio && self.particle <= o.particle) {
            self
        } else {
            o
        }
    }
}

impl World {
    pub fn new(
        table: PairTable,
        densities: Vec<f64>,
        gravity: Vec3,
        dt: f64,
        skin: f64,
        guards: Guards,
    ) -> Self {
        Self {
            p: Particles::default(),
            walls: Vec::new(),
            table,
            densities,
            gravity,
            dt,
            skin,
            guards,
            nl: Neighbors::default(),
            wc_start: vec![0],
            wc: Vec::new(),
            wc_spare_start: Vec::new(),
            wc_spare: Vec::new(),
            need_rebuild: true,
            forces_valid: false,
            time: 0.0,
            step: 0,
            particle_steps: 0,
            rebuilds: 0,
            energy_ref: None,
            next_id: 0,
        }
    }

    pub fn add_particle(&mut self, x: Vec3, v: Vec3, w: Vec3, r: f64, mat: u32) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        let rho = self.densities[mat as usize];
        self.p.push(id, x, v, w, r, rho, mat);
        self.nl.x_ref.push(x);
        self.wc_start.push(*self.wc_start.last().unwrap_or(&0));
        self.need_rebuild = true;
        self.energy_ref = None;
        id
    }

    /// Remove particles whose flag in `remove` is true; history of the others
    /// is kept.
    pub fn remove(&mut self, remove: &[bool]) -> usize {
        let keep: Vec<bool> = remove.iter().map(|r| !r).collect();
        let gone = remove.iter().filter(|&&r| r).count();
        if gone == 0 {
            return 0;
        }
        self.nl.retain(&keep);
        let mut start = vec![0u32];
        let mut wc = Vec::with_capacity(self.wc.len());
        for (i, &k) in keep.iter().enumerate() {
            if k {
                wc.extend_from_slice(
                    &self.wc[self.wc_start[i] as usize..self.wc_start[i + 1] as usize],
                );
                start.push(wc.len() as u32);
            }
        }
        self.wc = wc;
        self.wc_start = start;
        self.p.retain(&keep);
        self.need_rebuild = true;
        self.energy_ref = None;
        gone
    }

    /// Rebuild neighbour pairs and wall candidate lists, carrying history.
    pub fn rebuild(&mut self) {
        let reach = self.skin;
        let perm = self.nl.rebuild(&mut self.p, self.skin);
        let n = self.p.len();
        self.wc_spare_start.clear();
        self.wc_spare.clear();
        self.wc_spare_start.push(0);
        for (a, &old) in perm.iter().enumerate() {
            let old = old as usize;
            let olds = &self.wc[self.wc_start[old] as usize..self.wc_start[old + 1] as usize];
            let x = self.p.x[a];
            let r = self.p.r[a];
            for (wi, slot) in self.walls.iter().enumerate() {
                if !slot.enabled {
                    continue;
                }
                let spare = &mut self.wc_spare;
                slot.wall.candidates(&x, r + reach, &mut |sub| {
                    let prev = olds
                        .iter()
                        .find(|c| c.wall == wi as u32 && c.sub == sub && c.touch);
                    spare.push(WallContact {
                        wall: wi as u32,
                        sub,
                        hist: prev.map(|c| c.hist).unwrap_or_default(),
                        touch: prev.is_some(),
                        hit: None,
                    });
                });
            }
            self.wc_spare_start.push(self.wc_spare.len() as u32);
        }
        debug_assert_eq!(self.wc_spare_start.len(), n + 1);
        std::mem::swap(&mut self.wc, &mut self.wc_spare);
        std::mem::swap(&mut self.wc_start, &mut self.wc_spare_start);
        self.need_rebuild = false;
        self.rebuilds += 1;
    }

    /// Kinetic energy (translational, rotational).
    pub fn kinetic(&self) -> (f64, f64) {
        let mut kt = 0.0;
        let mut kr = 0.0;
        for i in 0..self.p.len() {
            kt += 0.5 * self.p.m[i] * self.p.v[i].norm_squared();
            kr += 0.5 / self.p.inv_i[i] * self.p.w[i].norm_squared();
        }
        (kt, kr)
    }

    /// Kinetic plus gravitational potential energy (zero at the origin).
    fn mechanical(&self) -> (f64, f64) {
        let (kt, kr) = self.kinetic();
        let mut pe = 0.0;
        let mut scale = kt + kr;
        let g = self.gravity.norm();
        for i in 0..self.p.len() {
            pe -= self.p.m[i] * self.gravity.dot(&self.p.x[i]);
            scale += self.p.m[i] * g * self.p.r[i];
        }
        (kt + kr + pe, scale)
    }

    fn fail(&self, cause: FailureCause, particle: Option<usize>) -> SimFailure {
        SimFailure {
            cause,
            time: self.time,
            step: self.step,
            particle: particle.map(|i| self.p.id[i]),
        }
    }

    /// First half kick and drift. Returns (rebuild needed, any non-finite).
    fn initial_integrate(&mut self) -> (bool, bool) {
        let dt = self.dt;
        let dtf = 0.5 * dt;
        let half_skin2 = 0.25 * self.skin * self.skin;
        let n = self.p.len();
        let (x, v, w) = (
            Ptr::new(&mut self.p.x),
            Ptr::new(&mut self.p.v),
            Ptr::new(&mut self.p.w),
        );
        let vp = Ptr::new(&mut self.p.vp);
        let (f, t, im, ii, xr) = (
            &self.p.f,
            &self.p.t,
            &self.p.inv_m,
            &self.p.inv_i,
            &self.nl.x_ref,
        );
        chunks(
            n,
            CHUNK_P,
            (false, false),
            |rg| {
                let (f, t, im, ii, xr) = (&f[..], &t[..], &im[..], &ii[..], &xr[..]);
                let mut need = false;
                let mut bad = false;
                for i in rg {
                    // SAFETY: chunks are disjoint ranges of particle indices.
                    let (xi, vi, wi) = unsafe { (x.at(i), v.at(i), w.at(i)) };
                    let vpi = unsafe { vp.at(i) };
                    let dv = f[i] * (dtf * im[i]);
                    let dw = t[i] * (dtf * ii[i]);
                    let (nd, bd) = first_half(xi, vi, wi, vpi, dv, dw, dt, &xr[i], half_skin2);
                    need |= nd;
                    bad |= bd;
                }
                (need, bad)
            },
            |a, b| (a.0 | b.0, a.1 | b.1),
        )
    }

    fn first_non_finite(&self) -> Option<usize> {
        (0..self.p.len()).find(|&i| {
            let (x, v, w) = (self.p.x[i], self.p.v[i], self.p.w[i]);
            !(x.x + x.y + x.z + v.x + v.y + v.z + w.x + w.y + w.z).is_finite()
        })
    }

    /// Pair forces, block by block (in parallel): each block's task zeroes
    /// its particles' sums and adds its pairs in pair order, straight into
    /// both members when they share the block, else into the first member
    /// and the second member's share into `cross_out`. Returns the worst
    /// overlap beyond `limit` times the smaller radius.
    fn pair_forces<T: Tangential, R: Rolling, C: Cohesion>(
        &mut self,
        hist_dt: f64,
        limit: f64,
    ) -> Worst {
        let (fp, tp) = (Ptr::new(&mut self.p.f), Ptr::new(&mut self.p.t));
        let (hist, touch, cross) = (
            Ptr::new(&mut self.nl.hist),
            Ptr::new(&mut self.nl.touch),
            Ptr::new(&mut self.nl.cross_out),
        );
        let (p, table, nl) = (&self.p, &self.table, &self.nl);
        let (pairs, first_start) = (&nl.pairs[..], &nl.first_start[..]);
        let (block_start, cross_base) = (&nl.block_start[..], &nl.cross_base[..]);
        over_blocks(
            block_start.len() - 1,
            Worst::NONE,
            |b| {
                let (ps, pe) = (block_start[b] as usize, block_start[b + 1] as usize);
                let mut worst = Worst::NONE;
                // SAFETY: the particles ps..pe, their pairs (first member in
                // ps..pe) and the block's cross slots belong to this task only.
                for i in ps..pe {
                    unsafe {
                        *fp.at(i) = Vec3::zeros();
                        *tp.at(i) = Vec3::zeros();
                    }
                }
                let mut slot = cross_base[b] as usize;
                let ks = first_start[ps] as usize..first_start[pe] as usize;
                for (k, &[i, j]) in ks.clone().zip(&pairs[ks]) {
                    let (i, j) = (i as usize, j as usize);
                    let (h, tc) = unsafe { (hist.at(k), touch.at(k)) };
                    let res = pair_kernel::<T, R, C>(p, table, i, j, h, tc, hist_dt, limit);
                    let intra = j < pe;
                    let Some((o, ratio)) = res else {
                        if !intra {
                            unsafe { *cross.at(slot) = CrossShare::default() };
                            slot += 1;
                        }
                        continue;
                    };
                    if ratio > 0.0 {
                        let small = if p.r[i] <= p.r[j] { i } else { j };
                        worst = worst.max(Worst::at(ratio, small));
                    }
                    unsafe {
                        *fp.at(i) += o.f;
                        *tp.at(i) += o.ti;
                        if intra {
                            *fp.at(j) -= o.f;
                            *tp.at(j) += o.tj;
                        } else {
                            *cross.at(slot) = CrossShare { f: -o.f, t: o.tj };
                            slot += 1;
                        }
                    }
                }
                worst
            },
            Worst::max,
        )
    }

    /// Per particle: the cross pairs' shares, wall contacts, gravity, and
    /// (if `kick`) the second half kick; with `fuse` also the next step's
    /// first half kick and drift (the same operations in the same order as a
    /// separate pass, so results do not depend on it). Returns (the worst
    /// overlap beyond `limit`, rebuild needed, non-finite).
    fn particle_pass<T: Tangential, R: Rolling, C: Cohesion>(
        &mut self,
        kick: bool,
        fuse: bool,
        hist_dt: f64,
        limit: f64,
    ) -> (Worst, bool, bool) {
        let n = self.p.len();
        let dt = self.dt;
        let dtf = 0.5 * dt;
        let half_skin2 = 0.25 * self.skin * self.skin;
        let g = self.gravity;
        let (fp, tp, vp, wp, xp) = (
            Ptr::new(&mut self.p.f),
            Ptr::new(&mut self.p.t),
            Ptr::new(&mut self.p.v),
            Ptr::new(&mut self.p.w),
            Ptr::new(&mut self.p.x),
        );
        let vpp = Ptr::new(&mut self.p.vp);
        let wcp = Ptr::new(&mut self.wc);
        let p = &self.p;
        let (r, m, im, ii, mat) = (&p.r, &p.m, &p.inv_m, &p.inv_i, &p.mat);
        let nl = &self.nl;
        let xr = &nl.x_ref;
        let (walls, table, wc_start) = (&self.walls, &self.table, &self.wc_start);
        chunks(
            n,
            CHUNK_P,
            (Worst::NONE, false, false),
            |rg| {
                // Local slices: their pointers and lengths stay in registers
                // (the writes through raw pointers would otherwise force a
                // reload of every Vec header at every access).
                let (r, m, im, ii, mat, xr) = (&r[..], &m[..], &im[..], &ii[..], &mat[..], &xr[..]);
                let wc_start = &wc_start[..];
                let (cross_start, cross_slot) = (&nl.cross_start[..], &nl.cross_slot[..]);
                let cross_out = &nl.cross_out[..];
                let mut worst = Worst::NONE;
                let mut need = false;
                let mut bad = false;
                for i in rg {
                    // SAFETY: particle i and its wall entries belong to this
                    // chunk only; no shared reference to these arrays is used.
                    let (fi, ti, vi, wi, xi) =
                        unsafe { (fp.at(i), tp.at(i), vp.at(i), wp.at(i), xp.at(i)) };
                    let vpi = unsafe { vpp.at(i) };
                    let (mut f, mut t) = (*fi, *ti);
                    for &c in &cross_slot[cross_start[i] as usize..cross_start[i + 1] as usize] {
                        let c = &cross_out[c as usize];
                        f += c.f;
                        t += c.t;
                    }
                    let (s, e) = (wc_start[i] as usize, wc_start[i + 1] as usize);
                    if s < e {
                        // SAFETY: entries s..e belong to particle i only.
                        let ents = unsafe {
                            std::slice::from_raw_parts_mut(wcp.at(s) as *mut WallContact, e - s)
                        };
                        let ri = r[i];
                        let ctx = WallCtx {
                            r: ri,
                            m: m[i],
                            v: *vi,
                            w: *wi,
                            vp: *vpi,
                            mat: mat[i] as usize,
                            hist_dt,
                            limit,
                        };
                        // Primitive walls: contact and force at once. Mesh
                        // triangles: all hits first, then deduplication.
                        let mut any_mesh = false;
                        for c in ents.iter_mut() {
                            let slot = &walls[c.wall as usize];
                            let h = if slot.enabled {
                                slot.wall.hit(c.sub, xi, ri)
                            } else {
                                None
                            };
                            if matches!(slot.wall, Wall::Mesh(_)) {
                                c.hit = h;
                                any_mesh = true;
                            } else {
                                c.hit = None;
                                let ratio =
                                    wall_force::<T, R, C>(&ctx, c, h, walls, table, &mut f, &mut t);
                                if ratio > 0.0 {
                                    worst = worst.max(Worst::at(ratio, i));
                                }
                            }
                        }
                        if any_mesh {
                            dedupe_mesh(ents, walls);
                            for c in ents.iter_mut() {
                                if matches!(walls[c.wall as usize].wall, Wall::Mesh(_)) {
                                    let h = c.hit;
                                    let ratio = wall_force::<T, R, C>(
                                        &ctx, c, h, walls, table, &mut f, &mut t,
                                    );
                                    if ratio > 0.0 {
                                        worst = worst.max(Worst::at(ratio, i));
                                    }
                                }
                            }
                        }
                    }
                    f += g * m[i];
                    *fi = f;
                    *ti = t;
                    if kick {
                        let dv = f * (dtf * im[i]);
                        let dw = t * (dtf * ii[i]);
                        *vi += dv;
                        *wi += dw;
                        if fuse {
                            let (nd, bd) =
                                first_half(xi, vi, wi, vpi, dv, dw, dt, &xr[i], half_skin2);
                            need |= nd;
                            bad |= bd;
                        }
                    }
                }
                (worst, need, bad)
            },
            |a, b| (a.0.max(b.0), a.1 | b.1, a.2 | b.2),
        )
    }

    /// Forces of the current state; returns (the worst overlap beyond the
    /// guard, rebuild needed, non-finite) — the last two only when fused.
    fn evaluate<T: Tangential, R: Rolling, C: Cohesion>(
        &mut self,
        kick: bool,
        fuse: bool,
        hist_dt: f64,
    ) -> (Worst, bool, bool) {
        let limit = self.guards.max_overlap_ratio;
        let a = self.pair_forces::<T, R, C>(hist_dt, limit);
        let (b, need, bad) = self.particle_pass::<T, R, C>(kick, fuse, hist_dt, limit);
        (a.max(b), need, bad)
    }

    /// Advance `n` steps with the model (T, R, C).
    pub fn run<T: Tangential, R: Rolling, C: Cohesion>(
        &mut self,
        n: u64,
    ) -> Result<(), SimFailure> {
        if !self.forces_valid {
            if self.need_rebuild {
                self.rebuild();
            }
            // Set-up evaluation: forces of the current state, history not
            // advanced (as LIGGGHTS' setup does).
            self.p.vp.clone_from(&self.p.v);
            self.evaluate::<T, R, C>(false, false, 0.0);
            self.forces_valid = true;
        }
        if self.energy_ref.is_none() && self.guards.energy_check_every > 0 {
            self.energy_ref = Some(self.mechanical());
        }
        let every = self.guards.energy_check_every;
        // (rebuild needed, non-finite) of a first half step already done by
        // the previous step's fused pass.
        let mut pending: Option<(bool, bool)> = None;
        for k in 0..n {
            let (need, bad) = match pending.take() {
                Some(x) => x,
                None => self.initial_integrate(),
            };
            if bad {
                return Err(self.fail(FailureCause::NotFinite, self.first_non_finite()));
            }
            if need || self.need_rebuild {
                self.rebuild();
            }
            // Fuse this step's second half kick with the next step's first,
            // except at the end of the batch and where the energy guard
            // reads full-step velocities.
            let next = self.step + 1;
            let fuse = k + 1 < n && (every == 0 || !next.is_multiple_of(every));
            let (over, need, bad) = self.evaluate::<T, R, C>(true, fuse, self.dt);
            self.time += self.dt;
            self.step += 1;
            self.particle_steps += self.p.len() as u64;
            if fuse {
                pending = Some((need, bad));
            }
            if over.ratio > 0.0 {
                // The ratio and particle of the evaluation itself (the fused
                // drift has moved the particles since).
                return Err(self.fail(
                    FailureCause::Overlap {
                        ratio: over.ratio,
                        limit: self.guards.max_overlap_ratio,
                    },
                    Some(over.particle as usize),
                ));
            }
            if !fuse {
                self.check_guards()?;
            }
        }
        Ok(())
    }

    /// Largest overlap / radius over current contacts (pairs and walls).
    pub fn max_overlap_ratio(&self) -> f64 {
        let mut mx: f64 = 0.0;
        for k in 0..self.nl.pairs.len() {
            if self.nl.touch[k] {
                let [i, j] = self.nl.pairs[k];
                let (i, j) = (i as usize, j as usize);
                let d = self.p.r[i] + self.p.r[j] - (self.p.x[i] - self.p.x[j]).norm();
                mx = mx.max(d / self.p.r[i].min(self.p.r[j]));
            }
        }
        for i in 0..self.p.len() {
            for c in &self.wc[self.wc_start[i] as usize..self.wc_start[i + 1] as usize] {
                let slot = &self.walls[c.wall as usize];
                if c.touch
                    && slot.enabled
                    && let Some(h) = slot.wall.hit(c.sub, &self.p.x[i], self.p.r[i])
                {
                    mx = mx.max(h.delta / self.p.r[i]);
                }
            }
        }
        mx
    }

    fn check_guards(&mut self) -> Result<(), SimFailure> {
        let g = self.guards;
        if g.energy_check_every > 0 && self.step.is_multiple_of(g.energy_check_every) {
            let (e, scale) = self.mechanical();
            if !e.is_finite() {
                return Err(self.fail(FailureCause::NotFinite, self.first_non_finite()));
            }
            match self.energy_ref {
                None => self.energy_ref = Some((e, scale)),
                Some((e0, s0)) => {
                    if e - e0 > g.energy_growth * s0 {
                        let worst = (0..self.p.len()).max_by(|&a, &b| {
                            let ka = self.p.m[a] * self.p.v[a].norm_squared();
                            let kb = self.p.m[b] * self.p.v[b].norm_squared();
                            ka.total_cmp(&kb)
                        });
                        return Err(self.fail(
                            FailureCause::EnergyBlowUp {
                                energy: e,
                                reference: e0,
                            },
                            worst,
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

/// The particle's side of a wall contact.
struct WallCtx {
    r: f64,
    m: f64,
    v: Vec3,
    w: Vec3,
    vp: Vec3,
    mat: usize,
    hist_dt: f64,
    limit: f64,
}

/// Force of one wall contact (or clearing of its history when apart);
/// returns the overlap ratio when it exceeds the guard, else 0.
#[inline(always)]
fn wall_force<T: Tangential, R: Rolling, C: Cohesion>(
    ctx: &WallCtx,
    c: &mut WallContact,
    h: Option<Hit>,
    walls: &[WallSlot],
    table: &PairTable,
    f: &mut Vec3,
    t: &mut Vec3,
) -> f64 {
    match h {
        None => {
            if c.touch {
                c.touch = false;
                c.hist = ContactHistory::default();
            }
            0.0
        }
        Some(h) => {
            c.touch = true;
            let pp = table.get(ctx.mat, walls[c.wall as usize].material as usize);
            let geom = ContactGeom {
                en: h.en,
                delta: h.delta,
                reff: ctx.r,
                meff: ctx.m,
                vr: ctx.v,
                wi: ctx.w,
                wj: Vec3::zeros(),
                vr_p: ctx.vp,
                cri: ctx.r - 0.5 * h.delta,
                crj: 0.0,
            };
            let fc = C::wall(pp.cohesion, ctx.r, h.h);
            let o = contact_force::<T, R>(&geom, pp, &mut c.hist, fc, ctx.hist_dt);
            *f += o.f;
            *t += o.ti;
            if h.delta > ctx.limit * ctx.r {
                h.delta / ctx.r
            } else {
                0.0
            }
        }
    }
}

/// First half kick (dv, dw = dt/2 a) and drift of one particle. Returns
/// (moved beyond half the skin, non-finite).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn first_half(
    x: &mut Vec3,
    v: &mut Vec3,
    w: &mut Vec3,
    vp: &mut Vec3,
    dv: Vec3,
    dw: Vec3,
    dt: f64,
    xr: &Vec3,
    half_skin2: f64,
) -> (bool, bool) {
    *v += dv;
    *w += dw;
    *x += *v * dt;
    // The normal dashpot sees the velocity predicted at the end of the step
    // (v_{n+1/2} + dt/2 a_n) rather than the mid-step one: the damping force
    // then lags by O(dt^2), not O(dt), which keeps low restitution accurate
    // (e = 0.051 within 1 % where the mid-step velocity, as in LIGGGHTS, is
    // 5-30 % low). The tangential dashpot keeps the mid-step velocity: its
    // effective mass includes the small rotational inertia (2/7 m), and a
    // predicted velocity there feeds the damping back on itself and blows up
    // dense, strongly damped packings (the e = 0.051 funnel fill did).
    *vp = *v + dv;
    let need = (*x - xr).norm_squared() > half_skin2;
    let bad = !(x.x + x.y + x.z + w.x + w.y + w.z).is_finite();
    (need, bad)
}

/// Contact of pair (i, j): None when apart (history cleared); with the
/// overlap ratio (overlap / smaller radius) when it exceeds `limit`, else 0.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_kernel<T: Tangential, R: Rolling, C: Cohesion>(
    p: &Particles,
    table: &PairTable,
    i: usize,
    j: usize,
    hist: &mut ContactHistory,
    touch: &mut bool,
    hist_dt: f64,
    limit: f64,
) -> Option<(ContactOut, f64)> {
    let d = p.x[i] - p.x[j];
    let rsq = d.norm_squared();
    let (ri, rj) = (p.r[i], p.r[j]);
    let rs = ri + rj;
    if rsq >= rs * rs {
        if *touch {
            *touch = false;
            *hist = ContactHistory::default();
        }
        return None;
    }
    *touch = true;
    let dist = rsq.sqrt();
    let inv = 1.0 / dist;
    let en = d * inv;
    let delta = rs - dist;
    let (mi, mj) = (p.m[i], p.m[j]);
    let ms = mi + mj;
    // one division for both reduced radius and mass
    let q = 1.0 / (rs * ms);
    let geom = ContactGeom {
        en,
        delta,
        reff: ri * rj * ms * q,
        meff: mi * mj * rs * q,
        vr: p.v[i] - p.v[j],
        wi: p.w[i],
        wj: p.w[j],
        vr_p: p.vp[i] - p.vp[j],
        cri: ri - 0.5 * delta,
        crj: rj - 0.5 * delta,
    };
    let pp = table.get(p.mat[i] as usize, p.mat[j] as usize);
    let fc = C::pair(pp.cohesion, dist, ri, rj);
    let o = contact_force::<T, R>(&geom, pp, hist, fc, hist_dt);
    let rmin = ri.min(rj);
    let ratio = if delta > limit * rmin {
        delta / rmin
    } else {
        0.0
    };
    Some((o, ratio))
}

/// Keep each mesh contact once: faces always; an edge unless a face contact
/// on a triangle containing it exists or the same edge was kept; a vertex
/// unless a face or edge contact on a triangle containing it exists or the
/// same vertex was kept.
fn dedupe_mesh(ents: &mut [WallContact], walls: &[WallSlot]) {
    for a in 0..ents.len() {
        let Some(ha) = ents[a].hit else { continue };
        let fa = ha.feature;
        if matches!(fa, Feature::Primitive | Feature::Face) {
            continue;
        }
        let Wall::Mesh(mesh) = &walls[ents[a].wall as usize].wall else {
            continue;
        };
        let mut drop = false;
        for b in 0..ents.len() {
            if b == a || ents[b].wall != ents[a].wall {
                continue;
            }
            let Some(hb) = ents[b].hit else { continue };
            let covers = match (fa, hb.feature) {
                (Feature::Edge(..), Feature::Face) => mesh.touches(ents[b].sub, fa),
                (Feature::Vertex(_), Feature::Face | Feature::Edge(..)) => {
                    mesh.touches(ents[b].sub, fa)
                }
                (x, y) => x == y && b < a,
            };
            if covers {
                drop = true;
                break;
            }
        }
        if drop {
            ents[a].hit = None;
        }
    }
}
