/*
 * rtc/_core.h: the shared closed-loop step, included by rtc/_loop.c (one env or loop) and
 * rtc/_batch.c (a batch of envs across threads), so both compile the same operations.
 */
#ifndef RTC_CORE_H
#define RTC_CORE_H
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "_friction.h"

typedef void (*mj_step_fn)(const void *m, void *d);

/*
 * The statuses every compiled step and loop returns: one list, mirrored by rtc.plant.kernel.Status
 * (checked against rtc_status_name at load).
 */
enum rtc_status {
    RTC_NOT_STEPPED = -1,   /* the vector env left this env to Python (a chunk edge, a refused table entry) */
    RTC_OK = 0,
    RTC_REFUSED = 1,        /* a torque not finite or not below the control limit: nothing applied */
    RTC_BAD_RATE = 2,       /* a joint rate non-finite or beyond the rate limit after the step */
    RTC_TABLES_END = 3,     /* the next reference row is outside the chunk's tables (obs not complete) */
    RTC_TABLE_REFUSED = 4,  /* the servo loop reached the period of a refused table entry */
    RTC_CLOCK = 5,          /* MuJoCo's clock is not the loop's at a log row */
};

static inline const char *rtc_status_text(int status)
{
    switch (status) {
    case RTC_NOT_STEPPED: return "NOT_STEPPED";
    case RTC_OK: return "OK";
    case RTC_REFUSED: return "REFUSED";
    case RTC_BAD_RATE: return "BAD_RATE";
    case RTC_TABLES_END: return "TABLES_END";
    case RTC_TABLE_REFUSED: return "TABLE_REFUSED";
    case RTC_CLOCK: return "CLOCK";
    default: return "";
    }
}

/*
 * The arm's model terms (rtc.plant.dynamics, Güler & Özgüler Eq. 1), written once for every
 * compiled loop: the friction's joint inertia, the controllers' unbalance hold and computed torque,
 * the anti-windup's inertia. Each is an independent formula in tests/ (tests/arm_oracle.py,
 * python-control's loops), not a second copy here.
 */

/* M11(psi) = zeta + gamma cos^2 psi - p sin 2 psi: the waist's inertia [kg m^2] at shoulder angle psi. */
static inline double rtc_m11(double zeta, double gamma, double p, double psi)
{
    double c = cos(psi);
    return zeta + gamma * c * c - p * sin(2.0 * psi);
}

/* The unbalance hold kappa cos(psi + half_dt psi_dot + phi) [N m] (rtc.plant.dynamics.unbalance_hold):
   the shoulder's gravity torque at the middle of the control period's hold (G2 = -kappa cos(psi + phi)). */
static inline double rtc_unbalance(double kappa, double phi, double psi, double psi_dot, double half_dt)
{
    return kappa * cos(psi + half_dt * psi_dot + phi);
}

/*
 * Computed torque tau = M(q_m) v + N(q_m, qd_m) + G(q_m) + b qd_m [N m] at the mid-hold state
 * q_m = psi + half_dt psi_dot, qd_m = qd + (qd - qd_prev) / 2 (qd_prev: the rates of the last
 * period); m: zeta, gamma, p, eta, kappa, phi, b1, b2 (rtc.plant.dynamics.ArmConstants).
 */
static inline void rtc_computed_torque(const double m[8], double v0, double v1, double psi_q, double qd0,
                                       double qd1, double prev0, double prev1, double half_dt,
                                       double *tau0, double *tau1)
{
    double thd = qd0 + 0.5 * (qd0 - prev0);
    double psd = qd1 + 0.5 * (qd1 - prev1);
    double psi = psi_q + half_dt * qd1;
    double c = cos(psi), s2 = sin(2.0 * psi), c2 = cos(2.0 * psi);
    double m11 = m[0] + m[1] * c * c - m[2] * s2;
    double h = m[1] * s2 + 2.0 * m[2] * c2;
    *tau0 = m11 * v0 - thd * psd * h + m[6] * thd;
    *tau1 = m[3] * v1 + 0.5 * thd * thd * h - m[4] * cos(psi + m[5]) + m[7] * psd;
}

/*
 * The shared closed-loop step (rtc/simulation/stepping.py's StepCore.apply), compiled: one control
 * period of `substeps` physics steps with ctrl[arm] = tau - dist[j], ctrl[base] = ubase[j],
 * the one runtime implementation of the plant's step (motors, friction, the checks): no Python copy.
 *
 * After the period, when obs is set, it writes the observation of the Gymnasium env
 * (q, qd, the reference r, rd of control row `row + 1` when it is in the tables, the nb base
 * coordinates and rates) and the reward -|r - q|^2 at obs[8 + 2 nb] (obs[16] on the 4-DOF base).
 *
 * nb is the number of base joints: 4 (heave, roll, pitch, yaw: the paper's base) or 6 (surge and
 * sway added, rtc.conventions.BASE_DOFS_6); bq, bv, ib hold nb entries, ubase nb columns.
 *
 * Returns RTC_OK; RTC_REFUSED tau not finite or not below ctrl_limit (nothing applied); RTC_BAD_RATE
 * a joint rate non-finite or not below rate_limit after the period (the caller runs the full check);
 * RTC_CLOCK (where `time` is set) MuJoCo's clock is not (k0 + row + 1) period: it reset the state;
 * RTC_TABLES_END the next reference row is outside the tables (obs[4:8] and obs[16] not written).
 */
/*
 * The plant between the command and the joints, when realism is on (rtc/plant/motors.py,
 * rtc/plant/friction.py): per physics step the motor saturates the command to +-lim and its
 * current loop lags it (exact mean of a first-order lag over the step: applied =
 * s + (tau_m - s) mean, then tau_m = s + (tau_m - s) decay; mean = 0: instant); the
 * friction is the discrete stick of rtc_coulomb below (its bounds the friction law's, rtc/_friction.h,
 * at the rate at the start of the step; again at the mid-step rate while slipping), held over the step
 * in qfrc_applied, with the joint's free acceleration estimated from the last step. A joint
 * the friction has held since the step that arrested it is anchored where that step left it:
 * the rate the stick cancels includes (q - anchor) / dt, so the joint does not creep while
 * stuck (a torque held over an RK4 step cancels the mean free acceleration, not its change
 * within the step: 3.8e-7 rad per step at the shoulder in sea state 5 without the anchor).
 */
typedef struct {
    int motor_on;
    double lim[2], decay, mean;
    double tau_m[2];      /* the lag's state: motor torque at the start of the next step */
    double applied[2];    /* the torque applied over the last physics step */
    int friction_on;
    double fpos[2], fneg[2];
    double *qfrc;         /* d.qfrc_applied */
    double fric[2], v_prev[2], ctrl_prev[2];
    int started;
    double zeta, gamma, p, eta, dt;
    const double *qacc;   /* d.qacc: the first step's free acceleration (after mj_forward) */
    int held[2];          /* the friction held the joint over the last step (within its bounds): 1 the
                             first such step (it arrested the joint), 2 a later one (anchored); 0 not */
    double anchor[2];     /* where a held joint is kept [rad] */
    int law;              /* the friction law (rtc/_friction.h's enum rtc_friction_law_id): its bounds */
    const double *lawp;   /* (2, n): the law's n parameters per joint (rtc_friction_laws[law].n), or NULL */
    int compliant;        /* a two-mass drive (rtc.plant.model's drive_stiffness): the friction acts on the
                             rotor hinges rq/rv (qpos/dof addresses) with their constant inertia rinertia
                             (G^2 Jm) instead of the link's; 0: on the link joints (aq/av), as before */
    int rq[2], rv[2];
    double rinertia[2];
} rtc_plant;

static inline double rtc_coulomb(double v, double a_free, double inertia, double dt, double pos,
                                 double neg)
{
    double stop = -inertia * (v / dt + a_free);
    if (stop < 0.0) return stop > -pos ? stop : -pos;
    return stop < neg ? stop : neg;
}

typedef struct {
    mj_step_fn step;
    const void *m;
    void *d;
    double *qpos, *qvel, *ctrl;
    const double *dist;   /* (rows * substeps, 2): the current chunk */
    const double *ubase;  /* (rows * substeps, nb) */
    const double *refs;   /* (rows, 6): r, rd, rdd */
    long rows;
    long substeps;
    int aq[2], av[2], nb, bq[6], bv[6], ia[2], ib[6];
    double rate_limit, ctrl_limit;
    double *obs;          /* 17 doubles, or NULL */
    rtc_plant *plant;     /* motors and friction, or NULL */
    int mq[2], mv[2];     /* what the controller measures (rtc/_loop.c): the link joints (= aq, av), or the
                             motor rotors' hinges with a two-mass drive (the encoders are on the motor shafts) */
    const double *time;   /* &mjData.time: checked after every period (RTC_CLOCK), or NULL: not checked here */
    double period;        /* the control period [s]: after table row `row` the clock reads (k0 + row + 1) period */
    long k0;              /* the control period of table row 0 */
} rtc_core;

/* MuJoCo's clock reads t to within half a physics or control step (it is reset, e.g. after a bad
   acceleration, when it does not): the one clock check of every compiled loop. */
static inline int rtc_clock_ok(const double *time, double t, double half_step)
{
    return fabs(*time - t) < half_step;  /* a NaN clock is not ok */
}

/* Motor: the torque applied over this physics step for the held command u (updates the lag). */
static inline double rtc_motor(rtc_plant *pl, int i, double u)
{
    double lim = pl->lim[i];
    double s = u > lim ? lim : (u < -lim ? -lim : u);
    double out = s;
    if (pl->mean > 0.0) {
        double m = pl->tau_m[i];
        out = s + (m - s) * pl->mean;
        pl->tau_m[i] = s + (m - s) * pl->decay;
    }
    pl->applied[i] = out;
    return out;
}

/* Friction: the Coulomb torques held over this physics step, given the arm controls k0, k1. */
static inline void rtc_friction(const rtc_core *c, rtc_plant *pl, double k0, double k1)
{
    double psi = c->qpos[c->aq[1]];
    double inertia[2] = {rtc_m11(pl->zeta, pl->gamma, pl->p, psi), pl->eta};
    const int *jq = c->aq, *jv = c->av;  /* the hinges the friction acts on */
    if (pl->compliant) {  /* a two-mass drive: gear/motor friction on the rotor, with the rotor's inertia */
        inertia[0] = pl->rinertia[0]; inertia[1] = pl->rinertia[1];
        jq = pl->rq; jv = pl->rv;
    }
    double k[2] = {k0, k1};
    for (int i = 0; i < 2; ++i) {
        double v = c->qvel[jv[i]];
        double a;
        if (pl->started)
            a = (v - pl->v_prev[i]) / pl->dt - pl->fric[i] / inertia[i] + (k[i] - pl->ctrl_prev[i]) / inertia[i];
        else  /* at the start: the acceleration mj_forward found (base servos at their t = 0 control, arm
                 controls zero), plus this one */
            a = pl->qacc[jv[i]] + k[i] / inertia[i];
        double q = c->qpos[jq[i]];
        if (pl->held[i] < 2) pl->anchor[i] = q;  /* anchored after the step that arrested it */
        const rtc_friction_law *law = &rtc_friction_laws[pl->law];
        const double *p = pl->lawp ? pl->lawp + i * law->n : NULL;
        double pos, neg;  /* the law's bounds at the rate at the start of the step */
        rtc_friction_bounds(pl->law, p, pl->fpos[i], pl->fneg[i], v, &pos, &neg);
        double f = rtc_coulomb(v + (q - pl->anchor[i]) / pl->dt, a, inertia[i], pl->dt, pos, neg);
        if (law->rate_dependent && !(f > -pos && f < neg)) {  /* slipping: the bounds at the mid-step rate */
            double vm = v + 0.5 * (a + f / inertia[i]) * pl->dt;
            rtc_friction_bounds(pl->law, p, pl->fpos[i], pl->fneg[i], vm, &pos, &neg);
            f = rtc_coulomb(v + (q - pl->anchor[i]) / pl->dt, a, inertia[i], pl->dt, pos, neg);
        }
        pl->held[i] = (f > -pos && f < neg) ? (pl->held[i] ? 2 : 1) : 0;
        pl->fric[i] = f;
        pl->v_prev[i] = v;
        pl->ctrl_prev[i] = k[i];
        pl->qfrc[jv[i]] = f;
    }
    pl->started = 1;
}

static inline int rtc_core_step(const rtc_core *c, double tau0, double tau1, long row)
{
    if (!(fabs(tau0) < c->ctrl_limit && fabs(tau1) < c->ctrl_limit)) return RTC_REFUSED;
    double *ctrl = c->ctrl;
    rtc_plant *pl = c->plant;
    for (long j = row * c->substeps; j < (row + 1) * c->substeps; ++j) {
        double u0 = tau0, u1 = tau1;
        if (pl && pl->motor_on) {
            u0 = rtc_motor(pl, 0, tau0);
            u1 = rtc_motor(pl, 1, tau1);
        }
        ctrl[c->ia[0]] = u0 - c->dist[j * 2];
        ctrl[c->ia[1]] = u1 - c->dist[j * 2 + 1];
        for (int b = 0; b < c->nb; ++b) ctrl[c->ib[b]] = c->ubase[j * c->nb + b];
        if (pl && pl->friction_on) rtc_friction(c, pl, ctrl[c->ia[0]], ctrl[c->ia[1]]);
        c->step(c->m, c->d);
    }
    const double *qpos = c->qpos, *qvel = c->qvel;
    double w0 = qvel[c->av[0]], w1 = qvel[c->av[1]], lim = c->rate_limit;
    int status = (w0 > -lim && w0 < lim && w1 > -lim && w1 < lim) ? RTC_OK : RTC_BAD_RATE;
    if (c->time && status == RTC_OK && !rtc_clock_ok(c->time, (double)(c->k0 + row + 1) * c->period, 0.5 * c->period))
        status = RTC_CLOCK;  /* (the observation is still written) */
    double *o = c->obs;
    if (o) {
        o[0] = qpos[c->aq[0]]; o[1] = qpos[c->aq[1]]; o[2] = w0; o[3] = w1;
        int nb = c->nb;
        for (int b = 0; b < nb; ++b) { o[8 + b] = qpos[c->bq[b]]; o[8 + nb + b] = qvel[c->bv[b]]; }
        if (row + 1 < c->rows) {
            const double *r = c->refs + (row + 1) * 6;
            o[4] = r[0]; o[5] = r[1]; o[6] = r[2]; o[7] = r[3];
            double e0 = o[4] - o[0], e1 = o[5] - o[1];
            o[8 + 2 * nb] = -(e0 * e0 + e1 * e1);
        } else if (status == RTC_OK) {
            status = RTC_TABLES_END;
        }
    }
    return status;
}

/*
 * The layouts Python mirrors with ctypes (rtc/plant/kernel.py, rtc/envs/vector.py), as rows
 * (structure, field, offset) and one (structure, NULL, sizeof) per structure; each library
 * exports rtc_layout(type, field), and Python checks every field of its mirrors against it when
 * it loads the library: a field added, dropped, moved or retyped on one side only is an error
 * there, not a wrong float later. A new field of a mirrored structure gets a row here.
 */
typedef struct { const char *type, *field; long offset; } rtc_layout_row;
#define RTC_ROW(T, F) {#T, #F, (long)offsetof(T, F)}
#define RTC_SIZE(T) {#T, NULL, (long)sizeof(T)}
#define RTC_CORE_LAYOUT \
    RTC_ROW(rtc_plant, motor_on), RTC_ROW(rtc_plant, lim), RTC_ROW(rtc_plant, decay), \
    RTC_ROW(rtc_plant, mean), RTC_ROW(rtc_plant, tau_m), RTC_ROW(rtc_plant, applied), \
    RTC_ROW(rtc_plant, friction_on), RTC_ROW(rtc_plant, fpos), RTC_ROW(rtc_plant, fneg), \
    RTC_ROW(rtc_plant, qfrc), RTC_ROW(rtc_plant, fric), RTC_ROW(rtc_plant, v_prev), \
    RTC_ROW(rtc_plant, ctrl_prev), RTC_ROW(rtc_plant, started), RTC_ROW(rtc_plant, zeta), \
    RTC_ROW(rtc_plant, gamma), RTC_ROW(rtc_plant, p), RTC_ROW(rtc_plant, eta), RTC_ROW(rtc_plant, dt), \
    RTC_ROW(rtc_plant, qacc), RTC_ROW(rtc_plant, held), RTC_ROW(rtc_plant, anchor), \
    RTC_ROW(rtc_plant, law), RTC_ROW(rtc_plant, lawp), \
    RTC_ROW(rtc_plant, compliant), RTC_ROW(rtc_plant, rq), RTC_ROW(rtc_plant, rv), RTC_ROW(rtc_plant, rinertia), \
    RTC_SIZE(rtc_plant), RTC_FRICTION_LAYOUT, \
    RTC_ROW(rtc_core, step), RTC_ROW(rtc_core, m), RTC_ROW(rtc_core, d), RTC_ROW(rtc_core, qpos), \
    RTC_ROW(rtc_core, qvel), RTC_ROW(rtc_core, ctrl), RTC_ROW(rtc_core, dist), \
    RTC_ROW(rtc_core, ubase), RTC_ROW(rtc_core, refs), RTC_ROW(rtc_core, rows), \
    RTC_ROW(rtc_core, substeps), RTC_ROW(rtc_core, aq), RTC_ROW(rtc_core, av), RTC_ROW(rtc_core, nb), \
    RTC_ROW(rtc_core, bq), RTC_ROW(rtc_core, bv), RTC_ROW(rtc_core, ia), RTC_ROW(rtc_core, ib), \
    RTC_ROW(rtc_core, rate_limit), RTC_ROW(rtc_core, ctrl_limit), RTC_ROW(rtc_core, obs), \
    RTC_ROW(rtc_core, plant), RTC_ROW(rtc_core, mq), RTC_ROW(rtc_core, mv), RTC_ROW(rtc_core, time), \
    RTC_ROW(rtc_core, period), RTC_ROW(rtc_core, k0), RTC_SIZE(rtc_core)

static inline long rtc_layout_lookup(const rtc_layout_row *rows, long n, const char *type, const char *field)
{
    for (long i = 0; i < n; ++i)
        if (strcmp(rows[i].type, type) == 0
            && ((field == NULL && rows[i].field == NULL)
                || (field != NULL && rows[i].field != NULL && strcmp(rows[i].field, field) == 0)))
            return rows[i].offset;
    return -1;
}

#endif
