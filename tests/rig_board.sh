# The firmware on the simulated board: waveforms measured to the cycle (test_rig_sim).
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_ttyport.sh"
elf="$top_builddir/src/firmware/spincam-rig.elf"
[ -f "$elf" ] || { echo "SKIP: no firmware ELF (avr-gcc missing)"; exit 77; }
"$top_builddir/tests/test_rig_sim" "$elf"
