#!/usr/bin/env bash
# Load time of a big alignment report in headless Chromium (not a test): bench_report writes the page of
# a synthetic 5-minute 120 fps dance; Chromium opens it N times; the page records the time from
# navigation start to its first complete drawing (performance.now(), in <body data-ready-ms>).
# Prints each run and the median.
#
#   bench/report_load.sh BUILD_DIR [RUNS] [MINUTES]
set -euo pipefail
build="${1:?usage: bench/report_load.sh BUILD_DIR [RUNS] [MINUTES]}"
runs="${2:-7}"
minutes="${3:-5}"
chromium="$(command -v chromium || command -v chromium-browser || true)"
[[ -n "$chromium" ]] || { echo "chromium is not installed" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$build/bench/bench_report" --repeats 1 --minutes "$minutes" --write "$work/big.html"
times=()
for ((i = 0; i < runs; i++)); do
  ms="$("$chromium" --headless --no-sandbox --disable-gpu --disable-background-networking \
        --disable-component-update --disable-sync --no-first-run --user-data-dir="$work/profile" \
        --dump-dom "file://$work/big.html" 2>/dev/null | grep -o 'data-ready-ms="[0-9]*"' | grep -o '[0-9]*')"
  echo "run $((i + 1)): ready after ${ms} ms"
  times+=("$ms")
done
median="$(printf '%s\n' "${times[@]}" | sort -n | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}')"
echo "median: ${median} ms from navigation start to a drawn page (${minutes}-minute dance, $(du -k "$work/big.html" | cut -f1) KB)"
