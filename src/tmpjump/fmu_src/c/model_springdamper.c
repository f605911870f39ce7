/*
 * model_springdamper.c -- TMPSpringDamper: the TMP bellow as a nonlinear spring-damper force
 * element (MODEL.md eq. 1 and eqs. 12-13): inputs u, u_dot; outputs F = F_spring + F_damper,
 * F_spring = F(u), F_damper = C u_dot, theta_M, folding_ratio, energy. No states: the outputs
 * are algebraic in the inputs, in Model Exchange and in Co-Simulation alike.
 *
 * A compression outside the reachable range is rejected when it is set (Error in Model
 * Exchange, Discard in Co-Simulation), so the outputs are always those of a valid u.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "TMPSpringDamper_variables.h"
#include "fmu_model.h"
#include "tmp_physics.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* Gravity does not enter the force element; the jumper validation needs a value. */
#define UNUSED_GRAVITY 9.81

typedef struct model_data {
    model_values v;        /* first: the variable table's offsets are relative to it */
    tmp_jumper jumper;     /* the bellow and the damping of the design */
    double k_t;            /* dF/du at the last update, N/m */
    double dtheta_M_du;    /* d theta_M / du at the last update, rad/m */
} model_data;

#define DATA(inst) ((model_data *)(inst)->data)

/* C does not allow empty arrays: the force element has no states, these are never read. */
static const double model_state_nominals_[1] = {1.0};

const tmp_model_info tmp_model = {
    MODEL_IDENTIFIER, MODEL_INSTANTIATION_TOKEN,
    model_variables, MODEL_NUMBER_OF_VARIABLES,
    model_state_vrs, model_derivative_vrs, model_state_nominals_, MODEL_NUMBER_OF_STATES,
    model_event_indicator_vrs, MODEL_NUMBER_OF_EVENT_INDICATORS,
    model_log_categories, MODEL_NUMBER_OF_LOG_CATEGORIES,
    sizeof(model_data),
};

void model_reset(tmp_instance *inst) {
    (void)inst;
}

/* The validated bellow and damping of the parameters in v. Both structs are zeroed first,
 * padding included: no stack bytes in the data block, the same bytes for the same parameters. */
static int derive_jumper(const model_values *v, tmp_jumper *j, char *message, size_t message_size) {
    tmp_jumper_params p;
    memset(&p, 0, sizeof p);
    memset(j, 0, sizeof *j);
    TMP_PARAMS_FROM_VALUES(p, v);
    p.g = UNUSED_GRAVITY;
    p.liftoff = TMP_LIFTOFF_CONTACT_FORCE;
    p.spring = TMP_SPRING_BELLOW;
    return tmp_jumper_init(j, &p, message, message_size);
}

tmp_fmi_status model_prepare(tmp_instance *inst) {
    model_data *d = DATA(inst);
    model_values *v = &d->v;
    char message[300];
    if (derive_jumper(v, &d->jumper, message, sizeof message) != TMP_OK) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "parameters rejected: %s", message);
        return TMP_FMI_ERROR;
    }
    v->H0 = d->jumper.H0;
    v->k_eq = d->jumper.k_eq;
    v->C = d->jumper.C;
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_EVENTS,
            "initialised: H0 = %.9g m, F(u_max) = %.9g N, k_eq = %.9g N/m, C = %.9g N s/m", d->jumper.H0,
            d->jumper.F_max, d->jumper.k_eq, d->jumper.C);
    return TMP_FMI_OK;
}

tmp_fmi_status model_check_input(tmp_instance *inst, unsigned vr, double value) {
    const model_data *d = DATA(inst);
    double theta;
    if (vr != VR_u) return TMP_FMI_OK;
    if (tmp_bellow_theta_M(&d->jumper.bellow, value, &theta) != TMP_OK) {
        const tmp_fmi_status st = inst->interface == TMP_CO_SIMULATION ? TMP_FMI_DISCARD : TMP_FMI_ERROR;
        tmp_log(inst, st, st == TMP_FMI_DISCARD ? TMP_LOG_STATUS_DISCARD : TMP_LOG_STATUS_ERROR,
                "input u = %.9g m (%.9g mm) rejected: outside the reachable range %.9g mm < u < %.9g mm "
                "(theta_M between 90 deg and 0 deg); the previous value is kept",
                value, value * 1e3, d->jumper.bellow.u_lower * 1e3, d->jumper.bellow.u_upper * 1e3);
        return st;
    }
    return TMP_FMI_OK;
}

tmp_fmi_status model_update(tmp_instance *inst) {
    model_data *d = DATA(inst);
    model_values *v = &d->v;
    tmp_bellow_point p;
    if (tmp_bellow_evaluate(&d->jumper.bellow, v->u, &p) != TMP_OK) {
        /* u was checked when it was set; only a parameter change can bring this here */
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "input u = %.9g m is outside the reachable range of the current design", v->u);
        return TMP_FMI_ERROR;
    }
    v->time = inst->core.time;
    v->F_spring = p.F;
    v->F_damper = d->jumper.C * v->u_dot;
    v->F = v->F_spring + v->F_damper;
    v->theta_M = p.theta_M;
    v->folding_ratio = (0.5 * M_PI - p.theta_M) / (0.5 * M_PI);
    v->energy = p.energy;
    d->k_t = p.k_t;
    d->dtheta_M_du = -1.0 / ((double)v->N * v->d * cos(p.theta_M));
    return TMP_FMI_OK;
}

tmp_fmi_status model_event_update(tmp_instance *inst, int *states_changed, int *again) {
    (void)inst;
    *states_changed = 0;
    *again = 0;
    return TMP_FMI_OK;
}

tmp_fmi_status model_do_step(tmp_instance *inst, double t_end, double *t_reached, int *early, int *event_pending) {
    (void)inst;
    *t_reached = t_end; /* algebraic: nothing to integrate, no events */
    *early = 0;
    *event_pending = 0;
    return TMP_FMI_OK;
}

tmp_fmi_status model_partial_derivative(tmp_instance *inst, unsigned unknown, unsigned known, double *value) {
    const model_data *d = DATA(inst);
    const int by_u = known == VR_u, by_rate = known == VR_u_dot;
    if (!by_u && !by_rate) return TMP_FMI_ERROR;
    switch (unknown) {
        case VR_F: *value = by_u ? d->k_t : d->jumper.C; return TMP_FMI_OK;
        case VR_F_spring: *value = by_u ? d->k_t : 0.0; return TMP_FMI_OK;
        case VR_F_damper: *value = by_u ? 0.0 : d->jumper.C; return TMP_FMI_OK;
        case VR_theta_M: *value = by_u ? d->dtheta_M_du : 0.0; return TMP_FMI_OK;
        case VR_folding_ratio: *value = by_u ? -d->dtheta_M_du / (0.5 * M_PI) : 0.0; return TMP_FMI_OK;
        case VR_energy: *value = by_u ? d->v.F_spring : 0.0; return TMP_FMI_OK;
        default: return TMP_FMI_ERROR;
    }
}

int model_check_data(const tmp_instance *inst, const tmp_core *core, const void *block, char *why, size_t n) {
    const model_data *d = (const model_data *)block;
    const model_values *v = &d->v;
    tmp_jumper j;
    char message[300];
    double theta;
    (void)inst;
    /* k_t and dtheta_M_du, the slopes of the last update, are not checked: a deserialized state's
     * values are recomputed (model_update) before any use, and the FMU's own state may hold a
     * slope that is not finite at a valid u (the directional derivative then answers Error) */
    if (!core->prepared || core->parameters_dirty) return 1; /* the derived part is rebuilt before use */
    if (derive_jumper(v, &j, message, sizeof message) != TMP_OK) {
        snprintf(why, n, "parameters: %s", message);
        return 0;
    }
    if (memcmp(&j, &d->jumper, sizeof j) != 0 || v->H0 != j.H0 || v->k_eq != j.k_eq || v->C != j.C) {
        snprintf(why, n, "the derived constants (H0, k_eq, C, the crease constants) are not those of the parameters");
        return 0;
    }
    /* u is checked against the design when the run starts (exitInitializationMode) */
    if ((core->state & (TMP_STATE_EVENT | TMP_STATE_CONTINUOUS_TIME | TMP_STATE_STEP | TMP_STATE_STEP_DISCARDED)) &&
        tmp_bellow_theta_M(&j.bellow, v->u, &theta) != TMP_OK) {
        snprintf(why, n, "input u = %g m is outside the reachable range of the design", v->u);
        return 0;
    }
    return 1;
}
