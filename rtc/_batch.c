/*
 * rtc/_batch.c: the shared step (rtc/_core.h) for a batch of environments in one call, split
 * across threads (the caller, a ctypes call, has released the GIL). Used by the native vector
 * env (rtc/envs/vector.py). Each env has its own mjData, so the steps are independent; every env
 * gets exactly the operations of rtc_core_apply in rtc/_loop.c.
 *
 * rtc_vec_step: one whole step of the vector env (see rtc_vec below): the action check and
 * mapping, the saturation, the physics of every arm, the time check, observations, rewards,
 * flags and the autoreset bookkeeping; it leaves to Python only the envs it marks in `python`
 * (an autoreset, a chunk edge of the tables, a refused table entry, a divergence).
 *
 * Threads: a persistent pool of its own (pthreads, see "the pool"): the caller's thread and
 * the workers claim arms one at a time, so a worker that gets no core (a loaded machine) leaves
 * its arms to the caller instead of stalling the step, as OpenMP's static split did. Between
 * steps the workers spin for `spin` polls, then sleep on a condition variable.
 */
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <string.h>
#include <time.h>

#include "_core.h"

#define RTC_PERIOD 256  /* steps timed per choice, */
#define RTC_TRY 64      /* and per retry of the other */
#define RTC_EXPLORE 8   /* every 8th period tries the other choice, */
#define RTC_EXPLORE_MAX 128  /* up to every 128th while it keeps losing */
#define RTC_WARM 4

/*
 * The vector env's state, shared with numpy arrays of rtc/envs/vector.py (field order and types
 * must match its ctypes mirror, _Vec). Per env i: act[2i..] the action as given; tau[2i..] the
 * torque applied [N m]; k control steps since reset; k0 first step of the loaded tables;
 * bad_row the first table row refused (or a huge number); steps this episode's steps; pending
 * 1: the episode ended last step (autoreset now); obs (n, obs_size) and reward the outputs;
 * t = k dt [s]; term, trunc the flags; python 1: Python finishes this env's step; status
 * rtc_core_step's, -1 where not stepped here.
 */
typedef struct {
    long n;
    int mode;               /* 0: torques [N m]; 1: normalized, times scale */
    int obs_size;           /* 16 (4 base joints) or 20 (6) */
    double scale[2], lo[2], hi[2];
    double dt;
    long nk;                /* control steps per table chunk */
    long max_steps;         /* <= 0: no truncation */
    rtc_core *const *cores;
    const double *act;
    double *tau;
    long *k, *k0, *bad_row, *steps;
    unsigned char *pending, *python, *term, *trunc;
    int *status;
    double *obs, *reward, *t;
    long *idx;              /* scratch: the envs stepped here */
    /* threads: see tune() */
    int threads;            /* 1: the caller's thread only; > 1: the pool too */
    int adaptive;           /* 1: choose between the caller alone and the pool by timing steps */
    int use_pool;           /* the current choice */
    int warm;               /* steps not timed after a switch (the workers wake) */
    int exploring, every;   /* this period tries the other choice; periods between tries */
    long periods, start_ns, count;
    double est[2];          /* mean time in this call [ns], the caller alone (0) and the pool (1) */
    double sum;             /* this period's time in this call [ns] */
} rtc_vec;

/* ---------------------------------------------------------------- the pool */

/*
 * A job is the list v->idx[0..m) of arms to step. Its state is one atomic word: the job's
 * generation (32 bits), m (16 bits) and the next arm to claim (16 bits). Every thread, the
 * caller's included, claims arms one at a time by compare-and-swap on that word, so a claim
 * is valid only within the generation it read, and the caller does every arm no worker has
 * claimed: a worker that has no core (a loaded machine) costs nothing but the caller's time.
 * The caller returns once `done` counts m arms; it posts the next job only then, so a worker
 * that claimed an arm reads the job it claimed from.
 */
#define RTC_MAX_WORKERS 63
#define RTC_MAX_ARMS 0xffff

typedef struct {
    pthread_mutex_t mu;     /* with cv: the sleeping workers */
    pthread_cond_t cv;
    pthread_mutex_t run;    /* held by the step that uses the pool (or while it grows) */
    int nworkers, atfork;
    long spin;
    _Atomic unsigned long long word;  /* generation << 32 | m << 16 | next */
    atomic_long done;       /* arms of the current job finished */
    atomic_int sleeping;
    rtc_vec *job;
    pthread_t th[RTC_MAX_WORKERS];
    unsigned start_gen[RTC_MAX_WORKERS];
} rtc_pool;

static rtc_pool pool = {.mu = PTHREAD_MUTEX_INITIALIZER, .cv = PTHREAD_COND_INITIALIZER,
                        .run = PTHREAD_MUTEX_INITIALIZER};

static inline void cpu_relax(void)
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

static inline unsigned gen_of(unsigned long long w) { return (unsigned)(w >> 32); }

static atomic_long stat_worker_arms, stat_caller_arms, stat_jobs;  /* see rtc_pool_stats */

/* Claim and step arms of generation g until none is left. */
static void claim(unsigned g, int caller)
{
    unsigned long long w = atomic_load(&pool.word);
    while (gen_of(w) == g && (w & 0xffff) < ((w >> 16) & 0xffff)) {
        if (!atomic_compare_exchange_weak(&pool.word, &w, w + 1)) continue;  /* w reloaded */
        rtc_vec *v = pool.job;
        long i = v->idx[w & 0xffff];
        v->status[i] = rtc_core_step(v->cores[i], v->tau[2 * i], v->tau[2 * i + 1], v->k[i] - v->k0[i]);
        atomic_fetch_add(&pool.done, 1);
        atomic_fetch_add(caller ? &stat_caller_arms : &stat_worker_arms, 1);
        w = atomic_load(&pool.word);
    }
}

static void *worker(void *arg)
{
    unsigned seen = pool.start_gen[(long)arg];
    for (;;) {
        unsigned g = gen_of(atomic_load(&pool.word));
        for (long s = 0; g == seen && s < pool.spin; ++s) {
            cpu_relax();
            g = gen_of(atomic_load(&pool.word));
        }
        if (g == seen) {  /* no job within the spin: sleep until one comes */
            pthread_mutex_lock(&pool.mu);
            atomic_fetch_add(&pool.sleeping, 1);
            while ((g = gen_of(atomic_load(&pool.word))) == seen)
                pthread_cond_wait(&pool.cv, &pool.mu);
            atomic_fetch_sub(&pool.sleeping, 1);
            pthread_mutex_unlock(&pool.mu);
        }
        seen = g;
        claim(g, 0);
    }
    return NULL;  /* not reached: the workers live as long as the process */
}

static void pool_after_fork(void)
{
    /* a forked child has none of the workers: start afresh (a later reset starts new ones) */
    pthread_mutex_init(&pool.mu, NULL);
    pthread_cond_init(&pool.cv, NULL);
    pthread_mutex_init(&pool.run, NULL);
    pool.nworkers = 0;
    atomic_store(&pool.sleeping, 0);
}

/* Have at least nworkers threads, polling `spin` times for a job before they sleep. */
int rtc_pool_start(int nworkers, long spin)
{
    if (nworkers < 0 || nworkers > RTC_MAX_WORKERS || spin < 0) return -1;
    if (pthread_mutex_trylock(&pool.run) != 0) return -3;  /* a step is running: try later */
    int rc = 0;
    pool.spin = spin;
    if (!pool.atfork) pool.atfork = pthread_atfork(NULL, NULL, pool_after_fork) == 0;
    for (int w = pool.nworkers; w < nworkers; ++w) {
        pool.start_gen[w] = gen_of(atomic_load(&pool.word));  /* the jobs it has seen: all so far */
        if (pthread_create(&pool.th[w], NULL, worker, (void *)(long)w) != 0) {
            rc = -2;
            break;
        }
        pool.nworkers = w + 1;
    }
    pthread_mutex_unlock(&pool.run);
    return rc;
}

int rtc_pool_workers(void) { return pool.nworkers; }

/* Counters since the start: jobs run on the pool, arms the caller stepped, arms workers stepped. */
void rtc_pool_stats(long *out)
{
    out[0] = atomic_load(&stat_jobs);
    out[1] = atomic_load(&stat_caller_arms);
    out[2] = atomic_load(&stat_worker_arms);
}

/* Step the m arms of v->idx: on the caller's thread and, with threads > 1, any worker that
 * claims some (on the caller's alone while another step holds the pool). */
static void run_parallel(rtc_vec *v, long m, int threads)
{
    if (threads <= 1 || m <= 1 || m > RTC_MAX_ARMS || pool.nworkers == 0
            || pthread_mutex_trylock(&pool.run) != 0) {
        for (long j = 0; j < m; ++j) {
            long i = v->idx[j];
            v->status[i] = rtc_core_step(v->cores[i], v->tau[2 * i], v->tau[2 * i + 1], v->k[i] - v->k0[i]);
        }
        return;
    }
    pool.job = v;
    atomic_store(&pool.done, 0);
    unsigned g = gen_of(atomic_load(&pool.word)) + 1;
    atomic_store(&pool.word, (unsigned long long)g << 32 | (unsigned long long)m << 16);
    if (atomic_load(&pool.sleeping) > 0) {
        pthread_mutex_lock(&pool.mu);
        pthread_cond_broadcast(&pool.cv);
        pthread_mutex_unlock(&pool.mu);
    }
    claim(g, 1);
    atomic_fetch_add(&stat_jobs, 1);
    for (long s = 0; atomic_load(&pool.done) < m; ++s) {  /* arms a worker claimed: wait */
        if (s < 2000) cpu_relax();
        else sched_yield();  /* the worker was preempted: let it have our core */
    }
    pthread_mutex_unlock(&pool.run);
}

/* ---------------------------------------------------------------- the vector step */

static inline double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/*
 * The threads' choice, by measurement: the time spent in this call (the arms' physics and the
 * threads' waits, not the caller's own time between steps) is summed over RTC_PERIOD steps with
 * the caller's thread alone and with the pool; the lower mean wins, and every `every`-th period
 * the other is retried for RTC_TRY steps (8, doubled up to 128 each time it loses again), so the choice
 * follows the machine's load at a cost of a few per cent. The mean, not the median: on a
 * loaded machine a worker preempted in the middle of an arm stalls a step for a time slice,
 * rarely but for milliseconds. On an idle 2-core machine the pool nearly halves a 2-arm step;
 * with the other core busy it costs more than it gives (README, "Speed and memory").
 */
static inline long now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1000000000L + ts.tv_nsec;
}

static void tune(rtc_vec *v, long end)
{
    if (v->warm > 0) {
        --v->warm;
        return;
    }
    v->sum += (double)(end - v->start_ns);
    if (++v->count < (v->exploring ? RTC_TRY : RTC_PERIOD)) return;
    int cur = v->use_pool, next = cur;
    v->est[cur] = v->sum / (double)v->count;
    v->sum = 0.0;
    v->count = 0;
    if (v->every < RTC_EXPLORE) v->every = RTC_EXPLORE;
    if (v->exploring) {  /* this period tried `cur`: keep it if faster, else go back and wait longer */
        v->exploring = 0;
        if (v->est[cur] <= v->est[!cur]) v->every = RTC_EXPLORE;
        else {
            next = !cur;
            if (v->every < RTC_EXPLORE_MAX) v->every *= 2;
        }
    } else if (v->est[!cur] == 0.0 || ++v->periods >= v->every || v->est[!cur] < v->est[cur]) {
        next = !cur;
        v->exploring = 1;
        v->periods = 0;
    }
    if (next != cur) v->warm = RTC_WARM;
    v->use_pool = next;
}

/*
 * One step of the vector env (threads: v->threads, chosen by tune() when v->adaptive).
 * Returns -1 (nothing done) when an action is not finite, else the number of envs left to
 * Python (python[i] = 1): pending autoresets, steps at a chunk edge or a refused table entry
 * (not stepped here), and stepped envs whose status is not 0 or whose clock jumped (MuJoCo
 * reset the state): for those k has advanced and obs, reward, steps, the flags are not written.
 */
int rtc_vec_step(rtc_vec *v)
{
    long n = v->n, m = 0;
    const double *a = v->act;
    for (long j = 0; j < 2 * n; ++j)
        if (!isfinite(a[j])) return -1;
    for (long i = 0; i < n; ++i) {
        v->python[i] = 0;
        v->status[i] = RTC_NOT_STEPPED;
        if (v->pending[i]) {
            v->python[i] = 1;
            continue;
        }
        long row = v->k[i] - v->k0[i];
        if (row + 1 >= v->nk || row + 1 > v->bad_row[i]) {
            v->python[i] = 1;
            continue;
        }
        double a0 = a[2 * i], a1 = a[2 * i + 1];
        if (v->mode == 1) {
            a0 *= v->scale[0];
            a1 *= v->scale[1];
        }
        v->tau[2 * i] = clip(a0, v->lo[0], v->hi[0]);
        v->tau[2 * i + 1] = clip(a1, v->lo[1], v->hi[1]);
        v->idx[m++] = i;
    }
    int threads = v->threads, tuning = threads > 1 && v->adaptive;
    if (tuning) {
        v->start_ns = now_ns();
        if (!v->use_pool) threads = 1;
    }
    run_parallel(v, m, threads);
    int left = 0, os = v->obs_size;
    for (long j = 0; j < m; ++j) {
        long i = v->idx[j];
        rtc_core *c = v->cores[i];
        long k = ++v->k[i];
        double t = (double)k * v->dt;
        if (v->status[i] != RTC_OK) {  /* RTC_CLOCK among them: the env's cores check the clock */
            v->python[i] = 1;
            continue;
        }
        memcpy(v->obs + i * os, c->obs, (size_t)os * sizeof(double));
        v->reward[i] = c->obs[os];
        v->t[i] = t;
        v->term[i] = 0;
        long s = ++v->steps[i];
        v->trunc[i] = v->pending[i] = v->max_steps > 0 && s >= v->max_steps;
    }
    for (long i = 0; i < n; ++i) left += v->python[i];
    if (tuning) tune(v, now_ns());
    return left;
}


/* The layouts of rtc/_core.h's structures and rtc_vec (rtc/envs/vector.py checks its mirrors). */
static const rtc_layout_row rtc_layout_rows[] = {
    RTC_CORE_LAYOUT,
    RTC_ROW(rtc_vec, n), RTC_ROW(rtc_vec, mode), RTC_ROW(rtc_vec, obs_size), RTC_ROW(rtc_vec, scale),
    RTC_ROW(rtc_vec, lo), RTC_ROW(rtc_vec, hi), RTC_ROW(rtc_vec, dt),
    RTC_ROW(rtc_vec, nk), RTC_ROW(rtc_vec, max_steps),
    RTC_ROW(rtc_vec, cores), RTC_ROW(rtc_vec, act), RTC_ROW(rtc_vec, tau), RTC_ROW(rtc_vec, k),
    RTC_ROW(rtc_vec, k0), RTC_ROW(rtc_vec, bad_row), RTC_ROW(rtc_vec, steps),
    RTC_ROW(rtc_vec, pending), RTC_ROW(rtc_vec, python), RTC_ROW(rtc_vec, term),
    RTC_ROW(rtc_vec, trunc), RTC_ROW(rtc_vec, status), RTC_ROW(rtc_vec, obs), RTC_ROW(rtc_vec, reward),
    RTC_ROW(rtc_vec, t), RTC_ROW(rtc_vec, idx), RTC_ROW(rtc_vec, threads), RTC_ROW(rtc_vec, adaptive),
    RTC_ROW(rtc_vec, use_pool), RTC_ROW(rtc_vec, warm), RTC_ROW(rtc_vec, exploring),
    RTC_ROW(rtc_vec, every), RTC_ROW(rtc_vec, periods), RTC_ROW(rtc_vec, start_ns),
    RTC_ROW(rtc_vec, count), RTC_ROW(rtc_vec, est), RTC_ROW(rtc_vec, sum), RTC_SIZE(rtc_vec)
};

/* The offset of `field` in `type` (field NULL: its size), or -1 where the row is missing. */
long rtc_layout(const char *type, const char *field)
{
    return rtc_layout_lookup(rtc_layout_rows, sizeof rtc_layout_rows / sizeof rtc_layout_rows[0], type, field);
}
