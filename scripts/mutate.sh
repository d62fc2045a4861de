#!/usr/bin/env bash
# Mutation check, run by hand before a release (not in CI): applies each single-line mutation of
# scripts/mutations.txt to a scratch copy of the working tree, builds incrementally, runs the
# mutation's tests and prints a markdown table of what failed. A mutation that no test catches
# (SURVIVED), a pattern that is not found exactly once (the code moved: update the table), a
# mutation that does not compile and a test regex that selects nothing are all failures: the
# script then exits 1. A mutation that needs a CPU feature this machine lacks is NOT RUN and
# makes the script exit 3 (the table says so) unless --allow-not-run is given.
#
# Usage: scripts/mutate.sh [--full] [--only REGEX] [--list FILE] [--allow-not-run] [-j N]
#   --full         run the whole suite for every mutation (default: the mutation's tests)
#   --only REGEX   only the mutations whose name matches REGEX (grep -E)
#   --list FILE    another mutation list (default scripts/mutations.txt)
#   -j N           build and ctest parallelism (default 2)
# Scratch: $VQM_MUTATE_DIR (default <repo>/build-mutate): a copy of the tracked and untracked,
# not ignored files in src/ and its build in src/build (RelWithDebInfo, ccache when installed,
# with CCACHE_BASEDIR at the repo's parent so objects are shared with other checkouts). The
# working tree itself is never modified.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
list="$root/scripts/mutations.txt"
full=0
only=""
allow_not_run=0
jobs=2
while [[ $# -gt 0 ]]; do
    case "$1" in
        --full) full=1 ;;
        --only) only="$2"; shift ;;
        --list) list="$2"; shift ;;
        --allow-not-run) allow_not_run=1 ;;
        -j) jobs="$2"; shift ;;
        -h|--help) sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "mutate.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
    shift
done

scratch="${VQM_MUTATE_DIR:-$root/build-mutate}"
src="$scratch/src"
build="$src/build"
log="$scratch/log"
mkdir -p "$src" "$log"

# ---- the mutation list: records of "key: value" lines, a blank line between records --------
names=() files=() froms=() tos=() tests=() needs=()
parse_list() {
    local line key value n="" f="" a="" b="" t="" d="" lineno=0
    flush() {
        if [[ -n "$n$f$a$b$t" ]]; then
            if [[ -z "$n" || -z "$f" || -z "$a" || -z "$t" ]]; then
                echo "mutate.sh: $list: the record ending at line $lineno lacks name, file, from" \
                     "or tests" >&2
                exit 1
            fi
            names+=("$n") files+=("$f") froms+=("$a") tos+=("$b") tests+=("$t") needs+=("$d")
        fi
        n="" f="" a="" b="" t="" d=""
    }
    while IFS= read -r line || [[ -n "$line" ]]; do
        lineno=$((lineno + 1))
        [[ "$line" =~ ^[[:space:]]*# ]] && continue
        if [[ -z "${line//[[:space:]]/}" ]]; then flush; continue; fi
        key="${line%%:*}"
        value="${line#*:}"
        value="${value# }"
        case "$key" in
            name) n="$value" ;;
            file) f="$value" ;;
            from) a="$value" ;;
            to) b="$value" ;;
            tests) t="$value" ;;
            needs) d="$value" ;;
            *) echo "mutate.sh: $list:$lineno: unknown key '$key'" >&2; exit 1 ;;
        esac
    done < "$list"
    flush
}
parse_list

# ---- the scratch copy: only files whose contents differ are rewritten (keeps the build warm) --
echo "mutate.sh: copying the working tree to $src" >&2
(cd "$root" && git ls-files -co --exclude-standard -z) | while IFS= read -r -d '' f; do
    [[ -f "$root/$f" ]] || continue
    if ! cmp -s "$root/$f" "$src/$f" 2>/dev/null; then
        mkdir -p "$src/$(dirname "$f")"
        cp "$root/$f" "$src/$f"
    fi
done

# Exactly-once substring replacement (python3: no quoting trouble with C++ or GLSL).
patch_file() {  # file from to -> exit 0 replaced, 3 not exactly once
    python3 - "$@" <<'EOF'
import sys
path, old, new = sys.argv[1:4]
text = open(path).read()
n = text.count(old)
if n != 1:
    print(f"{n} matches", end="")
    sys.exit(3)
open(path, "w").write(text.replace(old, new))
EOF
}
count_matches() {
    python3 -c 'import sys; print(open(sys.argv[1]).read().count(sys.argv[2]))' "$1" "$2"
}

# Every pattern must be found exactly once before anything is built.
bad=0
for i in "${!names[@]}"; do
    if [[ -n "$only" ]] && ! grep -qE -- "$only" <<< "${names[$i]}"; then continue; fi
    f="$src/${files[$i]}"
    if [[ ! -f "$f" ]]; then
        echo "mutate.sh: '${names[$i]}': ${files[$i]} does not exist (the code moved?)" >&2
        bad=1
        continue
    fi
    c="$(count_matches "$f" "${froms[$i]}")"
    if [[ "$c" != 1 ]]; then
        echo "mutate.sh: '${names[$i]}': the pattern is found $c times in ${files[$i]}" \
             "(must be exactly once; the code moved?): ${froms[$i]}" >&2
        bad=1
    fi
done
[[ $bad -eq 0 ]] || exit 1

export CMAKE_CXX_COMPILER_LAUNCHER="${CMAKE_CXX_COMPILER_LAUNCHER:-$(command -v ccache || true)}"
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(dirname "$root")}" CCACHE_NOHASHDIR=1
echo "mutate.sh: building the unmutated tree (log: $log/build.log)" >&2
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo > "$log/configure.log" 2>&1 ||
    { echo "mutate.sh: configure failed, see $log/configure.log" >&2; exit 1; }
nice cmake --build "$build" -j"$jobs" > "$log/build.log" 2>&1 ||
    { echo "mutate.sh: the unmutated tree does not build, see $log/build.log" >&2; exit 1; }

# The build targets behind the tests that REGEX selects: their executables, by name (the CLI's
# binary `vqm` is target vqm_cli).
targets_for() {
    ctest --test-dir "$build" -N -R "$1" --show-only=json-v1 2>/dev/null | python3 -c '
import json, os, sys
build = sys.argv[1]
names = set()
for t in json.load(sys.stdin).get("tests", []):
    for a in t.get("command", []):
        if a.startswith(build) and os.path.isfile(a) and os.access(a, os.X_OK):
            b = os.path.basename(a)
            names.add("vqm_cli" if b == "vqm" else b)
print(" ".join(sorted(names)))' "$build"
}

has_feature() {  # a /proc/cpuinfo flag
    grep -qw -- "$1" /proc/cpuinfo 2>/dev/null
}

rows=() survivors=0 errors=0 not_run=0
start=$(date +%s)
for i in "${!names[@]}"; do
    name="${names[$i]}" file="${files[$i]}" regex="${tests[$i]}"
    if [[ -n "$only" ]] && ! grep -qE -- "$only" <<< "$name"; then continue; fi
    [[ $full -eq 1 ]] && regex="."
    if [[ -n "${needs[$i]}" ]] && ! has_feature "${needs[$i]}"; then
        rows+=("| $name | \`$file\` | - | - | NOT RUN (this CPU lacks ${needs[$i]}) |")
        not_run=$((not_run + 1))
        continue
    fi
    echo "mutate.sh: [$((i + 1))/${#names[@]}] $name" >&2
    cp "$src/$file" "$scratch/original"
    restore() { cp "$scratch/original" "$src/$file"; }  # a new mtime: the next build redoes it
    if ! why="$(patch_file "$src/$file" "${froms[$i]}" "${tos[$i]}")"; then
        rows+=("| $name | \`$file\` | - | - | ERROR: pattern $why |")
        errors=$((errors + 1))
        continue
    fi
    slug="$(tr -c 'A-Za-z0-9' '_' <<< "$name")"
    if [[ $full -eq 1 ]]; then targets=(all); else read -ra targets <<< "$(targets_for "$regex")"; fi
    if [[ ${#targets[@]} -eq 0 ]]; then
        restore
        rows+=("| $name | \`$file\` | 0 | - | ERROR: tests '$regex' select no test |")
        errors=$((errors + 1))
        continue
    fi
    if ! nice cmake --build "$build" -j"$jobs" --target "${targets[@]}" > "$log/$slug.build.log" 2>&1
    then
        restore
        rows+=("| $name | \`$file\` | - | - | ERROR: does not compile ($log/$slug.build.log) |")
        errors=$((errors + 1))
        continue
    fi
    set +e
    ctest --test-dir "$build" -R "$regex" -j"$jobs" --timeout 300 > "$log/$slug.ctest.log" 2>&1
    set -e
    restore
    total="$(sed -nE 's/.* tests? failed out of ([0-9]+).*/\1/p' "$log/$slug.ctest.log" | tail -1)"
    [[ -n "$total" ]] || total="$(grep -c 'Test *#' "$log/$slug.ctest.log" || true)"
    failed="$(sed -n '/The following tests FAILED/,$p' "$log/$slug.ctest.log" \
        | sed -nE 's/^[[:space:]]*[0-9]+ - (.*) \([A-Za-z ]+\)[^()]*$/\1/p' \
        | sed -E 's/^([^.<]+)\.([^<]+)<[^/]*\/([A-Za-z0-9_]+)\..*/\1\/\3.\2/; s/ .*//')"
    nfailed="$(grep -c . <<< "$failed" || true)"
    [[ -n "$failed" ]] || nfailed=0
    some="$(head -3 <<< "$failed" | sed 's/^/`/; s/$/`/' | paste -sd, - | sed 's/,/, /g')"
    [[ $nfailed -gt 3 ]] && some="$some, ..."
    if [[ "$total" == 0 ]]; then
        rows+=("| $name | \`$file\` | 0 | - | ERROR: tests '$regex' select no test |")
        errors=$((errors + 1))
    elif [[ $nfailed -gt 0 ]]; then
        rows+=("| $name | \`$file\` | $total | $nfailed: $some | caught |")
    else
        rows+=("| $name | \`$file\` | $total | 0 | **SURVIVED** |")
        survivors=$((survivors + 1))
    fi
done
# Leave the build matching the unmutated tree.
nice cmake --build "$build" -j"$jobs" > "$log/build.log" 2>&1 || true

echo "| mutation | file | tests run | tests failed | result |"
echo "|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
echo
echo "${#rows[@]} mutations, $survivors survived, $errors errors, $not_run not run;" \
     "$(( $(date +%s) - start )) s; $( [[ $full -eq 1 ]] && echo 'whole suite' || echo 'targeted tests')"
if [[ $survivors -gt 0 || $errors -gt 0 ]]; then exit 1; fi
if [[ $not_run -gt 0 && $allow_not_run -eq 0 ]]; then exit 3; fi
exit 0
