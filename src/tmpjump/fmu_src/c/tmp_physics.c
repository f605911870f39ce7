/*
 * tmp_physics.c -- the TMP bellow and the two-mass jumper (MODEL.md); see tmp_physics.h.
 *
 * The formulas follow the Python reference operation by operation (the same grouping, the
 * same library functions), so that the C and Python results agree to a few ulps; where the
 * order of operations looks odd, it is the reference's order.
 */
#include "tmp_physics.h"

#include <math.h>
#include <stdio.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define DEG (M_PI / 180.0)

/* Inlined into the force's hot path: the main- and the sub-crease moment then interleave (their
 * tan and the fold angles' asin and atan are independent), and no call separates them. */
#if defined(__GNUC__)
#define TMP_HOT_INLINE inline __attribute__((always_inline))
#else
#define TMP_HOT_INLINE inline
#endif

/* ---- messages ------------------------------------------------------------------------------ */

/* Write "invalid <name> = <shown>: allowed <allowed>" (the wording of InvalidParameterError). */
static int reject(char *message, size_t size, const char *name, const char *shown, const char *allowed) {
    if (message && size > 0) {
        snprintf(message, size, "invalid %s = %s: allowed %s", name, shown, allowed);
    }
    return TMP_ERR_PARAMETER;
}

static void show_angle(char *buf, size_t n, double v) { snprintf(buf, n, "%.6g rad (%.6g deg)", v, v / DEG); }
static void show_length(char *buf, size_t n, double v) { snprintf(buf, n, "%.6g m (%.6g mm)", v, v * 1e3); }
static void show_mass(char *buf, size_t n, double v) { snprintf(buf, n, "%.6g kg (%.6g g)", v, v * 1e3); }
static void show_plain(char *buf, size_t n, double v, const char *unit) {
    snprintf(buf, n, "%.6g%s%s", v, unit[0] ? " " : "", unit);
}

/* ---- crease law (crease.py) ---------------------------------------------------------------- */

/* Tangents of the sec^2 arguments of the low and high branches (0 outside each branch). */
static TMP_HOT_INLINE void crease_branches(const tmp_crease *c, double th, int *low, int *high, double *t_low, double *t_high) {
    *low = th < c->theta_1;
    *high = th > c->theta_2;
    *t_low = *low ? tan(c->a_low * (th - c->theta_1)) : 0.0;
    *t_high = *high ? tan(c->a_high * (th - c->theta_2)) : 0.0;
}

static TMP_HOT_INLINE double crease_stiffness(const tmp_crease *c, double th) {
    int low, high;
    double tl, th_;
    crease_branches(c, th, &low, &high, &tl, &th_);
    return c->k0 * (1.0 + tl * tl + th_ * th_); /* sec^2 = 1 + tan^2 */
}

double tmp_crease_stiffness(const tmp_crease *c, double th) { return crease_stiffness(c, th); }

/* dk/dtheta: d(sec^2 z)/dz = 2 sec^2 z tan z. */
static double crease_stiffness_slope(const tmp_crease *c, double th) {
    int low, high;
    double tl, th_;
    crease_branches(c, th, &low, &high, &tl, &th_);
    return c->k0 * (2.0 * (1.0 + tl * tl) * tl * c->a_low + 2.0 * (1.0 + th_ * th_) * th_ * c->a_high);
}

/* K(theta), continuous antiderivative of k (K = k0 theta on the linear range). */
static TMP_HOT_INLINE double crease_stiffness_integral(const tmp_crease *c, double th) {
    int low, high;
    double tl, th_;
    crease_branches(c, th, &low, &high, &tl, &th_);
    if (low) return c->k0 * (c->theta_1 + tl / c->a_low);
    if (high) return c->k0 * (c->theta_2 + th_ / c->a_high);
    return c->k0 * th;
}

/* G(theta), continuous antiderivative of the moment: E(theta) = G(theta) - G(theta0). */
static double crease_energy_antiderivative(const tmp_crease *c, double th) {
    int low, high;
    double tl, th_;
    const double k0 = c->k0, t1 = c->theta_1, t2 = c->theta_2, a1 = c->a_low, a2 = c->a_high;
    crease_branches(c, th, &low, &high, &tl, &th_);
    if (c->law == TMP_CREASE_SECANT) {
        /* int sec^2(a (s - t)) (s - theta0) ds = (s - theta0) tan/a + ln cos / a^2 (by parts),
         * each branch shifted to meet the linear branch at its bound. */
        const double d = th - c->theta0;
        if (low) {
            const double lc = log(cos(a1 * (th - t1)));
            return k0 * (d * tl / a1 + lc / (a1 * a1) + 0.5 * ((t1 - c->theta0) * (t1 - c->theta0)));
        }
        if (high) {
            const double lc = log(cos(a2 * (th - t2)));
            return k0 * (d * th_ / a2 + lc / (a2 * a2) + 0.5 * ((t2 - c->theta0) * (t2 - c->theta0)));
        }
        return 0.5 * k0 * (d * d);
    }
    /* tangent: M = K(theta) - K(theta0); the integral of K on each branch, minus K(theta0) theta. */
    {
        double g;
        if (low) {
            const double lc = log(cos(a1 * (th - t1)));
            g = k0 * (t1 * th - 0.5 * (t1 * t1) - lc / (a1 * a1));
        } else if (high) {
            const double lc = log(cos(a2 * (th - t2)));
            g = k0 * (t2 * th - 0.5 * (t2 * t2) - lc / (a2 * a2));
        } else {
            g = 0.5 * k0 * (th * th);
        }
        return g - c->K_theta0 * th;
    }
}

static TMP_HOT_INLINE double crease_moment(const tmp_crease *c, double th) {
    if (c->law == TMP_CREASE_SECANT) return crease_stiffness(c, th) * (th - c->theta0);
    return crease_stiffness_integral(c, th) - c->K_theta0;
}

double tmp_crease_moment(const tmp_crease *c, double th) { return crease_moment(c, th); }

double tmp_crease_moment_slope(const tmp_crease *c, double th) {
    if (c->law == TMP_CREASE_SECANT) {
        return crease_stiffness_slope(c, th) * (th - c->theta0) + tmp_crease_stiffness(c, th);
    }
    return tmp_crease_stiffness(c, th);
}

double tmp_crease_energy(const tmp_crease *c, double th) {
    return crease_energy_antiderivative(c, th) - c->G_theta0;
}

static void crease_init(tmp_crease *c, double k0, double theta0, double theta_1, double theta_2, int law) {
    c->k0 = k0;
    c->theta0 = theta0;
    c->theta_1 = theta_1;
    c->theta_2 = theta_2;
    c->a_low = M_PI / (3.5 * theta_1);
    c->a_high = M_PI / (2.0 * M_PI - 3.5 * theta_2);
    c->law = law;
    c->K_theta0 = 0.0;
    c->G_theta0 = 0.0;
    c->K_theta0 = crease_stiffness_integral(c, theta0);
    c->G_theta0 = crease_energy_antiderivative(c, theta0);
}

/* ---- kinematics (kinematics.py) ------------------------------------------------------------ */

/* The fold angles at one compression by algebra from sin(theta_M) of eq. 2 (kinematics.py
 * fold_angles, the same operations): cos(theta_M) = sqrt((1 - s)(1 + s)) (no cancellation as
 * s -> 1), theta_M = asin(s), and theta_S from tan(theta_S) = cos(alpha) tan(theta_M) with one
 * atan. No sin, cos or atan2 of an angle the kinematics give in closed form. */
typedef struct fold_angles {
    double s, c;            /* sin and cos of theta_M */
    double theta_M, theta_S;
} fold_angles;

/* theta_S at sin(theta_M) = s, cos(theta_M) = c: atan(cos(alpha) s / c). */
static double sub_fold_angle(const tmp_bellow *b, double s, double c) {
    return atan(b->cos_alpha * s / c);
}

/* sin(theta_M) at compression u (eq. 2). */
static double sine_of(const tmp_bellow *b, double u) { return b->sin_theta_M0 - u * b->inv_Nd; }

/* The fold angles at sin(theta_M) = s, unchecked (0 < s < 1; a NaN gives NaN angles). */
static TMP_HOT_INLINE void fold_angles_of(const tmp_bellow *b, double s, fold_angles *f) {
    f->s = s;
    f->c = sqrt((1.0 - s) * (1.0 + s));
    f->theta_M = asin(s);
    f->theta_S = sub_fold_angle(b, s, f->c);
}

static int fold_angles_at(const tmp_bellow *b, double u, fold_angles *f) {
    double s;
    if (!isfinite(u)) return TMP_ERR_NOT_FINITE;
    s = sine_of(b, u);
    if (!(s > 0.0 && s < 1.0)) return TMP_ERR_RANGE;
    fold_angles_of(b, s, f);
    return TMP_OK;
}

/* d theta_S / d theta_M = cos(alpha) / (1 - (sin(alpha) sin(theta_M))^2), at sin(theta_M) = s. */
static double dtheta_S_of(const tmp_bellow *b, double s) {
    const double q = b->sin_alpha * s;
    return b->cos_alpha / (1.0 - q * q);
}

/* Second derivative of theta_S with respect to theta_M (sin 2 theta_M = 2 s c). */
static double d2theta_S_of(const tmp_bellow *b, double s, double c) {
    const double s2a = b->sin_alpha * b->sin_alpha;
    const double denom = 1.0 - s2a * (s * s);
    return b->cos_alpha * s2a * (2.0 * s * c) / (denom * denom);
}

int tmp_bellow_theta_M(const tmp_bellow *b, double u, double *theta_M) {
    double s;
    if (!isfinite(u)) return TMP_ERR_NOT_FINITE;
    s = sine_of(b, u);
    if (!(s > 0.0 && s < 1.0)) return TMP_ERR_RANGE;
    *theta_M = asin(s);
    return TMP_OK;
}

double tmp_bellow_admissible(const tmp_bellow *b, double u) {
    /* non-finite in, non-finite out: an infinite u is no trial state to mend (the integrator's
     * once-per-attempt finiteness check relies on it, tmp_ode.h) */
    if (!isfinite(u)) return NAN;
    if (u < b->u_lower_admissible) return b->u_lower_admissible;
    if (u > b->u_upper_admissible) return b->u_upper_admissible;
    return u;
}

/* ---- force and energy (force.py) ----------------------------------------------------------- */

int tmp_bellow_evaluate(const tmp_bellow *b, double u, tmp_bellow_point *out) {
    const tmp_design *d = &b->design;
    const double A_S = TMP_SUB_FOLD_COEFFICIENT;
    fold_angles f;
    double slope, mM, mS, lever;
    int st = fold_angles_at(b, u, &f);
    if (st != TMP_OK) return st;
    slope = dtheta_S_of(b, f.s);
    mM = tmp_crease_moment(&b->main_crease, f.theta_M);
    mS = tmp_crease_moment(&b->sub_crease, f.theta_S);
    lever = -1.0 / (d->d * f.c);

    out->theta_M = f.theta_M;
    out->theta_S = f.theta_S;
    out->F_main = lever * d->main_fold_coefficient * (double)(d->N - 1) / (double)d->N * mM;
    out->F_sub = lever * A_S * slope * mS;
    out->F = out->F_main + out->F_sub;

    /* dF/du = (lever' q + lever q') dtheta_M/du with q = a M_M + b theta_S' M_S. */
    {
        const double a = d->main_fold_coefficient * (double)(d->N - 1) / (double)d->N;
        const double q = a * mM + A_S * slope * mS;
        const double dq = a * tmp_crease_moment_slope(&b->main_crease, f.theta_M)
                          + A_S * d2theta_S_of(b, f.s, f.c) * mS
                          + A_S * (slope * slope) * tmp_crease_moment_slope(&b->sub_crease, f.theta_S);
        const double dlever = -f.s / (d->d * (f.c * f.c));
        const double dthM_du = -1.0 / ((double)d->N * d->d * f.c);
        out->k_t = (dlever * q + lever * dq) * dthM_du;
    }
    /* U = A_M (N-1) E_M(theta_M) + A_S N E_S(theta_S). */
    out->energy = d->main_fold_coefficient * (double)(d->N - 1) * tmp_crease_energy(&b->main_crease, f.theta_M)
                  + A_S * (double)d->N * tmp_crease_energy(&b->sub_crease, f.theta_S);
    return TMP_OK;
}

/* F from the fold angles (force.py force). */
static TMP_HOT_INLINE double force_of(const tmp_bellow *b, const fold_angles *f) {
    const tmp_design *d = &b->design;
    const double lever = -1.0 / (d->d * f->c);
    const double main = lever * d->main_fold_coefficient * (double)(d->N - 1) / (double)d->N
                        * crease_moment(&b->main_crease, f->theta_M);
    const double sub = lever * TMP_SUB_FOLD_COEFFICIENT * dtheta_S_of(b, f->s)
                       * crease_moment(&b->sub_crease, f->theta_S);
    return main + sub;
}

int tmp_bellow_force(const tmp_bellow *b, double u, double *F) {
    fold_angles f;
    int st = fold_angles_at(b, u, &f);
    if (st != TMP_OK) return st;
    *F = force_of(b, &f);
    return TMP_OK;
}

int tmp_bellow_force_stiffness(const tmp_bellow *b, double u, double *F, double *k_t) {
    tmp_bellow_point p;
    int st = tmp_bellow_evaluate(b, u, &p);
    if (st != TMP_OK) return st;
    *F = p.F;
    *k_t = p.k_t;
    return TMP_OK;
}

int tmp_bellow_energy(const tmp_bellow *b, double u, double *U) {
    const tmp_design *d = &b->design;
    fold_angles f;
    int st = fold_angles_at(b, u, &f);
    if (st != TMP_OK) return st;
    *U = d->main_fold_coefficient * (double)(d->N - 1) * tmp_crease_energy(&b->main_crease, f.theta_M)
         + TMP_SUB_FOLD_COEFFICIENT * (double)d->N * tmp_crease_energy(&b->sub_crease, f.theta_S);
    return TMP_OK;
}

/* ---- validation (design.py) ---------------------------------------------------------------- */

int tmp_bellow_init(tmp_bellow *b, const tmp_design *d, char *msg, size_t n) {
    const double half_pi = 0.5 * M_PI;
    char shown[96], allowed[160];
    if (d->N < 1) {
        snprintf(shown, sizeof shown, "%d", d->N);
        return reject(msg, n, "N", shown, "an integer number of unit cells N >= 1");
    }
    if (!(isfinite(d->alpha) && d->alpha > 0.0 && d->alpha < half_pi)) {
        show_angle(shown, sizeof shown, d->alpha);
        return reject(msg, n, "alpha", shown, "0 deg < alpha < 90 deg");
    }
    {
        const char *names[4] = {"c", "d", "l", "m"};
        const double values[4] = {d->c, d->d, d->l, d->m};
        for (int i = 0; i < 4; i++) {
            if (!(isfinite(values[i]) && values[i] > 0.0)) {
                show_length(shown, sizeof shown, values[i]);
                snprintf(allowed, sizeof allowed, "%s > 0", names[i]);
                return reject(msg, n, names[i], shown, allowed);
            }
        }
    }
    if (!(isfinite(d->kM_hat) && d->kM_hat > 0.0)) {
        show_plain(shown, sizeof shown, d->kM_hat, "N/rad");
        return reject(msg, n, "kM_hat", shown, "kM_hat > 0");
    }
    if (!(isfinite(d->kS_hat) && d->kS_hat > 0.0)) {
        show_plain(shown, sizeof shown, d->kS_hat, "N/rad");
        return reject(msg, n, "kS_hat", shown, "kS_hat > 0");
    }
    if (!(isfinite(d->theta_M0) && d->theta_M0 > 0.0 && d->theta_M0 < half_pi)) {
        show_angle(shown, sizeof shown, d->theta_M0);
        return reject(msg, n, "theta_M0", shown, "0 deg < theta_M0 < 90 deg");
    }
    if (!(isfinite(d->theta_1) && d->theta_1 > 0.0 && d->theta_1 < half_pi)) {
        show_angle(shown, sizeof shown, d->theta_1);
        return reject(msg, n, "theta_1", shown, "0 deg < theta_1 < theta_2 < 90 deg");
    }
    if (!(isfinite(d->theta_2) && d->theta_2 > d->theta_1 && d->theta_2 < half_pi)) {
        show_angle(shown, sizeof shown, d->theta_2);
        snprintf(allowed, sizeof allowed, "theta_1 (%.6g deg) < theta_2 < 90 deg", d->theta_1 / DEG);
        return reject(msg, n, "theta_2", shown, allowed);
    }
    if (!(isfinite(d->main_fold_coefficient) && d->main_fold_coefficient > 0.0)) {
        show_plain(shown, sizeof shown, d->main_fold_coefficient, "");
        return reject(msg, n, "main_fold_coefficient", shown, "main_fold_coefficient > 0");
    }
    if (d->crease_law != TMP_CREASE_SECANT && d->crease_law != TMP_CREASE_TANGENT) {
        snprintf(shown, sizeof shown, "%d", d->crease_law);
        return reject(msg, n, "crease_law", shown, "0 (secant) or 1 (tangent)");
    }

    b->design = *d;
    b->sin_theta_M0 = sin(d->theta_M0);
    b->cos_alpha = cos(d->alpha);
    b->sin_alpha = sin(d->alpha);
    b->Nd = (double)d->N * d->d;
    b->inv_Nd = 1.0 / b->Nd;
    b->H0 = (double)d->N * d->d * sin(d->theta_M0);
    b->u_lower = -(double)d->N * d->d * (1.0 - sin(d->theta_M0));
    b->u_upper = b->H0;
    {
        const double span = b->u_upper - b->u_lower;
        b->u_lower_admissible = b->u_lower + TMP_DOMAIN_MARGIN * span;
        b->u_upper_admissible = b->u_upper - TMP_DOMAIN_MARGIN * span;
    }
    /* kM0 = kM_hat (l + m + c); kS0 = kS_hat d / sin(alpha); sub-folds rest at theta_S(theta_M0). */
    crease_init(&b->main_crease, d->kM_hat * (d->l + d->m + d->c), d->theta_M0, d->theta_1, d->theta_2,
                d->crease_law);
    {
        const double s0 = b->sin_theta_M0, c0 = sqrt((1.0 - s0) * (1.0 + s0));
        crease_init(&b->sub_crease, d->kS_hat * (d->d / sin(d->alpha)), sub_fold_angle(b, s0, c0), d->theta_1,
                    d->theta_2, d->crease_law);
    }
    /* The kinks (force.py breakpoint_angles): theta_M at theta_1, theta_2, and where theta_S is at
     * them, tan(theta_M) = tan(theta_x) / cos(alpha). */
    {
        const double angles[4] = {d->theta_1, d->theta_2, atan(tan(d->theta_1) / cos(d->alpha)),
                                  atan(tan(d->theta_2) / cos(d->alpha))};
        b->n_kinks = 0;
        for (int k = 0; k < 4; k++) {
            if (angles[k] > 0.0 && angles[k] < half_pi) b->kink_u[b->n_kinks++] = b->Nd * (b->sin_theta_M0 - sin(angles[k]));
        }
    }
    return TMP_OK;
}

double tmp_damping_coefficient(double eta, double k_eq, double m1, double m2) {
    const double zeta = 0.25 * (1.0 - eta) / M_PI;
    const double omega_n = sqrt(k_eq * (m1 + m2) / (m1 * m2));
    return 2.0 * (m1 + m2) * zeta * omega_n;
}

int tmp_jumper_init(tmp_jumper *j, const tmp_jumper_params *p, char *msg, size_t n) {
    char shown[96], allowed[200];
    int st = tmp_bellow_init(&j->bellow, &p->design, msg, n);
    if (st != TMP_OK) return st;
    if (!(isfinite(p->eta) && p->eta > 0.0 && p->eta <= 1.0)) {
        show_plain(shown, sizeof shown, p->eta, "");
        return reject(msg, n, "eta", shown, "0 < eta <= 1");
    }
    if (!(isfinite(p->m1) && p->m1 > 0.0)) {
        show_mass(shown, sizeof shown, p->m1);
        return reject(msg, n, "m1", shown, "m1 > 0");
    }
    if (!(isfinite(p->m2) && p->m2 > 0.0)) {
        show_mass(shown, sizeof shown, p->m2);
        return reject(msg, n, "m2", shown, "m2 > 0");
    }
    if (!(isfinite(p->g) && p->g > 0.0)) {
        show_plain(shown, sizeof shown, p->g, "m/s^2");
        return reject(msg, n, "g", shown, "g > 0");
    }
    if (!(isfinite(p->u_max) && p->u_max > 0.0 && p->u_max < j->bellow.u_upper)) {
        show_length(shown, sizeof shown, p->u_max);
        snprintf(allowed, sizeof allowed,
                 "0 < u_max < N d sin(theta_M0) = %.6g mm (the fully folded bellow)", j->bellow.u_upper * 1e3);
        return reject(msg, n, "u_max", shown, allowed);
    }
    if (p->liftoff != TMP_LIFTOFF_CONTACT_FORCE && p->liftoff != TMP_LIFTOFF_SPRING_ONLY) {
        snprintf(shown, sizeof shown, "%d", p->liftoff);
        return reject(msg, n, "liftoff", shown, "0 (contact force) or 1 (spring only)");
    }
    if (p->spring != TMP_SPRING_BELLOW && p->spring != TMP_SPRING_LINEAR) {
        snprintf(shown, sizeof shown, "%d", p->spring);
        return reject(msg, n, "spring", shown, "0 (TMP bellow) or 1 (equivalent linear spring)");
    }
    j->p = *p;
    j->H0 = j->bellow.H0;
    /* u_max < u_upper was checked; the bellow is defined there. */
    tmp_bellow_force(&j->bellow, p->u_max, &j->F_max);
    tmp_bellow_energy(&j->bellow, p->u_max, &j->U_max);
    j->k_eq = j->F_max / p->u_max;
    j->C = tmp_damping_coefficient(p->eta, j->k_eq, p->m1, p->m2);
    j->inv_m1 = 1.0 / p->m1;
    j->inv_m2 = 1.0 / p->m2;
    j->R_n = j->U_max / (0.5 * j->F_max * p->u_max);
    {
        /* Each parameter may be valid and their combination still overflow or underflow (a huge
         * stiffness on a tiny mass): no derived constant may be NaN or inf. */
        const char *names[10] = {"H0", "F(u_max)", "U(u_max)", "k_eq", "C", "R_n", "kM0", "kS0",
                                 "theta_S0", "N d"};
        const double values[10] = {j->H0, j->F_max, j->U_max, j->k_eq, j->C, j->R_n, j->bellow.main_crease.k0,
                                   j->bellow.sub_crease.k0, j->bellow.sub_crease.theta0, j->bellow.Nd};
        for (int i = 0; i < 10; i++) {
            if (!isfinite(values[i])) {
                if (msg && n) {
                    snprintf(msg, n,
                             "the parameters give a non-finite %s = %g (their combination is beyond what the model's "
                             "equations represent in double precision)",
                             names[i], values[i]);
                }
                return TMP_ERR_NOT_FINITE;
            }
        }
    }
    return TMP_OK;
}

/* ---- the jumper (dynamics.py) -------------------------------------------------------------- */

double tmp_jumper_compression(const tmp_jumper *j, const double x[4]) {
    return j->H0 - (x[2] - x[0]);
}

double tmp_jumper_spring_force(const tmp_jumper *j, double u) {
    fold_angles f;
    if (j->p.spring == TMP_SPRING_LINEAR) return j->k_eq * u;
    /* The vector field's hot path, without tmp_bellow_force's checks: the clamp puts every finite
     * u inside the reachable range, and a non-finite one stays non-finite through the formulas. */
    fold_angles_of(&j->bellow, sine_of(&j->bellow, tmp_bellow_admissible(&j->bellow, u)), &f);
    return force_of(&j->bellow, &f);
}

double tmp_jumper_spring_stiffness(const tmp_jumper *j, double u) {
    double F = NAN, k = NAN;
    if (j->p.spring == TMP_SPRING_LINEAR) return j->k_eq;
    tmp_bellow_force_stiffness(&j->bellow, tmp_bellow_admissible(&j->bellow, u), &F, &k);
    return k;
}

double tmp_jumper_spring_energy(const tmp_jumper *j, double u) {
    double U = NAN;
    if (j->p.spring == TMP_SPRING_LINEAR) return 0.5 * j->k_eq * u * u;
    tmp_bellow_energy(&j->bellow, tmp_bellow_admissible(&j->bellow, u), &U);
    return U;
}

double tmp_jumper_damper_force(const tmp_jumper *j, const double x[4]) {
    return -j->C * (x[3] - x[1]);
}

void tmp_jumper_forces_at(const tmp_jumper *j, const double x[4], tmp_jumper_forces *f) {
    f->u = tmp_jumper_compression(j, x);
    f->F_spring = tmp_jumper_spring_force(j, f->u);
    f->F_damper = tmp_jumper_damper_force(j, x);
}

/* f = F(u) - C (v2 - v1), the bellow's force on m2 (upward). */
static double bellow_force_of(const tmp_jumper_forces *f) {
    return f->F_spring + f->F_damper;
}

double tmp_jumper_bellow_force(const tmp_jumper *j, const double x[4]) {
    tmp_jumper_forces f;
    tmp_jumper_forces_at(j, x, &f);
    return bellow_force_of(&f);
}

double tmp_jumper_ground_reaction_from(const tmp_jumper *j, const tmp_jumper_forces *f) {
    return j->p.m1 * j->p.g + bellow_force_of(f);
}

double tmp_jumper_ground_reaction(const tmp_jumper *j, const double x[4]) {
    tmp_jumper_forces f;
    tmp_jumper_forces_at(j, x, &f);
    return tmp_jumper_ground_reaction_from(j, &f);
}

static double liftoff_indicator_from(const tmp_jumper *j, const tmp_jumper_forces *f) {
    if (j->p.liftoff == TMP_LIFTOFF_SPRING_ONLY) return j->p.m1 * j->p.g + f->F_spring;
    return tmp_jumper_ground_reaction_from(j, f);
}

double tmp_jumper_liftoff_indicator(const tmp_jumper *j, const double x[4]) {
    tmp_jumper_forces f;
    tmp_jumper_forces_at(j, x, &f);
    return liftoff_indicator_from(j, &f);
}

double tmp_jumper_mechanical_energy(const tmp_jumper *j, const double x[4]) {
    const tmp_jumper_params *p = &j->p;
    return 0.5 * p->m1 * x[1] * x[1] + 0.5 * p->m2 * x[3] * x[3] + p->g * (p->m1 * x[0] + p->m2 * x[2])
           + tmp_jumper_spring_energy(j, tmp_jumper_compression(j, x));
}

void tmp_jumper_derivatives_from(const tmp_jumper *j, const double x[4], int mode, double F_ext,
                                 const tmp_jumper_forces *forces, double dx[4]) {
    const double f = bellow_force_of(forces);
    const double a2 = (f - F_ext) * j->inv_m2 - j->p.g;
    if (mode == TMP_GROUND) {
        dx[0] = 0.0;
        dx[1] = 0.0;
    } else {
        dx[0] = x[1];
        dx[1] = -f * j->inv_m1 - j->p.g;
    }
    dx[2] = x[3];
    dx[3] = a2;
}

void tmp_jumper_derivatives(const tmp_jumper *j, const double x[4], int mode, double F_ext, double dx[4]) {
    tmp_jumper_forces f;
    tmp_jumper_forces_at(j, x, &f);
    tmp_jumper_derivatives_from(j, x, mode, F_ext, &f, dx);
}

void tmp_jumper_jacobian(const tmp_jumper *j, const double x[4], int mode, double A[4][4], double B[4]) {
    const double kt = tmp_jumper_spring_stiffness(j, tmp_jumper_compression(j, x));
    const double C = j->C;
    /* df/dx for f = F(u) - C (v2 - v1), with du/dy1 = 1 and du/dy2 = -1. */
    const double df[4] = {kt, C, -kt, -C};
    for (int r = 0; r < 4; r++) {
        for (int c = 0; c < 4; c++) A[r][c] = 0.0;
        B[r] = 0.0;
    }
    A[2][3] = 1.0;
    for (int c = 0; c < 4; c++) A[3][c] = df[c] / j->p.m2;
    if (mode == TMP_FLIGHT) {
        A[0][1] = 1.0;
        for (int c = 0; c < 4; c++) A[1][c] = -df[c] / j->p.m1;
    }
    B[3] = -1.0 / j->p.m2;
}

void tmp_jumper_event_indicators_from(const tmp_jumper *j, const double x[4], int mode, const tmp_jumper_forces *f,
                                      double z[TMP_NUMBER_OF_EVENT_INDICATORS]) {
    if (mode == TMP_GROUND) {
        z[TMP_Z_LIFTOFF] = liftoff_indicator_from(j, f);
        z[TMP_Z_LANDING] = TMP_INACTIVE_INDICATOR;
        z[TMP_Z_APEX] = TMP_INACTIVE_INDICATOR;
    } else {
        z[TMP_Z_LIFTOFF] = TMP_INACTIVE_INDICATOR;
        z[TMP_Z_LANDING] = x[0];
        z[TMP_Z_APEX] = x[1] + TMP_APEX_OFFSET;
    }
    if (j->p.spring == TMP_SPRING_BELLOW) {
        z[TMP_Z_STRETCH] = f->u - j->bellow.u_lower_admissible;
        z[TMP_Z_FOLDED] = j->bellow.u_upper_admissible - f->u;
    } else {
        z[TMP_Z_STRETCH] = TMP_INACTIVE_INDICATOR;
        z[TMP_Z_FOLDED] = TMP_INACTIVE_INDICATOR;
    }
}

void tmp_jumper_event_indicators(const tmp_jumper *j, const double x[4], int mode, double z[TMP_NUMBER_OF_EVENT_INDICATORS]) {
    tmp_jumper_forces f;
    if (mode == TMP_GROUND) {
        tmp_jumper_forces_at(j, x, &f);
    } else {
        /* in flight no indicator needs the spring's force */
        f.u = tmp_jumper_compression(j, x);
        f.F_spring = f.F_damper = 0.0;
    }
    tmp_jumper_event_indicators_from(j, x, mode, &f, z);
}

void tmp_jumper_release_state(const tmp_jumper *j, double u0, double x[4]) {
    x[0] = 0.0;
    x[1] = 0.0;
    x[2] = j->H0 - u0;
    x[3] = 0.0;
}

void tmp_jumper_discrete_init(tmp_jumper_discrete *d) {
    d->mode = TMP_GROUND;
    d->jumps = 0;
    d->landings = 0;
    d->t_liftoff = 0.0;
    d->t_landing = 0.0;
    d->airtime = 0.0;
    d->clearance = 0.0;
    d->landed_clearance = 0.0;
}

/* Start a flight at time t: m1 leaves the ground at rest, put just above it. */
static void take_off(double t, double x[4], tmp_jumper_discrete *d) {
    x[0] = TMP_LIFTOFF_NUDGE;
    x[1] = 0.0;
    d->mode = TMP_FLIGHT;
    d->jumps += 1;
    d->t_liftoff = t;
    d->clearance = x[0];
}

int tmp_jumper_fold_limit(const tmp_jumper *j, double u) {
    double span;
    if (j->p.spring != TMP_SPRING_BELLOW) return 0;
    span = j->bellow.u_upper - j->bellow.u_lower;
    if (!(u > j->bellow.u_lower_admissible + TMP_DOMAIN_MARGIN * span)) return TMP_LIMIT_FULL_STRETCH;
    if (!(u < j->bellow.u_upper_admissible - TMP_DOMAIN_MARGIN * span)) return TMP_LIMIT_FULLY_FOLDED;
    return TMP_LIMIT_NONE;
}

const char *tmp_fold_limit_name(int which) {
    return which == TMP_LIMIT_FULL_STRETCH ? "full stretch (theta_M = 90 deg)" : "fully folded (theta_M = 0 deg)";
}

int tmp_fold_limit_message(char *buf, size_t n, double t, int which, double u) {
    return snprintf(buf, n, "fold limit reached at t = %.9g s: %s at compression u = %.9g mm; the rigid-folding model ends there", t,
                    tmp_fold_limit_name(which), u * 1e3);
}

int tmp_jumper_event_update(const tmp_jumper *j, double t, double x[4], tmp_jumper_discrete *d,
                            int *events, int *states_changed, int *which_limit) {
    /* An importer may locate a root a hair before the switching surface; these tolerances accept
     * such an event (a lift-off indicator within 1e-12 of the weight, y1 within half the nudge). */
    const double liftoff_tolerance = 1e-12 * j->p.m1 * j->p.g;
    const double landing_tolerance = 0.5 * TMP_LIFTOFF_NUDGE;
    *events = TMP_EVENT_NONE;
    *states_changed = 0;
    if ((*which_limit = tmp_jumper_fold_limit(j, tmp_jumper_compression(j, x))) != 0) return TMP_ERR_FOLD_LIMIT;
    if (d->mode == TMP_FLIGHT) {
        if (x[0] > d->clearance) d->clearance = x[0];
        if (x[0] <= landing_tolerance && x[1] < 0.0) {
            /* perfectly inelastic landing of m1 */
            x[0] = 0.0;
            x[1] = 0.0;
            d->mode = TMP_GROUND;
            d->landings += 1;
            d->t_landing = t;
            d->airtime = t - d->t_liftoff;
            d->landed_clearance = d->clearance;
            *events |= TMP_EVENT_LANDING;
            *states_changed = 1;
        } else {
            *events |= TMP_EVENT_APEX;
        }
    }
    if (d->mode == TMP_GROUND && tmp_jumper_liftoff_indicator(j, x) <= liftoff_tolerance) {
        take_off(t, x, d);
        *events |= TMP_EVENT_LIFTOFF;
        *states_changed = 1;
    }
    return TMP_OK;
}
