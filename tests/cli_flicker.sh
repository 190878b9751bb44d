# spincam flicker: usage errors exit 2 with a message, unreadable data exit 1.
. "$top_srcdir/tests/prelude.sh"

printf 'not a tiff\n' > "$tmp/bad.tif"
printf '{}' > "$tmp/calib.json"

expect_status 0 "$SPINCAM" flicker --help
for opt in --exposure --rpm --json --csv --plot --method --samples --accuracy --source \
    --start-angle --direction --quiet --psf --calib; do
    expect_out "$opt"
done

expect_status 2 "$SPINCAM" flicker
expect_err "no frame given"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --exposure 1ms --rpm 15000
expect_err "--psf"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --psf a.tif --calib b.json --exposure 1ms --rpm 15000
expect_err "exactly one"
expect_status 2 "$SPINCAM" flicker "$fixtures/default/frame.tif" --psf "$fixtures/default/psf.tif" --rpm 15000
expect_err "--exposure is required"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --psf "$tmp/bad.tif" --exposure 1ms
expect_err "--rpm is required"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --psf "$tmp/bad.tif" --exposure 20s --rpm 15000
expect_err "absurd"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --psf "$tmp/bad.tif" --exposure 1ms --rpm 2e6
expect_err "absurd"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --psf "$tmp/bad.tif" --exposure -1ms --rpm 15000
expect_err "--exposure"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --psf "$tmp/bad.tif" --exposure 1ms --rpm 15000 --method magic
expect_err "--method"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --psf "$tmp/bad.tif" --exposure 1ms --rpm 15000 --accuracy max
expect_err "--accuracy"
expect_status 2 "$SPINCAM" flicker "$tmp/bad.tif" --psf "$tmp/bad.tif" --exposure 1ms --rpm 15000 --source 12
expect_err "--source"
expect_no_crash

# Data errors: the PSF / calibration / frame cannot be read.
expect_status 1 "$SPINCAM" flicker "$tmp/bad.tif" --psf "$tmp/bad.tif" --exposure 1ms --rpm 15000 --json "$tmp/out.json"
expect_err "bad.tif"
expect_no_crash
[ ! -e "$tmp/out.json" ] || fail "a JSON report was written although nothing was analysed"
expect_status 1 "$SPINCAM" flicker "$tmp/bad.tif" --calib "$tmp/calib.json" --exposure 1ms --rpm 15000
expect_err "calib.json"
expect_no_crash
expect_status 1 "$SPINCAM" flicker "$tmp/missing.tif" --calib "$tmp/missing.json" --exposure 1ms --rpm 15000
expect_err "missing.json"
