# The shared library exports exactly what the public headers declare with SC_API: every
# SC_API function and variable is in its dynamic symbol table, and nothing else of ours
# (no internal sc_ function) is.
. "$top_srcdir/tests/prelude.sh"
so="$top_builddir/src/lib/.libs/libspincam.so"
[ -f "$so" ] || fail "$so not built"
nm=${SPINCAM_NM:-nm}
# shellcheck disable=SC2086
$nm -D --defined-only "$so" | awk '$2 ~ /^[TDRBVW]$/ { print $3 }' | sed 's/@.*//' | sort -u >"$tmp/exported"
grep -h '^SC_API' "$top_srcdir"/src/lib/spincam/*.h |
    sed -n 's/^SC_API.*[^a-z0-9_]\(sc_[a-z0-9_]*\) *[([].*/\1/p' | sort -u >"$tmp/declared"
[ "$(wc -l <"$tmp/declared")" -ge 200 ] || fail "test set-up: only $(wc -l <"$tmp/declared") declarations read"
# Symbols the toolchain puts in every shared object (and ASan's ODR indicators in the
# sanitizer build) are not ours.
grep -v -E '^(_init|_fini|_edata|_end|__bss_start|__odr_asan.*)$' "$tmp/exported" >"$tmp/ours"
if ! cmp -s "$tmp/ours" "$tmp/declared"; then
    echo "exported but not declared (internal, hidden visibility missing):" >&2
    comm -23 "$tmp/ours" "$tmp/declared" >&2
    echo "declared but not exported (SC_API missing in the definition's unit, or not defined):" >&2
    comm -13 "$tmp/ours" "$tmp/declared" >&2
    fail "libspincam's exported symbols differ from its public declarations"
fi
echo "$(wc -l <"$tmp/declared") symbols exported, all declared: ok"
