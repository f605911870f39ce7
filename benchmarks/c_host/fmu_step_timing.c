/*
 * fmu_step_timing.c -- time the native TMPJumper FMI 2 binary from a C host, no Python in the loop:
 *
 *   cs: the standard release jump in Co-Simulation at a fixed communication step (doStep only, from
 *       t = 0 to 0.63 s), repeated; prints the best time per doStep;
 *   me: fmi2SetTime + fmi2SetContinuousStates + fmi2GetDerivatives at states along a release, the
 *       calls a Model Exchange integrator makes per right-hand side; prints the best time per call
 *       and the number of heap allocations those calls made (this program's malloc, calloc and
 *       realloc count every call from the FMU: the binary is dlopened after them).
 *
 *   usage: fmu_step_timing <extracted FMU directory> <cs|me> [communication step, default 1e-3] [repeats]
 *   output: one line "ns_per_call=<ns> calls=<n> allocations=<n>"
 *
 * Build: gcc -O2 -std=c99 -I<fmpy/c-code> -rdynamic fmu_step_timing.c -ldl -lm (see
 * benchmarks/bench_native_fmu.py, which builds and runs it).
 */
#define _GNU_SOURCE
#include <limits.h>
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

/* ---- counting allocator: every malloc/calloc/realloc of the process goes through these ------- */
extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
static long allocations = 0;
void *malloc(size_t n) { allocations++; return __libc_malloc(n); }
void *calloc(size_t n, size_t m) { allocations++; return __libc_calloc(n, m); }
void *realloc(void *p, size_t n) { allocations++; return __libc_realloc(p, n); }

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int fail(const char *what) {
    fprintf(stderr, "fmu_step_timing: %s\n", what);
    return 1;
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    (void)name;
    (void)category;
    if (status != fmi2OK) fprintf(stderr, "FMU: %s\n", message);
}

/* The guid attribute of modelDescription.xml. */
static int read_guid(const char *dir, char *guid, size_t size) {
    char path[4096], text[65536];
    size_t n;
    const char *p, *end;
    FILE *f;
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    if (!(f = fopen(path, "rb"))) return 0;
    n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    if (!(p = strstr(text, " guid=\""))) return 0;
    p += 7;
    if (!(end = strchr(p, '"')) || (size_t)(end - p) >= size) return 0;
    memcpy(guid, p, (size_t)(end - p));
    guid[end - p] = '\0';
    return 1;
}

#define SYMBOL(type, name) type *name = (type *)dlsym(lib, #name)

int main(int argc, char **argv) {
    char path[4096], guid[128];
    void *lib;
    const int me = argc > 2 && strcmp(argv[2], "me") == 0;
    const double h = argc > 3 ? atof(argv[3]) : 1e-3;
    const int repeats = argc > 4 ? atoi(argv[4]) : 20;
    const double stop = 0.63; /* s: the nonlinear preset lands at 0.6085 s */
    double best = 1e300;
    long calls = 0, allocs = 0;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c;

    if (argc < 3) return fail("usage: fmu_step_timing <extracted FMU directory> <cs|me> [step] [repeats]");
    if (!read_guid(argv[1], guid, sizeof guid)) return fail("cannot read the guid from modelDescription.xml");
    snprintf(path, sizeof path, "%s/binaries/linux64/TMPJumper.so", argv[1]);
    if (!(lib = dlopen(path, RTLD_NOW | RTLD_LOCAL))) return fail(dlerror());
    {
        SYMBOL(fmi2InstantiateTYPE, fmi2Instantiate);
        SYMBOL(fmi2FreeInstanceTYPE, fmi2FreeInstance);
        SYMBOL(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
        SYMBOL(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
        SYMBOL(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
        SYMBOL(fmi2ResetTYPE, fmi2Reset);
        SYMBOL(fmi2DoStepTYPE, fmi2DoStep);
        SYMBOL(fmi2EnterContinuousTimeModeTYPE, fmi2EnterContinuousTimeMode);
        SYMBOL(fmi2NewDiscreteStatesTYPE, fmi2NewDiscreteStates);
        SYMBOL(fmi2SetTimeTYPE, fmi2SetTime);
        SYMBOL(fmi2SetContinuousStatesTYPE, fmi2SetContinuousStates);
        SYMBOL(fmi2GetContinuousStatesTYPE, fmi2GetContinuousStates);
        SYMBOL(fmi2GetDerivativesTYPE, fmi2GetDerivatives);
        if (!fmi2Instantiate || !fmi2Reset || !(me ? (void *)fmi2GetDerivatives : (void *)fmi2DoStep))
            return fail("FMI symbols missing (a Co-Simulation-only FMU has no Model Exchange)");
        char resources[4200], absolute[4096];
        if (!realpath(argv[1], absolute)) return fail("cannot resolve the FMU directory");
        snprintf(resources, sizeof resources, "file://%s/resources", absolute); /* pythonfmu needs it */
        c = fmi2Instantiate("timing", me ? fmi2ModelExchange : fmi2CoSimulation, guid, resources, &callbacks,
                            fmi2False, fmi2False);
        if (!c) return fail("fmi2Instantiate returned NULL");
        for (int r = 0; r < repeats; r++) {
            double t0, elapsed, x0[4];
            long n = 0, before;
            if (r > 0 && fmi2Reset(c) != fmi2OK) return fail("fmi2Reset");
            if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
                fmi2EnterInitializationMode(c) != fmi2OK || fmi2ExitInitializationMode(c) != fmi2OK)
                return fail("initialisation");
            if (me) {
                fmi2EventInfo info;
                double dx[4], x[4];
                memset(&info, 0, sizeof info);
                info.newDiscreteStatesNeeded = fmi2True;
                while (info.newDiscreteStatesNeeded) fmi2NewDiscreteStates(c, &info);
                if (fmi2EnterContinuousTimeMode(c) != fmi2OK) return fail("enterContinuousTimeMode");
                if (fmi2GetContinuousStates(c, x0, 4) != fmi2OK) return fail("getContinuousStates");
                before = allocations;
                t0 = now();
                /* states along the ground phase of a release: the upper mass rises by up to 10 mm */
                for (int k = 0; k < 20000; k++) {
                    memcpy(x, x0, sizeof x);
                    x[2] += 1e-2 * (double)(k % 1000) / 1000.0;
                    x[3] = 0.5 * (double)(k % 7);
                    fmi2SetTime(c, 1e-6 * k);
                    fmi2SetContinuousStates(c, x, 4);
                    if (fmi2GetDerivatives(c, dx, 4) != fmi2OK) return fail("getDerivatives");
                    n++;
                }
            } else {
                double t = 0.0;
                const long steps = (long)(stop / h + 0.5);
                before = allocations;
                t0 = now();
                for (long k = 0; k < steps; k++) {
                    if (fmi2DoStep(c, t, h, fmi2True) != fmi2OK) return fail("doStep");
                    t = (double)(k + 1) * h;
                    n++;
                }
            }
            elapsed = now() - t0;
            allocs = allocations - before;
            calls = n;
            if (elapsed / (double)n < best) best = elapsed / (double)n;
        }
        fmi2FreeInstance(c);
    }
    dlclose(lib);
    printf("ns_per_call=%.1f calls=%ld allocations=%ld\n", best * 1e9, calls, allocs);
    return 0;
}
