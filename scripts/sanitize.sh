#!/usr/bin/env bash
# The sanitizer suite of CI: builds everything (the tests and the GPU tests on lavapipe; not the
# benchmarks) with AddressSanitizer and UndefinedBehaviorSanitizer (-DVQM_SANITIZE=ON, every
# report fatal: -fno-sanitize-recover=all) into ./build-asan (or $VQM_ASAN_BUILD_DIR) and runs the
# whole ctest suite there (arguments go to ctest, e.g. -R gpu). Any sanitizer report makes its
# test, and so this script, fail.
#
# LeakSanitizer reads scripts/lsan.supp, which names third-party libraries only (today the
# Khronos validation layer); a leak whose stack holds none of them fails.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${VQM_ASAN_BUILD_DIR:-$root/build-asan}"
bash "$root/scripts/setup.sh"
# -O1 -g1 (line tables are all the reports need): measured in a clean clone on 2 cores, this part
# took 580 s against 885 s with RelWithDebInfo's -O2 -g, the tests alone 256 s in both.
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVQM_SANITIZE=ON \
  -DVQM_BUILD_BENCH=OFF -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" >/dev/null
cmake --build "$build" -j"$(nproc)"

# halt_on_error/abort_on_error: the first report ends the process with a failing status (the
# compile flags already make UBSan fatal); detect_leaks: LSan at exit of every process.
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=0:exitcode=86:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=87${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
export LSAN_OPTIONS="suppressions=$root/scripts/lsan.supp:print_suppressions=0${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
# The Vulkan loader dlcloses the ICD and the layer at vkDestroyInstance, so at exit LSan could not
# name their frames ("<unknown module>") and no suppression could match their leaks. Preloaded,
# they stay mapped. ASan must then not insist on coming first in the library list (the
# executables link it; the preloaded libraries are not instrumented).
libdir="$(dirname "$(readlink -f /usr/lib/x86_64-linux-gnu/libvulkan.so.1)")"
preload=()
for lib in "$libdir/libvulkan_lvp.so" "$libdir/libVkLayer_khronos_validation.so"; do
  [ -e "$lib" ] && preload+=("$lib")
done
export LD_PRELOAD="${preload[*]}${LD_PRELOAD:+ $LD_PRELOAD}"
export ASAN_OPTIONS="$ASAN_OPTIONS:verify_asan_link_order=0"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 900 "$@"
