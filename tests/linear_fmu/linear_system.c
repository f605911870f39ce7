/*
 * linear_system.c -- a Model Exchange FMU of a linear system whose matrices are known exactly,
 * for the tests of `tmpjump linearize --fmu` (tests/test_linearize_fmu.py builds it with gcc):
 *
 *     dx/dt = A x + B u,   y = C x + D u,   x = [x1, x2], u = [u1, u2], y = [y1, y2]
 *
 * with A, B, C, D below (the test reads the same numbers from its own copy). Compiled as FMI 2
 * (-DFMI_MAJOR=2, no directional derivatives: the tool must fall back on finite differences) or
 * FMI 3 (-DFMI_MAJOR=3, with directional derivatives). The FMI functions a test never reaches
 * are generated as stubs returning Error by the test (fmpy binds every function it knows).
 *
 * Value references: 0 x1, 1 x2, 2 der(x1), 3 der(x2), 4 u1, 5 u2, 6 y1, 7 y2, 8 time (FMI 3).
 */
#include <stdlib.h>
#include <string.h>

#if FMI_MAJOR == 3
#include "fmi3Functions.h"
#else
#include "fmi2Functions.h"
#endif

static const double A[2][2] = {{0.0, 1.0}, {-4.0, -0.5}};
static const double B[2][2] = {{0.0, 0.0}, {1.0, 2.0}};
static const double C[2][2] = {{1.0, 0.0}, {0.5, -1.0}};
static const double D[2][2] = {{0.0, 0.25}, {0.0, 0.0}};
static const double X0[2] = {0.5, -20.0};

#define N_VALUES 9

typedef struct {
    double v[N_VALUES]; /* by value reference */
    double time;
} Linear;

static void update(Linear *s) {
    for (int i = 0; i < 2; i++) {
        s->v[2 + i] = A[i][0] * s->v[0] + A[i][1] * s->v[1] + B[i][0] * s->v[4] + B[i][1] * s->v[5];
        s->v[6 + i] = C[i][0] * s->v[0] + C[i][1] * s->v[1] + D[i][0] * s->v[4] + D[i][1] * s->v[5];
    }
    s->v[8] = s->time;
}

static Linear *create(void) {
    Linear *s = (Linear *)calloc(1, sizeof(Linear));
    if (!s) return NULL;
    s->v[0] = X0[0];
    s->v[1] = X0[1];
    update(s);
    return s;
}

#if FMI_MAJOR == 3

/* d(unknown)/d(known) of the linear map from [x1, x2, u1, u2] to [der(x1), der(x2), y1, y2]. */
static int partial(unsigned unknown, unsigned known, double *out) {
    int row, col;
    if (known <= 1) col = (int)known;
    else if (known == 4 || known == 5) col = (int)known - 2;
    else return 0;
    if (unknown == 2 || unknown == 3) row = (int)unknown - 2;
    else if (unknown == 6 || unknown == 7) row = (int)unknown - 4;
    else if (unknown <= 1) { *out = unknown == known; return 1; }
    else return 0;
    if (row < 2) *out = col < 2 ? A[row][col] : B[row][col - 2];
    else *out = col < 2 ? C[row - 2][col] : D[row - 2][col - 2];
    return 1;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)resources; (void)visible; (void)logging; (void)env; (void)log;
    if (!token || strcmp(token, "{linear-system-3}") != 0) return NULL;
    return create();
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean td, fmi3Float64 tol, fmi3Float64 t0, fmi3Boolean sd,
                                       fmi3Float64 t1) {
    (void)td; (void)tol; (void)sd; (void)t1;
    ((Linear *)c)->time = t0;
    return fmi3OK;
}

#define OK_CALL(NAME) \
    fmi3Status NAME(fmi3Instance c) { (void)c; return fmi3OK; }
OK_CALL(fmi3ExitInitializationMode)
OK_CALL(fmi3EnterEventMode)
OK_CALL(fmi3EnterContinuousTimeMode)
OK_CALL(fmi3Terminate)

fmi3Status fmi3Reset(fmi3Instance c) {
    Linear *fresh = create();
    if (!fresh) return fmi3Error;
    memcpy(c, fresh, sizeof(Linear));
    free(fresh);
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *again, fmi3Boolean *terminate, fmi3Boolean *nominals,
                                    fmi3Boolean *values, fmi3Boolean *next_defined, fmi3Float64 *next) {
    (void)c;
    *again = *terminate = *nominals = *values = *next_defined = fmi3False;
    *next = 0.0;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_set, fmi3Boolean *enter, fmi3Boolean *terminate) {
    (void)c; (void)no_set;
    *enter = *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) {
    ((Linear *)c)->time = t;
    update((Linear *)c);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Linear *s = (Linear *)c;
    if (n != nv) return fmi3Error;
    update(s);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VALUES) return fmi3Error;
        v[i] = s->v[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    Linear *s = (Linear *)c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (!(vr[i] <= 1 || vr[i] == 4 || vr[i] == 5)) return fmi3Error;
        s->v[vr[i]] = v[i];
    }
    update(s);
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    Linear *s = (Linear *)c;
    if (n != 2) return fmi3Error;
    s->v[0] = x[0];
    s->v[1] = x[1];
    update(s);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    const Linear *s = (const Linear *)c;
    if (n != 2) return fmi3Error;
    x[0] = s->v[0];
    x[1] = s->v[1];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n) {
    Linear *s = (Linear *)c;
    if (n != 2) return fmi3Error;
    update(s);
    dx[0] = s->v[2];
    dx[1] = s->v[3];
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)c;
    if (n != 2) return fmi3Error;
    x[0] = 1.0;
    x[1] = 100.0;
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) {
    (void)c; (void)z;
    return n == 0 ? fmi3OK : fmi3Error;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)c;
    *n = 2;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)c;
    *n = 0;
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nu,
                                        const fmi3ValueReference knowns[], size_t nk, const fmi3Float64 seed[],
                                        size_t ns, fmi3Float64 sens[], size_t nsens) {
    (void)c;
    if (ns != nk || nsens != nu) return fmi3Error;
    for (size_t i = 0; i < nu; i++) {
        sens[i] = 0.0;
        for (size_t j = 0; j < nk; j++) {
            double p;
            if (!partial(unknowns[i], knowns[j], &p)) return fmi3Error;
            sens[i] += p * seed[j];
        }
    }
    return fmi3OK;
}

#else /* FMI 2 */

const char *fmi2GetVersion(void) { return fmi2Version; }
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)name; (void)resources; (void)cb; (void)visible; (void)logging;
    if (type != fmi2ModelExchange || !guid || strcmp(guid, "{linear-system-2}") != 0) return NULL;
    return create();
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1) {
    (void)td; (void)tol; (void)sd; (void)t1;
    ((Linear *)c)->time = t0;
    return fmi2OK;
}

#define OK_CALL(NAME) \
    fmi2Status NAME(fmi2Component c) { (void)c; return fmi2OK; }
OK_CALL(fmi2EnterInitializationMode)
OK_CALL(fmi2ExitInitializationMode)
OK_CALL(fmi2EnterEventMode)
OK_CALL(fmi2EnterContinuousTimeMode)
OK_CALL(fmi2Terminate)

fmi2Status fmi2Reset(fmi2Component c) {
    Linear *fresh = create();
    if (!fresh) return fmi2Error;
    memcpy(c, fresh, sizeof(Linear));
    free(fresh);
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    memset(info, 0, sizeof *info);
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set, fmi2Boolean *enter, fmi2Boolean *terminate) {
    (void)c; (void)no_set;
    *enter = *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    ((Linear *)c)->time = t;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Linear *s = (Linear *)c;
    update(s);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= 8) return fmi2Error;
        v[i] = s->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Linear *s = (Linear *)c;
    for (size_t i = 0; i < n; i++) {
        if (!(vr[i] <= 1 || vr[i] == 4 || vr[i] == 5)) return fmi2Error;
        s->v[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    Linear *s = (Linear *)c;
    if (n != 2) return fmi2Error;
    s->v[0] = x[0];
    s->v[1] = x[1];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    const Linear *s = (const Linear *)c;
    if (n != 2) return fmi2Error;
    x[0] = s->v[0];
    x[1] = s->v[1];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    Linear *s = (Linear *)c;
    if (n != 2) return fmi2Error;
    update(s);
    dx[0] = s->v[2];
    dx[1] = s->v[3];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c;
    if (n != 2) return fmi2Error;
    x[0] = 1.0;
    x[1] = 100.0;
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    (void)c; (void)z;
    return n == 0 ? fmi2OK : fmi2Error;
}

#endif
