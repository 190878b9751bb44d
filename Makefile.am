# Non-recursive build. Each library module, CLI subcommand and test group adds itself
# in its own fragment (*.am) so that parallel work does not collide in one file.
ACLOCAL_AMFLAGS = -I m4
AM_CPPFLAGS = -D_XOPEN_SOURCE=700 -I$(top_srcdir)/src/lib -I$(top_builddir)
AM_CFLAGS = -std=c11 $(WARN_CFLAGS) $(SAN_CFLAGS)
AM_LDFLAGS = $(SAN_LDFLAGS)
DEP_CFLAGS = $(FFTW3_CFLAGS) $(FFTW3F_CFLAGS) $(TIFF_CFLAGS) $(GSL_CFLAGS) \
	$(SERIALPORT_CFLAGS) $(CJSON_CFLAGS) $(NETTLE_CFLAGS) $(CAIRO_CFLAGS)
DEP_LIBS = $(FFTW3_LIBS) $(FFTW3F_LIBS) $(TIFF_LIBS) $(GSL_LIBS) \
	$(SERIALPORT_LIBS) $(CJSON_LIBS) $(NETTLE_LIBS) $(CAIRO_LIBS) -lpthread -lm

lib_LTLIBRARIES = src/lib/libspincam.la
src_lib_libspincam_la_SOURCES =
src_lib_libspincam_la_CFLAGS = $(AM_CFLAGS) $(DEP_CFLAGS) $(VISIBILITY_CFLAGS)
src_lib_libspincam_la_LIBADD = $(DEP_LIBS)
# Hidden visibility: the dynamic symbol table holds what the public headers declare with
# SC_API, no more (tests/abi_symbols.sh checks it).
src_lib_libspincam_la_LDFLAGS = $(AM_LDFLAGS) -version-info 0:0:0
spincamincludedir = $(includedir)/spincam
spincaminclude_HEADERS =

bin_PROGRAMS = src/spincam
src_spincam_SOURCES =
src_spincam_CFLAGS = $(AM_CFLAGS) $(DEP_CFLAGS)
src_spincam_LDADD = src/lib/libspincam.la $(DEP_LIBS)

pkgconfigdir = $(libdir)/pkgconfig
pkgconfig_DATA = spincam.pc

dist_man_MANS =
EXTRA_DIST = README.md LICENSE .ci/run
CLEANFILES =
DISTCLEANFILES =
noinst_PROGRAMS =

# Tests: C unit tests are check_PROGRAMS; shell tests run through tests/prelude.sh.
check_PROGRAMS =
TESTS =
dist_check_SCRIPTS = tests/prelude.sh
dist_check_DATA = tests/lsan.supp
TEST_EXTENSIONS = .sh
SH_LOG_COMPILER = $(SHELL)
AM_TESTS_ENVIRONMENT = LC_ALL=C; export LC_ALL; \
	SPINCAM=$(abs_top_builddir)/src/spincam; export SPINCAM; \
	top_srcdir=$(abs_top_srcdir); export top_srcdir; \
	top_builddir=$(abs_top_builddir); export top_builddir; \
	SPINCAM_AVR_GCC='$(AVR_GCC)'; export SPINCAM_AVR_GCC; \
	SPINCAM_SIMAVR='$(SIMAVR_RUN)'; export SPINCAM_SIMAVR;
TEST_CFLAGS = $(AM_CFLAGS) $(DEP_CFLAGS) -I$(top_srcdir)/tests
TEST_LDADD = src/lib/libspincam.la $(DEP_LIBS)
# Tests and studies that check internal functions (hidden in the shared library) link the
# library's sources as a convenience library instead, built only for them.
TEST_LDADD_INTERNAL = src/lib/libspincam_internal.la $(DEP_LIBS)

DISTCHECK_CONFIGURE_FLAGS = --enable-werror

# One fragment per area (library modules, its CLI subcommand, its tests, its man pages).
include $(srcdir)/am/core.am
include $(srcdir)/am/simulate.am
include $(srcdir)/am/solve1d.am
include $(srcdir)/am/flicker.am
include $(srcdir)/am/video.am
include $(srcdir)/am/rig.am
include $(srcdir)/am/limits.am
include $(srcdir)/am/harden.am
include $(srcdir)/am/reports.am
include $(srcdir)/am/consistency.am
include $(srcdir)/am/outputs.am
include $(srcdir)/am/analyser.am
include $(srcdir)/am/architectures.am
include $(srcdir)/am/abi.am

# After every fragment: the convenience library holds every library source.
src_lib_libspincam_internal_la_SOURCES = $(src_lib_libspincam_la_SOURCES)
src_lib_libspincam_internal_la_CFLAGS = $(AM_CFLAGS) $(DEP_CFLAGS)
src_lib_libspincam_internal_la_CPPFLAGS = $(src_lib_libspincam_la_CPPFLAGS)
src_lib_libspincam_internal_la_LIBADD = $(DEP_LIBS)
