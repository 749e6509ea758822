#!/usr/bin/env bash
# Bounded libFuzzer run of the BVH reader (fuzz_bvh) or the audio path (fuzz_audio); fails (exit 1) on
# any crash, sanitizer report, timeout, out-of-memory or other finding, and keeps the offending inputs in
# fuzz-findings/.
#
#   bash fuzz/run.sh BINARY [SECONDS]     e.g. bash fuzz/run.sh build-fuzz/fuzz/fuzz_bvh 60
#
# Seed corpus: fuzz_bvh - the fixtures in tests/data and the first frames of each clip in examples/db;
# fuzz_audio - fuzz/corpus_audio (tiny WAV 8/16/24-bit/float, FLAC, Ogg Vorbis, AIFF files) and the
# regression inputs in fuzz/regressions_audio (inputs that once crashed, if any).
set -euo pipefail
if (($# < 1)); then
  echo "usage: bash fuzz/run.sh BINARY [SECONDS]" >&2
  exit 2
fi
binary="$1"
seconds="${2:-60}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[[ -x "$binary" ]] || { echo "fuzz/run.sh: $binary is not an executable" >&2; exit 2; }

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
corpus="$work/corpus"
artifacts="$work/artifacts"
mkdir -p "$corpus" "$artifacts"
max_len=16384
dict=(-dict="$root/fuzz/bvh.dict")
if [[ "$(basename "$binary")" == fuzz_audio ]]; then
  cp "$root"/fuzz/corpus_audio/* "$corpus"/
  [[ -d "$root/fuzz/regressions_audio" ]] && cp "$root"/fuzz/regressions_audio/* "$corpus"/ 2>/dev/null || true
  max_len=32768
  dict=()
  export LSAN_OPTIONS="suppressions=$root/fuzz/lsan_audio.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
else
cp "$root"/tests/data/*.bvh "$corpus"/
# Whole clips are megabytes; their hierarchy and three frames make a small seed of the same shape.
for clip in "$root"/examples/db/*.bvh; do
  [[ -e "$clip" ]] || continue
  awk 'BEGIN { frames = -1 }
       frames >= 0 { if (frames < 3) print; frames++; next }
       /^Frames:/ { print "Frames: 3"; next }
       /^Frame Time:/ { print; frames = 0; next }
       { print }' "$clip" >"$corpus/seed_$(basename "$clip")"
done
fi

echo "== fuzzing $binary for ${seconds}s from $(ls "$corpus" | wc -l) seeds"
status=0
"$binary" "$corpus" ${dict[@]+"${dict[@]}"} -max_total_time="$seconds" -max_len="$max_len" -timeout=10 \
  -rss_limit_mb=2048 -artifact_prefix="$artifacts/" -print_final_stats=1 >"$work/log" 2>&1 || status=$?
tail -n 20 "$work/log"
findings=$(find "$artifacts" -type f | wc -l)
if ((status != 0 || findings > 0)); then
  mkdir -p "$root/fuzz-findings"
  cp "$artifacts"/* "$root/fuzz-findings/" 2>/dev/null || true
  cp "$work/log" "$root/fuzz-findings/fuzz.log"
  echo "fuzz/run.sh: FAILED (exit $status, $findings finding(s)); inputs and log in fuzz-findings/" >&2
  exit 1
fi
echo "fuzz/run.sh: no findings in ${seconds}s"
