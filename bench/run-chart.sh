#!/usr/bin/env bash
# The README's benchmark chart: the CPU suite (memcpy roofline, native path, GLM, Eigen, PCL)
# and the GPU suite (the Vulkan device's kernel and end-to-end rows) at 1M, 16M and 64M packed
# points, short repetitions with random interleaving, then bench/chart.py into OUT_DIR:
#
#   cpu.json gpu.json   the Google Benchmark outputs (gpu.txt, cpu.txt: their consoles)
#   vqm.json vqm.txt    `vqm bench --size 4194304` (every device, every job; not charted)
#   load.txt            uptime before and after each suite (the machine may be shared)
#   bench.md bench.png  the table and the chart
#
# Usage: bench/run-chart.sh BUILD_DIR OUT_DIR [REPETITIONS (default 3)]
# BUILD_DIR must hold a Release build of vqm_bench_cpu, vqm_bench_gpu and vqm.
set -euo pipefail
if [ $# -lt 2 ]; then sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 2; fi
BUILD=$1
OUT=$(mkdir -p "$2" && cd "$2" && pwd)
REPS=${3:-3}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
common=(--benchmark_repetitions="$REPS" --benchmark_enable_random_interleaving=true
        --benchmark_out_format=json)
: >"$OUT/load.txt"
load() { echo "$1: $(date -u +%H:%M:%S) $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$OUT/load.txt"; }

load "cpu suite start"
"$BUILD/bench/vqm_bench_cpu" "${common[@]}" --benchmark_min_time=0.1 \
    --benchmark_filter='^(memcpy/|copy_nt/|reference/float/|native/avx512/float/|glm_mat3/|glm_mat4/|eigen_affine3f/|pcl_transform/(copy_all|xyz_only)/)(1M|16M|64M)/' \
    --benchmark_out="$OUT/cpu.json" >"$OUT/cpu.txt" 2>&1
load "cpu suite end"
load "gpu suite start"
"$BUILD/bench/vqm_bench_gpu" --vqm_staging=0 "${common[@]}" \
    --benchmark_filter='memcpy/2t|kernel/packed/(affine|quaternion)/direct/ppi8/|kernel/packed/affine/direct/ppi1/|e2e/packed/affine/direct|texel_(in|io)_ppi8/' \
    --benchmark_out="$OUT/gpu.json" >"$OUT/gpu.txt" 2>&1
load "gpu suite end"
load "vqm bench start"
"$BUILD/host/cli/vqm" bench --size 4194304 --repetitions "$REPS" --json "$OUT/vqm.json" \
    >"$OUT/vqm.txt" 2>&1
load "vqm bench end"

/usr/bin/python3 "$ROOT/bench/chart.py" "$OUT/cpu.json" "$OUT/gpu.json" \
    --title "vqm point transform, packed float points (read + written: 24 B per point)" \
    --include '^native/avx512/float/threads:[12]/stores:auto$' --include '^reference/float$' \
    --include '^glm_mat[34]/threads:2$' --include '^eigen_affine3f/threads:2$' \
    --include '^pcl_transform/(copy_all|xyz_only)/threads:1$' \
    --include '^gpu_transform/(kernel|e2e)/packed/affine/direct/ppi8$' \
    --include '^gpu_transform/kernel/packed/affine/texel_in_ppi8$' \
    --markdown "$OUT/bench.md" --png "$OUT/bench.png"
echo "wrote $OUT/bench.md and $OUT/bench.png"
