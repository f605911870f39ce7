/*
 * TMPMass.c -- a point mass under gravity with an optional ground contact at y = 0, as an
 * FMI 2.0 Co-Simulation FMU (also Model Exchange, with states y, v, for tools that need the
 * equations, e.g. `tmpjump linearize --fmu`). It is the harness's second component for the system-level
 * co-simulation: two of them with TMPSpringDamper between them make the jumper.
 *
 * The net input force F = F_up - F_down (N, upward) is held constant over a communication step, and the motion under a
 * constant force is a parabola, so doStep is exact: the mass adds no integration error, and
 * whatever differs from the monolithic reference is the coupling error of the co-simulation.
 *
 * Contact (parameter ground = true): at rest on the ground while the ground reaction m g - F is
 * positive or zero; it lifts off at the first communication point where F > m g (the input
 * only changes there); it lands when y returns to 0 moving down, perfectly inelastically.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef TMPMASS_GUID
#error "TMPMASS_GUID is defined by the builder (tmpjump.harness.massfmu), the one place of the GUID"
#endif
#define GUID TMPMASS_GUID

enum {
    VR_M = 0, VR_G = 1, VR_Y0 = 2, VR_V0 = 3, VR_OFFSET = 4, /* parameters */
    VR_FUP = 5, VR_FDOWN = 6, VR_YREF = 7, VR_VREF = 8,      /* inputs */
    VR_Y = 9, VR_V = 10, VR_R = 11, VR_U = 12, VR_UDOT = 13,  /* outputs */
    VR_TLIFT = 14, VR_TLAND = 15, VR_YMAX = 16, VR_NLIFT = 17, VR_AIRTIME = 18, VR_CLEARANCE = 19,
    VR_DER_Y = 20, VR_DER_V = 21, /* Model Exchange: the derivatives of the states y, v */
    N_REAL = 22
};
#define LAST_PARAMETER VR_OFFSET
#define LAST_INPUT VR_VREF
enum { VR_GROUND = 0, VR_CONTACT = 1, N_BOOL = 2 };

typedef struct {
    fmi2CallbackFunctions cb;
    char name[128];
    double r[N_REAL];
    int ground, contact, initialised;
    int model_exchange; /* instantiated for Model Exchange (else Co-Simulation) */
    double time;
} Mass;

static void logf_(Mass *s, fmi2Status st, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (s->cb.logger) s->cb.logger(s->cb.componentEnvironment, s->name, st, st == fmi2OK ? "logAll" : "logStatusError", "%s", buf);
}

/* Ground reaction while resting, m g - F (N), 0 in flight; and the link to a reference body:
 * its compression u = offset - (y - y_ref) and rate u_dot = v_ref - v (a relative sensor, so that
 * a spring between this mass and the reference body can be connected without any algebra). */
static double net_force(const Mass *s) { return s->r[VR_FUP] - s->r[VR_FDOWN]; }

static void update_outputs(Mass *s) {
    if (!s->initialised) { /* before initialisation ends the state is the start state (InitialUnknowns) */
        s->contact = s->ground && s->r[VR_Y0] == 0.0 && s->r[VR_V0] <= 0.0;
        s->r[VR_Y] = s->r[VR_Y0];
        s->r[VR_V] = s->contact ? 0.0 : s->r[VR_V0];
        s->r[VR_TLIFT] = s->r[VR_TLAND] = s->r[VR_NLIFT] = s->r[VR_AIRTIME] = s->r[VR_CLEARANCE] = 0.0;
        s->r[VR_YMAX] = s->r[VR_Y0];
    }
    s->r[VR_R] = s->contact ? s->r[VR_M] * s->r[VR_G] - net_force(s) : 0.0;
    s->r[VR_U] = s->r[VR_OFFSET] - (s->r[VR_Y] - s->r[VR_YREF]);
    s->r[VR_UDOT] = s->r[VR_VREF] - s->r[VR_V];
    /* Model Exchange: at rest on the ground nothing moves; in flight a free fall under the force */
    s->r[VR_DER_Y] = (s->ground && s->contact) ? 0.0 : s->r[VR_V];
    s->r[VR_DER_V] = (s->ground && s->contact) ? 0.0 : net_force(s) / s->r[VR_M] - s->r[VR_G];
}

static int check_parameters(Mass *s) {
    if (!(isfinite(s->r[VR_M]) && s->r[VR_M] > 0)) { logf_(s, fmi2Error, "invalid m = %g kg: allowed m > 0", s->r[VR_M]); return 0; }
    if (!(isfinite(s->r[VR_G]) && s->r[VR_G] >= 0)) { logf_(s, fmi2Error, "invalid g = %g m/s2: allowed g >= 0", s->r[VR_G]); return 0; }
    if (!isfinite(s->r[VR_Y0]) || !isfinite(s->r[VR_V0]) || !isfinite(s->r[VR_OFFSET])) { logf_(s, fmi2Error, "y0, v0 and offset must be finite"); return 0; }
    if (s->ground && s->r[VR_Y0] < 0) { logf_(s, fmi2Error, "invalid y0 = %g m: below the ground (y0 >= 0 with ground = true)", s->r[VR_Y0]); return 0; }
    return 1;
}

/* Highest point of the parabola over [0, h] (for the flight's y_max), m. */
static double highest(double y, double v, double a, double h) {
    double top = fmax(y, y + v * h + 0.5 * a * h * h);
    if (a < 0 && v > 0 && -v / a < h) top = fmax(top, y - 0.5 * v * v / a);
    return top;
}

/* Advance by h from time t under the constant force F: exact parabolas, an exact landing. */
static void advance(Mass *s, double t, double h) {
    const double m = s->r[VR_M], g = s->r[VR_G], F = net_force(s);
    double a = F / m - g, y = s->r[VR_Y], v = s->r[VR_V];
    if (s->ground && s->contact) {
        if (F <= m * g) return; /* stays on the ground over the whole step */
        s->contact = 0;         /* lifts off at the step's start */
        s->r[VR_TLIFT] = t;
        s->r[VR_YMAX] = y;
        s->r[VR_NLIFT] += 1.0;
    }
    if (s->ground) {
        /* Earliest tau in (0, h] with y + v tau + a tau^2 / 2 = 0 and the mass moving down. */
        double tau = -1.0;
        if (a == 0.0) {
            if (v < 0) tau = -y / v;
        } else {
            double disc = v * v - 2.0 * a * y;
            if (disc >= 0) {
                double sq = sqrt(disc);
                /* roots (-v -+ sq)/a, written without cancellation */
                double q = -0.5 * (v + (v >= 0 ? sq : -sq));
                double r1 = q / (0.5 * a), r2 = (q != 0) ? y / q : -1.0;
                double lo = fmin(r1, r2), hi = fmax(r1, r2);
                if (lo > 1e-15 && v + a * lo < 0) tau = lo;
                else if (hi > 1e-15 && v + a * hi < 0) tau = hi;
            }
        }
        /* A mass at the ground moving down or pushed down (y = 0, no root > 0): lands at once. */
        if (tau < 0 && y + v * h + 0.5 * a * h * h < 0.0) tau = 0.0;
        if (tau >= 0 && tau <= h) {
            s->r[VR_YMAX] = fmax(s->r[VR_YMAX], highest(y, v, a, tau));
            s->r[VR_Y] = 0.0;
            s->r[VR_V] = 0.0;
            s->r[VR_TLAND] = t + tau;
            s->r[VR_AIRTIME] = s->r[VR_TLAND] - s->r[VR_TLIFT]; /* the completed flight's record */
            s->r[VR_CLEARANCE] = s->r[VR_YMAX];
            s->contact = 1;
            if (F > m * g && h - tau > 0) advance(s, t + tau, h - tau); /* pulled off again at once */
            return;
        }
    }
    s->r[VR_YMAX] = fmax(s->r[VR_YMAX], highest(y, v, a, h));
    s->r[VR_Y] = y + v * h + 0.5 * a * h * h;
    s->r[VR_V] = v + a * h;
}

/* ---- FMI 2 API ------------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { (void)c; (void)on; (void)n; (void)cat; return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn) {
    Mass *s;
    (void)res; (void)visible; (void)loggingOn;
    if (!cb || !cb->logger) return NULL;
    if (!guid || strcmp(guid, GUID) != 0) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "fmi2Instantiate: TMPMass has the GUID %s", GUID);
        return NULL;
    }
    s = (Mass *)calloc(1, sizeof *s);
    if (!s) return NULL;
    s->cb = *cb;
    snprintf(s->name, sizeof s->name, "%s", name ? name : "TMPMass");
    s->r[VR_M] = 0.0177; s->r[VR_G] = 9.81; s->ground = 1;
    s->model_exchange = type == fmi2ModelExchange;
    update_outputs(s);
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1) {
    (void)td; (void)tol; (void)sd; (void)t1;
    ((Mass *)c)->time = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Mass *s = (Mass *)c;
    if (!check_parameters(s)) return fmi2Error;
    update_outputs(s); /* the start state, from the parameters */
    s->initialised = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { Mass *s = (Mass *)c; s->initialised = 0; update_outputs(s); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Mass *s = (Mass *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL) { logf_(s, fmi2Error, "fmi2GetReal: no Real with value reference %u", vr[i]); return fmi2Error; }
        v[i] = s->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Mass *s = (Mass *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > LAST_INPUT) { logf_(s, fmi2Error, "fmi2SetReal: value reference %u is not a parameter or input", vr[i]); return fmi2Error; }
        if (s->initialised && vr[i] <= LAST_PARAMETER) { logf_(s, fmi2Error, "fmi2SetReal: parameters are fixed after initialisation"); return fmi2Error; }
        if (vr[i] > LAST_PARAMETER && !isfinite(v[i])) { logf_(s, fmi2Error, "fmi2SetReal: input (vr %u) = %g is not finite", vr[i], v[i]); return fmi2Error; }
        s->r[vr[i]] = v[i];
    }
    update_outputs(s);
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Mass *s = (Mass *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_GROUND) v[i] = s->ground;
        else if (vr[i] == VR_CONTACT) v[i] = s->contact;
        else { logf_(s, fmi2Error, "fmi2GetBoolean: no Boolean with value reference %u", vr[i]); return fmi2Error; }
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Mass *s = (Mass *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_GROUND || s->initialised) { logf_(s, fmi2Error, "fmi2SetBoolean: only the parameter ground (vr 0), before initialisation"); return fmi2Error; }
        s->ground = v[i] != fmi2False;
    }
    update_outputs(s);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { (void)vr; (void)v; if (n) { logf_((Mass *)c, fmi2Error, "TMPMass has no Integer variables"); return fmi2Error; } return fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { (void)vr; (void)v; if (n) { logf_((Mass *)c, fmi2Error, "TMPMass has no Integer variables"); return fmi2Error; } return fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { (void)vr; (void)v; if (n) { logf_((Mass *)c, fmi2Error, "TMPMass has no String variables"); return fmi2Error; } return fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { (void)vr; (void)v; if (n) { logf_((Mass *)c, fmi2Error, "TMPMass has no String variables"); return fmi2Error; } return fmi2OK; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Mass *s = (Mass *)c;
    (void)noSetPrior;
    if (s->model_exchange) { logf_(s, fmi2Error, "fmi2DoStep: this instance is a Model Exchange instance"); return fmi2Error; }
    if (!s->initialised) { logf_(s, fmi2Error, "fmi2DoStep before fmi2ExitInitializationMode"); return fmi2Error; }
    if (!(isfinite(h) && h > 0)) { logf_(s, fmi2Error, "fmi2DoStep: step size %g s must be > 0", h); return fmi2Error; }
    advance(s, t, h);
    s->time = t + h;
    update_outputs(s);
    return fmi2OK;
}

/* Not supported (the modelDescription says so): FMU state, derivatives, status queries. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)st; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { (void)st; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)st; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n) { (void)st; (void)n; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n) { (void)st; (void)b; (void)n; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *st) { (void)st; (void)b; (void)n; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) { (void)u; (void)nu; (void)k; (void)nk; (void)dk; (void)du; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; logf_((Mass *)c, fmi2Error, "not supported"); return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { Mass *s = (Mass *)c; if (k == fmi2LastSuccessfulTime) { *v = s->time; return fmi2OK; } return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return fmi2Discard; }

/* ---- Model Exchange: states y, v; one event indicator (lift-off on the ground, landing in flight) ---- */

/* The contact's event update at the current time and state: lift-off once the net upward force
 * exceeds m g (as doStep does at a communication point), a perfectly inelastic landing once y
 * reaches 0 moving down. *again: another update is due (a landing pulled off again at once). */
static void contact_update(Mass *s, int *again) {
    const double m = s->r[VR_M], g = s->r[VR_G], F = net_force(s);
    *again = 0;
    if (!s->ground) return;
    if (s->contact) {
        if (F > m * g) {
            s->contact = 0;
            s->r[VR_TLIFT] = s->time;
            s->r[VR_YMAX] = s->r[VR_Y];
            s->r[VR_NLIFT] += 1.0;
        }
    } else if (s->r[VR_Y] <= 0.0 && s->r[VR_V] < 0.0) {
        s->r[VR_Y] = 0.0;
        s->r[VR_V] = 0.0;
        s->r[VR_TLAND] = s->time;
        s->r[VR_AIRTIME] = s->r[VR_TLAND] - s->r[VR_TLIFT];
        s->r[VR_CLEARANCE] = s->r[VR_YMAX];
        s->contact = 1;
        *again = F > m * g;
    }
    update_outputs(s);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Mass *)c)->time = t; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    Mass *s = (Mass *)c;
    if (n != 2 || !isfinite(x[0]) || !isfinite(x[1])) { logf_(s, fmi2Error, "fmi2SetContinuousStates: 2 finite states y, v expected"); return fmi2Error; }
    s->r[VR_Y] = x[0];
    s->r[VR_V] = x[1];
    update_outputs(s);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    Mass *s = (Mass *)c;
    if (n != 2) { logf_(s, fmi2Error, "fmi2GetContinuousStates: TMPMass has 2 states"); return fmi2Error; }
    x[0] = s->r[VR_Y];
    x[1] = s->r[VR_V];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    Mass *s = (Mass *)c;
    if (n != 2) { logf_(s, fmi2Error, "fmi2GetDerivatives: TMPMass has 2 states"); return fmi2Error; }
    update_outputs(s);
    dx[0] = s->r[VR_DER_Y];
    dx[1] = s->r[VR_DER_V];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    if (n != 2) { logf_((Mass *)c, fmi2Error, "fmi2GetNominalsOfContinuousStates: TMPMass has 2 states"); return fmi2Error; }
    x[0] = x[1] = 1.0;
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    Mass *s = (Mass *)c;
    if (n != 1) { logf_(s, fmi2Error, "fmi2GetEventIndicators: TMPMass has 1 event indicator"); return fmi2Error; }
    /* on the ground: the ground reaction m g - F (lift-off when it falls below 0); in flight: y */
    z[0] = !s->ground ? 1.0 : s->contact ? s->r[VR_M] * s->r[VR_G] - net_force(s) : s->r[VR_Y];
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Mass *s = (Mass *)c;
    int again = 0;
    const double y = s->r[VR_Y], v = s->r[VR_V];
    contact_update(s, &again);
    memset(info, 0, sizeof *info);
    info->newDiscreteStatesNeeded = again ? fmi2True : fmi2False;
    info->valuesOfContinuousStatesChanged = (y != s->r[VR_Y] || v != s->r[VR_V]) ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *enter, fmi2Boolean *terminate) {
    Mass *s = (Mass *)c;
    (void)noSetPrior;
    if (s->ground && !s->contact) s->r[VR_YMAX] = fmax(s->r[VR_YMAX], s->r[VR_Y]);
    *enter = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}
