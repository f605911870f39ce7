/*
 * fmu_fmi2.c -- the FMI 2.0 API (Model Exchange and Co-Simulation in one binary) as thin
 * adapters onto fmu_instance.c. Model-independent: the same file serves both FMUs.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_instance.h"

/* The glue's part of an instance: a copy of the importer's callbacks. */
typedef struct fmi2_context {
    fmi2CallbackFunctions callbacks;
} fmi2_context;

/* FMI 2 treats the message as a printf format: escape '%' so that it prints as written. */
static void fmi2_sink(const tmp_instance *inst, tmp_fmi_status status, const char *category, const char *message) {
    const fmi2_context *ctx = (const fmi2_context *)inst->sink_context;
    char escaped[2 * sizeof(((tmp_instance *)0)->scratch)];
    size_t k = 0;
    if (!ctx || !ctx->callbacks.logger) return;
    for (const char *p = message; *p && k + 2 < sizeof escaped; p++) {
        if (*p == '%') escaped[k++] = '%';
        escaped[k++] = *p;
    }
    escaped[k] = '\0';
    ctx->callbacks.logger(ctx->callbacks.componentEnvironment, inst->name, (fmi2Status)status, category, escaped);
}

#define INST(c) ((tmp_instance *)(c))
#define CHECK(c) \
    if (!(c)) return fmi2Error

/* ---- inquiry, creation, destruction ------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    CHECK(c);
    return (fmi2Status)tmp_set_debug_logging(INST(c), "fmi2SetDebugLogging", loggingOn, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2_context *ctx;
    tmp_instance *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL; /* the standard requires a logger */
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                          "fmi2Instantiate: unknown fmuType (neither fmi2ModelExchange nor fmi2CoSimulation)");
        return NULL;
    }
    ctx = (fmi2_context *)calloc(1, sizeof *ctx);
    if (!ctx) return NULL;
    ctx->callbacks = *functions;
    inst = tmp_instance_new("fmi2Instantiate", instanceName, 2,
                            fmuType == fmi2ModelExchange ? TMP_MODEL_EXCHANGE : TMP_CO_SIMULATION, fmuGUID, loggingOn,
                            fmi2_sink, ctx);
    if (!inst) free(ctx);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    void *ctx;
    if (!c) return;
    ctx = INST(c)->sink_context;
    tmp_instance_free(INST(c));
    free(ctx);
}

/* ---- initialisation, termination, reset ---------------------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    CHECK(c);
    return (fmi2Status)tmp_setup_experiment(INST(c), "fmi2SetupExperiment", toleranceDefined, tolerance, startTime,
                                            stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)tmp_enter_initialization(INST(c), "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)tmp_exit_initialization(INST(c), "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)tmp_terminate(INST(c), "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)tmp_reset(INST(c), "fmi2Reset");
}

/* ---- values -------------------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    CHECK(c);
    return (fmi2Status)tmp_get_reals(INST(c), "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    CHECK(c);
    return (fmi2Status)tmp_set_reals(INST(c), "fmi2SetReal", vr, nvr, value);
}

#define FMI2_INTEGER_TYPES ((1u << TMP_TYPE_INTEGER) | (1u << TMP_TYPE_ENUMERATION))

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    tmp_fmi_status st = TMP_FMI_OK;
    CHECK(c);
    for (size_t i = 0; i < nvr && st == TMP_FMI_OK; i++) {
        long long v = 0;
        st = tmp_get_integers(INST(c), "fmi2GetInteger", &vr[i], 1, &v, FMI2_INTEGER_TYPES);
        if (st == TMP_FMI_OK) value[i] = (fmi2Integer)v;
    }
    if (nvr == 0) st = tmp_get_integers(INST(c), "fmi2GetInteger", vr, 0, NULL, FMI2_INTEGER_TYPES);
    return (fmi2Status)st;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    tmp_fmi_status st = TMP_FMI_OK;
    CHECK(c);
    for (size_t i = 0; i < nvr && st == TMP_FMI_OK; i++) {
        const long long v = value[i];
        st = tmp_set_integers(INST(c), "fmi2SetInteger", &vr[i], 1, &v, FMI2_INTEGER_TYPES);
    }
    if (nvr == 0) st = tmp_set_integers(INST(c), "fmi2SetInteger", vr, 0, NULL, FMI2_INTEGER_TYPES);
    return (fmi2Status)st;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    CHECK(c);
    return (fmi2Status)tmp_get_booleans(INST(c), "fmi2GetBoolean", vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    CHECK(c);
    return (fmi2Status)tmp_set_booleans(INST(c), "fmi2SetBoolean", vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)value;
    CHECK(c);
    return (fmi2Status)tmp_no_such_variables(INST(c), "fmi2GetString", vr, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)value;
    CHECK(c);
    return (fmi2Status)tmp_no_such_variables(INST(c), "fmi2SetString", vr, nvr);
}

/* ---- FMU state ------------------------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CHECK(c);
    return (fmi2Status)tmp_get_fmu_state(INST(c), "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    CHECK(c);
    return (fmi2Status)tmp_set_fmu_state(INST(c), "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CHECK(c);
    return (fmi2Status)tmp_free_fmu_state(INST(c), "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    CHECK(c);
    return (fmi2Status)tmp_serialized_size(INST(c), "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    CHECK(c);
    return (fmi2Status)tmp_serialize(INST(c), "fmi2SerializeFMUstate", FMUstate, (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    CHECK(c);
    return (fmi2Status)tmp_deserialize(INST(c), "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState,
                                       size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    CHECK(c);
    return (fmi2Status)tmp_directional_derivative(INST(c), "fmi2GetDirectionalDerivative", vUnknown_ref, nUnknown,
                                                  vKnown_ref, nKnown, dvKnown, dvUnknown);
}

/* ---- Model Exchange ------------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)tmp_enter_event_mode(INST(c), "fmi2EnterEventMode");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    int again = 0, terminate = 0, nominals = 0, values = 0, next_defined = 0;
    double next = 0.0;
    tmp_fmi_status st;
    CHECK(c);
    st = tmp_update_discrete_states(INST(c), "fmi2NewDiscreteStates", &again, &terminate, &nominals, &values,
                                    &next_defined, &next);
    if (eventInfo) {
        eventInfo->newDiscreteStatesNeeded = again;
        eventInfo->terminateSimulation = terminate;
        eventInfo->nominalsOfContinuousStatesChanged = nominals;
        eventInfo->valuesOfContinuousStatesChanged = values;
        eventInfo->nextEventTimeDefined = next_defined;
        eventInfo->nextEventTime = next;
    }
    return (fmi2Status)st;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)tmp_enter_continuous_time_mode(INST(c), "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    int enter = 0, terminate = 0;
    tmp_fmi_status st;
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
    st = tmp_completed_integrator_step(INST(c), "fmi2CompletedIntegratorStep", &enter, &terminate);
    if (enterEventMode) *enterEventMode = enter;
    if (terminateSimulation) *terminateSimulation = terminate;
    return (fmi2Status)st;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    CHECK(c);
    return (fmi2Status)tmp_set_time(INST(c), "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    CHECK(c);
    return (fmi2Status)tmp_set_continuous_states(INST(c), "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    CHECK(c);
    return (fmi2Status)tmp_get_derivatives(INST(c), "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    CHECK(c);
    return (fmi2Status)tmp_get_event_indicators(INST(c), "fmi2GetEventIndicators", eventIndicators, ni);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    CHECK(c);
    return (fmi2Status)tmp_get_continuous_states(INST(c), "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    CHECK(c);
    return (fmi2Status)tmp_get_nominals(INST(c), "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}

/* ---- Co-Simulation -------------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    CHECK(c);
    return (fmi2Status)tmp_unsupported(INST(c), "fmi2SetRealInputDerivatives",
                                       "canInterpolateInputs is false (inputs are held constant over a step)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    CHECK(c);
    return (fmi2Status)tmp_unsupported(INST(c), "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    CHECK(c);
    return (fmi2Status)tmp_do_step(INST(c), "fmi2DoStep", currentCommunicationPoint, communicationStepSize, NULL,
                                   NULL, NULL, NULL);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)tmp_unsupported(INST(c), "fmi2CancelStep", "doStep never returns fmi2Pending");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    CHECK(c);
    return (fmi2Status)tmp_unsupported(INST(c), "fmi2GetStatus", "doStep never returns fmi2Pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    CHECK(c);
    if (s == fmi2LastSuccessfulTime && value) {
        *value = INST(c)->core.last_successful_time;
        return fmi2OK;
    }
    return (fmi2Status)tmp_unsupported(INST(c), "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is available");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    CHECK(c);
    return (fmi2Status)tmp_unsupported(INST(c), "fmi2GetIntegerStatus", "there is no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    CHECK(c);
    if (s == fmi2Terminated && value) {
        *value = INST(c)->core.terminated_by_model ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return (fmi2Status)tmp_unsupported(INST(c), "fmi2GetBooleanStatus", "only fmi2Terminated is available");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    CHECK(c);
    return (fmi2Status)tmp_unsupported(INST(c), "fmi2GetStringStatus", "doStep never returns fmi2Pending");
}
