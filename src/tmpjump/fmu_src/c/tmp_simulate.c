/*
 * tmp_simulate.c -- the jumper's hybrid simulation; see tmp_simulate.h.
 */
#include "tmp_simulate.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* What the vector field and the event functions need besides (t, x). */
typedef struct field_context {
    const tmp_jumper *jumper;
    int mode;
    double F_ext;
} field_context;

/* The vector field; a non-finite trial state gives a non-finite dx (the spring force of a
 * non-finite compression is NaN), which the integrator's check of each attempt rejects. */
static int field(void *context, double t, const double *x, double *dx) {
    const field_context *c = (const field_context *)context;
    (void)t;
    tmp_jumper_derivatives(c->jumper, x, c->mode, c->F_ext, dx);
    return 0;
}

static void indicators(void *context, double t, const double *x, double *z) {
    const field_context *c = (const field_context *)context;
    (void)t;
    tmp_jumper_event_indicators(c->jumper, x, c->mode, z);
}

void tmp_sim_start(tmp_jumper_sim *s, const tmp_jumper *j, double t0, const double *x0, double u0) {
    double x[4];
    memset(s, 0, sizeof *s);
    if (x0) {
        memcpy(x, x0, sizeof x);
    } else {
        tmp_jumper_release_state(j, u0, x);
    }
    tmp_ode_start(&s->ode, 4, t0, x);
    tmp_jumper_discrete_init(&s->disc);
    s->t_last_switch = -INFINITY;
}

/* Apply the event update at (t, x). The integrator restarts there when the update changed the
 * state or the mode (or ended the model); an event that only records a value (an apex) leaves
 * the step as it is, and *restarted (if not NULL) says which. */
static int handle_event(tmp_jumper_sim *s, const tmp_jumper *j, double t, double x[4], tmp_sim_outcome *out,
                        tmp_sim_event_observer observer, void *observer_context, int *restarted) {
    int events = 0, changed = 0, limit = 0, restart;
    const int mode_before = s->disc.mode;
    const int st = tmp_jumper_event_update(j, t, x, &s->disc, &events, &changed, &limit);
    restart = st != TMP_OK || changed || s->disc.mode != mode_before || (events & TMP_EVENT_LANDING)
              || restarted == NULL;
    if (restart) tmp_ode_restart(&s->ode, t, x);
    if (restarted) *restarted = restart;
    if (st == TMP_ERR_FOLD_LIMIT) {
        s->ended = 1;
        s->which_limit = limit;
        out->which_limit = limit;
        return st;
    }
    out->events |= events;
    if (observer && events) observer(observer_context, t, events, x, &s->disc);
    if ((s->disc.mode != mode_before || (events & TMP_EVENT_LANDING)) &&
        tmp_chatter_switch(t, &s->t_last_switch, &s->quick_switches))
        return TMP_ERR_CHATTER;
    return TMP_OK;
}

int tmp_chatter_switch(double t, double *t_last_switch, int *quick_switches) {
    if (t - *t_last_switch < TMP_CHATTER_WINDOW) {
        if (++*quick_switches > TMP_CHATTER_SWITCHES) return 1;
    } else {
        *quick_switches = 0;
    }
    *t_last_switch = t;
    return 0;
}

int tmp_chatter_message(char *buf, size_t n, double t) {
    return snprintf(buf, n, "the ground contact chatters: more than %d lift-offs and landings within %g s at t = %.9g s",
                    TMP_CHATTER_SWITCHES, TMP_CHATTER_WINDOW, t);
}

static int finish(tmp_jumper_sim *s, const tmp_jumper *j, tmp_sim_outcome *out, int status) {
    out->status = status;
    out->t_stop = s->ode.t;
    out->u_stop = tmp_jumper_compression(j, s->ode.x);
    return status;
}

/* A kink no further than KINK_END_FRACTION of a step from its end counts as one the step ends
 * at: the step is kept although it runs a hair past the kink (the solution is C3 there, so the
 * part beyond adds an error of order (1e-5 h)^4 h: nothing). A step redone to end at a kink is
 * aimed KINK_OVERSHOOT (relative) beyond the estimated crossing, so that the estimate's error
 * leaves it just past the kink rather than just short of it (which would cost another attempt,
 * of a tiny step onto the kink). */
#define KINK_END_FRACTION 1e-5
#define KINK_OVERSHOOT 2e-6
#define KINK_START_FRACTION 1e-6

/* The cubic Hermite interpolant of a(theta) = u(t + theta h) - u_kink on [0, 1] from the values
 * a0, a1 and the scaled slopes hd0, hd1 = h du/dt at both ends. */
typedef struct kink_cubic {
    double a0, a1, hd0, hd1;
} kink_cubic;

static double cubic_value(const kink_cubic *q, double th) {
    const double t2 = th * th, t3 = t2 * th;
    return (2.0 * t3 - 3.0 * t2 + 1.0) * q->a0 + (t3 - 2.0 * t2 + th) * q->hd0 + (3.0 * t2 - 2.0 * t3) * q->a1
           + (t3 - t2) * q->hd1;
}

static double cubic_slope(const kink_cubic *q, double th) {
    const double t2 = th * th;
    return (6.0 * t2 - 6.0 * th) * (q->a0 - q->a1) + (3.0 * t2 - 4.0 * th + 1.0) * q->hd0 + (3.0 * t2 - 2.0 * th) * q->hd1;
}

/* The root of the cubic in [lo, hi], where it is monotone and changes sign: safeguarded Newton. */
static double cubic_root(const kink_cubic *q, double lo, double hi) {
    double flo = cubic_value(q, lo), th = 0.5 * (lo + hi);
    const double fhi = cubic_value(q, hi);
    if (flo != fhi) th = lo + (hi - lo) * flo / (flo - fhi);
    for (int it = 0; it < 8; it++) {
        const double f = cubic_value(q, th), df = cubic_slope(q, th);
        double next;
        if (f == 0.0) break;
        if ((f < 0.0) == (flo < 0.0)) { lo = th; flo = f; } else { hi = th; }
        next = df != 0.0 ? th - f / df : 0.5 * (lo + hi);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        if (fabs(next - th) < 1e-12) { th = next; break; }
        th = next;
    }
    return th;
}

/* Newton on the quintic Hermite interpolant of a(theta), from the values, scaled slopes and
 * scaled second derivatives hh0, hh1 = h^2 d2u/dt2 at both ends, from th (the cubic's root):
 * its error is O(h^6) where the cubic's is O(h^4), which puts a redone step on the kink. */
static double quintic_refine(const kink_cubic *q, double hh0, double hh1, double th) {
    for (int it = 0; it < 3; it++) {
        const double t2 = th * th, t3 = t2 * th, t4 = t3 * th, t5 = t4 * th;
        const double p = q->a0 * (1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5)
                         + q->hd0 * (th - 6.0 * t3 + 8.0 * t4 - 3.0 * t5)
                         + hh0 * (0.5 * t2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5) + hh1 * (0.5 * t3 - t4 + 0.5 * t5)
                         + q->hd1 * (-4.0 * t3 + 7.0 * t4 - 3.0 * t5) + q->a1 * (10.0 * t3 - 15.0 * t4 + 6.0 * t5);
        const double dp = q->a0 * (-30.0 * t2 + 60.0 * t3 - 30.0 * t4)
                          + q->hd0 * (1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4)
                          + hh0 * (th - 4.5 * t2 + 6.0 * t3 - 2.5 * t4) + hh1 * (1.5 * t2 - 4.0 * t3 + 2.5 * t4)
                          + q->hd1 * (-12.0 * t2 + 28.0 * t3 - 15.0 * t4) + q->a1 * (30.0 * t2 - 60.0 * t3 + 30.0 * t4);
        if (dp == 0.0) break;
        th -= p / dp;
        if (!(th > 0.0 && th < 1.0)) return -1.0;
    }
    return th;
}

/* The first crossing of zero of the cubic in (KINK_START_FRACTION, 1], also one that goes in and
 * out again within the step (a turn of u near the kink, which the ends alone do not show); 2 if
 * none. */
static double cubic_first_crossing(const kink_cubic *q) {
    /* p'(theta) = 3 A theta^2 + 2 B theta + C: split [0, 1] at its roots into monotone pieces */
    const double A = 2.0 * q->a0 + q->hd0 - 2.0 * q->a1 + q->hd1;
    const double B = -3.0 * q->a0 - 2.0 * q->hd0 + 3.0 * q->a1 - q->hd1;
    const double C = q->hd0;
    double ends[4] = {0.0, 1.0, 1.0, 1.0};
    int n = 1;
    if (A != 0.0) {
        const double disc = B * B - 3.0 * A * C;
        if (disc > 0.0) {
            const double r = sqrt(disc);
            /* the two roots without cancellation */
            const double qq = -(B + (B >= 0.0 ? r : -r));
            double r1 = qq / (3.0 * A), r2 = qq != 0.0 ? C / qq : r1;
            if (r1 > r2) { const double t = r1; r1 = r2; r2 = t; }
            if (r1 > 0.0 && r1 < 1.0) ends[n++] = r1;
            if (r2 > 0.0 && r2 < 1.0) ends[n++] = r2;
        }
    } else if (B != 0.0) {
        const double r1 = -C / (2.0 * B);
        if (r1 > 0.0 && r1 < 1.0) ends[n++] = r1;
    }
    ends[n++] = 1.0;
    for (int k = 0; k + 1 < n; k++) {
        const double lo = ends[k], hi = ends[k + 1];
        const double flo = k == 0 ? q->a0 : cubic_value(q, lo), fhi = k + 2 == n ? q->a1 : cubic_value(q, hi);
        if (flo == 0.0 && lo > KINK_START_FRACTION) return lo; /* touches the kink at a turn */
        if ((flo < 0.0) != (fhi < 0.0) && fhi != 0.0) {
            /* a crossing right at the start is the kink the previous step ended at: look further */
            const double th = cubic_root(q, lo, hi);
            if (th > KINK_START_FRACTION) return th;
        }
        if (fhi == 0.0 && k + 2 == n) return 1.0;
    }
    return 2.0;
}

/* Where an attempted step from (s->t, s->x) to x_new should end instead so that it does not run
 * across a kink of the bellow, as a fraction of the step; 0 to keep it. The crossing is found on
 * the cubic Hermite interpolant of u (from u and du/dt = v1 - v2 at both ends), including a
 * crossing and return within the step, and refined on the quintic one (with d2u/dt2 = a1 - a2
 * too): no extra evaluation. A crossing within
 * KINK_START_FRACTION of the start is the kink the previous step ended at; one within
 * KINK_END_FRACTION of the end is one this step ends at. A tmp_ode_cut. */
static double kink_fraction(void *context, const tmp_ode *o, double h, const double *x_new) {
    const tmp_jumper *j = ((const field_context *)context)->jumper;
    const tmp_bellow *b = &j->bellow;
    double first = 2.0;
    kink_cubic q;
    if (j->p.spring != TMP_SPRING_BELLOW || b->n_kinks == 0) return 0.0;
    {
        const double u0 = tmp_jumper_compression(j, o->x), u1 = tmp_jumper_compression(j, x_new);
        q.hd0 = h * (o->K[0][0] - o->K[0][2]);
        q.hd1 = h * (o->K[12][0] - o->K[12][2]);
        const double hh0 = h * h * (o->K[0][1] - o->K[0][3]), hh1 = h * h * (o->K[12][1] - o->K[12][3]);
        /* |h10|, |h11| <= 4/27 on [0, 1]: a cubic whose ends lie on one side of the kink, further
         * from it than this reach, cannot cross it */
        const double reach = (4.0 / 27.0) * (fabs(q.hd0) + fabs(q.hd1));
        for (int k = 0; k < b->n_kinks; k++) {
            double th;
            q.a0 = u0 - b->kink_u[k];
            q.a1 = u1 - b->kink_u[k];
            if (q.a0 * q.a1 > 0.0 && fmin(fabs(q.a0), fabs(q.a1)) > reach) continue;
            th = cubic_first_crossing(&q);
            if (th < 1.0) {
                const double refined = quintic_refine(&q, hh0, hh1, th);
                if (refined > 0.0) th = refined;
            }
            if (th > KINK_START_FRACTION && th < first) first = th;
        }
    }
    if (first >= 1.0 - KINK_END_FRACTION) return 0.0;
    first *= 1.0 + KINK_OVERSHOOT;
    return first < 1.0 ? first : 0.0;
}

static int any_crossing(const double *z0, const double *z1) {
    for (int i = 0; i < TMP_NUMBER_OF_EVENT_INDICATORS; i++) {
        if (z0[i] > 0.0 && z1[i] <= 0.0) return 1;
    }
    return 0;
}

int tmp_sim_event_update(tmp_jumper_sim *s, const tmp_jumper *j, tmp_sim_outcome *out,
                         tmp_sim_event_observer observer, void *observer_context) {
    double z[TMP_NUMBER_OF_EVENT_INDICATORS], x[4];
    int due = s->event_pending != 0;
    out->status = TMP_OK;
    out->events = 0;
    out->which_limit = 0;
    out->pending = 0;
    if (s->ended) {
        out->which_limit = s->which_limit;
        return finish(s, j, out, TMP_ERR_FOLD_LIMIT);
    }
    memcpy(x, s->ode.x, sizeof x);
    if (!due) {
        /* An event may be due here: a release whose pull already exceeds m1 g lifts off at once. */
        tmp_jumper_event_indicators(j, x, s->disc.mode, z);
        for (int i = 0; i < TMP_NUMBER_OF_EVENT_INDICATORS; i++) {
            if (z[i] <= 0.0 && i != TMP_Z_APEX) due = 1;
        }
    }
    s->event_pending = 0;
    if (!due) return finish(s, j, out, TMP_OK);
    return finish(s, j, out, handle_event(s, j, s->ode.t, x, out, observer, observer_context, NULL));
}

/* Is the step taken past the previous t_end still the one to go on with? Only if nothing changed
 * since: the same input, the state and time presented then, the same mode, no pending event. */
static int ahead_still_valid(const tmp_jumper_sim *s, double F_ext) {
    return s->ahead_valid && F_ext == s->ahead_F_ext && s->ode.t == s->ahead_t_out
           && memcmp(s->ode.x, s->ahead_x_out, sizeof s->ahead_x_out) == 0 && s->disc.mode == s->ahead_mode
           && !s->event_pending && !s->ended;
}

/* Present the step kept in s->ahead at t_end: its dense output there becomes the current point. */
static void present_ahead(tmp_jumper_sim *s, double t_end) {
    double x[4];
    tmp_ode_dense(&s->ahead, t_end, x);
    tmp_ode_restart(&s->ode, t_end, x);
    s->ahead_valid = 1;
    s->ahead_t_out = t_end;
    memcpy(s->ahead_x_out, x, sizeof x);
}

int tmp_sim_advance(tmp_jumper_sim *s, const tmp_jumper *j, double t_end, double F_ext,
                    const tmp_ode_options *options, int stop, tmp_sim_outcome *out,
                    tmp_sim_event_observer observer, void *observer_context) {
    field_context ctx;
    double z0[TMP_NUMBER_OF_EVENT_INDICATORS], z1[TMP_NUMBER_OF_EVENT_INDICATORS], x[4];
    double t_from = 0.0, z_from[TMP_NUMBER_OF_EVENT_INDICATORS];
    int st, have_z0 = 0, resumed = 0;
    /* events beyond this time belong to a later call (only when the step may pass t_end) */
    const double t_events = s->step_past_end ? t_end : INFINITY;
    ctx.jumper = j;
    ctx.F_ext = F_ext;
    /* the pending or due event at the start first (this also resets *out) */
    st = tmp_sim_event_update(s, j, out, observer, observer_context);
    if (st != TMP_OK) return st;
    if (!isfinite(F_ext)) return finish(s, j, out, TMP_ERR_NOT_FINITE);

    if (ahead_still_valid(s, F_ext)) {
        if (s->ahead.t > t_end && !any_crossing(s->ahead_z_from, s->ahead_z1)) {
            /* The step also covers this t_end, and no indicator changes sign in it: present its
             * dense output here, without copying the integrator back and forth (s->ode is
             * already the step restarted at the previous point; see below). */
            present_ahead(s, t_end);
            return finish(s, j, out, TMP_OK);
        }
        /* Go on with the step taken past the previous t_end: its rest, from the point presented. */
        s->ode = s->ahead;
        t_from = s->ahead_t_from;
        memcpy(z_from, s->ahead_z_from, sizeof z_from);
        memcpy(z1, s->ahead_z1, sizeof z1);
        resumed = 1;
    }
    s->ahead_valid = 0;

    ctx.mode = s->disc.mode;
    const long work_at_start = s->ode.n_steps + s->ode.n_rejected;
    for (;;) {
        double t_event;
        int which, restarted = 0;
        if (!resumed) {
            if (!(s->ode.t < t_end)) break;
            if (s->max_steps > 0 && s->ode.n_steps + s->ode.n_rejected - work_at_start >= s->max_steps)
                return finish(s, j, out, TMP_ERR_WORK_BUDGET);
            /* z at the start of the step: the end of the previous one unless an event intervened. */
            if (!have_z0) {
                ctx.mode = s->disc.mode;
                tmp_jumper_event_indicators(j, s->ode.x, ctx.mode, z0);
            }
            have_z0 = 0;
            st = tmp_ode_step(&s->ode, field, kink_fraction, &ctx, options, s->step_past_end ? INFINITY : t_end);
            if (st != 0) return finish(s, j, out, TMP_ERR_SOLVER);
            if (!s->ode.have_step) continue; /* a step onto t_end below the resolution of t */
            tmp_jumper_event_indicators(j, s->ode.x, ctx.mode, z1);
            t_from = s->ode.t_old;
            memcpy(z_from, z0, sizeof z_from);
        }
        resumed = 0;
        if (any_crossing(z_from, z1)) {
            /* An indicator changed sign: only now is the dense output needed (3 evaluations). */
            if (tmp_ode_dense_prepare(&s->ode, field, &ctx) != 0) return finish(s, j, out, TMP_ERR_SOLVER);
            while (!restarted) {
                which = tmp_ode_locate_event(&s->ode, indicators, &ctx, TMP_NUMBER_OF_EVENT_INDICATORS, t_from,
                                             z_from, z1, &t_event, x);
                if (which < 0 || t_event > t_events) break;
                if (stop == TMP_SIM_STOP_AT_EVENT && which != TMP_Z_STRETCH && which != TMP_Z_FOLDED) {
                    /* stop on the event, its update left to tmp_sim_event_update (the caller's event mode) */
                    tmp_ode_restart(&s->ode, t_event, x);
                    s->event_pending = which + 1;
                    out->pending = which + 1;
                    return finish(s, j, out, TMP_OK);
                }
                st = handle_event(s, j, t_event, x, out, observer, observer_context, &restarted);
                if (st != TMP_OK) return finish(s, j, out, st);
                if (!restarted) {
                    /* An event that only recorded a value: look for the next one later in the step. */
                    t_from = t_event;
                    tmp_jumper_event_indicators(j, x, ctx.mode, z_from);
                    z_from[which] = fmin(z_from[which], 0.0);
                }
            }
        }
        if (!restarted && s->ode.t > t_end) {
            /* The step went past t_end (step_past_end) with nothing to handle before t_end: present
             * its dense output at t_end and keep the step for the next call. A master that steps
             * 1 ms at a time then pays one integrator step per several communication steps. */
            if (tmp_ode_dense_prepare(&s->ode, field, &ctx) != 0) return finish(s, j, out, TMP_ERR_SOLVER);
            s->ahead = s->ode;
            s->ahead_t_from = t_from;
            memcpy(s->ahead_z_from, z_from, sizeof z_from);
            memcpy(s->ahead_z1, z1, sizeof z1);
            s->ahead_F_ext = F_ext;
            s->ahead_mode = s->disc.mode;
            present_ahead(s, t_end);
            return finish(s, j, out, TMP_OK);
        }
        if (!restarted) {
            memcpy(z0, z1, sizeof z0);
            have_z0 = 1;
        }
        if (stop == TMP_SIM_STOP_AFTER_LANDING && (out->events & TMP_EVENT_LANDING)) break;
    }
    return finish(s, j, out, TMP_OK);
}

int tmp_jumper_release_jump(const tmp_jumper *j, const tmp_ode_options *options, double t_max,
                            tmp_jump_result *r) {
    tmp_jumper_sim sim;
    tmp_sim_outcome out;
    int st;
    const double u = j->p.u_max;
    tmp_sim_start(&sim, j, 0.0, NULL, u);
    st = tmp_sim_advance(&sim, j, t_max, 0.0, options, TMP_SIM_STOP_AFTER_LANDING, &out, NULL, NULL);

    r->F_max = tmp_jumper_spring_force(j, u);
    r->stored_energy = tmp_jumper_spring_energy(j, u);
    r->R_n = r->stored_energy / (0.5 * r->F_max * u);
    r->k_eq = j->k_eq;
    r->C = j->C;
    r->H0 = j->H0;
    r->steps = (double)sim.ode.n_steps;
    r->rhs_evaluations = (double)sim.ode.n_rhs;
    /* The completed first flight: a landing may already have started the next flight, which
     * moves t_liftoff and restarts the clearance of the current flight. */
    r->t_landing = sim.disc.t_landing;
    r->airtime = sim.disc.airtime;
    r->t_liftoff = sim.disc.landings > 0 ? sim.disc.t_landing - sim.disc.airtime : sim.disc.t_liftoff;
    r->clearance = sim.disc.landings > 0 ? sim.disc.landed_clearance : sim.disc.clearance;
    r->t_stop = out.t_stop;
    r->u_stop = out.u_stop;
    r->which_limit = out.which_limit;
    if (st != TMP_OK) return st;
    if (sim.disc.jumps == 0) return TMP_ERR_NO_LIFTOFF;
    if (sim.disc.landings == 0) return TMP_ERR_NO_LANDING;
    return TMP_OK;
}
