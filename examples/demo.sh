#!/usr/bin/env bash
# The README's main command (via scripts/setup.sh demo): make the bundled example database dance to the
# bundled example music. Usage: bash examples/demo.sh [path/to/cadence]
# Writes out/dance.bvh (open it in Blender: File > Import > Motion Capture (.bvh)), out/dance.plan.json
# the alignment preview out/report.html (open it in a browser) and the database's annotation index
# out/index.json; prints the summary and the alignment check.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cadence="${1:-$here/../build/cadence}"
[[ -x "$cadence" ]] || cadence="$here/../build/src/cli/cadence"
[[ -x "$cadence" ]] || { echo "demo: cadence binary not found (pass its path)" >&2; exit 1; }
mkdir -p out
# --skeleton: dance on the salsa clip's rig (the other three clips use other joint names and are skipped).
"$cadence" dance "$here/music/dev_hiphop_90.wav" --db "$here/db" --index out/index.json \
  --skeleton "$here/db/cmu_60_01.bvh" \
  -o out/dance.bvh --plan out/dance.plan.json --report out/report.html --seed 1
