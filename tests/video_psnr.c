/* video_psnr GOT.tif TRUTH.tif: prints the PSNR (dB, peak = truth maximum) over all pages.
 * video_psnr --static TRUTH.tif: the PSNR of the best static video (every page the truth's
 * temporal mean, the least-squares constant in time): the score of a reconstruction that
 * recovers no motion, the baseline a video reconstruction has to beat.
 * video_psnr --track GOT.tif TRUTH.tif: the mean distance (px) between the frames' bright
 *   centroids (pixels above half the frame's maximum, value-weighted), then the same for
 *   the static video: how well a moving object is followed.
 * video_psnr --profile GOT.tif TRUTH.tif: the correlation coefficient between the light
 *   per frame of GOT and TRUTH (1: the time profile is recovered, 0: none of it).
 * video_psnr --motion GOT.tif TRUTH.tif: the correlation coefficient, over all voxels,
 *   of the motion (each video minus its own temporal mean): 1 for the truth's motion,
 *   0 for a static video.
 * video_psnr --strobe GOT.tif TRUTH.tif: for the truth's lit frames (light above 5 % of
 *   its brightest frame), grouped into runs of consecutive frames (one run per flash):
 *   the share of GOT's light in the lit frames, then the lowest and highest ratio of
 *   GOT's to the truth's light over the runs. A static video scores lit / N. */
#include "video_testlib.h"

#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdio.h>

/* Reads all pages of path into one volume; returns NULL (message printed) on error. */
static float *read_video(const char *path, size_t *pages, size_t *plane, size_t *width)
{
    sc_image *img;
    size_t n;
    sc_error err;
    if (sc_image_read_all(path, NULL, &img, &n, &err)) {
        fprintf(stderr, "video_psnr: %s\n", err.message);
        return NULL;
    }
    size_t s = img[0].width * img[0].height;
    *width = img[0].width;
    float *v = malloc(n * s * sizeof(float));
    for (size_t k = 0; k < n; k++) {
        if (v && img[k].width * img[k].height == s) memcpy(v + k * s, img[k].data, s * sizeof(float));
        else if (v) {
            fprintf(stderr, "video_psnr: %s: page %zu has another size\n", path, k);
            free(v);
            v = NULL;
        }
        sc_image_free(&img[k]);
    }
    free(img);
    if (!v) return NULL;
    *pages = n;
    *plane = s;
    return v;
}

/* Value-weighted centroid of the pixels above half the maximum of one w x h frame. */
static void bright_centroid(const float *f, size_t w, size_t h, double *cx, double *cy)
{
    float mx = 0;
    for (size_t i = 0; i < w * h; i++) mx = f[i] > mx ? f[i] : mx;
    double sw = 0, sx = 0, sy = 0;
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            float v = f[y * w + x];
            if (!(v > 0.5f * mx)) continue;
            sw += v, sx += v * (double)x, sy += v * (double)y;
        }
    *cx = sw > 0 ? sx / sw : 0.5 * (double)w;
    *cy = sw > 0 ? sy / sw : 0.5 * (double)h;
}

static double track_error(const float *got, const float *truth, size_t n, size_t w, size_t h)
{
    double sum = 0;
    for (size_t k = 0; k < n; k++) {
        double ax, ay, bx, by;
        bright_centroid(got + k * w * h, w, h, &ax, &ay);
        bright_centroid(truth + k * w * h, w, h, &bx, &by);
        sum += hypot(ax - bx, ay - by);
    }
    return sum / (double)n;
}

static double profile_correlation(const float *got, const float *truth, size_t n, size_t s)
{
    double *a = calloc(n, sizeof(double)), *b = calloc(n, sizeof(double));
    for (size_t k = 0; k < n; k++)
        for (size_t i = 0; i < s; i++) a[k] += got[k * s + i], b[k] += truth[k * s + i];
    double r = n > 1 ? gsl_stats_correlation(a, 1, b, 1, n) : 0;
    free(a), free(b);
    return isfinite(r) ? r : 0; /* a constant profile correlates with nothing */
}

static void strobe_frames(const float *got, const float *truth, size_t n, size_t s)
{
    double *a = calloc(n, sizeof(double)), *b = calloc(n, sizeof(double)), peak = 0, total = 0, lit = 0;
    for (size_t k = 0; k < n; k++) {
        for (size_t i = 0; i < s; i++) a[k] += got[k * s + i], b[k] += truth[k * s + i];
        peak = fmax(peak, b[k]);
        total += a[k];
    }
    double lo = INFINITY, hi = 0;
    for (size_t k = 0; k < n;) {
        if (!(b[k] > 0.05 * peak)) {
            k++;
            continue;
        }
        double ga = 0, gb = 0;
        for (; k < n && b[k] > 0.05 * peak; k++) ga += a[k], gb += b[k];
        lit += ga;
        lo = fmin(lo, ga / gb), hi = fmax(hi, ga / gb);
    }
    printf("%.3f %.3f %.3f\n", total > 0 ? lit / total : 0, isfinite(lo) ? lo : 0, hi);
    free(a), free(b);
}

/* the truth's temporal mean in every page */
static float *static_video(const float *truth, size_t n, size_t s)
{
    float *v = calloc(n * s, sizeof(float));
    if (!v) return NULL;
    for (size_t i = 0; i < s; i++) {
        double m = 0;
        for (size_t k = 0; k < n; k++) m += truth[k * s + i];
        for (size_t k = 0; k < n; k++) v[k * s + i] = (float)(m / (double)n);
    }
    return v;
}

int main(int argc, char **argv)
{
    if (argc == 4 && (strcmp(argv[1], "--track") == 0 || strcmp(argv[1], "--profile") == 0 ||
                      strcmp(argv[1], "--motion") == 0 || strcmp(argv[1], "--strobe") == 0)) {
        size_t na, sa, nb, sb, w, h;
        float *va = read_video(argv[2], &na, &sa, &w), *vb = read_video(argv[3], &nb, &sb, &w);
        if (!va || !vb || na != nb || sa != sb) {
            fprintf(stderr, "video_psnr: cannot compare %s with %s\n", argv[2], argv[3]);
            return 1;
        }
        if (strcmp(argv[1], "--profile") == 0) {
            printf("%.3f\n", profile_correlation(va, vb, nb, sb));
        } else if (strcmp(argv[1], "--motion") == 0) {
            printf("%.3f\n", vt_motion_corr(va, vb, nb, sb));
        } else if (strcmp(argv[1], "--strobe") == 0) {
            strobe_frames(va, vb, nb, sb);
        } else {
            h = sb / w;
            float *st = static_video(vb, nb, sb);
            printf("%.3f %.3f\n", track_error(va, vb, nb, w, h), track_error(st, vb, nb, w, h));
            free(st);
        }
        free(va), free(vb);
        return 0;
    }
    if (argc != 3) {
        fprintf(stderr, "usage: video_psnr GOT.tif TRUTH.tif | video_psnr --static TRUTH.tif |\n"
                        "       video_psnr --track|--profile|--motion|--strobe GOT.tif TRUTH.tif\n");
        return 2;
    }
    size_t nb, sb;
    size_t w;
    float *vb = read_video(argv[2], &nb, &sb, &w);
    if (!vb) return 1;
    float *va;
    if (strcmp(argv[1], "--static") == 0) {
        va = static_video(vb, nb, sb);
        if (!va) return 1;
    } else {
        size_t na, sa;
        va = read_video(argv[1], &na, &sa, &w);
        if (!va) return 1;
        if (na != nb || sa != sb) {
            fprintf(stderr, "video_psnr: %zu vs %zu pages or sizes differ\n", na, nb);
            return 1;
        }
    }
    printf("%.3f\n", vt_psnr(va, vb, nb * sb));
    free(va), free(vb);
    return 0;
}
