//! What the project's tests share (a dev-dependency only, never in a binary).
//!
//! - [`alloc`]: the counting global allocator of the allocation-free tests.
//! - [`fuzz`]: the property-based harnesses' case count and hang watchdog.
//! - [`urdf`]: the robot's URDF, its path and its text.

pub mod alloc;
pub mod fuzz;
pub mod urdf;
