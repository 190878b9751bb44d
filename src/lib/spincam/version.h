/* The libspincam version: at compile time (macros) and at run time (sc_version, the
 * library actually loaded). The numbers follow the package version (configure.ac). */
#ifndef SPINCAM_VERSION_H
#define SPINCAM_VERSION_H

#include <spincam/export.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_VERSION_MAJOR 0
#define SC_VERSION_MINOR 1
#define SC_VERSION_PATCH 0
#define SC_VERSION_STRING "0.1.0"
/* One number that grows with every release: 10000 major + 100 minor + patch. */
#define SC_VERSION_NUMBER (SC_VERSION_MAJOR * 10000 + SC_VERSION_MINOR * 100 + SC_VERSION_PATCH)

/* The loaded library's version, "MAJOR.MINOR.PATCH" (static string). */
SC_API const char *sc_version(void);
/* The loaded library's SC_VERSION_NUMBER: a program built against headers of one version
 * and run with another can tell. */
SC_API int sc_version_number(void);

#ifdef __cplusplus
}
#endif
#endif
