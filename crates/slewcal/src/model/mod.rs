//! The model, the floor above `numerics` that every engine stands on (MODEL.md "Frames and conventions",
//! "Error state", "Linearized error dynamics"; thesis ch. 2):
//!
//! * [`earth`]: WGS-84, the NED basis, Earth rate, gravity and the navigation acceleration;
//! * [`gravity`]: the gravitation and its gradient, WGS-84 normal or the thesis's point mass;
//! * [`notation`]: the thesis's `[a×]`, `û`, `ũ` (eq. 2.16–2.18);
//! * [`state`]: the error-state layout of named blocks;
//! * [`instrument`]: the error terms behind [`instrument::ErrorTerm`] and the model they compose;
//! * [`kinematics`]: the reference motion F is linearized about, and the navigation state;
//! * [`dynamics`]: F, Φ and Q of a step (eq. 2.6–2.15);
//! * [`measurement`]: the measurement models behind [`measurement::Measurement`].

pub mod dynamics;
pub mod earth;
pub mod gravity;
pub mod instrument;
pub mod kinematics;
pub mod measurement;
pub mod notation;
pub mod state;
