/*
 * rtc/_loop.c: the closed loop's compiled loops (see rtc/plant/kernel.py and ClosedLoop.path in
 * rtc/simulation/closed_loop.py): the fused linear loop (rtc_fused_chunk), the ServoController with the sensors
 * (rtc_servo_chunk) and the generic loop's per-period bookkeeping (rtc_run_period).
 *
 * A plain C shared library loaded with ctypes; it does not use the Python C API. It
 * never links against MuJoCo or BLAS either: the caller passes mj_step (from the library
 * that the mujoco Python package loaded) and numpy's BLAS dgemv as function pointers, along
 * with the mjModel and mjData addresses and numpy views of qpos, qvel and ctrl.
 *
 * Per control step (one physics step), with z = [x (n); q (2); qd (2); r, rd (4);
 * -dist (2); base controls (4)] and s the fused (n + 6) x (n + 14) matrix:
 *     out = s z;  ctrl = out[n:n+6];  ctrl[1] -= kappa cos(psi + half_dt psi_dot + phi);
 *     x = out[:n];  mj_step(m, d)
 * and every `every` steps a log row is written (arm angles and rates, the four base
 * coordinates, the arm controls and the applied disturbance). Returns RTC_BAD_RATE as soon as a
 * joint rate is non-finite or beyond lim (after writing that state as a last log row), RTC_REFUSED
 * (before stepping) when a control is non-finite or not below ctrl_lim in magnitude (MuJoCo would
 * zero every control), else RTC_OK; *done is the number of control steps completed.
 *
 * The unbalance term is rtc.plant.dynamics.unbalance_hold's (tests check the loop against linear theory).
 * mode 2 is computed torque instead (ct = zeta, gamma, p, eta, kappa, phi, b1, b2 of
 * rtc.plant.dynamics.ArmConstants, then the state: the last rates qd_prev (2) and a started flag):
 * ctrl[0:2] = M(q_m) v + N(q_m, qd_m) + G(q_m) + b qd_m - dist with v = out[n:n+2] and the
 * mid-hold state q_m = q + qd dt/2, qd_m = qd + (qd - qd_prev)/2, the operations of rtc_servo_update's
 * mode 2 below (tests/test_ct.py checks both against python-control's double-integrator loop).
 */
#include "_core.h"

/* The fused loop's arguments (rtc/plant/kernel.py's _Fused mirrors it). */
typedef struct {
    mj_step_fn step;
    const void *m;
    void *d;
    const double *s;            /* the fused (rows x cols) matrix */
    int rows, cols;
    double *z, *out;            /* z = [x; q; qd; r, rd; -dist; base controls]; out = s z */
    const double *ff, *dist;    /* per step: the 10 feed-forward inputs; the 2 disturbances */
    double *qpos, *qvel, *ctrl;
    int n, iq, aq0, aq1, av0, av1;
    int base_qpos[4];
    double kappa, phi, half_dt;
    int mode;                   /* 0: the unbalance term; 2: computed torque (ct) */
    double *ct;                 /* mode 2: 11 doubles (see above) */
    long every, step0, nk;
    double lim, ctrl_lim;
    double *log_q, *log_qd, *log_base, *log_tau, *log_dist;
    long log_i;                 /* in: the next log row; out: the row after the last written */
    long done;                  /* out: the control steps completed */
} rtc_fused;

int rtc_fused_chunk(rtc_fused *f)
{
    mj_step_fn step = f->step;
    const void *m = f->m;
    void *d = f->d;
    const double *s = f->s, *ff = f->ff, *dist = f->dist;
    int rows = f->rows, cols = f->cols, n = f->n, iq = f->iq, mode = f->mode;
    int aq0 = f->aq0, aq1 = f->aq1, av0 = f->av0, av1 = f->av1;
    const int *base_qpos = f->base_qpos;
    double *z = f->z, *out = f->out, *qpos = f->qpos, *qvel = f->qvel, *ctrl = f->ctrl, *ct = f->ct;
    double kappa = f->kappa, phi = f->phi, half_dt = f->half_dt, lim = f->lim, ctrl_lim = f->ctrl_lim;
    long every = f->every, step0 = f->step0, nk = f->nk;
    double *log_q = f->log_q, *log_qd = f->log_qd, *log_base = f->log_base, *log_tau = f->log_tau;
    double *log_dist = f->log_dist;
    long *log_i = &f->log_i, *done = &f->done;
    *done = 0;
    for (long k = 0; k < nk; ++k) {
        z[iq] = qpos[aq0];
        z[iq + 1] = qpos[aq1];
        z[iq + 2] = qvel[av0];
        z[iq + 3] = qvel[av1];
        for (int c = 0; c < 10; ++c) z[iq + 4 + c] = ff[k * 10 + c];
        for (int r = 0; r < rows; ++r) {
            double acc = 0.0;
            const double *row = s + (long)r * cols;
            for (int c = 0; c < cols; ++c) acc += row[c] * z[c];
            out[r] = acc;
        }
        for (int c = 0; c < 6; ++c) ctrl[c] = out[n + c];
        if (mode == 2) {
            /* computed torque at the mid-hold predicted state; out[n:n+2] is v alone here
               (the caller leaves -dist out of those rows). The same operations, in the same
               order, as rtc.control.controllers.ServoController.update (mode 2). */
            double qd0 = z[iq + 2], qd1 = z[iq + 3], tau0, tau1;
            if (ct[10] == 0.0) { ct[8] = qd0; ct[9] = qd1; ct[10] = 1.0; }
            rtc_computed_torque(ct, out[n], out[n + 1], z[iq + 1], qd0, qd1, ct[8], ct[9], half_dt, &tau0, &tau1);
            ctrl[0] = tau0 + z[iq + 8];  /* z[iq + 8:iq + 10] holds -dist */
            ctrl[1] = tau1 + z[iq + 9];
        } else {
            ctrl[1] -= rtc_unbalance(kappa, phi, z[iq + 1], z[iq + 3], half_dt);
        }
        for (int c = 0; c < 6; ++c)
            if (!(fabs(ctrl[c]) < ctrl_lim)) return RTC_REFUSED;
        if (mode == 2) { ct[8] = z[iq + 2]; ct[9] = z[iq + 3]; }  /* the last rates, once applied */
        for (int c = 0; c < n; ++c) z[c] = out[c];
        step(m, d);
        *done = k + 1;
        int bad = !(qvel[av0] > -lim && qvel[av0] < lim && qvel[av1] > -lim && qvel[av1] < lim);
        if (bad || (step0 + k + 1) % every == 0) {
            long i = *log_i;
            log_q[i * 2] = qpos[aq0];
            log_q[i * 2 + 1] = qpos[aq1];
            log_qd[i * 2] = qvel[av0];
            log_qd[i * 2 + 1] = qvel[av1];
            for (int c = 0; c < 4; ++c) log_base[i * 4 + c] = qpos[base_qpos[c]];
            for (int c = 0; c < 2; ++c) {
                log_dist[i * 2 + c] = dist[k * 2 + c];
                log_tau[i * 2 + c] = ctrl[c] + dist[k * 2 + c];  /* the controller's torque */
            }
            *log_i = i + 1;
            if (bad) return RTC_BAD_RATE;  /* off the log grid, the caller sets this row's time */
        }
    }
    return RTC_OK;
}


/* rtc_unbalance of rtc/_core.h for Python (rtc.plant.dynamics.unbalance_hold): the one formula. */
double rtc_unbalance_hold(double kappa, double phi, double psi, double psi_dot, double half_dt)
{
    return -rtc_unbalance(kappa, phi, psi, psi_dot, half_dt);
}


/* The name of a status (rtc.plant.kernel.Status checks its values against these at load). */
const char *rtc_status_name(int status)
{
    return rtc_status_text(status);
}


/* The shared step of rtc/_core.h, exported for rtc/plant/kernel.py (CompiledStep). */
int rtc_core_apply(const rtc_core *c, double tau0, double tau1, long row)
{
    return rtc_core_step(c, tau0, tau1, row);
}


/*
 * The closed loop's per-period bookkeeping (rtc/simulation/closed_loop.py's generic loop), compiled: after the
 * controller's torque is known, one control period of the shared step (rtc_core_step), then
 * the loop's bookkeeping, in this order (there is no Python copy of it): the rate check, the log row on the log
 * grid (q, qd, the nb base coordinates, the last physics step's disturbance, ctrl + dist as
 * the torque; with motors that is the applied torque and the command is logged as tau), and
 * at a log row the clock check of rtc.simulation.stepping.StepCore.state_ok. Statuses, each returned as
 * soon as it happens: RTC_REFUSED the torque was refused (nothing applied); RTC_BAD_RATE a rate
 * non-finite or beyond the limit (that state logged as a row off the grid); RTC_CLOCK the clock
 * check failed at a log row (the row logged). `row` counts the chunk's periods; q_next / qd_next, when set, get
 * the measured joints' state (rtc_core's mq, mv) after each period at row + 1 (what the next controller call reads).
 */
typedef struct {
    rtc_core *core;
    const double *time;         /* &mjData.time */
    double control_dt, half_step;
    long every, k0, row, log_i;
    double *log_q, *log_qd, *log_base, *log_tau, *log_dist, *log_applied;  /* applied: NULL w/o motors */
    double *q_next, *qd_next;   /* (rows + 1, 2) each, or NULL */
} rtc_run;

static inline int rtc_period(rtc_run *r, double tau0, double tau1)
{
    rtc_core *c = r->core;
    long row = r->row;
    int st = rtc_core_step(c, tau0, tau1, row);
    if (st == RTC_REFUSED) return RTC_REFUSED;
    r->row = row + 1;
    const double *qpos = c->qpos, *qvel = c->qvel;
    if (r->q_next) {
        double *q = r->q_next + 2 * (row + 1), *qd = r->qd_next + 2 * (row + 1);
        q[0] = qpos[c->mq[0]]; q[1] = qpos[c->mq[1]];  /* what the controller measures */
        qd[0] = qvel[c->mv[0]]; qd[1] = qvel[c->mv[1]];
    }
    int grid = (r->k0 + row + 1) % r->every == 0;
    if (st != RTC_BAD_RATE && !grid) return RTC_OK;
    long i = r->log_i, j = (row + 1) * c->substeps - 1;
    int nb = c->nb;
    r->log_q[2 * i] = qpos[c->aq[0]]; r->log_q[2 * i + 1] = qpos[c->aq[1]];
    r->log_qd[2 * i] = qvel[c->av[0]]; r->log_qd[2 * i + 1] = qvel[c->av[1]];
    for (int b = 0; b < nb; ++b) r->log_base[nb * i + b] = qpos[c->bq[b]];
    for (int a = 0; a < 2; ++a) {
        double dj = c->dist[2 * j + a];
        r->log_dist[2 * i + a] = dj;
        r->log_tau[2 * i + a] = c->ctrl[c->ia[a]] + dj;
    }
    if (r->log_applied) {
        r->log_applied[2 * i] = r->log_tau[2 * i]; r->log_applied[2 * i + 1] = r->log_tau[2 * i + 1];
        r->log_tau[2 * i] = tau0; r->log_tau[2 * i + 1] = tau1;
    }
    r->log_i = i + 1;
    if (st == RTC_BAD_RATE) return RTC_BAD_RATE;
    double t = (double)(r->k0 + row + 1) * r->control_dt;
    return rtc_clock_ok(r->time, t, r->half_step) ? RTC_OK : RTC_CLOCK;
}

/* One period of the generic loop: the torque of the Python controller, applied and booked. */
int rtc_run_period(rtc_run *r, double tau0, double tau1)
{
    return rtc_period(r, tau0, tau1);
}


/*
 * The joint sensors and rtc.control.controllers.ServoController.update, compiled: their one
 * implementation (JointSensors calls rtc_measure through rtc.plant.kernel.SensorKernel, ServoController.update
 * calls rtc_servo_update through rtc_servo_step and rtc.plant.kernel.ServoUpdate). The linear core's
 * product is numpy's own dot: the BLAS dgemv numpy calls (rtc/plant/kernel.py binds it and checks it
 * against np.dot), on the controller's own buffers z = [x; e], y = [u; x+], so its state is the controller's.
 */
typedef void (*rtc_dgemv64)(int order, int trans, long m, long n, double alpha, const double *a,
                            long lda, const double *x, long incx, double beta, double *y, long incy);

typedef struct {
    /* sensors (on = 0: the controller reads the true state) */
    int sensors_on, quantise, noisy, rate_kind, started;
    double res[2], off[2], T, a, alpha, beta;  /* off: the count phase, in counts */
    const double *noise;        /* this chunk's noise rows (2 each) */
    long noise_i, ring_n, ring_pos;
    double *ring;               /* ring_n = latency + 1 samples (2 each) */
    double prev[2], v[2], qhat[2];
    /* controller */
    rtc_dgemv64 gemv;
    long m;                     /* n + 2 */
    const double *M;
    double *z, *y, *e, *tau;    /* the controller's buffers */
    int mode, has_kv, feedforward, ct_started, has_ff, fc_on, fc_ref, limit_on;
    double kv[2], kappa, phi, half_dt, zeta, gamma, p, eta, b[2], qd_prev[2], ff[2];
    double fc_b[2], fc_pos[2], fc_neg[2], fc_band, limit[2];
    const double *aw;           /* (n, 2) anti-windup gain, or NULL */
    int defl_on;                /* the gears' gravity deflection compensated (two-mass drives): */
    double defl_k[2];           /* the drives' stiffness k [N m/rad] (rtc.plant.compliance) */
} rtc_servo;

static inline double rtc_sample(rtc_servo *s, int i, double q)
{
    double y = s->quantise ? floor(q / s->res[i] + s->off[i]) * s->res[i] : q;
    return s->noisy ? y + s->noise[2 * s->noise_i + i] : y;
}

/* JointSensors.measure: the controller's angles y and rates v from the true angles q. */
static inline void rtc_measure(rtc_servo *s, const double *q, double *y, double *v)
{
    if (!s->started) {
        s->started = 1;
        const double *f = s->ring + 2 * s->ring_pos;
        y[0] = f[0]; y[1] = f[1]; v[0] = s->v[0]; v[1] = s->v[1];
        return;
    }
    double *slot = s->ring + 2 * s->ring_pos;  /* the oldest sample makes room for the newest */
    slot[0] = rtc_sample(s, 0, q[0]);
    slot[1] = rtc_sample(s, 1, q[1]);
    if (s->noisy) s->noise_i += 1;
    s->ring_pos = (s->ring_pos + 1) % s->ring_n;
    const double *d = s->ring + 2 * s->ring_pos;  /* now the oldest: latency periods ago */
    double T = s->T;
    for (int i = 0; i < 2; ++i) {
        double yi = d[i];
        if (s->rate_kind == 0) {
            s->v[i] = (yi - s->prev[i]) / T;
        } else if (s->rate_kind == 1) {
            s->v[i] = s->v[i] + s->a * ((yi - s->prev[i]) / T - s->v[i]);
        } else {
            double pred = s->qhat[i] + T * s->v[i];
            double res = yi - pred;
            s->qhat[i] = pred + s->alpha * res;
            s->v[i] = s->v[i] + (s->beta / T) * res;
        }
        s->prev[i] = yi;
        y[i] = yi;
        v[i] = s->v[i];
    }
}

/* The joint sensors of a Python controller (rtc.plant.sensors.JointSensors) run here too: the
 * first sample (quantised, plus this period's noise row) and then rtc_measure once per period. */
void rtc_sensors_first(rtc_servo *s, const double *q, double *y)
{
    y[0] = rtc_sample(s, 0, q[0]);
    y[1] = rtc_sample(s, 1, q[1]);
    if (s->noisy) s->noise_i += 1;
}

void rtc_sensors_measure(rtc_servo *s, const double *q, double *y, double *v)
{
    rtc_measure(s, q, y, v);
}

static inline double rtc_pymax(double a, double b) { return b > a ? b : a; }  /* Python's max(a, b) */
static inline double rtc_pymin(double a, double b) { return b < a ? b : a; }

/*
 * ServoController.update(t, q, qd, r, rd, rdd) into s->tau: the one implementation of the
 * controller's step (rtc.control.controllers.ServoController.update calls it through
 * rtc_servo_step, the "servo" loop below inline). rd or rdd NULL: not given (the velocity term
 * is then -Kv qd, no feed-forward, and the friction compensation uses the measured rate).
 *
 * The linear core u = C x + D e, x+ = A x + B e is the stacked product y = M z on the
 * controller's own buffers z = [x; e], y = [u; x+]: through numpy's own BLAS dgemv when
 * rtc/plant/kernel.py bound it (so np.dot's floats), else a plain row-by-row sum.
 */
static inline void rtc_servo_update(rtc_servo *s, const double *q, const double *qd, const double *r,
                                    const double *rd, const double *rdd)
{
    long n = s->m - 2, m = s->m;
    double *z = s->z, *y = s->y, *tau = s->tau;
    double rm[2], rdm[2];
    if (s->defl_on) {
        /* the motor-side reference of a compliant drive (De Luca, Siciliano & Zollo, Automatica 41(10),
           2005): the link at r needs the rotor at r + K^-1 g(r), g(r) the hold torque at the reference
           (the shoulder's -kappa cos(r + phi)); its rate follows (rd + K^-1 dg/dq rd) */
        double r1 = r[1];
        rm[0] = r[0];
        rm[1] = r1 - rtc_unbalance(s->kappa, s->phi, r1, 0.0, 0.0) / s->defl_k[1];
        r = rm;
        if (rd) {
            rdm[0] = rd[0];
            rdm[1] = rd[1] + s->kappa * sin(r1 + s->phi) * rd[1] / s->defl_k[1];
            rd = rdm;
        }
    }
    s->e[0] = r[0] - q[0];
    s->e[1] = r[1] - q[1];
    z[n] = s->e[0];
    z[n + 1] = s->e[1];
    if (s->gemv) {
        s->gemv(101, 111, m, m, 1.0, s->M, m, z, 1, 0.0, y, 1);  /* row-major, no transpose */
    } else {
        for (long i = 0; i < m; ++i) {
            double acc = 0.0;
            for (long j = 0; j < m; ++j) acc += s->M[i * m + j] * z[j];
            y[i] = acc;
        }
    }
    for (long i = 0; i < n; ++i) z[i] = y[2 + i];
    double v0 = y[0], v1 = y[1];
    if (s->has_kv) {
        if (rd) {
            v0 += s->kv[0] * (rd[0] - qd[0]);
            v1 += s->kv[1] * (rd[1] - qd[1]);
        } else {  /* rd = 0: velocity feedback */
            v0 -= s->kv[0] * qd[0];
            v1 -= s->kv[1] * qd[1];
        }
    }
    if (s->mode == 1) {
        tau[0] = v0;
        tau[1] = v1 - rtc_unbalance(s->kappa, s->phi, q[1], qd[1], s->half_dt);
    } else if (s->mode == 2) {
        if (s->feedforward && rdd) { v0 += rdd[0]; v1 += rdd[1]; }
        double qd0 = qd[0], qd1 = qd[1];
        if (!s->ct_started) { s->qd_prev[0] = qd0; s->qd_prev[1] = qd1; s->ct_started = 1; }
        const double m[8] = {s->zeta, s->gamma, s->p, s->eta, s->kappa, s->phi, s->b[0], s->b[1]};
        rtc_computed_torque(m, v0, v1, q[1], qd0, qd1, s->qd_prev[0], s->qd_prev[1], s->half_dt, &tau[0], &tau[1]);
        s->qd_prev[0] = qd0; s->qd_prev[1] = qd1;
    } else {
        tau[0] = v0;
        tau[1] = v1;
    }
    if (s->has_ff) { tau[0] += s->ff[0]; tau[1] += s->ff[1]; }
    if (s->fc_on) {
        const double *w = s->fc_ref && rd ? rd : qd;
        for (int j = 0; j < 2; ++j) {
            double vj = w[j];
            double x = tanh(vj / s->fc_band);
            tau[j] += s->fc_b[j] * vj + (vj >= 0.0 ? s->fc_pos[j] : s->fc_neg[j]) * x;
        }
    }
    if (s->limit_on) {
        double l0 = s->limit[0], l1 = s->limit[1];
        double d0 = rtc_pymin(rtc_pymax(tau[0], -l0), l0) - tau[0];
        double d1 = rtc_pymin(rtc_pymax(tau[1], -l1), l1) - tau[1];
        if (d0 == 0.0 && d1 == 0.0) return;
        tau[0] += d0;
        tau[1] += d1;
        if (!s->aw) return;
        if (s->mode == 2) {
            d0 /= rtc_m11(s->zeta, s->gamma, s->p, q[1] + s->half_dt * qd[1]);
            d1 /= s->eta;
        }
        for (long i = 0; i < n; ++i) z[i] += s->aw[2 * i] * d0 + s->aw[2 * i + 1] * d1;
    }
}

/*
 * ServoController.update's entry point from Python (rtc.plant.kernel.ServoUpdate): the
 * controller's rtc_servo and this call's inputs in one structure; tau lands in servo->tau.
 */
typedef struct {
    rtc_servo *servo;
    double x[10];               /* q (2), qd (2), r (2), rd (2), rdd (2) */
    int has_rd, has_rdd;        /* 0: that input was not given (None) */
} rtc_servo_call;

void rtc_servo_step(rtc_servo_call *c)
{
    const double *x = c->x;
    rtc_servo_update(c->servo, x, x + 2, x + 4, c->has_rd ? x + 6 : NULL, c->has_rdd ? x + 8 : NULL);
}

/*
 * Periods [k, nk) of a chunk (refs from the core's tables): measure, ServoController.update,
 * then rtc_period. Returns rtc_period's status (RTC_OK when the chunk is done), or RTC_TABLE_REFUSED when period
 * `stop` is reached (its torque computed in s->tau, not applied: the caller raises). *done:
 * the periods of the chunk completed (the torque of a refused period is in s->tau).
 */
int rtc_servo_chunk(rtc_run *r, rtc_servo *s, long k, long nk, long stop, long *done)
{
    rtc_core *c = r->core;
    double q[2], y[2], v[2];
    for (; k < nk; ++k) {
        q[0] = c->qpos[c->mq[0]]; q[1] = c->qpos[c->mq[1]];  /* the measured joints (rtc_core's mq, mv) */
        if (s->sensors_on) {
            rtc_measure(s, q, y, v);
        } else {
            y[0] = q[0]; y[1] = q[1];
            v[0] = c->qvel[c->mv[0]]; v[1] = c->qvel[c->mv[1]];
        }
        const double *ref = c->refs + 6 * k;
        rtc_servo_update(s, y, v, ref, ref + 2, ref + 4);
        if (k == stop) { *done = k; return RTC_TABLE_REFUSED; }
        r->row = k;
        int st = rtc_period(r, s->tau[0], s->tau[1]);
        if (st != RTC_OK) { *done = st == RTC_REFUSED ? k : k + 1; return st; }
    }
    *done = nk;
    return RTC_OK;
}


/* The layouts of rtc/_core.h's and this file's structures (rtc/plant/kernel.py checks its mirrors). */
static const rtc_layout_row rtc_layout_rows[] = {
    RTC_CORE_LAYOUT,
    RTC_ROW(rtc_fused, step), RTC_ROW(rtc_fused, m), RTC_ROW(rtc_fused, d), RTC_ROW(rtc_fused, s),
    RTC_ROW(rtc_fused, rows), RTC_ROW(rtc_fused, cols), RTC_ROW(rtc_fused, z), RTC_ROW(rtc_fused, out),
    RTC_ROW(rtc_fused, ff), RTC_ROW(rtc_fused, dist), RTC_ROW(rtc_fused, qpos), RTC_ROW(rtc_fused, qvel),
    RTC_ROW(rtc_fused, ctrl), RTC_ROW(rtc_fused, n), RTC_ROW(rtc_fused, iq), RTC_ROW(rtc_fused, aq0),
    RTC_ROW(rtc_fused, aq1), RTC_ROW(rtc_fused, av0), RTC_ROW(rtc_fused, av1), RTC_ROW(rtc_fused, base_qpos),
    RTC_ROW(rtc_fused, kappa), RTC_ROW(rtc_fused, phi), RTC_ROW(rtc_fused, half_dt), RTC_ROW(rtc_fused, mode),
    RTC_ROW(rtc_fused, ct), RTC_ROW(rtc_fused, every), RTC_ROW(rtc_fused, step0), RTC_ROW(rtc_fused, nk),
    RTC_ROW(rtc_fused, lim), RTC_ROW(rtc_fused, ctrl_lim), RTC_ROW(rtc_fused, log_q),
    RTC_ROW(rtc_fused, log_qd), RTC_ROW(rtc_fused, log_base), RTC_ROW(rtc_fused, log_tau),
    RTC_ROW(rtc_fused, log_dist), RTC_ROW(rtc_fused, log_i), RTC_ROW(rtc_fused, done), RTC_SIZE(rtc_fused),
    RTC_ROW(rtc_run, core), RTC_ROW(rtc_run, time), RTC_ROW(rtc_run, control_dt),
    RTC_ROW(rtc_run, half_step), RTC_ROW(rtc_run, every), RTC_ROW(rtc_run, k0), RTC_ROW(rtc_run, row),
    RTC_ROW(rtc_run, log_i), RTC_ROW(rtc_run, log_q), RTC_ROW(rtc_run, log_qd),
    RTC_ROW(rtc_run, log_base), RTC_ROW(rtc_run, log_tau), RTC_ROW(rtc_run, log_dist),
    RTC_ROW(rtc_run, log_applied), RTC_ROW(rtc_run, q_next), RTC_ROW(rtc_run, qd_next), RTC_SIZE(rtc_run),
    RTC_ROW(rtc_servo, sensors_on), RTC_ROW(rtc_servo, quantise), RTC_ROW(rtc_servo, noisy),
    RTC_ROW(rtc_servo, rate_kind), RTC_ROW(rtc_servo, started), RTC_ROW(rtc_servo, res), RTC_ROW(rtc_servo, off),
    RTC_ROW(rtc_servo, T), RTC_ROW(rtc_servo, a), RTC_ROW(rtc_servo, alpha), RTC_ROW(rtc_servo, beta),
    RTC_ROW(rtc_servo, noise), RTC_ROW(rtc_servo, noise_i), RTC_ROW(rtc_servo, ring_n),
    RTC_ROW(rtc_servo, ring_pos), RTC_ROW(rtc_servo, ring), RTC_ROW(rtc_servo, prev),
    RTC_ROW(rtc_servo, v), RTC_ROW(rtc_servo, qhat), RTC_ROW(rtc_servo, gemv), RTC_ROW(rtc_servo, m),
    RTC_ROW(rtc_servo, M), RTC_ROW(rtc_servo, z), RTC_ROW(rtc_servo, y), RTC_ROW(rtc_servo, e),
    RTC_ROW(rtc_servo, tau), RTC_ROW(rtc_servo, mode), RTC_ROW(rtc_servo, has_kv),
    RTC_ROW(rtc_servo, feedforward), RTC_ROW(rtc_servo, ct_started), RTC_ROW(rtc_servo, has_ff),
    RTC_ROW(rtc_servo, fc_on), RTC_ROW(rtc_servo, fc_ref), RTC_ROW(rtc_servo, limit_on),
    RTC_ROW(rtc_servo, kv), RTC_ROW(rtc_servo, kappa), RTC_ROW(rtc_servo, phi),
    RTC_ROW(rtc_servo, half_dt), RTC_ROW(rtc_servo, zeta), RTC_ROW(rtc_servo, gamma),
    RTC_ROW(rtc_servo, p), RTC_ROW(rtc_servo, eta), RTC_ROW(rtc_servo, b), RTC_ROW(rtc_servo, qd_prev),
    RTC_ROW(rtc_servo, ff), RTC_ROW(rtc_servo, fc_b), RTC_ROW(rtc_servo, fc_pos),
    RTC_ROW(rtc_servo, fc_neg), RTC_ROW(rtc_servo, fc_band), RTC_ROW(rtc_servo, limit),
    RTC_ROW(rtc_servo, aw), RTC_ROW(rtc_servo, defl_on), RTC_ROW(rtc_servo, defl_k), RTC_SIZE(rtc_servo),
    RTC_ROW(rtc_servo_call, servo), RTC_ROW(rtc_servo_call, x), RTC_ROW(rtc_servo_call, has_rd),
    RTC_ROW(rtc_servo_call, has_rdd), RTC_SIZE(rtc_servo_call)
};

/* The offset of `field` in `type` (field NULL: its size), or -1 where the row is missing. */
long rtc_layout(const char *type, const char *field)
{
    return rtc_layout_lookup(rtc_layout_rows, sizeof rtc_layout_rows / sizeof rtc_layout_rows[0], type, field);
}

/* The friction laws' rows (rtc.plant.friction.laws reads them): law i, or NULL past the last. */
const rtc_friction_law *rtc_friction_law_info(int i)
{
    return i >= 0 && i < RTC_LAW_COUNT ? &rtc_friction_laws[i] : NULL;
}

/* The bounds of law `law` with its parameters p at rate v [rad/s]: out[0] against positive motion,
   out[1] against negative (rtc.plant.friction.FrictionSpec.bounds). */
void rtc_friction_bound(int law, const double *p, double cpos, double cneg, double v, double *out)
{
    if (law < 0 || law >= RTC_LAW_COUNT) { out[0] = out[1] = NAN; return; }
    rtc_friction_bounds(law, p, cpos, cneg, v, &out[0], &out[1]);
}

/* RTC_FRICTION_PARAMS: the room for a law's parameters in rtc_friction_law (Python's mirror reads it). */
int rtc_friction_params(void)
{
    return RTC_FRICTION_PARAMS;
}
