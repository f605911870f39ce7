/*
 * tmp_ode.h -- an explicit embedded Runge-Kutta integrator with error control, dense output
 * and event location: the Dormand-Prince 5(4) pair (Dormand & Prince 1980; Hairer, Norsett &
 * Wanner, "Solving ODEs I", sec. II.4-II.6) with its fourth-order continuous extension.
 *
 * Numerics only: the vector field and the event functions are arguments. The integrator's whole
 * state is one plain struct without pointers, so a copy of it is a complete snapshot (the FMUs
 * serialize it with memcpy).
 */
#ifndef TMP_ODE_H
#define TMP_ODE_H

#ifdef __cplusplus
extern "C" {
#endif

#define TMP_ODE_MAX_DIM 4
#define TMP_ODE_MAX_EVENTS 8

/* dx/dt = f(t, x); returns 0, or non-zero to reject the evaluation (e.g. a non-finite state). */
typedef int (*tmp_ode_rhs)(void *context, double t, const double *x, double *dx);
/* Event functions z(t, x), nz of them; each event is a fall of its z through zero. */
typedef void (*tmp_ode_events)(void *context, double t, const double *x, double *z);

typedef struct tmp_ode_options {
    double rtol;      /* relative tolerance */
    double atol;      /* absolute tolerance (same units as the state) */
    double h_max;     /* largest step, s (<= 0: no limit) */
    long max_steps;   /* accepted + rejected steps allowed per call of tmp_ode_step (<= 0: 100000) */
} tmp_ode_options;

/* Default options: rtol 1e-10, atol 1e-12 (those of the Python reference solver). */
tmp_ode_options tmp_ode_default_options(void);

typedef struct tmp_ode {
    int n;                              /* dimension */
    double t;                           /* current time */
    double x[TMP_ODE_MAX_DIM];          /* current state */
    double h;                           /* next step size to try (0: choose one) */
    int have_f;                         /* f0 holds f(t, x) (first-same-as-last) */
    double f0[TMP_ODE_MAX_DIM];
    /* dense output of the last accepted step [t_old, t_old + h_last] */
    double t_old, h_last;
    double rcont[5][TMP_ODE_MAX_DIM];
    int have_dense;
    int rejected_last;                  /* the previous attempt was rejected (limits growth) */
    /* statistics */
    long n_steps, n_rejected, n_rhs;
} tmp_ode;

/* Start (or restart after an event) at (t, x): the step size guess h is kept. */
void tmp_ode_start(tmp_ode *s, int n, double t, const double *x);
void tmp_ode_restart(tmp_ode *s, double t, const double *x);

/* One accepted step towards t_limit (never beyond it). Returns 0, 1 if the step size fell below
 * the resolution of t, 2 if a right-hand side evaluation failed (non-finite values), 3 if
 * max_steps attempts were rejected. */
int tmp_ode_step(tmp_ode *s, tmp_ode_rhs f, void *context, const tmp_ode_options *opt, double t_limit);

/* The dense output of the last accepted step at time t in [t_old, t]. */
void tmp_ode_dense(const tmp_ode *s, double t, double *x);

/* Locate the first event inside the last accepted step: z0 holds the event functions at its
 * start. Returns the index of the first event function that falls from > 0 to <= 0 (-1: none),
 * with the earliest crossing time in *t_event (the right end of a bracket narrowed to a few
 * ulps, where z <= 0) and the dense-output state there in x_event. */
int tmp_ode_locate_event(const tmp_ode *s, tmp_ode_events g, void *context, int nz, const double *z0,
                         const double *z1, double *t_event, double *x_event);

#ifdef __cplusplus
}
#endif
#endif /* TMP_ODE_H */
