/*
 * fmu_fmi3.c -- the FMI 3.0 API (Model Exchange and Co-Simulation in one binary) as thin
 * adapters onto fmu_instance.c. Model-independent: the same file serves both FMUs.
 * Co-Simulation of a model with events (TMPJumper): event mode (eventModeUsed), early return and
 * the intermediate-update callback at the events, see fmi3InstantiateCoSimulation.
 * Not provided (Error with a message): Scheduled Execution, clocks, configuration mode,
 * binary/string/other integer types (the models have none), intermediate inputs, variable
 * dependencies at run time (the modelDescription.xml lists them).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_instance.h"

typedef struct fmi3_context {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
    fmi3IntermediateUpdateCallback intermediate_update;
} fmi3_context;

static void fmi3_sink(const tmp_instance *inst, tmp_fmi_status status, const char *category, const char *message) {
    const fmi3_context *ctx = (const fmi3_context *)inst->sink_context;
    if (!ctx || !ctx->log_message) return;
    ctx->log_message(ctx->environment, (fmi3Status)status, category, message);
}

/* The intermediate update at an event: outputs may be read, no inputs are taken (no variable has
 * intermediateUpdate = true but the outputs), the internal step is finished. */
static int fmi3_intermediate(const tmp_instance *inst, double time, int can_return_early, double *early_return_time) {
    const fmi3_context *ctx = (const fmi3_context *)inst->sink_context;
    fmi3Boolean requested = fmi3False;
    fmi3Float64 when = time;
    if (!ctx || !ctx->intermediate_update) return 0;
    ctx->intermediate_update(ctx->environment, time, fmi3False, fmi3True, fmi3True,
                             can_return_early ? fmi3True : fmi3False, &requested, &when);
    *early_return_time = when;
    return requested ? 1 : 0;
}

#define INST(c) ((tmp_instance *)(c))
#define CHECK(c) \
    if (!(c)) return fmi3Error

/* Scalar variables only: an FMI 3 array call must give one value per value reference. */
static int scalar_counts(tmp_instance *inst, const char *function, size_t nvr, size_t nvalues) {
    if (nvr == nvalues) return 1;
    tmp_log(inst, TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
            "%s: %zu values for %zu value references: every variable of this FMU is a scalar", function, nvalues, nvr);
    return 0;
}

static tmp_instance *instantiate(const char *function, fmi3String instanceName, fmi3String token,
                                 fmi3Boolean loggingOn, int interface, fmi3InstanceEnvironment environment,
                                 fmi3LogMessageCallback logMessage) {
    fmi3_context *ctx = (fmi3_context *)calloc(1, sizeof *ctx);
    tmp_instance *inst;
    if (!ctx) return NULL;
    ctx->environment = environment;
    ctx->log_message = logMessage;
    inst = tmp_instance_new(function, instanceName, 3, interface, token, loggingOn, fmi3_sink, ctx);
    if (!inst) free(ctx);
    return inst;
}

/* ---- common functions ----------------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    CHECK(instance);
    return (fmi3Status)tmp_set_debug_logging(INST(instance), "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath;
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, loggingOn,
                       TMP_MODEL_EXCHANGE, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    /* A model with events (TMPJumper) declares hasEventMode, mightReturnEarlyFromDoStep,
     * providesIntermediateUpdate and canReturnEarlyAfterIntermediateUpdate, and marks its outputs
     * intermediateUpdate = true; a model without (TMPSpringDamper) declares none of these. */
    const int has_events = tmp_model.n_event_indicators > 0;
    tmp_instance *inst;
    char message[200];
    (void)resourcePath;
    (void)visible;
    message[0] = '\0';
    if (eventModeUsed && !has_events) {
        snprintf(message, sizeof message, "eventModeUsed = true, but %s has hasEventMode = false (it has no events)",
                 tmp_model.identifier);
    }
    for (size_t i = 0; i < nRequiredIntermediateVariables && !message[0]; i++) {
        const fmi3ValueReference vr = requiredIntermediateVariables[i];
        if (!has_events || vr >= tmp_model.n_variables ||
            tmp_model.variables[vr].causality != TMP_CAUSALITY_OUTPUT) {
            snprintf(message, sizeof message,
                     "requiredIntermediateVariables[%zu] = %u is not a variable with intermediateUpdate = true "
                     "(those are the outputs of a model with events)", i, (unsigned)vr);
        }
    }
    if (message[0]) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", message);
        return NULL;
    }
    inst = instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, loggingOn,
                       TMP_CO_SIMULATION, instanceEnvironment, logMessage);
    if (!inst) return NULL;
    ((fmi3_context *)inst->sink_context)->intermediate_update = has_events ? intermediateUpdate : NULL;
    inst->cs.event_mode_used = eventModeUsed ? 1 : 0;
    inst->cs.early_return_allowed = (earlyReturnAllowed && has_events) ? 1 : 0;
    inst->cs.intermediate_update = (intermediateUpdate && has_events) ? fmi3_intermediate : NULL;
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU provides Model Exchange and Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    void *ctx;
    if (!instance) return;
    ctx = INST(instance)->sink_context;
    tmp_instance_free(INST(instance));
    free(ctx);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    tmp_fmi_status st;
    CHECK(instance);
    st = tmp_setup_experiment(INST(instance), "fmi3EnterInitializationMode", toleranceDefined, tolerance, startTime,
                              stopTimeDefined, stopTime);
    if (st != TMP_FMI_OK) return (fmi3Status)st;
    return (fmi3Status)tmp_enter_initialization(INST(instance), "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CHECK(instance);
    return (fmi3Status)tmp_exit_initialization(INST(instance), "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    CHECK(instance);
    return (fmi3Status)tmp_enter_event_mode(INST(instance), "fmi3EnterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    CHECK(instance);
    return (fmi3Status)tmp_terminate(INST(instance), "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    CHECK(instance);
    return (fmi3Status)tmp_reset(INST(instance), "fmi3Reset");
}

/* ---- values -------------------------------------------------------------------------------- */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    CHECK(instance);
    if (!scalar_counts(INST(instance), "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)tmp_get_reals(INST(instance), "fmi3GetFloat64", valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    CHECK(instance);
    if (!scalar_counts(INST(instance), "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)tmp_set_reals(INST(instance), "fmi3SetFloat64", valueReferences, nValueReferences, values);
}

/* Int32 variables are the Integer ones; Int64 carries the Enumerations (FMI 3, sec. 2.4.7.4). */
#define INTEGER_ACCESSORS(NAME, CTYPE, TYPES)                                                                   \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                             size_t nValueReferences, CTYPE values[], size_t nValues) {                         \
        tmp_fmi_status st = TMP_FMI_OK;                                                                         \
        CHECK(instance);                                                                                        \
        if (!scalar_counts(INST(instance), "fmi3Get" #NAME, nValueReferences, nValues)) return fmi3Error;       \
        for (size_t i = 0; i < nValueReferences && st == TMP_FMI_OK; i++) {                                     \
            long long v = 0;                                                                                    \
            st = tmp_get_integers(INST(instance), "fmi3Get" #NAME, &valueReferences[i], 1, &v, TYPES);          \
            if (st == TMP_FMI_OK) values[i] = (CTYPE)v;                                                         \
        }                                                                                                       \
        return (fmi3Status)st;                                                                                  \
    }                                                                                                           \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                             size_t nValueReferences, const CTYPE values[], size_t nValues) {                   \
        tmp_fmi_status st = TMP_FMI_OK;                                                                         \
        CHECK(instance);                                                                                        \
        if (!scalar_counts(INST(instance), "fmi3Set" #NAME, nValueReferences, nValues)) return fmi3Error;       \
        for (size_t i = 0; i < nValueReferences && st == TMP_FMI_OK; i++) {                                     \
            const long long v = (long long)values[i];                                                           \
            st = tmp_set_integers(INST(instance), "fmi3Set" #NAME, &valueReferences[i], 1, &v, TYPES);          \
        }                                                                                                       \
        return (fmi3Status)st;                                                                                  \
    }

INTEGER_ACCESSORS(Int32, fmi3Int32, (1u << TMP_TYPE_INTEGER))
INTEGER_ACCESSORS(Int64, fmi3Int64, (1u << TMP_TYPE_ENUMERATION))

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    tmp_fmi_status st = TMP_FMI_OK;
    CHECK(instance);
    if (!scalar_counts(INST(instance), "fmi3GetBoolean", nValueReferences, nValues)) return fmi3Error;
    for (size_t i = 0; i < nValueReferences && st == TMP_FMI_OK; i++) {
        int v = 0;
        st = tmp_get_booleans(INST(instance), "fmi3GetBoolean", &valueReferences[i], 1, &v);
        if (st == TMP_FMI_OK) values[i] = v ? fmi3True : fmi3False;
    }
    return (fmi3Status)st;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    tmp_fmi_status st = TMP_FMI_OK;
    CHECK(instance);
    if (!scalar_counts(INST(instance), "fmi3SetBoolean", nValueReferences, nValues)) return fmi3Error;
    for (size_t i = 0; i < nValueReferences && st == TMP_FMI_OK; i++) {
        const int v = values[i] ? 1 : 0;
        st = tmp_set_booleans(INST(instance), "fmi3SetBoolean", &valueReferences[i], 1, &v);
    }
    return (fmi3Status)st;
}

/* Types the models have no variables of. */
#define NO_VARIABLES(NAME, CTYPE)                                                                               \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                             size_t nValueReferences, CTYPE values[], size_t nValues) {                         \
        (void)values;                                                                                           \
        (void)nValues;                                                                                          \
        CHECK(instance);                                                                                        \
        return (fmi3Status)tmp_no_such_variables(INST(instance), "fmi3Get" #NAME, valueReferences,              \
                                                 nValueReferences);                                             \
    }                                                                                                           \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],                 \
                             size_t nValueReferences, const CTYPE values[], size_t nValues) {                   \
        (void)values;                                                                                           \
        (void)nValues;                                                                                          \
        CHECK(instance);                                                                                        \
        return (fmi3Status)tmp_no_such_variables(INST(instance), "fmi3Set" #NAME, valueReferences,              \
                                                 nValueReferences);                                             \
    }

NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(UInt64, fmi3UInt64)
NO_VARIABLES(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    CHECK(instance);
    return (fmi3Status)tmp_no_such_variables(INST(instance), "fmi3GetBinary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    (void)values;
    (void)nValues;
    CHECK(instance);
    return (fmi3Status)tmp_no_such_variables(INST(instance), "fmi3SetBinary", valueReferences, nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)values;
    CHECK(instance);
    return (fmi3Status)tmp_no_such_variables(INST(instance), "fmi3GetClock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)values;
    CHECK(instance);
    return (fmi3Status)tmp_no_such_variables(INST(instance), "fmi3SetClock", valueReferences, nValueReferences);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    CHECK(instance);
    return (fmi3Status)tmp_unsupported(INST(instance), "fmi3GetNumberOfVariableDependencies",
                                       "the dependencies are listed in the modelDescription.xml");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    CHECK(instance);
    return (fmi3Status)tmp_unsupported(INST(instance), "fmi3GetVariableDependencies",
                                       "the dependencies are listed in the modelDescription.xml");
}

/* ---- FMU state ------------------------------------------------------------------------------ */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK(instance);
    return (fmi3Status)tmp_get_fmu_state(INST(instance), "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    CHECK(instance);
    return (fmi3Status)tmp_set_fmu_state(INST(instance), "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK(instance);
    return (fmi3Status)tmp_free_fmu_state(INST(instance), "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    CHECK(instance);
    return (fmi3Status)tmp_serialized_size(INST(instance), "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    CHECK(instance);
    return (fmi3Status)tmp_serialize(INST(instance), "fmi3SerializeFMUState", FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    CHECK(instance);
    return (fmi3Status)tmp_deserialize(INST(instance), "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/* ---- derivatives ---------------------------------------------------------------------------- */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    CHECK(instance);
    if (nSeed != nKnowns || nSensitivity != nUnknowns) {
        tmp_log(INST(instance), TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "fmi3GetDirectionalDerivative: nSeed (%zu) must equal nKnowns (%zu), nSensitivity (%zu) nUnknowns (%zu)",
                nSeed, nKnowns, nSensitivity, nUnknowns);
        return fmi3Error;
    }
    return (fmi3Status)tmp_directional_derivative(INST(instance), "fmi3GetDirectionalDerivative", unknowns, nUnknowns,
                                                  knowns, nKnowns, seed, sensitivity);
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    CHECK(instance);
    if (nSeed != nUnknowns || nSensitivity != nKnowns) {
        tmp_log(INST(instance), TMP_FMI_ERROR, TMP_LOG_STATUS_ERROR,
                "fmi3GetAdjointDerivative: nSeed (%zu) must equal nUnknowns (%zu), nSensitivity (%zu) nKnowns (%zu)",
                nSeed, nUnknowns, nSensitivity, nKnowns);
        return fmi3Error;
    }
    return (fmi3Status)tmp_adjoint_derivative(INST(instance), "fmi3GetAdjointDerivative", unknowns, nUnknowns, knowns,
                                              nKnowns, seed, sensitivity);
}

/* ---- configuration mode, clocks: not provided ---------------------------------------------- */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    CHECK(instance);
    return (fmi3Status)tmp_unsupported(INST(instance), "fmi3EnterConfigurationMode", "there are no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    CHECK(instance);
    return (fmi3Status)tmp_unsupported(INST(instance), "fmi3ExitConfigurationMode", "there are no structural parameters");
}

static fmi3Status no_clocks(fmi3Instance instance, const char *function) {
    CHECK(instance);
    return (fmi3Status)tmp_unsupported(INST(instance), function, "this FMU has no clocks");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return no_clocks(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return no_clocks(instance, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return no_clocks(instance, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return no_clocks(instance, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return no_clocks(instance, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return no_clocks(instance, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return no_clocks(instance, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return no_clocks(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return no_clocks(instance, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    CHECK(instance);
    return (fmi3Status)tmp_unsupported(INST(instance), "fmi3ActivateModelPartition",
                                       "this FMU provides no Scheduled Execution");
}

/* ---- Model Exchange ------------------------------------------------------------------------- */

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    int again = 0, terminate = 0, nominals = 0, values = 0, next_defined = 0;
    double next = 0.0;
    tmp_fmi_status st;
    CHECK(instance);
    st = tmp_update_discrete_states(INST(instance), "fmi3UpdateDiscreteStates", &again, &terminate, &nominals, &values,
                                    &next_defined, &next);
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = again ? fmi3True : fmi3False;
    if (terminateSimulation) *terminateSimulation = terminate ? fmi3True : fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = nominals ? fmi3True : fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = values ? fmi3True : fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = next_defined ? fmi3True : fmi3False;
    if (nextEventTime) *nextEventTime = next;
    return (fmi3Status)st;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    CHECK(instance);
    return (fmi3Status)tmp_enter_continuous_time_mode(INST(instance), "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    int enter = 0, terminate = 0;
    tmp_fmi_status st;
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(instance);
    st = tmp_completed_integrator_step(INST(instance), "fmi3CompletedIntegratorStep", &enter, &terminate);
    if (enterEventMode) *enterEventMode = enter ? fmi3True : fmi3False;
    if (terminateSimulation) *terminateSimulation = terminate ? fmi3True : fmi3False;
    return (fmi3Status)st;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    CHECK(instance);
    return (fmi3Status)tmp_set_time(INST(instance), "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    CHECK(instance);
    return (fmi3Status)tmp_set_continuous_states(INST(instance), "fmi3SetContinuousStates", continuousStates,
                                                 nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    CHECK(instance);
    return (fmi3Status)tmp_get_derivatives(INST(instance), "fmi3GetContinuousStateDerivatives", derivatives,
                                           nContinuousStates);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    CHECK(instance);
    return (fmi3Status)tmp_get_event_indicators(INST(instance), "fmi3GetEventIndicators", eventIndicators,
                                                nEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    CHECK(instance);
    return (fmi3Status)tmp_get_continuous_states(INST(instance), "fmi3GetContinuousStates", continuousStates,
                                                 nContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    CHECK(instance);
    return (fmi3Status)tmp_get_nominals(INST(instance), "fmi3GetNominalsOfContinuousStates", nominals,
                                        nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    CHECK(instance);
    if (nEventIndicators) *nEventIndicators = INST(instance)->model->n_event_indicators;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    CHECK(instance);
    if (nContinuousStates) *nContinuousStates = INST(instance)->model->n_states;
    return fmi3OK;
}

/* ---- Co-Simulation -------------------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    CHECK(instance);
    return (fmi3Status)tmp_enter_step_mode(INST(instance), "fmi3EnterStepMode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    CHECK(instance);
    return (fmi3Status)tmp_unsupported(INST(instance), "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    int terminate = 0, early = 0, event = 0;
    double last = 0.0;
    tmp_fmi_status st;
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(instance);
    st = tmp_do_step(INST(instance), "fmi3DoStep", currentCommunicationPoint, communicationStepSize, &last, &terminate,
                     &early, &event);
    if (eventHandlingNeeded) *eventHandlingNeeded = event ? fmi3True : fmi3False;
    if (terminateSimulation) *terminateSimulation = terminate ? fmi3True : fmi3False;
    if (earlyReturn) *earlyReturn = early ? fmi3True : fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = last;
    return (fmi3Status)st;
}
