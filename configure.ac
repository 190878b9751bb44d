# spincam: flicker meter and compressive high-speed camera from a spinning grating.
AC_PREREQ([2.69])
# The bug-report address and home page are printed by every --help and --version
# ("Report bugs to: ..."). example.org is a placeholder (RFC 2606) until the project
# has its own; a distributor sets theirs here (then autoreconf -fi).
AC_INIT([spincam], [0.1.0], [spincam-bugs@example.org], [spincam], [https://spincam.example.org/])
AC_CONFIG_SRCDIR([src/cli/main.c])
AC_CONFIG_AUX_DIR([build-aux])
AC_CONFIG_MACRO_DIR([m4])
AC_CONFIG_HEADERS([config.h])
AM_INIT_AUTOMAKE([1.16 foreign subdir-objects -Wall -Wno-portability parallel-tests color-tests])
AM_SILENT_RULES([yes])
AC_PROG_CC
AM_PROG_AR
LT_INIT([disable-static])
AC_PATH_PROG([AVR_GCC], [avr-gcc], [])
AC_PATH_PROG([SIMAVR_RUN], [simavr], [])
AC_PATH_PROG([AVR_OBJCOPY], [avr-objcopy], [])
# avrdude, optional: `make flash PORT=...` writes the rig firmware to an Uno.
AC_PATH_PROG([AVRDUDE], [avrdude], [])
# libsimavr runs the rig firmware in the rig tests (a simulated Arduino on a pty).
# Its pkg-config file requires libelf.pc, which Debian's libelf1 does not ship, so
# look for the header and the library directly.
have_simavr=no
AC_CHECK_HEADER([simavr/sim_avr.h],
  [AC_CHECK_LIB([simavr], [avr_make_mcu_by_name], [have_simavr=yes; SIMAVR_LIBS=-lsimavr])])
AC_SUBST([SIMAVR_LIBS])

# Library versions: the oldest that provide every call we use (Debian bookworm ships newer).
m4_define([need_pkg], [PKG_CHECK_MODULES([$1], [$2], [],
  [AC_MSG_ERROR([$2 not found: install the Debian package $3 (apt-get install $3) and run configure again])])])
need_pkg([FFTW3], [fftw3 >= 3.3.5], [libfftw3-dev])
need_pkg([FFTW3F], [fftw3f >= 3.3.5], [libfftw3-dev])
need_pkg([TIFF], [libtiff-4 >= 4.1.0], [libtiff-dev])
need_pkg([GSL], [gsl >= 2.5], [libgsl-dev])
need_pkg([SERIALPORT], [libserialport >= 0.1.1], [libserialport-dev])
need_pkg([CJSON], [libcjson >= 1.7.10], [libcjson-dev])
# nettle: the SHA-256 of the calibration file a report names (sha256_* since 2.0).
need_pkg([NETTLE], [nettle >= 3.4], [nettle-dev])
# FFTW's threads libraries have no pkg-config file of their own.
AC_CHECK_LIB([fftw3_threads], [fftw_init_threads], [FFTW3_LIBS="-lfftw3_threads $FFTW3_LIBS"],
  [AC_MSG_ERROR([libfftw3_threads not found: install the Debian package libfftw3-dev])], [$FFTW3_LIBS -lpthread])
AC_CHECK_LIB([fftw3f_threads], [fftwf_init_threads], [FFTW3F_LIBS="-lfftw3f_threads $FFTW3F_LIBS"],
  [AC_MSG_ERROR([libfftw3f_threads not found: install the Debian package libfftw3-dev])], [$FFTW3F_LIBS -lpthread])
AC_SEARCH_LIBS([cos], [m])
# libtiff hands EXIF rationals back as float or double depending on its version; 4.5
# says which (TIFFFieldSetGetSize).
save_LIBS=$LIBS
LIBS="$TIFF_LIBS $LIBS"
AC_CHECK_FUNCS([TIFFFieldSetGetSize])
LIBS=$save_LIBS
AC_CHECK_HEADERS([sys/mman.h])

# cairo draws the --plot figures; without it spincam still builds and says how to get plots.
AC_ARG_WITH([cairo], [AS_HELP_STRING([--without-cairo], [build without PNG plots (cairo)])],
  [], [with_cairo=check])
have_cairo=no
AS_IF([test "x$with_cairo" != xno], [
  PKG_CHECK_MODULES([CAIRO], [cairo >= 1.14], [have_cairo=yes],
    [AS_IF([test "x$with_cairo" = xyes],
      [AC_MSG_ERROR([cairo not found: install the Debian package libcairo2-dev])])])])
AS_IF([test $have_cairo = yes], [AC_DEFINE([HAVE_CAIRO], [1], [Define if cairo is available for plots])])
AM_CONDITIONAL([HAVE_CAIRO], [test $have_cairo = yes])

AC_ARG_ENABLE([werror], [AS_HELP_STRING([--enable-werror], [treat compiler warnings as errors])],
  [], [enable_werror=no])
AC_ARG_ENABLE([sanitizers], [AS_HELP_STRING([--enable-sanitizers], [build with AddressSanitizer and UBSan])],
  [], [enable_sanitizers=no])

# Warnings: each flag is probed, so that gcc and clang (and versions of either) get the
# ones they know. A probe compiles with -Werror, which turns clang's "unknown warning
# option" into a failure; gcc accepts any unknown -Wno-X silently, so a -Wno-X flag is
# probed through its positive form.
WARN_CFLAGS=""
for warn_flag in -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wvla -Wpointer-arith \
    -Wformat=2 -Wundef -Wcast-align -Wwrite-strings -Wno-unused-parameter -Wno-format-truncation; do
  warn_probe=`echo "$warn_flag" | sed 's/^-Wno-/-W/'`
  AC_MSG_CHECKING([whether $CC accepts $warn_flag])
  warn_save_CFLAGS=$CFLAGS
  CFLAGS="$CFLAGS -Werror $warn_probe"
  AC_COMPILE_IFELSE([AC_LANG_PROGRAM([], [])],
    [WARN_CFLAGS="$WARN_CFLAGS $warn_flag"; AC_MSG_RESULT([yes])], [AC_MSG_RESULT([no])])
  CFLAGS=$warn_save_CFLAGS
done
AS_IF([test "x$enable_werror" = xyes], [WARN_CFLAGS="$WARN_CFLAGS -Werror"])
# clang builds the fuzz targets (make fuzz); nothing else needs it.
AC_PATH_PROG([CLANG], [clang], [])
AC_SUBST([WARN_CFLAGS])
SAN_CFLAGS=""
SAN_LDFLAGS=""
AS_IF([test "x$enable_sanitizers" = xyes], [
  SAN_CFLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
  SAN_LDFLAGS="-fsanitize=address,undefined"])
AC_SUBST([SAN_CFLAGS])
AC_SUBST([SAN_LDFLAGS])
# The library exports only what its public headers declare with SC_API
# (spincam/export.h): everything else is built hidden.
AC_MSG_CHECKING([whether $CC accepts -fvisibility=hidden])
vis_save_CFLAGS=$CFLAGS
CFLAGS="$CFLAGS -Werror -fvisibility=hidden"
AC_COMPILE_IFELSE([AC_LANG_PROGRAM([[__attribute__((visibility("default"))) int f(void);]], [])],
  [VISIBILITY_CFLAGS=-fvisibility=hidden; AC_MSG_RESULT([yes])],
  [VISIBILITY_CFLAGS=; AC_MSG_RESULT([no])])
CFLAGS=$vis_save_CFLAGS
AC_SUBST([VISIBILITY_CFLAGS])
# A C++ compiler: the test that every public header compiles as C++ (tests/headers_cxx.sh).
AC_PATH_PROGS([CXX_FOR_TESTS], [g++ c++ clang++], [])
AS_IF([test -z "$CXX_FOR_TESTS"],
  [AC_MSG_ERROR([no C++ compiler for the header test: install the Debian package g++ (apt-get install g++) and run configure again])])
AM_CONDITIONAL([HAVE_AVR], [test -n "$AVR_GCC" && test -n "$AVR_OBJCOPY"])
AM_CONDITIONAL([HAVE_SIMAVR], [test -n "$AVR_GCC" && test -n "$AVR_OBJCOPY" && test $have_simavr = yes])

AC_CONFIG_FILES([Makefile spincam.pc])
AC_OUTPUT

AC_MSG_NOTICE([
  spincam $VERSION configured
    compiler:        $CC $CFLAGS
    warnings:        $WARN_CFLAGS
    sanitizers:      $enable_sanitizers
    fuzz targets (make fuzz, clang): ${CLANG:-no}
    fftw3 / fftw3f:  yes (with threads)
    libtiff, gsl, libserialport, cJSON: yes
    PNG plots (cairo): $have_cairo
    AVR firmware (avr-gcc): ${AVR_GCC:-no, firmware and rig simulation tests are skipped}
    simavr:          ${SIMAVR_RUN:-no} (libsimavr for the simulated-board tests: $have_simavr)
    avrdude:         ${AVRDUDE:-no (make flash unavailable)}
    prefix:          $prefix
])
