/* An exact counting sort for integer pixel values, gsl_sort otherwise. */
#include "internal/sort_values.h"

#include <gsl/gsl_sort.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

/* The largest value counted: a 16-bit sensor's full scale. */
#define COUNT_MAX 65535.0
/* Below this many values a comparison sort is as fast. */
#define COUNT_MIN_VALUES 1024

void sci_sort_values(double *v, size_t n)
{
    double top = 0;
    int whole = n >= COUNT_MIN_VALUES;
    /* signbit: -0.0 would come back as 0.0, a different double */
    for (size_t i = 0; i < n && whole; i++) {
        whole = v[i] >= 0 && v[i] <= COUNT_MAX && v[i] == floor(v[i]) && !signbit(v[i]);
        top = v[i] > top ? v[i] : top;
    }
    uint32_t *count = whole && n <= UINT32_MAX ? calloc((size_t)top + 1, sizeof *count) : NULL;
    if (!count) {
        gsl_sort(v, 1, n);
        return;
    }
    for (size_t i = 0; i < n; i++)
        count[(size_t)v[i]]++;
    size_t k = 0;
    for (size_t level = 0; level <= (size_t)top; level++)
        for (uint32_t c = 0; c < count[level]; c++)
            v[k++] = (double)level;
    free(count);
}
