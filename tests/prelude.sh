# Shared prelude of the shell tests: strict mode, C locale, a private temporary
# directory removed on exit, and helpers that assert on exit status and messages.
set -eu
LC_ALL=C
export LC_ALL
unset SPINCAM_CONFIG 2>/dev/null || true
: "${SPINCAM:?SPINCAM must point at the spincam binary (run through make check)}"
: "${top_srcdir:?}"
fixtures="$top_srcdir/fixtures"
# In the sanitizer build: fontconfig's process-lifetime cache (text in the plots) is not ours.
LSAN_OPTIONS="${LSAN_OPTIONS:+$LSAN_OPTIONS:}suppressions=$top_srcdir/tests/lsan.supp:print_suppressions=0"
export LSAN_OPTIONS
tmp=$(mktemp -d "${TMPDIR:-/tmp}/spincam-test.XXXXXX")
trap 'rm -rf "$tmp"' EXIT INT TERM

fail() { echo "FAIL: $*" >&2; exit 1; }

# expect_status N CMD...: run CMD, require exit status N; stdout/stderr kept in $tmp/out, $tmp/err.
expect_status() {
    want=$1; shift
    set +e
    "$@" >"$tmp/out" 2>"$tmp/err"
    got=$?
    set -e
    if [ "$got" != "$want" ]; then
        echo "command: $*" >&2
        echo "--- stdout" >&2; cat "$tmp/out" >&2
        echo "--- stderr" >&2; cat "$tmp/err" >&2
        fail "exit status $got, expected $want"
    fi
}

# expect_err TEXT: the last command's stderr contains TEXT.
expect_err() {
    grep -F -q -- "$1" "$tmp/err" || { cat "$tmp/err" >&2; fail "stderr lacks '$1'"; }
}
# expect_out TEXT: the last command's stdout contains TEXT.
expect_out() {
    grep -F -q -- "$1" "$tmp/out" || { cat "$tmp/out" >&2; fail "stdout lacks '$1'"; }
}
# A sanitizer report or a crash must never pass as an ordinary error.
expect_no_crash() {
    if grep -E -q 'AddressSanitizer|runtime error:|LeakSanitizer|Segmentation' "$tmp/err"; then
        cat "$tmp/err" >&2; fail "crash or sanitizer report"
    fi
}
