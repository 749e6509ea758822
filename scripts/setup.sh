#!/usr/bin/env bash
# Cadence set-up for a fresh Debian 12 machine (run as root, or as a user with sudo). Idempotent.
#
#   scripts/setup.sh demo   install packages, build the `cadence` command only (tests off), and run the
#                           demo on the bundled example data
#   scripts/setup.sh test   install packages, build (warnings as errors), run the whole test suite:
#                           unit + integration tests, the same under ASan+UBSan, and a bounded fuzz run
set -euo pipefail
mode="${1:-demo}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
jobs="$(nproc 2>/dev/null || echo 2)"

packages=(build-essential cmake pkg-config git
          libeigen3-dev libsndfile1-dev libkissfft-dev libcli11-dev catch2 nlohmann-json3-dev libxxhash-dev)
if [[ "$mode" == test ]]; then
  # clang + its runtimes for the libFuzzer target; chromium for the report's browser test; blender for
  # the test that Blender's BVH importer reads the dance; aubio-tools only for the side-by-side
  # comparison with aubio (not a dependency).
  packages+=(clang libclang-rt-14-dev chromium blender aubio-tools python3)
fi

sudo_cmd=()
[[ "$(id -u)" == 0 ]] || sudo_cmd=(sudo)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "== installing: ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

stage() {  # stage TEXT: prints the stage's name and the seconds since the script started
  echo "== $* (${SECONDS} s)"
}

build() {  # build DIR [cmake args...]: configures DIR with the args, builds all of it
  local dir="$1"; shift
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
  cmake --build "$dir" -j "$jobs"
}

case "$mode" in
  demo)
    # Only what the demo runs: the CLI, configured without tests (CADENCE_BUILD_TESTS is set in both
    # modes, so a build/ left by one mode is reconfigured by the other).
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCADENCE_BUILD_TESTS=OFF >/dev/null
    cmake --build build -j "$jobs" --target cadence
    bash examples/demo.sh build/cadence
    ;;
  test)
    stage "release build (warnings are errors)"
    build build -DCADENCE_WERROR=ON -DCADENCE_BUILD_TESTS=ON
    stage "sanitizer build (ASan + UBSan)"
    # The benchmarks and the header check are compiled (warnings as errors) by the release build and
    # run no tests, so the sanitizer build leaves them out. -O1 with line tables only (-g1) is the
    # usual sanitizer setting: reports keep file:line, and it compiles several times faster than -O2 -g.
    build build-asan -DCADENCE_WERROR=ON -DCADENCE_BUILD_TESTS=ON -DCADENCE_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCADENCE_BUILD_BENCH=OFF -DCADENCE_HEADER_CHECK=OFF
    stage "tests under ASan + UBSan"
    (cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
       ctest --output-on-failure -j "$jobs" -LE slow)
    stage "fuzzing read_bvh and the audio path with libFuzzer (bounded)"
    CXX=clang++ CC=clang cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCADENCE_FUZZ=ON \
      -DCADENCE_BUILD_TESTS=OFF >/dev/null
    cmake --build build-fuzz -j "$jobs" --target fuzz_bvh fuzz_audio
    bash fuzz/run.sh build-fuzz/fuzz/fuzz_bvh "${CADENCE_FUZZ_SECONDS:-60}"
    bash fuzz/run.sh build-fuzz/fuzz/fuzz_audio "${CADENCE_FUZZ_AUDIO_SECONDS:-45}"
    stage "tests (release build)"
    (cd build && ctest --output-on-failure -j "$jobs")
    stage "done"
    ;;
  *)
    echo "usage: scripts/setup.sh demo|test" >&2
    exit 2
    ;;
esac
