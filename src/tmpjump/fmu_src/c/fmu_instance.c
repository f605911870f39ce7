/*
 * fmu_instance.c -- the FMI machinery shared by FMI 2 and FMI 3; see fmu_instance.h.
 *
 * Rules kept here for both standards:
 * - an illegal call sequence is answered with Error and a message naming the function, the
 *   state and the interface; the instance stays in its state, so a master can recover;
 * - a model failure (invalid parameters at the end of initialisation, a fold limit in Model
 *   Exchange) is an Error that moves the instance to its error state, where only getters,
 *   reset and freeInstance are allowed;
 * - inputs must be finite and inside their declared min/max: any other input is rejected (not
 *   stored) with Error in Model Exchange and Discard in Co-Simulation, so no output is ever
 *   computed from it;
 * - no status OK with a NaN or inf: after every model update every computed Real is checked,
 *   a non-finite one is an Error (Model Exchange) or a Discard of the step (Co-Simulation);
 * - after a Co-Simulation doStep answered Discard the instance is in Step Discarded (FMI 2
 *   "stepFailed"): getters, FMU states, terminate, reset and freeInstance only;
 * - a serialized FMU state ends with an integrity digest over all its bytes; a deserialized one
 *   is checked against it, then field by field (tmp_deserialize) before it can be set, and its
 *   computed values are recomputed from it at the next read;
 * - messages with a status above OK are always sent to the logger; logEvents and logCalls
 *   only when enabled through setDebugLogging.
 */
#include "fmu_instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ALL_STATES 0x1ff
#define GET_STATES (TMP_STATE_INITIALIZATION | TMP_STATE_EVENT | TMP_STATE_CONTINUOUS_TIME | TMP_STATE_STEP \
                    | TMP_STATE_STEP_DISCARDED | TMP_STATE_TERMINATED | TMP_STATE_ERROR | TMP_STATE_INTERMEDIATE_UPDATE)
#define RUN_STATES (TMP_STATE_EVENT | TMP_STATE_CONTINUOUS_TIME | TMP_STATE_STEP)

static const char *const CATEGORY_OF_STATUS[] = {"logEvents", "logStatusWarning", "logStatusDiscard",
                                                 "logStatusError", "logStatusError"};

/* ---- logging -------------------------------------------------------------------------------- */

int tmp_log_enabled(const tmp_instance *inst, int category) {
    return (inst->log_mask >> category) & 1u;
}

void tmp_log(tmp_instance *inst, tmp_fmi_status status, int category, const char *format, ...) {
    va_list args;
    const char *name;
    if (!inst || !inst->sink) return;
    if (status == TMP_FMI_OK && !tmp_log_enabled(inst, category)) return;
    va_start(args, format);
    vsnprintf(inst->scratch, sizeof inst->scratch, format, args);
    va_end(args);
    if (status != TMP_FMI_OK) {
        name = CATEGORY_OF_STATUS[status <= TMP_FMI_FATAL ? status : TMP_FMI_ERROR];
    } else {
        name = ((size_t)category < inst->model->n_log_categories) ? inst->model->log_categories[category] : "logEvents";
    }
    inst->sink(inst, status, name, inst->scratch);
}

/* ---- state machine -------------------------------------------------------------------------- */

const char *tmp_state_name(int state) {
    switch (state) {
        case TMP_STATE_INSTANTIATED: return "Instantiated";
        case TMP_STATE_INITIALIZATION: return "Initialization Mode";
        case TMP_STATE_EVENT: return "Event Mode";
        case TMP_STATE_CONTINUOUS_TIME: return "Continuous-Time Mode";
        case TMP_STATE_STEP: return "Step Mode";
        case TMP_STATE_TERMINATED: return "Terminated";
        case TMP_STATE_ERROR: return "Error (after an earlier error: only getters, reset and freeInstance)";
        case TMP_STATE_INTERMEDIATE_UPDATE: return "Intermediate Update Mode (only getters)";
        case TMP_STATE_STEP_DISCARDED:
            return "Step Discarded (doStep returned Discard: only getters, FMU states, terminate, reset and freeInstance)";
        default: return "unknown";
    }
}

int tmp_allowed(tmp_instance *inst, const char *function, int states, int interface) {
    if (!inst) return 0;
    if (interface >= 0 && inst->interface != interface) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: a %s function, not available to this instance, which was created for %s", function,
                interface == TMP_MODEL_EXCHANGE ? "Model Exchange" : "Co-Simulation",
                inst->interface == TMP_MODEL_EXCHANGE ? "Model Exchange" : "Co-Simulation");
        return 0;
    }
    if (!(inst->core.state & states)) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: illegal call sequence: not allowed in state %s",
                function, tmp_state_name(inst->core.state));
        return 0;
    }
    return 1;
}

/* A model failure: Error, and the instance goes to its error state. */
static tmp_fmi_status fail(tmp_instance *inst, tmp_fmi_status status) {
    if (status >= TMP_FMI_ERROR) inst->core.state = TMP_STATE_ERROR;
    return status;
}

/* ---- variables ------------------------------------------------------------------------------ */

static void *field_of(const tmp_instance *inst, const tmp_variable *v) {
    return inst->data + v->offset;
}

static const tmp_variable *lookup(tmp_instance *inst, const char *function, unsigned vr) {
    if (vr >= inst->model->n_variables) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: unknown value reference %u (this FMU has value references 0 to %u)", function, vr,
                (unsigned)inst->model->n_variables - 1);
        return NULL;
    }
    return &inst->model->variables[vr];
}

static void set_start_values(tmp_instance *inst) {
    memset(inst->data, 0, inst->model->data_size);
    for (size_t i = 0; i < inst->model->n_variables; i++) {
        const tmp_variable *v = &inst->model->variables[i];
        if (!v->has_start) continue;
        if (v->type == TMP_TYPE_REAL) {
            *(double *)field_of(inst, v) = v->start;
        } else {
            *(int *)field_of(inst, v) = (int)v->start;
        }
    }
}

/* Prepare the model if its parameters changed (during initialisation reads are lazy). */
static tmp_fmi_status ensure_prepared(tmp_instance *inst) {
    tmp_fmi_status st;
    if (inst->core.prepared && !inst->core.parameters_dirty) return TMP_FMI_OK;
    st = model_prepare(inst);
    if (st != TMP_FMI_OK) return st;
    inst->core.prepared = 1;
    inst->core.parameters_dirty = 0;
    inst->core.values_dirty = 1;
    return TMP_FMI_OK;
}

/* Is v a Real the model computes (calculated parameter, output, local)? Parameters and inputs
 * are checked when they are accepted. */
static int is_computed_real(const tmp_variable *v) {
    return v->type == TMP_TYPE_REAL && v->causality != TMP_CAUSALITY_PARAMETER &&
           v->causality != TMP_CAUSALITY_INPUT && v->causality != TMP_CAUSALITY_INDEPENDENT;
}

/* The value references of the computed Reals, in table order, into inst->computed: listed once at
 * instantiation, so that the check after every update (an ME right-hand side, a CS step) visits
 * only them instead of filtering the whole table. Returns 0 if out of memory. */
static int list_computed(tmp_instance *inst) {
    const tmp_model_info *m = inst->model;
    inst->n_computed = 0;
    inst->computed = (unsigned *)malloc((m->n_variables ? m->n_variables : 1) * sizeof(unsigned));
    if (!inst->computed) return 0;
    for (size_t i = 0; i < m->n_variables; i++) {
        if (is_computed_real(&m->variables[i])) inst->computed[inst->n_computed++] = (unsigned)i;
    }
    return 1;
}

/* The first computed Real that is NaN or inf, or NULL. A pass without branches first (0 x is NaN
 * exactly when x is not finite, and a NaN stays in the sum): this runs after every CS step and
 * every ME right-hand side, the search for the culprit only when there is one. */
static const tmp_variable *first_non_finite(const tmp_instance *inst) {
    double probe = 0.0;
    for (size_t i = 0; i < inst->n_computed; i++) {
        probe += 0.0 * *(const double *)(inst->data + inst->model->variables[inst->computed[i]].offset);
    }
    if (probe == 0.0) return NULL;
    for (size_t i = 0; i < inst->n_computed; i++) {
        const tmp_variable *v = &inst->model->variables[inst->computed[i]];
        if (!isfinite(*(const double *)(inst->data + v->offset))) return v;
    }
    return NULL;
}

/* Bring outputs, derivatives and event indicators up to date; a non-finite result is an
 * Error (the values stay dirty, so every later read reports it again). */
static tmp_fmi_status ensure_values(tmp_instance *inst) {
    const tmp_variable *bad;
    tmp_fmi_status st = ensure_prepared(inst);
    if (st != TMP_FMI_OK) return st;
    if (!inst->core.values_dirty) return TMP_FMI_OK;
    st = model_update(inst);
    if (st != TMP_FMI_OK) return st;
    if ((bad = first_non_finite(inst)) != NULL) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s = %g at t = %.17g s: the model gives a non-finite value here (parameters, states or inputs "
                "beyond what its equations can represent)",
                bad->name, *(const double *)(inst->data + bad->offset), inst->core.time);
        return TMP_FMI_ERROR;
    }
    inst->core.values_dirty = 0;
    return TMP_FMI_OK;
}

/* Parameters and inputs are read as stored; everything else needs the model up to date. */
static tmp_fmi_status ensure_for_read(tmp_instance *inst, const tmp_variable *v) {
    if (v->causality == TMP_CAUSALITY_PARAMETER || v->causality == TMP_CAUSALITY_INPUT) return TMP_FMI_OK;
    if (v->causality == TMP_CAUSALITY_INDEPENDENT) return TMP_FMI_OK;
    return ensure_values(inst);
}

static const char *causality_name(int c) {
    switch (c) {
        case TMP_CAUSALITY_INDEPENDENT: return "the independent variable";
        case TMP_CAUSALITY_PARAMETER: return "a parameter";
        case TMP_CAUSALITY_CALCULATED_PARAMETER: return "a calculated parameter";
        case TMP_CAUSALITY_INPUT: return "an input";
        case TMP_CAUSALITY_OUTPUT: return "an output";
        default: return "a local variable";
    }
}

static const char *type_name(int t) {
    switch (t) {
        case TMP_TYPE_REAL: return "Real (Float64)";
        case TMP_TYPE_INTEGER: return "Integer (Int32)";
        case TMP_TYPE_BOOLEAN: return "Boolean";
        default: return "Enumeration";
    }
}

/* May variable v be set now? Logs why not. */
static int settable(tmp_instance *inst, const char *function, const tmp_variable *v) {
    const int state = inst->core.state;
    if (v->causality == TMP_CAUSALITY_PARAMETER) {
        if (state & (TMP_STATE_INSTANTIATED | TMP_STATE_INITIALIZATION)) return 1;
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: %s is a fixed parameter: it can only be set before the end of initialisation (now in %s)",
                function, v->name, tmp_state_name(state));
        return 0;
    }
    if (v->causality == TMP_CAUSALITY_INPUT) {
        if (state & (TMP_STATE_INSTANTIATED | TMP_STATE_INITIALIZATION | RUN_STATES)) return 1;
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: input %s cannot be set in state %s", function,
                v->name, tmp_state_name(state));
        return 0;
    }
    tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: %s is %s: it cannot be set", function, v->name,
            causality_name(v->causality));
    return 0;
}

/* Check a new value of v: bounds of parameters are checked later, inputs now. */
static tmp_fmi_status accept_value(tmp_instance *inst, const char *function, const tmp_variable *v, double value) {
    if (v->causality == TMP_CAUSALITY_PARAMETER && !isfinite(value)) {
        /* stored, a NaN would be read back under OK until initialisation ends */
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: parameter %s = %g rejected: parameters must be finite (the previous value is kept)", function,
                v->name, value);
        return TMP_FMI_ERROR;
    }
    if (v->causality != TMP_CAUSALITY_INPUT) return TMP_FMI_OK;
    if (!isfinite(value)) {
        const tmp_fmi_status st = inst->interface == TMP_CO_SIMULATION ? TMP_FMI_DISCARD : TMP_FMI_ERROR;
        tmp_log(inst, st, st == TMP_FMI_DISCARD ? TMP_LOG_STATUS_DISCARD : TMP_LOG_STATUS_ERROR,
                "%s: input %s = %g rejected: inputs must be finite (the previous value is kept)", function,
                v->name, value);
        return st;
    }
    if ((v->has_min && value < v->min) || (v->has_max && value > v->max)) {
        const tmp_fmi_status st = inst->interface == TMP_CO_SIMULATION ? TMP_FMI_DISCARD : TMP_FMI_ERROR;
        tmp_log(inst, st, st == TMP_FMI_DISCARD ? TMP_LOG_STATUS_DISCARD : TMP_LOG_STATUS_ERROR,
                "%s: input %s = %g rejected: allowed %.17g <= %s <= %.17g, the bounds of the modelDescription "
                "(the previous value is kept)",
                function, v->name, value, v->has_min ? v->min : -INFINITY, v->name, v->has_max ? v->max : INFINITY);
        return st;
    }
    if (inst->core.prepared && !inst->core.parameters_dirty) return model_check_input(inst, v->vr, value);
    return TMP_FMI_OK;
}

static void mark_changed(tmp_instance *inst, const tmp_variable *v) {
    if (v->causality == TMP_CAUSALITY_PARAMETER) inst->core.parameters_dirty = 1;
    inst->core.values_dirty = 1;
}

tmp_fmi_status tmp_get_reals(tmp_instance *inst, const char *function, const unsigned *vr, size_t n, double *out) {
    if (!tmp_allowed(inst, function, GET_STATES, -1)) return TMP_FMI_ERROR;
    for (size_t i = 0; i < n; i++) {
        const tmp_variable *v = lookup(inst, function, vr[i]);
        tmp_fmi_status st;
        if (!v) return TMP_FMI_ERROR;
        if (v->type != TMP_TYPE_REAL) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: %s (value reference %u) is %s, not Real", function,
                    v->name, v->vr, type_name(v->type));
            return TMP_FMI_ERROR;
        }
        if ((st = ensure_for_read(inst, v)) != TMP_FMI_OK) return st;
        out[i] = v->causality == TMP_CAUSALITY_INDEPENDENT ? inst->core.time : *(const double *)field_of(inst, v);
    }
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_set_reals(tmp_instance *inst, const char *function, const unsigned *vr, size_t n,
                             const double *values) {
    if (!tmp_allowed(inst, function, TMP_STATE_INSTANTIATED | TMP_STATE_INITIALIZATION | RUN_STATES, -1))
        return TMP_FMI_ERROR;
    for (size_t i = 0; i < n; i++) {
        const tmp_variable *v = lookup(inst, function, vr[i]);
        tmp_fmi_status st;
        if (!v) return TMP_FMI_ERROR;
        if (v->type != TMP_TYPE_REAL) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: %s (value reference %u) is %s, not Real", function,
                    v->name, v->vr, type_name(v->type));
            return TMP_FMI_ERROR;
        }
        if (!settable(inst, function, v)) return TMP_FMI_ERROR;
        if ((st = accept_value(inst, function, v, values[i])) != TMP_FMI_OK) return st;
        *(double *)field_of(inst, v) = values[i];
        mark_changed(inst, v);
    }
    return TMP_FMI_OK;
}

static int type_ok(tmp_instance *inst, const char *function, const tmp_variable *v, unsigned types) {
    if (types & (1u << v->type)) return 1;
    tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: %s (value reference %u) is %s: use the matching get/set function",
            function, v->name, v->vr, type_name(v->type));
    return 0;
}

tmp_fmi_status tmp_get_integers(tmp_instance *inst, const char *function, const unsigned *vr, size_t n,
                                long long *out, unsigned types) {
    if (!tmp_allowed(inst, function, GET_STATES, -1)) return TMP_FMI_ERROR;
    for (size_t i = 0; i < n; i++) {
        const tmp_variable *v = lookup(inst, function, vr[i]);
        tmp_fmi_status st;
        if (!v || !type_ok(inst, function, v, types)) return TMP_FMI_ERROR;
        if ((st = ensure_for_read(inst, v)) != TMP_FMI_OK) return st;
        out[i] = *(const int *)field_of(inst, v);
    }
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_set_integers(tmp_instance *inst, const char *function, const unsigned *vr, size_t n,
                                const long long *values, unsigned types) {
    if (!tmp_allowed(inst, function, TMP_STATE_INSTANTIATED | TMP_STATE_INITIALIZATION | RUN_STATES, -1))
        return TMP_FMI_ERROR;
    for (size_t i = 0; i < n; i++) {
        const tmp_variable *v = lookup(inst, function, vr[i]);
        if (!v || !type_ok(inst, function, v, types)) return TMP_FMI_ERROR;
        if (!settable(inst, function, v)) return TMP_FMI_ERROR;
        if (values[i] < -2147483647LL || values[i] > 2147483647LL) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: %s = %lld does not fit a 32-bit integer", function,
                    v->name, values[i]);
            return TMP_FMI_ERROR;
        }
        *(int *)field_of(inst, v) = (int)values[i];
        mark_changed(inst, v);
    }
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_get_booleans(tmp_instance *inst, const char *function, const unsigned *vr, size_t n, int *out) {
    if (!tmp_allowed(inst, function, GET_STATES, -1)) return TMP_FMI_ERROR;
    for (size_t i = 0; i < n; i++) {
        const tmp_variable *v = lookup(inst, function, vr[i]);
        tmp_fmi_status st;
        if (!v || !type_ok(inst, function, v, 1u << TMP_TYPE_BOOLEAN)) return TMP_FMI_ERROR;
        if ((st = ensure_for_read(inst, v)) != TMP_FMI_OK) return st;
        out[i] = *(const int *)field_of(inst, v) != 0;
    }
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_set_booleans(tmp_instance *inst, const char *function, const unsigned *vr, size_t n,
                                const int *values) {
    if (!tmp_allowed(inst, function, TMP_STATE_INSTANTIATED | TMP_STATE_INITIALIZATION | RUN_STATES, -1))
        return TMP_FMI_ERROR;
    for (size_t i = 0; i < n; i++) {
        const tmp_variable *v = lookup(inst, function, vr[i]);
        if (!v || !type_ok(inst, function, v, 1u << TMP_TYPE_BOOLEAN)) return TMP_FMI_ERROR;
        if (!settable(inst, function, v)) return TMP_FMI_ERROR;
        *(int *)field_of(inst, v) = values[i] != 0;
        mark_changed(inst, v);
    }
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_no_such_variables(tmp_instance *inst, const char *function, const unsigned *vr, size_t n) {
    if (!inst) return TMP_FMI_ERROR;
    if (n == 0) return TMP_FMI_OK;
    if (vr[0] < inst->model->n_variables) {
        const tmp_variable *v = &inst->model->variables[vr[0]];
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: %s (value reference %u) is %s: use the matching get/set function",
                function, v->name, vr[0], type_name(v->type));
    } else {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: this FMU has no variables of this type (value reference %u)",
                function, vr[0]);
    }
    return TMP_FMI_ERROR;
}

tmp_fmi_status tmp_unsupported(tmp_instance *inst, const char *function, const char *why) {
    if (inst) tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: not supported by this FMU: %s", function, why);
    return TMP_FMI_ERROR;
}

/* ---- life cycle ----------------------------------------------------------------------------- */

static void reset_core(tmp_instance *inst) {
    memset(&inst->core, 0, sizeof inst->core);
    inst->core.state = TMP_STATE_INSTANTIATED;
    inst->core.parameters_dirty = 1;
    inst->core.values_dirty = 1;
}

tmp_instance *tmp_instance_new(const char *function, const char *name, int fmi_version, int interface,
                               const char *token, int logging_on, tmp_log_sink sink, void *sink_context) {
    tmp_instance *inst = (tmp_instance *)calloc(1, sizeof(tmp_instance));
    if (!inst) return NULL;
    inst->model = &tmp_model;
    inst->fmi_version = fmi_version;
    inst->interface = interface;
    inst->sink = sink;
    inst->sink_context = sink_context;
    /* loggingOn at instantiation switches every category on (as nCategories = 0 would). */
    inst->log_mask = logging_on ? ~0u : 0u;
    inst->logging_on = logging_on ? 1 : 0;
    {
        const char *shown = name ? name : "";
        inst->name = (char *)malloc(strlen(shown) + 1);
        if (!inst->name) {
            free(inst);
            return NULL;
        }
        strcpy(inst->name, shown);
    }
    if (!token || strcmp(token, tmp_model.instantiation_token) != 0) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: wrong %s \"%s\": this binary of %s expects \"%s\" (the modelDescription.xml and the binary do not belong together)",
                function, fmi_version == 2 ? "GUID" : "instantiationToken", token ? token : "(null)",
                tmp_model.identifier, tmp_model.instantiation_token);
        free(inst->name);
        free(inst);
        return NULL;
    }
    inst->data = (unsigned char *)calloc(1, tmp_model.data_size);
    if (!inst->data || !list_computed(inst)) {
        free(inst->data);
        free(inst->name);
        free(inst);
        return NULL;
    }
    reset_core(inst);
    set_start_values(inst);
    model_reset(inst);
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s(instanceName=\"%s\", %s)", function, inst->name,
            interface == TMP_MODEL_EXCHANGE ? "Model Exchange" : "Co-Simulation");
    return inst;
}

void tmp_instance_free(tmp_instance *inst) {
    if (!inst) return;
    free(inst->computed);
    free(inst->data);
    free(inst->name);
    free(inst);
}

tmp_fmi_status tmp_set_debug_logging(tmp_instance *inst, const char *function, int on, size_t n,
                                     const char *const categories[]) {
    unsigned mask = 0;
    if (!tmp_allowed(inst, function, ALL_STATES, -1)) return TMP_FMI_ERROR;
    if (n == 0) {
        /* FMI: with no categories named, loggingOn applies to all of them. */
        mask = ~0u;
    }
    for (size_t i = 0; i < n; i++) {
        size_t k = 0;
        while (k < inst->model->n_log_categories &&
               !(categories[i] && strcmp(categories[i], inst->model->log_categories[k]) == 0))
            k++;
        if (k == inst->model->n_log_categories) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                    "%s: unknown log category \"%s\" (the categories are those of the modelDescription.xml)", function,
                    categories[i] ? categories[i] : "(null)");
            return TMP_FMI_ERROR;
        }
        mask |= 1u << k;
    }
    inst->log_mask = on ? (inst->log_mask | mask) : (inst->log_mask & ~mask);
    inst->logging_on = inst->log_mask != 0;
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_setup_experiment(tmp_instance *inst, const char *function, int tolerance_defined,
                                    double tolerance, double start_time, int stop_time_defined, double stop_time) {
    if (!tmp_allowed(inst, function, TMP_STATE_INSTANTIATED, -1)) return TMP_FMI_ERROR;
    if (!isfinite(start_time) || (stop_time_defined && !(isfinite(stop_time) && stop_time >= start_time)) ||
        (tolerance_defined && !(isfinite(tolerance) && tolerance > 0.0))) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: invalid experiment: startTime = %g, stopTime = %g (defined: %d), tolerance = %g (defined: %d)",
                function, start_time, stop_time, stop_time_defined, tolerance, tolerance_defined);
        return TMP_FMI_ERROR;
    }
    inst->core.tolerance_defined = tolerance_defined ? 1 : 0;
    inst->core.tolerance = tolerance;
    inst->core.start_time = start_time;
    inst->core.stop_time_defined = stop_time_defined ? 1 : 0;
    inst->core.stop_time = stop_time;
    inst->core.time = start_time;
    inst->core.last_successful_time = start_time;
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s(startTime=%g, stopTime=%g, tolerance=%g)", function, start_time,
            stop_time_defined ? stop_time : INFINITY, tolerance_defined ? tolerance : 0.0);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_enter_initialization(tmp_instance *inst, const char *function) {
    if (!tmp_allowed(inst, function, TMP_STATE_INSTANTIATED, -1)) return TMP_FMI_ERROR;
    inst->core.state = TMP_STATE_INITIALIZATION;
    inst->core.time = inst->core.start_time;
    inst->core.values_dirty = 1;
    /* FMI 3 has no setupExperiment: tmp_setup_experiment already logged this call with its arguments */
    if (inst->fmi_version == 2) tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s()", function);
    return TMP_FMI_OK;
}

/* Parameters and inputs against the fixed bounds of the table (the model checks the rest). */
static tmp_fmi_status check_bounds(tmp_instance *inst, const char *function) {
    for (size_t i = 0; i < inst->model->n_variables; i++) {
        const tmp_variable *v = &inst->model->variables[i];
        double value;
        if (v->causality != TMP_CAUSALITY_PARAMETER && v->causality != TMP_CAUSALITY_INPUT) continue;
        value = v->type == TMP_TYPE_REAL ? *(const double *)field_of(inst, v) : (double)*(const int *)field_of(inst, v);
        if (!isfinite(value) || (v->has_min && value < v->min) || (v->has_max && value > v->max)) {
            /* The value in SI and in the display unit users set (MODEL.md: "52 rad (2979.38 deg)"),
             * the range in the display unit: the wording of the CLI's errors. */
            const int shown = v->display_unit[0] != '\0';
            const char *u = shown ? v->display_unit : v->unit;
            const char *sep = u[0] ? " " : "";
            const double f = shown ? v->display_factor : 1.0;
            char range[128], value_text[96];
            if (shown) {
                snprintf(value_text, sizeof value_text, "%.17g %s (%.6g %s)", value, v->unit, f * value, u);
            } else {
                snprintf(value_text, sizeof value_text, "%.17g%s%s", value, sep, u);
            }
            if (v->has_min && v->has_max) {
                snprintf(range, sizeof range, "%.9g%s%s <= %s <= %.9g%s%s", f * v->min, sep, u, v->name, f * v->max, sep, u);
            } else if (v->has_min) {
                snprintf(range, sizeof range, "%s >= %.9g%s%s", v->name, f * v->min, sep, u);
            } else if (v->has_max) {
                snprintf(range, sizeof range, "%s <= %.9g%s%s", v->name, f * v->max, sep, u);
            } else {
                snprintf(range, sizeof range, "a finite %s", v->name);
            }
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: invalid %s %s = %s: allowed %s", function,
                    v->causality == TMP_CAUSALITY_PARAMETER ? "parameter" : "input", v->name, value_text, range);
            return TMP_FMI_ERROR;
        }
    }
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_exit_initialization(tmp_instance *inst, const char *function) {
    tmp_fmi_status st;
    if (!tmp_allowed(inst, function, TMP_STATE_INITIALIZATION, -1)) return TMP_FMI_ERROR;
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s()", function);
    if ((st = check_bounds(inst, function)) != TMP_FMI_OK) return fail(inst, st);
    if ((st = ensure_prepared(inst)) != TMP_FMI_OK) return fail(inst, st);
    /* inputs set before the parameters were known are checked now */
    for (size_t i = 0; i < inst->model->n_variables; i++) {
        const tmp_variable *v = &inst->model->variables[i];
        if (v->causality == TMP_CAUSALITY_INPUT && v->type == TMP_TYPE_REAL) {
            if ((st = model_check_input(inst, v->vr, *(const double *)field_of(inst, v))) != TMP_FMI_OK)
                return fail(inst, TMP_FMI_ERROR);
        }
    }
    if ((st = ensure_values(inst)) != TMP_FMI_OK) return fail(inst, st);
    /* FMI 3 CS with eventModeUsed starts in Event Mode, like Model Exchange */
    inst->core.state = (inst->interface == TMP_MODEL_EXCHANGE || inst->cs.event_mode_used) ? TMP_STATE_EVENT
                                                                                           : TMP_STATE_STEP;
    inst->core.last_successful_time = inst->core.time;
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_terminate(tmp_instance *inst, const char *function) {
    if (!tmp_allowed(inst, function, TMP_STATE_INITIALIZATION | RUN_STATES | TMP_STATE_STEP_DISCARDED, -1))
        return TMP_FMI_ERROR;
    inst->core.state = TMP_STATE_TERMINATED;
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s()", function);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_reset(tmp_instance *inst, const char *function) {
    if (!tmp_allowed(inst, function, ALL_STATES, -1)) return TMP_FMI_ERROR;
    reset_core(inst);
    set_start_values(inst);
    model_reset(inst);
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s()", function);
    return TMP_FMI_OK;
}

/* ---- Event Mode (Model Exchange; Co-Simulation with eventModeUsed) --------------------------- */

/* Event Mode in Co-Simulation exists only in FMI 3, when the master declared eventModeUsed. */
static int cs_event_mode_allowed(tmp_instance *inst, const char *function) {
    if (!inst || inst->interface != TMP_CO_SIMULATION || inst->cs.event_mode_used) return 1;
    if (inst->fmi_version < 3) return tmp_allowed(inst, function, ALL_STATES, TMP_MODEL_EXCHANGE);
    tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
            "%s: not allowed in Co-Simulation instantiated with eventModeUsed = false", function);
    return 0;
}

tmp_fmi_status tmp_enter_event_mode(tmp_instance *inst, const char *function) {
    if (inst && inst->interface == TMP_CO_SIMULATION) {
        if (!cs_event_mode_allowed(inst, function) ||
            !tmp_allowed(inst, function, TMP_STATE_EVENT | TMP_STATE_STEP, TMP_CO_SIMULATION))
            return TMP_FMI_ERROR;
    } else if (!tmp_allowed(inst, function, TMP_STATE_EVENT | TMP_STATE_CONTINUOUS_TIME, TMP_MODEL_EXCHANGE)) {
        return TMP_FMI_ERROR;
    }
    inst->core.state = TMP_STATE_EVENT;
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s() at t = %.17g s", function, inst->core.time);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_update_discrete_states(tmp_instance *inst, const char *function, int *again, int *terminate,
                                          int *nominals_changed, int *values_changed, int *next_time_defined,
                                          double *next_time) {
    tmp_fmi_status st;
    int changed = 0, more = 0;
    if (!cs_event_mode_allowed(inst, function) || !tmp_allowed(inst, function, TMP_STATE_EVENT, -1))
        return TMP_FMI_ERROR;
    if ((st = ensure_values(inst)) != TMP_FMI_OK) return fail(inst, st);
    st = model_event_update(inst, &changed, &more);
    inst->core.values_dirty = 1;
    if (inst->interface == TMP_CO_SIMULATION) {
        inst->core.event_pending = 0;
        changed = 0; /* valuesOfContinuousStatesChanged is a Model Exchange flag */
    }
    if (again) *again = more;
    if (terminate) *terminate = 0;
    if (nominals_changed) *nominals_changed = 0;
    if (values_changed) *values_changed = changed;
    if (next_time_defined) *next_time_defined = 0;
    if (next_time) *next_time = 0.0;
    if (st != TMP_FMI_OK) return fail(inst, st);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_enter_step_mode(tmp_instance *inst, const char *function) {
    if (!cs_event_mode_allowed(inst, function) || !tmp_allowed(inst, function, TMP_STATE_EVENT, TMP_CO_SIMULATION))
        return TMP_FMI_ERROR;
    if (inst->core.event_pending) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: the event at t = %.17g s is not handled yet: call fmi3UpdateDiscreteStates first", function,
                inst->core.time);
        return TMP_FMI_ERROR;
    }
    inst->core.state = TMP_STATE_STEP;
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s() at t = %.17g s", function, inst->core.time);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_enter_continuous_time_mode(tmp_instance *inst, const char *function) {
    if (!tmp_allowed(inst, function, TMP_STATE_EVENT, TMP_MODEL_EXCHANGE)) return TMP_FMI_ERROR;
    inst->core.state = TMP_STATE_CONTINUOUS_TIME;
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_completed_integrator_step(tmp_instance *inst, const char *function, int *enter_event_mode,
                                             int *terminate) {
    if (!tmp_allowed(inst, function, TMP_STATE_CONTINUOUS_TIME, TMP_MODEL_EXCHANGE)) return TMP_FMI_ERROR;
    if (enter_event_mode) *enter_event_mode = 0;
    if (terminate) *terminate = 0;
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_set_time(tmp_instance *inst, const char *function, double time) {
    if (!tmp_allowed(inst, function, TMP_STATE_EVENT | TMP_STATE_CONTINUOUS_TIME, TMP_MODEL_EXCHANGE))
        return TMP_FMI_ERROR;
    if (!isfinite(time)) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: time = %g is not finite", function, time);
        return TMP_FMI_ERROR;
    }
    inst->core.time = time;
    inst->core.values_dirty = 1;
    return TMP_FMI_OK;
}

static int check_count(tmp_instance *inst, const char *function, size_t n, size_t expected, const char *what) {
    if (n == expected) return 1;
    tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: %zu %s requested, this FMU has %zu", function, n, what,
            expected);
    return 0;
}

tmp_fmi_status tmp_set_continuous_states(tmp_instance *inst, const char *function, const double *x, size_t n) {
    if (!tmp_allowed(inst, function, TMP_STATE_EVENT | TMP_STATE_CONTINUOUS_TIME, TMP_MODEL_EXCHANGE))
        return TMP_FMI_ERROR;
    if (!check_count(inst, function, n, inst->model->n_states, "continuous states")) return TMP_FMI_ERROR;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: state %s = %g rejected: states must be finite",
                    function, inst->model->variables[inst->model->state_vrs[i]].name, x[i]);
            return TMP_FMI_ERROR;
        }
    }
    for (size_t i = 0; i < n; i++) {
        *(double *)field_of(inst, &inst->model->variables[inst->model->state_vrs[i]]) = x[i];
    }
    inst->core.values_dirty = 1;
    return TMP_FMI_OK;
}

/* Read a list of Real variables (states, derivatives, indicators) after bringing them up to date. */
static tmp_fmi_status read_list(tmp_instance *inst, const char *function, const unsigned *vrs, size_t expected,
                                double *out, size_t n, const char *what, int up_to_date) {
    tmp_fmi_status st;
    if (!tmp_allowed(inst, function, GET_STATES, TMP_MODEL_EXCHANGE)) return TMP_FMI_ERROR;
    if (!check_count(inst, function, n, expected, what)) return TMP_FMI_ERROR;
    if (up_to_date && (st = ensure_values(inst)) != TMP_FMI_OK) return st;
    if (!up_to_date && (st = ensure_prepared(inst)) != TMP_FMI_OK) return st;
    for (size_t i = 0; i < n; i++) out[i] = *(const double *)field_of(inst, &inst->model->variables[vrs[i]]);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_get_continuous_states(tmp_instance *inst, const char *function, double *x, size_t n) {
    return read_list(inst, function, inst->model->state_vrs, inst->model->n_states, x, n, "continuous states", 0);
}

tmp_fmi_status tmp_get_derivatives(tmp_instance *inst, const char *function, double *dx, size_t n) {
    return read_list(inst, function, inst->model->derivative_vrs, inst->model->n_states, dx, n, "derivatives", 1);
}

tmp_fmi_status tmp_get_event_indicators(tmp_instance *inst, const char *function, double *z, size_t n) {
    return read_list(inst, function, inst->model->event_indicator_vrs, inst->model->n_event_indicators, z, n,
                     "event indicators", 1);
}

tmp_fmi_status tmp_get_nominals(tmp_instance *inst, const char *function, double *x, size_t n) {
    if (!tmp_allowed(inst, function, TMP_STATE_INSTANTIATED | GET_STATES, TMP_MODEL_EXCHANGE)) return TMP_FMI_ERROR;
    if (!check_count(inst, function, n, inst->model->n_states, "nominals")) return TMP_FMI_ERROR;
    for (size_t i = 0; i < n; i++) x[i] = inst->model->state_nominals[i];
    return TMP_FMI_OK;
}

/* ---- Co-Simulation -------------------------------------------------------------------------- */

int tmp_intermediate_update(tmp_instance *inst, double t, int can_return_early, double *early_return_time) {
    const int state = inst->core.state;
    const double time = inst->core.time;
    int requested;
    if (!inst->cs.intermediate_update) return 0;
    /* the master may read the values at t (and nothing else may happen) while it is called back */
    inst->core.state = TMP_STATE_INTERMEDIATE_UPDATE;
    inst->core.time = t;
    inst->core.values_dirty = 1;
    *early_return_time = t;
    requested = inst->cs.intermediate_update(inst, t, can_return_early, early_return_time);
    inst->core.state = state;
    inst->core.time = time;
    inst->core.values_dirty = 1;
    return can_return_early && requested;
}

tmp_fmi_status tmp_do_step(tmp_instance *inst, const char *function, double t, double h, double *last_time,
                           int *terminate, int *early_return, int *event_handling_needed) {
    tmp_fmi_status st;
    double reached = inst ? inst->core.time : 0.0;
    int early = 0, pending = 0;
    if (terminate) *terminate = 0;
    if (last_time) *last_time = reached;
    if (early_return) *early_return = 0;
    if (event_handling_needed) *event_handling_needed = 0;
    if (!tmp_allowed(inst, function, TMP_STATE_STEP, TMP_CO_SIMULATION)) return TMP_FMI_ERROR;
    tmp_log(inst, TMP_FMI_OK, TMP_LOG_CALLS, "%s(currentCommunicationPoint=%.17g, communicationStepSize=%.17g)",
            function, t, h);
    if (!(isfinite(t) && isfinite(h) && h >= 0.0)) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: invalid step: currentCommunicationPoint = %g, communicationStepSize = %g (must be finite, >= 0)",
                function, t, h);
        return TMP_FMI_ERROR;
    }
    if (fabs(t - inst->core.time) > 1e-9 * fmax(1.0, fabs(t))) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: currentCommunicationPoint = %.17g s does not match the FMU's time %.17g s", function, t,
                inst->core.time);
        return TMP_FMI_ERROR;
    }
    if (inst->core.event_pending) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: illegal call sequence: the event at t = %.17g s needs handling first (fmi3EnterEventMode, "
                "fmi3UpdateDiscreteStates, fmi3EnterStepMode)", function, inst->core.time);
        return TMP_FMI_ERROR;
    }
    if (inst->core.terminated_by_model) {
        if (terminate) *terminate = 1;
        tmp_log(inst, TMP_FMI_DISCARD, TMP_LOG_STATUS_DISCARD,
                "%s: the model ended at t = %.17g s (see the earlier message); reset the FMU or restore a state",
                function, inst->core.time);
        return TMP_FMI_DISCARD;
    }
    if (h == 0.0) return TMP_FMI_OK;
    if ((st = ensure_prepared(inst)) != TMP_FMI_OK) return fail(inst, st);
    st = model_do_step(inst, t + h, &reached, &early, &pending);
    /* t + h (not the engine's sum of steps) when the step completed, so that times add up exactly */
    inst->core.time = (st == TMP_FMI_OK && !early) ? t + h : reached;
    if (st == TMP_FMI_OK && early) {
        inst->core.event_pending = pending;
        if (early_return) *early_return = 1;
        if (event_handling_needed) *event_handling_needed = pending;
    }
    inst->core.last_successful_time = inst->core.time;
    inst->core.values_dirty = 1;
    /* The outputs at the end of the step, checked now: a step that ends in NaN or inf is
     * discarded rather than reported as OK (a master reads them next anyway). */
    if (st == TMP_FMI_OK && ensure_values(inst) != TMP_FMI_OK) {
        tmp_log(inst, TMP_FMI_DISCARD, TMP_LOG_STATUS_DISCARD,
                "%s: step from t = %.17g s discarded: its end state gives non-finite values (see the previous message)",
                function, t);
        inst->core.last_successful_time = t;
        inst->core.terminated_by_model = 1;
        st = TMP_FMI_DISCARD;
    }
    if (last_time) *last_time = inst->core.last_successful_time;
    if (st == TMP_FMI_DISCARD) {
        /* A model that ended (fold limit, chatter, non-finite values) cannot go on; one that
         * ran out of its work budget stopped at a valid state (model_do_step says which). */
        if (inst->core.terminated_by_model && terminate) *terminate = 1;
        inst->core.state = TMP_STATE_STEP_DISCARDED;
    }
    if (st >= TMP_FMI_ERROR) return fail(inst, st);
    return st;
}

/* ---- derivatives ---------------------------------------------------------------------------- */

static tmp_fmi_status jacobian_entry(tmp_instance *inst, const char *function, unsigned u, unsigned k, double *value) {
    tmp_fmi_status st;
    if (u >= inst->model->n_variables || k >= inst->model->n_variables) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: unknown value reference %u", function,
                u >= inst->model->n_variables ? u : k);
        return TMP_FMI_ERROR;
    }
    st = model_partial_derivative(inst, u, k, value);
    if (st != TMP_FMI_OK) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: d(%s)/d(%s) is not available: the unknown must be a derivative or an output, the known a state or an input",
                function, inst->model->variables[u].name, inst->model->variables[k].name);
    }
    return st;
}

/* Seeds must be finite: a NaN or inf seed would make the sensitivities non-finite under OK. */
static int seeds_finite(tmp_instance *inst, const char *function, const double *seed, size_t n) {
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(seed[i])) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: seed[%zu] = %g rejected: seeds must be finite",
                    function, i, seed[i]);
            return 0;
        }
    }
    return 1;
}

/* The sensitivities are finite, or Error: finite values and a finite seed can still give an
 * overflow, and a model in the error state (invalid parameters, read for debugging) a NaN
 * Jacobian; no status OK goes with a NaN or inf. */
static tmp_fmi_status sensitivities_finite(tmp_instance *inst, const char *function, const double *sensitivity,
                                           size_t n) {
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(sensitivity[i])) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                    "%s: sensitivity[%zu] = %g at t = %.17g s is not finite (the model's Jacobian or the seed is beyond "
                    "what a double can represent here)",
                    function, i, sensitivity[i], inst->core.time);
            return TMP_FMI_ERROR;
        }
    }
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_directional_derivative(tmp_instance *inst, const char *function, const unsigned *unknowns,
                                          size_t n_unknowns, const unsigned *knowns, size_t n_knowns,
                                          const double *seed, double *sensitivity) {
    tmp_fmi_status st;
    if (!tmp_allowed(inst, function, GET_STATES, -1)) return TMP_FMI_ERROR;
    if (!seeds_finite(inst, function, seed, n_knowns)) return TMP_FMI_ERROR;
    if ((st = ensure_values(inst)) != TMP_FMI_OK) return st;
    for (size_t i = 0; i < n_unknowns; i++) {
        double sum = 0.0;
        for (size_t j = 0; j < n_knowns; j++) {
            double d;
            if ((st = jacobian_entry(inst, function, unknowns[i], knowns[j], &d)) != TMP_FMI_OK) return st;
            sum += d * seed[j];
        }
        sensitivity[i] = sum;
    }
    return sensitivities_finite(inst, function, sensitivity, n_unknowns);
}

tmp_fmi_status tmp_adjoint_derivative(tmp_instance *inst, const char *function, const unsigned *unknowns,
                                      size_t n_unknowns, const unsigned *knowns, size_t n_knowns,
                                      const double *seed, double *sensitivity) {
    tmp_fmi_status st;
    if (!tmp_allowed(inst, function, GET_STATES, -1)) return TMP_FMI_ERROR;
    if (!seeds_finite(inst, function, seed, n_unknowns)) return TMP_FMI_ERROR;
    if ((st = ensure_values(inst)) != TMP_FMI_OK) return st;
    for (size_t j = 0; j < n_knowns; j++) {
        double sum = 0.0;
        for (size_t i = 0; i < n_unknowns; i++) {
            double d;
            if ((st = jacobian_entry(inst, function, unknowns[i], knowns[j], &d)) != TMP_FMI_OK) return st;
            sum += seed[i] * d;
        }
        sensitivity[j] = sum;
    }
    return sensitivities_finite(inst, function, sensitivity, n_knowns);
}

/* ---- FMU state ------------------------------------------------------------------------------ */

#define SNAPSHOT_MAGIC 0x544d5046u /* "TMPF" */
/* Layout of the serialized bytes: header, core, model data block, digest. */
#define SERIAL_VERSION 3u
#define SERIAL_IDENTIFIER_SIZE 32
/* The integrity digest at the end: CRC-64/XZ (ECMA-182 polynomial, reflected) of every byte before
 * it, stored little-endian. A CRC of degree 64 detects every error burst of up to 64 bits, so every
 * single-bit flip and every damaged byte of a state; the field checks cannot, because a flipped bit
 * in a double often leaves it in range (a time, a velocity, a step kept for the next doStep). It is
 * no protection against an adversary who recomputes it: that is what the field checks are for. */
#define SERIAL_DIGEST_SIZE 8

typedef struct tmp_snapshot {
    unsigned magic;
    const tmp_model_info *model;
    tmp_core core;
    unsigned char data[]; /* model->data_size bytes */
} tmp_snapshot;

/* Header of a serialized state: what it is (format version), whose it is (model identifier,
 * FMI version, interface, a hash of the instantiation token and one of the variable table,
 * which changes with any bound, offset or start value) and the sizes of the two blocks. Every
 * field is written explicitly into a zeroed header, so the bytes are deterministic. */
typedef struct tmp_serial_header {
    char magic[8];
    unsigned version;
    unsigned fmi_version;
    unsigned interface;
    unsigned token_hash;
    unsigned table_hash;
    unsigned core_size;
    unsigned data_size;
    char identifier[SERIAL_IDENTIFIER_SIZE];
} tmp_serial_header;

static unsigned fnv1a(unsigned h, const void *bytes, size_t n) {
    const unsigned char *p = (const unsigned char *)bytes;
    for (size_t i = 0; i < n; i++) h = (h ^ p[i]) * 16777619u;
    return h;
}

static unsigned long long crc64(const unsigned char *p, size_t n) {
    unsigned long long crc = ~0ULL;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xC96C5795D7870F42ULL & (0ULL - (crc & 1ULL)));
    }
    return ~crc;
}

static void put_digest(unsigned char *out, unsigned long long digest) {
    for (int k = 0; k < SERIAL_DIGEST_SIZE; k++) out[k] = (unsigned char)(digest >> (8 * k));
}

static unsigned long long get_digest(const unsigned char *in) {
    unsigned long long digest = 0;
    for (int k = 0; k < SERIAL_DIGEST_SIZE; k++) digest |= (unsigned long long)in[k] << (8 * k);
    return digest;
}

static unsigned token_hash(const char *s) {
    return fnv1a(2166136261u, s, strlen(s));
}

/* A hash of the variable table: names, types, causalities, offsets, start values and bounds. */
static unsigned table_hash(const tmp_model_info *m) {
    unsigned h = 2166136261u;
    for (size_t i = 0; i < m->n_variables; i++) {
        const tmp_variable *v = &m->variables[i];
        const double numbers[3] = {v->start, v->min, v->max};
        const int flags[6] = {v->type, v->causality, v->variability, v->has_start, v->has_min, v->has_max};
        const unsigned long long offset = (unsigned long long)v->offset;
        h = fnv1a(h, v->name, strlen(v->name) + 1);
        h = fnv1a(h, flags, sizeof flags);
        h = fnv1a(h, &offset, sizeof offset);
        h = fnv1a(h, numbers, sizeof numbers);
    }
    return fnv1a(h, &m->data_size, sizeof m->data_size);
}

static void make_header(const tmp_instance *inst, tmp_serial_header *h) {
    memset(h, 0, sizeof *h);
    memcpy(h->magic, "TMPJUMP", 8);
    h->version = SERIAL_VERSION;
    h->fmi_version = (unsigned)inst->fmi_version;
    h->interface = (unsigned)inst->interface;
    h->token_hash = token_hash(inst->model->instantiation_token);
    h->table_hash = table_hash(inst->model);
    h->core_size = (unsigned)sizeof(tmp_core);
    h->data_size = (unsigned)inst->model->data_size;
    strncpy(h->identifier, inst->model->identifier, SERIAL_IDENTIFIER_SIZE - 1);
}

static const tmp_snapshot *valid_snapshot(tmp_instance *inst, const char *function, const void *state) {
    const tmp_snapshot *s = (const tmp_snapshot *)state;
    if (!s || s->magic != SNAPSHOT_MAGIC || s->model != inst->model) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: not an FMU state of %s", function, inst->model->identifier);
        return NULL;
    }
    return s;
}

int tmp_is_flag(int x) { return x == 0 || x == 1; }

/* The states an instance of this interface can be in. */
static int state_allowed_for(int state, int interface) {
    const int common = TMP_STATE_INSTANTIATED | TMP_STATE_INITIALIZATION | TMP_STATE_TERMINATED | TMP_STATE_ERROR;
    /* Co-Simulation has Event Mode too (FMI 3 event mode); Intermediate Update Mode exists only
     * inside the master's callback, never in a state to restore */
    const int own = interface == TMP_MODEL_EXCHANGE ? (TMP_STATE_EVENT | TMP_STATE_CONTINUOUS_TIME)
                                                    : (TMP_STATE_EVENT | TMP_STATE_STEP | TMP_STATE_STEP_DISCARDED);
    /* exactly one bit, and one of this interface's */
    return state != 0 && (state & (state - 1)) == 0 && (state & (common | own)) != 0;
}

/* The core block of a deserialized state, field by field; 0 with the reason in why. */
static int check_core(const tmp_instance *inst, const tmp_core *c, char *why, size_t n) {
    if (!state_allowed_for(c->state, inst->interface)) {
        snprintf(why, n, "core.state = %d is not a state of a %s instance", c->state,
                 inst->interface == TMP_MODEL_EXCHANGE ? "Model Exchange" : "Co-Simulation");
        return 0;
    }
    {
        /* the stop time and the tolerance as given matter only when defined (checked below) */
        const char *names[3] = {"time", "start_time", "last_successful_time"};
        const double values[3] = {c->time, c->start_time, c->last_successful_time};
        for (int i = 0; i < 3; i++) {
            if (!isfinite(values[i])) {
                snprintf(why, n, "core.%s = %g is not finite", names[i], values[i]);
                return 0;
            }
        }
    }
    {
        const char *names[7] = {"stop_time_defined", "tolerance_defined", "parameters_dirty", "values_dirty",
                                "prepared", "terminated_by_model", "event_pending"};
        const int values[7] = {c->stop_time_defined, c->tolerance_defined, c->parameters_dirty, c->values_dirty,
                               c->prepared, c->terminated_by_model, c->event_pending};
        for (int i = 0; i < 7; i++) {
            if (!tmp_is_flag(values[i])) {
                snprintf(why, n, "core.%s = %d is not 0 or 1", names[i], values[i]);
                return 0;
            }
        }
    }
    if (c->tolerance_defined && !(isfinite(c->tolerance) && c->tolerance > 0.0)) {
        snprintf(why, n, "core.tolerance = %g is not > 0", c->tolerance);
        return 0;
    }
    if (c->stop_time_defined && !(isfinite(c->stop_time) && c->stop_time >= c->start_time)) {
        snprintf(why, n, "core.stop_time = %g is before start_time = %g", c->stop_time, c->start_time);
        return 0;
    }
    /* after initialisation the model must have been prepared from its current parameters */
    if ((c->state & (TMP_STATE_EVENT | TMP_STATE_CONTINUOUS_TIME | TMP_STATE_STEP | TMP_STATE_STEP_DISCARDED)) &&
        !(c->prepared && !c->parameters_dirty)) {
        snprintf(why, n, "core.prepared = %d, parameters_dirty = %d in state %s", c->prepared, c->parameters_dirty,
                 tmp_state_name(c->state));
        return 0;
    }
    return 1;
}

static int is_state(const tmp_instance *inst, unsigned vr) {
    for (size_t i = 0; i < inst->model->n_states; i++) {
        if (inst->model->state_vrs[i] == vr) return 1;
    }
    return 0;
}

/* The values struct of a deserialized state against the variable table: booleans 0 or 1, every
 * input finite and inside its bounds, every computed Real too unless the values are dirty;
 * parameters as well after initialisation (before its end any value may be stored:
 * exitInitializationMode checks them). */
static int check_values(const tmp_instance *inst, const tmp_core *c, const unsigned char *data, char *why, size_t n) {
    const int parameters_in_use = (c->state & (RUN_STATES | TMP_STATE_STEP_DISCARDED)) != 0;
    for (size_t i = 0; i < inst->model->n_variables; i++) {
        const tmp_variable *v = &inst->model->variables[i];
        double value;
        if (v->type == TMP_TYPE_REAL) {
            /* Computed values are recomputed after deserialization; while they are dirty they may
             * hold the non-finite result of an update the FMU answered with Error (its own state,
             * which it must take back). Clean, they are what the last read returned: finite. The
             * continuous states are not recomputed: they are the state, always checked. */
            if (is_computed_real(v) && c->values_dirty && !is_state(inst, v->vr)) continue;
            memcpy(&value, data + v->offset, sizeof value);
            /* parameters may be out of bounds before initialisation ends, never non-finite
             * (setReal refuses that): a NaN would be read back under OK */
            if (v->causality == TMP_CAUSALITY_PARAMETER && !parameters_in_use) {
                if (isfinite(value)) continue;
                snprintf(why, n, "parameter %s = %g is not finite", v->name, value);
                return 0;
            }
        } else {
            int k;
            if (v->causality == TMP_CAUSALITY_PARAMETER && !parameters_in_use) continue;
            memcpy(&k, data + v->offset, sizeof k);
            if (v->type == TMP_TYPE_BOOLEAN && !tmp_is_flag(k)) {
                snprintf(why, n, "%s = %d is not a Boolean", v->name, k);
                return 0;
            }
            value = (double)k;
        }
        if (!isfinite(value) || (v->has_min && value < v->min) || (v->has_max && value > v->max)) {
            snprintf(why, n, "%s = %.17g is outside its bounds or not finite", v->name, value);
            return 0;
        }
    }
    return 1;
}

tmp_fmi_status tmp_get_fmu_state(tmp_instance *inst, const char *function, void **state) {
    tmp_snapshot *s;
    if (!tmp_allowed(inst, function, ALL_STATES, -1)) return TMP_FMI_ERROR;
    if (!state) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: the FMUState argument is NULL", function);
        return TMP_FMI_ERROR;
    }
    if (*state) {
        if (!(s = (tmp_snapshot *)valid_snapshot(inst, function, *state))) return TMP_FMI_ERROR;
    } else {
        s = (tmp_snapshot *)calloc(1, sizeof(tmp_snapshot) + inst->model->data_size);
        if (!s) {
            tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: out of memory", function);
            return TMP_FMI_ERROR;
        }
        s->magic = SNAPSHOT_MAGIC;
        s->model = inst->model;
        *state = s;
    }
    memcpy(&s->core, &inst->core, sizeof s->core); /* memcpy: padding bytes too, so serializing is deterministic */
    memcpy(s->data, inst->data, inst->model->data_size);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_set_fmu_state(tmp_instance *inst, const char *function, const void *state) {
    const tmp_snapshot *s;
    if (!tmp_allowed(inst, function, ALL_STATES, -1)) return TMP_FMI_ERROR;
    if (!(s = valid_snapshot(inst, function, state))) return TMP_FMI_ERROR;
    memcpy(&inst->core, &s->core, sizeof inst->core);
    memcpy(inst->data, s->data, inst->model->data_size);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_free_fmu_state(tmp_instance *inst, const char *function, void **state) {
    if (!tmp_allowed(inst, function, ALL_STATES, -1)) return TMP_FMI_ERROR;
    if (!state || !*state) return TMP_FMI_OK;
    if (!valid_snapshot(inst, function, *state)) return TMP_FMI_ERROR;
    free(*state);
    *state = NULL;
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_serialized_size(tmp_instance *inst, const char *function, const void *state, size_t *size) {
    if (!tmp_allowed(inst, function, ALL_STATES, -1)) return TMP_FMI_ERROR;
    if (!valid_snapshot(inst, function, state)) return TMP_FMI_ERROR;
    if (!size) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: the size argument is NULL", function);
        return TMP_FMI_ERROR;
    }
    *size = sizeof(tmp_serial_header) + sizeof(tmp_core) + inst->model->data_size + SERIAL_DIGEST_SIZE;
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_serialize(tmp_instance *inst, const char *function, const void *state, unsigned char *bytes,
                             size_t size) {
    const tmp_snapshot *s;
    tmp_serial_header h;
    const size_t body = sizeof h + sizeof(tmp_core) + inst->model->data_size;
    const size_t need = body + SERIAL_DIGEST_SIZE;
    if (!tmp_allowed(inst, function, ALL_STATES, -1)) return TMP_FMI_ERROR;
    if (!(s = valid_snapshot(inst, function, state))) return TMP_FMI_ERROR;
    if (!bytes || size < need) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: buffer of %zu bytes, %zu needed", function, size, need);
        return TMP_FMI_ERROR;
    }
    make_header(inst, &h);
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, &s->core, sizeof(tmp_core));
    memcpy(bytes + sizeof h + sizeof(tmp_core), s->data, inst->model->data_size);
    put_digest(bytes + body, crc64(bytes, body));
    if (size > need) memset(bytes + need, 0, size - need);
    return TMP_FMI_OK;
}

tmp_fmi_status tmp_deserialize(tmp_instance *inst, const char *function, const unsigned char *bytes, size_t size,
                               void **state) {
    tmp_serial_header h, ours;
    tmp_snapshot *s, *target = NULL;
    char why[300];
    const size_t body = sizeof h + sizeof(tmp_core) + inst->model->data_size;
    const size_t need = body + SERIAL_DIGEST_SIZE;
    if (!tmp_allowed(inst, function, ALL_STATES, -1)) return TMP_FMI_ERROR;
    if (!bytes || !state || size != need) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: a serialized state of %s has %zu bytes, not %zu", function, inst->model->identifier, need, size);
        return TMP_FMI_ERROR;
    }
    memcpy(&h, bytes, sizeof h);
    make_header(inst, &ours);
    if (memcmp(&h, &ours, sizeof h) != 0) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: these bytes are not a serialized state of this build of %s (FMI %d, %s): the header "
                "(format version, model, FMI version, interface, variable table) does not match",
                function, inst->model->identifier, inst->fmi_version,
                inst->interface == TMP_MODEL_EXCHANGE ? "Model Exchange" : "Co-Simulation");
        return TMP_FMI_ERROR;
    }
    if (crc64(bytes, body) != get_digest(bytes + body)) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: refused: the integrity digest (CRC-64 at the end of the bytes) does not match the state: "
                "the bytes were changed or damaged after serialization (nothing was changed)",
                function);
        return TMP_FMI_ERROR;
    }
    if (*state && !(target = (tmp_snapshot *)valid_snapshot(inst, function, *state))) return TMP_FMI_ERROR;
    /* Checked in an aligned copy (the importer's bytes need not be aligned for doubles); only a
     * valid state reaches the target. */
    s = (tmp_snapshot *)calloc(1, sizeof(tmp_snapshot) + inst->model->data_size);
    if (!s) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR, "%s: out of memory", function);
        return TMP_FMI_ERROR;
    }
    s->magic = SNAPSHOT_MAGIC;
    s->model = inst->model;
    memcpy(&s->core, bytes + sizeof h, sizeof(tmp_core));
    memcpy(s->data, bytes + sizeof h + sizeof(tmp_core), inst->model->data_size);
    if (!check_core(inst, &s->core, why, sizeof why) || !check_values(inst, &s->core, s->data, why, sizeof why) ||
        !model_check_data(inst, &s->core, s->data, why, sizeof why)) {
        tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "%s: refused: the serialized state is not one %s can be in: %s (nothing was changed)", function,
                inst->model->identifier, why);
        free(s);
        return TMP_FMI_ERROR;
    }
    /* The stored outputs are not trusted: the checks hold the state to its invariants, not every
     * value derived from it, so they are recomputed from the state at the next read. */
    s->core.values_dirty = 1;
    if (target) {
        memcpy(&target->core, &s->core, sizeof s->core);
        memcpy(target->data, s->data, inst->model->data_size);
        free(s);
    } else {
        *state = s;
    }
    return TMP_FMI_OK;
}
