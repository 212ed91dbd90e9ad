//! Optimal vertical COM profile (in progress).
