# spincam simulate's progress: shown on a terminal (rewritten in place), never written
# into a redirected standard error or output unless --progress asks for it (then one
# line per 10 %). The terminal is a pty made by script(1) (util-linux / bsdutils).
. "$top_srcdir/tests/prelude.sh"
command -v script >/dev/null 2>&1 || { echo "script(1) not found (bsdutils): skipped"; exit 77; }

# A long render: 4000 time steps of a small scene (the discrete time model).
cat >"$tmp/scene.json" <<'JSON'
{"sensor": {"width": 160, "height": 120},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 30, "width_px": 1},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "cw", "start_angle": "-4deg"},
 "sources": [{"position": [80, 60], "photons": 1e6,
              "waveform": {"type": "square", "frequency": "20kHz", "duty": 0.3}}]}
JSON
steps=4000
render="$SPINCAM simulate $tmp/scene.json --time-model discrete --time-steps $steps"

# Not a terminal, not asked: standard output and error stay empty.
expect_status 0 $render -o "$tmp/quiet.tif"
[ ! -s "$tmp/out" ] || { cat "$tmp/out"; fail "redirected: something on standard output"; }
[ ! -s "$tmp/err" ] || { cat "$tmp/err"; fail "redirected: progress on standard error unasked"; }
# standard error into a pipe likewise
$render -o "$tmp/pipe.tif" 2>&1 | cat > "$tmp/piped"
[ ! -s "$tmp/piped" ] || { cat "$tmp/piped"; fail "piped: progress unasked"; }

# On a terminal: progress on standard error, rewritten in place ("\r", one newline at
# the end), many updates in order, up to all the time steps.
script -q -e -c "$render -o $tmp/tty.tif" "$tmp/typescript" </dev/null >"$tmp/tty.out" 2>&1 \
    || { cat "$tmp/tty.out"; fail "simulate on a terminal failed"; }
tr '\r' '\n' < "$tmp/tty.out" | grep '^spincam simulate: rendering' > "$tmp/updates" || true
n=$(wc -l < "$tmp/updates")
[ "$n" -ge 50 ] || { cat "$tmp/tty.out"; fail "terminal: $n progress updates, expected one per percent (>= 50)"; }
tail -n 1 "$tmp/updates" | grep -qx "spincam simulate: rendering 100 % ($steps of $steps time steps)" \
    || { tail -n 3 "$tmp/updates"; fail "terminal: the last update is not 100 %"; }
sed 's/.*(\([0-9]*\) of.*/\1/' "$tmp/updates" | sort -n -c || fail "terminal: updates not in order"
[ "$(grep -c 'rendering' "$tmp/tty.out")" = 1 ] || { cat "$tmp/tty.out"; fail "terminal: progress not rewritten in place (one line)"; }
cmp -s "$tmp/tty.tif" "$tmp/quiet.tif" || fail "the frame rendered on a terminal differs"

# Standard output a terminal, standard error a file: progress follows standard error,
# so none.
script -q -e -c "$render -o $tmp/tty2.tif 2>$tmp/tty2.err" "$tmp/typescript2" </dev/null >"$tmp/tty2.out" 2>&1 \
    || { cat "$tmp/tty2.out"; fail "simulate with standard error redirected failed"; }
if grep -q rendering "$tmp/tty2.out" "$tmp/tty2.err"; then fail "progress shown with standard error redirected"; fi

# --progress into a log: one line per tenth, 10 % .. 100 %, no carriage returns.
expect_status 0 $render -o "$tmp/log.tif" --progress
[ ! -s "$tmp/out" ] || fail "--progress: something on standard output"
if grep -q "$(printf '\r')" "$tmp/err"; then fail "--progress into a file: carriage returns"; fi
[ "$(grep -c '^spincam simulate: rendering' "$tmp/err")" = 10 ] || { cat "$tmp/err"; fail "--progress: not 10 lines"; }
awk '{ sub(/.*rendering */, ""); p = $1 + 0; if (p < 10 * NR || p >= 10 * NR + 10 && NR < 10) bad = 1 }
     END { exit bad }' "$tmp/err" || { cat "$tmp/err"; fail "--progress: a line is not the next tenth"; }
tail -n 1 "$tmp/err" | grep -qx "spincam simulate: rendering 100 % ($steps of $steps time steps)" \
    || { cat "$tmp/err"; fail "--progress: the last line is not 100 %"; }
cmp -s "$tmp/log.tif" "$tmp/quiet.tif" || fail "--progress changed the frame"
