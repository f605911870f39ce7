/*
 * fmu_fuzz_host.c -- a random FMI importer: it dlopens one native tmpjump FMU binary (FMI 2 or
 * FMI 3) and drives it with random call sequences and random values, as an outside tester would:
 * calls in any order (legal or not), values from the modelDescription's start values to 1e308,
 * 5e-324, NaN and inf, wrong sizes and value references, communication steps from 0 to 1e300,
 * FMU states saved, restored, serialized and deserialized with edited bytes.
 *
 * What it reports, per run (the parent process, tools/fuzz_native_fmus.py, adds crashes and hangs
 * by running it in a child process with a time limit):
 *   NONFINITE seq=<i> call=<k> <what>   a call returned OK (or Warning) with a NaN or inf value
 *   NONDETERMINISTIC seq=<i> call=<k>   serializing the same FMU state twice gave different bytes
 *   REFUSEDVALID seq=<i> call=<k>       the FMU refused to deserialize bytes it had serialized itself
 *   FLIPCHANGED seq=<i> bit=<b> <why>   (bit-flip mode) a state with bit b flipped was accepted and
 *                                       the run from it differs from the run from the unflipped state,
 *                                       or its refusal changed the FMU state it was to be written into
 *   seq <i>                             printed (and flushed) before sequence i starts
 *   summary sequences=<n> calls=<n> ok=<n> warning=<n> discard=<n> error=<n> fatal=<n> nonfinite=<n>
 *           nondeterministic=<n> refused_valid=<n>
 *
 *   usage: fmu_fuzz_host <binary> <2|3> <spec file> <seed> <first sequence> <sequences> <calls per sequence>
 *                        [bitflip <stride> [redigest]]
 *
 * Bit-flip mode: each sequence brings an instance to a state (a plausible run or random calls),
 * serializes it, and flips every stride-th bit of the bytes, one at a time (stride 1: every
 * single-bit flip). A flipped state must be refused (Error, and an FMU state it was to be
 * deserialized into keeps its bytes) or, once set, give a continuation identical to that of the
 * unflipped state, status by status and bit for bit; the summary adds flips=<n>
 * flips_refused=<n> flips_accepted_same=<n> flips_changed=<n>. With "redigest" the host rewrites
 * the state's trailing CRC-64/XZ digest after each flip, as an attacker with the sources would: what
 * is refused then is refused by the FMU's field and consistency checks alone (a measurement: a
 * flipped low bit of a velocity is a different valid state, accepted and changing the outputs).
 *
 * The spec file (written by the parent from the modelDescription.xml):
 *   token <instantiation token>
 *   states <n>   indicators <n>     (one per line)
 *   var <vr> <R|I|B|E> <p|c|i|o|l|t> <min|nan> <max|nan> <start|nan>
 * Sequence i uses its own random stream (seed, i): a failing sequence is replayed alone.
 */
#include <dlfcn.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#define MAX_VARS 128
#define MAX_STATES 8
#define MAX_STATES_SAVED 4

/* ---- random numbers: splitmix64, one stream per sequence ------------------------------------ */

static uint64_t rng_state;

static uint64_t next_u64(void) {
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static double uniform(void) { return (double)(next_u64() >> 11) * (1.0 / 9007199254740992.0); }
static int below(int n) { return (int)(next_u64() % (uint64_t)n); }
static int chance(double p) { return uniform() < p; }

/* ---- the model, from the spec file ---------------------------------------------------------- */

typedef struct var {
    unsigned vr;
    char type;      /* R, I, B, E */
    char causality; /* p parameter, c calculated, i input, o output, l local, t independent */
    double min, max, start;
} var;

static var vars[MAX_VARS];
static int n_vars, n_states, n_indicators;
static char token[256];

static int read_spec(const char *path) {
    FILE *f = fopen(path, "r");
    char line[512];
    if (!f) return 0;
    while (fgets(line, sizeof line, f)) {
        var v;
        char type[8], causality[8], lo[64], hi[64], start[64];
        if (sscanf(line, "token %255s", token) == 1) continue;
        if (sscanf(line, "states %d", &n_states) == 1) continue;
        if (sscanf(line, "indicators %d", &n_indicators) == 1) continue;
        if (sscanf(line, "var %u %7s %7s %63s %63s %63s", &v.vr, type, causality, lo, hi, start) == 6 &&
            n_vars < MAX_VARS) {
            v.type = type[0];
            v.causality = causality[0];
            v.min = strtod(lo, NULL);
            v.max = strtod(hi, NULL);
            v.start = strtod(start, NULL);
            vars[n_vars++] = v;
        }
    }
    fclose(f);
    return n_vars > 0 && token[0] != '\0' && n_states <= MAX_STATES;
}

/* ---- random values -------------------------------------------------------------------------- */

static const double EXTREMES[] = {0.0, -0.0, 1.0, -1.0, 5e-324, -5e-324, 1e-310, 1e-100, 1e-9, 1e-3, 0.5, 2.0,
                                  1e3, 1e9, 1e100, 1e200, 1e300, 1e308, -1e308, DBL_MAX, -DBL_MAX};

static double random_real(const var *v) {
    const int pick = below(10);
    if (pick < 4 && isfinite(v->start)) { /* near the start value */
        return v->start * (1.0 + (uniform() - 0.5) * (pick == 0 ? 2.0 : 0.2)) + (pick == 1 ? uniform() - 0.5 : 0.0);
    }
    if (pick < 6 && isfinite(v->min) && isfinite(v->max)) return v->min + (v->max - v->min) * uniform();
    if (pick == 6) {
        const double edges[4] = {v->min, v->max, nextafter(v->min, -INFINITY), nextafter(v->max, INFINITY)};
        const double x = edges[below(4)];
        if (isfinite(x)) return x;
    }
    if (pick == 7) {
        const double odd[3] = {NAN, INFINITY, -INFINITY};
        return odd[below(3)];
    }
    {
        const double x = EXTREMES[below((int)(sizeof EXTREMES / sizeof EXTREMES[0]))];
        return chance(0.5) ? x : -x;
    }
}

static long long random_integer(const var *v) {
    static const long long EDGES[] = {0, 1, -1, 2, 5, 12345, INT_MAX, INT_MIN, 2147483648LL, -2147483649LL,
                                      LLONG_MAX, LLONG_MIN};
    if (chance(0.5) && isfinite(v->start)) return (long long)v->start + below(3) - 1;
    if (chance(0.3) && isfinite(v->min) && isfinite(v->max)) return (long long)v->min + below((int)(v->max - v->min + 1));
    return EDGES[below((int)(sizeof EDGES / sizeof EDGES[0]))];
}

static double random_step(void) {
    static const double STEPS[] = {0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-3, 1e-3, 1e-3, 0.01, 0.01, 0.05, 0.1, 0.5,
                                   1.0, 10.0, 1e3, 1e6, 1e300, -1e-3, NAN, INFINITY};
    return STEPS[below((int)(sizeof STEPS / sizeof STEPS[0]))];
}

static double random_time(double now) {
    switch (below(6)) {
        case 0: return now;
        case 1: return now + 1e-3;
        case 2: return now + uniform();
        case 3: return -1.0;
        case 4: return chance(0.5) ? NAN : 1e300;
        default: return now + 1e-6;
    }
}

/* value references: mostly those of the model's variables of a type, sometimes unknown ones */
static unsigned random_vr(char type) {
    if (chance(0.04)) return chance(0.5) ? 100000u : 0xffffffffu;
    for (int tries = 0; tries < 50; tries++) {
        const var *v = &vars[below(n_vars)];
        if (type == 0 || v->type == type) return v->vr;
    }
    return vars[below(n_vars)].vr;
}

static const var *find_var(unsigned vr) {
    for (int i = 0; i < n_vars; i++)
        if (vars[i].vr == vr) return &vars[i];
    return NULL;
}

/* ---- bookkeeping ---------------------------------------------------------------------------- */

static long n_calls, n_status[5], n_nonfinite, n_nondeterministic, n_refused_valid;
static long sequence_index;

static int count(int status) {
    n_calls++;
    if (status >= 0 && status <= 4) n_status[status]++;
    return status;
}

static void nonfinite(const char *what, unsigned vr, double value) {
    n_nonfinite++;
    printf("NONFINITE seq=%ld call=%ld %s vr=%u value=%g\n", sequence_index, n_calls, what, vr, value);
    fflush(stdout);
}

/* Check values returned under OK or Warning. */
static void check_finite(int status, const char *what, const unsigned *vr, const double *x, size_t n) {
    if (status > 1) return;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) nonfinite(what, vr ? vr[i] : (unsigned)i, x[i]);
}

static int check_finite_status(int status, const char *what, const unsigned *vr, const double *x, size_t n) {
    check_finite(status, what, vr, x, n);
    return status;
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...) {
    (void)env, (void)name, (void)status, (void)category; /* messages are not the subject here, */
    if (getenv("FUZZ_LOG") && strstr(message, "refused: ")) { /* except why a state was refused */
        va_list args;
        va_start(args, message);
        vfprintf(stderr, message, args);
        va_end(args);
        fputc('\n', stderr);
    }
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env, (void)status, (void)category;
    if (getenv("FUZZ_LOG") && strstr(message, "refused: ")) fprintf(stderr, "%s\n", message);
}

/* ---- the FMI API of the binary -------------------------------------------------------------- */

static void *lib;

static void *sym(const char *name) {
    void *s = dlsym(lib, name);
    if (!s) {
        fprintf(stderr, "fmu_fuzz_host: symbol %s not found\n", name);
        exit(2);
    }
    return s;
}

#define F2(name) ((fmi2##name##TYPE *)sym("fmi2" #name))
#define F3(name) ((fmi3##name##TYPE *)sym("fmi3" #name))

typedef struct session {
    int fmi;
    int me; /* 1 Model Exchange, 0 Co-Simulation */
    void *c;
    double t;               /* the time this host believes the FMU is at */
    void *saved[MAX_STATES_SAVED];
} session;

static int get_reals(session *s, const unsigned *vr, size_t n, double *x) {
    return s->fmi == 2 ? F2(GetReal)(s->c, vr, n, x) : F3(GetFloat64)(s->c, vr, n, x, n);
}

static int set_reals(session *s, const unsigned *vr, size_t n, const double *x) {
    return s->fmi == 2 ? F2(SetReal)(s->c, vr, n, x) : F3(SetFloat64)(s->c, vr, n, x, n);
}

static void all_reals(session *s) {
    unsigned vr[MAX_VARS] = {0};
    double x[MAX_VARS] = {0.0};
    size_t n = 0;
    for (int i = 0; i < n_vars; i++)
        if (vars[i].type == 'R') vr[n++] = vars[i].vr;
    if (check_finite_status(count(get_reals(s, vr, n, x)), "getReal(all)", vr, x, n) <= 1) return;
    /* refused as a whole (e.g. the outputs cannot be computed): every variable alone, so that a
     * NaN among those that can be read is not hidden behind the error of another */
    for (size_t i = 0; i < n; i++) check_finite(count(get_reals(s, &vr[i], 1, &x[i])), "getReal", &vr[i], &x[i], 1);
}

/* ---- one call of each kind ------------------------------------------------------------------ */

static void call_set_values(session *s) {
    unsigned vr[4];
    const size_t n = (size_t)below(4);
    const char type = "RRRIBE"[below(6)];
    for (size_t i = 0; i < n; i++) vr[i] = random_vr(type);
    if (type == 'R') {
        double x[4];
        for (size_t i = 0; i < n; i++) {
            const var *v = find_var(vr[i]);
            x[i] = v ? random_real(v) : random_real(&vars[0]);
        }
        count(set_reals(s, vr, n, x));
    } else if (type == 'B') {
        if (s->fmi == 2) {
            fmi2Boolean b[4];
            for (size_t i = 0; i < n; i++) b[i] = below(3);
            count(F2(SetBoolean)(s->c, vr, n, b));
        } else {
            fmi3Boolean b[4];
            for (size_t i = 0; i < n; i++) b[i] = chance(0.5);
            count(F3(SetBoolean)(s->c, vr, n, b, n));
        }
    } else {
        long long k[4];
        for (size_t i = 0; i < n; i++) {
            const var *v = find_var(vr[i]);
            k[i] = v ? random_integer(v) : 7;
        }
        if (s->fmi == 2) {
            fmi2Integer x[4];
            for (size_t i = 0; i < n; i++) x[i] = (fmi2Integer)k[i];
            count(F2(SetInteger)(s->c, vr, n, x));
        } else if (type == 'E') {
            fmi3Int64 x[4];
            for (size_t i = 0; i < n; i++) x[i] = k[i];
            count(F3(SetInt64)(s->c, vr, n, x, n));
        } else {
            fmi3Int32 x[4];
            for (size_t i = 0; i < n; i++) x[i] = (fmi3Int32)k[i];
            count(F3(SetInt32)(s->c, vr, n, x, n));
        }
    }
}

static void call_get_values(session *s) {
    unsigned vr[4];
    const size_t n = (size_t)below(4) + 1;
    const char type = "RRIBE"[below(5)];
    for (size_t i = 0; i < n; i++) vr[i] = random_vr(type);
    if (type == 'R') {
        double x[4];
        check_finite(count(get_reals(s, vr, n, x)), "getReal", vr, x, n);
    } else if (s->fmi == 2) {
        fmi2Integer x[4];
        fmi2Boolean b[4];
        count(type == 'B' ? F2(GetBoolean)(s->c, vr, n, b) : F2(GetInteger)(s->c, vr, n, x));
    } else {
        fmi3Int32 x[4];
        fmi3Int64 y[4];
        fmi3Boolean b[4];
        count(type == 'B' ? F3(GetBoolean)(s->c, vr, n, b, n)
                          : (type == 'E' ? F3(GetInt64)(s->c, vr, n, y, n) : F3(GetInt32)(s->c, vr, n, x, n)));
    }
}

static void call_life_cycle(session *s) {
    const int which = below(6);
    const int tol_defined = chance(0.5), stop_defined = chance(0.5);
    const double tol = chance(0.8) ? pow(10.0, -(double)below(14)) : (chance(0.5) ? -1.0 : NAN);
    const double start = chance(0.85) ? 0.0 : random_time(0.0), stop = chance(0.8) ? 1.0 : random_time(0.0);
    int st;
    switch (which) {
        case 0:
            if (s->fmi == 2) {
                st = count(F2(SetupExperiment)(s->c, tol_defined, tol, start, stop_defined, stop));
                if (st <= 1) s->t = start;
            } else {
                st = count(F3(EnterInitializationMode)(s->c, tol_defined, tol, start, stop_defined, stop));
                if (st <= 1) s->t = start;
            }
            break;
        case 1:
            count(s->fmi == 2 ? F2(EnterInitializationMode)(s->c)
                              : (s->me ? F3(EnterEventMode)(s->c) : F3(EnterStepMode)(s->c)));
            break;
        case 2:
            count(s->fmi == 2 ? F2(ExitInitializationMode)(s->c) : F3(ExitInitializationMode)(s->c));
            break;
        case 3:
            count(s->fmi == 2 ? F2(Terminate)(s->c) : F3(Terminate)(s->c));
            break;
        case 4:
            count(s->fmi == 2 ? F2(Reset)(s->c) : F3(Reset)(s->c));
            s->t = 0.0;
            break;
        default: {
            static const char *CATEGORIES[] = {"logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                               "logCalls", "logNothing", ""};
            const char *names[2] = {CATEGORIES[below(7)], CATEGORIES[below(7)]};
            const size_t n = (size_t)below(3);
            count(s->fmi == 2 ? F2(SetDebugLogging)(s->c, chance(0.5), n, names)
                              : F3(SetDebugLogging)(s->c, chance(0.5), n, names));
        }
    }
}

/* Model Exchange, in Event Mode: one event update, then back to Continuous Time Mode. */
static void update_discrete_and_continue(session *s) {
    if (s->fmi == 2) {
        fmi2EventInfo info;
        count(F2(NewDiscreteStates)(s->c, &info));
        count(F2(EnterContinuousTimeMode)(s->c));
    } else {
        fmi3Boolean a, b, c, d, e;
        double next;
        count(F3(UpdateDiscreteStates)(s->c, &a, &b, &c, &d, &e, &next));
        count(F3(EnterContinuousTimeMode)(s->c));
    }
}

/* A proper start: experiment, initialisation, (ME) the first event iteration. */
static void initialise(session *s) {
    if (s->fmi == 2) {
        count(F2(SetupExperiment)(s->c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        count(F2(EnterInitializationMode)(s->c));
    } else {
        count(F3(EnterInitializationMode)(s->c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    }
    s->t = 0.0;
    for (int i = below(3); i > 0; i--) call_set_values(s);
    count(s->fmi == 2 ? F2(ExitInitializationMode)(s->c) : F3(ExitInitializationMode)(s->c));
    if (s->me) update_discrete_and_continue(s);
}

static void call_do_step(session *s) {
    const double t = chance(0.9) ? s->t : random_time(s->t);
    const double h = random_step();
    int st;
    if (s->fmi == 2) {
        st = count(F2(DoStep)(s->c, t, h, chance(0.5)));
        if (st == fmi2OK) s->t = t + h;
        if (st == fmi2Discard) {
            double last = NAN;
            fmi2Boolean ended = 0;
            if (count(F2(GetRealStatus)(s->c, fmi2LastSuccessfulTime, &last)) <= 1) {
                check_finite(0, "lastSuccessfulTime", NULL, &last, 1);
                s->t = last;
            }
            count(F2(GetBooleanStatus)(s->c, fmi2Terminated, &ended));
        }
    } else {
        fmi3Boolean event = 0, terminate = 0, early = 0;
        double last = NAN;
        st = count(F3(DoStep)(s->c, t, h, chance(0.5), &event, &terminate, &early, &last));
        if (st <= fmi3Discard) {
            check_finite(0, "lastSuccessfulTime", NULL, &last, 1);
            s->t = last;
        }
    }
    if (st <= 1 && chance(0.7)) all_reals(s);
}

/* Model Exchange: the importer's calls, including a few explicit Euler steps. */
static void call_model_exchange(session *s) {
    double x[MAX_STATES], dx[MAX_STATES], z[16];
    const size_t ns = (size_t)n_states, nz = (size_t)n_indicators;
    const size_t wrong = (size_t)below(3) == 0 ? (size_t)below(9) : 0; /* sometimes a wrong count */
    const size_t ks = wrong && wrong <= MAX_STATES ? wrong : ns, kz = wrong && wrong <= 16 ? wrong : nz;
    int st;
    switch (below(10)) {
        case 0:
            count(s->fmi == 2 ? F2(EnterEventMode)(s->c) : F3(EnterEventMode)(s->c));
            break;
        case 1:
            if (s->fmi == 2) {
                fmi2EventInfo info;
                count(F2(NewDiscreteStates)(s->c, &info));
            } else {
                fmi3Boolean a, b, c, d, e;
                double next;
                count(F3(UpdateDiscreteStates)(s->c, &a, &b, &c, &d, &e, &next));
            }
            break;
        case 2:
            count(s->fmi == 2 ? F2(EnterContinuousTimeMode)(s->c) : F3(EnterContinuousTimeMode)(s->c));
            break;
        case 3: {
            const double t = random_time(s->t);
            st = count(s->fmi == 2 ? F2(SetTime)(s->c, t) : F3(SetTime)(s->c, t));
            if (st <= 1) s->t = t;
            break;
        }
        case 4:
            for (size_t i = 0; i < ks; i++) {
                const var *v = NULL;
                for (int k = 0; k < n_vars && !v; k++)
                    if (vars[k].type == 'R' && vars[k].causality == 'o' && vars[k].start == vars[k].start) v = &vars[k];
                x[i] = chance(0.7) ? uniform() * 0.3 : random_real(v ? v : &vars[0]);
            }
            count(s->fmi == 2 ? F2(SetContinuousStates)(s->c, x, ks) : F3(SetContinuousStates)(s->c, x, ks));
            break;
        case 5:
            st = count(s->fmi == 2 ? F2(GetDerivatives)(s->c, dx, ks) : F3(GetContinuousStateDerivatives)(s->c, dx, ks));
            if (ks == ns) check_finite(st, "getDerivatives", NULL, dx, ks);
            break;
        case 6:
            st = count(s->fmi == 2 ? F2(GetEventIndicators)(s->c, z, kz) : F3(GetEventIndicators)(s->c, z, kz));
            if (kz == nz) check_finite(st, "getEventIndicators", NULL, z, kz);
            break;
        case 7:
            st = count(s->fmi == 2 ? F2(GetContinuousStates)(s->c, x, ks) : F3(GetContinuousStates)(s->c, x, ks));
            if (ks == ns) check_finite(st, "getContinuousStates", NULL, x, ks);
            break;
        default: {
            /* explicit Euler, a few steps at a random step size, as a naive importer does */
            const double h = random_step();
            for (int k = 0; k < 1 + below(20); k++) {
                fmi2Boolean enter = 0, terminate = 0;
                fmi3Boolean enter3 = 0, terminate3 = 0;
                st = count(s->fmi == 2 ? F2(GetContinuousStates)(s->c, x, ns) : F3(GetContinuousStates)(s->c, x, ns));
                if (st > 1) break;
                st = count(s->fmi == 2 ? F2(GetDerivatives)(s->c, dx, ns)
                                       : F3(GetContinuousStateDerivatives)(s->c, dx, ns));
                check_finite(st, "getDerivatives", NULL, dx, ns);
                if (st > 1) break;
                for (size_t i = 0; i < ns; i++) x[i] += h * dx[i];
                st = count(s->fmi == 2 ? F2(SetTime)(s->c, s->t + h) : F3(SetTime)(s->c, s->t + h));
                if (st <= 1) s->t += h;
                count(s->fmi == 2 ? F2(SetContinuousStates)(s->c, x, ns) : F3(SetContinuousStates)(s->c, x, ns));
                st = count(s->fmi == 2 ? F2(GetEventIndicators)(s->c, z, nz) : F3(GetEventIndicators)(s->c, z, nz));
                check_finite(st, "getEventIndicators", NULL, z, nz);
                if (s->fmi == 2) {
                    count(F2(CompletedIntegratorStep)(s->c, fmi2True, &enter, &terminate));
                } else {
                    count(F3(CompletedIntegratorStep)(s->c, fmi3True, &enter3, &terminate3));
                }
                if (chance(0.1)) {
                    count(s->fmi == 2 ? F2(EnterEventMode)(s->c) : F3(EnterEventMode)(s->c));
                    update_discrete_and_continue(s);
                }
            }
            all_reals(s);
        }
    }
}

static void call_derivatives(session *s) {
    unsigned unknown[3], known[3];
    double seed[3], out[3];
    const size_t nu = (size_t)below(3) + 1, nk = (size_t)below(3) + 1;
    int st;
    for (size_t i = 0; i < nu; i++) unknown[i] = random_vr('R');
    for (size_t i = 0; i < nk; i++) {
        known[i] = random_vr('R');
        seed[i] = uniform() * 2.0 - 1.0; /* moderate seeds: a finite answer is expected */
    }
    if (s->fmi == 2) {
        st = count(F2(GetDirectionalDerivative)(s->c, unknown, nu, known, nk, seed, out));
    } else {
        st = count(F3(GetDirectionalDerivative)(s->c, unknown, nu, known, nk, seed, nk, out, nu));
    }
    check_finite(st, "getDirectionalDerivative", unknown, out, nu);
}

/* FMU states: get, set, free, serialize (twice: the bytes must agree), deserialize edited bytes. */
static void call_fmu_state(session *s) {
    const int slot = below(MAX_STATES_SAVED);
    switch (below(5)) {
        case 0:
            count(s->fmi == 2 ? F2(GetFMUstate)(s->c, &s->saved[slot]) : F3(GetFMUState)(s->c, &s->saved[slot]));
            break;
        case 1:
            if (s->saved[slot]) count(s->fmi == 2 ? F2(SetFMUstate)(s->c, s->saved[slot]) : F3(SetFMUState)(s->c, s->saved[slot]));
            break;
        case 2:
            count(s->fmi == 2 ? F2(FreeFMUstate)(s->c, &s->saved[slot]) : F3(FreeFMUState)(s->c, &s->saved[slot]));
            break;
        default: {
            size_t size = 0;
            unsigned char *a, *b;
            void *restored = NULL;
            int st;
            if (!s->saved[slot]) break;
            st = count(s->fmi == 2 ? F2(SerializedFMUstateSize)(s->c, s->saved[slot], &size)
                                   : F3(SerializedFMUStateSize)(s->c, s->saved[slot], &size));
            if (st > 1 || size == 0 || size > (1u << 20)) break;
            a = (unsigned char *)malloc(size);
            b = (unsigned char *)malloc(size);
            memset(a, 0xa5, size);
            memset(b, 0x5a, size); /* different fill: padding that is not written shows up */
            count(s->fmi == 2 ? F2(SerializeFMUstate)(s->c, s->saved[slot], (fmi2Byte *)a, size)
                              : F3(SerializeFMUState)(s->c, s->saved[slot], a, size));
            count(s->fmi == 2 ? F2(SerializeFMUstate)(s->c, s->saved[slot], (fmi2Byte *)b, size)
                              : F3(SerializeFMUState)(s->c, s->saved[slot], b, size));
            if (memcmp(a, b, size) != 0) {
                n_nondeterministic++;
                printf("NONDETERMINISTIC seq=%ld call=%ld\n", sequence_index, n_calls);
                fflush(stdout);
            }
            /* the unedited bytes are a state this FMU made: it must take them back */
            st = count(s->fmi == 2 ? F2(DeSerializeFMUstate)(s->c, (fmi2Byte *)b, size, &restored)
                                   : F3(DeserializeFMUState)(s->c, b, size, &restored));
            if (st > 1) {
                n_refused_valid++;
                printf("REFUSEDVALID seq=%ld call=%ld\n", sequence_index, n_calls);
                fflush(stdout);
            } else if (restored) {
                count(s->fmi == 2 ? F2(FreeFMUstate)(s->c, &restored) : F3(FreeFMUState)(s->c, &restored));
            }
            /* edit the bytes: a byte, a double, an int, or nothing */
            if (chance(0.8)) {
                const size_t at = (size_t)below((int)size);
                switch (below(4)) {
                    case 0: a[at] ^= (unsigned char)(1u << below(8)); break;
                    case 1:
                        if (at + sizeof(double) <= size) {
                            const double x = random_real(&vars[below(n_vars)]);
                            memcpy(a + (at & ~(size_t)7), &x, sizeof x);
                        }
                        break;
                    case 2:
                        if (at + sizeof(int) <= size) {
                            const int k = (int)random_integer(&vars[0]);
                            memcpy(a + (at & ~(size_t)3), &k, sizeof k);
                        }
                        break;
                    default: a[at] = (unsigned char)next_u64(); break;
                }
            }
            st = count(s->fmi == 2 ? F2(DeSerializeFMUstate)(s->c, (fmi2Byte *)a, size - (chance(0.05) ? 1 : 0), &restored)
                                   : F3(DeserializeFMUState)(s->c, a, size - (chance(0.05) ? 1 : 0), &restored));
            if (st <= 1 && restored) {
                st = count(s->fmi == 2 ? F2(SetFMUstate)(s->c, restored) : F3(SetFMUState)(s->c, restored));
                count(s->fmi == 2 ? F2(FreeFMUstate)(s->c, &restored) : F3(FreeFMUState)(s->c, &restored));
                if (st <= 1) all_reals(s);
            }
            free(a);
            free(b);
        }
    }
}

static void call_status(session *s) {
    if (s->fmi == 2) {
        double x = 0.0;
        fmi2Boolean b = 0;
        fmi2Status status;
        int st;
        switch (below(3)) {
            case 0:
                st = count(F2(GetRealStatus)(s->c, (fmi2StatusKind)below(4), &x));
                check_finite(st, "getRealStatus", NULL, &x, 1);
                break;
            case 1: count(F2(GetBooleanStatus)(s->c, (fmi2StatusKind)below(4), &b)); break;
            default: count(F2(GetStatus)(s->c, (fmi2StatusKind)below(4), &status));
        }
    } else {
        double x[2];
        unsigned vr[1] = {random_vr('R')};
        int order[1] = {1};
        count(F3(GetOutputDerivatives)(s->c, vr, 1, order, x, 1));
    }
}

/* ---- one sequence --------------------------------------------------------------------------- */

static void *instantiate(session *s) {
    const char *tok = chance(0.03) ? "{00000000-0000-0000-0000-000000000000}" : token;
    const char *name = chance(0.05) ? NULL : "fuzz";
    const int logging = chance(0.3);
    if (s->fmi == 2) {
        static fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};
        return F2(Instantiate)(name, s->me ? fmi2ModelExchange : fmi2CoSimulation, tok, "file:///nonexistent", &callbacks,
                               fmi2False, logging);
    }
    if (s->me) return F3(InstantiateModelExchange)(name, tok, NULL, fmi3False, logging, NULL, logger3);
    return F3(InstantiateCoSimulation)(name, tok, NULL, fmi3False, logging, chance(0.2), chance(0.5), NULL, 0, NULL,
                                       logger3, NULL);
}

static void run_sequence(int fmi, long calls) {
    session s;
    memset(&s, 0, sizeof s);
    s.fmi = fmi;
    s.me = chance(0.5);
    n_calls++;
    s.c = instantiate(&s);
    if (!s.c) return;
    if (chance(0.6)) initialise(&s);
    for (long k = 0; k < calls; k++) {
        const int pick = below(100);
        if (pick < 18) call_set_values(&s);
        else if (pick < 30) call_get_values(&s);
        else if (pick < 40) call_life_cycle(&s);
        else if (pick < 60) {
            if (s.me && chance(0.9)) call_model_exchange(&s);
            else call_do_step(&s);
        } else if (pick < 66) call_derivatives(&s);
        else if (pick < 84) call_fmu_state(&s);
        else if (pick < 88) call_status(&s);
        else if (pick < 94) all_reals(&s);
        else if (pick < 97) initialise(&s);
        else {
            /* a second instance of the same FMU runs beside the first, then goes */
            session other = s;
            memset(other.saved, 0, sizeof other.saved);
            other.me = chance(0.5);
            other.c = instantiate(&other);
            if (other.c) {
                initialise(&other);
                if (other.me) call_model_exchange(&other);
                else call_do_step(&other);
                if (fmi == 2) F2(FreeInstance)(other.c);
                else F3(FreeInstance)(other.c);
            }
        }
    }
    for (int i = 0; i < MAX_STATES_SAVED; i++) {
        if (s.saved[i]) count(fmi == 2 ? F2(FreeFMUstate)(s.c, &s.saved[i]) : F3(FreeFMUState)(s.c, &s.saved[i]));
    }
    if (fmi == 2) F2(FreeInstance)(s.c);
    else F3(FreeInstance)(s.c);
}

/* ---- bit-flip mode -------------------------------------------------------------------------- */

#define CONTINUATION_STEPS 6
#define RECORD_SIZE (CONTINUATION_STEPS * (MAX_VARS + MAX_STATES + 1) * 2)

static long n_flips, n_flips_refused, n_flips_same, n_flips_changed;
static int redigest_flips;

#define DIGEST_SIZE 8

/* CRC-64/XZ, bit by bit (the published algorithm; the FMU's own is not used here). */
static uint64_t crc64_xz(const unsigned char *p, size_t n) {
    uint64_t crc = ~(uint64_t)0;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ ((crc & 1) ? 0xC96C5795D7870F42ULL : 0);
    }
    return ~crc;
}

static void redigest(unsigned char *bytes, size_t size) {
    const uint64_t d = crc64_xz(bytes, size - DIGEST_SIZE);
    for (int k = 0; k < DIGEST_SIZE; k++) bytes[size - DIGEST_SIZE + k] = (unsigned char)(d >> (8 * k));
}

/* Every Real alone (status and value) into rec, from index k; returns the new index. */
static size_t record_reals(session *s, double *rec, size_t k) {
    for (int i = 0; i < n_vars; i++) {
        double x = 0.0;
        int st;
        if (vars[i].type != 'R') continue;
        st = get_reals(s, &vars[i].vr, 1, &x);
        rec[k++] = (double)st;
        rec[k++] = st <= 1 ? x : 0.0;
    }
    return k;
}

/* The same calls after every restore: a few communication steps (CS) or explicit Euler steps
 * with the event update (ME), every Real recorded after each. Returns the number recorded. */
static size_t continuation(session *s, double t0, double *rec) {
    double t = t0, x[MAX_STATES], dx[MAX_STATES], z[16];
    const size_t ns = (size_t)n_states, nz = (size_t)n_indicators;
    size_t k = 0;
    for (int step = 0; step < CONTINUATION_STEPS; step++) {
        const double h = step % 2 ? 1e-3 : 7e-3;
        if (!s->me) {
            if (s->fmi == 2) {
                rec[k++] = (double)F2(DoStep)(s->c, t, h, fmi2True);
            } else {
                fmi3Boolean event = 0, terminate = 0, early = 0;
                double last = 0.0;
                rec[k++] = (double)F3(DoStep)(s->c, t, h, fmi3True, &event, &terminate, &early, &last);
                rec[k++] = last;
            }
        } else {
            fmi2Boolean enter = 0, terminate = 0;
            fmi3Boolean enter3 = 0, terminate3 = 0;
            int st = s->fmi == 2 ? F2(GetContinuousStates)(s->c, x, ns) : F3(GetContinuousStates)(s->c, x, ns);
            rec[k++] = (double)st;
            st = s->fmi == 2 ? F2(GetDerivatives)(s->c, dx, ns) : F3(GetContinuousStateDerivatives)(s->c, dx, ns);
            rec[k++] = (double)st;
            for (size_t i = 0; i < ns; i++) x[i] = st <= 1 ? x[i] + h * dx[i] : 0.0;
            rec[k++] = (double)(s->fmi == 2 ? F2(SetTime)(s->c, t + h) : F3(SetTime)(s->c, t + h));
            rec[k++] = (double)(s->fmi == 2 ? F2(SetContinuousStates)(s->c, x, ns) : F3(SetContinuousStates)(s->c, x, ns));
            rec[k++] = (double)(s->fmi == 2 ? F2(GetEventIndicators)(s->c, z, nz) : F3(GetEventIndicators)(s->c, z, nz));
            rec[k++] = (double)(s->fmi == 2 ? F2(CompletedIntegratorStep)(s->c, fmi2True, &enter, &terminate)
                                            : F3(CompletedIntegratorStep)(s->c, fmi3True, &enter3, &terminate3));
            if (enter || enter3) {
                rec[k++] = (double)(s->fmi == 2 ? F2(EnterEventMode)(s->c) : F3(EnterEventMode)(s->c));
                update_discrete_and_continue(s);
            }
        }
        t += h;
        k = record_reals(s, rec, k);
    }
    return k;
}

static int deserialize(session *s, const unsigned char *bytes, size_t size, void **state) {
    return s->fmi == 2 ? F2(DeSerializeFMUstate)(s->c, (const fmi2Byte *)bytes, size, state)
                       : F3(DeserializeFMUState)(s->c, bytes, size, state);
}

static int serialize(session *s, void *state, unsigned char *bytes, size_t size) {
    return s->fmi == 2 ? F2(SerializeFMUstate)(s->c, state, (fmi2Byte *)bytes, size)
                       : F3(SerializeFMUState)(s->c, state, bytes, size);
}

static int set_state(session *s, void *state) {
    return s->fmi == 2 ? F2(SetFMUstate)(s->c, state) : F3(SetFMUState)(s->c, state);
}

static void free_state(session *s, void **state) {
    if (*state) (void)(s->fmi == 2 ? F2(FreeFMUstate)(s->c, state) : F3(FreeFMUState)(s->c, state));
}

static void flip_changed(long bit, const char *why) {
    n_flips_changed++;
    printf("FLIPCHANGED seq=%ld bit=%ld %s\n", sequence_index, bit, why);
    fflush(stdout);
}

/* One sequence of the bit-flip mode: a state, then every stride-th single-bit flip of its bytes. */
static void run_bitflip_sequence(int fmi, long calls, long stride) {
    static double reference[RECORD_SIZE], record[RECORD_SIZE];
    session s;
    void *saved = NULL, *target = NULL, *restored = NULL;
    unsigned char *blob = NULL, *flipped = NULL, *after = NULL, *target_bytes = NULL;
    size_t size = 0, n_reference;
    double t0;
    memset(&s, 0, sizeof s);
    s.fmi = fmi;
    s.me = chance(0.5);
    n_calls++;
    {
        /* a clean instance: no wrong token, a name */
        static fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};
        if (fmi == 2) s.c = F2(Instantiate)("flip", s.me ? fmi2ModelExchange : fmi2CoSimulation, token,
                                            "file:///nonexistent", &callbacks, fmi2False, fmi2False);
        else if (s.me) s.c = F3(InstantiateModelExchange)("flip", token, NULL, fmi3False, fmi3False, NULL, logger3);
        else s.c = F3(InstantiateCoSimulation)("flip", token, NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                               NULL, logger3, NULL);
    }
    if (!s.c) return;
    /* the state: mostly a plausible run (in flight, landed, at rest), sometimes random calls */
    if (chance(0.9)) {
        if (s.fmi == 2) {
            count(F2(SetupExperiment)(s.c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
            count(F2(EnterInitializationMode)(s.c));
        } else {
            count(F3(EnterInitializationMode)(s.c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
        }
        if (chance(0.3)) call_set_values(&s);
        count(s.fmi == 2 ? F2(ExitInitializationMode)(s.c) : F3(ExitInitializationMode)(s.c));
        if (s.me) update_discrete_and_continue(&s);
        s.t = 0.0;
        if (chance(0.8)) {
            const long n = below(400);
            double rec[RECORD_SIZE];
            for (long k = 0; k < n / CONTINUATION_STEPS; k++) {
                (void)continuation(&s, s.t, rec);
                s.t += CONTINUATION_STEPS / 2 * 8e-3;
            }
        }
    } else {
        for (long k = below((int)calls + 1); k > 0; k--) {
            const int pick = below(4);
            if (pick == 0) call_set_values(&s);
            else if (pick == 1) call_life_cycle(&s);
            else if (s.me) call_model_exchange(&s);
            else call_do_step(&s);
        }
    }
    t0 = s.t;
    if (count(s.fmi == 2 ? F2(GetFMUstate)(s.c, &saved) : F3(GetFMUState)(s.c, &saved)) > 1 ||
        count(s.fmi == 2 ? F2(SerializedFMUstateSize)(s.c, saved, &size) : F3(SerializedFMUStateSize)(s.c, saved, &size)) > 1 ||
        size == 0 || size > (1u << 20))
        goto done;
    blob = (unsigned char *)malloc(size);
    flipped = (unsigned char *)malloc(size);
    after = (unsigned char *)malloc(size);
    target_bytes = (unsigned char *)malloc(size);
    if (!blob || !flipped || !after || !target_bytes || count(serialize(&s, saved, blob, size)) > 1) goto done;
    /* the reference: the continuation from the unflipped bytes */
    if (count(deserialize(&s, blob, size, &restored)) > 1 || count(set_state(&s, restored)) > 1) {
        n_refused_valid++;
        printf("REFUSEDVALID seq=%ld call=%ld\n", sequence_index, n_calls);
        fflush(stdout);
        goto done;
    }
    n_reference = continuation(&s, t0, reference);
    /* a state to deserialize into: the one after the reference run */
    if (count(s.fmi == 2 ? F2(GetFMUstate)(s.c, &target) : F3(GetFMUState)(s.c, &target)) > 1 ||
        count(serialize(&s, target, target_bytes, size)) > 1)
        free_state(&s, &target);
    for (long bit = 0; bit < (long)(redigest_flips ? size - DIGEST_SIZE : size) * 8; bit += stride) {
        int st;
        memcpy(flipped, blob, size);
        flipped[bit / 8] ^= (unsigned char)(1u << (bit % 8));
        if (redigest_flips) redigest(flipped, size);
        n_flips++;
        if (target && (bit / stride) % 2) {
            /* into an existing state: a refusal leaves its bytes as they were */
            st = count(deserialize(&s, flipped, size, &target));
            if (st > 1) {
                n_flips_refused++;
                if (count(serialize(&s, target, after, size)) > 1 || memcmp(after, target_bytes, size) != 0)
                    flip_changed(bit, "refused, but the FMU state it was to be written into changed");
                continue;
            }
            if (restored != target) free_state(&s, &restored);
            restored = target;
        } else {
            void *fresh = NULL;
            st = count(deserialize(&s, flipped, size, &fresh));
            if (st > 1) {
                n_flips_refused++;
                continue;
            }
            free_state(&s, &restored);
            restored = fresh;
        }
        if (count(set_state(&s, restored)) > 1)
            flip_changed(bit, "accepted but refused by setFMUstate");
        else if (continuation(&s, t0, record) != n_reference ||
                 memcmp(record, reference, n_reference * sizeof(double)) != 0)
            flip_changed(bit, "accepted and the continuation differs");
        else
            n_flips_same++;
        if (restored == target) {
            /* it was overwritten: the next target is the state now, its bytes the new reference */
            restored = NULL;
            if (count(s.fmi == 2 ? F2(GetFMUstate)(s.c, &target) : F3(GetFMUState)(s.c, &target)) > 1 ||
                count(serialize(&s, target, target_bytes, size)) > 1)
                free_state(&s, &target);
        }
    }
done:
    if (restored != target) free_state(&s, &restored);
    free_state(&s, &target);
    free_state(&s, &saved);
    free(blob);
    free(flipped);
    free(after);
    free(target_bytes);
    if (fmi == 2) F2(FreeInstance)(s.c);
    else F3(FreeInstance)(s.c);
}

int main(int argc, char **argv) {
    int fmi;
    unsigned long long seed;
    long first, sequences, calls, stride = 0;
    if ((argc == 10 || argc == 11) && strcmp(argv[8], "bitflip") == 0) stride = atol(argv[9]);
    if (argc == 11) redigest_flips = strcmp(argv[10], "redigest") == 0;
    if (!(argc == 8 || (argc == 10 && stride > 0) || (argc == 11 && stride > 0 && redigest_flips))) {
        fprintf(stderr, "usage: %s <binary> <2|3> <spec> <seed> <first sequence> <sequences> <calls per sequence> "
                        "[bitflip <stride> [redigest]]\n",
                argv[0]);
        return 2;
    }
    fmi = atoi(argv[2]);
    seed = strtoull(argv[4], NULL, 10);
    first = atol(argv[5]);
    sequences = atol(argv[6]);
    calls = atol(argv[7]);
    if ((fmi != 2 && fmi != 3) || !read_spec(argv[3])) {
        fprintf(stderr, "fmu_fuzz_host: bad FMI version or spec file %s\n", argv[3]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "fmu_fuzz_host: %s\n", dlerror());
        return 2;
    }
    for (long i = first; i < first + sequences; i++) {
        sequence_index = i;
        /* the stream of sequence i starts at a hash of (seed, i): a linear start would make
         * sequence i + 1 the stream of sequence i shifted by one draw */
        rng_state = seed * 0x100000001b3ULL ^ (unsigned long long)i * 0xd1b54a32d192ed03ULL;
        rng_state = next_u64();
        printf("seq %ld\n", i);
        fflush(stdout);
        if (stride > 0) run_bitflip_sequence(fmi, calls, stride);
        else run_sequence(fmi, calls);
    }
    printf("summary sequences=%ld calls=%ld ok=%ld warning=%ld discard=%ld error=%ld fatal=%ld nonfinite=%ld "
           "nondeterministic=%ld refused_valid=%ld flips=%ld flips_refused=%ld flips_accepted_same=%ld "
           "flips_changed=%ld\n",
           sequences, n_calls, n_status[0], n_status[1], n_status[2], n_status[3], n_status[4], n_nonfinite,
           n_nondeterministic, n_refused_valid, n_flips, n_flips_refused, n_flips_same, n_flips_changed);
    dlclose(lib);
    return 0;
}
