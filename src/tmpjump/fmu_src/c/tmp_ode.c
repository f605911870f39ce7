/*
 * tmp_ode.c -- DOP853 with error control, dense output on demand and event location.
 *
 * The coefficients are those of Hairer's dop853.f (the same decimal literals as
 * scipy.integrate's dop853_coefficients.py); the error norm is Hairer's (the 5th-order
 * estimate, corrected by the 3rd-order one). Step size control: h_new = h * 0.9 err^(-1/8),
 * with Gustafsson's predictive correction (the factor shrinks further where the error grows
 * from one accepted step to the next: the crease law stiffens towards its sec^2 poles there,
 * and the plain controller would learn it from a rejection at every step), limited to
 * [0.2, 10] and never growing right after a rejection; an error norm below the rounding-noise
 * floor counts as the floor (see noise_floor). err^(-1/8) is computed as
 * 1 / sqrt(sqrt(sqrt(err))) (three correctly rounded square roots instead of a pow call: the
 * same value to about 2 ulp, which the safety factor 0.9 makes irrelevant).
 */
#include "tmp_ode.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* Nodes c_s of the 16 stages: 0-11 the step, 12 f(t + h, x_new), 13-15 the dense output's. */
static const double NODE[16] = {
    0.0, 0.526001519587677318785587544488e-01, 0.789002279381515978178381316732e-01,
        0.118350341907227396726757197510,
    0.281649658092772603273242802490, 0.333333333333333333333333333333, 0.25,
        0.307692307692307692307692307692,
    0.651282051282051282051282051282, 0.6, 0.857142857142857142857142857142, 1.0,
    1.0, 0.1, 0.2, 0.777777777777777777777777777778,
};
/* Stage coefficients a_sj, only the nonzero ones: stage s uses COUPLING_COUNT[s] pairs
 * (COUPLING_STAGE[s][k], COUPLING[s][k]). Row 12 is the 8th-order weights b_j. */
#define MAX_COUPLINGS 9
static const int COUPLING_COUNT[16] = {0, 1, 2, 2, 3, 3, 4, 5, 6, 7, 8, 9, 8, 8, 8, 8};
static const unsigned char COUPLING_STAGE[16][MAX_COUPLINGS] = {
    {0},
    {0},
    {0, 1},
    {0, 2},
    {0, 2, 3},
    {0, 3, 4},
    {0, 3, 4, 5},
    {0, 3, 4, 5, 6},
    {0, 3, 4, 5, 6, 7},
    {0, 3, 4, 5, 6, 7, 8},
    {0, 3, 4, 5, 6, 7, 8, 9},
    {0, 3, 4, 5, 6, 7, 8, 9, 10},
    {0, 5, 6, 7, 8, 9, 10, 11},
    {0, 6, 7, 8, 9, 10, 11, 12},
    {0, 5, 6, 7, 10, 11, 12, 13},
    {0, 5, 6, 7, 8, 12, 13, 14},
};
static const double COUPLING[16][MAX_COUPLINGS] = {
    {0},
    {5.26001519587677318785587544488e-2},
    {1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2},
    {2.95875854768068491816892993775e-2, 8.87627564304205475450678981324e-2},
    {2.41365134159266685502369798665e-1, -8.84549479328286085344864962717e-1,
         9.24834003261792003115737966543e-1},
    {3.7037037037037037037037037037e-2, 1.70828608729473871279604482173e-1,
         1.25467687566822425016691814123e-1},
    {3.7109375e-2, 1.70252211019544039314978060272e-1, 6.02165389804559606850219397283e-2, -1.7578125e-2},
    {3.70920001185047927108779319836e-2, 1.70383925712239993810214054705e-1,
         1.07262030446373284651809199168e-1, -1.53194377486244017527936158236e-2,
         8.27378916381402288758473766002e-3},
    {6.24110958716075717114429577812e-1, -3.36089262944694129406857109825, -8.68219346841726006818189891453e-1,
         2.75920996994467083049415600797e1, 2.01540675504778934086186788979e1,
         -4.34898841810699588477366255144e1},
    {4.77662536438264365890433908527e-1, -2.48811461997166764192642586468, -5.90290826836842996371446475743e-1,
         2.12300514481811942347288949897e1, 1.52792336328824235832596922938e1,
         -3.32882109689848629194453265587e1, -2.03312017085086261358222928593e-2},
    {-9.3714243008598732571704021658e-1, 5.18637242884406370830023853209, 1.09143734899672957818500254654,
         -8.14978701074692612513997267357, -1.85200656599969598641566180701e1,
         2.27394870993505042818970056734e1, 2.49360555267965238987089396762, -3.0467644718982195003823669022},
    {2.27331014751653820792359768449, -1.05344954667372501984066689879e1, -2.00087205822486249909675718444,
         -1.79589318631187989172765950534e1, 2.79488845294199600508499808837e1,
         -2.85899827713502369474065508674, -8.87285693353062954433549289258, 1.23605671757943030647266201528e1,
         6.43392746015763530355970484046e-1},
    {5.42937341165687622380535766363e-2, 4.45031289275240888144113950566, 1.89151789931450038304281599044,
         -5.8012039600105847814672114227, 3.1116436695781989440891606237e-1,
         -1.52160949662516078556178806805e-1, 2.01365400804030348374776537501e-1,
         4.47106157277725905176885569043e-2},
    {5.61675022830479523392909219681e-2, 2.53500210216624811088794765333e-1,
         -2.46239037470802489917441475441e-1, -1.24191423263816360469010140626e-1,
         1.5329179827876569731206322685e-1, 8.20105229563468988491666602057e-3,
         7.56789766054569976138603589584e-3, -8.298e-3},
    {3.18346481635021405060768473261e-2, 2.83009096723667755288322961402e-2,
         5.35419883074385676223797384372e-2, -5.49237485713909884646569340306e-2,
         -1.08347328697249322858509316994e-4, 3.82571090835658412954920192323e-4,
         -3.40465008687404560802977114492e-4, 1.41312443674632500278074618366e-1},
    {-4.28896301583791923408573538692e-1, -4.69762141536116384314449447206, 7.68342119606259904184240953878,
         4.06898981839711007970213554331, 3.56727187455281109270669543021e-1,
         -1.39902416515901462129418009734e-3, 2.9475147891527723389556272149,
         -9.15095847217987001081870187138},
};
/* Error estimators: E5 (5th order) and E3 = b - bhat (3rd order), over stages 0-12. */
static const double ERR5[13] = {0.1312004499419488073250102996e-1, 0.0, 0.0, 0.0, 0.0,
    -0.1225156446376204440720569753e+1, -0.4957589496572501915214079952, 0.1664377182454986536961530415e+1,
    -0.3503288487499736816886487290, 0.3341791187130174790297318841, 0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1, 0.0};
static const double ERR3[13] = {
    5.42937341165687622380535766363e-2 - 0.244094488188976377952755905512, 0.0, 0.0,
    0.0, 0.0, 4.45031289275240888144113950566,
    1.89151789931450038304281599044, -5.8012039600105847814672114227,
        3.1116436695781989440891606237e-1 - 0.733846688281611857341361741547,
    -1.52160949662516078556178806805e-1, 2.01365400804030348374776537501e-1,
        4.47106157277725905176885569043e-2 - 0.220588235294117647058823529412e-1,
    0.0,
};
/* The stages where ERR5 or ERR3 is not zero (both: the same ones), and those where DENSE is not:
 * the sums skip the zero weights (adding 0 K changes nothing for a finite K). */
#define ERROR_STAGE_COUNT 8
static const unsigned char ERROR_STAGE[ERROR_STAGE_COUNT] = {0, 5, 6, 7, 8, 9, 10, 11};
#define DENSE_STAGE_COUNT 12
static const unsigned char DENSE_STAGE[DENSE_STAGE_COUNT] = {0, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
/* Dense output: the 4 highest coefficients of the 7th-order interpolant, over the 16 stages. */
static const double DENSE[4][16] = {
    {-0.84289382761090128651353491142e+1, 0.0, 0.0, 0.0, 0.0, 0.56671495351937776962531783590,
         -0.30689499459498916912797304727e+1, 0.23846676565120698287728149680e+1,
     0.21170345824450282767155149946e+1, -0.87139158377797299206789907490, 0.22404374302607882758541771650e+1,
         0.63157877876946881815570249290, -0.88990336451333310820698117400e-1,
         0.18148505520854727256656404962e+2, -0.91946323924783554000451984436e+1,
         -0.44360363875948939664310572000e+1},
    {0.10427508642579134603413151009e+2, 0.0, 0.0, 0.0, 0.0, 0.24228349177525818288430175319e+3,
         0.16520045171727028198505394887e+3, -0.37454675472269020279518312152e+3,
     -0.22113666853125306036270938578e+2, 0.77334326684722638389603898808e+1,
         -0.30674084731089398182061213626e+2, -0.93321305264302278729567221706e+1,
         0.15697238121770843886131091075e+2, -0.31139403219565177677282850411e+2,
         -0.93529243588444783865713862664e+1, 0.35816841486394083752465898540e+2},
    {0.19985053242002433820987653617e+2, 0.0, 0.0, 0.0, 0.0, -0.38703730874935176555105901742e+3,
         -0.18917813819516756882830838328e+3, 0.52780815920542364900561016686e+3,
     -0.11573902539959630126141871134e+2, 0.68812326946963000169666922661e+1,
         -0.10006050966910838403183860980e+1, 0.77771377980534432092869265740,
         -0.27782057523535084065932004339e+1, -0.60196695231264120758267380846e+2,
         0.84320405506677161018159903784e+2, 0.11992291136182789328035130030e+2},
    {-0.25693933462703749003312586129e+2, 0.0, 0.0, 0.0, 0.0, -0.15418974869023643374053993627e+3,
         -0.23152937917604549567536039109e+3, 0.35763911791061412378285349910e+3,
     0.93405324183624310003907691704e+2, -0.37458323136451633156875139351e+2,
         0.10409964950896230045147246184e+3, 0.29840293426660503123344363579e+2,
         -0.43533456590011143754432175058e+2, 0.96324553959188282948394950600e+2,
         -0.39177261675615439165231486172e+2, -0.14972683625798562581422125276e+3},
};

#define SAFETY 0.9
/* An error norm below the noise floor is rounding noise more than an estimate of the error: a step
 * that small against the tolerances (the first steps after a start or an event, from the initial
 * guess) computes its error estimate as a difference of stage values that agree to nearly all
 * their digits, so its leading digits change with the last bits of the vector field, and those
 * differ from one C library to another (glibc, the Windows UCRT). The controller takes the floor
 * instead, so the step sizes that follow, and the results, agree across platforms to far below the
 * tolerance: the noisy error had made the step sizes differ by a few percent and the release
 * jump's clearance by 4e-12 (tests/test_native_cross_run.py). The noise, in units of the error
 * norm, grows as 1/rtol (measured at rtol 1e-10: 1e-10), so the floor is NOISE_FLOOR_SCALE / rtol,
 * kept within [1e-8, 1e-3]; a step's growth is then at most 0.9 floor^(-1/8) (5.6 at rtol 1e-10). */
#define NOISE_FLOOR_SCALE 1e-16

static double noise_floor(const tmp_ode_options *o) {
    const double floor = NOISE_FLOOR_SCALE / o->rtol;
    return floor < 1e-8 ? 1e-8 : (floor > 1e-3 ? 1e-3 : floor);
}
#define FAC_MIN 0.2
#define FAC_MAX 10.0
#define DEFAULT_MAX_STEPS 100000L
/* Index of the stage f(t + h, x_new). */
#define LAST_STAGE 12
/* Cuts of one step at most (each estimate of where a kink lies improves as the attempt shrinks). */
#define MAX_CUTS 4

tmp_ode_options tmp_ode_default_options(void) {
    tmp_ode_options o;
    o.rtol = 1e-10;
    o.atol = 1e-12;
    o.h_max = 0.0;
    o.max_steps = DEFAULT_MAX_STEPS;
    return o;
}

void tmp_ode_start(tmp_ode *s, int n, double t, const double *x) {
    memset(s, 0, sizeof *s);
    s->n = n;
    tmp_ode_restart(s, t, x);
}

void tmp_ode_restart(tmp_ode *s, double t, const double *x) {
    s->t = t;
    for (int i = 0; i < s->n; i++) s->x[i] = x[i];
    s->have_f = 0;
    s->have_step = 0;
    s->have_dense = 0;
    s->rejected_last = 0;
    s->err_accepted = 0.0;
    s->h_accepted = 0.0;
}

static int all_finite(int n, const double *v) {
    for (int i = 0; i < n; i++) {
        if (!isfinite(v[i])) return 0;
    }
    return 1;
}

/* One evaluation of the vector field. Its values are not checked here: a non-finite value in
 * any stage reaches the attempt's end state or its error norm (every stage feeds a later one,
 * the end state or the error estimate, and the vector field propagates NaN), which
 * tmp_ode_step checks once per attempt; the stages of the first evaluation and of the dense
 * output, which feed neither, are checked where they are computed. */
static int eval(tmp_ode *s, tmp_ode_rhs f, void *ctx, double t, const double *x, double *dx) {
    s->n_rhs++;
    return f(ctx, t, x, dx) != 0;
}

/* RMS norm of v scaled by atol + rtol |x|. */
static double scaled_norm(int n, const double *v, const double *x, const tmp_ode_options *o) {
    double sum = 0.0;
    for (int i = 0; i < n; i++) {
        const double r = v[i] / (o->atol + o->rtol * fabs(x[i]));
        sum += r * r;
    }
    return sqrt(sum / n);
}

/* Hairer's initial step heuristic for an error estimator of order 7 (scipy's select_initial_step). */
static double initial_step(tmp_ode *s, tmp_ode_rhs f, void *ctx, const tmp_ode_options *o, double interval) {
    double x1[TMP_ODE_MAX_DIM], f1[TMP_ODE_MAX_DIM], df[TMP_ODE_MAX_DIM];
    const int n = s->n;
    const double d0 = scaled_norm(n, s->x, s->x, o);
    const double d1 = scaled_norm(n, s->f0, s->x, o);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    double d2, h1;
    if (interval > 0.0 && h0 > interval) h0 = interval;
    for (int i = 0; i < n; i++) x1[i] = s->x[i] + h0 * s->f0[i];
    if (eval(s, f, ctx, s->t + h0, x1, f1) != 0 || !all_finite(n, f1)) return h0 * 1e-3;
    for (int i = 0; i < n; i++) df[i] = f1[i] - s->f0[i];
    d2 = scaled_norm(n, df, s->x, o) / h0;
    h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), 1.0 / 8.0);
    h1 = fmin(100.0 * h0, h1);
    return (interval > 0.0 && h1 > interval) ? interval : h1;
}

/* x + h sum_j a_sj K_j for stage s (the nonzero couplings only). All TMP_ODE_MAX_DIM components
 * are computed (the unused ones are zero): a loop of constant length, which the compiler unrolls;
 * inlined where the stage is a constant, so are the couplings. */
#if defined(__GNUC__)
#define TMP_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define TMP_ALWAYS_INLINE inline
#endif
static TMP_ALWAYS_INLINE void stage_state(const tmp_ode *s, int stage, double h, const double *x, double *y) {
    const int count = COUPLING_COUNT[stage];
    /* The last coupling is the stage evaluated just before (the stages are listed in order):
     * it is added last, once, so that the next evaluation waits on one multiply-add after it
     * (the older stages' part is summed while that evaluation still runs). */
    const double a_last = h * COUPLING[stage][count - 1];
    const double *K_last = s->K[COUPLING_STAGE[stage][count - 1]];
    double sum[TMP_ODE_MAX_DIM] = {0.0};
    for (int k = 0; k + 1 < count; k++) {
        const double a = COUPLING[stage][k];
        const double *Kj = s->K[COUPLING_STAGE[stage][k]];
        for (int i = 0; i < TMP_ODE_MAX_DIM; i++) sum[i] += a * Kj[i];
    }
    for (int i = 0; i < TMP_ODE_MAX_DIM; i++) y[i] = (x[i] + h * sum[i]) + a_last * K_last[i];
}

/* Hairer's error norm of a step of size h from x to x_new (DOP853's err, before comparing with 1). */
static double error_norm(const tmp_ode *s, const tmp_ode_options *o, double h, const double *x_new) {
    double e5 = 0.0, e3 = 0.0;
    for (int i = 0; i < s->n; i++) {
        const double ax = fabs(s->x[i]), an = fabs(x_new[i]);
        /* max of two non-negative numbers inline (fmax is a library call; a NaN here makes the
         * norm NaN either way, which the caller rejects) */
        const double scale = o->atol + o->rtol * (an > ax ? an : ax);
        double a = 0.0, b = 0.0;
        /* the stages whose weights are not zero (adding 0 K changes nothing for a finite K; a
         * non-finite K of another stage reaches x_new, checked by the caller) */
        for (int k = 0; k < ERROR_STAGE_COUNT; k++) {
            const int j = ERROR_STAGE[k];
            a += ERR5[j] * s->K[j][i];
            b += ERR3[j] * s->K[j][i];
        }
        a /= scale;
        b /= scale;
        e5 += a * a;
        e3 += b * b;
    }
    if (e5 == 0.0 && e3 == 0.0) return 0.0;
    return fabs(h) * e5 / sqrt((e5 + 0.01 * e3) * s->n);
}

/* err^(1/8) without pow (see the file comment). */
static double eighth_root(double err) {
    return sqrt(sqrt(sqrt(err)));
}

/* 0.9 err^(-1/8). */
static double step_factor(double err) {
    return SAFETY / eighth_root(err);
}

int tmp_ode_step(tmp_ode *s, tmp_ode_rhs f, tmp_ode_cut cut, void *ctx, const tmp_ode_options *o, double t_limit) {
    const int n = s->n;
    double y[TMP_ODE_MAX_DIM], x_new[TMP_ODE_MAX_DIM];
    const long max_attempts = o->max_steps > 0 ? o->max_steps : DEFAULT_MAX_STEPS;
    int cuts = 0, was_cut = 0;
    double h_uncut = 0.0;

    s->have_step = 0;
    s->have_dense = 0;
    if (!s->have_f) {
        if (eval(s, f, ctx, s->t, s->x, s->f0) != 0 || !all_finite(n, s->f0)) return 2;
        s->have_f = 1;
    }
    if (!(s->h > 0.0)) s->h = initial_step(s, f, ctx, o, t_limit - s->t);

    for (long attempt = 0; attempt < max_attempts; attempt++) {
        const double h_guess = (o->h_max > 0.0 && s->h > o->h_max) ? o->h_max : s->h;
        double h = h_guess, err, fac;
        int clipped = 0, failed = 0;
        if (s->t + h >= t_limit) {
            h = t_limit - s->t;
            clipped = 1;
        }
        if (!(h > 16.0 * DBL_EPSILON * fmax(fabs(s->t), 1e-300))) {
            if (clipped && h > 0.0) {
                /* The remaining interval is below the resolution of t: step onto t_limit. */
                s->t = t_limit;
                return 0;
            }
            return 1;
        }

        for (int i = 0; i < n; i++) s->K[0][i] = s->f0[i];
        /* The stages one by one with constant indices, so that each stage's sum is unrolled over
         * its couplings with the coefficients as constants (3 % of a release jump). */
#define STAGE(st)                                                                                  \
    if (!failed) {                                                                                 \
        stage_state(s, st, h, s->x, y);                                                            \
        failed = eval(s, f, ctx, s->t + NODE[st] * h, y, s->K[st]);                                \
    }
        STAGE(1) STAGE(2) STAGE(3) STAGE(4) STAGE(5) STAGE(6) STAGE(7) STAGE(8) STAGE(9) STAGE(10) STAGE(11)
#undef STAGE
        if (!failed) {
            stage_state(s, LAST_STAGE, h, s->x, x_new);
            failed = eval(s, f, ctx, s->t + h, x_new, s->K[LAST_STAGE]);
        }
        /* the one finiteness check of the attempt (see eval): its end state and f there; the
         * other stages reach the error norm, checked below */
        if (!failed) failed = !all_finite(n, x_new) || !all_finite(n, s->K[LAST_STAGE]);
        if (failed) {
            /* A trial state the vector field refuses: retry with a much smaller step. */
            s->h = 0.25 * h;
            s->rejected_last = 1;
            s->n_rejected++;
            continue;
        }
        if (cut && cuts < MAX_CUTS) {
            const double theta = cut(ctx, s, h, x_new);
            if (theta > 0.0 && theta < 1.0) {
                if (!was_cut) h_uncut = h;
                cuts++;
                s->h = theta * h;
                s->n_rejected++;
                was_cut = 1;
                continue;
            }
        }
        err = error_norm(s, o, h, x_new);
        if (!isfinite(err)) {
            s->h = 0.25 * h;
            s->rejected_last = 1;
            s->n_rejected++;
            continue;
        }
        if (err < 1.0) {
            /* the controller's view of the error: at least the noise floor (see noise_floor) */
            const double floor = noise_floor(o);
            const double err_c = err > floor ? err : floor;
            const double root = eighth_root(err_c);
            fac = SAFETY / root;
            if (s->err_accepted > 0.0 && !clipped && !was_cut) {
                /* Gustafsson's predictive controller: where the error grows from step to step (the
                 * creases stiffen towards their sec^2 poles), shrink before a rejection forces it:
                 * fac (h / h_acc) (err_acc / err)^(1/8), written so that only fac waits on this
                 * step's error (the next step's first stage waits on the result). */
                const double predicted = fac * ((h / s->h_accepted) * eighth_root(s->err_accepted) / root);
                if (predicted < fac) fac = predicted;
            }
            if (fac > FAC_MAX) fac = FAC_MAX;
            if (fac < FAC_MIN) fac = FAC_MIN;
            if (s->rejected_last) fac = fmin(1.0, fac);
            s->err_accepted = err_c;
            s->h_accepted = h;
            s->t_old = s->t;
            s->h_last = h;
            for (int i = 0; i < n; i++) {
                s->x_old[i] = s->x[i];
                s->x[i] = x_new[i];
                s->f0[i] = s->K[LAST_STAGE][i];
            }
            s->have_step = 1;
            s->t = clipped ? t_limit : s->t + h;
            s->rejected_last = 0;
            s->n_steps++;
            /* A step cut short to land on t_limit says little about the step size: keep the guess. */
            s->h = clipped ? fmax(h * fac, h_guess) : h * fac;
            /* A step cut short to end at a kink says little about the step size either: go on
             * with the size the controller had chosen before the cut. */
            if (was_cut) s->h = h_uncut;
            return 0;
        }
        was_cut = 0;
        s->h = h * fmax(FAC_MIN, step_factor(err));
        s->rejected_last = 1;
        s->n_rejected++;
    }
    return 3;
}

int tmp_ode_dense_prepare(tmp_ode *s, tmp_ode_rhs f, void *ctx) {
    const int n = s->n;
    const double h = s->h_last;
    double y[TMP_ODE_MAX_DIM];
    if (!s->have_step) return 2;
    if (s->have_dense) return 0;
    for (int st = LAST_STAGE + 1; st < TMP_ODE_STAGES; st++) {
        stage_state(s, st, h, s->x_old, y);
        if (eval(s, f, ctx, s->t_old + NODE[st] * h, y, s->K[st]) != 0 || !all_finite(n, s->K[st])) return 2;
    }
    for (int i = 0; i < n; i++) {
        const double delta = s->x[i] - s->x_old[i];
        const double f_old = s->K[0][i], f_new = s->K[LAST_STAGE][i];
        s->dense[0][i] = delta;
        s->dense[1][i] = h * f_old - delta;
        s->dense[2][i] = 2.0 * delta - h * (f_new + f_old);
        for (int r = 0; r < 4; r++) {
            double sum = 0.0;
            for (int k = 0; k < DENSE_STAGE_COUNT; k++) {
                const int j = DENSE_STAGE[k];
                sum += DENSE[r][j] * s->K[j][i];
            }
            s->dense[3 + r][i] = h * sum;
        }
    }
    s->have_dense = 1;
    return 0;
}

void tmp_ode_dense(const tmp_ode *s, double t, double *x) {
    /* Hairer's nested form: the terms alternate the factors theta and 1 - theta. */
    const double theta = (t - s->t_old) / s->h_last;
    const double theta1 = 1.0 - theta;
    for (int i = 0; i < s->n; i++) {
        double y = 0.0;
        for (int k = TMP_ODE_DENSE_TERMS - 1; k >= 0; k--) {
            y = (y + s->dense[k][i]) * ((k % 2 == 0) ? theta : theta1);
        }
        x[i] = s->x_old[i] + y;
    }
}

/* The root of event function i inside [a, b] (z_i(a) > 0 >= z_i(b)) by the Illinois variant of
 * regula falsi on the dense output; returns the right end of the final bracket. */
static double refine_root(const tmp_ode *s, tmp_ode_events g, void *ctx, int i, double a, double fa, double b,
                          double fb) {
    double x[TMP_ODE_MAX_DIM], z[TMP_ODE_MAX_EVENTS];
    int side = 0;
    for (int iter = 0; iter < 200; iter++) {
        double m, fm;
        if (b - a <= 4.0 * DBL_EPSILON * fmax(fmax(fabs(a), fabs(b)), 1e-300)) break;
        m = b - fb * (b - a) / (fb - fa);
        if (!(m > a && m < b)) m = 0.5 * (a + b);
        /* Every eighth iterate is a bisection: it bounds the work where the secant is slow. */
        if (iter > 0 && iter % 8 == 0) m = 0.5 * (a + b);
        tmp_ode_dense(s, m, x);
        g(ctx, m, x, z);
        fm = z[i];
        if (fm <= 0.0) {
            b = m;
            fb = fm;
            if (side == -1) fa *= 0.5;
            side = -1;
        } else {
            a = m;
            fa = fm;
            if (side == +1) fb *= 0.5;
            side = +1;
        }
    }
    return b;
}

int tmp_ode_locate_event(const tmp_ode *s, tmp_ode_events g, void *ctx, int nz, double t_from,
                         const double *z_from, const double *z1, double *t_event, double *x_event) {
    int first = -1;
    double t_first = s->t;
    if (!s->have_dense || nz > TMP_ODE_MAX_EVENTS) return -1;
    for (int i = 0; i < nz; i++) {
        if (z_from[i] > 0.0 && z1[i] <= 0.0) {
            const double tr = refine_root(s, g, ctx, i, t_from, z_from[i], s->t, z1[i]);
            if (first < 0 || tr < t_first) {
                first = i;
                t_first = tr;
            }
        }
    }
    if (first >= 0) {
        *t_event = t_first;
        if (t_first >= s->t) {
            for (int k = 0; k < s->n; k++) x_event[k] = s->x[k];
        } else {
            tmp_ode_dense(s, t_first, x_event);
        }
    }
    return first;
}
