#!/usr/bin/env bash
# One-shot GPU check for a machine with a real GPU (written for an NVIDIA H100 whose image may
# lack the Vulkan loader and cannot reach a package archive): configure and build (Release), run
# the GPU tests (ctest -R gpu) and the GPU benchmarks, and leave everything under OUT_DIR:
#
#   env.txt          what was found: tools, loader, ICD files, environment used
#   nvidia-smi.txt   nvidia-smi (when present)
#   vulkaninfo.txt   vulkaninfo --summary (when present)
#   build.log        configure and build
#   ctest.log        ctest -R gpu --output-on-failure
#   bench.json       vqm_bench_gpu --benchmark_out (and bench.txt, its console output)
#   bench_hierarchy.json  vqm_bench_gpu_hierarchy, when that target exists and time is left
#   report.txt       bench/gpu_report.py bench.json: Mpts/s, GB/s, fraction of memcpy
#   status.txt       one line per stage: ok / failed / skipped
#
# Usage: bench/gpu-check.sh OUT_DIR
# Environment (all optional):
#   VQM_GPU_DEBS         folder of .deb files (libvulkan1, vulkan-validationlayers, ...) to
#                        unpack when libvulkan.so.1 is missing; default: .gl/ in the repository
#                        root when it exists. Unpacked into VQM_GPU_PREFIX (default
#                        /tmp/vqm-gl-root), never into /, and put on LD_LIBRARY_PATH.
#   VQM_BUILD_DIR        build folder (default: build-gpu-check in the repository root)
#   VQM_BENCH_MAX_MPOINTS  largest benchmark size in million points: 1, 16 or 64 (default 64)
#   VQM_BENCH_REPETITIONS  benchmark repetitions (default 3; medians are reported)
#   VQM_BENCH_FILTER     --benchmark_filter regex (default: all rows)
#   VQM_CHECK_BUDGET_S   wall-clock budget of the whole script (default 450 s: under 8 minutes);
#                        each stage gets what is left, the benchmarks last
# Exit status: 0 when every stage that ran passed, 1 otherwise (results are written either way).
set -u -o pipefail

if [ $# -ne 1 ]; then
    sed -n '2,30p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
fi
OUT=$(mkdir -p "$1" && cd "$1" && pwd) || { echo "cannot create $1" >&2; exit 2; }
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${VQM_BUILD_DIR:-$ROOT/build-gpu-check}
MAXM=${VQM_BENCH_MAX_MPOINTS:-64}
REPS=${VQM_BENCH_REPETITIONS:-3}
BUDGET=${VQM_CHECK_BUDGET_S:-450}
START=$(date +%s)
JOBS=$(nproc 2>/dev/null || echo 2)
FAILED=0
: >"$OUT/status.txt"

log() { echo "[gpu-check $(($(date +%s) - START))s] $*" | tee -a "$OUT/env.txt" >&2; }
status() { echo "$1: $2" >>"$OUT/status.txt"; [ "$2" = failed ] && FAILED=1; log "$1: $2"; }
left() { echo $((BUDGET - ($(date +%s) - START))); }
have() { command -v "$1" >/dev/null 2>&1; }

: >"$OUT/env.txt"
log "repository $ROOT, build $BUILD, output $OUT, $JOBS jobs, budget ${BUDGET}s"
{ uname -a; uptime; lscpu 2>/dev/null | grep -E 'Model name|^CPU\(s\)'; } >>"$OUT/env.txt" 2>&1

# --- GPU driver -------------------------------------------------------------------------------
if have nvidia-smi; then
    nvidia-smi >"$OUT/nvidia-smi.txt" 2>&1
    nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm,clocks.max.mem \
        --format=csv >>"$OUT/nvidia-smi.txt" 2>&1
    status nvidia-smi ok
else
    status nvidia-smi skipped
fi

# --- Vulkan loader ----------------------------------------------------------------------------
find_loader() { ldconfig -p 2>/dev/null | grep -q 'libvulkan\.so\.1 ' ||
    { [ -n "${LD_LIBRARY_PATH:-}" ] && for d in ${LD_LIBRARY_PATH//:/ }; do
        [ -e "$d/libvulkan.so.1" ] && return 0; done; false; }; }
DEBS=${VQM_GPU_DEBS:-}
[ -z "$DEBS" ] && [ -d "$ROOT/.gl" ] && DEBS=$ROOT/.gl
PREFIX=${VQM_GPU_PREFIX:-/tmp/vqm-gl-root}
if ! find_loader && [ -n "$DEBS" ]; then
    log "libvulkan.so.1 not found: unpacking $DEBS/*.deb into $PREFIX"
    mkdir -p "$PREFIX"
    for f in "$DEBS"/*.deb; do [ -e "$f" ] && dpkg -x "$f" "$PREFIX" >>"$OUT/env.txt" 2>&1; done
    for d in "$PREFIX"/usr/lib/x86_64-linux-gnu "$PREFIX"/usr/lib/aarch64-linux-gnu "$PREFIX"/usr/lib; do
        [ -d "$d" ] && export LD_LIBRARY_PATH="$d${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    done
    # Validation layers from a vulkan-validationlayers .deb (the GPU tests need them).
    for d in "$PREFIX"/usr/share/vulkan/explicit_layer.d; do
        [ -d "$d" ] && export VK_LAYER_PATH="$d${VK_LAYER_PATH:+:$VK_LAYER_PATH}"
    done
fi
LOADER=
if find_loader; then
    LOADER=$(ldconfig -p 2>/dev/null | awk '/libvulkan\.so\.1 /{print $NF; exit}')
    if [ -z "$LOADER" ]; then
        for d in ${LD_LIBRARY_PATH//:/ }; do
            [ -e "$d/libvulkan.so.1" ] && { LOADER=$d/libvulkan.so.1; break; }
        done
    fi
    status vulkan-loader ok
    log "loader: $LOADER"
else
    status vulkan-loader failed
    log "libvulkan.so.1 (the Vulkan loader) is missing. Unpack the libvulkan1 .deb (and" \
        "vulkan-validationlayers for the tests) into a folder and point VQM_GPU_DEBS at the" \
        ".deb files, or put libvulkan.so.1 on LD_LIBRARY_PATH. The NVIDIA ICD is then found" \
        "through VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json" \
        "(or /usr/share/vulkan/icd.d/nvidia_icd.json)."
fi

# --- Vulkan driver (ICD) ----------------------------------------------------------------------
if [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ]; then
    for f in /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json \
        /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json; do
        if [ -e "$f" ]; then
            case "$f" in /usr/local/*) export VK_DRIVER_FILES=$f ;; esac
            log "NVIDIA ICD: $f"
            break
        fi
    done
fi
{
    echo "LD_LIBRARY_PATH=${LD_LIBRARY_PATH:-}"
    echo "VK_DRIVER_FILES=${VK_DRIVER_FILES:-} VK_ICD_FILENAMES=${VK_ICD_FILENAMES:-}"
    echo "VK_LAYER_PATH=${VK_LAYER_PATH:-}"
    ls /usr/share/vulkan/icd.d /etc/vulkan/icd.d /usr/local/nvidia/share/vulkan/icd.d 2>&1
    ls /usr/share/vulkan/explicit_layer.d 2>&1
    for t in cmake c++ g++ clang++ glslangValidator spirv-val vulkaninfo python3 ninja; do
        printf '%s: %s\n' "$t" "$(command -v $t || echo missing)"
    done
} >>"$OUT/env.txt" 2>&1

if have vulkaninfo; then
    timeout 60 vulkaninfo --summary >"$OUT/vulkaninfo.txt" 2>&1 && status vulkaninfo ok ||
        status vulkaninfo failed
else
    status vulkaninfo skipped
fi

# --- Configure and build ----------------------------------------------------------------------
CMAKE_EXTRA=()
# A loader unpacked from a .deb has no unversioned libvulkan.so for find_package(Vulkan).
case "$LOADER" in "$PREFIX"/*) CMAKE_EXTRA+=("-DVulkan_LIBRARY=$LOADER") ;; esac
if [ -d "$PREFIX/usr/include/vulkan" ] && [ ! -d /usr/include/vulkan ]; then
    CMAKE_EXTRA+=("-DVulkan_INCLUDE_DIR=$PREFIX/usr/include")
fi
BUILT=0
if timeout "$(left)" cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DVQM_BUILD_CLI=OFF \
    -DVQM_BUILD_TESTS=ON -DVQM_BUILD_BENCH=ON "${CMAKE_EXTRA[@]}" >"$OUT/build.log" 2>&1; then
    TARGETS=(vqm_bench_gpu)
    for t in test_gpu_context test_gpu_transform test_gpu_hierarchy vqm_bench_gpu_hierarchy; do
        grep -q "^$t:" <(cmake --build "$BUILD" --target help 2>/dev/null | sed 's/^\.\.\. //; s/ .*//; s/$/:/') &&
            TARGETS+=("$t")
    done
    if timeout "$(left)" cmake --build "$BUILD" -j"$JOBS" --target "${TARGETS[@]}" \
        >>"$OUT/build.log" 2>&1; then
        BUILT=1
        status build ok
    else
        status build failed
    fi
else
    status configure failed
fi
tail -n 30 "$OUT/build.log" >&2

# --- Tests ------------------------------------------------------------------------------------
if [ "$BUILT" = 1 ]; then
    T=$(( $(left) * 2 / 5 ))  # leave the benchmarks the larger share
    [ "$T" -lt 30 ] && T=30
    (cd "$BUILD" && timeout "$T" ctest -R gpu --output-on-failure -j2 --timeout "$T") \
        >"$OUT/ctest.log" 2>&1 && status ctest ok || status ctest failed
    tail -n 15 "$OUT/ctest.log" >&2
    grep -q "VK_LAYER_KHRONOS_validation\|validation layer" "$OUT/ctest.log" &&
        log "the GPU tests need VK_LAYER_KHRONOS_validation: add a vulkan-validationlayers .deb to VQM_GPU_DEBS"
else
    status ctest skipped
fi

# --- Benchmarks -------------------------------------------------------------------------------
if [ "$BUILT" = 1 ]; then
    B=$(( $(left) - 10 ))
    if [ "$B" -lt 20 ]; then
        status bench skipped
    else
        timeout "$B" "$BUILD/bench/vqm_bench_gpu" --vqm_max_mpoints="$MAXM" \
            --benchmark_repetitions="$REPS" --benchmark_report_aggregates_only=true \
            ${VQM_BENCH_FILTER:+--benchmark_filter="$VQM_BENCH_FILTER"} \
            --benchmark_out="$OUT/bench.json" --benchmark_out_format=json \
            >"$OUT/bench.txt" 2>&1 && status bench ok || status bench failed
        # The hierarchy team's own binary, when it is built: one repetition, what time is left.
        H=$(( $(left) - 5 ))
        if [ -x "$BUILD/bench/vqm_bench_gpu_hierarchy" ] && [ "$H" -ge 20 ]; then
            timeout "$H" "$BUILD/bench/vqm_bench_gpu_hierarchy" \
                --benchmark_out="$OUT/bench_hierarchy.json" --benchmark_out_format=json \
                >"$OUT/bench_hierarchy.txt" 2>&1 && status bench-hierarchy ok ||
                status bench-hierarchy failed
        fi
        if [ -s "$OUT/bench.json" ] && have python3; then
            python3 "$ROOT/bench/gpu_report.py" "$OUT/bench.json" >"$OUT/report.txt" 2>&1 &&
                cat "$OUT/report.txt" >&2
        fi
    fi
else
    status bench skipped
fi

log "done in $(($(date +%s) - START))s"
cat "$OUT/status.txt" >&2
exit "$FAILED"
