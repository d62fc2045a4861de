#!/usr/bin/env bash
# The README's first command: set-up, build, then the main job. It transforms the shipped point
# set (data/bunny.pcd, the Stanford bunny from PCL's tests) by a chain of two VQM transforms with
# `vqm apply`, checks the inverse chain brings every point back, and says what it did.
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
"$vqm" apply "${chain[@]}" --precision double --summary <"$work/bunny.xyz" >"$work/out.xyz"
echo "   first points in, then out:"
paste -d'|' <(head -n 3 "$work/bunny.xyz") <(head -n 3 "$work/out.xyz") | sed 's/^/     /; s/|/   ->   /'
"$vqm" apply "${chain[@]}" --invert --precision double <"$work/out.xyz" >"$work/back.xyz"
python3 - "$work/bunny.xyz" "$work/back.xyz" <<'PY'
import sys
a = [list(map(float, l.split())) for l in open(sys.argv[1]) if l.strip()]
b = [list(map(float, l.split())) for l in open(sys.argv[2]) if l.strip()]
assert len(a) == len(b), (len(a), len(b))
err = max(abs(x - y) for p, q in zip(a, b) for x, y in zip(p, q))
print(f"   inverse chain round trip: {len(a)} points, largest error {err:.3g}")
sys.exit(0 if err < 1e-9 else 1)
PY
