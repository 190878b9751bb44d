#include <spincam/error.h>

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sc_status sc_error_set(sc_error *err, sc_status status, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
        err->status = status;
    }
    return status;
}

void sc_error_prefix(sc_error *err, const char *fmt, ...)
{
    if (!err)
        return;
    char prefix[SC_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(prefix, sizeof prefix, fmt, ap);
    va_end(ap);
    char joined[SC_ERROR_MESSAGE_MAX];
    snprintf(joined, sizeof joined, "%s: %s", prefix, err->message);
    memcpy(err->message, joined, sizeof joined);
}

void sc_error_clear(sc_error *err)
{
    if (err) {
        err->status = SC_OK;
        err->message[0] = '\0';
    }
}

const char *sc_status_string(sc_status status)
{
    switch (status) {
    case SC_OK: return "success";
    case SC_ERR_IO: return "I/O error";
    case SC_ERR_FORMAT: return "bad file format";
    case SC_ERR_INVALID: return "invalid value";
    case SC_ERR_NOMEM: return "out of memory";
    case SC_ERR_LIMIT: return "size limit exceeded";
    case SC_ERR_NODATA: return "nothing to analyse";
    case SC_ERR_UNSUPPORTED: return "unsupported";
    case SC_ERR_NUMERIC: return "numerical failure";
    }
    return "unknown status";
}

sc_status sc_notes_add(sc_notes *notes, const char *fmt, ...)
{
    char buf[SC_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    char **items = realloc(notes->items, (notes->count + 1) * sizeof *items);
    if (!items)
        return SC_ERR_NOMEM;
    notes->items = items;
    items[notes->count] = strdup(buf);
    if (!items[notes->count])
        return SC_ERR_NOMEM;
    notes->count++;
    return SC_OK;
}

void sc_notes_free(sc_notes *notes)
{
    for (size_t i = 0; i < notes->count; i++)
        free(notes->items[i]);
    free(notes->items);
    notes->items = NULL;
    notes->count = 0;
}
