#!/usr/bin/env bash
# Side-by-side comparison of Cadence's beat tracker with aubio's (Debian aubio-tools; a comparison only,
# not a dependency) on a corpus of NAME.wav + NAME.beats (+ NAME.tempo), scored the same way: beat
# F-measure (+-70 ms, beats in the first 5 s ignored), tempo within 4 %. Also times both on the corpus.
#
#   scripts/compare_aubio.sh [BUILD_DIR] [CORPUS_DIR]
#     BUILD_DIR   a build with the score_beats target (default: build)
#     CORPUS_DIR  default: ../shared/data/audio beside the repository
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
corpus="${2:-$root/../shared/data/audio}"
scorer="$build/bench/score_beats"
[[ -x "$scorer" ]] || { echo "error: $scorer not found: cmake --build $build --target score_beats" >&2; exit 1; }
[[ -d "$corpus" ]] || { echo "error: corpus directory $corpus not found" >&2; exit 1; }
command -v aubiotrack >/dev/null || { echo "error: aubiotrack not found: apt-get install aubio-tools" >&2; exit 1; }

out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
start=$(date +%s.%N)
for wav in "$corpus"/*.wav; do
  aubiotrack -i "$wav" > "$out/$(basename "${wav%.wav}").txt" 2>/dev/null
done
aubio_s=$(echo "$(date +%s.%N) - $start" | bc)
echo "== Cadence vs aubio (aubiotrack $(aubiotrack --help 2>&1 | head -0; dpkg-query -W -f='${Version}' aubio-tools 2>/dev/null || true)) on $corpus"
start=$(date +%s.%N)
"$scorer" "$corpus" --other "$out" --other-name aubio
total_s=$(echo "$(date +%s.%N) - $start" | bc)
printf "wall time over the corpus: aubiotrack %.2f s; cadence (analysis + scoring) %.2f s\n" "$aubio_s" "$total_s"
