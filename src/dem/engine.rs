//! The stepping engine: state of one simulation and the step, monomorphised
//! over the contact model's parts. One step is, in a fixed order:
//! half kick + drift (and the displacement check), neighbour rebuild when
//! needed, pair forces (in parallel, into per-pair storage), then per
//! particle: gather of its pairs in list order, its wall contacts, gravity
//! and the second half kick. The result is identical for any thread count.

use crate::dem::contact::{
    Cohesion, ContactGeom, ContactHistory, ContactOut, Rolling, Tangential, contact_force,
};
use crate::dem::guard::{FailureCause, Guards, SimFailure};
use crate::dem::material::PairTable;
use crate::dem::neighbor::Neighbors;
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
    pub max_overlap: f64,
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
/// must be commutative and associative exactly, like max and or).
fn chunks<R: Send + Sync + Copy>(
    n: usize,
    size: usize,
    id: R,
    f: impl Fn(Range<usize>) -> R + Sync,
    comb: impl Fn(R, R) -> R + Sync,
) -> R {
    if n <= size || rayon::current_num_threads() == 1 {
        return if n == 0 { id } else { f(0..n) };
    }
    (0..n.div_ceil(size))
        .into_par_iter()
        .map(|c| f(c * size..((c + 1) * size).min(n)))
        .reduce(|| id, &comb)
}

const CHUNK_P: usize = 256;
const CHUNK_PAIRS: usize = 1024;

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
            max_overlap: 0.0,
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
                let mut need = false;
                let mut bad = false;
                for i in rg {
                    // SAFETY: chunks are disjoint ranges of particle indices.
                    let (xi, vi, wi) = unsafe { (x.at(i), v.at(i), w.at(i)) };
                    *vi += f[i] * (dtf * im[i]);
                    *wi += t[i] * (dtf * ii[i]);
                    *xi += *vi * dt;
                    need |= (*xi - xr[i]).norm_squared() > half_skin2;
                    bad |= !(xi.x + xi.y + xi.z + wi.x + wi.y + wi.z).is_finite();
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

    /// Pair forces into per-pair storage (or, with one thread, straight
    /// into the particles' sums in the same order). Returns max overlap ratio.
    fn pair_forces<T: Tangential, R: Rolling, C: Cohesion>(
        &mut self,
        hist_dt: f64,
        serial: bool,
    ) -> f64 {
        let np = self.nl.pairs.len();
        let p = &self.p;
        let table = &self.table;
        let pairs = &self.nl.pairs;
        if serial {
            for i in 0..p.len() {
                self.p.f[i] = Vec3::zeros();
                self.p.t[i] = Vec3::zeros();
            }
            let mut mx: f64 = 0.0;
            for k in 0..np {
                let [i, j] = pairs[k];
                let (i, j) = (i as usize, j as usize);
                let p = &self.p;
                if let Some((o, ratio)) = pair_kernel::<T, R, C>(
                    p,
                    table,
                    i,
                    j,
                    &mut self.nl.hist[k],
                    &mut self.nl.touch[k],
                    hist_dt,
                ) {
                    mx = mx.max(ratio);
                    self.p.f[i] += o.f;
                    self.p.t[i] += o.ti;
                    self.p.f[j] -= o.f;
                    self.p.t[j] += o.tj;
                }
            }
            return mx;
        }
        let (hist, touch, out) = (
            Ptr::new(&mut self.nl.hist),
            Ptr::new(&mut self.nl.touch),
            Ptr::new(&mut self.nl.out),
        );
        chunks(
            np,
            CHUNK_PAIRS,
            0.0f64,
            |rg| {
                let mut mx: f64 = 0.0;
                for k in rg {
                    let [i, j] = pairs[k];
                    // SAFETY: each pair index k belongs to exactly one chunk.
                    let (h, tc, o) = unsafe { (hist.at(k), touch.at(k), out.at(k)) };
                    if let Some((f, ratio)) =
                        pair_kernel::<T, R, C>(p, table, i as usize, j as usize, h, tc, hist_dt)
                    {
                        mx = mx.max(ratio);
                        *o = f;
                    }
                }
                mx
            },
            f64::max,
        )
    }

    /// Per particle: gather pair forces (unless already summed), wall
    /// contacts, gravity, and (if `kick`) the second half kick.
    /// Returns the max wall overlap ratio.
    fn particle_pass<T: Tangential, R: Rolling, C: Cohesion>(
        &mut self,
        kick: bool,
        hist_dt: f64,
        summed: bool,
    ) -> f64 {
        let n = self.p.len();
        let dtf = 0.5 * self.dt;
        let g = self.gravity;
        let (fp, tp, vp, wp) = (
            Ptr::new(&mut self.p.f),
            Ptr::new(&mut self.p.t),
            Ptr::new(&mut self.p.v),
            Ptr::new(&mut self.p.w),
        );
        let wcp = Ptr::new(&mut self.wc);
        let p = &self.p;
        let (x, r, m, im, ii, mat) = (&p.x, &p.r, &p.m, &p.inv_m, &p.inv_i, &p.mat);
        let nl = &self.nl;
        let (walls, table, wc_start) = (&self.walls, &self.table, &self.wc_start);
        chunks(
            n,
            CHUNK_P,
            0.0f64,
            |rg| {
                let mut mx: f64 = 0.0;
                for i in rg {
                    // SAFETY: particle i and its wall entries belong to this chunk only.
                    let (fi, ti, vi, wi) = unsafe { (fp.at(i), tp.at(i), vp.at(i), wp.at(i)) };
                    let (mut f, mut t) = if summed {
                        (*fi, *ti)
                    } else {
                        let mut f = Vec3::zeros();
                        let mut t = Vec3::zeros();
                        for s in nl.second_start[i]..nl.second_start[i + 1] {
                            let k = nl.second_idx[s as usize] as usize;
                            if nl.touch[k] {
                                let o = &nl.out[k];
                                f -= o.f;
                                t += o.tj;
                            }
                        }
                        for k in nl.first_start[i] as usize..nl.first_start[i + 1] as usize {
                            if nl.touch[k] {
                                let o = &nl.out[k];
                                f += o.f;
                                t += o.ti;
                            }
                        }
                        (f, t)
                    };
                    let (s, e) = (wc_start[i] as usize, wc_start[i + 1] as usize);
                    if s < e {
                        let ents = unsafe {
                            std::slice::from_raw_parts_mut(wcp.at(s) as *mut WallContact, e - s)
                        };
                        let mut any_mesh = false;
                        for c in ents.iter_mut() {
                            let slot = &walls[c.wall as usize];
                            c.hit = if slot.enabled {
                                slot.wall.hit(c.sub, &x[i], r[i])
                            } else {
                                None
                            };
                            any_mesh |= c.hit.is_some_and(|h| h.feature != Feature::Primitive);
                        }
                        if any_mesh {
                            dedupe_mesh(ents, walls);
                        }
                        for c in ents.iter_mut() {
                            match c.hit {
                                None => {
                                    if c.touch {
                                        c.touch = false;
                                        c.hist = ContactHistory::default();
                                    }
                                }
                                Some(h) => {
                                    c.touch = true;
                                    let pp = table.get(
                                        mat[i] as usize,
                                        walls[c.wall as usize].material as usize,
                                    );
                                    let geom = ContactGeom {
                                        en: h.en,
                                        delta: h.delta,
                                        reff: r[i],
                                        meff: m[i],
                                        vr: *vi,
                                        wi: *wi,
                                        wj: Vec3::zeros(),
                                        cri: r[i] - 0.5 * h.delta,
                                        crj: 0.0,
                                    };
                                    let fc = C::wall(pp.cohesion, r[i], h.h);
                                    let o =
                                        contact_force::<T, R>(&geom, pp, &mut c.hist, fc, hist_dt);
                                    f += o.f;
                                    t += o.ti;
                                    mx = mx.max(h.delta / r[i]);
                                }
                            }
                        }
                    }
                    f += g * m[i];
                    *fi = f;
                    *ti = t;
                    if kick {
                        *vi += f * (dtf * im[i]);
                        *wi += t * (dtf * ii[i]);
                    }
                }
                mx
            },
            f64::max,
        )
    }

    fn find_overlap(&self, limit: f64) -> Option<usize> {
        for k in 0..self.nl.pairs.len() {
            let [i, j] = self.nl.pairs[k];
            let (i, j) = (i as usize, j as usize);
            let d = (self.p.x[i] - self.p.x[j]).norm();
            let delta = self.p.r[i] + self.p.r[j] - d;
            if delta / self.p.r[i].min(self.p.r[j]) > limit {
                return Some(if self.p.r[i] <= self.p.r[j] { i } else { j });
            }
        }
        for i in 0..self.p.len() {
            for c in &self.wc[self.wc_start[i] as usize..self.wc_start[i + 1] as usize] {
                if let Some(h) = c.hit
                    && h.delta / self.p.r[i] > limit
                {
                    return Some(i);
                }
            }
        }
        None
    }

    fn evaluate<T: Tangential, R: Rolling, C: Cohesion>(
        &mut self,
        kick: bool,
        hist_dt: f64,
    ) -> f64 {
        let serial = rayon::current_num_threads() == 1;
        let a = self.pair_forces::<T, R, C>(hist_dt, serial);
        let b = self.particle_pass::<T, R, C>(kick, hist_dt, serial);
        a.max(b)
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
            self.max_overlap = self.evaluate::<T, R, C>(false, 0.0);
            self.forces_valid = true;
        }
        for _ in 0..n {
            let (need, bad) = self.initial_integrate();
            if bad {
                return Err(self.fail(FailureCause::NotFinite, self.first_non_finite()));
            }
            if need || self.need_rebuild {
                self.rebuild();
            }
            self.max_overlap = self.evaluate::<T, R, C>(true, self.dt);
            self.time += self.dt;
            self.step += 1;
            self.particle_steps += self.p.len() as u64;
            self.check_guards()?;
        }
        Ok(())
    }

    fn check_guards(&mut self) -> Result<(), SimFailure> {
        let g = self.guards;
        if !self.max_overlap.is_finite() {
            return Err(self.fail(FailureCause::NotFinite, self.first_non_finite()));
        }
        if self.max_overlap > g.max_overlap_ratio {
            return Err(self.fail(
                FailureCause::Overlap {
                    ratio: self.max_overlap,
                    limit: g.max_overlap_ratio,
                },
                self.find_overlap(g.max_overlap_ratio),
            ));
        }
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

/// Contact of pair (i, j): None when apart (history cleared).
#[inline(always)]
fn pair_kernel<T: Tangential, R: Rolling, C: Cohesion>(
    p: &Particles,
    table: &PairTable,
    i: usize,
    j: usize,
    hist: &mut ContactHistory,
    touch: &mut bool,
    hist_dt: f64,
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
    let en = d / dist;
    let delta = rs - dist;
    let (mi, mj) = (p.m[i], p.m[j]);
    let geom = ContactGeom {
        en,
        delta,
        reff: ri * rj / rs,
        meff: mi * mj / (mi + mj),
        vr: p.v[i] - p.v[j],
        wi: p.w[i],
        wj: p.w[j],
        cri: ri - 0.5 * delta,
        crj: rj - 0.5 * delta,
    };
    let pp = table.get(p.mat[i] as usize, p.mat[j] as usize);
    let fc = C::pair(pp.cohesion, dist, ri, rj);
    let o = contact_force::<T, R>(&geom, pp, hist, fc, hist_dt);
    Some((o, delta / ri.min(rj)))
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
