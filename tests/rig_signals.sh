# Signals during a sweep, through the proxy (which logs every line the host sends):
# Ctrl-C (SIGINT) and SIGTERM switch the LED off, end the capture command's process
# group, leave no temporary file, keep the CSV and exit 130 / 143 with one line; after
# a kill -9 nothing of the capture survives either, and the next run removes the
# temporary report the killed sweep left and resumes.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
make_standins
start_proxied
# at step 2 the capture starts a helper that would run for 30 s, and waits for it
cat > "$tmp/capture-slow" <<EOS
#!/bin/sh
echo "\$1" >> "$tmp/captures.log"
printf '%s' "\$2" > "\$3"
if [ "\$1" = 2 ]; then sleep 30 & echo \$! > "$tmp/helper.pid"; echo \$\$ > "$tmp/capture.pid"; wait; fi
EOS
chmod +x "$tmp/capture-slow"
# start_sweep CSV [FLICKER]: the sweep in the background; $pid
start_sweep() {
    rm -f "$tmp/helper.pid" "$tmp/capture.pid"
    "$SPINCAM" rig sweep --port "$tmp/tty" --flicker "${2:-$tmp/flicker}" --psf psf.tif --exposure 1ms --rpm 15000 \
        --timeout 500ms --freqs 100,200,500,1kHz --capture "$tmp/capture-slow {step} {achieved} {out}" \
        --csv "$1" >"$tmp/out" 2>"$tmp/err" &
    pid=$!
}
wait_file() {
    i=0
    while [ ! -s "$1" ] && [ $i -lt 400 ]; do sleep 0.05; i=$((i + 1)); done
    [ -s "$1" ] || { kill -9 "$pid" 2>/dev/null; cat "$tmp/err"; fail "$1 did not appear"; }
}
gone_within() {  # gone_within PID SECONDS
    i=0
    while kill -0 "$1" 2>/dev/null && [ $i -lt $(($2 * 20)) ]; do sleep 0.05; i=$((i + 1)); done
    ! kill -0 "$1" 2>/dev/null
}
finish() {  # finish WANT: the sweep's exit status
    set +e
    wait "$pid"
    got=$?
    set -e
    [ "$got" = "$1" ] || { cat "$tmp/err"; fail "exit status $got, expected $1"; }
}
for sig in INT TERM; do
    csv="$tmp/$sig.csv"
    start_sweep "$csv"
    wait_file "$tmp/helper.pid"
    helper=$(cat "$tmp/helper.pid")
    capture=$(cat "$tmp/capture.pid")
    kill -$sig "$pid"
    finish $([ $sig = INT ] && echo 130 || echo 143)
    expect_err "interrupted by SIG$sig: LED off, capture ended; 2 of 4 steps measured and kept in $csv (continue with --resume)"
    [ "$(grep -c 'interrupted' "$tmp/err")" = 1 ] || { cat "$tmp/err"; fail "one line"; }
    gone_within "$helper" 3 || fail "SIG$sig: the capture's helper still runs"
    gone_within "$capture" 3 || fail "SIG$sig: the capture command still runs"
    # the last command the board got switched the LED off, and the board said so
    grep '^H ' "$tmp/proxy.log" | tail -1 | grep -q '^H MODE OFF #' || { tail -5 "$tmp/proxy.log"; fail "SIG$sig: the LED was not switched off"; }
    grep '^B ' "$tmp/proxy.log" | tail -1 | grep -q '^B OK MODE OFF ' || { tail -5 "$tmp/proxy.log"; fail "SIG$sig: the board did not confirm"; }
    ls -a "$tmp" | grep -q '^\.spincam-sweep-' && fail "SIG$sig: a temporary report was left"
    [ "$(wc -l < "$csv")" = 3 ] && [ "$(grep -c ',ok,' "$csv")" = 2 ] || { cat "$csv"; fail "SIG$sig: the CSV should hold 2 rows"; }
done
# the interrupted sweep resumes: steps 2 and 3 only, rows 0 and 1 untouched
head -3 "$tmp/TERM.csv" > "$tmp/TERM.before"
: > "$tmp/captures.log"
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,200,500,1kHz --capture "$tmp/capture {step} {achieved} {out}" \
    --csv "$tmp/TERM.csv" --resume
[ "$(tr '\n' ' ' < "$tmp/captures.log")" = "2 3 " ] || { cat "$tmp/captures.log"; fail "resume captured other steps"; }
head -3 "$tmp/TERM.csv" | cmp -s - "$tmp/TERM.before" || fail "resume changed the kept rows"
[ "$(grep -c ',ok,' "$tmp/TERM.csv")" = 4 ] || fail "resume: 4 rows"

# kill -9 during a capture: its process group still ends (its supervisor hears of the
# sweep's death), the rows are kept
start_sweep "$tmp/k9.csv"
wait_file "$tmp/helper.pid"
helper=$(cat "$tmp/helper.pid")
kill -9 "$pid"
finish 137
gone_within "$helper" 4 || fail "kill -9: the capture's helper was orphaned"
[ "$(grep -c ',ok,' "$tmp/k9.csv")" = 2 ] || { cat "$tmp/k9.csv"; fail "kill -9: rows lost"; }
# kill -9 during the analysis of step 1: the analysis ends too; its temporary report
# is left, and removed by the next run, which resumes
cat > "$tmp/flicker-slow" <<EOS
#!/bin/sh
"$tmp/flicker" "\$@"
case "\$2" in *step-001.tif) [ -e "$tmp/slow-done" ] || { touch "$tmp/slow-done"; sleep 30 & echo \$! > "$tmp/helper.pid"; wait; } ;; esac
EOS
chmod +x "$tmp/flicker-slow"
start_sweep "$tmp/k9b.csv" "$tmp/flicker-slow"
wait_file "$tmp/helper.pid"
helper=$(cat "$tmp/helper.pid")
kill -9 "$pid"
finish 137
gone_within "$helper" 4 || fail "kill -9: the analysis was orphaned"
stale=$(ls -a "$tmp" | grep '^\.spincam-sweep-.*\.json$') || fail "the killed sweep's temporary report should be there"
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,200,500,1kHz --capture "$tmp/capture {step} {achieved} {out}" \
    --csv "$tmp/k9b.csv" --resume
expect_err "removed $tmp/$stale, left by a sweep that was killed"
[ ! -e "$tmp/$stale" ] || fail "the stale temporary report is still there"
[ "$(grep -c ',ok,' "$tmp/k9b.csv")" = 4 ] || { cat "$tmp/k9b.csv"; fail "resume after kill -9: 4 rows"; }
