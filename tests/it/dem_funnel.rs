//! The funnel of tests/fixtures/dem/funnel_small.toml: while the disk
//! stopper is in place no grain centre gets below the stopper plane minus
//! the largest radius (geometry: a sphere resting on the disk or the cone
//! has its centre above them); once the stopper is removed grains flow out.

use repose::dem::setup::{Event, Setup};
use std::path::Path;

#[test]
fn stopper_holds_then_releases() {
    let setup = Setup::load(Path::new("tests/fixtures/dem/funnel_small.toml")).unwrap();
    let prep = setup.build(Path::new("tests/fixtures/dem")).unwrap();
    let mut sim = prep.sim;
    let mut stopper = None;
    for (_, ev) in prep.events {
        match ev {
            Event::Insert(ins) => {
                assert_eq!(sim.insert(&ins).unwrap().inserted, 300);
            }
            Event::DisableWall(id) => stopper = Some(id),
        }
    }
    let stopper = stopper.unwrap();
    sim.run_for(0.05).unwrap();
    let zmin = sim
        .positions()
        .iter()
        .map(|x| x.z)
        .fold(f64::INFINITY, f64::min);
    assert!(
        zmin > 0.03 - 0.0007,
        "a grain passed the closed stopper: z {zmin}"
    );
    sim.set_wall_enabled(stopper, false);
    sim.run_for(0.06).unwrap();
    let below = sim.positions().iter().filter(|x| x.z < 0.025).count();
    assert!(below > 30, "only {below} grains left the funnel");
}
