# Output paths (spincam/fileio.h): "-" is standard output, a symbolic link is followed
# and its target replaced, a device node or FIFO is written in place, a directory is
# refused, write errors (standard output included) exit 1, new files get the umask's mode.
. "$top_srcdir/tests/prelude.sh"

cd "$tmp"
# The report's timestamp from a fixed clock: outputs of two runs compare equal.
SOURCE_DATE_EPOCH=1700000000; export SOURCE_DATE_EPOCH
cat >scene.json <<'JSON'
{"sensor": {"width": 160, "height": 120},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 30, "width_px": 1},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "cw", "start_angle": "-4deg"},
 "sources": [{"position": [80, 60], "photons": 1e6,
              "waveform": {"type": "square", "frequency": "20kHz", "duty": 0.3}}]}
JSON
expect_status 0 "$SPINCAM" simulate scene.json -o frame.tif --psf-out psf.tif
flick() { "$SPINCAM" flicker frame.tif --psf psf.tif --exposure 0.95ms --rpm 15000 --direction cw "$@"; }
expect_status 0 flick -q --json ref.json --csv ref.csv
grep -q '"schema":[[:space:]]*"spincam-flicker/2"' ref.json || fail "reference JSON lacks its schema"
no_temporaries() {
    if find "$tmp" -name '*.tmp*' | grep -q .; then find "$tmp" -name '*.tmp*' >&2; fail "temporary left: $1"; fi
}

# "-": the JSON (or CSV) on standard output, in place of the text report; no file named "-".
expect_status 0 flick --json -
cmp -s "$tmp/out" ref.json || fail "--json - differs from --json FILE"
[ ! -e ./- ] || fail "--json - created a file named '-'"
expect_status 0 flick --csv -
cmp -s "$tmp/out" ref.csv || fail "--csv - differs from --csv FILE"
expect_status 2 flick --json - --csv -
expect_err "both name '-'"
# A TIFF on standard output (a pipe) is the same file as one written to disk.
"$SPINCAM" simulate scene.json -o - >piped.tif || fail "simulate -o - failed"
cmp -s piped.tif frame.tif || fail "simulate -o - (a pipe) differs from -o FILE"
# ...and refused when standard output is a terminal (script(1) gives the command one).
if command -v script >/dev/null 2>&1; then
    script -qec "\"$SPINCAM\" simulate scene.json -o -; echo \"status=\$?\"" typescript >/dev/null 2>&1 </dev/null || true
    if [ -s typescript ]; then
        grep -q 'status=1' typescript || { cat typescript >&2; fail "binary output to a terminal was not refused"; }
        grep -q 'is a terminal' typescript || fail "the refusal does not say why"
    fi
    rm -f typescript
fi

# A symbolic link is followed: the link stays, its target gets the output. Relative links
# are relative to the link's directory; a dangling link names the file to create; a chain
# is followed to its end; a loop is an error.
mkdir -p links/sub
ln -s sub/target.json links/rel.json
expect_status 0 flick -q --json links/rel.json
[ -L links/rel.json ] || fail "the symbolic link was replaced"
cmp -s links/sub/target.json ref.json || fail "the link's target did not get the JSON"
echo old >links/sub/existing.csv
ln -s "$tmp/links/sub/existing.csv" links/abs.csv
ln -s abs.csv links/chain.csv
expect_status 0 flick -q --csv links/chain.csv
[ -L links/chain.csv ] && [ -L links/abs.csv ] || fail "a link of the chain was replaced"
cmp -s links/sub/existing.csv ref.csv || fail "the end of the link chain was not replaced"
ln -s loop.json links/loop.json
expect_status 1 flick -q --json links/loop.json
expect_err "links/loop.json"
expect_err "symbolic links"
# A link to the process's own standard output (what /dev/stdout is; made here, so a
# regression replaces only this link) is standard output, never replaced.
ln -s /proc/self/fd/1 links/stdout
if [ -e links/stdout ]; then
    expect_status 0 flick -q --json links/stdout
    [ -L links/stdout ] || fail "the link to standard output was replaced"
    cmp -s "$tmp/out" ref.json || fail "--json LINK-TO-STDOUT did not write standard output"
fi
no_temporaries "symbolic links"

# A FIFO is written in place (the reader gets the bytes, the FIFO stays a FIFO).
mkfifo fifo
cat fifo >from-fifo.json &
reader=$!
expect_status 0 flick -q --json fifo
wait "$reader"
[ -p fifo ] || fail "the FIFO was replaced"
cmp -s from-fifo.json ref.json || fail "the FIFO's reader did not get the JSON"
cat fifo >from-fifo.tif &
reader=$!
expect_status 0 "$SPINCAM" simulate scene.json -o fifo
wait "$reader"
[ -p fifo ] || fail "the FIFO was replaced by a TIFF"
cmp -s from-fifo.tif frame.tif || fail "the TIFF through a FIFO differs from the file"

# Device nodes (made here, never /dev itself): written in place, never replaced.
if mknod null c 1 3 2>/dev/null && mknod full c 1 7 2>/dev/null; then
    expect_status 0 flick -q --json null --csv null
    [ -c null ] || fail "--json on a null device node replaced it"
    expect_status 0 "$SPINCAM" simulate scene.json -o null --psf-out null2.tif
    [ -c null ] || fail "a TIFF on a null device node replaced it"
    expect_status 1 flick -q --json full
    expect_err "full: cannot write output file: No space left on device"
    [ -c full ] || fail "the full device node was replaced"
    expect_status 1 "$SPINCAM" simulate scene.json -o full
    expect_err "full: cannot write output file"
    [ -c full ] || fail "a TIFF replaced the full device node"
else
    echo "mknod not permitted: device-node cases skipped"
fi

# Write errors on standard output exit 1 and say so (/dev/full only as a redirection).
if [ -c /dev/full ]; then
    expect_status 1 sh -c "exec \"\$0\" flicker frame.tif --psf psf.tif --exposure 0.95ms --rpm 15000 --direction cw --json - >/dev/full" "$SPINCAM"
    expect_err "standard output: cannot write output file: No space left on device"
    expect_status 1 sh -c "exec \"\$0\" flicker frame.tif --psf psf.tif --exposure 0.95ms --rpm 15000 --direction cw >/dev/full" "$SPINCAM"
    expect_err "standard output: write error"
    expect_status 1 sh -c "exec \"\$0\" simulate scene.json -o - >/dev/full" "$SPINCAM"
    expect_err "standard output"
    expect_status 1 sh -c "exec \"\$0\" --help >/dev/full" "$SPINCAM"
fi

# A directory is refused, before anything is computed or written.
mkdir outdir
expect_status 1 flick -q --json outdir
expect_err "outdir: is a directory"
expect_status 1 "$SPINCAM" simulate scene.json -o outdir
expect_err "outdir: is a directory"
[ -z "$(ls outdir)" ] || fail "something was written into the directory"
expect_status 1 flick -q --json missing/r.json
expect_err "missing/r.json"

# New files get 0666 less the umask (nothing in spincam changes the umask).
(umask 027 && flick -q --json mode.json) || fail "run under umask 027 failed"
[ "$(stat -c %a mode.json)" = 640 ] || fail "mode $(stat -c %a mode.json) under umask 027, expected 640"
(umask 002 && "$SPINCAM" simulate scene.json -o mode.tif) || fail "simulate under umask 002 failed"
[ "$(stat -c %a mode.tif)" = 664 ] || fail "mode $(stat -c %a mode.tif) under umask 002, expected 664"
no_temporaries "the end"
exit 0
