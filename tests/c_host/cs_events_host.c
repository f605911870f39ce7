/*
 * cs_events_host.c -- an FMI 3.0 Co-Simulation master in C that uses event mode: it dlopens the
 * TMPJumper binary of an extracted FMU, instantiates it with eventModeUsed and
 * earlyReturnAllowed and an intermediate-update callback, and runs the release jump at a fixed
 * communication step. Whenever fmi3DoStep returns with eventHandlingNeeded it reads the outputs
 * (the state just before the event), enters Event Mode, optionally reacts to the first lift-off
 * by setting F_ext, calls fmi3UpdateDiscreteStates and goes back to Step Mode.
 *
 *   usage: cs_events_host <extracted FMU directory> [step, s (0.05)] [F_ext after lift-off, N (0)]
 *          [t_end, s (0.7)]
 *   output: t_liftoff=<s> t_landing=<s> v1_impact=<m/s> events=<n> callbacks=<n>
 *           y1=<m> v1=<m/s> y2=<m> v2=<m/s>   (the state at t_end)
 *   exit status: 0 on success, 1 on any failure (with a message on stderr)
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model_description.h"

typedef struct api {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3EnterInitializationModeTYPE *enter_init;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3EnterEventModeTYPE *enter_event_mode;
    fmi3UpdateDiscreteStatesTYPE *update_discrete_states;
    fmi3EnterStepModeTYPE *enter_step_mode;
    fmi3DoStepTYPE *do_step;
    fmi3GetFloat64TYPE *get_float64;
    fmi3SetFloat64TYPE *set_float64;
    fmi3GetBooleanTYPE *get_boolean;
    fmi3TerminateTYPE *terminate;
} api;

/* What the master sees; the intermediate-update callback counts its calls here. */
typedef struct master {
    long callbacks;
    double last_callback_time;
    int callbacks_in_order;
} master;

static int fail(const char *what) {
    fprintf(stderr, "cs_events_host: %s\n", what);
    return 1;
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    if (status != fmi3OK) fprintf(stderr, "[%s] (status %d): %s\n", category, (int)status, message);
}

static void intermediate_update(fmi3InstanceEnvironment env, fmi3Float64 time, fmi3Boolean set_requested,
                                fmi3Boolean get_allowed, fmi3Boolean step_finished, fmi3Boolean can_return_early,
                                fmi3Boolean *early_return_requested, fmi3Float64 *early_return_time) {
    master *m = (master *)env;
    (void)set_requested;
    (void)get_allowed;
    (void)step_finished;
    (void)can_return_early;
    if (m->callbacks > 0 && time < m->last_callback_time) m->callbacks_in_order = 0;
    m->callbacks++;
    m->last_callback_time = time;
    *early_return_requested = fmi3False; /* the FMU returns at its events anyway */
    *early_return_time = time;
}

static void *symbol(void *lib, const char *name, int *missing) {
    void *s = dlsym(lib, name);
    if (!s) {
        fprintf(stderr, "cs_events_host: symbol %s not found\n", name);
        *missing = 1;
    }
    return s;
}

int main(int argc, char **argv) {
    char path[4096], token[128], *xml;
    void *lib;
    api f;
    master m = {0, 0.0, 1};
    int missing = 0, status = 0, reacted = 0, events = 0;
    fmi3ValueReference vr_state[4], vr_F_ext, vr_airborne, required[4];
    const char *names[4] = {"y1", "v1", "y2", "v2"};
    const double h = argc > 2 ? atof(argv[2]) : 0.05;
    const double F_react = argc > 3 ? atof(argv[3]) : 0.0;
    const double t_end = argc > 4 ? atof(argv[4]) : 0.7;
    double t = 0.0, t_liftoff = NAN, t_landing = NAN, v1_impact = NAN, x[4] = {0};
    long k = 0;
    fmi3Instance c;

    if (argc < 2 || !(h > 0.0)) return fail("usage: cs_events_host <extracted FMU directory> [step] [F_ext] [t_end]");
    snprintf(path, sizeof path, "%s/modelDescription.xml", argv[1]);
    if (!(xml = read_file(path))) return fail("cannot read modelDescription.xml");
    if (!attribute(strstr(xml, "<fmiModelDescription"), "instantiationToken", token, sizeof token) ||
        !strstr(xml, "hasEventMode=\"true\"")) {
        free(xml);
        return fail("no instantiationToken, or the FMU has no event mode");
    }
    for (int i = 0; i < 4; i++) missing |= !value_reference(xml, names[i], &vr_state[i]);
    missing |= !value_reference(xml, "F_ext", &vr_F_ext) || !value_reference(xml, "airborne", &vr_airborne);
    free(xml);
    if (missing) return fail("variables not found in modelDescription.xml");
    memcpy(required, vr_state, sizeof required);

    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/TMPJumper.so", argv[1]);
    if (!(lib = dlopen(path, RTLD_NOW | RTLD_LOCAL))) return fail(dlerror());
    f.instantiate = (fmi3InstantiateCoSimulationTYPE *)symbol(lib, "fmi3InstantiateCoSimulation", &missing);
    f.free_instance = (fmi3FreeInstanceTYPE *)symbol(lib, "fmi3FreeInstance", &missing);
    f.enter_init = (fmi3EnterInitializationModeTYPE *)symbol(lib, "fmi3EnterInitializationMode", &missing);
    f.exit_init = (fmi3ExitInitializationModeTYPE *)symbol(lib, "fmi3ExitInitializationMode", &missing);
    f.enter_event_mode = (fmi3EnterEventModeTYPE *)symbol(lib, "fmi3EnterEventMode", &missing);
    f.update_discrete_states = (fmi3UpdateDiscreteStatesTYPE *)symbol(lib, "fmi3UpdateDiscreteStates", &missing);
    f.enter_step_mode = (fmi3EnterStepModeTYPE *)symbol(lib, "fmi3EnterStepMode", &missing);
    f.do_step = (fmi3DoStepTYPE *)symbol(lib, "fmi3DoStep", &missing);
    f.get_float64 = (fmi3GetFloat64TYPE *)symbol(lib, "fmi3GetFloat64", &missing);
    f.set_float64 = (fmi3SetFloat64TYPE *)symbol(lib, "fmi3SetFloat64", &missing);
    f.get_boolean = (fmi3GetBooleanTYPE *)symbol(lib, "fmi3GetBoolean", &missing);
    f.terminate = (fmi3TerminateTYPE *)symbol(lib, "fmi3Terminate", &missing);
    if (missing) {
        dlclose(lib);
        return 1;
    }

    c = f.instantiate("events", token, "", fmi3False, fmi3False, fmi3True, fmi3True, required, 4, &m, logger,
                      intermediate_update);
    if (!c) {
        dlclose(lib);
        return fail("fmi3InstantiateCoSimulation returned NULL");
    }
    if (f.enter_init(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK || f.exit_init(c) != fmi3OK)
        status = fail("initialisation");
    /* eventModeUsed: the FMU is in Event Mode after initialisation */
    if (!status && (f.update_discrete_states(c, NULL, NULL, NULL, NULL, NULL, NULL) != fmi3OK ||
                    f.enter_step_mode(c) != fmi3OK))
        status = fail("initial event mode");
    while (!status && t < t_end - 1e-12) {
        fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False, airborne = fmi3False;
        fmi3Float64 reached = t;
        const double target = fmin((double)(k + 1) * h, t_end);
        double pre[4];
        if (f.do_step(c, t, target - t, fmi3True, &event, &terminate, &early, &reached) != fmi3OK || terminate) {
            status = fail("doStep");
            break;
        }
        t = reached;
        if (!event) {
            k++;
            continue;
        }
        events++;
        if (f.get_float64(c, vr_state, 4, pre, 4) != fmi3OK || f.enter_event_mode(c) != fmi3OK ||
            f.update_discrete_states(c, NULL, NULL, NULL, NULL, NULL, NULL) != fmi3OK ||
            f.get_boolean(c, &vr_airborne, 1, &airborne, 1) != fmi3OK) {
            status = fail("event handling");
            break;
        }
        if (isnan(t_liftoff) && airborne) {
            t_liftoff = t;
            if (F_react != 0.0 && !reacted) {
                reacted = 1;
                if (f.set_float64(c, &vr_F_ext, 1, &F_react, 1) != fmi3OK) status = fail("setFloat64 F_ext");
            }
        } else if (!isnan(t_liftoff) && isnan(t_landing) && !airborne) {
            t_landing = t;
            v1_impact = pre[1];
        }
        if (!status && f.enter_step_mode(c) != fmi3OK) status = fail("enterStepMode");
    }
    if (!status && f.get_float64(c, vr_state, 4, x, 4) != fmi3OK) status = fail("getFloat64");
    if (!status && (m.callbacks != events || !m.callbacks_in_order))
        status = fail("the intermediate-update callback was not called once per event, in time order");
    if (!status) f.terminate(c);
    f.free_instance(c);
    dlclose(lib);
    if (status) return status;
    printf("t_liftoff=%.17g t_landing=%.17g v1_impact=%.17g events=%d callbacks=%ld y1=%.17g v1=%.17g y2=%.17g "
           "v2=%.17g\n", t_liftoff, t_landing, v1_impact, events, m.callbacks, x[0], x[1], x[2], x[3]);
    return 0;
}
