/* Minimal assertions for the C unit tests: each failed check prints where and why and
 * the test exits non-zero at the end; automake's harness collects the result. */
#ifndef SPINCAM_TESTUTIL_H
#define SPINCAM_TESTUTIL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int test_failures = 0;
static int test_checks = 0;

#define CHECK(cond, ...)                                                                \
    do {                                                                                \
        test_checks++;                                                                  \
        if (!(cond)) {                                                                  \
            test_failures++;                                                            \
            fprintf(stderr, "%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond);    \
            fprintf(stderr, __VA_ARGS__);                                               \
            fputc('\n', stderr);                                                        \
        }                                                                               \
    } while (0)

/* |got - want| <= tol */
#define CHECK_NEAR(got, want, tol, what)                                                \
    do {                                                                                \
        double g_ = (got), w_ = (want), t_ = (tol);                                     \
        CHECK(isfinite(g_) && fabs(g_ - w_) <= t_, "%s: got %.12g, want %.12g +- %.3g", \
              (what), g_, w_, t_);                                                      \
    } while (0)

#define CHECK_CONTAINS(haystack, needle)                                                \
    CHECK(strstr((haystack), (needle)) != NULL, "'%s' does not contain '%s'", (haystack), (needle))

static inline int test_report(const char *name)
{
    fprintf(stderr, "%s: %d checks, %d failed\n", name, test_checks, test_failures);
    /* A test that checked nothing proves nothing: it fails. */
    if (test_checks == 0)
        fprintf(stderr, "%s: no check ran\n", name);
    return test_failures || test_checks == 0 ? 1 : 0;
}

#endif
