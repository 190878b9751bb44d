# The README's samples table is what spincam prints now (make readme-tables rewrites it);
# skipped where the independent samples are not beside the source tree.
. "$top_srcdir/tests/prelude.sh"
samples="$top_srcdir/../shared/samples"
[ -d "$samples" ] || { echo "no $samples: skipped"; exit 77; }
sed -n '/^<!-- samples table: begin/,/^<!-- samples table: end/p' "$top_srcdir/README.md" | sed '1d;$d' >"$tmp/have"
[ -s "$tmp/have" ] || fail "README.md has no samples table between its markers"
sh "$top_srcdir/analysis/readme_samples.sh" "$SPINCAM" "$samples" >"$tmp/want"
diff -u "$tmp/have" "$tmp/want" >&2 || fail "README.md's samples table is stale: run make -C _build readme-tables"
