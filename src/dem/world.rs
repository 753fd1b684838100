//! The state of one simulation: particles and their two sets of
//! kinematics, walls and their contact entries, the pair table, the
//! neighbour lists, the clock and the guards. The engine (engine.rs) steps
//! it; the step (step/) reads and writes it through views.

use crate::dem::contact::ContactHistory;
use crate::dem::guard::Guards;
use crate::dem::material::PairTable;
use crate::dem::neighbor::Neighbors;
use crate::dem::particles::{Kinematics, Particles, Vec3};
use crate::dem::walls::{Hit, Wall};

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
    /// The particle whose entry this is (the pass visits entries, not
    /// particles: most particles have none).
    pub particle: u32,
    pub hist: ContactHistory,
    /// Whether the contact touched in the last evaluation.
    pub touch: bool,
    /// Transient: this step's hit on a mesh triangle (meshes need all hits
    /// before deduplication); always None for a primitive wall.
    pub(crate) hit: Option<Hit>,
}

#[derive(Clone, Debug)]
pub struct World {
    pub p: Particles,
    /// The kinematics a step writes (swapped with `p`'s after each step).
    pub kin_spare: Kinematics,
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
    pub(crate) wc_spare_start: Vec<u32>,
    pub(crate) wc_spare: Vec<WallContact>,
    pub need_rebuild: bool,
    pub forces_valid: bool,
    pub time: f64,
    pub step: u64,
    pub particle_steps: u64,
    /// Near-list pairs, and particle–wall candidates, summed over steps:
    /// the contact tests the steps made (what a particle-step costs).
    pub pair_steps: u64,
    pub wall_candidate_steps: u64,
    /// Pairs of the near lists (those within the near skin, the pairs
    /// whose contact law is evaluated), summed over steps, and the steps
    /// that filtered the neighbour list into them.
    pub near_pair_steps: u64,
    pub filter_steps: u64,
    /// Touching pairs, and touching particle–wall contacts, summed over
    /// steps, sampled (see `ContactWork`: counting them every step would
    /// cost a pass over the near list).
    pub contact_steps_sampled: u64,
    pub wall_contact_steps_sampled: u64,
    /// Steps taken since the touching contacts were last counted.
    pub steps_unsampled: u64,
    pub rebuilds: u64,
    /// (reference mechanical energy, scale) of the energy guard.
    pub energy_ref: Option<(f64, f64)>,
    /// Relative work each block is given at the next cut, learnt from the
    /// blocks' busy times (a core that runs slower gets less). Timing moves
    /// the cut, never the result: the sums do not depend on it.
    pub block_share: Vec<f64>,
    pub next_id: u64,
    /// The near lists' skin as a fraction of the skin (step/pairs.rs; the book's
    /// speed section gives the measurements behind an eighth). Any value
    /// gives the same bits.
    pub near_fraction: f64,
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
            kin_spare: Kinematics::default(),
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
            pair_steps: 0,
            near_pair_steps: 0,
            filter_steps: 0,
            wall_candidate_steps: 0,
            contact_steps_sampled: 0,
            steps_unsampled: 0,
            wall_contact_steps_sampled: 0,
            rebuilds: 0,
            energy_ref: None,
            block_share: Vec::new(),
            next_id: 0,
            near_fraction: 0.125,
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
                let new = (start.len() - 1) as u32;
                let ents = &self.wc[self.wc_start[i] as usize..self.wc_start[i + 1] as usize];
                wc.extend(ents.iter().map(|c| WallContact {
                    particle: new,
                    ..*c
                }));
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
}
