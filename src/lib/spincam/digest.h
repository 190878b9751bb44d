/* File digests for the reports' provenance: the SHA-256 of the calibration a report
 * rests on, so that a report names exactly which file it used. */
#ifndef SPINCAM_DIGEST_H
#define SPINCAM_DIGEST_H
#include <spincam/export.h>

#include <spincam/error.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_SHA256_HEX_SIZE 65 /* 64 lower-case hex digits and the terminating NUL */

/* The SHA-256 of the whole file at path, as lower-case hex, into hex (SC_SHA256_HEX_SIZE
 * bytes). SC_ERR_IO naming the file when it cannot be opened or read. */
SC_API sc_status sc_file_sha256(const char *path, char hex[SC_SHA256_HEX_SIZE], sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
