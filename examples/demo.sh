#!/usr/bin/env bash
# The README's main command (via scripts/setup.sh demo): make the bundled example database dance to the
# bundled example music. Usage: bash examples/demo.sh [path/to/cadence]
# Writes out/dance.bvh (open it in Blender: File > Import > Motion Capture (.bvh)), out/dance.plan.json
# the alignment preview out/report.html (open it in a browser), the database's annotation index
# out/index.json, the music's beat markers out/beats.txt (Audacity label track) and out/beats.csv, and,
# when Blender is on PATH, the ready scene out/dance.blend; prints the summary and the alignment check.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cadence="${1:-$here/../build/cadence}"
[[ -x "$cadence" ]] || cadence="$here/../build/src/cli/cadence"
[[ -x "$cadence" ]] || { echo "demo: cadence binary not found (pass its path)" >&2; exit 1; }
mkdir -p out
# The database mixes four rigs (examples/README.md); every clip is retargeted onto the output skeleton,
# here that of cmu_60_01 (the 31-joint ASF conversion, 60 fps). The planner's default variety term
# charges for re-played material, so the dance draws on several clips of the CMU and salsa rigs instead
# of looping the two easiest ones (docs/dance-synthesis.md, "Variety").
music="$here/music/dev_hiphop_90.wav"
blend=()
if command -v blender >/dev/null; then
  blend=(--blend out/dance.blend)
else
  echo "demo: no blender on PATH, so no out/dance.blend (apt-get install blender, or cadence scene later)"
fi
"$cadence" dance "$music" --db "$here/db" --index out/index.json \
  --skeleton "$here/db/cmu_60_01.bvh" \
  -o out/dance.bvh --plan out/dance.plan.json --report out/report.html --seed 1 "${blend[@]}"
"$cadence" analyze "$music" --markers out/beats.txt --markers out/beats.csv --fps 60
