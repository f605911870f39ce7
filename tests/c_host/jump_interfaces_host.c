/*
 * jump_interfaces_host.c -- run the TMPJumper binary of an extracted FMI 2.0 or FMI 3.0 FMU
 * through both of its interfaces, with no Python anywhere, so that the same program can be
 * cross-compiled and run under wine (Windows binaries) or qemu-user (ARM Linux binaries) and its
 * output compared with the native run of the Linux binary:
 *
 *   - Co-Simulation: the release jump at a fixed communication step until the first landing
 *     (the FMU's own integrator locates the events inside doStep): airtime, clearance, ...;
 *   - Model Exchange: a short run with this program's fixed-step classical Runge-Kutta (RK4)
 *     integrator, state events found by a sign change of an event indicator at the end of a
 *     step (lift-off lies inside the run): the final states, event count and outputs.
 *
 *   usage: jump_interfaces_host <2|3> <extracted FMU directory> <CS step s> <ME step s> <ME stop s> [repeats]
 *   output: one line of key=value pairs (cs_... and me_...), doubles with 17 significant digits;
 *   with repeats > 0 (benchmarks/) also cs_seconds_per_step, the wall time of one doStep in the
 *   fastest of `repeats` release jumps
 *   exit status: 0 on success, 1 on any failure (with a message on stderr)
 */
#ifndef _WIN32
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"
#include "fmi2_logger.h"
#include "fmu_loader.h"
#include "model_description.h"

#define NX 4 /* continuous states of TMPJumper */
#define NZ 5 /* event indicators of TMPJumper */

static int fail(const char *what) {
    fprintf(stderr, "jump_interfaces_host: %s\n", what);
    return 1;
}

/* ---- the model description: token and value references ------------------------------------- */

enum { AIRTIME, CLEARANCE, T_LIFTOFF, T_LANDING, U, R_GROUND, N_REAL_OUT };
static const char *const real_names[N_REAL_OUT] = {"airtime", "clearance", "t_liftoff", "t_landing", "u", "R_ground"};

typedef struct description {
    char token[128];
    unsigned real[N_REAL_OUT], jumps, airborne;
} description;

static int read_description(const char *dir, description *d) {
    char path[4096];
    char *xml;
    int ok;
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    if (!(xml = read_file(path))) return fail("cannot read modelDescription.xml");
    ok = attribute(strstr(xml, "<fmiModelDescription"), "guid", d->token, sizeof d->token) ||
         attribute(strstr(xml, "<fmiModelDescription"), "instantiationToken", d->token, sizeof d->token);
    for (int i = 0; i < N_REAL_OUT; i++) ok = ok && value_reference(xml, real_names[i], &d->real[i]);
    ok = ok && value_reference(xml, "jumps", &d->jumps) && value_reference(xml, "airborne", &d->airborne);
    free(xml);
    return ok ? 0 : fail("token or output variables not found in modelDescription.xml");
}

/* ---- one interface for both FMI versions: what this program needs ----------------------------- */

typedef struct model {
    int fmi;
    fmu_library lib;
    void *instance;
    const description *d;
} model;

static void *sym(const model *m, const char *name) {
    void *s = fmu_library_symbol(m->lib, name);
    if (!s) {
        fprintf(stderr, "jump_interfaces_host: symbol %s not found\n", name);
        exit(1);
    }
    return s;
}

/* Call FMI function `name` of the model's binary on m->instance: true if it returned OK. */
#define CALL2(name, ...) (((name##TYPE *)sym(m, #name))(m->instance, ##__VA_ARGS__) == fmi2OK)
#define CALL3(name, ...) (((name##TYPE *)sym(m, #name))(m->instance, ##__VA_ARGS__) == fmi3OK)

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    if (status != fmi3OK) fprintf(stderr, "[%s] (status %d): %s\n", category, (int)status, message);
}

static fmi2CallbackFunctions callbacks2 = {fmi2_stderr_logger, calloc, free, NULL, NULL};

static int instantiate(model *m, int cs) {
    if (m->fmi == 2) {
        fmi2InstantiateTYPE *f = (fmi2InstantiateTYPE *)sym(m, "fmi2Instantiate");
        m->instance = f("host", cs ? fmi2CoSimulation : fmi2ModelExchange, m->d->token, "", &callbacks2, fmi2False,
                        fmi2False);
    } else if (cs) {
        fmi3InstantiateCoSimulationTYPE *f = (fmi3InstantiateCoSimulationTYPE *)sym(m, "fmi3InstantiateCoSimulation");
        m->instance = f("host", m->d->token, "", fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, logger3,
                        NULL);
    } else {
        fmi3InstantiateModelExchangeTYPE *f =
            (fmi3InstantiateModelExchangeTYPE *)sym(m, "fmi3InstantiateModelExchange");
        m->instance = f("host", m->d->token, "", fmi3False, fmi3False, NULL, logger3);
    }
    return m->instance ? 0 : fail("instantiation failed");
}

static void free_instance(model *m) {
    if (m->fmi == 2) {
        ((fmi2FreeInstanceTYPE *)sym(m, "fmi2FreeInstance"))(m->instance);
    } else {
        ((fmi3FreeInstanceTYPE *)sym(m, "fmi3FreeInstance"))(m->instance);
    }
    m->instance = NULL;
}

/* Initialisation; ends in Step Mode (CS) or Event Mode (ME). */
static int initialize(model *m) {
    if (m->fmi == 2)
        return CALL2(fmi2SetupExperiment, fmi2False, 0.0, 0.0, fmi2False, 0.0) && CALL2(fmi2EnterInitializationMode) &&
                       CALL2(fmi2ExitInitializationMode)
                   ? 0
                   : fail("initialisation");
    return CALL3(fmi3EnterInitializationMode, fmi3False, 0.0, 0.0, fmi3False, 0.0) && CALL3(fmi3ExitInitializationMode)
               ? 0
               : fail("initialisation");
}

/* The outputs: the real ones of description.real, then jumps and airborne. */
static int outputs(const model *m, double real[N_REAL_OUT], int *jumps, int *airborne) {
    if (m->fmi == 2) {
        fmi2Integer j;
        fmi2Boolean a;
        if (!CALL2(fmi2GetReal, m->d->real, N_REAL_OUT, real) || !CALL2(fmi2GetInteger, &m->d->jumps, 1, &j) ||
            !CALL2(fmi2GetBoolean, &m->d->airborne, 1, &a))
            return fail("get outputs");
        *jumps = (int)j;
        *airborne = a != fmi2False;
    } else {
        fmi3Int32 j;
        fmi3Boolean a;
        if (!CALL3(fmi3GetFloat64, m->d->real, N_REAL_OUT, real, N_REAL_OUT) ||
            !CALL3(fmi3GetInt32, &m->d->jumps, 1, &j, 1) || !CALL3(fmi3GetBoolean, &m->d->airborne, 1, &a, 1))
            return fail("get outputs");
        *jumps = (int)j;
        *airborne = a != fmi3False;
    }
    return 0;
}

/* ---- Co-Simulation: the release jump --------------------------------------------------------- */

static int co_simulation(model *m, double h, double real[N_REAL_OUT]) {
    double t = 0.0, clearance = 0.0;
    int jumps = 0, airborne = 0;
    if (instantiate(m, 1) || initialize(m)) return 1;
    for (long n = 0; n < (long)(10.0 / h); n++) {
        int ok;
        if (m->fmi == 2) {
            ok = CALL2(fmi2DoStep, t, h, fmi2True);
        } else {
            fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
            fmi3Float64 last = 0.0;
            ok = CALL3(fmi3DoStep, t, h, fmi3True, &event, &terminate, &early, &last);
        }
        if (!ok) return fail("doStep");
        t += h;
        if (outputs(m, real, &jumps, &airborne)) return 1;
        if (jumps == 1) clearance = real[CLEARANCE]; /* of the first flight (current or last) */
        if (real[AIRTIME] > 0.0) {                   /* the first landing */
            real[CLEARANCE] = clearance;
            free_instance(m);
            return 0;
        }
    }
    return fail("no landing within 10 s");
}

/* Wall-clock seconds from a monotonic clock. */
static double seconds(void) {
#ifdef _WIN32
    LARGE_INTEGER count, frequency;
    QueryPerformanceCounter(&count);
    QueryPerformanceFrequency(&frequency);
    return (double)count.QuadPart / (double)frequency.QuadPart;
#else
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
#endif
}

/* The wall time of one doStep in the fastest of `repeats` release jumps at step h. */
static int time_co_simulation(model *m, double h, long repeats, double *per_step) {
    double real[N_REAL_OUT];
    *per_step = -1.0;
    for (long r = 0; r < repeats; r++) {
        const double start = seconds();
        double elapsed;
        if (co_simulation(m, h, real)) return 1;
        elapsed = (seconds() - start) / (real[T_LANDING] / h); /* steps until the landing */
        if (*per_step < 0.0 || elapsed < *per_step) *per_step = elapsed;
    }
    return 0;
}

/* ---- Model Exchange: fixed-step RK4 with state events at step ends ----------------------------- */

static int set_time_and_states(const model *m, double t, const double x[NX]) {
    if (m->fmi == 2) return CALL2(fmi2SetTime, t) && CALL2(fmi2SetContinuousStates, x, NX) ? 0 : fail("set states");
    return CALL3(fmi3SetTime, t) && CALL3(fmi3SetContinuousStates, x, NX) ? 0 : fail("set states");
}

static int derivatives(const model *m, double t, const double x[NX], double dx[NX]) {
    if (set_time_and_states(m, t, x)) return 1;
    if (m->fmi == 2) return CALL2(fmi2GetDerivatives, dx, NX) ? 0 : fail("get derivatives");
    return CALL3(fmi3GetContinuousStateDerivatives, dx, NX) ? 0 : fail("get derivatives");
}

static int indicators(const model *m, double z[NZ]) {
    if (m->fmi == 2) return CALL2(fmi2GetEventIndicators, z, NZ) ? 0 : fail("get event indicators");
    return CALL3(fmi3GetEventIndicators, z, NZ) ? 0 : fail("get event indicators");
}

static int states(const model *m, double x[NX]) {
    if (m->fmi == 2) return CALL2(fmi2GetContinuousStates, x, NX) ? 0 : fail("get states");
    return CALL3(fmi3GetContinuousStates, x, NX) ? 0 : fail("get states");
}

/* Event Mode: iterate the discrete-state update to a fixed point, then Continuous-Time Mode. */
static int event_iteration(const model *m) {
    for (int i = 0; i < 100; i++) {
        int again;
        if (m->fmi == 2) {
            fmi2EventInfo info;
            if (!CALL2(fmi2NewDiscreteStates, &info)) return fail("newDiscreteStates");
            if (info.terminateSimulation) return fail("the FMU terminated the simulation");
            again = info.newDiscreteStatesNeeded != fmi2False;
        } else {
            fmi3Boolean need = fmi3False, terminate = fmi3False, nominals = fmi3False, values = fmi3False,
                        time_defined = fmi3False;
            fmi3Float64 next = 0.0;
            if (!CALL3(fmi3UpdateDiscreteStates, &need, &terminate, &nominals, &values, &time_defined, &next))
                return fail("updateDiscreteStates");
            if (terminate) return fail("the FMU terminated the simulation");
            again = need != fmi3False;
        }
        if (!again)
            return (m->fmi == 2 ? CALL2(fmi2EnterContinuousTimeMode) : CALL3(fmi3EnterContinuousTimeMode))
                       ? 0
                       : fail("enterContinuousTimeMode");
    }
    return fail("event iteration did not converge");
}

static int model_exchange(model *m, double h, double stop, double x[NX], int *events) {
    double z_old[NZ], z[NZ];
    long steps = (long)(stop / h + 0.5);
    if (instantiate(m, 0) || initialize(m) || event_iteration(m) || states(m, x)) return 1;
    if (set_time_and_states(m, 0.0, x) || indicators(m, z_old)) return 1;
    *events = 0;
    for (long n = 0; n < steps; n++) {
        const double t = n * h;
        double k[4][NX], y[NX];
        int crossed = 0;
        if (derivatives(m, t, x, k[0])) return 1;
        for (int i = 0; i < NX; i++) y[i] = x[i] + 0.5 * h * k[0][i];
        if (derivatives(m, t + 0.5 * h, y, k[1])) return 1;
        for (int i = 0; i < NX; i++) y[i] = x[i] + 0.5 * h * k[1][i];
        if (derivatives(m, t + 0.5 * h, y, k[2])) return 1;
        for (int i = 0; i < NX; i++) y[i] = x[i] + h * k[2][i];
        if (derivatives(m, t + h, y, k[3])) return 1;
        for (int i = 0; i < NX; i++) x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        if (set_time_and_states(m, (n + 1) * h, x) || indicators(m, z)) return 1;
        for (int i = 0; i < NZ; i++) crossed |= (z_old[i] > 0.0) != (z[i] > 0.0);
        if (m->fmi == 2) {
            fmi2Boolean enter = fmi2False, terminate = fmi2False;
            if (!CALL2(fmi2CompletedIntegratorStep, fmi2True, &enter, &terminate)) return fail("completedIntegratorStep");
            crossed |= enter != fmi2False;
        } else {
            fmi3Boolean enter = fmi3False, terminate = fmi3False;
            if (!CALL3(fmi3CompletedIntegratorStep, fmi3True, &enter, &terminate)) return fail("completedIntegratorStep");
            crossed |= enter != fmi3False;
        }
        if (crossed) {
            if (!(m->fmi == 2 ? CALL2(fmi2EnterEventMode) : CALL3(fmi3EnterEventMode))) return fail("enterEventMode");
            if (event_iteration(m) || states(m, x) || indicators(m, z)) return 1;
            ++*events;
        }
        memcpy(z_old, z, sizeof z);
    }
    return 0;
}

int main(int argc, char **argv) {
    char path[4096];
    description d;
    model m;
    double cs[N_REAL_OUT], me[N_REAL_OUT], x[NX];
    int events = 0, jumps = 0, airborne = 0, status;
    long repeats = argc > 6 ? atol(argv[6]) : 0;
    double per_step = -1.0;

    if (argc < 6) return fail("usage: jump_interfaces_host <2|3> <extracted FMU directory> <CS step> <ME step> <ME stop>");
    m.fmi = atoi(argv[1]);
    m.d = &d;
    m.instance = NULL;
    if ((m.fmi != 2 && m.fmi != 3) || read_description(argv[2], &d)) return fail("bad FMI version or FMU");
    if (!fmu_binary_path(path, sizeof path, argv[2], m.fmi, "TMPJumper")) return fail("no binary for this platform");
    if (!(m.lib = fmu_library_open(path))) return fail(fmu_library_error());

    status = co_simulation(&m, atof(argv[3]), cs);
    if (!status) status = model_exchange(&m, atof(argv[4]), atof(argv[5]), x, &events);
    if (!status) status = outputs(&m, me, &jumps, &airborne);
    if (m.instance) free_instance(&m);
    if (!status && repeats > 0) status = time_co_simulation(&m, atof(argv[3]), repeats, &per_step);
    fmu_library_close(m.lib);
    if (status) return status;
    printf("cs_airtime=%.17g cs_clearance=%.17g cs_t_liftoff=%.17g cs_t_landing=%.17g ", cs[AIRTIME], cs[CLEARANCE],
           cs[T_LIFTOFF], cs[T_LANDING]);
    printf("me_y1=%.17g me_v1=%.17g me_y2=%.17g me_v2=%.17g me_u=%.17g me_clearance=%.17g me_t_liftoff=%.17g "
           "me_events=%d me_jumps=%d me_airborne=%d\n",
           x[0], x[1], x[2], x[3], me[U], me[CLEARANCE], me[T_LIFTOFF], events, jumps, airborne);
    if (repeats > 0) printf("cs_seconds_per_step=%.6g\n", per_step);
    return 0;
}
