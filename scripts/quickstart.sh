#!/usr/bin/env bash
# The README's first command: set-up, build, then the main job. It transforms the shipped point
# set (data/bunny.pcd, the Stanford bunny from PCL's tests) by a chain of two VQM transforms with
# `vqm apply` on the Vulkan device (lavapipe where it is the only one), checks every point against
# the CPU reference (--verify) and that the inverse chain brings every point back, and says what
# it did: the device, the throughput and the largest difference from the CPU reference.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${VQM_BUILD_DIR:-$root/build}"
bash "$root/scripts/build.sh"
vqm="$build/host/cli/vqm"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# The points of the ascii PCD file: every line after "DATA ascii".
sed -n '/^DATA ascii/,$p' "$root/data/bunny.pcd" | tail -n +2 >"$work/bunny.xyz"
chain=(--scale 2,1,0.5 --rotate 0,0,1,30 --translate 10,0,0 --then --rotate 1,0,0,90)

echo "== vqm apply: $(wc -l <"$work/bunny.xyz") points of data/bunny.pcd"
echo "   transform: ${chain[*]}"
# On the GPU in double precision: float offsets from a per-batch local origin on the device, the
# origin added back in double (vqm apply --help).
"$vqm" apply "${chain[@]}" --device gpu --precision double --verify --summary \
  <"$work/bunny.xyz" >"$work/out.xyz" 2>"$work/summary" || { cat "$work/summary" >&2; exit 1; }
python3 - "$work/summary" <<'PY'
import re, sys
line = open(sys.argv[1]).read().strip()
print("   " + line)
m = re.search(r"precision, (.*?), [0-9.e+-]+ s \(", line)
t = re.search(r"transform ([0-9.e+-]+) million points/s, overall ([0-9.e+-]+) million", line)
d = re.search(r"reference ([0-9.e+-]+) absolute, ([0-9.e+-]+) relative", line)
print(f"   device: {m.group(1) if m else '?'}")
if t: print(f"   throughput: {t.group(1)} million points/s in the transform, {t.group(2)} overall")
if d: print(f"   largest difference from the CPU reference: {d.group(1)} absolute, {d.group(2)} relative")
PY
echo "   first points in, then out:"
paste -d'|' <(head -n 3 "$work/bunny.xyz") <(head -n 3 "$work/out.xyz") | sed 's/^/     /; s/|/   ->   /'
"$vqm" apply "${chain[@]}" --invert --device cpu --precision double <"$work/out.xyz" >"$work/back.xyz"
python3 - "$work/bunny.xyz" "$work/back.xyz" <<'PY'
import sys
a = [list(map(float, l.split())) for l in open(sys.argv[1]) if l.strip()]
b = [list(map(float, l.split())) for l in open(sys.argv[2]) if l.strip()]
assert len(a) == len(b), (len(a), len(b))
err = max(abs(x - y) for p, q in zip(a, b) for x, y in zip(p, q))
print(f"   inverse chain round trip: {len(a)} points, largest error {err:.3g}")
# The forward pass is float arithmetic on offsets of about 0.1 from the batch's origin
# (16 * 2^-23 * ||M||_F * 0.15 is about 7e-7 at worst); the inverse is double.
sys.exit(0 if err < 1e-6 else 1)
PY

# Throughput needs more than 397 points: 4 million generated points (a fixed-seed cloud in a
# 100 m cube) as a packed float32 file, streamed through `vqm transform` on the Vulkan device,
# every point checked against the CPU reference in double.
python3 - "$work/cloud.f32" <<'PY'
import array, random, sys
random.seed(7)
a = array.array("f", (random.uniform(-50.0, 50.0) for _ in range(3 * 4_000_000)))
with open(sys.argv[1], "wb") as f:
    a.tofile(f)
PY
echo "== vqm transform: 4,000,000 generated points (.f32, $(($(stat -c %s "$work/cloud.f32") / 1000000)) MB)"
"$vqm" transform "$work/cloud.f32" "$work/cloud_out.f32" "${chain[@]}" --device gpu --verify 2>&1 \
  | sed "s/^/   /"
