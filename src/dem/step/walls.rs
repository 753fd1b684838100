//! The wall contacts of one block's particles: primitives hit and forced
//! at once, mesh triangles hit first and their duplicates at shared edges
//! and vertices dropped, each touching contact through the contact law two
//! at a time in the lanes of an [`F2`].

use super::views::{Kin, StepArrays};
use super::{Model, Step, Worst};
use crate::dem::contact::cohesion::wall_area;
use crate::dem::contact::{
    Coefs, Cohesion, ContactGeom, ContactHistory, ContactOut, F2, HertzLaw, Real, Rolling, Springs,
    Tangential, V3,
};
use crate::dem::material::PairTable;
use crate::dem::walls::{Feature, Hit, Wall};
use crate::dem::world::{WallContact, WallSlot};
use std::marker::PhantomData;
use std::ops::Range;

impl<T: Tangential, R: Rolling, C: Cohesion> Step<T, R, C> {
    /// The wall contacts of particles `rg`, added to their pair sums (the
    /// order the sums had when the walls were added in the kick loop).
    /// Apart from that loop, which then keeps its values in registers:
    /// with the wall code inside it spilled most of them to the stack.
    /// Only the particles with wall candidates are visited (their entries
    /// are contiguous and name their particle), and the touching ones go
    /// through the law two at a time, like the pairs.
    ///
    /// # Safety
    /// As for `pass`.
    pub(super) unsafe fn walls(&self, rg: Range<usize>, rd: &Kin) -> Worst {
        let a = &self.a;
        unsafe {
            let walls = a.walls.slice(0..a.walls.1);
            let mut law = WallBatch::<T, R, C> {
                a,
                kin: rd,
                walls,
                table: &*a.table,
                hist_dt: self.hist_dt,
                limit: self.limit,
                wait: None,
                worst: Worst::NONE,
                model: PhantomData,
            };
            let (mut k, e) = (
                a.wc_start.get(rg.start) as usize,
                a.wc_start.get(rg.end) as usize,
            );
            while k < e {
                let i = a.wc.get_ref(k).particle as usize;
                let end = a.wc_start.get(i + 1) as usize;
                let (x, r) = (rd.x.get_ref(i), a.r.get(i));
                // Primitives: contact and force at once. Mesh triangles:
                // all hits first, then the duplicates at shared edges and
                // vertices dropped, then their forces.
                let mut any_mesh = false;
                for c in k..end {
                    let ent = a.wc.at(c);
                    let slot = &walls[ent.wall as usize];
                    if let Wall::Mesh(m) = &slot.wall {
                        ent.hit = if slot.enabled {
                            m.hit(ent.sub, x, r)
                        } else {
                            None
                        };
                        any_mesh = true;
                        continue;
                    }
                    // A primitive's hit goes to the law by value and its
                    // entry's `hit` stays None as the rebuild made it:
                    // only meshes' entries are read back (clearing it
                    // every step was a 56-byte copy that stalled the pass).
                    debug_assert!(ent.hit.is_none());
                    let h = if slot.enabled {
                        slot.wall.hit(ent.sub, x, r)
                    } else {
                        None
                    };
                    law.contact(c, i, h);
                }
                if any_mesh {
                    dedupe_mesh(a.wc.slice_mut(k..end), walls);
                    for c in k..end {
                        let ent = a.wc.get_ref(c);
                        if matches!(walls[ent.wall as usize].wall, Wall::Mesh(_)) {
                            let h = ent.hit;
                            law.contact(c, i, h);
                        }
                    }
                }
                k = end;
            }
            law.flush();
            law.worst
        }
    }
}

/// A wall contact found touching, waiting for the law: its entry, its
/// particle and the hit.
#[derive(Clone, Copy)]
struct WallTouch {
    entry: u32,
    i: u32,
    hit: Hit,
}

/// Runs the law on touching wall contacts two at a time, in the lanes of an
/// [`F2`], and adds each result to its particle in the order the contacts
/// were found (each particle's in entry order, as one at a time would).
struct WallBatch<'s, T, R, C> {
    a: &'s StepArrays,
    kin: &'s Kin,
    walls: &'s [WallSlot],
    table: &'s PairTable,
    hist_dt: f64,
    limit: f64,
    wait: Option<WallTouch>,
    /// The worst overlap beyond the guard so far.
    worst: Worst,
    model: PhantomData<Model<T, R, C>>,
}

impl<T: Tangential, R: Rolling, C: Cohesion> WallBatch<'_, T, R, C> {
    /// Wall entry `entry` of particle `i` with this step's hit: its history
    /// cleared when it just came apart, else its force on the way.
    ///
    /// # Safety
    /// As for `Step::pass`; `entry` is particle i's, and no reference to it
    /// is live.
    #[inline(always)]
    unsafe fn contact(&mut self, entry: usize, i: usize, h: Option<Hit>) {
        let ent = unsafe { self.a.wc.at(entry) };
        let Some(hit) = h else {
            if ent.touch {
                ent.touch = false;
                ent.hist = ContactHistory::default();
            }
            return;
        };
        ent.touch = true;
        let c = WallTouch {
            entry: entry as u32,
            i: i as u32,
            hit,
        };
        match self.wait.take() {
            None => self.wait = Some(c),
            Some(w) => unsafe {
                let o = self.eval::<F2>([w, c]);
                self.apply(&w, &o, 0);
                self.apply(&c, &o, 1);
            },
        }
    }

    /// The contact left waiting, alone.
    ///
    /// # Safety
    /// As for `contact`.
    #[inline(always)]
    unsafe fn flush(&mut self) {
        if let Some(w) = self.wait.take() {
            unsafe {
                let o = self.eval::<f64>([w, w]);
                self.apply(&w, &o, 0);
            }
        }
    }

    /// Lane `l` of `o` added to its particle's sums, and its overlap to
    /// the guard's worst.
    ///
    /// # Safety
    /// As for `contact`.
    #[inline(always)]
    unsafe fn apply<S: Real>(&mut self, c: &WallTouch, o: &ContactOut<S>, l: usize) {
        let (a, i) = (self.a, c.i as usize);
        unsafe {
            *a.f.at(i) += o.f.lane(l);
            *a.t.at(i) += o.ti.lane(l);
            let r = a.r.get(i);
            if c.hit.delta > self.limit * r {
                self.worst = self.worst.max(Worst::at(c.hit.delta / r, i));
            }
        }
    }

    /// The law of the first `S::LANES` of `c`, their histories updated.
    ///
    /// # Safety
    /// As for `contact`.
    #[inline(always)]
    unsafe fn eval<S: Real>(&self, c: [WallTouch; 2]) -> ContactOut<S> {
        let (a, kin) = (self.a, self.kin);
        let i = c.map(|t| t.i as usize);
        let e = c.map(|t| t.entry as usize);
        unsafe {
            let r = S::gather(|l| a.r.get(i[l]));
            let delta = S::gather(|l| c[l].hit.delta);
            let geom = ContactGeom {
                en: V3::gather(|l| c[l].hit.en),
                delta,
                reff: r,
                meff: S::gather(|l| a.m.get(i[l])),
                vr: V3::gather(|l| kin.v.get(i[l])),
                wi: V3::gather(|l| kin.w.get(i[l])),
                wj: V3::zeros(),
                vr_p: V3::gather(|l| kin.vp.get(i[l])),
                cri: r - S::splat(0.5) * delta,
                crj: S::splat(0.0),
                area: if C::ACTIVE {
                    S::gather(|l| wall_area(a.r.get(i[l]), c[l].hit.h))
                } else {
                    S::splat(0.0)
                },
            };
            let props = |l: usize| {
                let wall = a.wc.get_ref(e[l]).wall as usize;
                self.table
                    .get(a.mat.get(i[l]) as usize, self.walls[wall].material as usize)
            };
            let pp = [props(0), props(1)];
            let mut springs = Springs::gather(|l| a.wc.get_ref(e[l]).hist);
            let coefs = Coefs::gather(|l| pp[l]);
            let o = HertzLaw::<T, R, C>::force(&geom, &coefs, &mut springs, S::splat(self.hist_dt));
            for (l, &entry) in e.iter().enumerate().take(S::LANES) {
                a.wc.at(entry).hist = springs.lane(l);
            }
            o
        }
    }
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
