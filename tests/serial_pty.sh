# libserialport 0.1.1 on a pseudo-terminal: refused without the preload library (the
# exact errors), carried by libserialport with it (tests/test_serial_pty.c).
. "$top_srcdir/tests/prelude.sh"
env -u LD_PRELOAD "$top_builddir/tests/test_serial_pty" bare || fail "bare"
. "$top_srcdir/tests/rig_ttyport.sh"
"$top_builddir/tests/test_serial_pty" preload || fail "preload"
