#!/usr/bin/env bash
# The main job. Today: builds the workspace and prints the model summary and the statics of the
# sitting pose; the process stack and the experiments replace this as they land.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -p aerobot-model-cli
./target/release/aerobot-model info
./target/release/aerobot-model statics --pose sitting
