/* The version the library was built as. */
#include "config.h"

#include <spincam/version.h>

/* The header's numbers and the package's must agree: configure.ac's version is the one
 * released. */
_Static_assert(sizeof PACKAGE_VERSION == sizeof SC_VERSION_STRING, "spincam/version.h is not the package version");

const char *sc_version(void)
{
    return SC_VERSION_STRING;
}

int sc_version_number(void)
{
    return SC_VERSION_NUMBER;
}
