/*
 * broken_fmu.c -- an FMI 2 binary with one planted fault, to show that the fuzzer
 * (tools/fuzz/fmu_fuzz_host.c) finds each kind it claims to find. BROKEN_FMU_FAULT selects it:
 *   nan     fmi2GetReal answers OK with NaN
 *   crash   fmi2DoStep writes through a NULL pointer
 *   hang    fmi2DoStep never returns
 *   heap    fmi2DoStep writes one double past a heap block (only a sanitizer sees it)
 *   random  fmi2SerializeFMUstate leaves a byte unwritten (the state bytes differ between calls)
 *   refuse  fmi2DeSerializeFMUstate refuses every state, its own too
 *   flip    fmi2DeSerializeFMUstate takes any bytes, and fmi2GetReal answers with their sum
 *           (a flipped bit of a state goes unnoticed and changes the outputs)
 * Every other function answers OK and does nothing.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static const char *fault(void) {
    const char *f = getenv("BROKEN_FMU_FAULT");
    return f ? f : "";
}

static int state_object;
static double restored_sum; /* flip: the sum of the bytes last deserialized */

#define OK_FUNCTION(name, ...) \
    fmi2Status name(__VA_ARGS__) { return fmi2OK; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String n, fmi2Type t, fmi2String g, fmi2String r, const fmi2CallbackFunctions *f,
                              fmi2Boolean v, fmi2Boolean l) {
    (void)n, (void)t, (void)g, (void)r, (void)f, (void)v, (void)l;
    return &state_object;
}
void fmi2FreeInstance(fmi2Component c) { (void)c; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    (void)c, (void)vr;
    for (size_t i = 0; i < n; i++) value[i] = strcmp(fault(), "nan") == 0 ? strtod("nan", NULL) : restored_sum;
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean b) {
    (void)c, (void)t, (void)h, (void)b;
    if (strcmp(fault(), "crash") == 0) *(volatile int *)NULL = 1;
    if (strcmp(fault(), "hang") == 0) for (volatile int k = 0;; k++) {}
    if (strcmp(fault(), "heap") == 0) {
        double *block = (double *)malloc(4 * sizeof(double));
        ((volatile double *)block)[4] = 1.0;
        free(block);
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    *s = &state_object;
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    *s = NULL;
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c, (void)s;
    *size = 16;
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    (void)c, (void)s;
    memset(bytes, 0, size);
    if (strcmp(fault(), "random") == 0) bytes[size - 1] = 0x7f & (char)(size_t)bytes; /* the buffer's address */
    return fmi2OK;
}

OK_FUNCTION(fmi2SetDebugLogging, fmi2Component c, fmi2Boolean l, size_t n, const fmi2String cat[])
OK_FUNCTION(fmi2SetupExperiment, fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real d, fmi2Boolean e, fmi2Real f)
OK_FUNCTION(fmi2EnterInitializationMode, fmi2Component c)
OK_FUNCTION(fmi2ExitInitializationMode, fmi2Component c)
OK_FUNCTION(fmi2Terminate, fmi2Component c)
OK_FUNCTION(fmi2Reset, fmi2Component c)
OK_FUNCTION(fmi2SetReal, fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
OK_FUNCTION(fmi2GetInteger, fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
OK_FUNCTION(fmi2SetInteger, fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
OK_FUNCTION(fmi2GetBoolean, fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
OK_FUNCTION(fmi2SetBoolean, fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
OK_FUNCTION(fmi2SetFMUstate, fmi2Component c, fmi2FMUstate s)
OK_FUNCTION(fmi2EnterEventMode, fmi2Component c)
OK_FUNCTION(fmi2NewDiscreteStates, fmi2Component c, fmi2EventInfo *e)
OK_FUNCTION(fmi2EnterContinuousTimeMode, fmi2Component c)
OK_FUNCTION(fmi2CompletedIntegratorStep, fmi2Component c, fmi2Boolean a, fmi2Boolean *b, fmi2Boolean *d)
OK_FUNCTION(fmi2SetTime, fmi2Component c, fmi2Real t)
OK_FUNCTION(fmi2SetContinuousStates, fmi2Component c, const fmi2Real x[], size_t n)
OK_FUNCTION(fmi2GetBooleanStatus, fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
OK_FUNCTION(fmi2GetStatus, fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c;
    memset(x, 0, n * sizeof *x);
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c;
    memset(x, 0, n * sizeof *x);
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c;
    memset(x, 0, n * sizeof *x);
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)c, (void)s;
    *v = 0.0;
    return fmi2OK;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) {
    (void)c, (void)u, (void)k, (void)nk, (void)dk;
    memset(du, 0, nu * sizeof *du);
    return fmi2OK;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c, (void)b, (void)n;
    if (strcmp(fault(), "refuse") == 0) return fmi2Error;
    if (strcmp(fault(), "flip") == 0) {
        restored_sum = 0.0;
        for (size_t i = 0; i < n; i++) restored_sum += (unsigned char)b[i];
    }
    *s = &state_object;
    return fmi2OK;
}
