/* Compiler help for the video solvers' hot loops (not installed). The library builds with
 * -O2, whose "very cheap" vectoriser leaves these loops scalar; the files that hold them
 * ask for -O3 (#pragma below) and their hottest functions get a second, AVX2 + FMA copy
 * chosen at load time (GCC's target_clones on x86-64 Linux). ADMM's loops and FISTA's
 * (the Kamilov prox, the gradient and momentum steps, the shared operator) get the same
 * treatment, so analysis/video.md compares the algorithms, not the compilation. */
#ifndef SPINCAM_HOT_LOOPS_H
#define SPINCAM_HOT_LOOPS_H

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("O3")
#endif

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define SCI_HOT_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define SCI_HOT_CLONES
#endif

#endif
