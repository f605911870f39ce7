/*
 * model_jumper.c -- TMPJumper: the two-mass TMP jumper with ground contact (MODEL.md, "Jump
 * dynamics"), for Model Exchange and Co-Simulation. The hooks of fmu_model.h on top of the
 * physics (tmp_physics.h) and the hybrid simulation (tmp_simulate.h).
 *
 * Model Exchange: four continuous states [y1, v1, y2, v2]; five event indicators (lift-off,
 * landing, apex, full stretch, full folding); the event update switches the mode and resets
 * v1 := 0 at landing, with the state moved just past the switching surface after lift-off
 * (tmp_jumper_event_update). Co-Simulation: doStep runs the internal Dormand-Prince 5(4)
 * integrator, which locates every event inside the step, so the accuracy does not depend on
 * the communication step size. FMI 3 masters may ask for more (fmu_model.h, tmp_cs_options):
 * with eventModeUsed and earlyReturnAllowed doStep returns at each lift-off, landing and apex
 * before its update (the outputs are the state just before the event), which the master's
 * fmi3UpdateDiscreteStates then applies; with an intermediate-update callback the master is
 * called at each event (after its update when the FMU handles it itself) and may ask for an
 * early return.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "TMPJumper_variables.h"
#include "fmu_model.h"
#include "tmp_physics.h"
#include "tmp_simulate.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The launch (the first flight) and the best flight so far, beside sim.disc, which keeps only the
 * latest flight: after the release jump the jumper rebounds into small hops, and a user reading the
 * outputs at the end of a simulation wants the jump, not the last hop. Times in s, heights in m. */
typedef struct flight_records {
    double launch_t_liftoff, launch_t_landing, launch_airtime, launch_clearance;
    double best_airtime, best_clearance; /* over the completed flights */
} flight_records;

typedef struct model_data {
    model_values v;          /* first: the variable table's offsets are relative to it */
    tmp_jumper jumper;       /* validated parameters and derived constants */
    tmp_jumper_sim sim;      /* sim.disc: mode and flights (both interfaces); the rest: CS engine */
    tmp_ode_options ode;     /* CS integrator tolerances */
    double A[4][4], B[4];    /* Jacobian at the last update, when jacobian_valid */
    double k_t;              /* spring stiffness dF/du at the last update, N/m, when jacobian_valid */
    double t_last_switch;    /* ME chatter guard */
    int quick_switches;
    int jacobian_valid;      /* A, B, k_t belong to the current state and mode (see jacobian) */
    flight_records flights;  /* launch and best flight (both interfaces) */
    double t_seen, h_seen;   /* ME: the latest time of an update and the importer's last step to it, s */
} model_data;

#define DATA(inst) ((model_data *)(inst)->data)

static const double model_state_nominals_[MODEL_NUMBER_OF_STATES] = {1.0, 1.0, 1.0, 1.0};

const tmp_model_info tmp_model = {
    MODEL_IDENTIFIER, MODEL_INSTANTIATION_TOKEN,
    model_variables, MODEL_NUMBER_OF_VARIABLES,
    model_state_vrs, model_derivative_vrs, model_state_nominals_, MODEL_NUMBER_OF_STATES,
    model_event_indicator_vrs, MODEL_NUMBER_OF_EVENT_INDICATORS,
    model_log_categories, MODEL_NUMBER_OF_LOG_CATEGORIES,
    sizeof(model_data),
};

static void get_state(const model_values *v, double x[4]) {
    x[0] = v->y1;
    x[1] = v->v1;
    x[2] = v->y2;
    x[3] = v->v2;
}

static void put_state(model_values *v, const double x[4]) {
    v->y1 = x[0];
    v->v1 = x[1];
    v->y2 = x[2];
    v->v2 = x[3];
}

/* Update the launch and best-flight records after an event update that did `events`. A landing may
 * start the next flight at once: then disc already holds the new flight, and the completed one is
 * airtime / landed_clearance / t_landing. */
static void record_flights(flight_records *r, int events, const tmp_jumper_discrete *disc) {
    if (events & TMP_EVENT_LANDING) {
        if (disc->landings == 1) {
            r->launch_t_landing = disc->t_landing;
            r->launch_airtime = disc->airtime;
            r->launch_clearance = disc->landed_clearance;
        }
        r->best_airtime = fmax(r->best_airtime, disc->airtime);
        r->best_clearance = fmax(r->best_clearance, disc->landed_clearance);
    }
    if ((events & TMP_EVENT_LIFTOFF) && disc->jumps == 1) r->launch_t_liftoff = disc->t_liftoff;
}

void model_reset(tmp_instance *inst) {
    model_data *d = DATA(inst);
    tmp_jumper_discrete_init(&d->sim.disc);
    memset(&d->flights, 0, sizeof d->flights);
    d->jacobian_valid = 0;
    d->t_last_switch = -INFINITY;
    d->quick_switches = 0;
}

/* The validated jumper of the parameters in v. Both structs are zeroed first, padding included,
 * so that the data block (and a serialized FMU state) holds no bytes from the stack and the same
 * parameters always give the same bytes (model_check_data compares them). */
static int derive_jumper(const model_values *v, tmp_jumper *j, char *message, size_t message_size) {
    tmp_jumper_params p;
    memset(&p, 0, sizeof p);
    memset(j, 0, sizeof *j);
    TMP_PARAMS_FROM_VALUES(p, v);
    p.g = v->g;
    p.liftoff = v->liftoff;
    p.spring = TMP_SPRING_BELLOW;
    return tmp_jumper_init(j, &p, message, message_size);
}

/* The CS integrator's options for the master's tolerance (if it gave one). */
static tmp_ode_options ode_options(const tmp_core *core) {
    tmp_ode_options o = tmp_ode_default_options();
    if (core->tolerance_defined) {
        /* The master's relative tolerance, kept within what the engine handles well. */
        o.rtol = fmin(fmax(core->tolerance, 1e-13), 1e-3);
        o.atol = 1e-2 * o.rtol;
    }
    return o;
}

tmp_fmi_status model_prepare(tmp_instance *inst) {
    model_data *d = DATA(inst);
    model_values *v = &d->v;
    char message[300];
    double x[4];
    if (derive_jumper(v, &d->jumper, message, sizeof message) != TMP_OK) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "parameters rejected: %s", message);
        return TMP_FMI_ERROR;
    }
    {
        const tmp_bellow *b = &d->jumper.bellow;
        if (!(isfinite(v->u0) && v->u0 > b->u_lower && v->u0 < b->u_upper)) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                    "parameters rejected: invalid u0 = %.6g m (%.6g mm): allowed %.6g mm < u0 < %.6g mm (the reachable range)",
                    v->u0, v->u0 * 1e3, b->u_lower * 1e3, b->u_upper * 1e3);
            return TMP_FMI_ERROR;
        }
    }
    v->H0 = d->jumper.H0;
    v->k_eq = d->jumper.k_eq;
    v->C = d->jumper.C;
    /* At rest on the ground at u0; CS keeps the state in its engine, ME in the variables. */
    tmp_sim_start(&d->sim, &d->jumper, inst->core.time, NULL, v->u0);
    d->sim.step_past_end = 1; /* CS: steps may pass the communication point (tmp_simulate.h) */
    memcpy(x, d->sim.ode.x, sizeof x);
    put_state(v, x);
    d->ode = ode_options(&inst->core);
    model_reset(inst);
    d->t_seen = inst->core.time;
    d->h_seen = 0.0;
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_EVENTS,
            "initialised: H0 = %.9g m, F(u_max) = %.9g N, k_eq = %.9g N/m, C = %.9g N s/m, u0 = %.9g m",
            d->jumper.H0, d->jumper.F_max, d->jumper.k_eq, d->jumper.C, v->u0);
    return TMP_FMI_OK;
}

tmp_fmi_status model_check_input(tmp_instance *inst, unsigned vr, double value) {
    (void)inst;
    (void)vr;
    (void)value; /* F_ext: any finite force (finiteness is checked by the glue) */
    return TMP_FMI_OK;
}

/* The ground reaction, the derivatives and the event indicators at state x in a mode, all from
 * the one evaluation of the spring's forces f (tmp_jumper_forces_at): tmp_physics.c's *_from
 * functions, so the values are bit for bit those of tmp_jumper_field, while the update pays one
 * bellow evaluation instead of four on the ground (tests/test_native_fmu_behaviour.py compares
 * them with tmp_jumper_field). */
static void force_balance(const tmp_jumper *j, const double x[4], int mode, const tmp_jumper_forces *f,
                          model_values *v) {
    double dx[4], z[TMP_NUMBER_OF_EVENT_INDICATORS];
    tmp_jumper_derivatives_from(j, x, mode, v->F_ext, f, dx);
    tmp_jumper_event_indicators_from(j, x, mode, f, z);
    v->R_ground = mode == TMP_GROUND ? tmp_jumper_ground_reaction_from(j, f) : 0.0;
    v->der_y1 = dx[0];
    v->der_v1 = dx[1];
    v->der_y2 = dx[2];
    v->der_v2 = dx[3];
    v->liftoff_indicator = z[TMP_Z_LIFTOFF];
    v->landing_indicator = z[TMP_Z_LANDING];
    v->apex_indicator = z[TMP_Z_APEX];
    v->stretch_indicator = z[TMP_Z_STRETCH];
    v->fold_indicator = z[TMP_Z_FOLDED];
}

tmp_fmi_status model_update(tmp_instance *inst) {
    model_data *d = DATA(inst);
    model_values *v = &d->v;
    const tmp_jumper *j = &d->jumper;
    const tmp_jumper_discrete *disc = &d->sim.disc;
    double x[4];
    get_state(v, x);
    if (inst->core.time > d->t_seen) { /* the importer's step, for the fold-limit message */
        d->h_seen = inst->core.time - d->t_seen;
        d->t_seen = inst->core.time;
    }
    v->time = inst->core.time;
    {
        tmp_jumper_forces f;
        tmp_jumper_forces_at(j, x, &f);
        v->u = f.u;
        v->F_spring = f.F_spring;
        v->F_damper = f.F_damper;
        force_balance(j, x, disc->mode, &f, v);
    }
    v->airborne = disc->mode == TMP_FLIGHT;
    v->airtime = disc->airtime;
    v->t_liftoff = disc->t_liftoff;
    v->t_landing = disc->t_landing;
    v->jumps = disc->jumps;
    v->clearance = (disc->mode == TMP_FLIGHT && x[0] > disc->clearance) ? x[0] : disc->clearance;
    {
        /* During the first flight the launch's clearance is the current one; the best flight's
         * clearance counts the current flight too. */
        const flight_records *r = &d->flights;
        const int in_flight = disc->mode == TMP_FLIGHT;
        v->launch_t_liftoff = r->launch_t_liftoff;
        v->launch_t_landing = r->launch_t_landing;
        v->launch_airtime = r->launch_airtime;
        v->launch_clearance = (in_flight && disc->landings == 0) ? v->clearance : r->launch_clearance;
        v->best_airtime = r->best_airtime;
        v->best_clearance = in_flight ? fmax(r->best_clearance, v->clearance) : r->best_clearance;
    }
    /* the Jacobian waits until a directional derivative asks for it (jacobian) */
    d->jacobian_valid = 0;
    return TMP_FMI_OK;
}

/* The fold-limit and chatter messages with this status (Error in Model Exchange and Co-Simulation
 * event mode, Discard of a doStep). */
static void log_fold_limit(tmp_instance *inst, tmp_fmi_status status, int category, double t, int which, double u) {
    char message[200];
    tmp_fold_limit_message(message, sizeof message, t, which, u);
    tmp_log(inst, status, category, "%s", message);
}

static void log_chatter(tmp_instance *inst, tmp_fmi_status status, int category, double t) {
    char message[200];
    tmp_chatter_message(message, sizeof message, t);
    tmp_log(inst, status, category, "%s", message);
}

static void log_events(tmp_instance *inst, double t, int events, const double x[4], const tmp_jumper_discrete *disc) {
    if (!tmp_log_enabled(inst, TMP_LOG_EVENTS)) return;
    if (events & TMP_EVENT_LANDING) {
        tmp_log(inst, TMP_FMI_OK, TMP_LOG_EVENTS, "landing at t = %.12g s: airtime %.12g s, clearance %.12g m",
                t, disc->airtime, disc->landed_clearance); /* the landed flight's, also when the next one began */
    }
    if (events & TMP_EVENT_LIFTOFF) {
        tmp_log(inst, TMP_FMI_OK, TMP_LOG_EVENTS, "lift-off at t = %.12g s (jump %d), y2 = %.12g m", t, disc->jumps,
                x[2]);
    }
    if ((events & TMP_EVENT_APEX) && !(events & (TMP_EVENT_LANDING | TMP_EVENT_LIFTOFF))) {
        tmp_log(inst, TMP_FMI_OK, TMP_LOG_EVENTS, "event in flight at t = %.12g s: y1 = %.12g m, v1 = %.6g m/s", t,
                x[0], x[1]);
    }
}

static void observe(void *context, double t, int events, const double x[4], const tmp_jumper_discrete *disc) {
    tmp_instance *inst = (tmp_instance *)context;
    record_flights(&DATA(inst)->flights, events, disc);
    log_events(inst, t, events, x, disc);
}

/* Co-Simulation event mode: the update of the event doStep stopped at (or of one due now). */
static tmp_fmi_status cs_event_update(tmp_instance *inst, int *states_changed, int *again) {
    model_data *d = DATA(inst);
    tmp_sim_outcome out;
    const int st = tmp_sim_event_update(&d->sim, &d->jumper, &out, observe, inst);
    put_state(&d->v, d->sim.ode.x);
    *states_changed = 0;
    *again = 0;
    if (st == TMP_ERR_FOLD_LIMIT) {
        log_fold_limit(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, out.t_stop, out.which_limit, out.u_stop);
        return TMP_FMI_ERROR;
    }
    if (st == TMP_ERR_CHATTER) {
        log_chatter(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, out.t_stop);
        return TMP_FMI_ERROR;
    }
    return TMP_FMI_OK;
}

tmp_fmi_status model_event_update(tmp_instance *inst, int *states_changed, int *again) {
    model_data *d = DATA(inst);
    const double t = inst->core.time;
    double x[4];
    int events = 0, changed = 0, limit = 0, st;
    const int mode_before = d->sim.disc.mode;
    if (inst->interface == TMP_CO_SIMULATION) return cs_event_update(inst, states_changed, again);
    get_state(&d->v, x);
    *again = 0;
    st = tmp_jumper_event_update(&d->jumper, t, x, &d->sim.disc, &events, &changed, &limit);
    if (st == TMP_ERR_FOLD_LIMIT) {
        /* Often not the physics but a naive importer: explicit Euler at a fixed step gains energy
         * on this lightly damped contact each step; measured with fmpy's Euler, the start-value
         * design runs up to 2.3e-4 s = 0.23 C/k_eq (docs/MODEL.md, fmu_src/c/README.md). */
        char message[200];
        tmp_fold_limit_message(message, sizeof message, t, limit, tmp_jumper_compression(&d->jumper, x));
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s. If the importer integrates with fixed steps (its last step here: %.3g s), an explicit method such "
                "as Euler can cause this: use a variable-step solver (e.g. CVode) or a smaller step, well below "
                "C/k_eq = %.3g s (the start values need h <= 2.3e-4 s with explicit Euler; the DefaultExperiment "
                "stepSize 1e-4 s works)",
                message, d->h_seen, d->jumper.C / d->jumper.k_eq);
        return TMP_FMI_ERROR;
    }
    if (changed) put_state(&d->v, x);
    *states_changed = changed;
    record_flights(&d->flights, events, &d->sim.disc);
    log_events(inst, t, events, x, &d->sim.disc);
    if ((d->sim.disc.mode != mode_before || (events & TMP_EVENT_LANDING)) &&
        tmp_chatter_switch(t, &d->t_last_switch, &d->quick_switches)) {
        log_chatter(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, t);
        return TMP_FMI_ERROR;
    }
    return TMP_FMI_OK;
}

static const char *event_name(int indicator) {
    switch (indicator) {
        case TMP_Z_LIFTOFF: return "lift-off";
        case TMP_Z_LANDING: return "landing";
        default: return "apex";
    }
}

/* Work bound of one doStep, in integrator steps (accepted and rejected; about a microsecond
 * each): a step that needs more (a stiff design, a very long communication step with the jumper
 * still moving) stops at the time reached -- Discard, or an early return in FMI 3 when the
 * master allows it -- instead of running for minutes. */
#define WORK_BUDGET_STEPS 100000L
/* Integrator steps between two checks for a jumper at rest (see at_rest). */
#define REST_CHECK_STEPS 2000L

/* Does the jumper rest? On the ground, with the ground pushing (no lift-off ahead), a stable
 * spring (k_t > 0, damped) and m2 within the integrator's position tolerance of its static
 * equilibrium, F(u) = m2 g + F_ext, with the amplitude sqrt(offset^2 + (v2/omega)^2) of what is
 * left of its oscillation. Then the rest of a doStep is that equilibrium: a long quiet interval
 * costs O(1) instead of stability-limited explicit steps, at an error below the tolerance. */
static int at_rest(const model_data *d, double F_ext, double *y2_rest) {
    const tmp_jumper *j = &d->jumper;
    const double *x = d->sim.ode.x;
    double u, F, k_t, offset, omega2, amplitude2, tol;
    if (d->sim.disc.mode != TMP_GROUND || !(d->jumper.C > 0.0) || d->sim.event_pending) return 0;
    if (!(tmp_jumper_liftoff_indicator(j, x) > 0.0)) return 0;
    u = tmp_jumper_compression(j, x);
    F = tmp_jumper_spring_force(j, u);
    k_t = tmp_jumper_spring_stiffness(j, u);
    if (!(k_t > 0.0)) return 0;
    offset = (F - j->p.m2 * j->p.g - F_ext) / k_t; /* m2 rests this much higher */
    omega2 = k_t / j->p.m2;
    amplitude2 = offset * offset + x[3] * x[3] / omega2;
    tol = d->ode.atol + d->ode.rtol * fabs(x[2]);
    if (!(amplitude2 <= tol * tol)) return 0;
    *y2_rest = x[2] + offset;
    return 1;
}

/* tmp_sim_advance under the work bound: in pieces of REST_CHECK_STEPS integrator steps, with a
 * check for rest between them; TMP_ERR_WORK_BUDGET once *work (this doStep's steps so far)
 * reaches WORK_BUDGET_STEPS. */
static int advance_bounded(tmp_instance *inst, double t_stop, int stop, tmp_sim_outcome *out, long *work) {
    model_data *d = DATA(inst);
    int st;
    d->sim.max_steps = REST_CHECK_STEPS;
    for (;;) {
        const long before = d->sim.ode.n_steps + d->sim.ode.n_rejected;
        double y2_rest;
        st = tmp_sim_advance(&d->sim, &d->jumper, t_stop, d->v.F_ext, &d->ode, stop, out, observe, inst);
        *work += d->sim.ode.n_steps + d->sim.ode.n_rejected - before;
        if (st != TMP_ERR_WORK_BUDGET) return st;
        if (at_rest(d, d->v.F_ext, &y2_rest)) {
            const double x[4] = {0.0, 0.0, y2_rest, 0.0};
            tmp_log(inst, TMP_FMI_OK, TMP_LOG_EVENTS, "at rest on the ground from t = %.12g s (y2 = %.12g m) to %.12g s",
                    d->sim.ode.t, y2_rest, t_stop);
            tmp_ode_restart(&d->sim.ode, t_stop, x);
            d->sim.ahead_valid = 0;
            out->t_stop = t_stop;
            out->pending = 0;
            out->status = TMP_OK;
            return TMP_OK;
        }
        if (*work >= WORK_BUDGET_STEPS) return st;
    }
}

/* Advance to t_end, stopping at the events when the master asked for event mode (with early
 * return) or for intermediate updates. Returns a TMP_* status; *early and *event_pending as in
 * model_do_step; *work counts the integrator steps taken. */
static int advance_cs(tmp_instance *inst, double t_end, tmp_sim_outcome *out, int *early, int *event_pending,
                      long *work) {
    model_data *d = DATA(inst);
    const tmp_cs_options *cs = &inst->cs;
    const int event_mode = cs->event_mode_used && cs->early_return_allowed;
    const int stop = (event_mode || cs->intermediate_update) ? TMP_SIM_STOP_AT_EVENT : TMP_SIM_RUN_THROUGH;
    double t_stop = t_end;
    int st;
    for (;;) {
        double t_event, t_return;
        st = advance_bounded(inst, t_stop, stop, out, work);
        put_state(&d->v, d->sim.ode.x);
        if (st != TMP_OK || !out->pending) break;
        t_event = out->t_stop;
        if (event_mode) {
            /* return on the event; fmi3UpdateDiscreteStates applies its update */
            tmp_log(inst, TMP_FMI_OK, TMP_LOG_EVENTS, "doStep returns at the %s at t = %.17g s (eventHandlingNeeded)",
                    event_name(out->pending - 1), t_event);
            tmp_intermediate_update(inst, t_event, 0, &t_return);
            *early = 1;
            *event_pending = 1;
            return TMP_OK;
        }
        st = tmp_sim_event_update(&d->sim, &d->jumper, out, observe, inst);
        put_state(&d->v, d->sim.ode.x);
        if (st != TMP_OK) break;
        if (tmp_intermediate_update(inst, t_event, cs->early_return_allowed, &t_return)) {
            /* the master's early return: at its time if that lies ahead in this step, else here */
            t_stop = fmin(t_stop, fmax(t_return, t_event));
            *early = t_stop < t_end;
            if (t_stop <= t_event) break;
        }
    }
    return st;
}

tmp_fmi_status model_do_step(tmp_instance *inst, double t_end, double *t_reached, int *early, int *event_pending) {
    tmp_sim_outcome out;
    long work = 0;
    int st;
    *early = 0;
    *event_pending = 0;
    st = advance_cs(inst, t_end, &out, early, event_pending, &work);
    if (st == TMP_ERR_WORK_BUDGET && inst->cs.early_return_allowed) {
        /* FMI 3: an early return at the time reached; the master goes on from there */
        tmp_log(inst, TMP_FMI_OK, TMP_LOG_EVENTS,
                "work bound of one doStep reached: early return at t = %.17g s of the requested %.17g s", out.t_stop,
                t_end);
        *t_reached = out.t_stop;
        *early = 1;
        return TMP_FMI_OK;
    }
    *t_reached = out.t_stop;
    if (st != TMP_OK && st != TMP_ERR_WORK_BUDGET) inst->core.terminated_by_model = 1; /* the model ended */
    switch (st) {
        case TMP_OK:
            return TMP_FMI_OK;
        case TMP_ERR_WORK_BUDGET:
            tmp_log(inst, TMP_FMI_DISCARD, TMP_LOG_STATUS_DISCARD,
                    "work bound of one doStep reached: %ld integrator steps took the jumper to t = %.17g s of the "
                    "requested %.17g s (the state there is valid: lastSuccessfulTime); use shorter communication "
                    "steps, or restore an FMU state and retry with them",
                    work, out.t_stop, t_end);
            return TMP_FMI_DISCARD;
        case TMP_ERR_FOLD_LIMIT:
            log_fold_limit(inst, TMP_FMI_DISCARD, TMP_LOG_STATUS_DISCARD, out.t_stop, out.which_limit, out.u_stop);
            return TMP_FMI_DISCARD;
        case TMP_ERR_CHATTER:
            log_chatter(inst, TMP_FMI_DISCARD, TMP_LOG_STATUS_DISCARD, out.t_stop);
            return TMP_FMI_DISCARD;
        default:
            tmp_log(inst, TMP_FMI_DISCARD, TMP_LOG_STATUS_DISCARD,
                    "the internal integrator failed at t = %.9g s (step size below the resolution of time)", out.t_stop);
            return TMP_FMI_DISCARD;
    }
}

/* Index of a known (state or input) in [y1, v1, y2, v2, F_ext], or -1. */
static int known_index(unsigned vr) {
    switch (vr) {
        case VR_y1: return 0;
        case VR_v1: return 1;
        case VR_y2: return 2;
        case VR_v2: return 3;
        case VR_F_ext: return 4;
        default: return -1;
    }
}

/* A, B and k_t at the current state and mode, computed at the first partial derivative after an
 * update: they need the bellow stiffness, a full bellow evaluation, which an importer that never
 * asks for derivatives (every CS step, every ME right-hand side) should not pay for. model_update
 * invalidates them; the glue updates the model after every change of time, states, inputs,
 * parameters or mode before it asks for a partial derivative. */
static void jacobian(model_data *d) {
    double x[4];
    if (d->jacobian_valid) return;
    get_state(&d->v, x);
    tmp_jumper_jacobian(&d->jumper, x, d->sim.disc.mode, d->A, d->B);
    d->k_t = tmp_jumper_spring_stiffness(&d->jumper, d->v.u);
    d->jacobian_valid = 1;
}

tmp_fmi_status model_partial_derivative(tmp_instance *inst, unsigned unknown, unsigned known, double *value) {
    model_data *d = DATA(inst);
    const int k = known_index(known);
    double df[5];
    if (k < 0) return TMP_FMI_ERROR;
    jacobian(d);
    /* d(f)/d(known) for the bellow force f = F(u) - C (v2 - v1) */
    df[0] = d->k_t;
    df[1] = d->jumper.C;
    df[2] = -d->k_t;
    df[3] = -d->jumper.C;
    df[4] = 0.0;
    switch (unknown) {
        case VR_der_y1: *value = k < 4 ? d->A[0][k] : d->B[0]; return TMP_FMI_OK;
        case VR_der_v1: *value = k < 4 ? d->A[1][k] : d->B[1]; return TMP_FMI_OK;
        case VR_der_y2: *value = k < 4 ? d->A[2][k] : d->B[2]; return TMP_FMI_OK;
        case VR_der_v2: *value = k < 4 ? d->A[3][k] : d->B[3]; return TMP_FMI_OK;
        case VR_y1: *value = k == 0; return TMP_FMI_OK;
        case VR_v1: *value = k == 1; return TMP_FMI_OK;
        case VR_y2: *value = k == 2; return TMP_FMI_OK;
        case VR_v2: *value = k == 3; return TMP_FMI_OK;
        case VR_u: *value = k == 0 ? 1.0 : (k == 2 ? -1.0 : 0.0); return TMP_FMI_OK;
        case VR_F_spring: *value = (k == 0 || k == 2) ? df[k] : 0.0; return TMP_FMI_OK;
        case VR_F_damper: *value = (k == 1 || k == 3) ? df[k] : 0.0; return TMP_FMI_OK;
        case VR_R_ground: *value = d->sim.disc.mode == TMP_GROUND ? df[k] : 0.0; return TMP_FMI_OK;
        case VR_clearance:
        case VR_launch_clearance:
        case VR_best_clearance:
            /* the clearances follow y1 only while it is the running maximum of the current flight */
            *value = (k == 0 && d->sim.disc.mode == TMP_FLIGHT && d->v.y1 > d->sim.disc.clearance &&
                      (unknown == VR_clearance || (unknown == VR_launch_clearance ? d->sim.disc.landings == 0
                                                                                   : d->v.y1 > d->flights.best_clearance)))
                         ? 1.0 : 0.0;
            return TMP_FMI_OK;
        case VR_airtime:
        case VR_t_liftoff:
        case VR_t_landing:
        case VR_launch_airtime:
        case VR_launch_t_liftoff:
        case VR_launch_t_landing:
        case VR_best_airtime: *value = 0.0; return TMP_FMI_OK;
        default: return TMP_FMI_ERROR;
    }
}

/* ---- checking a deserialized state ------------------------------------------------------------ */


static int invalid(char *why, size_t n, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static int invalid(char *why, size_t n, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vsnprintf(why, n, format, args);
    va_end(args);
    return 0;
}

/* The first of n doubles that is not finite, or -1. */
static int first_not_finite(const double *x, size_t n) {
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i])) return (int)i;
    }
    return -1;
}

/* Time of the last mode switch: -inf before the first one, else finite. */
static int switch_time_ok(double t) {
    return !isnan(t) && t != INFINITY;
}

/* The integrator's state (the public fields of tmp_ode.h): its dimension, finite numbers where
 * they are live, flags. (The stage scratch K is not checked: a rejected trial may leave any value
 * there, and the next step overwrites it.) */
static int check_integrator(const tmp_ode *o, char *why, size_t n) {
    int k;
    if (o->n != TMP_NUMBER_OF_STATES) return invalid(why, n, "sim.ode.n = %d, the jumper has %d states", o->n, TMP_NUMBER_OF_STATES);
    if (!(isfinite(o->t) && isfinite(o->h) && o->h >= 0.0 && isfinite(o->err_accepted) && o->err_accepted >= 0.0 &&
          isfinite(o->h_accepted) && o->h_accepted >= 0.0))
        return invalid(why, n, "sim.ode: t = %g, h = %g, err_accepted = %g, h_accepted = %g (finite, h >= 0)", o->t,
                       o->h, o->err_accepted, o->h_accepted);
    if ((k = first_not_finite(o->x, TMP_ODE_MAX_DIM)) >= 0) return invalid(why, n, "sim.ode.x[%d] = %g", k, o->x[k]);
    if (!(tmp_is_flag(o->have_f) && tmp_is_flag(o->have_step) && tmp_is_flag(o->have_dense) &&
          tmp_is_flag(o->rejected_last)) ||
        (o->have_dense && !o->have_step))
        return invalid(why, n, "sim.ode flags have_f = %d, have_step = %d, have_dense = %d, rejected_last = %d (0 or 1)",
                       o->have_f, o->have_step, o->have_dense, o->rejected_last);
    if (o->have_f && (k = first_not_finite(o->f0, TMP_ODE_MAX_DIM)) >= 0)
        return invalid(why, n, "sim.ode.f0[%d] = %g", k, o->f0[k]);
    if (o->have_step && (!(isfinite(o->t_old) && isfinite(o->h_last)) || first_not_finite(o->x_old, TMP_ODE_MAX_DIM) >= 0))
        return invalid(why, n, "sim.ode: the last step (t_old = %g, h_last = %g, x_old) is not finite", o->t_old, o->h_last);
    if (o->have_dense && (k = first_not_finite(&o->dense[0][0], sizeof o->dense / sizeof(double))) >= 0)
        return invalid(why, n, "sim.ode.dense[%d] is not finite", k);
    if (o->n_steps < 0 || o->n_rejected < 0 || o->n_rhs < 0)
        return invalid(why, n, "sim.ode counters %ld, %ld, %ld (>= 0)", o->n_steps, o->n_rejected, o->n_rhs);
    return 1;
}

/* The mode and the flight record. */
static int check_discrete(const tmp_jumper_discrete *disc, char *why, size_t n) {
    if (disc->mode != TMP_GROUND && disc->mode != TMP_FLIGHT)
        return invalid(why, n, "sim.disc.mode = %d is neither 0 (ground) nor 1 (flight)", disc->mode);
    if (disc->jumps < 0 || disc->landings < 0 || disc->landings > disc->jumps ||
        disc->jumps > disc->landings + 1 || (disc->mode == TMP_FLIGHT && disc->jumps != disc->landings + 1) ||
        (disc->mode == TMP_GROUND && disc->jumps != disc->landings))
        return invalid(why, n, "sim.disc: %d jumps, %d landings in mode %d", disc->jumps, disc->landings, disc->mode);
    {
        const double x[5] = {disc->t_liftoff, disc->t_landing, disc->airtime, disc->clearance, disc->landed_clearance};
        const int k = first_not_finite(x, 5);
        if (k >= 0) return invalid(why, n, "sim.disc: a time or height is not finite (%g)", x[k]);
        if (disc->airtime < 0.0 || disc->clearance < 0.0 || disc->landed_clearance < 0.0)
            return invalid(why, n, "sim.disc: airtime %g s, clearances %g m, %g m (>= 0)", disc->airtime,
                           disc->clearance, disc->landed_clearance);
    }
    return 1;
}

/* The step kept past the last communication point (sim.ahead) against what it claims: the next
 * doStep goes on with it when its presented point is the current one (tmp_simulate.c), so a value
 * in range is not enough. It must be the step [t_old, t] from x_old to x whose dense output gives
 * the presented point and whose end indicators are those of its end state, bit for bit (the same
 * operations as when it was taken). */
static int check_ahead(const tmp_jumper_sim *s, const tmp_jumper *j, char *why, size_t n) {
    const tmp_ode *a = &s->ahead;
    double x[4], z[TMP_NUMBER_OF_EVENT_INDICATORS];
    if (!a->have_step || !(a->h_last > 0.0) || a->t_old + a->h_last != a->t)
        return invalid(why, n, "sim.ahead: the kept step [%.17g, %.17g] s of size %.17g s is not one step", a->t_old,
                       a->t, a->h_last);
    if (!(a->t_old <= s->ahead_t_from && s->ahead_t_from <= s->ahead_t_out))
        return invalid(why, n, "sim.ahead: events handled up to %.17g s, outside its step [%.17g, %.17g] s",
                       s->ahead_t_from, a->t_old, s->ahead_t_out);
    for (int i = 0; i < 4; i++) {
        if (a->dense[0][i] != a->x[i] - a->x_old[i])
            return invalid(why, n, "sim.ahead: its dense output does not join x_old[%d] to x[%d]", i, i);
    }
    tmp_ode_dense(a, s->ahead_t_out, x);
    if (memcmp(x, s->ahead_x_out, sizeof x) != 0)
        return invalid(why, n, "sim.ahead: the presented point is not its dense output at %.17g s", s->ahead_t_out);
    tmp_jumper_event_indicators(j, a->x, s->ahead_mode, z);
    if (memcmp(z, s->ahead_z1, sizeof z) != 0)
        return invalid(why, n, "sim.ahead: the event indicators at its end are not those of its end state");
    return 1;
}

/* The launch and best-flight records against the flights counted in sim.disc (record_flights):
 * nothing before the first lift-off or landing, the launch no later than the latest flight and
 * within the best; in Co-Simulation, where time only goes forward, no event after the FMU's time. */
static int check_flights(const flight_records *r, const tmp_jumper_discrete *disc, int cs, double time, char *why,
                         size_t n) {
    if (disc->jumps == 0 && (r->launch_t_liftoff != 0.0 || disc->t_liftoff != 0.0))
        return invalid(why, n, "flight records: a lift-off at %g s before the first jump", r->launch_t_liftoff);
    if (disc->landings == 0 &&
        (r->launch_t_landing != 0.0 || r->launch_airtime != 0.0 || r->launch_clearance != 0.0 || r->best_airtime != 0.0 ||
         r->best_clearance != 0.0 || disc->t_landing != 0.0 || disc->airtime != 0.0 || disc->landed_clearance != 0.0))
        return invalid(why, n, "flight records: a landing at %g s before the first landing", r->launch_t_landing);
    if (disc->jumps > 0 && !(r->launch_t_liftoff <= disc->t_liftoff))
        return invalid(why, n, "flight records: the launch at %.17g s after the latest lift-off at %.17g s",
                       r->launch_t_liftoff, disc->t_liftoff);
    if (disc->landings > 0 &&
        !(r->launch_t_liftoff <= r->launch_t_landing && r->launch_t_landing <= disc->t_landing &&
          r->launch_airtime <= r->best_airtime && disc->airtime <= r->best_airtime &&
          r->launch_clearance <= r->best_clearance && disc->landed_clearance <= r->best_clearance))
        return invalid(why, n, "flight records: launch %.17g s to %.17g s (airtime %g s, clearance %g m), best %g s, "
                       "%g m, latest landing %.17g s: not in order",
                       r->launch_t_liftoff, r->launch_t_landing, r->launch_airtime, r->launch_clearance,
                       r->best_airtime, r->best_clearance, disc->t_landing);
    if (cs && ((disc->jumps > 0 && !(disc->t_liftoff <= time)) || (disc->landings > 0 && !(disc->t_landing <= time))))
        return invalid(why, n, "flight records: an event at %.17g s / %.17g s after the FMU's time %.17g s",
                       disc->t_liftoff, disc->t_landing, time);
    return 1;
}

int model_check_data(const tmp_instance *inst, const tmp_core *core, const void *block, char *why, size_t n) {
    const model_data *d = (const model_data *)block;
    const model_values *v = &d->v;
    const tmp_jumper_sim *s = &d->sim;
    const int cs = inst->interface == TMP_CO_SIMULATION;
    tmp_jumper j;
    tmp_ode_options o;
    char message[300];
    double x[4];
    int k;

    /* Until the model is prepared from its current parameters, model_prepare rebuilds everything
     * here before any of it is used (and before initialisation ends it must be: check_core). */
    if (!core->prepared || core->parameters_dirty) return 1;
    if (!check_discrete(&s->disc, why, n) || !check_integrator(&s->ode, why, n)) return 0;
    if (!switch_time_ok(s->t_last_switch) || !switch_time_ok(d->t_last_switch))
        return invalid(why, n, "time of the last mode switch %g / %g (-inf or finite)", s->t_last_switch, d->t_last_switch);
    if (s->quick_switches < 0 || s->quick_switches > TMP_CHATTER_SWITCHES + 1 || d->quick_switches < 0 ||
        d->quick_switches > TMP_CHATTER_SWITCHES + 1)
        return invalid(why, n, "chatter counters %d / %d (0 to %d)", s->quick_switches, d->quick_switches,
                       TMP_CHATTER_SWITCHES + 1);
    if (s->event_pending < 0 || s->event_pending > TMP_NUMBER_OF_EVENT_INDICATORS)
        return invalid(why, n, "sim.event_pending = %d (0 to %d)", s->event_pending, TMP_NUMBER_OF_EVENT_INDICATORS);
    if (s->max_steps < 0 || s->max_steps > REST_CHECK_STEPS)
        return invalid(why, n, "sim.max_steps = %ld (0 to %ld)", s->max_steps, REST_CHECK_STEPS);
    if (!tmp_is_flag(s->step_past_end) || !tmp_is_flag(s->ahead_valid))
        return invalid(why, n, "sim.step_past_end = %d, sim.ahead_valid = %d (0 or 1)", s->step_past_end, s->ahead_valid);
    if (s->ahead_valid) {
        /* the step taken past the last communication point, resumed by the next doStep */
        double numbers[3 + 4 + 2 * TMP_NUMBER_OF_EVENT_INDICATORS];
        numbers[0] = s->ahead_t_from;
        numbers[1] = s->ahead_F_ext;
        numbers[2] = s->ahead_t_out;
        memcpy(numbers + 3, s->ahead_x_out, sizeof s->ahead_x_out);
        memcpy(numbers + 7, s->ahead_z_from, sizeof s->ahead_z_from);
        memcpy(numbers + 7 + TMP_NUMBER_OF_EVENT_INDICATORS, s->ahead_z1, sizeof s->ahead_z1);
        if (!check_integrator(&s->ahead, why, n)) return 0;
        if ((k = first_not_finite(numbers, sizeof numbers / sizeof numbers[0])) >= 0)
            return invalid(why, n, "sim.ahead: a time, state or indicator is not finite (%g)", numbers[k]);
        if ((s->ahead_mode != TMP_GROUND && s->ahead_mode != TMP_FLIGHT) || !s->ahead.have_dense ||
            !(s->ahead_t_from <= s->ahead_t_out && s->ahead_t_out <= s->ahead.t))
            return invalid(why, n, "sim.ahead: mode %d, dense output %d, times %g <= %g <= %g", s->ahead_mode,
                           s->ahead.have_dense, s->ahead_t_from, s->ahead_t_out, s->ahead.t);
    }
    if (!tmp_is_flag(s->ended) || s->which_limit < TMP_LIMIT_NONE || s->which_limit > TMP_LIMIT_FULLY_FOLDED ||
        (s->ended != (s->which_limit != TMP_LIMIT_NONE)))
        return invalid(why, n, "sim.ended = %d with which_limit = %d", s->ended, s->which_limit);
    if ((k = first_not_finite(&d->A[0][0], 16)) >= 0) return invalid(why, n, "Jacobian entry A[%d] is not finite", k);
    {
        const flight_records *r = &d->flights;
        const double x[6] = {r->launch_t_liftoff, r->launch_t_landing, r->launch_airtime, r->launch_clearance,
                             r->best_airtime, r->best_clearance};
        if ((k = first_not_finite(x, 6)) >= 0 || r->launch_airtime < 0.0 || r->launch_clearance < 0.0 ||
            r->best_airtime < 0.0 || r->best_clearance < 0.0)
            return invalid(why, n, "flight records: a time or height is not finite or negative");
        if (!check_flights(r, &s->disc, cs, core->time, why, n)) return 0;
    }
    if (!(isfinite(d->t_seen) && isfinite(d->h_seen) && d->h_seen >= 0.0))
        return invalid(why, n, "t_seen = %g, h_seen = %g (finite, h_seen >= 0)", d->t_seen, d->h_seen);
    if ((k = first_not_finite(d->B, 4)) >= 0 || !isfinite(d->k_t))
        return invalid(why, n, "Jacobian B or spring stiffness k_t is not finite");
    if (!tmp_is_flag(d->jacobian_valid)) return invalid(why, n, "jacobian_valid = %d (0 or 1)", d->jacobian_valid);
    o = ode_options(core);
    /* field by field: the struct has padding where long is 4 bytes (Windows), which memcmp would read */
    if (o.rtol != d->ode.rtol || o.atol != d->ode.atol || o.h_max != d->ode.h_max || o.max_steps != d->ode.max_steps)
        return invalid(why, n, "integrator options rtol = %g, atol = %g, h_max = %g, max_steps = %ld differ from "
                       "those of the tolerance", d->ode.rtol, d->ode.atol, d->ode.h_max, d->ode.max_steps);
    /* derived constants: exactly those of the parameters */
    if (derive_jumper(v, &j, message, sizeof message) != TMP_OK) return invalid(why, n, "parameters: %s", message);
    if (memcmp(&j, &d->jumper, sizeof j) != 0 || v->H0 != j.H0 || v->k_eq != j.k_eq || v->C != j.C)
        return invalid(why, n, "the derived constants (H0, k_eq, C, the crease constants) are not those of the parameters");
    if (!(v->u0 > j.bellow.u_lower && v->u0 < j.bellow.u_upper))
        return invalid(why, n, "u0 = %g m is outside the reachable range", v->u0);
    if (cs && s->ahead_valid && !check_ahead(s, &j, why, n)) return 0;

    /* the continuous state: where this interface keeps it, consistent with the mode */
    if (cs) {
        memcpy(x, s->ode.x, sizeof x);
        if (fabs(s->ode.t - core->time) > 1e-9 * fmax(1.0, fabs(core->time)))
            return invalid(why, n, "integrator time %.17g s differs from the FMU's time %.17g s", s->ode.t, core->time);
        if (v->y1 != x[0] || v->v1 != x[1] || v->y2 != x[2] || v->v2 != x[3])
            return invalid(why, n, "the state outputs differ from the integrator's state");
        if (s->disc.mode == TMP_GROUND && (x[0] != 0.0 || x[1] != 0.0))
            return invalid(why, n, "on the ground with y1 = %g m, v1 = %g m/s (both 0 there)", x[0], x[1]);
        {
            const double u = tmp_jumper_compression(&j, x);
            if (s->ended) {
                /* A run that ended at a fold limit stops where the limit's indicator was located,
                 * which can lie a hair beyond the reachable range (the located time's last ulps
                 * times du/dt): it must lie at or past the limit it reports. */
                if (tmp_jumper_fold_limit(&j, u) != s->which_limit)
                    return invalid(why, n, "the run ended at %s but its compression u = %g m is not there",
                                   s->which_limit == TMP_LIMIT_FULLY_FOLDED ? "the fully folded limit" : "full stretch", u);
            } else if (!(u >= j.bellow.u_lower && u <= j.bellow.u_upper)) {
                return invalid(why, n, "compression u = %g m outside the reachable range [%g, %g] m", u, j.bellow.u_lower,
                               j.bellow.u_upper);
            }
        }
    } else {
        /* Model Exchange: the importer sets the continuous state (any finite value, also y1 < 0
         * on the ground, fmi2SetContinuousStates takes it), and the FMU must take back every
         * state it can be brought to */
        get_state(v, x);
    }
    if (!core->values_dirty && d->jacobian_valid) {
        /* a cached Jacobian is served as it is (until the next update drops it): it must be the
         * one of this state and mode, bit for bit */
        double A[4][4], B[4];
        tmp_jumper_jacobian(&j, x, s->disc.mode, A, B);
        if (memcmp(A, d->A, sizeof A) != 0 || memcmp(B, d->B, sizeof B) != 0 ||
            tmp_jumper_spring_stiffness(&j, tmp_jumper_compression(&j, x)) != d->k_t)
            return invalid(why, n, "the cached Jacobian (jacobian_valid = 1) is not that of the state and mode");
    }
    return 1;
}
