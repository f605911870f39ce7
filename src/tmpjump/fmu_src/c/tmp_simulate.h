/*
 * tmp_simulate.h -- the jumper as a hybrid system in time: the physics of tmp_physics.h
 * integrated by tmp_ode.h (DOP853), with lift-off, apexes, landing and the fold limits located
 * inside each step (the Co-Simulation engine of the native TMPJumper FMU, and a batch engine for
 * the paper's release experiment).
 *
 * Kinks: where a crease enters or leaves its linear range the crease law, and so the force, is
 * only C1. An attempted step that crosses such a compression (also one that crosses it and comes
 * back within the step) is redone so that it ends there (before its error is judged: a step across
 * a kink would be rejected again and again): every step then integrates a smooth vector field,
 * which keeps the 8th order of the method (and the reliability of its error estimate). The
 * crossing is estimated without extra evaluations, on the quintic Hermite interpolant of u from
 * the step's ends (u, du/dt, d2u/dt2), close enough that one redo per kink suffices. The dense output (three extra evaluations) is built only
 * for a step in which an event indicator changes sign.
 *
 * The whole simulation state is one plain struct (no pointers): copying it is a snapshot.
 */
#ifndef TMP_SIMULATE_H
#define TMP_SIMULATE_H

#include "tmp_ode.h"
#include "tmp_physics.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Mode switches closer together than TMP_CHATTER_WINDOW s, more than TMP_CHATTER_SWITCHES times
 * in a row, are a chattering contact: the simulation stops with TMP_ERR_CHATTER. */
#define TMP_CHATTER_WINDOW 1e-9
#define TMP_CHATTER_SWITCHES 100

/* The chatter guard: a mode switch (or landing) at time t, counted against the previous one at
 * *t_last_switch (both updated unless it chatters). Returns 1 when the contact chatters (more than
 * TMP_CHATTER_SWITCHES switches in a row, each within TMP_CHATTER_WINDOW of the one before). */
int tmp_chatter_switch(double t, double *t_last_switch, int *quick_switches);

/* The one-line message of a chattering contact at time t (s), into buf (snprintf's return value). */
int tmp_chatter_message(char *buf, size_t n, double t);

typedef struct tmp_jumper_sim {
    tmp_ode ode;                 /* time, continuous state [y1, v1, y2, v2], step size, dense output */
    tmp_jumper_discrete disc;    /* mode and flight record */
    double t_last_switch;        /* time of the last mode switch, s */
    int quick_switches;          /* mode switches in a row closer than TMP_CHATTER_WINDOW */
    int ended;                   /* a fold limit was reached: the model ended at ode.t */
    int which_limit;             /* the tmp_fold_limit reached (when ended), else TMP_LIMIT_NONE */
    int event_pending;           /* TMP_SIM_STOP_AT_EVENT stopped at an event (index + 1 of its
                                    indicator) whose update tmp_sim_event_update has not yet applied */
    /* Set by the caller (Co-Simulation): the integrator may take its step past t_end; the state
     * at t_end is then the step's dense output, and the step goes on in the next call as long as
     * nothing changed in between (the input F_ext, the state, an event). Else every step ends at
     * t_end, which costs a whole step per communication point. */
    int step_past_end;
    int ahead_valid;             /* ahead holds such a step */
    tmp_ode ahead;               /* the integrator at the end of that step (dense output prepared) */
    double ahead_t_from;         /* events of that step up to here are handled */
    double ahead_z_from[TMP_NUMBER_OF_EVENT_INDICATORS], ahead_z1[TMP_NUMBER_OF_EVENT_INDICATORS];
    double ahead_F_ext;          /* the input it was taken with */
    double ahead_t_out, ahead_x_out[4]; /* the point presented in ode at t_end */
    int ahead_mode;
    long max_steps;              /* work bound of one tmp_sim_advance: integrator steps (accepted and
                                  * rejected) it may take before returning TMP_ERR_WORK_BUDGET at the
                                  * time reached, from where a next call goes on; 0: no bound */
} tmp_jumper_sim;

/* Where tmp_sim_advance stops before t_end. */
enum {
    TMP_SIM_RUN_THROUGH = 0,         /* handle every event inside the interval */
    TMP_SIM_STOP_AFTER_LANDING = 1,  /* return right after the first landing */
    TMP_SIM_STOP_AT_EVENT = 2        /* return at the first lift-off, landing or apex, before its update
                                        (Co-Simulation event mode); fold limits end the run as always */
};

/* What one call of tmp_sim_advance did. */
typedef struct tmp_sim_outcome {
    int status;       /* TMP_OK or an error code */
    int events;       /* TMP_EVENT_* bits of every event in the call */
    double t_stop;    /* time reached, s (t_end unless an error or a landing stopped the call) */
    int which_limit;  /* with TMP_ERR_FOLD_LIMIT: the tmp_fold_limit reached */
    double u_stop;    /* compression at t_stop, m */
    int pending;      /* with TMP_SIM_STOP_AT_EVENT: index + 1 of the indicator of the event at t_stop
                         whose update is pending (0: none, t_stop = t_end) */
} tmp_sim_outcome;

/* Optional observer of the events (for logging): called after each event update. */
typedef void (*tmp_sim_event_observer)(void *context, double t, int events, const double x[4],
                                       const tmp_jumper_discrete *disc);

/* Start at time t0 from state x0 (NULL: the release state at compression u0) on the ground. */
void tmp_sim_start(tmp_jumper_sim *s, const tmp_jumper *j, double t0, const double *x0, double u0);

/* Advance to t_end under the constant external force F_ext (N, downward on m2). Events inside
 * the interval are located on the dense output and handled by tmp_jumper_event_update; `stop`
 * (TMP_SIM_*) says where the call may return before t_end (t_stop = the event time). A pending
 * event (TMP_SIM_STOP_AT_EVENT) is updated first.
 * With s->max_steps > 0 the call returns TMP_ERR_WORK_BUDGET after that many integrator steps. */
int tmp_sim_advance(tmp_jumper_sim *s, const tmp_jumper *j, double t_end, double F_ext,
                    const tmp_ode_options *options, int stop, tmp_sim_outcome *out,
                    tmp_sim_event_observer observer, void *observer_context);

/* The event update at the current point (ode.t, ode.x): of the pending event, or of any event
 * whose indicator (apex excepted) is already <= 0 there (e.g. a release that lifts off at once);
 * nothing if there is none. out->events gets what happened. Returns TMP_OK, TMP_ERR_FOLD_LIMIT
 * or TMP_ERR_CHATTER. */
int tmp_sim_event_update(tmp_jumper_sim *s, const tmp_jumper *j, tmp_sim_outcome *out,
                         tmp_sim_event_observer observer, void *observer_context);

/* Results of the paper's release experiment (from rest at u = u_max, F_ext = 0, until landing). */
typedef struct tmp_jump_result {
    double airtime;        /* landing minus lift-off time, s */
    double clearance;      /* highest apex of y1 in flight, m */
    double t_liftoff, t_landing;  /* s */
    double F_max;          /* spring force at u_max, N */
    double stored_energy;  /* spring energy at u_max, J */
    double R_n;            /* nonlinearity ratio (1 for the linear spring) */
    double k_eq;           /* equivalent linear stiffness, N/m */
    double C;              /* damping coefficient, N s/m */
    double H0;             /* resting height, m */
    double steps;          /* accepted integrator steps */
    double rhs_evaluations;
    double t_stop;         /* where the simulation stopped, s (the landing, or a failure) */
    double u_stop;         /* compression there, m */
    int which_limit;       /* after TMP_ERR_FOLD_LIMIT: the tmp_fold_limit reached */
} tmp_jump_result;

/* Run the release jump of a validated jumper (its spring law: the bellow or the equivalent
 * linear spring) until the first landing, giving up at t_max (s). Returns TMP_OK,
 * TMP_ERR_NO_LIFTOFF, TMP_ERR_NO_LANDING, TMP_ERR_FOLD_LIMIT, TMP_ERR_CHATTER or TMP_ERR_SOLVER. */
int tmp_jumper_release_jump(const tmp_jumper *j, const tmp_ode_options *options, double t_max,
                            tmp_jump_result *result);

#ifdef __cplusplus
}
#endif
#endif /* TMP_SIMULATE_H */
