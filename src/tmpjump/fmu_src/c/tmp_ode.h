/*
 * tmp_ode.h -- an explicit embedded Runge-Kutta integrator with error control, dense output
 * and event location: DOP853, the 8th-order method of Dormand and Prince with its 5th- and
 * 3rd-order error estimators and its 7th-order continuous extension (Hairer, Norsett & Wanner,
 * "Solving ODEs I", 2nd ed., sec. II.5 and II.6; the coefficients of Hairer's dop853.f).
 *
 * Numerics only: the vector field and the event functions are arguments. The dense output costs
 * three extra evaluations per step, so it is built only on demand (tmp_ode_dense_prepare), for a
 * step in which the caller found an event or a kink. The integrator's whole state is one plain
 * struct without pointers, so a copy of it is a complete snapshot (the FMUs serialize it with
 * memcpy).
 *
 * Step by step: tmp_ode_step takes one accepted step towards a limit and returns, so a caller
 * (the hybrid simulation, an FMU's doStep with a work bound) can look at every step.
 */
#ifndef TMP_ODE_H
#define TMP_ODE_H

#ifdef __cplusplus
extern "C" {
#endif

#define TMP_ODE_MAX_DIM 4
#define TMP_ODE_MAX_EVENTS 8
/* Stages: 12 of the step, the 13th is f(t + h, x_new) (first same as last), 3 for the dense output. */
#define TMP_ODE_STAGES 16
/* Coefficients of the 7th-order interpolant. */
#define TMP_ODE_DENSE_TERMS 7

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

/* Default options: rtol 1e-10, atol 1e-12. */
tmp_ode_options tmp_ode_default_options(void);

typedef struct tmp_ode {
    int n;                              /* dimension */
    double t;                           /* current time */
    double x[TMP_ODE_MAX_DIM];          /* current state */
    double h;                           /* next step size to try (0: choose one) */
    int have_f;                         /* f0 holds f(t, x) (first same as last) */
    double f0[TMP_ODE_MAX_DIM];
    int rejected_last;                  /* the previous attempt was rejected (limits growth) */
    double err_accepted, h_accepted;    /* error norm and size of the last accepted step (0: none since the start) */
    /* the last accepted step [t_old, t_old + h_last], from x_old */
    int have_step;                      /* the fields below describe a step that ends at (t, x) */
    double t_old, h_last;
    double x_old[TMP_ODE_MAX_DIM];
    double K[TMP_ODE_STAGES][TMP_ODE_MAX_DIM];     /* its stages (13 always; 16 with the dense output) */
    int have_dense;                     /* dense[] holds its interpolant */
    double dense[TMP_ODE_DENSE_TERMS][TMP_ODE_MAX_DIM];
    /* statistics */
    long n_steps, n_rejected, n_rhs;
} tmp_ode;

/* Start (or restart after an event) at (t, x): the step size guess h is kept. */
void tmp_ode_start(tmp_ode *s, int n, double t, const double *x);
void tmp_ode_restart(tmp_ode *s, double t, const double *x);

/* Where an attempted step should end instead, as a fraction of it: called after the stages of
 * every attempt of size h from (s->t, s->x) to x_new (with f at both ends in s->K[0] and
 * s->K[12]); a return value theta in (0, 1) redoes the attempt with the size theta h (e.g. to end
 * at a kink of the vector field, where the method would lose its order), anything else keeps it.
 * An attempt is cut at most a few times (the estimate of where the kink lies improves as the
 * attempt shrinks). */
typedef double (*tmp_ode_cut)(void *context, const struct tmp_ode *s, double h, const double *x_new);

/* One accepted step towards t_limit (never beyond it). Returns 0, 1 if the step size fell below
 * the resolution of t, 2 if the evaluation at the start failed (non-finite values), 3 if
 * max_steps attempts were rejected. An attempt whose end state, end derivative or error norm is
 * not finite is rejected like one whose error is too large (checked once per attempt, not per
 * evaluation: f must let a non-finite input give a non-finite output, as NaN does). have_step is
 * 0 after a step onto t_limit that was below the resolution of t (no stages). cut may be NULL. */
int tmp_ode_step(tmp_ode *s, tmp_ode_rhs f, tmp_ode_cut cut, void *context, const tmp_ode_options *opt,
                 double t_limit);

/* Build the 7th-order dense output of the last accepted step (3 evaluations, once per step).
 * Returns 0, or 2 if an evaluation failed. */
int tmp_ode_dense_prepare(tmp_ode *s, tmp_ode_rhs f, void *context);

/* The dense output of the last accepted step at time t in [t_old, t] (after tmp_ode_dense_prepare). */
void tmp_ode_dense(const tmp_ode *s, double t, double *x);

/* Locate the first event inside (t_from, t] of the last accepted step (its dense output
 * prepared): z_from holds the event functions at t_from, z1 at the end of the step. Returns the
 * index of the first event function that falls from > 0 to <= 0 (-1: none), with the earliest
 * crossing time in *t_event (the right end of a bracket narrowed to a few ulps, where z <= 0) and
 * the dense-output state there in x_event. */
int tmp_ode_locate_event(const tmp_ode *s, tmp_ode_events g, void *context, int nz, double t_from,
                         const double *z_from, const double *z1, double *t_event, double *x_event);

#ifdef __cplusplus
}
#endif
#endif /* TMP_ODE_H */
