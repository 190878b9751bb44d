# Every public header is self-contained and C++-safe: each compiles alone as C11 and as
# C++ (g++), and a C++ program using its declarations links against libspincam (which
# needs extern "C" in the header: without it g++ looks for mangled names).
. "$top_srcdir/tests/prelude.sh"
: "${SPINCAM_CC:?}" "${SPINCAM_CXX:?}"
n=0
for h in "$top_srcdir"/src/lib/spincam/*.h; do
    name=spincam/$(basename "$h")
    printf '#include <%s>\n#include <%s>\nint main(void) { return 0; }\n' "$name" "$name" >"$tmp/one.c"
    # shellcheck disable=SC2086
    $SPINCAM_CC -std=c11 -Wall -Wextra -Werror -fsyntax-only $SPINCAM_HEADER_CFLAGS "$tmp/one.c" 2>"$tmp/err" ||
        { cat "$tmp/err" >&2; fail "$name does not compile alone as C"; }
    cp "$tmp/one.c" "$tmp/one.cc"
    # shellcheck disable=SC2086
    $SPINCAM_CXX -std=c++11 -Wall -Wextra -Werror -fsyntax-only $SPINCAM_HEADER_CFLAGS "$tmp/one.cc" 2>"$tmp/err" ||
        { cat "$tmp/err" >&2; fail "$name does not compile as C++"; }
    grep -q 'extern "C"' "$h" || [ "$(basename "$h")" = export.h ] || fail "$name has no extern \"C\" block"
    n=$((n + 1))
done
[ $n -ge 20 ] || fail "only $n public headers found"
# All of them in one translation unit, C and C++: no two headers define the same name
# (scene.h and spectrum.h once both defined struct sc_light_spectrum).
for h in "$top_srcdir"/src/lib/spincam/*.h; do printf '#include <spincam/%s>\n' "$(basename "$h")"; done >"$tmp/all.c"
echo 'int main(void) { return 0; }' >>"$tmp/all.c"
cp "$tmp/all.c" "$tmp/all.cc"
# shellcheck disable=SC2086
$SPINCAM_CC -std=c11 -Wall -Wextra -Werror -fsyntax-only $SPINCAM_HEADER_CFLAGS "$tmp/all.c" 2>"$tmp/err" ||
    { cat "$tmp/err" >&2; fail "the public headers do not compile together as C"; }
# shellcheck disable=SC2086
$SPINCAM_CXX -std=c++11 -Wall -Wextra -Werror -fsyntax-only $SPINCAM_HEADER_CFLAGS "$tmp/all.cc" 2>"$tmp/err" ||
    { cat "$tmp/err" >&2; fail "the public headers do not compile together as C++"; }
# Linked from C++: the image and analyser calls resolve to libspincam's C symbols.
cat >"$tmp/use.cc" <<'CC'
#include <spincam/analyser.h>
#include <spincam/image.h>
#include <spincam/version.h>
int main() {
    sc_image img = sc_image();
    sc_error err;
    if (sc_image_alloc(&img, 4, 4, &err) != SC_OK) return 1;
    sc_image_free(&img);
    sc_analyser_options o;
    sc_analyser_options_init(&o);
    return sc_version()[0] ? 0 : 1;
}
CC
lib="$top_builddir/src/lib/.libs"
# shellcheck disable=SC2086
$SPINCAM_CXX -std=c++11 $SPINCAM_HEADER_CFLAGS "$tmp/use.cc" -L"$lib" -lspincam -o "$tmp/use" 2>"$tmp/err" ||
    { cat "$tmp/err" >&2; fail "a C++ program does not link against libspincam"; }
# In the sanitizer build the library pulls in ASan's runtime after the program's own
# libraries: allowed for this one program (it is not instrumented itself).
LD_LIBRARY_PATH="$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" \
    ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0" "$tmp/use" || fail "the C++ program failed"
echo "$n public headers: C11 and C++ alone and together, C++ link: ok"
