/*
 * tmp_physics.h -- the TMP origami bellow and the two-mass jumper (MODEL.md), in C.
 *
 * This is the C twin of the Python reference in src/tmpjump/model (kinematics.py, crease.py,
 * force.py, damping.py, dynamics.py): the same formulas, written in the same order of
 * operations so that both agree to a few ulps (tests/test_native_physics.py holds them
 * together). It knows nothing of FMI and nothing of integrators.
 *
 * Units: SI everywhere (m, kg, s, N, rad). u is the compression of the bellow (u > 0 shortens
 * it); F(u) > 0 pushes the two end masses apart. The jumper's state is x = [y1, v1, y2, v2].
 *
 * No function here keeps state between calls: every function reads its arguments and writes
 * its outputs, so any number of instances may run in any number of threads.
 */
#ifndef TMP_PHYSICS_H
#define TMP_PHYSICS_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes shared by the physics, the integrator and the simulation. */
typedef enum tmp_status {
    TMP_OK = 0,
    TMP_ERR_PARAMETER = 1,   /* a parameter outside its allowed range (message names it) */
    TMP_ERR_RANGE = 2,       /* a compression outside the reachable range */
    TMP_ERR_FOLD_LIMIT = 3,  /* theta_M reached 90 deg (full stretch) or 0 deg (fully folded) */
    TMP_ERR_NOT_FINITE = 4,  /* NaN or inf in an input or a state */
    TMP_ERR_CHATTER = 5,     /* too many mode switches (the contact chatters) */
    TMP_ERR_SOLVER = 6,      /* the integrator failed (step size underflow, too many steps) */
    TMP_ERR_NO_LIFTOFF = 7,  /* the release jump never left the ground within the time limit */
    TMP_ERR_NO_LANDING = 8,  /* the release jump lifted off but did not land within the time limit */
    TMP_ERR_WORK_BUDGET = 9  /* a simulation call took the integrator steps it was allowed (tmp_jumper_sim.max_steps) */
} tmp_status;

/* Crease moment law (MODEL.md "Crease law"). */
enum { TMP_CREASE_SECANT = 0, TMP_CREASE_TANGENT = 1 };
/* Lift-off criterion (MODEL.md "Jump dynamics"). */
enum { TMP_LIFTOFF_CONTACT_FORCE = 0, TMP_LIFTOFF_SPRING_ONLY = 1 };
/* Spring between the masses: the TMP bellow, or its equivalent linear spring F = k_eq u. */
enum { TMP_SPRING_BELLOW = 0, TMP_SPRING_LINEAR = 1 };
/* Modes of the jumper. */
enum { TMP_GROUND = 0, TMP_FLIGHT = 1 };

#define TMP_NUMBER_OF_STATES 4
/* Event indicators of the jumper, all falling through zero at their event. */
enum {
    TMP_Z_LIFTOFF = 0,    /* on the ground: lift-off indicator (ground reaction or m1 g + F) */
    TMP_Z_LANDING = 1,    /* in flight: y1 */
    TMP_Z_APEX = 2,       /* in flight: v1 + TMP_APEX_OFFSET (a local maximum of y1) */
    TMP_Z_STRETCH = 3,    /* u - admissible lower bound (theta_M -> 90 deg) */
    TMP_Z_FOLDED = 4,     /* admissible upper bound - u (theta_M -> 0 deg) */
    TMP_NUMBER_OF_EVENT_INDICATORS = 5
};

/* Sub-fold coefficient A_S of eq. 1, as printed. */
#define TMP_SUB_FOLD_COEFFICIENT 32.0
/* Relative margin keeping integrator trial states inside the asin domain (dynamics.py). */
#define TMP_DOMAIN_MARGIN 1e-12
/* After lift-off m1 is put this far above the ground, m: the state is moved just past the
 * landing surface y1 = 0 so that the landing indicator starts strictly positive (a landing
 * indicator that starts at exactly zero is ambiguous for every importer's root finder). The
 * effect on the airtime is TMP_LIFTOFF_NUDGE / |v1 at landing|, about 4e-13 s. */
#define TMP_LIFTOFF_NUDGE 1e-12
/* The apex indicator is v1 + TMP_APEX_OFFSET, m/s, so that it starts strictly positive at
 * lift-off (v1 = 0 there); the apex it finds is late by OFFSET / |a1|, which lowers the
 * recorded clearance by OFFSET^2 / (2 |a1|), about 5e-20 m. */
#define TMP_APEX_OFFSET 1e-9
/* Value of an event indicator that does not apply in the current mode (positive: no event). */
#define TMP_INACTIVE_INDICATOR 1.0

/* One TMP bellow design (MODEL.md "Design parameters"), SI. */
typedef struct tmp_design {
    int N;                        /* unit cells, >= 1 */
    double alpha;                 /* sub-fold angle, rad, (0, pi/2) */
    double c, d, l, m;            /* crease lengths, m, > 0 */
    double kM_hat, kS_hat;        /* stiffness per unit length, N/rad, > 0 */
    double theta_M0;              /* resting main-fold angle, rad, (0, pi/2) */
    double theta_1, theta_2;      /* linear range of the crease law, rad, 0 < theta_1 < theta_2 < pi/2 */
    double main_fold_coefficient; /* A_M of eq. 1, > 0 (printed: 32) */
    int crease_law;               /* TMP_CREASE_SECANT or TMP_CREASE_TANGENT */
} tmp_design;

/* One crease family with its precomputed constants (crease.py, class Crease). */
typedef struct tmp_crease {
    double k0;        /* base stiffness, N m/rad */
    double theta0;    /* resting angle, rad */
    double theta_1, theta_2;
    double a_low;     /* pi / (3.5 theta_1), 1/rad */
    double a_high;    /* pi / (2 pi - 3.5 theta_2), 1/rad */
    int law;
    double K_theta0;  /* stiffness antiderivative at theta0 (tangent law), N m */
    double G_theta0;  /* energy antiderivative at theta0, J */
} tmp_crease;

/* A validated bellow with the constants of its design precomputed. */
typedef struct tmp_bellow {
    tmp_design design;
    tmp_crease main_crease, sub_crease;
    double sin_theta_M0, cos_alpha, sin_alpha, Nd;
    double inv_Nd;             /* 1 / (N d), 1/m: eq. 2 multiplies by it (a division would lie on the
                                  critical path of every force evaluation; kinematics.py does the same) */
    double H0;                 /* resting height N d sin(theta_M0), m */
    double u_lower, u_upper;   /* reachable range (full stretch, fully folded), m */
    double u_lower_admissible, u_upper_admissible; /* the range shrunk by TMP_DOMAIN_MARGIN */
    /* Kinks of the force: compressions where a crease enters or leaves its linear range (the
     * crease law is only C1 there), m; force.py breakpoint_angles. */
    int n_kinks;
    double kink_u[4];
} tmp_bellow;

/* Everything one evaluation of the bellow at a compression gives. */
typedef struct tmp_bellow_point {
    double theta_M, theta_S;   /* fold angles, rad */
    double F;                  /* force, N */
    double F_main, F_sub;      /* main- and sub-fold contributions, N */
    double k_t;                /* tangent stiffness dF/du, N/m */
    double energy;             /* stored energy U(u) = int_0^u F, J */
} tmp_bellow_point;

/* The experiment around a bellow (MODEL.md "Jump dynamics"), SI. */
typedef struct tmp_jumper_params {
    tmp_design design;
    double eta;      /* efficiency ratio, (0, 1] */
    double m1, m2;   /* lower and upper mass, kg, > 0 */
    double u_max;    /* release compression, m, (0, N d sin theta_M0) */
    double g;        /* gravity, m/s^2, > 0 */
    int liftoff;     /* TMP_LIFTOFF_* */
    int spring;      /* TMP_SPRING_BELLOW or TMP_SPRING_LINEAR (the equivalent linear jumper) */
} tmp_jumper_params;

/* Copy the design and the masses, eta and u_max into a tmp_jumper_params `p` from any struct
 * pointer `v` with fields of those names (each model's generated values struct is its own type,
 * hence a macro); g, liftoff and spring are the caller's. */
#define TMP_PARAMS_FROM_VALUES(p, v) do {                                                         \
        (p).design.N = (v)->N;                                                                    \
        (p).design.alpha = (v)->alpha;                                                            \
        (p).design.c = (v)->c;                                                                    \
        (p).design.d = (v)->d;                                                                    \
        (p).design.l = (v)->l;                                                                    \
        (p).design.m = (v)->m;                                                                    \
        (p).design.kM_hat = (v)->kM_hat;                                                          \
        (p).design.kS_hat = (v)->kS_hat;                                                          \
        (p).design.theta_M0 = (v)->theta_M0;                                                      \
        (p).design.theta_1 = (v)->theta_1;                                                        \
        (p).design.theta_2 = (v)->theta_2;                                                        \
        (p).design.main_fold_coefficient = (v)->main_fold_coefficient;                            \
        (p).design.crease_law = (v)->crease_law;                                                  \
        (p).eta = (v)->eta;                                                                       \
        (p).m1 = (v)->m1;                                                                         \
        (p).m2 = (v)->m2;                                                                         \
        (p).u_max = (v)->u_max;                                                                   \
    } while (0)

/* A validated jumper with its derived constants. */
typedef struct tmp_jumper {
    tmp_jumper_params p;
    tmp_bellow bellow;
    double H0;       /* resting height, m */
    double F_max;    /* bellow force at u_max, N */
    double U_max;    /* bellow energy at u_max, J */
    double k_eq;     /* F_max / u_max, N/m */
    double C;        /* damping coefficient (eqs. 12-13), N s/m */
    double R_n;      /* nonlinearity ratio U_max / (F_max u_max / 2) */
    double inv_m1, inv_m2; /* 1/m1, 1/m2, 1/kg: the accelerations multiply by them (off the chain of
                              divisions that every evaluation of the vector field waits on) */
} tmp_jumper;

/* The discrete part of the jumper's state: mode and the record of the flights. */
typedef struct tmp_jumper_discrete {
    int mode;             /* TMP_GROUND or TMP_FLIGHT */
    int jumps;            /* number of lift-offs so far */
    int landings;         /* number of landings so far */
    double t_liftoff;     /* time of the last lift-off, s (0 before any) */
    double t_landing;     /* time of the last landing, s (0 before any) */
    double airtime;       /* airtime of the last completed flight, s (0 before any) */
    double clearance;     /* highest apex of y1 in the current or last flight, m */
    double landed_clearance; /* highest apex of y1 in the last completed flight, m (0 before any);
                              * kept apart because a landing may start the next flight at once */
} tmp_jumper_discrete;

/* What an event update did (for logging). */
enum {
    TMP_EVENT_NONE = 0,
    TMP_EVENT_LIFTOFF = 1 << 0,
    TMP_EVENT_LANDING = 1 << 1,
    TMP_EVENT_APEX = 1 << 2
};

/* ---- design and jumper ------------------------------------------------------------------- */

/* Validate a design and precompute its bellow. Returns TMP_OK, or TMP_ERR_PARAMETER with
 * "invalid <name> = <value>: allowed <range>" in message (message may be NULL). */
int tmp_bellow_init(tmp_bellow *b, const tmp_design *d, char *message, size_t message_size);

/* Validate the jumper's parameters (the design included) and precompute its constants. */
int tmp_jumper_init(tmp_jumper *j, const tmp_jumper_params *p, char *message, size_t message_size);

/* ---- the bellow (kinematics.py, crease.py, force.py) -------------------------------------- */

/* Main-fold angle theta_M(u), rad. TMP_ERR_RANGE outside the reachable range, TMP_ERR_NOT_FINITE for NaN. */
int tmp_bellow_theta_M(const tmp_bellow *b, double u, double *theta_M);
/* Force F(u), N (eq. 1). */
int tmp_bellow_force(const tmp_bellow *b, double u, double *F);
/* Force and tangent stiffness dF/du, N and N/m. */
int tmp_bellow_force_stiffness(const tmp_bellow *b, double u, double *F, double *k_t);
/* Stored energy U(u), J (closed form from the crease energies). */
int tmp_bellow_energy(const tmp_bellow *b, double u, double *U);
/* Everything at once (angles, force and its parts, stiffness, energy). */
int tmp_bellow_evaluate(const tmp_bellow *b, double u, tmp_bellow_point *out);
/* u moved just inside the reachable range (an integrator's trial state may leave it); NaN for a
 * non-finite u. */
double tmp_bellow_admissible(const tmp_bellow *b, double u);

/* Crease law of one crease (crease.py): stiffness, moment, dM/dtheta, energy. */
double tmp_crease_stiffness(const tmp_crease *c, double theta);
double tmp_crease_moment(const tmp_crease *c, double theta);
double tmp_crease_moment_slope(const tmp_crease *c, double theta);
double tmp_crease_energy(const tmp_crease *c, double theta);

/* ---- the jumper (dynamics.py) ------------------------------------------------------------- */

/* Compression u = H0 - (y2 - y1), m. */
double tmp_jumper_compression(const tmp_jumper *j, const double x[4]);
/* Spring force F(u) (trial states clamped into the admissible range; NaN for a non-finite u), N. */
double tmp_jumper_spring_force(const tmp_jumper *j, double u);
/* Spring stiffness dF/du (clamped like the force, NaN for a non-finite u), N/m. */
double tmp_jumper_spring_stiffness(const tmp_jumper *j, double u);
/* Spring energy (clamped; NaN for a non-finite u), J. */
double tmp_jumper_spring_energy(const tmp_jumper *j, double u);
/* Damper force on m2, -C (v2 - v1), N. */
double tmp_jumper_damper_force(const tmp_jumper *j, const double x[4]);
/* Bellow force on m2 (upward), f = F(u) - C (v2 - v1), N. */
double tmp_jumper_bellow_force(const tmp_jumper *j, const double x[4]);
/* Ground reaction m1 g + f, N (the contact force while m1 rests on the ground). */
double tmp_jumper_ground_reaction(const tmp_jumper *j, const double x[4]);
/* Lift-off indicator: ground reaction, or m1 g + F(u) for the spring-only criterion, N. */
double tmp_jumper_liftoff_indicator(const tmp_jumper *j, const double x[4]);
/* Kinetic + gravitational + spring energy, J. */
double tmp_jumper_mechanical_energy(const tmp_jumper *j, const double x[4]);
/* dx/dt in a mode under F_ext (N, downward on m2). */
void tmp_jumper_derivatives(const tmp_jumper *j, const double x[4], int mode, double F_ext, double dx[4]);

/* The spring's forces at a state, evaluated once for everything that follows from them (an FMU's
 * update needs the vector field, the ground reaction and the indicators at the same state). */
typedef struct tmp_jumper_forces {
    double u;        /* compression, m */
    double F_spring; /* spring force F(u), N */
    double F_damper; /* damper force, N */
} tmp_jumper_forces;
void tmp_jumper_forces_at(const tmp_jumper *j, const double x[4], tmp_jumper_forces *f);
/* tmp_jumper_derivatives, tmp_jumper_ground_reaction and tmp_jumper_event_indicators from the
 * forces at x (the same values, bit for bit). */
void tmp_jumper_derivatives_from(const tmp_jumper *j, const double x[4], int mode, double F_ext,
                                 const tmp_jumper_forces *f, double dx[4]);
double tmp_jumper_ground_reaction_from(const tmp_jumper *j, const tmp_jumper_forces *f);
void tmp_jumper_event_indicators_from(const tmp_jumper *j, const double x[4], int mode, const tmp_jumper_forces *f,
                                      double z[TMP_NUMBER_OF_EVENT_INDICATORS]);
/* Analytic Jacobians: A[r][c] = d(dx_r/dt)/dx_c, B[r] = d(dx_r/dt)/dF_ext. */
void tmp_jumper_jacobian(const tmp_jumper *j, const double x[4], int mode, double A[4][4], double B[4]);
/* The five event indicators (TMP_Z_*), each falling through zero at its event. */
void tmp_jumper_event_indicators(const tmp_jumper *j, const double x[4], int mode, double z[TMP_NUMBER_OF_EVENT_INDICATORS]);
/* The release state: at rest on the ground at compression u0: [0, 0, H0 - u0, 0]. */
void tmp_jumper_release_state(const tmp_jumper *j, double u0, double x[4]);
/* A fresh discrete state: on the ground, no flights yet. */
void tmp_jumper_discrete_init(tmp_jumper_discrete *d);

/* The fold limits, where the rigid-folding model ends. */
typedef enum tmp_fold_limit {
    TMP_LIMIT_NONE = 0,
    TMP_LIMIT_FULL_STRETCH = 1, /* theta_M = 90 deg */
    TMP_LIMIT_FULLY_FOLDED = 2  /* theta_M = 0 deg */
} tmp_fold_limit;

/* Has compression u reached a fold limit (where the event update ends the model)? A
 * tmp_fold_limit; always TMP_LIMIT_NONE for the linear spring. */
int tmp_jumper_fold_limit(const tmp_jumper *j, double u);

/* "full stretch (theta_M = 90 deg)" or "fully folded (theta_M = 0 deg)". */
const char *tmp_fold_limit_name(int which);

/* The one-line message of a fold limit reached at time t (s) and compression u (m), into buf
 * (snprintf's return value). */
int tmp_fold_limit_message(char *buf, size_t n, double t, int which, double u);

/* The event update at time t (MODEL.md "Jump dynamics"): fold limits end the model
 * (TMP_ERR_FOLD_LIMIT, which_limit set to the tmp_fold_limit reached); on the
 * ground a non-positive lift-off indicator starts a flight (m1 nudged past the landing
 * surface); in flight y1 <= 0 with v1 < 0 is a perfectly inelastic landing (y1 = v1 = 0), after
 * which a non-positive lift-off indicator starts the next flight at once; at every event in
 * flight the clearance takes y1 if higher. *events gets the TMP_EVENT_* bits of what happened;
 * *states_changed is set when x was changed. */
int tmp_jumper_event_update(const tmp_jumper *j, double t, double x[4], tmp_jumper_discrete *d,
                            int *events, int *states_changed, int *which_limit);

/* Damping coefficient C = 2 (m1 + m2) zeta omega_n (damping.py), N s/m. */
double tmp_damping_coefficient(double eta, double k_eq, double m1, double m2);

#ifdef __cplusplus
}
#endif
#endif /* TMP_PHYSICS_H */
