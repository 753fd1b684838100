//! Particle state as a struct of arrays. The order of particles is internal
//! (the neighbour rebuild sorts them by cell for cache locality); `id` is the
//! stable name of a particle.

use nalgebra::Vector3;

pub type Vec3 = Vector3<f64>;

#[derive(Clone, Debug, Default)]
pub struct Particles {
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
    pub w: Vec<Vec3>,
    /// Velocities predicted at the end of the step (v_{n+1/2} + dt/2 a_n),
    /// used by the normal dashpot; see `first_half` in step/integrate.rs.
    pub vp: Vec<Vec3>,
    /// Force and torque of the last evaluation (gravity included).
    pub f: Vec<Vec3>,
    pub t: Vec<Vec3>,
    pub r: Vec<f64>,
    pub m: Vec<f64>,
    pub inv_m: Vec<f64>,
    /// 1 / I with I = 2/5 m R^2.
    pub inv_i: Vec<f64>,
    pub mat: Vec<u32>,
    pub id: Vec<u64>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, id: u64, x: Vec3, v: Vec3, w: Vec3, r: f64, density: f64, mat: u32) {
        let m = 4.0 / 3.0 * std::f64::consts::PI * r * r * r * density;
        self.x.push(x);
        self.v.push(v);
        self.w.push(w);
        self.vp.push(v);
        self.f.push(Vec3::zeros());
        self.t.push(Vec3::zeros());
        self.r.push(r);
        self.m.push(m);
        self.inv_m.push(1.0 / m);
        self.inv_i.push(1.0 / (0.4 * m * r * r));
        self.mat.push(mat);
        self.id.push(id);
    }

    /// Reorder every array so that new[k] = old[perm[k]].
    pub fn permute(&mut self, perm: &[u32], scratch3: &mut Vec<Vec3>, scratch1: &mut Vec<f64>) {
        fn p3(a: &mut Vec<Vec3>, perm: &[u32], s: &mut Vec<Vec3>) {
            s.clear();
            s.extend(perm.iter().map(|&k| a[k as usize]));
            std::mem::swap(a, s);
        }
        fn p1(a: &mut Vec<f64>, perm: &[u32], s: &mut Vec<f64>) {
            s.clear();
            s.extend(perm.iter().map(|&k| a[k as usize]));
            std::mem::swap(a, s);
        }
        p3(&mut self.x, perm, scratch3);
        p3(&mut self.v, perm, scratch3);
        p3(&mut self.w, perm, scratch3);
        p3(&mut self.vp, perm, scratch3);
        p3(&mut self.f, perm, scratch3);
        p3(&mut self.t, perm, scratch3);
        p1(&mut self.r, perm, scratch1);
        p1(&mut self.m, perm, scratch1);
        p1(&mut self.inv_m, perm, scratch1);
        p1(&mut self.inv_i, perm, scratch1);
        self.mat = perm.iter().map(|&k| self.mat[k as usize]).collect();
        self.id = perm.iter().map(|&k| self.id[k as usize]).collect();
    }

    /// Keep particles whose flag is true, in order.
    pub fn retain(&mut self, keep: &[bool]) {
        fn r<T: Copy>(a: &mut Vec<T>, keep: &[bool]) {
            let mut k = 0;
            a.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        r(&mut self.x, keep);
        r(&mut self.v, keep);
        r(&mut self.w, keep);
        r(&mut self.vp, keep);
        r(&mut self.f, keep);
        r(&mut self.t, keep);
        r(&mut self.r, keep);
        r(&mut self.m, keep);
        r(&mut self.inv_m, keep);
        r(&mut self.inv_i, keep);
        r(&mut self.mat, keep);
        r(&mut self.id, keep);
    }
}

/// A second set of the kinematic arrays (x, v, w, vp): each step reads one
/// set and writes the other (step/), so a block's pass never writes what
/// another block's pairs read in the same step. Its contents between
/// segments are scratch.
#[derive(Clone, Debug, Default)]
pub struct Kinematics {
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
    pub w: Vec<Vec3>,
    pub vp: Vec<Vec3>,
}

impl Kinematics {
    /// Make room for `n` particles.
    pub fn fit(&mut self, n: usize) {
        for a in [&mut self.x, &mut self.v, &mut self.w, &mut self.vp] {
            a.resize(n, Vec3::zeros());
        }
    }

    /// Exchange these arrays with the particles' (a step's written set
    /// becomes the current state).
    pub fn swap_with(&mut self, p: &mut Particles) {
        std::mem::swap(&mut self.x, &mut p.x);
        std::mem::swap(&mut self.v, &mut p.v);
        std::mem::swap(&mut self.w, &mut p.w);
        std::mem::swap(&mut self.vp, &mut p.vp);
    }

    pub fn capacity_bytes(&self) -> usize {
        (self.x.capacity() + self.v.capacity() + self.w.capacity() + self.vp.capacity())
            * std::mem::size_of::<Vec3>()
    }
}
