/*
 * rtc/_friction.h: the friction laws. The one file a new law goes in.
 *
 * A law is the slip curve of the discrete stick (rtc/_core.h's rtc_friction): the magnitudes
 * pos, neg [N m] of the friction against positive and negative motion at the joint rate v [rad/s],
 * given the joint's Coulomb levels cpos, cneg ([friction] coulomb_pos, coulomb_neg) and the law's own
 * parameters p (one value of each per joint). A joint at rest breaks away beyond its bounds at v = 0
 * and sticks again when the torque that would stop it within a step is inside them. The viscous part
 * is MuJoCo's joint damping, outside every law.
 *
 * Adding a law: a row in rtc_friction_laws (its scenario name, what it is, its source, its parameters
 * with their [friction] key, unit, meaning, preset and valid range) and a case in rtc_friction_bounds,
 * here; its test against an independent solution in tests/test_friction.py. Python reads the rows
 * (rtc.plant.friction.laws, through rtc_friction_law_info) for FrictionSpec's checks, the scenario's
 * [friction] keys and the scenario reference; nothing else changes. Two laws may share a key (the
 * same quantity); each checks its own range.
 */
#ifndef RTC_FRICTION_H
#define RTC_FRICTION_H
#include <math.h>

#define RTC_FRICTION_PARAMS 4  /* the most parameters a law has */

typedef struct {
    const char *key;      /* the [friction] key, also FrictionSpec's parameter name */
    const char *unit;     /* "" when none */
    const char *meaning;
    double preset;        /* the value on both joints where the key is absent */
    double low, high;     /* the valid range: low < x (low_open) or low <= x, and x <= high */
    int low_open;
} rtc_friction_param;

typedef struct {
    const char *name;     /* [friction] law */
    const char *meaning;  /* the curve, in words */
    const char *source;   /* where the curve and its presets come from */
    int rate_dependent;   /* the bounds depend on v: evaluated once more at the mid-step rate while slipping */
    int n;                /* parameters in p */
    rtc_friction_param p[RTC_FRICTION_PARAMS];
} rtc_friction_law;

enum rtc_friction_law_id { RTC_LAW_COULOMB, RTC_LAW_STRIBECK, RTC_LAW_LORENTZIAN, RTC_LAW_COUNT };

/* The parameters of a Stribeck curve (F_s, v_s), the same quantities in every law that has one. */
#define RTC_STRIBECK_PARAMS \
    {"static_ratio", "", "static (breakaway) over Coulomb friction F_s / F_c (1: pure Coulomb)", \
     1.3, 1.0, INFINITY, 0}, \
    {"stribeck_velocity", "rad/s", "Stribeck velocity v_s: the rate over which the curve falls from F_s " \
     "towards F_c", 0.01, 0.0, INFINITY, 1}

static const rtc_friction_law rtc_friction_laws[RTC_LAW_COUNT] = {
    [RTC_LAW_COULOMB] = {
        "coulomb", "constant bounds F(v) = F_c (pure Coulomb friction)",
        "Coulomb's law; PUMA 560 levels: Corke & Armstrong-Helouvry, ICRA 1994", 0, 0, {{0}}},
    [RTC_LAW_STRIBECK] = {
        "stribeck", "static friction joined to Coulomb by the Stribeck curve "
        "F(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2), F_s = static_ratio F_c",
        "Armstrong-Helouvry, Dupont & Canudas de Wit, Automatica 30(7) 1994, Eq. 2 with exponent 2; "
        "the PUMA 560 presets are assumptions (no joint 1/2 measurement was found; 1.3 is where the "
        "paper's PIDs begin to hunt, 0.01 rad/s is inside the survey's 1e-3 .. 1e-1 rad/s)", 1, 2, {
            RTC_STRIBECK_PARAMS}},
    [RTC_LAW_LORENTZIAN] = {
        "lorentzian", "the Stribeck curve in Lorentzian form F(v) = F_c + (F_s - F_c) / (1 + (v/v_s)^2), "
        "F_s = static_ratio F_c: the same breakaway, a slower fall towards Coulomb (1/v^2, not exp(-v^2))",
        "Hess & Soom, ASME J. Tribology 112(1) 1990; with the exponential form in Olsson, Astrom, Canudas de "
        "Wit, Gafvert & Lischinsky, Eur. J. Control 4(3) 1998; presets as for stribeck (assumed)", 1, 2, {
            RTC_STRIBECK_PARAMS}},
};

/* The bounds pos, neg [N m] of law `law` with parameters p at rate v [rad/s]. */
static inline void rtc_friction_bounds(int law, const double *p, double cpos, double cneg, double v,
                                       double *pos, double *neg)
{
    switch (law) {
    case RTC_LAW_STRIBECK: {
        double r = v / p[1];
        double e = exp(-(r * r));
        *pos = cpos + (p[0] * cpos - cpos) * e;
        *neg = cneg + (p[0] * cneg - cneg) * e;
        return;
    }
    case RTC_LAW_LORENTZIAN: {
        double r = v / p[1];
        double l = 1.0 / (1.0 + r * r);
        *pos = cpos + (p[0] * cpos - cpos) * l;
        *neg = cneg + (p[0] * cneg - cneg) * l;
        return;
    }
    default:  /* RTC_LAW_COULOMB */
        *pos = cpos;
        *neg = cneg;
        return;
    }
}

#define RTC_FRICTION_LAYOUT \
    RTC_ROW(rtc_friction_param, key), RTC_ROW(rtc_friction_param, unit), RTC_ROW(rtc_friction_param, meaning), \
    RTC_ROW(rtc_friction_param, preset), RTC_ROW(rtc_friction_param, low), RTC_ROW(rtc_friction_param, high), \
    RTC_ROW(rtc_friction_param, low_open), RTC_SIZE(rtc_friction_param), \
    RTC_ROW(rtc_friction_law, name), RTC_ROW(rtc_friction_law, meaning), RTC_ROW(rtc_friction_law, source), \
    RTC_ROW(rtc_friction_law, rate_dependent), RTC_ROW(rtc_friction_law, n), RTC_ROW(rtc_friction_law, p), \
    RTC_SIZE(rtc_friction_law)

#endif
