//! A ParaView time series of a run: one `.vtp` file of the grains per
//! frame, the walls as `.vtp` files written only when the set of enabled
//! walls changes (a stopper removed), and a `series.pvd` collection that
//! lists every frame with its simulated time beside the walls in force
//! then, so ParaView opens the whole run as one animated dataset.
//!
//! The collection is rewritten (atomically) after every frame, so a run
//! that is interrupted or fails still leaves a valid series of the frames
//! it wrote. Nothing here runs inside the solver's step: a frame is taken
//! between steps by whoever drives the simulation, and only when asked.

use crate::dem::Simulation;
use crate::dem::vtp::{Cells, Compression, DataArray, PolyData};
use crate::util::xml::xml_escape;
use std::path::{Path, PathBuf};

/// The collection's file name inside the series' folder.
pub const PVD: &str = "series.pvd";

/// The frames written so far and where they go.
pub struct FrameSeries {
    dir: PathBuf,
    compression: Compression,
    /// Infinite walls (the floor plane) are drawn within this distance of
    /// their reference point (m).
    extent: f64,
    /// (simulated time, particles file, walls file) of each frame.
    frames: Vec<(f64, String, String)>,
    /// The enabled flags of the walls last written, and that file's name.
    walls: Option<(Vec<bool>, String)>,
    walls_files: usize,
}

impl FrameSeries {
    /// A new series in `dir` (created if missing). A `series.pvd` already
    /// there is replaced at the first frame; frames of an earlier run
    /// beyond this run's last are left in place but not listed.
    pub fn create(dir: &Path, compression: Compression, extent: f64) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
        Ok(FrameSeries {
            dir: dir.to_path_buf(),
            compression,
            extent,
            frames: Vec::new(),
            walls: None,
            walls_files: 0,
        })
    }

    /// Frames written.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Simulated time of each frame (s).
    pub fn times(&self) -> Vec<f64> {
        self.frames.iter().map(|f| f.0).collect()
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Write the simulation's present state as the next frame, the walls
    /// if they changed, and the collection.
    pub fn write(&mut self, sim: &Simulation) -> std::io::Result<()> {
        let enabled: Vec<bool> = sim.walls().map(|w| w.2).collect();
        let walls = match &self.walls {
            Some((flags, name)) if *flags == enabled => name.clone(),
            _ => {
                let name = format!("walls_{:03}.vtp", self.walls_files);
                walls_polydata(sim, self.extent).write(&self.dir.join(&name), self.compression)?;
                self.walls_files += 1;
                self.walls = Some((enabled, name.clone()));
                name
            }
        };
        let name = format!("particles_{:06}.vtp", self.frames.len());
        particles_polydata(sim).write(&self.dir.join(&name), self.compression)?;
        self.frames.push((sim.time(), name, walls));
        crate::util::atomic::write_atomic(&self.dir.join(PVD), self.pvd().as_bytes())
    }

    /// The collection: at each frame's time, part 0 the grains and part 1
    /// the walls.
    pub fn pvd(&self) -> String {
        let mut out = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, particles, walls) in &self.frames {
            // Shortest round-trip form: a reader gets the solver's time back.
            for (part, file) in [(0, particles), (1, walls)] {
                out.push_str(&format!(
                    "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"{part}\" file=\"{}\"/>\n",
                    xml_escape(file)
                ));
            }
        }
        out.push_str("  </Collection>\n</VTKFile>\n");
        out
    }
}

fn v3(v: &crate::dem::Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The grains: centres as points; radius, velocity, angular velocity, id,
/// and the touching contacts with other grains and with walls.
pub fn particles_polydata(sim: &Simulation) -> PolyData {
    let vec = |a: &[crate::dem::Vec3]| a.iter().map(v3).collect::<Vec<_>>();
    let (grains, walls) = sim.contacts_per_particle();
    PolyData {
        points: vec(sim.positions()),
        cells: Cells::Vertices,
        point_data: vec![
            DataArray::float64("radius", 1, sim.radii().iter().copied()),
            DataArray::vectors("velocity", &vec(sim.velocities())),
            DataArray::vectors("angular_velocity", &vec(sim.angular_velocities())),
            DataArray::uint64("id", sim.ids().iter().copied()),
            DataArray::int32("contacts", grains.iter().map(|&c| c as i32)),
            DataArray::int32("wall_contacts", walls.iter().map(|&c| c as i32)),
        ],
        cell_data: vec![],
    }
}

/// The enabled walls as triangles, each with its wall's handle number.
pub fn walls_polydata(sim: &Simulation, extent: f64) -> PolyData {
    let mut points = Vec::new();
    let mut tris = Vec::new();
    let mut wall = Vec::new();
    for (k, (w, _, enabled)) in sim.walls().enumerate() {
        if !enabled {
            continue;
        }
        for t in w.triangles(extent) {
            let base = points.len() as i64;
            points.extend(t.iter().map(v3));
            tris.push([base, base + 1, base + 2]);
            wall.push(k as i32);
        }
    }
    PolyData {
        points,
        cells: Cells::Triangles(tris),
        point_data: vec![],
        cell_data: vec![DataArray::int32("wall", wall)],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::{Material, PairCoeffs, SimConfig, Vec3, Wall};

    fn sim() -> Simulation {
        let mut s = Simulation::new(SimConfig {
            materials: vec![Material {
                young: 1e7,
                poisson: 0.3,
                density: 2500.0,
            }],
            pairs: vec![(
                0,
                0,
                PairCoeffs {
                    restitution: 0.5,
                    sliding_friction: 0.5,
                    rolling_friction: 0.1,
                    cohesion: 0.0,
                },
            )],
            gravity: Vec3::new(0.0, 0.0, -9.81),
            dt: 1e-5,
            skin: 1e-3,
            guards: Default::default(),
        })
        .unwrap();
        s.add_wall(Wall::plane(Vec3::zeros(), Vec3::z()).unwrap(), 0)
            .unwrap();
        s.add_wall(
            Wall::disk(Vec3::new(0.0, 0.0, 0.05), Vec3::z(), 0.01).unwrap(),
            0,
        )
        .unwrap();
        for k in 0..3 {
            s.add_particle(
                Vec3::new(0.003 * k as f64, 0.0, 0.001),
                Vec3::zeros(),
                Vec3::zeros(),
                0.001,
                0,
            )
            .unwrap();
        }
        s
    }

    #[test]
    fn the_collection_lists_every_frame_and_new_walls_only_when_they_change() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = sim();
        let mut f =
            FrameSeries::create(&dir.path().join("frames"), Compression::None, 0.1).unwrap();
        f.write(&s).unwrap();
        s.step(10).unwrap();
        f.write(&s).unwrap();
        let disk = crate::dem::WallId(1);
        s.set_wall_enabled(disk, false);
        s.step(10).unwrap();
        f.write(&s).unwrap();
        let pvd = std::fs::read_to_string(dir.path().join("frames").join(PVD)).unwrap();
        assert_eq!(pvd.matches("<DataSet").count(), 6, "{pvd}");
        assert_eq!(pvd.matches("walls_000.vtp").count(), 2, "{pvd}");
        assert_eq!(pvd.matches("walls_001.vtp").count(), 1, "{pvd}");
        assert!(pvd.contains(&format!("timestep=\"{:?}\"", s.time())));
        assert!(dir.path().join("frames/particles_000002.vtp").exists());
        assert!(!dir.path().join("frames/walls_002.vtp").exists());
        assert_eq!(f.times().len(), 3);
        assert_eq!(f.times()[0], 0.0);
    }

    #[test]
    fn the_grains_carry_every_array_one_tuple_each() {
        let s = sim();
        let pd = particles_polydata(&s);
        assert_eq!(pd.points.len(), 3);
        let names: Vec<&str> = pd.point_data.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "radius",
                "velocity",
                "angular_velocity",
                "id",
                "contacts",
                "wall_contacts"
            ]
        );
        assert!(pd.point_data.iter().all(|a| a.tuples() == 3));
        let w = walls_polydata(&s, 0.1);
        assert!(matches!(&w.cells, Cells::Triangles(t) if !t.is_empty()));
        w.to_bytes(Compression::Zlib).unwrap();
    }
}
