# The firmware on the simulated board: waveforms measured to the cycle, line endings,
# receive overflow, tags and trigger pulses (test_rig_sim).
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
[ -f "$elf" ] || fail "no firmware ELF"
"$top_builddir/tests/test_rig_sim" "$elf"
