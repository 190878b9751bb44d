/* SC_API marks what libspincam exports: the library is built with hidden visibility
 * (-fvisibility=hidden), so a function or variable is part of its ABI only when a public
 * header declares it with SC_API. Internal functions stay out of the dynamic symbol table
 * and may change with any release. */
#ifndef SPINCAM_EXPORT_H
#define SPINCAM_EXPORT_H

#if defined(__GNUC__) || defined(__clang__)
#define SC_API __attribute__((visibility("default")))
#else
#define SC_API
#endif

#endif
