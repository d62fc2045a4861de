#!/usr/bin/env bash
# Lists the longest functions in vqm's own C++ sources (vqm/, host/, bench/; the tests and the
# code generated into the build tree are not counted) and fails when one is longer than the
# limit of docs/STYLE.md ("Functions"): 120 lines, the aim being 60.
#
#   scripts/function-lengths.sh [--max N] [--top K] [PATH...]
#
# Prints the K longest (15 by default) as "LINES FILE:LINE NAME", longest first, then every
# function over N lines (120 by default). Exit status: 0 when none is over N, 1 when one is,
# 2 on bad usage or without universal-ctags (Debian package universal-ctags, in scripts/setup.sh).
# PATHs (files or folders) replace the default folders; they are read relative to the current
# directory, the defaults relative to the repository root.
set -euo pipefail

max=120
top=15
paths=()
usage() { echo "usage: $0 [--max N] [--top K] [PATH...]" >&2; exit 2; }
while (($#)); do
  case "$1" in
    --max | --top)
      [[ $# -ge 2 && "$2" =~ ^[0-9]+$ ]] || usage
      if [[ "$1" == --max ]]; then max="$2"; else top="$2"; fi
      shift 2
      ;;
    -h | --help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    -*) usage ;;
    *) paths+=("$1"); shift ;;
  esac
done
if ((${#paths[@]} == 0)); then
  cd "$(dirname "${BASH_SOURCE[0]}")/.."
  paths=(vqm host bench)
fi

# Exuberant ctags has neither the end: field nor --_xformat; only universal-ctags gives lengths.
if ! command -v ctags >/dev/null || ! ctags --version 2>/dev/null | grep -q '^Universal Ctags'; then
  echo "function-lengths: universal-ctags is needed (bash scripts/setup.sh installs it)" >&2
  exit 2
fi

# Kind f is a function definition (free, member, in a class body); a prototype is kind p. A
# lambda (tagged __anon...) is counted as part of the function that holds it. A tag without an
# end line is not counted.
lengths=$(ctags -R --languages=C++ --kinds-C++=f --fields=+ne -x \
  --_xformat='%{end} %{line} %{input} %{name}' "${paths[@]}" |
  awk '$1 ~ /^[0-9]+$/ && $2 ~ /^[0-9]+$/ && $4 !~ /^__anon/ { print $1 - $2 + 1, $3 ":" $2, $4 }' |
  sort -k1,1nr -k2,2)

if [[ -z "$lengths" ]]; then
  echo "function-lengths: no C++ function found in ${paths[*]}" >&2
  exit 2
fi
count=$(wc -l <<<"$lengths")
echo "The $((top < count ? top : count)) longest of $count functions (lines, where, name):"
head -n "$top" <<<"$lengths" | awk '{ printf "  %5d  %s  %s\n", $1, $2, $3 }'
over=$(awk -v max="$max" '$1 > max' <<<"$lengths")
if [[ -n "$over" ]]; then
  echo "function-lengths: $(wc -l <<<"$over") over $max lines (docs/STYLE.md, \"Functions\"):" >&2
  awk '{ printf "  %5d  %s  %s\n", $1, $2, $3 }' <<<"$over" >&2
  exit 1
fi
echo "function-lengths: none over $max lines"
