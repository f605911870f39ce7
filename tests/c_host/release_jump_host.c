/*
 * release_jump_host.c -- a minimal FMI 2.0 Co-Simulation master in C, with no Python anywhere:
 * it loads the TMPJumper binary of an extracted FMU (dlopen, or LoadLibrary on Windows: see
 * fmu_loader.h), runs the paper's release jump at a fixed communication step and prints the
 * airtime and clearance of the first flight.
 *
 * It also walks the paths a master relies on (FMU state get/set/serialize, a second instance,
 * reset, an illegal call answered with fmi2Error, a rejected NaN input) so that a valgrind run
 * of this program covers them.
 *
 *   usage: release_jump_host <extracted FMU directory> [communication step in s, default 1e-3]
 *   output: airtime=<s> clearance=<m> t_liftoff=<s> t_landing=<s> jumps=<n>
 *   exit status: 0 on success, 1 on any failure (with a message on stderr)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_logger.h"
#include "fmu_loader.h"
#include "model_description.h"

typedef struct api {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2ResetTYPE *reset;
    fmi2TerminateTYPE *terminate;
} api;

static int fail(const char *what) {
    fprintf(stderr, "release_jump_host: %s\n", what);
    return 1;
}

/* Read a whole file into a NUL-terminated buffer (caller frees). */
static void *symbol(fmu_library lib, const char *name, int *missing) {
    void *s = fmu_library_symbol(lib, name);
    if (!s) {
        fprintf(stderr, "release_jump_host: symbol %s not found\n", name);
        *missing = 1;
    }
    return s;
}

/* Run from t = 0 until the first landing; returns 0 and the results, 1 on failure. */
static int release_jump(const api *f, fmi2Component c, double h, const fmi2ValueReference vr[5], double out[5]) {
    double t = 0.0;
    fmi2Integer jumps = 0;
    if (f->setup_experiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return fail("setupExperiment");
    if (f->enter_init(c) != fmi2OK || f->exit_init(c) != fmi2OK) return fail("initialisation");
    for (long n = 0; n < (long)(10.0 / h); n++) {
        double values[4];
        if (f->do_step(c, t, h, fmi2True) != fmi2OK) return fail("doStep");
        t += h;
        if (f->get_real(c, vr, 4, values) != fmi2OK) return fail("getReal");
        if (f->get_integer(c, &vr[4], 1, &jumps) != fmi2OK) return fail("getInteger");
        if (jumps == 1) out[1] = values[1]; /* clearance of the first flight (current or last) */
        if (values[0] > 0.0) {              /* the first landing */
            out[0] = values[0];
            out[2] = values[2];
            out[3] = values[3];
            out[4] = jumps;
            return 0;
        }
    }
    return fail("no landing within 10 s");
}

int main(int argc, char **argv) {
    char path[4096], guid[128], *xml;
    fmu_library lib;
    api f;
    int missing = 0, status = 0;
    fmi2ValueReference vr[5], vr_F_ext;
    double h = argc > 2 ? atof(argv[2]) : 1e-3, result[5] = {0}, again[5] = {0};
    fmi2CallbackFunctions callbacks = {fmi2_stderr_logger, calloc, free, NULL, NULL};
    fmi2Component c, other;

    if (argc < 2) return fail("usage: release_jump_host <extracted FMU directory> [step]");
    snprintf(path, sizeof path, "%s/modelDescription.xml", argv[1]);
    if (!(xml = read_file(path))) return fail("cannot read modelDescription.xml");
    if (!attribute(strstr(xml, "<fmiModelDescription"), "guid", guid, sizeof guid)) return fail("no guid");
    if (!value_reference(xml, "airtime", &vr[0]) || !value_reference(xml, "clearance", &vr[1]) ||
        !value_reference(xml, "t_liftoff", &vr[2]) || !value_reference(xml, "t_landing", &vr[3]) ||
        !value_reference(xml, "jumps", &vr[4]) || !value_reference(xml, "F_ext", &vr_F_ext)) {
        free(xml);
        return fail("output variables not found in modelDescription.xml");
    }
    free(xml);

    if (!fmu_binary_path(path, sizeof path, argv[1], 2, "TMPJumper")) return fail("FMI 2.0 names no such platform");
    if (!(lib = fmu_library_open(path))) return fail(fmu_library_error());
    f.instantiate = (fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate", &missing);
    f.free_instance = (fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance", &missing);
    f.setup_experiment = (fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment", &missing);
    f.enter_init = (fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode", &missing);
    f.exit_init = (fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode", &missing);
    f.do_step = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep", &missing);
    f.get_real = (fmi2GetRealTYPE *)symbol(lib, "fmi2GetReal", &missing);
    f.set_real = (fmi2SetRealTYPE *)symbol(lib, "fmi2SetReal", &missing);
    f.get_integer = (fmi2GetIntegerTYPE *)symbol(lib, "fmi2GetInteger", &missing);
    f.get_state = (fmi2GetFMUstateTYPE *)symbol(lib, "fmi2GetFMUstate", &missing);
    f.set_state = (fmi2SetFMUstateTYPE *)symbol(lib, "fmi2SetFMUstate", &missing);
    f.free_state = (fmi2FreeFMUstateTYPE *)symbol(lib, "fmi2FreeFMUstate", &missing);
    f.serialized_size = (fmi2SerializedFMUstateSizeTYPE *)symbol(lib, "fmi2SerializedFMUstateSize", &missing);
    f.serialize = (fmi2SerializeFMUstateTYPE *)symbol(lib, "fmi2SerializeFMUstate", &missing);
    f.deserialize = (fmi2DeSerializeFMUstateTYPE *)symbol(lib, "fmi2DeSerializeFMUstate", &missing);
    f.reset = (fmi2ResetTYPE *)symbol(lib, "fmi2Reset", &missing);
    f.terminate = (fmi2TerminateTYPE *)symbol(lib, "fmi2Terminate", &missing);
    if (missing) {
        fmu_library_close(lib);
        return 1;
    }

    c = f.instantiate("host", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    other = f.instantiate("other", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (!c || !other) {
        fmu_library_close(lib);
        return fail("fmi2Instantiate returned NULL");
    }
    /* an illegal call sequence must be answered with fmi2Error, not a crash */
    if (f.do_step(c, 0.0, h, fmi2True) != fmi2Error) status = fail("doStep before initialisation was accepted");

    if (!status && release_jump(&f, c, h, vr, result) != 0) status = 1;

    if (!status) {
        /* FMU state: snapshot after the landing, serialize it, read it back, step on from it twice:
         * the two continuations must be bit-identical; a NaN input in between is refused */
        fmi2FMUstate saved = NULL, restored = NULL;
        size_t size = 0;
        fmi2Byte *bytes = NULL;
        const double now = ceil(result[3] / h) * h; /* the communication point after the landing */
        const double nan_input = NAN;
        double first[4], second[4];
        if (f.get_state(c, &saved) != fmi2OK || f.serialized_size(c, saved, &size) != fmi2OK)
            status = fail("getFMUstate");
        if (!status && !(bytes = (fmi2Byte *)malloc(size))) status = fail("out of memory");
        if (!status && (f.serialize(c, saved, bytes, size) != fmi2OK || f.deserialize(c, bytes, size, &restored) != fmi2OK))
            status = fail("serialize/deserialize");
        free(bytes);
        if (!status && f.set_real(c, &vr_F_ext, 1, &nan_input) == fmi2OK) status = fail("a NaN input was accepted");
        if (!status && (f.set_state(c, restored) != fmi2OK || f.do_step(c, now, 0.05, fmi2False) != fmi2OK ||
                        f.get_real(c, vr, 4, first) != fmi2OK))
            status = fail("doStep after setFMUstate");
        if (!status && (f.set_state(c, saved) != fmi2OK || f.do_step(c, now, 0.05, fmi2False) != fmi2OK ||
                        f.get_real(c, vr, 4, second) != fmi2OK))
            status = fail("replay");
        if (!status && memcmp(first, second, sizeof first) != 0) status = fail("replay not bit-identical");
        f.free_state(c, &saved);
        f.free_state(c, &restored);
    }
    /* reset and run again on the same instance; a second instance gives the same numbers */
    if (!status && (f.reset(c) != fmi2OK || release_jump(&f, c, h, vr, again) != 0)) status = fail("run after reset");
    if (!status && memcmp(result, again, sizeof result) != 0) status = fail("reset run differs");
    if (!status && (release_jump(&f, other, h, vr, again) != 0 || memcmp(result, again, sizeof result) != 0))
        status = fail("second instance differs");
    if (!status) f.terminate(c);
    f.free_instance(c);
    f.free_instance(other);
    fmu_library_close(lib);
    if (status) return status;
    printf("airtime=%.17g clearance=%.17g t_liftoff=%.17g t_landing=%.17g jumps=%d\n", result[0], result[1],
           result[2], result[3], (int)result[4]);
    return 0;
}
