//! Errors when building a simulation or adding to it (a run that goes
//! wrong while stepping is a `guard::SimFailure`, not an error).

use crate::dem::material::MaterialError;
use crate::dem::walls::WallError;
use crate::dem::walls::stl::StlError;

/// Errors when building a simulation or adding to it.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    #[error(transparent)]
    Material(#[from] MaterialError),
    #[error(transparent)]
    Wall(#[from] WallError),
    #[error(transparent)]
    Stl(#[from] StlError),
    #[error("invalid setting: {0}")]
    Config(String),
    #[error("insertion: {0}")]
    Insert(String),
}
