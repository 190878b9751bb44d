. "$top_srcdir/tests/prelude.sh"
