#!/bin/sh
# The abuse cases of issue 16 on outputs, signals and transactions, run against one
# spincam binary in a private temporary folder (device nodes are made there with mknod,
# never /dev itself). Prints one line per case: what became of the output, and the exit
# status. Run it with the main branch's binary and this one's for the before/after table
# of analysis/robustness.md:
#   sh analysis/robustness_outputs.sh path/to/spincam [path/to/video_mkscene]
set -u
SCENES=$(cd "$(dirname "$0")/../fixtures/scenes" && pwd)
S=$1
MKSCENE=${2:-}
T=$(mktemp -d "${TMPDIR:-/tmp}/spincam-robust.XXXXXX")
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1
cat >scene.json <<'JSON'
{"sensor": {"width": 160, "height": 120},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 30, "width_px": 1},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "cw", "start_angle": "-4deg"},
 "sources": [{"position": [80, 60], "photons": 1e6,
              "waveform": {"type": "square", "frequency": "20kHz", "duty": 0.3}}]}
JSON
"$S" simulate scene.json -o frame.tif --psf-out psf.tif || exit 1
flick() { "$S" flicker frame.tif --psf psf.tif --exposure 0.95ms --rpm 15000 --direction cw -q "$@"; }
kind() { if [ -L "$1" ]; then echo link; elif [ -p "$1" ]; then echo fifo; elif [ -c "$1" ]; then echo "char device";
         elif [ -d "$1" ]; then echo directory; elif [ -f "$1" ]; then echo "regular file"; else echo absent; fi; }
temps() { n=$(find . -name '*.tmp*' | wc -l); echo "$n temporaries"; }
row() { printf '%s | %s\n' "$1" "$2"; }

mknod null c 1 3; flick --json null; rc=$?
row "--json NULL-NODE (mknod c 1 3)" "node is now a $(kind null), exit $rc"
mknod full c 1 7; flick --json full 2>/dev/null; rc=$?
row "--json FULL-NODE (mknod c 1 7)" "node is now a $(kind full), exit $rc"
ln -s /proc/self/fd/1 stdout-link; flick --json stdout-link >via-link.out; rc=$?
row "--json LINK (ln -s /proc/self/fd/1, as /dev/stdout)" "link is now a $(kind stdout-link), $(wc -c <via-link.out) bytes on stdout, exit $rc"
ln -s target.json link.json; flick --json link.json; rc=$?
row "--json LINK (ln -s target.json)" "link is now a $(kind link.json), target.json $(kind target.json), exit $rc"
mkfifo fifo; timeout 10 cat fifo >from-fifo 2>/dev/null & reader=$!
flick --json fifo; rc=$?
row "--json FIFO (reader: cat)" "FIFO is now a $(kind fifo), reader got $(wc -c <from-fifo) bytes, exit $rc"
kill $reader 2>/dev/null; wait $reader 2>/dev/null
flick --json - >stdout.out; rc=$?
row "--json -" "file '-' $(kind ./-), $(wc -c <stdout.out) bytes on stdout, exit $rc"
rm -f ./-
flick --json - >/dev/full 2>/dev/null; rc=$?
row "--json - >/dev/full" "exit $rc"
rm -f ./-
"$S" flicker frame.tif --psf psf.tif --exposure 0.95ms --rpm 15000 --direction cw >/dev/full 2>/dev/null; rc=$?
row "text report >/dev/full" "exit $rc"
if command -v script >/dev/null 2>&1; then
    script -qec "\"$S\" simulate scene.json -o -; echo status=\$?" ts </dev/null >/dev/null 2>&1
    row "simulate -o - on a terminal (script)" "file '-' $(kind ./-), $(grep -o 'status=[0-9][0-9]*' ts | tail -n 1)"
    rm -f ./- ts
fi
mkdir d; "$S" calibrate psf.tif -o d -q 2>/dev/null; rc=$?
row "calibrate -o DIR" "d.kernel0.tif $(kind d.kernel0.tif), exit $rc"
mknod full2 c 1 7; "$S" calibrate psf.tif -o full2 -q 2>/dev/null; rc=$?
row "calibrate -o FULL-NODE (the JSON fails)" "node is now a $(kind full2), full2.kernel0.tif $(kind full2.kernel0.tif), exit $rc"
cp frame.tif frame.orig; mkdir ball.video.tif
"$S" simulate "$SCENES/bouncing-ball.json" -o frame.tif --truth ball.json 2>/dev/null; rc=$?
if cmp -s frame.tif frame.orig; then f="frame unchanged"; else f="frame replaced"; fi
row "simulate BALL.json -o frame.tif --truth T.json, T.video.tif a directory" "$f, T.json $(kind ball.json), exit $rc"
mknod full3 c 1 7; cp frame.orig frame.tif
"$S" simulate scene.json -o frame.tif --psf-out full3 --seed 9 2>/dev/null; rc=$?
if cmp -s frame.tif frame.orig; then f="frame unchanged"; else f="frame replaced"; fi
row "simulate -o frame.tif --psf-out FULL-NODE" "$f, node is now a $(kind full3), exit $rc"
if [ -n "$MKSCENE" ]; then
    "$MKSCENE" vf.tif vp.tif vt.tif 8 80 30
    mkdir logdir
    "$S" reconstruct vf.tif --psf vp.tif --exposure 10ms --rpm 1333.333 --frames 8 --start-angle 30 \
        -o video.tif --log logdir --quiet 2>/dev/null; rc=$?
    row "reconstruct -o V.tif --log DIR" "V.tif $(kind video.tif), exit $rc"
fi
cat >big.json <<'JSON'
{"sensor": {"width": 8000, "height": 6000},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 30, "width_px": 1},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "cw", "start_angle": "-4deg"},
 "sources": [{"position": [80, 60], "photons": 1e6,
              "waveform": {"type": "square", "frequency": "20kHz", "duty": 0.3}}]}
JSON
for sig in INT TERM; do
    env --default-signal=INT "$S" simulate big.json -o big.tif & pid=$!
    i=0; while ! ls | grep -q 'big\.tif\.tmp' && [ $i -lt 200 ]; do i=$((i + 1)); sleep 0.05; done
    sleep 0.3; kill -s $sig $pid; wait $pid; rc=$?
    row "SIG$sig during simulate of an 8000x6000 frame" "$(temps), exit $rc"
    find . -name 'big.tif*' -exec rm -f {} +
done
(umask 027; flick --json mode.json)
row "--json new file under umask 027" "mode $(stat -c %a mode.json)"
