//! Latency benchmarks of the Aerobot stack (see `launch/bench.sh`).
