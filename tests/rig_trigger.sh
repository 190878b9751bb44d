# The camera trigger from a sweep (--trigger, --trigger-width), the port released to a
# capture command that triggers itself (--release-port), and placeholders that are
# passed as single shell words (no injection through a file name).
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
make_standins
start_proxied
# a camera armed by the capture command: it waits 0.6 s for the trigger
cat > "$tmp/capture-armed" <<EOS
#!/bin/sh
sleep 0.6
exec "$tmp/capture" "\$@"
EOS
chmod +x "$tmp/capture-armed"
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,10kHz --trigger --trigger-delay 0.2s --trigger-width 250us \
    --capture "$tmp/capture-armed {step} {achieved} {out}" --csv "$tmp/t.csv"
# per step: SET, MODE, then the trigger while the capture runs, then STATUS. At 100 Hz
# the LED's high time (5 ms) covers 250 us: one period; at 10 kHz (period 100 us, high
# 50 us) the pulse must last 2 periods + the high time: TRIGGER 3
grep '^H ' "$tmp/proxy.log" | sed 's/ #[0-9]*$//' | grep -v '^H ID$' > "$tmp/sent"
printf 'H SET FREQ %s DUTY 0.500000\nH MODE SQUARE\nH TRIGGER%s\nH STATUS\n' 100.000000 '' 10000.000000 ' 3' > "$tmp/want"
echo "H MODE OFF" >> "$tmp/want"
diff "$tmp/want" "$tmp/sent" || fail "the commands of a triggered sweep"
grep -q '^B OK TRIGGER #' "$tmp/proxy.log" || fail "the board did not confirm the trigger"
# at 96 kHz the LED is high for 84 CPU cycles: too short for a pulse held over periods;
# the board refuses, the step fails with its reason
expect_status 1 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 96kHz --retries 0 --trigger --trigger-delay 0.2s \
    --trigger-width 50us --capture "$tmp/capture-armed {step} {achieved} {out}" --csv "$tmp/t96.csv"
expect_err "the rig refused 'TRIGGER 6': TRIGGER <periods> needs an LED high time of at least 100 CPU cycles"
# a capture command that ends before the trigger could be sent: the step fails, saying so
expect_status 1 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100 --retries 0 --trigger --trigger-delay 2s \
    --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/t2.csv"
expect_err "the capture command ended before --trigger-delay 2 s: no trigger was sent"
expect_status 2 "$tmp/sweep" --freqs 100 --trigger --release-port --capture true --csv "$tmp/t3.csv"
expect_err "give one"

# the capture command triggers the camera itself: the port is busy unless released
cat > "$tmp/capture-trig" <<EOS
#!/bin/sh
"$SPINCAM" rig trigger --port "$tmp/tty" --timeout 500ms || exit 4
exec "$tmp/capture" "\$@"
EOS
chmod +x "$tmp/capture-trig"
expect_status 1 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100 --retries 0 \
    --capture "$tmp/capture-trig {step} {achieved} {out}" --csv "$tmp/busy.csv"
expect_err "the port is busy"
: > "$tmp/proxy.log"
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,1kHz --release-port \
    --capture "$tmp/capture-trig {step} {achieved} {out}" --csv "$tmp/rel.csv"
[ "$(grep -c '^H TRIGGER #' "$tmp/proxy.log")" = 2 ] || { cat "$tmp/proxy.log"; fail "two triggers from the capture command"; }
[ "$(grep -c ',ok,' "$tmp/rel.csv")" = 2 ] || { cat "$tmp/rel.csv"; fail "released-port sweep"; }

# placeholders are single shell words: a frames directory with a space, a quote and a
# shell command in its name is one argument, and nothing in it runs
frames="$tmp/my frames; touch $tmp/INJECTED; it's"
mkdir -p "$frames"
cat > "$tmp/capture-args" <<EOS
#!/bin/sh
[ \$# = 3 ] || { echo "got \$# arguments" >&2; exit 5; }
exec "$tmp/capture" "\$@"
EOS
chmod +x "$tmp/capture-args"
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100 --frames "$frames" \
    --capture "$tmp/capture-args {step} {achieved} {out}" --csv "$tmp/q.csv"
[ ! -e "$tmp/INJECTED" ] || fail "a placeholder ran a command"
[ -f "$frames/step-000.tif" ] || fail "the frame is not where {out} said"
# the CSV quotes the frame name (RFC 4180: an inner quote doubled)
grep -qF ",\"$frames/step-000.tif\",\"\"" "$tmp/q.csv" || { cat "$tmp/q.csv"; fail "frame field"; }
expect_status 0 "$SPINCAM" rig report "$tmp/q.csv" --json "$tmp/q.json"
grep -qF "it's/step-000.tif" "$tmp/q.json" || { cat "$tmp/q.json"; fail "frame name through the CSV"; }

# --watch with --trigger: the sweep fires the trigger at once and waits for the frame a
# camera (here a loop watching the proxy's log for the board's "OK TRIGGER") writes
mkdir "$tmp/cam"
: > "$tmp/proxy.log"
(
    n=0
    while [ $n -lt 2 ] && [ -d "$tmp/cam" ]; do
        c=$(grep -a -c '^B OK TRIGGER' "$tmp/proxy.log" || true)
        if [ "$c" -gt "$n" ]; then
            n=$c
            grep -a '^B OK MODE SQUARE' "$tmp/proxy.log" | tail -1 | awk '{ printf "%s", $5 }' > "$tmp/cam/.part"
            mv "$tmp/cam/.part" "$tmp/cam/frame-$n.tif"
        fi
        sleep 0.05
    done
) &
camera=$!
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,1kHz --trigger --watch "$tmp/cam" --csv "$tmp/w.csv"
wait "$camera" || true
grep -q '^0,ok,100.000000,.*,"[^"]*/cam/frame-1.tif",""$' "$tmp/w.csv" && grep -q '^1,ok,1000.000000,.*frame-2.tif' "$tmp/w.csv" \
    || { cat "$tmp/w.csv"; fail "watched, triggered sweep"; }
