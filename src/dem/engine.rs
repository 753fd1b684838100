//! The stepping engine: the state of one simulation and the batch loop.
//! One step is, in a fixed order: half kick + drift (and the displacement
//! check), neighbour rebuild when needed, then block by block the pair
//! forces (the pairs earlier blocks share with the block, then its own) and
//! per particle its wall contacts, gravity and the second half kick
//! (step/). The steps between two rebuilds form a segment that the crew
//! runs in parallel (crew.rs). Every particle sums its forces in an order
//! that does not depend on the blocks, so the cut may follow the threads
//! and their measured speed while the result stays identical for any
//! thread count.

use crate::dem::contact::{Cohesion, Rolling, Tangential};
use crate::dem::crew;
use crate::dem::guard::{FailureCause, SimFailure};
use crate::dem::neighbor::block_count;
use crate::dem::step::{Energy, PassOut, Step, StepArrays, Worst, first_half};
use crate::dem::world::{WallContact, World};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, Ordering};

/// Particles per unit of the wall-candidate search.
const WALL_RUN: usize = 512;

/// Where a batch of steps stands, between the steps of its segments.
struct Batch {
    steps: u64,
    done: u64,
    /// (rebuild needed, non-finite) of the next step's first half, when the
    /// last step's fused pass has done it.
    fused_first_half: Option<(bool, bool)>,
    /// Drift bound since the near lists were last filtered (m).
    moved: f64,
}

impl World {
    /// Rebuild neighbour pairs and wall candidate lists, carrying history.
    pub fn rebuild(&mut self) {
        let reach = self.skin;
        let perm = self.nl.rebuild(&mut self.p, self.skin);
        let n = self.p.len();
        // Each particle's wall candidates, with the history of the contacts
        // it had: found in runs of particles (in parallel when the pool has
        // threads) and joined in particle order, the same lists either way.
        let (walls, wc, wc_start, px, pr) =
            (&self.walls, &self.wc, &self.wc_start, &self.p.x, &self.p.r);
        let search = |run: usize| -> (Vec<WallContact>, Vec<u32>) {
            let mut found = Vec::new();
            let mut ends = Vec::new();
            for a in run * WALL_RUN..((run + 1) * WALL_RUN).min(n) {
                let old = perm[a] as usize;
                let olds = &wc[wc_start[old] as usize..wc_start[old + 1] as usize];
                let (x, r) = (px[a], pr[a]);
                for (wi, slot) in walls.iter().enumerate() {
                    if !slot.enabled {
                        continue;
                    }
                    slot.wall.candidates(&x, r + reach, &mut |sub| {
                        let prev = olds
                            .iter()
                            .find(|c| c.wall == wi as u32 && c.sub == sub && c.touch);
                        found.push(WallContact {
                            wall: wi as u32,
                            sub,
                            particle: a as u32,
                            hist: prev.map(|c| c.hist).unwrap_or_default(),
                            touch: prev.is_some(),
                            hit: None,
                        });
                    });
                }
                ends.push(found.len() as u32);
            }
            (found, ends)
        };
        let runs = n.div_ceil(WALL_RUN);
        let parts: Vec<(Vec<WallContact>, Vec<u32>)> =
            if rayon::current_num_threads() > 1 && runs > 1 {
                use rayon::prelude::*;
                (0..runs).into_par_iter().map(search).collect()
            } else {
                (0..runs).map(search).collect()
            };
        self.wc_spare_start.clear();
        self.wc_spare.clear();
        self.wc_spare_start.push(0);
        for (found, ends) in parts {
            let base = self.wc_spare.len() as u32;
            self.wc_spare_start.extend(ends.iter().map(|&e| e + base));
            self.wc_spare.extend_from_slice(&found);
        }
        debug_assert_eq!(self.wc_spare_start.len(), n + 1);
        std::mem::swap(&mut self.wc, &mut self.wc_spare);
        std::mem::swap(&mut self.wc_start, &mut self.wc_spare_start);
        // Blocks by the work of both units: the particle pass costs about
        // eight near pairs, plus two per wall candidate and ten per wall
        // contact (measured on the heap, whose floor contacts would
        // otherwise load the lowest block).
        let (wc, wc_start) = (&self.wc, &self.wc_start);
        let nb = block_count(n, rayon::current_num_threads());
        self.nl.cut_blocks(n, nb, &self.block_share, |i| {
            let ents = &wc[wc_start[i] as usize..wc_start[i + 1] as usize];
            8 + 2 * ents.len() + 8 * ents.iter().filter(|c| c.touch).count()
        });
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

    /// First half kick and drift of every particle (at the start of a
    /// batch; inside a batch it is fused into the particle pass). Returns
    /// (rebuild needed, any non-finite).
    fn initial_integrate(&mut self) -> (bool, bool) {
        let dt = self.dt;
        let dtf = 0.5 * dt;
        let half_skin2 = 0.25 * self.skin * self.skin;
        let p = &mut self.p;
        let mut need = false;
        let mut bad = false;
        for i in 0..p.len() {
            let dv = p.f[i] * (dtf * p.inv_m[i]);
            let dw = p.t[i] * (dtf * p.inv_i[i]);
            let (nd, bd) = first_half(
                &mut p.x[i],
                &mut p.v[i],
                &mut p.w[i],
                &mut p.vp[i],
                dv,
                dw,
                dt,
                &self.nl.x_ref[i],
                half_skin2,
            );
            need |= nd;
            bad |= bd;
        }
        (need, bad)
    }

    /// The block units of one step over the current arrays (valid until
    /// the next rebuild or change of particles).
    fn step_units<T, R, C>(&mut self, kick: bool, hist_dt: f64) -> Step<T, R, C> {
        self.kin_spare.fit(self.p.len());
        Step {
            a: StepArrays::of(self),
            dt: self.dt,
            hist_dt,
            limit: self.guards.max_overlap_ratio,
            gravity: self.gravity,
            half_skin2: 0.25 * self.skin * self.skin,
            near_skin: self.skin * self.near_fraction,
            refilter: AtomicBool::new(true),
            kick,
            energy_every: self.guards.energy_check_every,
            steps_before: self.step,
            model: PhantomData,
        }
    }

    /// Advance `n` steps with the model (T, R, C). Velocity Verlet:
    /// first half kick and drift, neighbour rebuild when due, pair forces,
    /// wall forces, second half kick. The steps between two rebuilds form
    /// a segment the crew runs in parallel, each step's second half kick
    /// fused with the next step's first (step/integrate.rs).
    pub fn run<T: Tangential, R: Rolling, C: Cohesion>(
        &mut self,
        n: u64,
    ) -> Result<(), SimFailure> {
        if !self.forces_valid {
            self.set_up_forces::<T, R, C>();
        }
        if self.energy_ref.is_none() && self.guards.energy_check_every > 0 {
            self.energy_ref = Some(self.mechanical());
        }
        let mut batch = Batch {
            steps: n,
            done: 0,
            fused_first_half: None,
            moved: 0.0,
        };
        while batch.done < n {
            let (need, bad) = match batch.fused_first_half.take() {
                Some(x) => x,
                None => self.initial_integrate(),
            };
            if bad {
                return Err(self.fail(FailureCause::NotFinite, self.first_non_finite()));
            }
            if need || self.need_rebuild {
                self.rebuild();
            }
            let units = self.step_units::<T, R, C>(true, self.dt);
            let done_before = batch.done;
            let mut outcome = Ok(());
            let busy = crew::run_segment(
                &units,
                units.a.blocks(),
                (n - batch.done) as usize,
                |s, pairs, passes| match self.end_step(&units, &mut batch, s, pairs, passes) {
                    Ok(go_on) => go_on,
                    Err(f) => {
                        outcome = Err(f);
                        false
                    }
                },
            );
            self.learn_shares(&busy, batch.done - done_before);
            outcome?;
        }
        Ok(())
    }

    /// The forces of the current state, histories not advanced (as
    /// LIGGGHTS' setup does), before the first step.
    fn set_up_forces<T: Tangential, R: Rolling, C: Cohesion>(&mut self) {
        if self.need_rebuild {
            self.rebuild();
        }
        self.p.vp.clone_from(&self.p.v);
        let units = self.step_units::<T, R, C>(false, 0.0);
        crew::run_segment(&units, units.a.blocks(), 1, |_, _, _| {
            self.kin_spare.swap_with(&mut self.p);
            false
        });
        self.forces_valid = true;
    }

    /// The leader's work between two steps of a segment: the written set
    /// becomes the state, the guards read the step's results, and the near
    /// lists' drift bound moves on. `Ok(true)`: the segment goes on;
    /// `Ok(false)`: it ends here (a rebuild is due, or the batch is done).
    fn end_step<T, R, C>(
        &mut self,
        units: &Step<T, R, C>,
        batch: &mut Batch,
        s: usize,
        pairs: &[Worst],
        passes: &[PassOut],
    ) -> Result<bool, SimFailure> {
        // The units' views follow the step's parity.
        self.kin_spare.swap_with(&mut self.p);
        let worst = pairs
            .iter()
            .chain(passes.iter().map(|q| &q.worst))
            .fold(Worst::NONE, |a, &b| a.max(b));
        let need = passes.iter().any(|q| q.need_rebuild);
        let bad = passes.iter().any(|q| q.bad);
        self.track_drift(units, batch, passes);
        self.time += self.dt;
        self.step += 1;
        self.particle_steps += self.p.len() as u64;
        self.pair_steps += self.nl.pairs.len() as u64;
        self.near_pair_steps += self
            .nl
            .near_len
            .iter()
            .map(|c| u64::from(c[0] + c[1]))
            .sum::<u64>();
        self.wall_candidate_steps += self.wc.len() as u64;
        batch.done += 1;
        // Each step but the batch's last fuses the next step's first half;
        // the last leaves full-step velocities.
        let fused = batch.done < batch.steps;
        if fused {
            batch.fused_first_half = Some((need, bad));
        }
        if worst.ratio > 0.0 {
            // The ratio and particle of the evaluation itself (the fused
            // drift has moved the particles since).
            return Err(self.fail(
                FailureCause::Overlap {
                    ratio: worst.ratio,
                    limit: self.guards.max_overlap_ratio,
                },
                Some(worst.particle as usize),
            ));
        }
        if units.energy_step(s) {
            self.check_energy(Energy::sum(passes.iter().map(|q| q.energy)))?;
        }
        Ok(fused && !need && !bad)
    }

    /// A bound on how far any particle moved since the near lists were
    /// last filtered. The step filtered at its positions, so the bound
    /// restarts there; its drift moved no particle further than the largest
    /// drift speed times dt. Once the sum may reach half the near skin, a
    /// pair left out could have closed its gap (at least the near skin), and
    /// the next step filters again. The 0.45 leaves a tenth of the near
    /// skin (two grains approaching) for rounding.
    fn track_drift<T, R, C>(
        &mut self,
        units: &Step<T, R, C>,
        batch: &mut Batch,
        passes: &[PassOut],
    ) {
        if units.refilter.swap(false, Ordering::Relaxed) {
            batch.moved = 0.0;
            self.filter_steps += 1;
        }
        let v2 = passes.iter().fold(0.0, |m: f64, q| m.max(q.drift_v2));
        batch.moved += v2.sqrt() * self.dt;
        if batch.moved >= 0.45 * units.near_skin {
            units.refilter.store(true, Ordering::Relaxed);
        }
    }

    /// Move the next cut towards equal busy times: a block's ideal share is
    /// inversely proportional to its time per unit of work in the segment
    /// just run, and the shares follow it halfway (segments are short and
    /// their times noisy).
    fn learn_shares(&mut self, busy: &[u64], steps: u64) {
        let work = &self.nl.block_work;
        let nb = work.len();
        if nb < 2 || busy.len() != nb || steps < 20 {
            return;
        }
        let speed: Vec<f64> = busy
            .iter()
            .zip(work)
            .map(|(&t, &w)| w as f64 / t as f64)
            .collect();
        if !speed.iter().all(|s| s.is_finite() && *s > 0.0) {
            return;
        }
        let mean = speed.iter().sum::<f64>() / nb as f64;
        if self.block_share.len() != nb {
            self.block_share = vec![1.0; nb];
        }
        for (share, s) in self.block_share.iter_mut().zip(speed) {
            *share = 0.5 * *share + 0.5 * s / mean;
        }
    }

    fn first_non_finite(&self) -> Option<usize> {
        (0..self.p.len()).find(|&i| {
            let (x, v, w) = (self.p.x[i], self.p.v[i], self.p.w[i]);
            !(x.x + x.y + x.z + v.x + v.y + v.z + w.x + w.y + w.z).is_finite()
        })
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

    /// The energy guard on the step's mechanical energy (summed per block
    /// in the pass).
    fn check_energy(&mut self, e: Energy) -> Result<(), SimFailure> {
        if !e.mechanical.is_finite() {
            return Err(self.fail(FailureCause::NotFinite, self.first_non_finite()));
        }
        match self.energy_ref {
            None => self.energy_ref = Some((e.mechanical, e.scale)),
            Some((e0, s0)) => {
                if e.mechanical - e0 > self.guards.energy_growth * s0 {
                    return Err(self.fail(
                        FailureCause::EnergyBlowUp {
                            energy: e.mechanical,
                            reference: e0,
                        },
                        Some(e.top.1 as usize),
                    ));
                }
            }
        }
        Ok(())
    }
}
