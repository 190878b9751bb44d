# Reports that describe themselves (issue 18): the JSON's run object (rig settings and
# where each came from, the calibration file's SHA-256), rig defaults stored by
# calibrate, the frame's EXIF ExposureTime, the --csv metrics table and --series.
. "$top_srcdir/tests/prelude.sh"
frame="$fixtures/default/frame.tif"
psf="$fixtures/default/psf.tif"
cd "$tmp"
py() { python3 -c "import json,sys; r=json.load(open(sys.argv[1])); $1" "$2"; }
command -v python3 >/dev/null || { echo "python3 missing"; exit 77; }

# Options only: every origin "option", the PSF image's SHA-256 as sha256sum gives it.
expect_status 0 "$SPINCAM" flicker "$frame" --psf "$psf" --exposure 0.95ms --rpm 15000 --direction ccw \
    --json opt.json --csv opt.csv --series opt-series.csv -q
want=$(sha256sum "$psf" | cut -d' ' -f1)
got=$(py 'print(r["run"]["calibration"]["sha256"])' opt.json)
[ "$got" = "$want" ] || fail "sha256 $got, sha256sum says $want"
[ "$(py 'print(r["schema"], r["run"]["rpm"], r["run"]["rpm_origin"], r["run"]["exposure_origin"], r["run"]["direction_origin"], r["run"]["options"]["method"])' opt.json)" = \
  "spincam-flicker/2 15000 option option option tv" ] || fail "run object: $(py 'print(r["run"])' opt.json)"
py 'assert r["run"]["spincam_version"] and r["run"]["timestamp_utc"].endswith("Z")' opt.json || fail "version/time"
# The metrics table: header = JSON keys, one row, values as in the JSON.
head -1 opt.csv | grep -q '^frame,source,x,y,.*fundamental_hz,.*percent_flicker,flicker_index,ieee1789,' ||
    fail "metrics header: $(head -1 opt.csv)"
[ "$(wc -l <opt.csv)" = 2 ] || fail "one row per source"
python3 - opt.csv opt.json <<'PY' || fail "CSV and JSON disagree"
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
src = json.load(open(sys.argv[2]))["sources"][0]
for k, v in rows[0].items():
    assert k in src, k
    j = src[k]
    if isinstance(j, bool): assert v == str(j).lower(), k
    elif isinstance(j, (int, float)): assert abs(float(v) - j) <= 1e-8 * abs(j) + 1e-12, (k, v, j)
    elif j is None: assert v == "", k
    else: assert v == j, (k, v, j)
assert abs(float(rows[0]["fundamental_hz"]) - 96000) < 10
PY
head -1 opt-series.csv | grep -q '^frame,source,series,index,x,y$' || fail "series header"
grep -q ',spectrum,' opt-series.csv && grep -q ',signal,' opt-series.csv || fail "series rows"

# calibrate --rpm --direction --exposure: flicker needs nothing else.
expect_status 0 "$SPINCAM" calibrate "$psf" -o rig.json --rpm 15000 --direction ccw --exposure 0.95ms
expect_out "rig defaults for flicker: 15000 rpm ccw exposure 0.95 ms"
expect_status 0 "$SPINCAM" flicker "$frame" --calib rig.json --json cal.json
expect_out "15000 rpm (calibration), ccw (calibration), exposure 0.95 ms (calibration)"
[ "$(py 'print(r["run"]["rpm_origin"], r["run"]["exposure_origin"], r["sources"][0]["exposure_origin"])' cal.json)" = \
  "calibration calibration calibration" ] || fail "origins from the calibration"
want=$(sha256sum rig.json | cut -d' ' -f1)
[ "$(py 'print(r["run"]["calibration"]["sha256"])' cal.json)" = "$want" ] || fail "calibration JSON sha256"
# The same numbers as with the options.
[ "$(py 'print(r["sources"][0]["fundamental_hz"])' cal.json)" = "$(py 'print(r["sources"][0]["fundamental_hz"])' opt.json)" ] ||
    fail "defaults from the calibration change the result"
# An option still wins over the calibration (and says so).
expect_status 0 "$SPINCAM" flicker "$frame" --calib rig.json --rpm 15000rpm --json mixed.json -q
[ "$(py 'print(r["run"]["rpm_origin"], r["run"]["exposure_origin"])' mixed.json)" = "option calibration" ] ||
    fail "rpm from the option"
# A bad rig block is refused naming the key.
sed 's/"rpm":[^,]*,/"rpm": -3,/' rig.json >bad.json
cp rig.kernel0.tif bad.kernel0.tif
expect_status 1 "$SPINCAM" flicker "$frame" --calib bad.json
expect_err "rig.rpm"

# EXIF ExposureTime: used when --exposure is not given, overridden (with a warning) when it is.
"$top_builddir/tests/tiff_exif" "$frame" exif.tif 0.00095 || fail "tiff_exif"
expect_status 0 "$SPINCAM" flicker exif.tif --psf "$psf" --rpm 15000 --json exif.json
expect_out "exposure 0.95 ms (exif)"
expect_out "from the frame's EXIF ExposureTime"
[ "$(py 'print(r["run"]["exposure_origin"], r["run"]["exposure_s"])' exif.json)" = "exif 0.00095" ] || fail "exif origin"
expect_status 0 "$SPINCAM" flicker exif.tif --psf "$psf" --rpm 15000 --exposure 0.95ms -q
[ ! -s "$tmp/err" ] || fail "a matching --exposure warns: $(cat "$tmp/err")"
"$top_builddir/tests/tiff_exif" "$frame" exif2.tif 0.002 || fail "tiff_exif"
expect_status 0 "$SPINCAM" flicker exif2.tif --psf "$psf" --rpm 15000 --exposure 0.95ms -q
expect_err "--exposure 0.95 ms differs from the frame's EXIF ExposureTime 2 ms: using --exposure"

# Nothing says the exposure: usage error naming what is missing.
expect_status 2 "$SPINCAM" flicker "$frame" --psf "$psf" --rpm 15000
expect_err "--exposure is required"
expect_err "has no EXIF ExposureTime"
expect_status 2 "$SPINCAM" flicker "$frame" --psf "$psf" --exposure 0.95ms
expect_err "--rpm is required"
