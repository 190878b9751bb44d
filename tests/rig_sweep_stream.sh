# spincam rig sweep --csv - (issue 16, item 1): the rows stream to standard output as
# they are measured, the text report is not mixed in, nothing named '-' is created,
# --resume / --force are refused as usage errors saying why; a device node is written in
# place; --max-memory is passed to the analysis and bounds the CSV read by --resume.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
start_board
make_standins
# a capture that chatters on its standard output: it must not land among the rows
cat > "$tmp/capture-chatty" <<EOS
#!/bin/sh
echo "capturing step \$1"
exec "$tmp/capture" "\$@"
EOS
chmod +x "$tmp/capture-chatty"
cd "$tmp"
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,1kHz,2kHz \
    --capture "$tmp/capture-chatty {step} {achieved} {out}" --csv - --frames "$tmp"
expect_no_crash
[ ! -e "$tmp/-" ] || fail "--csv - created a file named '-'"
[ "$(wc -l < "$tmp/out")" = 4 ] || { cat "$tmp/out"; fail "standard output should hold the CSV header and 3 rows only"; }
head -1 "$tmp/out" | grep -q '^step,status,commanded_hz,' || { cat "$tmp/out"; fail "CSV header on stdout"; }
grep -q '^1,ok,1000.000000,0.500000,16000000.000,0.5,1000.000000000,16000,' "$tmp/out" || { cat "$tmp/out"; fail "1 kHz row"; }
! grep -q "highest frequency\|capturing" "$tmp/out" || fail "text report or capture output among the CSV rows"
expect_err "capturing step 2"
# the streamed rows are a sweep CSV: rig report reads them
cp "$tmp/out" "$tmp/streamed.csv"
expect_status 0 "$SPINCAM" rig report "$tmp/streamed.csv"
expect_out "highest frequency measured within 0.5 %: 2000.000000 Hz"

# --resume and --force need the journal file
expect_status 2 "$tmp/sweep" --freqs 100,1kHz --capture "$tmp/capture {step} {achieved} {out}" --csv - --resume
expect_err "--csv -: the rows stream to standard output as they are measured"
expect_err "--resume needs the CSV file that keeps the sweep (--csv FILE)"
expect_status 2 "$tmp/sweep" --freqs 100,1kHz --capture "$tmp/capture {step} {achieved} {out}" --csv - --force
expect_err "--force needs the CSV file"
# two outputs on standard output
expect_status 2 "$tmp/sweep" --freqs 100,1kHz --capture "$tmp/capture {step} {achieved} {out}" --csv - --json -
expect_no_crash

# a character device is written in place and stays a device (a null node of our own)
if mknod "$tmp/null" c 1 3 2>/dev/null; then
    expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,1kHz \
        --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/null" --frames "$tmp"
    [ -c "$tmp/null" ] || fail "the device node was replaced"
    expect_out "highest frequency measured within 0.5 %"
else
    echo "rig_sweep_stream: cannot make a device node here: that case is skipped" >&2
fi

# --max-memory: passed to the analysis, and a CSV larger than it refused by --resume
cat > "$tmp/flicker-args" <<EOS
#!/bin/sh
echo "\$*" >> "$tmp/flicker-args.log"
exec "$tmp/flicker" "\$@"
EOS
chmod +x "$tmp/flicker-args"
expect_status 0 timeout 60 "$SPINCAM" rig sweep --port "$tmp/tty" --flicker "$tmp/flicker-args" --psf psf.tif \
    --exposure 1ms --rpm 15000 --timeout 500ms --freqs 100,200,300,400,500,600,700,800 \
    --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/j.csv" --max-memory 300M
grep -q -- "--max-memory 300M" "$tmp/flicker-args.log" || { cat "$tmp/flicker-args.log"; fail "--max-memory not passed to flicker"; }
size=$(wc -c < "$tmp/j.csv")
[ "$size" -gt 1024 ] || fail "test set-up: the CSV ($size bytes) should exceed 1K"
expect_status 1 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,200,300,400,500,600,700,800 \
    --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/j.csv" --resume --max-memory 1K
expect_err "$tmp/j.csv"
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,200,300,400,500,600,700,800 \
    --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/j.csv" --resume --max-memory 1M
expect_err "8 of 8 steps measured, 0 to go"
expect_no_crash
# rig report: the same bound on the CSV it reads
expect_status 1 "$SPINCAM" rig report "$tmp/j.csv" --max-memory 1K
expect_err "$tmp/j.csv"
expect_status 0 "$SPINCAM" rig report "$tmp/j.csv" --max-memory 1M
expect_out "highest frequency measured"
expect_status 2 "$SPINCAM" rig report "$tmp/j.csv" --max-memory lots
expect_err "--max-memory"
expect_status 2 "$tmp/sweep" --freqs 100 --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/k.csv" --max-memory lots
expect_err "--max-memory"
