# SIGINT, SIGTERM and SIGHUP during a write leave no temporary file behind: the CLI's
# handler removes every pending temporary, then the process dies of the signal.
# The write is held open by a FIFO without a reader: simulate has written the frame's
# temporary and blocks opening --psf-out, so the signal lands mid-transaction.
. "$top_srcdir/tests/prelude.sh"

cd "$tmp"
cat >scene.json <<'JSON'
{"sensor": {"width": 160, "height": 120},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 30, "width_px": 1},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "cw", "start_angle": "-4deg"},
 "sources": [{"position": [80, 60], "photons": 1e6,
              "waveform": {"type": "square", "frequency": "20kHz", "duty": 0.3}}]}
JSON
mkfifo stuck
# A non-interactive shell starts background jobs with SIGINT ignored, and spincam keeps
# an ignored signal ignored: env --default-signal (or job control) restores the default.
if env --default-signal=INT true 2>/dev/null; then
    launch="env --default-signal=INT"
else
    launch=""
    set -m
fi
for sig in INT TERM HUP; do
    mkdir "run-$sig"
    $launch "$SPINCAM" simulate scene.json -o "run-$sig/frame.tif" --truth "run-$sig/truth.json" --psf-out stuck &
    pid=$!
    # Wait (up to 20 s) until the frame's temporary exists: the write is under way.
    i=0
    while ! ls "run-$sig" | grep -q 'frame\.tif\.tmp'; do
        i=$((i + 1))
        [ $i -le 200 ] || { kill -KILL $pid; fail "SIG$sig: no temporary appeared"; }
        sleep 0.1
    done
    kill -s "$sig" $pid
    set +e
    wait $pid
    got=$?
    set -e
    case $sig in INT) num=2 ;; TERM) num=15 ;; HUP) num=1 ;; esac
    want=$((128 + num))
    [ "$got" = "$want" ] || fail "SIG$sig: exit status $got, expected $want (death by the signal)"
    left=$(ls "run-$sig")
    [ -z "$left" ] || fail "SIG$sig left: $left"
done
[ -n "$launch" ] || set +m
[ -p stuck ] || fail "the FIFO was replaced"

# An ignored signal stays ignored (nohup-style callers): the run then completes.
trap '' HUP
"$SPINCAM" simulate scene.json -o ignored.tif &
pid=$!
trap - HUP
kill -s HUP $pid 2>/dev/null || true
wait $pid || fail "simulate with SIGHUP ignored did not complete"
[ -s ignored.tif ] || fail "no frame with SIGHUP ignored"
exit 0
