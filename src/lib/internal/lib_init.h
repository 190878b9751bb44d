/* Internal: the library's one-time set-up and the FFTW planner lock. */
#ifndef SPINCAM_LIB_INIT_H
#define SPINCAM_LIB_INIT_H

/* Once per process (pthread_once), before the first plan or GSL call: makes both FFTW
 * planners thread-safe, starts fftwf's threads, and turns GSL's abort-on-error handler
 * off (libspincam checks every GSL status it gets). Cheap after the first call. */
void sci_lib_init(void);
/* True when fftwf_init_threads succeeded (multi-threaded float plans are possible). */
int sci_lib_fftwf_threads(void);
/* Every FFTW plan, float or double, is made and destroyed under this lock (it runs
 * sci_lib_init first): the planner is process-wide, and fftwf_plan_with_nthreads is a
 * global setting the video operator changes around its plans. */
void sci_fftw_lock(void);
void sci_fftw_unlock(void);

#endif
