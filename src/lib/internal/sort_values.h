/* Sorting pixel values (internal to libspincam). */
#ifndef SPINCAM_SORT_VALUES_H
#define SPINCAM_SORT_VALUES_H

#include <stddef.h>

/* Sorts v[0..n) ascending, as gsl_sort does (the same array out: a sorted order of
 * numbers is unique). Values that are all whole numbers in [0, 65535] (the DN of a 16-bit
 * or shallower sensor: every integer frame) are counted instead of compared, O(n + max),
 * ~20x faster than gsl_sort's heapsort on a background's 65536 samples; anything else
 * (fractions, negatives, NaN) is left to gsl_sort. */
void sci_sort_values(double *v, size_t n);

#endif
