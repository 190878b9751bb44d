/* One-time set-up of the libraries libspincam builds on (see lib_init.h). Setting GSL's
 * error handler once, here, replaces swapping it around each call, which raced with other
 * threads doing the same. */
#include "internal/lib_init.h"

#include <fftw3.h>
#include <gsl/gsl_errno.h>
#include <pthread.h>

static pthread_once_t init_once = PTHREAD_ONCE_INIT;
static pthread_mutex_t planner_mutex = PTHREAD_MUTEX_INITIALIZER;
static int fftwf_threads_ok;

static void init(void)
{
    fftw_make_planner_thread_safe();
    fftwf_make_planner_thread_safe();
    fftwf_threads_ok = fftwf_init_threads();
    gsl_set_error_handler_off();
}

void sci_lib_init(void)
{
    pthread_once(&init_once, init);
}

int sci_lib_fftwf_threads(void)
{
    sci_lib_init();
    return fftwf_threads_ok;
}

void sci_fftw_lock(void)
{
    sci_lib_init();
    pthread_mutex_lock(&planner_mutex);
}

void sci_fftw_unlock(void)
{
    pthread_mutex_unlock(&planner_mutex);
}
