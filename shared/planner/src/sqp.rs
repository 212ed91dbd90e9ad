//! Sequential quadratic programming (in progress).
