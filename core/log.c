#include "log.h"

#include <pthread.h>
#include <stdarg.h>
#include <time.h>
#include <unistd.h>

static jm_log_level g_level = JM_LOG_INFO;

void jm_log_set_level(jm_log_level level) { g_level = level; }

static void (*g_warn_hook)(void *, const char *);
static void *g_warn_user;
static pthread_mutex_t g_warn_mu = PTHREAD_MUTEX_INITIALIZER; /* warnings come from the frame workers too */

void jm_log_set_warn_hook(void (*fn)(void *user, const char *text), void *user)
{
    g_warn_hook = fn;
    g_warn_user = user;
}

static FILE *stream(void) { return stderr; }

void jm_log(jm_log_level level, const char *fmt, ...)
{
    static const char *prefix[] = {"error: ", "warning: ", "", "debug: "};
    if (level > g_level && !(level == JM_LOG_WARN && g_warn_hook)) return;
    char text[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (level == JM_LOG_WARN && g_warn_hook) {
        pthread_mutex_lock(&g_warn_mu);
        g_warn_hook(g_warn_user, text);
        pthread_mutex_unlock(&g_warn_mu);
    }
    if (level <= g_level) fprintf(stream(), "jolimas: %s%s\n", prefix[level], text);
}

double jm_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void jm_progress_begin(jm_progress *p, const char *label, long total)
{
    p->label = label;
    p->total = total > 0 ? total : 1;
    p->done = 0;
    p->t0 = jm_now();
    p->last_print = 0;
    p->tty = isatty(fileno(stream()));
    p->last_decile = 0;
}

static void draw(jm_progress *p, int final)
{
    double el = jm_now() - p->t0;
    double eta = p->done > 0 ? el * (double)(p->total - p->done) / (double)p->done : 0;
    int pct = (int)(100 * p->done / p->total);
    FILE *f = stream();
    if (p->tty) {
        char bar[31];
        int fill = (int)(30 * p->done / p->total);
        for (int i = 0; i < 30; i++) bar[i] = i < fill ? '#' : '.';
        bar[30] = '\0';
        fprintf(f, "\r%-9s [%s] %3d%% %ld/%ld  %.1fs elapsed, ETA %.1fs%s", p->label, bar, pct,
                p->done, p->total, el, eta, final ? "\n" : "");
    } else {
        fprintf(f, "jolimas: %s: %ld/%ld (%d%%), %.1fs elapsed, ETA %.1fs\n", p->label, p->done,
                p->total, pct, el, eta);
    }
    fflush(f);
}

void jm_progress_step(jm_progress *p)
{
    p->done++;
    if (g_level < JM_LOG_INFO) return;
    if (p->tty) {
        double t = jm_now();
        if (t - p->last_print > 0.1 || p->done == p->total) {
            p->last_print = t;
            draw(p, 0);
        }
    } else {
        int dec = (int)(10 * p->done / p->total);
        if (dec > p->last_decile && p->done < p->total) {
            p->last_decile = dec;
            draw(p, 0);
        }
    }
}

void jm_progress_end(jm_progress *p)
{
    if (g_level < JM_LOG_INFO) return;
    p->done = p->total;
    draw(p, 1);
}
