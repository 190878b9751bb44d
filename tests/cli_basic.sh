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

# --version names the copyright, the licence and where to report bugs; every --help
# ends with the bug address and the home page. Both come from configure.ac's AC_INIT
# through config.h (a distributor's address, not a copy written into the program).
config_string() {
    sed -n "s/^#define $1 \"\(.*\)\"\$/\1/p" "$top_builddir/config.h"
}
bugs=$(config_string PACKAGE_BUGREPORT)
home=$(config_string PACKAGE_URL)
case $bugs in *@*) ;; *) fail "config.h: PACKAGE_BUGREPORT '$bugs' is not an e-mail address" ;; esac
# the man page and the README say the same (edit them with configure.ac)
grep -qxF "Report bugs to: $bugs" "$top_srcdir/man/spincam.1" || fail "man/spincam.1 does not give the bug address $bugs"
grep -qxF "spincam home page: <$home>" "$top_srcdir/man/spincam.1" || fail "man/spincam.1 does not give the home page $home"
grep -qF "Report bugs to: $bugs" "$top_srcdir/README.md" || fail "README.md does not give the bug address $bugs"
for c in "" calibrate flicker reconstruct simulate rig "rig list" "rig sweep" "rig report"; do
    # shellcheck disable=SC2086 # $c is a command and its subcommand
    expect_status 0 "$SPINCAM" $c --version
    expect_out "Copyright (C) 2026 the spincam authors."
    expect_out "License MIT"
    expect_out "There is NO WARRANTY"
    grep -qxF "Report bugs to: $bugs" "$tmp/out" || { cat "$tmp/out"; fail "spincam $c --version: no 'Report bugs to: $bugs'"; }
    # shellcheck disable=SC2086
    expect_status 0 "$SPINCAM" $c --help
    [ "$(tail -n 2 "$tmp/out" | head -n 1)" = "Report bugs to: $bugs" ] \
        || { tail -n 3 "$tmp/out"; fail "spincam $c --help does not end with the bug address"; }
    [ -z "$home" ] || [ "$(tail -n 1 "$tmp/out")" = "spincam home page: <$home>" ] \
        || { tail -n 3 "$tmp/out"; fail "spincam $c --help does not end with the home page"; }
done
# spincam help CMD is CMD's help, not the top-level one.
for c in calibrate flicker reconstruct simulate rig; do
    expect_status 0 "$SPINCAM" help "$c"
    expect_out "Usage: spincam $c"
done
expect_status 2 "$SPINCAM" help frobnicate
expect_err "'frobnicate' is not a spincam command"
# A mistyped option gets the nearest one; a made-up one gets none.
expect_status 2 "$SPINCAM" flicker f.tif --exposre 1ms
expect_err "unknown option '--exposre' (did you mean '--exposure'?)"
expect_status 2 "$SPINCAM" calibrate p.tif --outptu c.json
expect_err "(did you mean '--output'?)"
expect_status 2 "$SPINCAM" rig sweep --frqs 100
expect_err "(did you mean '--freqs'?)"
expect_status 2 "$SPINCAM" flicker f.tif --no-such-option
grep -q 'did you mean' "$tmp/err" && fail "a far-off option got a suggestion: $(cat "$tmp/err")"
# Help text is aligned: under "Options:", every option's description starts in one column
# per command (an option too long for it puts its description on the next line).
for c in calibrate flicker reconstruct simulate; do
    "$SPINCAM" "$c" --help | awk -v c="$c" '
        /^Options:/ { on = 1; next }
        /^[A-Z]/ { on = 0 }
        on && /^ +(-[a-zA-Z], )?--[a-z][^ ]*( [^ ]+)?  +[^ ]/ {
            line = $0; sub(/^ +(-[a-zA-Z], )?--[^ ]+( [^ ]+)? +/, "", line)
            col = length($0) - length(line)
            if (!want) want = col
            if (col != want) { print c ": misaligned: " $0; bad = 1 }
        }
        END { exit bad }' || fail "$c --help is not aligned"
done
