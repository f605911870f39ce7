/*
 * tmp_batch.c -- the flat array interface of tmp_batch.h.
 */
#include "tmp_batch.h"

#include <math.h>
#include <stdio.h>

#include "tmp_simulate.h"

TMP_API const char *tmp_param_names(void) {
    return TMP_PARAM_NAMES;
}

TMP_API const char *tmp_result_names(void) {
    return "airtime,clearance,t_liftoff,t_landing,F_max,stored_energy,R_n,k_eq,C,H0,steps,rhs_evaluations";
}

TMP_API const char *tmp_status_text(int status) {
    switch (status) {
        case TMP_OK: return "ok";
        case TMP_ERR_PARAMETER: return "invalid parameter";
        case TMP_ERR_RANGE: return "compression outside the reachable range";
        case TMP_ERR_FOLD_LIMIT: return "fold limit reached";
        case TMP_ERR_NOT_FINITE: return "NaN or inf value";
        case TMP_ERR_CHATTER: return "the contact chatters";
        case TMP_ERR_SOLVER: return "the integrator failed";
        case TMP_ERR_NO_LIFTOFF: return "no lift-off within the time limit";
        case TMP_ERR_NO_LANDING: return "no landing within the time limit";
        case TMP_ERR_WORK_BUDGET: return "the work bound (integrator steps per call) was reached";
        default: return "unknown status";
    }
}

/* An integer-valued parameter: whole and finite, else a parameter error naming it. */
static int whole(const double *params, int index, const char *name, int *value, char *msg, size_t n) {
    const double v = params[index];
    if (!(isfinite(v) && v == floor(v) && fabs(v) < 1e9)) {
        if (msg && n) snprintf(msg, n, "invalid %s = %.17g: allowed a whole number", name, v);
        return TMP_ERR_PARAMETER;
    }
    *value = (int)v;
    return TMP_OK;
}

/* Unpack and validate a parameter vector into a jumper. */
static int make_jumper(const double *params, int spring, tmp_jumper *j, char *msg, size_t n) {
    tmp_jumper_params p;
    int st;
    if ((st = whole(params, TMP_P_N, "N", &p.design.N, msg, n)) != TMP_OK) return st;
    if ((st = whole(params, TMP_P_CREASE_LAW, "crease_law", &p.design.crease_law, msg, n)) != TMP_OK) return st;
    if ((st = whole(params, TMP_P_LIFTOFF, "liftoff", &p.liftoff, msg, n)) != TMP_OK) return st;
    p.design.alpha = params[TMP_P_ALPHA];
    p.design.c = params[TMP_P_C];
    p.design.d = params[TMP_P_D];
    p.design.l = params[TMP_P_L];
    p.design.m = params[TMP_P_M];
    p.design.kM_hat = params[TMP_P_KM_HAT];
    p.design.kS_hat = params[TMP_P_KS_HAT];
    p.design.theta_M0 = params[TMP_P_THETA_M0];
    p.design.theta_1 = params[TMP_P_THETA_1];
    p.design.theta_2 = params[TMP_P_THETA_2];
    p.design.main_fold_coefficient = params[TMP_P_MAIN_FOLD_COEFFICIENT];
    p.eta = params[TMP_P_ETA];
    p.m1 = params[TMP_P_M1];
    p.m2 = params[TMP_P_M2];
    p.u_max = params[TMP_P_U_MAX];
    p.g = params[TMP_P_G];
    p.spring = spring;
    return tmp_jumper_init(j, &p, msg, n);
}

TMP_API int tmp_params_check(const double *params, char *msg, size_t n) {
    tmp_jumper j;
    return make_jumper(params, TMP_SPRING_BELLOW, &j, msg, n);
}

TMP_API int tmp_bellow_curve(const double *params, size_t count, const double *u, double *F, double *k_t,
                             double *U, double *theta_M, int *status, char *msg, size_t n) {
    tmp_jumper j;
    const int full = (k_t || U || theta_M);
    int st = make_jumper(params, TMP_SPRING_BELLOW, &j, msg, n);
    if (st != TMP_OK) return st;
    for (size_t i = 0; i < count; i++) {
        int s;
        if (full) {
            tmp_bellow_point p;
            s = tmp_bellow_evaluate(&j.bellow, u[i], &p);
            if (s != TMP_OK) p.F = p.k_t = p.energy = p.theta_M = NAN;
            F[i] = p.F;
            if (k_t) k_t[i] = p.k_t;
            if (U) U[i] = p.energy;
            if (theta_M) theta_M[i] = p.theta_M;
        } else {
            s = tmp_bellow_force(&j.bellow, u[i], &F[i]);
            if (s != TMP_OK) F[i] = NAN;
        }
        if (status) status[i] = s;
    }
    return TMP_OK;
}

TMP_API int tmp_jumper_field(const double *params, int mode, double F_ext, const double *x, double *dx,
                             double *A, double *B, double *z, char *msg, size_t n) {
    tmp_jumper j;
    int st = make_jumper(params, TMP_SPRING_BELLOW, &j, msg, n);
    if (st != TMP_OK) return st;
    if (mode != TMP_GROUND && mode != TMP_FLIGHT) {
        if (msg && n) snprintf(msg, n, "invalid mode = %d: allowed 0 (ground) or 1 (flight)", mode);
        return TMP_ERR_PARAMETER;
    }
    tmp_jumper_derivatives(&j, x, mode, F_ext, dx);
    if (A || B) {
        double Am[4][4], Bm[4];
        tmp_jumper_jacobian(&j, x, mode, Am, Bm);
        for (int r = 0; r < 4; r++) {
            for (int c = 0; c < 4; c++) {
                if (A) A[4 * r + c] = Am[r][c];
            }
            if (B) B[r] = Bm[r];
        }
    }
    if (z) tmp_jumper_event_indicators(&j, x, mode, z);
    return TMP_OK;
}

static void fill_results(const tmp_jump_result *r, double *out) {
    out[TMP_R_AIRTIME] = r->airtime;
    out[TMP_R_CLEARANCE] = r->clearance;
    out[TMP_R_T_LIFTOFF] = r->t_liftoff;
    out[TMP_R_T_LANDING] = r->t_landing;
    out[TMP_R_F_MAX] = r->F_max;
    out[TMP_R_STORED_ENERGY] = r->stored_energy;
    out[TMP_R_R_N] = r->R_n;
    out[TMP_R_K_EQ] = r->k_eq;
    out[TMP_R_C] = r->C;
    out[TMP_R_H0] = r->H0;
    out[TMP_R_STEPS] = r->steps;
    out[TMP_R_RHS_EVALUATIONS] = r->rhs_evaluations;
}

TMP_API int tmp_release_jump(const double *params, int linear, double rtol, double atol, double t_max,
                             double *results, char *msg, size_t n) {
    tmp_jumper j;
    tmp_jump_result r;
    tmp_ode_options o = tmp_ode_default_options();
    int st;
    for (int i = 0; i < TMP_NUMBER_OF_RESULTS; i++) results[i] = NAN;
    st = make_jumper(params, linear ? TMP_SPRING_LINEAR : TMP_SPRING_BELLOW, &j, msg, n);
    if (st != TMP_OK) return st;
    if (rtol > 0.0) o.rtol = rtol;
    if (atol > 0.0) o.atol = atol;
    if (!(t_max > 0.0)) t_max = 10.0;
    st = tmp_jumper_release_jump(&j, &o, t_max, &r);
    if (st == TMP_OK) {
        fill_results(&r, results);
    } else if (msg && n) {
        if (st == TMP_ERR_FOLD_LIMIT) {
            snprintf(msg, n,
                     "fold limit reached at t = %.9g s: %s at compression u = %.9g mm; the rigid-folding model ends there",
                     r.t_stop, r.which_limit == 1 ? "full stretch (theta_M = 90 deg)" : "fully folded (theta_M = 0 deg)",
                     r.u_stop * 1e3);
        } else if (st == TMP_ERR_NO_LIFTOFF) {
            snprintf(msg, n, "no lift-off within %.6g s: the bellow's pull never exceeded m1 g = %.6g N",
                     t_max, j.p.m1 * j.p.g);
        } else if (st == TMP_ERR_NO_LANDING) {
            snprintf(msg, n, "lifted off at %.6g s but did not land within %.6g s", r.t_liftoff, t_max);
        } else {
            snprintf(msg, n, "%s", tmp_status_text(st));
        }
    }
    return st;
}

TMP_API int tmp_release_jump_batch(size_t count, const double *params, int linear, double rtol, double atol,
                                   double t_max, double *results, int *status) {
    int failures = 0;
    for (size_t i = 0; i < count; i++) {
        const int st = tmp_release_jump(params + i * TMP_NUMBER_OF_PARAMS, linear, rtol, atol, t_max,
                                        results + i * TMP_NUMBER_OF_RESULTS, NULL, 0);
        if (status) status[i] = st;
        if (st != TMP_OK) failures++;
    }
    return failures;
}
