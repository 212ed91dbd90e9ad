//! The algorithms, as free functions over `(&Model, &mut Data)` with Pinocchio's names.

pub mod com;
pub mod contact;
pub mod dynamics;
pub mod kinematics;
pub mod statics;
