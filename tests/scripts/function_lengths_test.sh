#!/usr/bin/env bash
# Checks scripts/function-lengths.sh on a fixture written here with known lengths: a function of
# 121 lines (over the limit), a member function of exactly 120 (not over), a 3-line function, a
# function holding a lambda (one function, not two) and a prototype (not a function).
set -euo pipefail
script="$1/scripts/function-lengths.sh"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

body() { for ((i = 0; i < $1; i++)); do echo "    x += $i;"; done; }
{
  echo "int declared(int);"
  echo "int shortOne() {"
  echo "    return 1;"
  echo "}"
} >"$dir/short.cpp"
{
  echo "// 121 lines from its first line to its closing brace, starting at line 3"
  echo ""
  echo "int longOne(int x) {"
  body 118
  echo "    return x;"
  echo "}"
} >"$dir/long.cpp"
{
  echo "namespace fixture {"
  echo "struct Exact {"
  echo "    int exactly(int x) const {"
  body 117
  echo "        return x;"
  echo "    }"
  echo "};"
  echo "int withLambda(int x) {"
  echo "    auto f = [](int y) {"
  echo "        return y + 1;"
  echo "    };"
  echo "    return f(x);"
  echo "}"
  echo "}  // namespace fixture"
} >"$dir/exact.hpp"

rc=0
out=$(bash "$script" --max 120 "$dir" 2>"$dir/err") || rc=$?
((rc == 1)) || fail "--max 120: exit $rc, expected 1"
grep -q "of 4 functions" <<<"$out" || fail "expected 4 functions in: $out"
first=$(sed -n 2p <<<"$out" | awk '{ print $1, $3 }')
[[ "$first" == "121 longOne" ]] || fail "longest is '$first', expected '121 longOne'"
grep -Eq "^ +121  $dir/long.cpp:3  longOne$" <<<"$out" || fail "no '121 long.cpp:3 longOne' in: $out"
grep -Eq "^ +120  $dir/exact.hpp:3  exactly$" <<<"$out" || fail "no '120 exact.hpp:3 exactly' in: $out"
grep -Eq "^ +6  $dir/exact.hpp:[0-9]+  withLambda$" <<<"$out" || fail "no '6 withLambda' in: $out"
grep -q "longOne" "$dir/err" || fail "longOne not reported over 120: $(cat "$dir/err")"
! grep -q "exactly" "$dir/err" || fail "exactly (120 lines) reported over 120"

rc=0
bash "$script" --max 121 "$dir" >/dev/null 2>&1 || rc=$?
((rc == 0)) || fail "--max 121: exit $rc, expected 0"

out=$(bash "$script" --max 200 --top 1 "$dir")
(($(grep -c "^ " <<<"$out") == 1)) || fail "--top 1 listed more than one: $out"

rc=0
bash "$script" --max "" "$dir" >/dev/null 2>&1 || rc=$?
((rc == 2)) || fail "--max without a number: exit $rc, expected 2"
echo "function-lengths.sh: all checks passed"
