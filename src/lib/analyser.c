/* The analyser's life: options, presets, checks at creation, the pool of spectrum
 * contexts its runs share. The per-frame work is analyser_run.c's. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <spincam/analyser.h>

#include "internal/analyser_internal.h"

/* Relative uncertainties of the time base above this are not a measurement. */
#define MAX_RELATIVE_UNCERTAINTY 0.5

static const char *const accuracy_names[] = {[SC_ACCURACY_BALANCED] = "balanced", [SC_ACCURACY_FAST] = "fast",
                                             [SC_ACCURACY_BEST] = "best"};

const char *sc_accuracy_name(sc_accuracy a)
{
    return (unsigned)a < sizeof accuracy_names / sizeof accuracy_names[0] ? accuracy_names[a] : "?";
}

sc_status sc_accuracy_parse(const char *text, sc_accuracy *out, sc_error *err)
{
    static const sc_accuracy order[] = {SC_ACCURACY_FAST, SC_ACCURACY_BALANCED, SC_ACCURACY_BEST};
    for (size_t i = 0; i < sizeof order / sizeof order[0]; i++)
        if (!strcmp(text, accuracy_names[order[i]])) {
            *out = order[i];
            return SC_OK;
        }
    return sc_error_set(err, SC_ERR_INVALID, "'%s': expected fast, balanced or best", text);
}

void sc_analyser_options_init(sc_analyser_options *o)
{
    memset(o, 0, sizeof *o);
    o->rotation.direction = SC_CCW;
    o->accuracy = SC_ACCURACY_BALANCED;
    o->method = SC_METHOD_TV;
    o->rpm_uncertainty = SC_RPM_UNCERTAINTY_DEFAULT;
    o->exposure_uncertainty = SC_EXPOSURE_UNCERTAINTY_DEFAULT;
}

/* The presets (analysis/accuracy-time.md, fixture scenes bright to dim): tv is the most
 * accurate method on square-wave flicker and close to direct on a sine; its accuracy
 * stops changing after ~30 iterations, and more samples than one per pixel of arc (auto)
 * add time, not accuracy; fast's 512 samples lower the resolvable limit to what they
 * carry. An explicit method or sample count wins over the preset. */
static void apply_accuracy(const sc_analyser_options *o, sc_recover_options *ro)
{
    static const struct {
        size_t samples, iterations;
        double tolerance;
    } preset[] = {[SC_ACCURACY_BALANCED] = {0, 100, 1e-5}, [SC_ACCURACY_FAST] = {512, 30, 1e-4},
                  [SC_ACCURACY_BEST] = {0, 1000, 1e-7}};
    sc_recover_options_init(ro);
    ro->method = o->method_given ? o->method : SC_METHOD_TV;
    ro->samples = o->samples ? o->samples : preset[o->accuracy].samples;
    ro->max_iterations = preset[o->accuracy].iterations;
    ro->tolerance = preset[o->accuracy].tolerance;
    ro->start_angle_given = o->start_angle_given;
    ro->max_memory_bytes = o->max_memory_bytes;
}

static sc_status check_options(const sc_analyser_options *o, sc_error *err)
{
    sc_status st = sc_rotation_check(&o->rotation, err);
    if (st)
        return st;
    if ((unsigned)o->accuracy >= sizeof accuracy_names / sizeof accuracy_names[0])
        return sc_error_set(err, SC_ERR_INVALID, "accuracy %d: expected fast, balanced or best", (int)o->accuracy);
    if (o->method_given && o->method != SC_METHOD_DIRECT && o->method != SC_METHOD_WIENER &&
        o->method != SC_METHOD_TV)
        return sc_error_set(err, SC_ERR_INVALID, "method %d: expected direct, wiener or tv", (int)o->method);
    if (!(o->rpm_uncertainty >= 0 && o->rpm_uncertainty <= MAX_RELATIVE_UNCERTAINTY) ||
        !(o->exposure_uncertainty >= 0 && o->exposure_uncertainty <= MAX_RELATIVE_UNCERTAINTY))
        return sc_error_set(err, SC_ERR_INVALID, "the rpm and exposure uncertainties (%g, %g) must be from 0 "
                            "to %g", o->rpm_uncertainty, o->exposure_uncertainty, MAX_RELATIVE_UNCERTAINTY);
    if (o->source_count && !o->sources)
        return sc_error_set(err, SC_ERR_INVALID, "%zu sources announced, none given", o->source_count);
    for (size_t i = 0; i < o->source_count; i++)
        if (!isfinite(o->sources[i].x) || !isfinite(o->sources[i].y))
            return sc_error_set(err, SC_ERR_INVALID, "source %zu: its position is not finite", i);
    if (o->reference_given && (!isfinite(o->reference.x) || !isfinite(o->reference.y) ||
                               !(o->reference_hz > 0) || !isfinite(o->reference_hz)))
        return sc_error_set(err, SC_ERR_INVALID, "the reference source needs a finite position and a positive "
                            "frequency");
    return SC_OK;
}

sc_status sc_analyser_new(const sc_calibration *cal, const sc_analyser_options *opts, sc_analyser **out,
                          sc_error *err)
{
    *out = NULL;
    if (!cal || cal->count == 0 || !cal->psfs)
        return sc_error_set(err, SC_ERR_INVALID, "no calibration");
    if (!opts)
        return sc_error_set(err, SC_ERR_INVALID, "no analyser options");
    sc_status st = check_options(opts, err);
    if (st)
        return st;
    for (size_t i = 0; i < cal->count; i++) {
        char where[4200];
        snprintf(where, sizeof where, "%s: sources[%zu]", opts->calibration_name ? opts->calibration_name
                                                                                : "calibration", i);
        if ((st = sc_psf_check_geometry(&cal->psfs[i], where, err)))
            return st;
    }
    sc_analyser *an = calloc(1, sizeof *an);
    if (!an)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    pthread_mutex_init(&an->pool_lock, NULL);
    an->cal = cal;
    an->opts = *opts;
    const char *name = opts->calibration_name ? opts->calibration_name : "the calibration";
    an->calibration_name = strdup(name);
    an->sources = opts->source_count ? malloc(opts->source_count * sizeof *an->sources) : NULL;
    if (!an->calibration_name || (opts->source_count && !an->sources)) {
        sc_analyser_free(an);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    if (opts->source_count)
        memcpy(an->sources, opts->sources, opts->source_count * sizeof *an->sources);
    an->opts.sources = an->sources;
    an->opts.calibration_name = an->calibration_name;
    if (!opts->start_angle_given)
        an->opts.rotation.start_angle_deg = 0;
    apply_accuracy(opts, &an->recover);
    sc_flicker_options_init(&an->flicker);
    an->flicker.exposure_s = opts->rotation.exposure_s;
    an->flicker.rpm_uncertainty = opts->rpm_uncertainty;
    an->flicker.exposure_uncertainty = opts->exposure_uncertainty;
    if ((st = analyser_check_calibration(cal, name, &an->notes, err)) ||
        (st = sc_analyser_check_sweep(cal, &an->opts.rotation, err))) {
        sc_analyser_free(an);
        return st;
    }
    *out = an;
    return SC_OK;
}

const sc_notes *sc_analyser_notes(const sc_analyser *an)
{
    return &an->notes;
}

const sc_recover_options *sc_analyser_recover_options(const sc_analyser *an)
{
    return &an->recover;
}

static void slot_free(analyser_slot *slot)
{
    if (!slot)
        return;
    sc_spectrum_context_free(slot->ctx);
    sci_kernel_cache_free(&slot->kernels);
    free(slot);
}

sc_status analyser_slot_take(sc_analyser *an, analyser_slot **slot, sc_error *err)
{
    pthread_mutex_lock(&an->pool_lock);
    *slot = an->pool_count ? an->pool[--an->pool_count] : NULL;
    pthread_mutex_unlock(&an->pool_lock);
    if (*slot)
        return SC_OK;
    if (!(*slot = calloc(1, sizeof **slot)))
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    sc_status st = sc_spectrum_context_new(&(*slot)->ctx, err);
    if (st) {
        free(*slot);
        *slot = NULL;
    }
    return st;
}

void analyser_slot_give(sc_analyser *an, analyser_slot *slot)
{
    pthread_mutex_lock(&an->pool_lock);
    if (an->pool_count == an->pool_cap) {
        size_t cap = an->pool_cap ? 2 * an->pool_cap : 4;
        analyser_slot **p = realloc(an->pool, cap * sizeof *p);
        if (p) {
            an->pool = p;
            an->pool_cap = cap;
        }
    }
    if (an->pool_count < an->pool_cap) {
        an->pool[an->pool_count++] = slot;
        slot = NULL;
    }
    pthread_mutex_unlock(&an->pool_lock);
    slot_free(slot); /* no room to keep it (out of memory): plans and rows are remade */
}

void sc_analyser_free(sc_analyser *an)
{
    if (!an)
        return;
    for (size_t i = 0; i < an->pool_count; i++)
        slot_free(an->pool[i]);
    free(an->pool);
    pthread_mutex_destroy(&an->pool_lock);
    sc_notes_free(&an->notes);
    free(an->sources);
    free(an->calibration_name);
    free(an);
}
