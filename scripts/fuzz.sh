#!/usr/bin/env bash
# Bounded fuzzing, as CI runs it: builds the libFuzzer harnesses of tests/fuzz with clang
# (-DVQM_BUILD_FUZZERS=ON: ASan + UBSan + libFuzzer) into ./build-fuzz (or $VQM_FUZZ_BUILD_DIR)
# and runs each for SECONDS (default 25), two at a time, from its seed corpus in
# tests/fuzz/corpus/<harness>/. New inputs go to build-fuzz/corpus/<harness>/, never into the
# source tree. Any crash, sanitizer report, timeout (> 10 s for one input), memory blow-up
# (> 2048 MB) or broken invariant fails the script and prints the crashing input's path: add it
# to tests/fuzz/corpus/<harness>/ as crash-<what> and it becomes a regression test of the normal
# suite (ctest fuzz_replay_<harness>).
#
#   bash scripts/fuzz.sh [SECONDS] [HARNESS...]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${VQM_FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds="${1:-25}"
shift || true
bash "$root/scripts/setup.sh"
CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DVQM_BUILD_FUZZERS=ON -DVQM_BUILD_GPU=OFF -DVQM_BUILD_BENCH=OFF -DVQM_BUILD_TESTS=ON >/dev/null
cmake --build "$build" -j"$(nproc)" --target vqm_fuzzers

# The harnesses and the longest input each gets (bytes): enough for a header and a few records.
declare -A maxlen=(
  [fuzz_ply]=4096 [fuzz_xyz]=4096 [fuzz_raw]=1024 [fuzz_hierarchy]=2048
  [fuzz_transform_options]=512 [fuzz_las]=4096 [fuzz_pcd]=4096 [fuzz_gltf]=16384
)
if (($#)); then
  harnesses=("$@")
else
  harnesses=()
  for h in $(printf '%s\n' "${!maxlen[@]}" | sort); do
    [ -x "$build/tests/fuzz/$h" ] && harnesses+=("$h")
  done
fi

export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
logs="$build/logs"
mkdir -p "$logs" "$build/artifacts"

run() {  # one harness, for $seconds; its log in $logs/<harness>.log
  local h="$1" corpus="$build/corpus/$1"
  mkdir -p "$corpus"
  "$build/tests/fuzz/$h" -max_total_time="$seconds" -max_len="${maxlen[$h]:-4096}" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$build/artifacts/$h-" \
    "$corpus" "$root/tests/fuzz/corpus/$h" >"$logs/$h.log" 2>&1
}

failed=0
report() {  # status of one finished harness
  local h="$1" rc="$2" runs
  runs="$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$logs/$h.log" | grep -Eo '[0-9]+$' || true)"
  if [ "$rc" -eq 0 ]; then
    printf 'vqm fuzz: %-24s ok, %s executions in %s s\n' "$h" "${runs:-?}" "$seconds"
  else
    failed=1
    printf 'vqm fuzz: %-24s FAILED (exit %s); log %s\n' "$h" "$rc" "$logs/$h.log" >&2
    grep -E 'ERROR|SUMMARY|invariant broken|runtime error' "$logs/$h.log" | head -5 >&2 || true
    grep -Eo "(Test unit written to|artifact_prefix.*; Test unit written to) [^ ]+" "$logs/$h.log" |
      sed 's/^/vqm fuzz:   crashing input: /' >&2 || true
  fi
}

# Two at a time (CI has 2 cores); each harness is one process.
jobs=$(( $(nproc) < 2 ? 1 : 2 ))
i=0
while ((i < ${#harnesses[@]})); do
  pids=() names=()
  for ((k = 0; k < jobs && i < ${#harnesses[@]}; ++k, ++i)); do
    run "${harnesses[$i]}" &
    pids+=($!) names+=("${harnesses[$i]}")
  done
  for k in "${!pids[@]}"; do
    rc=0
    wait "${pids[$k]}" || rc=$?
    report "${names[$k]}" "$rc"
  done
done
exit "$failed"
