/*
 * pythonfmu_host.c -- a minimal FMI 2.0 Co-Simulation master in C for the pythonfmu FMUs: it
 * dlopens the FMU's binary (the process must make libpython available, e.g. LD_PRELOAD), runs
 * a fixed-step simulation, prints the requested Real outputs, frees the instance and returns
 * from main, so that everything the binary does at process exit runs as in fmusim or OMSimulator.
 *
 *   usage: pythonfmu_host <extracted FMU dir> <model identifier> <GUID> <mode> <t_end s> <step s>
 *                         [value reference ...]
 *   mode:  run           instantiate with the given GUID and the FMU's resources, simulate
 *          bad-resource  instantiate with a resource location that does not exist
 *          bad-guid      instantiate with a GUID other than the given one
 *          bad-type      instantiate as Model Exchange (the FMU has only Co-Simulation)
 *   output (run): one "vr=value" per value reference, after the last step
 *   exit status: 0 on success (for bad-*: fmi2Instantiate returned NULL), 1 otherwise
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_VRS 64

static int fail(const char *what) {
    fprintf(stderr, "pythonfmu_host: %s\n", what);
    return 1;
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] %s (status %d): ", category ? category : "", name ? name : "", (int)status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) fprintf(stderr, "pythonfmu_host: the binary has no %s\n", name);
    return f;
}

int main(int argc, char **argv) {
    char path[4096], resources[4096];
    const char *dir, *model, *guid, *mode;
    double t_end, step, t = 0.0, values[MAX_VRS];
    fmi2ValueReference vrs[MAX_VRS];
    size_t n_vr = 0, i;
    void *lib;
    fmi2Component c;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2TerminateTYPE *terminate;
    fmi2Type type = fmi2CoSimulation;
    fmi2Status status;

    if (argc < 7) return fail("usage: pythonfmu_host DIR MODEL GUID MODE T_END STEP [VR ...]");
    dir = argv[1];
    model = argv[2];
    guid = argv[3];
    mode = argv[4];
    t_end = atof(argv[5]);
    step = atof(argv[6]);
    for (i = 7; i < (size_t)argc && n_vr < MAX_VRS; ++i) vrs[n_vr++] = (fmi2ValueReference)atol(argv[i]);

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) return fail(dlerror());
    instantiate = (fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate");
    free_instance = (fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance");
    setup = (fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment");
    enter_init = (fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode");
    exit_init = (fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode");
    do_step = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep");
    get_real = (fmi2GetRealTYPE *)symbol(lib, "fmi2GetReal");
    terminate = (fmi2TerminateTYPE *)symbol(lib, "fmi2Terminate");
    if (!instantiate || !free_instance || !setup || !enter_init || !exit_init || !do_step || !get_real ||
        !terminate)
        return 1;

    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    if (strcmp(mode, "bad-resource") == 0) {
        snprintf(resources, sizeof resources, "file://%s/no-such-resources-folder", dir);
    } else if (strcmp(mode, "bad-guid") == 0) {
        guid = "{00000000-1111-2222-3333-444444444444}";
    } else if (strcmp(mode, "bad-type") == 0) {
        type = fmi2ModelExchange;
    } else if (strcmp(mode, "run") != 0) {
        return fail("unknown mode");
    }

    /* loggingOn = false: errors must reach the logger all the same */
    c = instantiate("host", type, guid, resources, &callbacks, fmi2False, fmi2False);
    if (strcmp(mode, "run") != 0) {
        if (c != NULL) {
            free_instance(c);
            return fail("fmi2Instantiate accepted a bad argument");
        }
        printf("refused\n");
        return 0;
    }
    if (c == NULL) return fail("fmi2Instantiate returned NULL");
    if (setup(c, fmi2False, 0.0, 0.0, fmi2True, t_end) != fmi2OK) return fail("fmi2SetupExperiment");
    if (enter_init(c) != fmi2OK || exit_init(c) != fmi2OK) return fail("initialization");
    while (t < t_end - 0.5 * step) {
        status = do_step(c, t, step, fmi2True);
        if (status != fmi2OK) return fail("fmi2DoStep did not return fmi2OK");
        t += step;
    }
    if (n_vr > 0 && get_real(c, vrs, n_vr, values) != fmi2OK) return fail("fmi2GetReal");
    for (i = 0; i < n_vr; ++i) printf("%u=%.17g\n", (unsigned)vrs[i], values[i]);
    if (terminate(c) != fmi2OK) return fail("fmi2Terminate");
    free_instance(c);
    fflush(stdout);
    /* Return from main without dlclose, like fmusim: the binary's exit-time code runs in exit(). */
    return 0;
}
