//! Measurements of the angle-of-repose scene on plain particle arrays
//! (centres in m, radii in m, masses in kg): they know nothing of the solver,
//! so they can be tested on synthetic packings with known answers.
//! Each file documents its method and its error.

pub mod bed;
pub mod cost;
pub mod energy;
pub mod flow;
pub mod porosity;
pub mod repose;

pub use bed::{BedOptions, BedVolume, FunnelBore, bed_volume};
pub use cost::CostMeter;
pub use energy::{na_tke, translational_ke};
pub use flow::{FlowMeasurement, mass_flow};
pub use porosity::{ControlCylinder, PorosityMeasurement, porosity, porosity_of_stack};
pub use repose::{AorMeasurement, AorOptions, HeapFrame, angle_of_repose};
