/* The version: the header's macros, the loaded library's answer and the package's version
 * (config.h, from configure.ac) are the same. */
#include "config.h"

#include <spincam/version.h>

#include "testutil.h"

int main(void)
{
    char want[32];
    snprintf(want, sizeof want, "%d.%d.%d", SC_VERSION_MAJOR, SC_VERSION_MINOR, SC_VERSION_PATCH);
    CHECK(!strcmp(want, SC_VERSION_STRING), "macros %s, SC_VERSION_STRING %s", want, SC_VERSION_STRING);
    CHECK(!strcmp(sc_version(), PACKAGE_VERSION), "sc_version() %s, package %s", sc_version(), PACKAGE_VERSION);
    CHECK(!strcmp(sc_version(), SC_VERSION_STRING), "sc_version() %s, header %s", sc_version(), SC_VERSION_STRING);
    CHECK(sc_version_number() == SC_VERSION_NUMBER, "sc_version_number() %d, header %d", sc_version_number(),
          SC_VERSION_NUMBER);
    return test_report("test_version");
}
