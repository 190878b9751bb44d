# A frequency out of range is refused by the firmware on the simulated board, which
# names its range; an achievable one reports what the timer really makes.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
start_board
expect_status 1 timeout 10 "$SPINCAM" rig set --port "$tmp/tty" --freq 0.1Hz
expect_err "frequency out of range: 0.238419..8000000 Hz"
expect_status 1 timeout 10 "$SPINCAM" rig set --port "$tmp/tty" --freq 9MHz
expect_err "frequency out of range: 0.238419..8000000 Hz"
expect_status 0 timeout 10 "$SPINCAM" rig set --port "$tmp/tty" --freq 96kHz --duty 0.5
expect_out "frequency: 95808.383234 Hz (period 167 cycles = prescaler 1 x 167 ticks)"
expect_out "duty: 0.502994 (high 84 of 167 cycles)"
expect_status 0 timeout 10 "$SPINCAM" rig status --port "$tmp/tty"
expect_out "mode: SQUARE"
expect_status 0 timeout 10 "$SPINCAM" rig id --port "$tmp/tty"
expect_out "SPINCAM-RIG 2 atmega328p 16000000"
expect_out "port: $tmp/tty (libserialport)"
# without the preload, libserialport 0.1.1 refuses the pty: the termios fallback
expect_status 0 timeout 10 env -u LD_PRELOAD "$SPINCAM" rig id --port "$tmp/tty"
expect_out "SPINCAM-RIG 2 atmega328p 16000000"
expect_out "port: $tmp/tty (termios)"
# found by libserialport but refused at sp_open (TIOCMGET): the same fallback
expect_status 0 timeout 10 env SPINCAM_TTYPORT_SYSFS_ONLY=1 "$SPINCAM" rig id --port "$tmp/tty"
expect_out "port: $tmp/tty (termios)"
