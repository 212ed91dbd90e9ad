//! Test helpers shared by integration tests and benches.

pub mod random_nlp;
