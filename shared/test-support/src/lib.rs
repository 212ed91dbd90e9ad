//! What the project's tests share (a dev-dependency only, never in a binary).
//!
//! - [`fuzz`]: the property-based harnesses' case count and hang watchdog.

pub mod fuzz;
