/*
 * tmp_batch.h -- a flat C interface to the physics and the release jump, made for foreign
 * callers (Python ctypes, batch design sweeps): plain arrays of doubles in and out, no structs.
 * Built into the shared library libtmpphysics.so by tmpjump.native.physics_library.
 * build_physics_library(); not part of the FMUs.
 *
 * A jumper is a parameter vector of TMP_NUMBER_OF_PARAMS doubles in SI units, in the order of
 * tmp_param_names() (integers N, crease_law and liftoff as whole numbers):
 *
 *   N, alpha, c, d, l, m, kM_hat, kS_hat, theta_M0, theta_1, theta_2, main_fold_coefficient,
 *   crease_law (0 secant, 1 tangent), eta, m1, m2, u_max, g, liftoff (0 contact force, 1 spring only)
 *
 * Every function returns a tmp_status (0 = TMP_OK); a parameter error writes
 * "invalid <name> = <value>: allowed <range>" into message when one is given. All functions are
 * reentrant and keep no state: call them from as many threads as you like.
 */
#ifndef TMP_BATCH_H
#define TMP_BATCH_H

#include <stddef.h>

#include "tmp_physics.h"
/* TMP_P_* and TMP_NUMBER_OF_PARAMS, generated from the parameter order of tmpjump.model.jumper
 * (tmpjump.native.parameter_header) into the build's include folder */
#include "tmp_parameters.h"

#ifdef __cplusplus
extern "C" {
#endif

#if defined(__GNUC__) && __GNUC__ >= 4
#define TMP_API __attribute__((visibility("default")))
#else
#define TMP_API
#endif


/* Results of tmp_release_jump, in this order. */
enum {
    TMP_R_AIRTIME, TMP_R_CLEARANCE, TMP_R_T_LIFTOFF, TMP_R_T_LANDING, TMP_R_F_MAX,
    TMP_R_STORED_ENERGY, TMP_R_R_N, TMP_R_K_EQ, TMP_R_C, TMP_R_H0, TMP_R_STEPS, TMP_R_RHS_EVALUATIONS,
    TMP_NUMBER_OF_RESULTS
};

/* "N,alpha,...,liftoff": the parameter order, comma separated. */
TMP_API const char *tmp_param_names(void);
/* "airtime,clearance,...": the result order, comma separated. */
TMP_API const char *tmp_result_names(void);
/* A short text for a status code. */
TMP_API const char *tmp_status_text(int status);

/* Validate a parameter vector (the checks of tmpjump.model.design). */
TMP_API int tmp_params_check(const double *params, char *message, size_t message_size);

/* The bellow at n compressions u (m): F (N) always; k_t (N/m), U (J), theta_M (rad) where the
 * pointer is not NULL. status[i] (if not NULL) is TMP_ERR_RANGE for a u outside the reachable
 * range, whose outputs are NaN. Returns TMP_OK if the parameters are valid. */
TMP_API int tmp_bellow_curve(const double *params, size_t n, const double *u, double *F, double *k_t,
                             double *U, double *theta_M, int *status, char *message, size_t message_size);

/* The jumper's vector field at one state x = [y1, v1, y2, v2] in a mode (0 ground, 1 flight):
 * dx (4), and where not NULL the Jacobian A (16, row major, d dx_r / d x_c), B (4, d dx / d F_ext)
 * and the five event indicators z (lift-off, landing, apex, full stretch, fully folded). */
TMP_API int tmp_jumper_field(const double *params, int mode, double F_ext, const double *x, double *dx,
                             double *A, double *B, double *z, char *message, size_t message_size);

/* The paper's release experiment: from rest at u = u_max with F_ext = 0 until the first landing.
 * linear != 0 runs the equivalent linear jumper (F = k_eq u). rtol, atol (<= 0: 1e-10, 1e-12)
 * are the integrator's tolerances; t_max (<= 0: 10 s) the time limit. results gets
 * TMP_NUMBER_OF_RESULTS values (see tmp_result_names). */
TMP_API int tmp_release_jump(const double *params, int linear, double rtol, double atol, double t_max,
                             double *results, char *message, size_t message_size);

/* tmp_release_jump for n parameter vectors (row major, n x TMP_NUMBER_OF_PARAMS) into results
 * (n x TMP_NUMBER_OF_RESULTS; NaN rows where status[i] != 0). Returns the number of failures. */
TMP_API int tmp_release_jump_batch(size_t n, const double *params, int linear, double rtol, double atol,
                                   double t_max, double *results, int *status);

#ifdef __cplusplus
}
#endif
#endif /* TMP_BATCH_H */
