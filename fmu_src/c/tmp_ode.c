/*
 * tmp_ode.c -- Dormand-Prince 5(4) with error control, dense output and event location.
 *
 * The coefficients are those of the method (Dormand & Prince, J. Comp. Appl. Math. 6, 1980) and
 * of its continuous extension (Hairer, Norsett & Wanner, Solving ODEs I, 2nd ed., sec. II.6).
 * Step size control: the standard controller h_new = h * 0.9 err^(-1/5), limited to [0.2, 5],
 * and never growing right after a rejection.
 */
#include "tmp_ode.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* nodes */
#define C2 (1.0 / 5.0)
#define C3 (3.0 / 10.0)
#define C4 (4.0 / 5.0)
#define C5 (8.0 / 9.0)
/* stage coefficients */
#define A21 (1.0 / 5.0)
#define A31 (3.0 / 40.0)
#define A32 (9.0 / 40.0)
#define A41 (44.0 / 45.0)
#define A42 (-56.0 / 15.0)
#define A43 (32.0 / 9.0)
#define A51 (19372.0 / 6561.0)
#define A52 (-25360.0 / 2187.0)
#define A53 (64448.0 / 6561.0)
#define A54 (-212.0 / 729.0)
#define A61 (9017.0 / 3168.0)
#define A62 (-355.0 / 33.0)
#define A63 (46732.0 / 5247.0)
#define A64 (49.0 / 176.0)
#define A65 (-5103.0 / 18656.0)
#define A71 (35.0 / 384.0)
#define A73 (500.0 / 1113.0)
#define A74 (125.0 / 192.0)
#define A75 (-2187.0 / 6784.0)
#define A76 (11.0 / 84.0)
/* error estimate: fifth- minus fourth-order weights */
#define E1 (71.0 / 57600.0)
#define E3 (-71.0 / 16695.0)
#define E4 (71.0 / 1920.0)
#define E5 (-17253.0 / 339200.0)
#define E6 (22.0 / 525.0)
#define E7 (-1.0 / 40.0)
/* continuous extension */
#define D1 (-12715105075.0 / 11282082432.0)
#define D3 (87487479700.0 / 32700410799.0)
#define D4 (-10690763975.0 / 1880347072.0)
#define D5 (701980252875.0 / 199316789632.0)
#define D6 (-1453857185.0 / 822651844.0)
#define D7 (69997945.0 / 29380423.0)

#define SAFETY 0.9
#define FAC_MIN 0.2
#define FAC_MAX 5.0
#define DEFAULT_MAX_STEPS 100000L

tmp_ode_options tmp_ode_default_options(void) {
    tmp_ode_options o;
    o.rtol = 1e-10;
    o.atol = 1e-12;
    o.h_max = 0.0;
    o.max_steps = DEFAULT_MAX_STEPS;
    return o;
}

void tmp_ode_start(tmp_ode *s, int n, double t, const double *x) {
    memset(s, 0, sizeof *s);
    s->n = n;
    tmp_ode_restart(s, t, x);
}

void tmp_ode_restart(tmp_ode *s, double t, const double *x) {
    s->t = t;
    for (int i = 0; i < s->n; i++) s->x[i] = x[i];
    s->have_f = 0;
    s->have_dense = 0;
    s->rejected_last = 0;
}

static int all_finite(int n, const double *v) {
    for (int i = 0; i < n; i++) {
        if (!isfinite(v[i])) return 0;
    }
    return 1;
}

static int eval(tmp_ode *s, tmp_ode_rhs f, void *ctx, double t, const double *x, double *dx) {
    s->n_rhs++;
    if (f(ctx, t, x, dx) != 0) return 1;
    return all_finite(s->n, dx) ? 0 : 1;
}

/* RMS norm of v scaled by atol + rtol |x|. */
static double scaled_norm(int n, const double *v, const double *x, const tmp_ode_options *o) {
    double sum = 0.0;
    for (int i = 0; i < n; i++) {
        const double sk = o->atol + o->rtol * fabs(x[i]);
        const double r = v[i] / sk;
        sum += r * r;
    }
    return sqrt(sum / n);
}

/* Hairer's initial step heuristic for a method of order 5. */
static double initial_step(tmp_ode *s, tmp_ode_rhs f, void *ctx, const tmp_ode_options *o) {
    double x1[TMP_ODE_MAX_DIM], f1[TMP_ODE_MAX_DIM], df[TMP_ODE_MAX_DIM];
    const int n = s->n;
    const double d0 = scaled_norm(n, s->x, s->x, o);
    const double d1 = scaled_norm(n, s->f0, s->x, o);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    double d2, h1;
    for (int i = 0; i < n; i++) x1[i] = s->x[i] + h0 * s->f0[i];
    if (eval(s, f, ctx, s->t + h0, x1, f1) != 0) return h0 * 1e-3;
    for (int i = 0; i < n; i++) df[i] = f1[i] - s->f0[i];
    d2 = scaled_norm(n, df, s->x, o) / h0;
    h1 = (fmax(d1, d2) <= 1e-15) ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), 0.2);
    return fmin(100.0 * h0, h1);
}

int tmp_ode_step(tmp_ode *s, tmp_ode_rhs f, void *ctx, const tmp_ode_options *o, double t_limit) {
    const int n = s->n;
    double k2[TMP_ODE_MAX_DIM], k3[TMP_ODE_MAX_DIM], k4[TMP_ODE_MAX_DIM], k5[TMP_ODE_MAX_DIM],
        k6[TMP_ODE_MAX_DIM], k7[TMP_ODE_MAX_DIM], y[TMP_ODE_MAX_DIM], y1[TMP_ODE_MAX_DIM], err[TMP_ODE_MAX_DIM];
    const double *k1 = s->f0;
    const long max_attempts = o->max_steps > 0 ? o->max_steps : DEFAULT_MAX_STEPS;

    if (!s->have_f) {
        if (eval(s, f, ctx, s->t, s->x, s->f0) != 0) return 2;
        s->have_f = 1;
    }
    if (!(s->h > 0.0)) s->h = initial_step(s, f, ctx, o);

    for (long attempt = 0; attempt < max_attempts; attempt++) {
        const double h_guess = (o->h_max > 0.0 && s->h > o->h_max) ? o->h_max : s->h;
        double h = h_guess, e, fac;
        int clipped = 0, failed;
        if (s->t + h >= t_limit) {
            h = t_limit - s->t;
            clipped = 1;
        }
        if (!(h > 16.0 * DBL_EPSILON * fmax(fabs(s->t), 1e-300))) {
            if (clipped && h > 0.0) {
                /* The remaining interval is below the resolution of t: step onto t_limit. */
                s->t = t_limit;
                return 0;
            }
            return 1;
        }

        for (int i = 0; i < n; i++) y[i] = s->x[i] + h * (A21 * k1[i]);
        failed = eval(s, f, ctx, s->t + C2 * h, y, k2);
        if (!failed) {
            for (int i = 0; i < n; i++) y[i] = s->x[i] + h * (A31 * k1[i] + A32 * k2[i]);
            failed = eval(s, f, ctx, s->t + C3 * h, y, k3);
        }
        if (!failed) {
            for (int i = 0; i < n; i++) y[i] = s->x[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            failed = eval(s, f, ctx, s->t + C4 * h, y, k4);
        }
        if (!failed) {
            for (int i = 0; i < n; i++)
                y[i] = s->x[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            failed = eval(s, f, ctx, s->t + C5 * h, y, k5);
        }
        if (!failed) {
            for (int i = 0; i < n; i++)
                y[i] = s->x[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            failed = eval(s, f, ctx, s->t + h, y, k6);
        }
        if (!failed) {
            for (int i = 0; i < n; i++)
                y1[i] = s->x[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            failed = eval(s, f, ctx, s->t + h, y1, k7);
        }
        if (failed) {
            /* A trial state the vector field refuses: retry with a much smaller step. */
            s->h = 0.25 * h;
            s->rejected_last = 1;
            s->n_rejected++;
            continue;
        }
        for (int i = 0; i < n; i++) {
            err[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        {
            double sum = 0.0;
            for (int i = 0; i < n; i++) {
                const double sk = o->atol + o->rtol * fmax(fabs(s->x[i]), fabs(y1[i]));
                const double r = err[i] / sk;
                sum += r * r;
            }
            e = sqrt(sum / n);
        }
        if (!isfinite(e)) {
            s->h = 0.25 * h;
            s->rejected_last = 1;
            s->n_rejected++;
            continue;
        }
        fac = (e > 0.0) ? SAFETY * pow(e, -0.2) : FAC_MAX;
        if (fac > FAC_MAX) fac = FAC_MAX;
        if (fac < FAC_MIN) fac = FAC_MIN;
        if (e <= 1.0) {
            /* accepted: keep the dense output of [t, t + h] */
            for (int i = 0; i < n; i++) {
                const double dy = y1[i] - s->x[i];
                const double bspl = h * k1[i] - dy;
                s->rcont[0][i] = s->x[i];
                s->rcont[1][i] = dy;
                s->rcont[2][i] = bspl;
                s->rcont[3][i] = dy - h * k7[i] - bspl;
                s->rcont[4][i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
            }
            s->t_old = s->t;
            s->h_last = h;
            s->have_dense = 1;
            s->t = clipped ? t_limit : s->t + h;
            for (int i = 0; i < n; i++) {
                s->x[i] = y1[i];
                s->f0[i] = k7[i];
            }
            if (s->rejected_last && fac > 1.0) fac = 1.0;
            s->rejected_last = 0;
            s->n_steps++;
            /* A step cut short to land on t_limit says little about the step size: keep the guess. */
            s->h = clipped ? fmax(h * fac, h_guess) : h * fac;
            return 0;
        }
        s->h = h * fac;
        s->rejected_last = 1;
        s->n_rejected++;
    }
    return 3;
}

void tmp_ode_dense(const tmp_ode *s, double t, double *x) {
    const double theta = (t - s->t_old) / s->h_last;
    const double theta1 = 1.0 - theta;
    for (int i = 0; i < s->n; i++) {
        x[i] = s->rcont[0][i]
               + theta * (s->rcont[1][i]
                          + theta1 * (s->rcont[2][i] + theta * (s->rcont[3][i] + theta1 * s->rcont[4][i])));
    }
}

/* The root of event function i inside [a, b] (z_i(a) > 0 >= z_i(b)) by the Illinois variant of
 * regula falsi on the dense output; returns the right end of the final bracket. */
static double refine_root(const tmp_ode *s, tmp_ode_events g, void *ctx, int nz, int i, double a, double fa,
                          double b, double fb) {
    double x[TMP_ODE_MAX_DIM], z[TMP_ODE_MAX_EVENTS];
    int side = 0;
    (void)nz;
    for (int iter = 0; iter < 200; iter++) {
        double m, fm;
        if (b - a <= 4.0 * DBL_EPSILON * fmax(fmax(fabs(a), fabs(b)), 1e-300)) break;
        m = b - fb * (b - a) / (fb - fa);
        if (!(m > a && m < b)) m = 0.5 * (a + b);
        /* Every eighth iterate is a bisection: it bounds the work where the secant is slow. */
        if (iter > 0 && iter % 8 == 0) m = 0.5 * (a + b);
        tmp_ode_dense(s, m, x);
        g(ctx, m, x, z);
        fm = z[i];
        if (fm <= 0.0) {
            b = m;
            fb = fm;
            if (side == -1) fa *= 0.5;
            side = -1;
        } else {
            a = m;
            fa = fm;
            if (side == +1) fb *= 0.5;
            side = +1;
        }
    }
    return b;
}

int tmp_ode_locate_event(const tmp_ode *s, tmp_ode_events g, void *ctx, int nz, const double *z0,
                         const double *z1, double *t_event, double *x_event) {
    int first = -1;
    double t_first = s->t;
    if (!s->have_dense || nz > TMP_ODE_MAX_EVENTS) return -1;
    for (int i = 0; i < nz; i++) {
        if (z0[i] > 0.0 && z1[i] <= 0.0) {
            const double tr = refine_root(s, g, ctx, nz, i, s->t_old, z0[i], s->t, z1[i]);
            if (first < 0 || tr < t_first) {
                first = i;
                t_first = tr;
            }
        }
    }
    if (first >= 0) {
        *t_event = t_first;
        if (t_first >= s->t) {
            for (int k = 0; k < s->n; k++) x_event[k] = s->x[k];
        } else {
            tmp_ode_dense(s, t_first, x_event);
        }
    }
    return first;
}
