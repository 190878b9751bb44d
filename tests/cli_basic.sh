# The CLI contract: help and version everywhere, exit 2 for bad usage.
. "$top_srcdir/tests/prelude.sh"

expect_status 0 "$SPINCAM" --help
for c in calibrate flicker reconstruct simulate rig; do
    expect_out "$c"
done
expect_status 0 "$SPINCAM" --version
grep -E -q '^spincam [0-9]+\.[0-9]+\.[0-9]+$' "$tmp/out" || fail "bad --version: $(cat "$tmp/out")"

for c in calibrate flicker reconstruct simulate rig; do
    expect_status 0 "$SPINCAM" "$c" --help
    expect_out "Usage: spincam $c"
    [ ! -s "$tmp/err" ] || fail "$c --help wrote to stderr"
    expect_status 0 "$SPINCAM" "$c" --version
    expect_out "spincam $c "
    expect_status 2 "$SPINCAM" "$c" --no-such-option
    expect_err "spincam $c:"
    expect_no_crash
done

expect_status 2 "$SPINCAM"
expect_err "no command"
expect_status 2 "$SPINCAM" frobnicate
expect_err "'frobnicate' is not a spincam command"
# Sub-subcommands answer --help too.
expect_status 0 "$SPINCAM" rig list --help
expect_out "Usage: spincam rig list"
