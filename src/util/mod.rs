//! Small things every layer uses, at the bottom of the layers: atomic
//! writes, a stable fingerprint, numbers as messages print them, text files read safely, who this process is, what a stop signal ends, the one seeding function, small statistics, NaN in JSON, text for XML, and
//! the located-error interface a configuration file offers its stages.

pub mod atomic;
pub mod digest;
pub mod fmt;
pub mod input;
pub mod interrupt;
pub mod process;
pub mod seed;
pub mod serde_nan;
pub mod source;
pub mod stats;
pub mod xml;
