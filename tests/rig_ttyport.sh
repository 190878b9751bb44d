# Sourced by the rig tests that talk to a pty (simulated board, fake devices): preloads
# tests/ttyport_preload.c so that libserialport itself opens, reads and writes the pty
# (see tests/test_serial_pty.c for why libserialport 0.1.1 needs it).
ttyport="$top_builddir/tests/.libs/libttyport.so"
[ -f "$ttyport" ] || fail "$ttyport is missing (make check builds it)"
LD_PRELOAD="$ttyport${LD_PRELOAD:+ $LD_PRELOAD}"
export LD_PRELOAD
# an ASan build wants its runtime first; the preload only forwards to it
ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0"
export ASAN_OPTIONS
