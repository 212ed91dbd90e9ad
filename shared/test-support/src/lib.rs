//! What the project's tests share (a dev-dependency only, never in a binary).
//!
//! - [`alloc`]: the counting global allocator of the allocation-free tests.
//! - [`fuzz`]: the property-based harnesses' case count and hang watchdog.

pub mod alloc;
pub mod fuzz;
