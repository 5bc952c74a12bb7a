//! The model: the Earth, the error-state layout, the instrument error terms and the linearized
//! error dynamics (MODEL.md "Frames and conventions", "Error state", "Linearized error
//! dynamics").

pub mod dynamics;
pub mod earth;
pub mod instrument;
pub mod kinematics;
pub mod measurement;
pub mod notation;
pub mod state;
