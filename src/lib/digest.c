/* SHA-256 of a file through nettle (Debian's nettle-dev; the hash GnuTLS itself uses). */
#include <spincam/digest.h>

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include <nettle/sha2.h>

sc_status sc_file_sha256(const char *path, char hex[SC_SHA256_HEX_SIZE], sc_error *err)
{
    hex[0] = '\0';
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot open for its SHA-256: %s", path, strerror(errno));
    struct sha256_ctx ctx;
    sha256_init(&ctx);
    unsigned char buf[1 << 16];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, fp)) > 0)
        sha256_update(&ctx, n, buf);
    int bad = ferror(fp);
    fclose(fp);
    if (bad)
        return sc_error_set(err, SC_ERR_IO, "%s: read error while computing its SHA-256", path);
    unsigned char d[SHA256_DIGEST_SIZE];
    sha256_digest(&ctx, sizeof d, d);
    for (size_t i = 0; i < sizeof d; i++)
        snprintf(hex + 2 * i, 3, "%02x", d[i]);
    return SC_OK;
}
