/*
 * The pieces hosmc's C references share (benchmarks/closed_loop_ref.c: the scalar loop on the pendulum;
 * benchmarks/arm_ref.c: the vector loop on the two-link arm), written once: the input reader, the clock,
 * hosmc.signals' kernels and the three controller laws (hosmc.controllers.apid_tosmc, .smc, .super_twisting)
 * with their parameter layouts and initial states.
 *
 * Every float expression keeps the operand order of the Python source, so that IEEE arithmetic gives the
 * same bits. Compile WITHOUT -ffast-math and with -ffp-contract=off.
 *
 * The including file defines REF_NAME (its name in error messages) and includes the C headers first.
 */
#ifndef HOSMC_LAWS_REF_H
#define HOSMC_LAWS_REF_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef REF_NAME
#define REF_NAME "laws_ref"
#endif

enum { OK = 0, DIVERGED = 1, LEFT_VALID_REGION = 2 };
enum { MAX_INFO = 12, MAX_CSTATE = 6 };

typedef struct {
    int n;
    double *v;
} vec;

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double read_num(void) {
    char buf[128];
    if (scanf("%127s", buf) != 1) {
        fprintf(stderr, "%s: unexpected end of input\n", REF_NAME);
        exit(2);
    }
    return strtod(buf, NULL);
}

static vec read_vec(void) {
    vec a;
    a.n = (int)read_num();
    a.v = malloc(sizeof(double) * (size_t)(a.n > 0 ? a.n : 1));
    for (int i = 0; i < a.n; i++) a.v[i] = read_num();
    return a;
}

/* ---- hosmc.signals kernels (packed layout [offset, n_s, (A, w, phi)*n_s, n_p, (M, start, dur)*n_p]) ---- */

static double signal_smooth(const double *sig, double t) {
    double y = sig[0];
    int ns = (int)sig[1];
    for (int i = 0; i < ns; i++) {
        int j = 2 + 3 * i;
        y += sig[j] * sin(sig[j + 1] * t + sig[j + 2]);
    }
    return y;
}

static double signal_pulse_average(const double *sig, double ta, double tb) {
    int ns = (int)sig[1];
    int j0 = 2 + 3 * ns;
    int npl = (int)sig[j0];
    double acc = 0.0;
    for (int i = 0; i < npl; i++) {
        int j = j0 + 1 + 3 * i;
        /* Python's max/min: max(a, b) returns a unless b > a */
        double lo = sig[j + 1] > ta ? sig[j + 1] : ta;
        double end = sig[j + 1] + sig[j + 2];
        double hi = end < tb ? end : tb;
        if (hi > lo) acc += sig[j] * (hi - lo);
    }
    return acc / (tb - ta);
}

/* y (the smooth part at t) plus the pulses that are on at t: hosmc.signals.signal_pulses_onto */
static double signal_pulses_onto(const double *sig, double t, double y) {
    int ns = (int)sig[1];
    int j0 = 2 + 3 * ns;
    int npl = (int)sig[j0];
    for (int i = 0; i < npl; i++) {
        int j = j0 + 1 + 3 * i;
        if (sig[j + 1] <= t && t < sig[j + 1] + sig[j + 2]) y += sig[j];
    }
    return y;
}

static double signal_point(const double *sig, double t) { return signal_pulses_onto(sig, t, signal_smooth(sig, t)); }

static void reference_eval(const double *sig, double t, double *r0, double *r1, double *r2) {
    double a0 = sig[0], a1 = 0.0, a2 = 0.0;
    int ns = (int)sig[1];
    for (int i = 0; i < ns; i++) {
        int j = 2 + 3 * i;
        double a = sig[j], w = sig[j + 1];
        double ph = w * t + sig[j + 2];
        double s = sin(ph);
        a0 += a * s;
        a1 += a * w * cos(ph);
        a2 -= a * w * w * s;
    }
    *r0 = a0;
    *r1 = a1;
    *r2 = a2;
}


/* ---- hosmc.controllers.base / apid_tosmc ---- */

static double sgn(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

static double switch_fn(double v, double mode, double phi) {
    if (mode == 0.0) return sgn(v);
    double y = v / phi;
    if (y > 1.0) return 1.0;
    if (y < -1.0) return -1.0;
    return y;
}

static double singular_term(double s_dd, double eps, double mode) {
    if (mode == 0.0) return 1.0 / (s_dd - eps);
    if (mode == 1.0) return s_dd >= 0.0 ? 1.0 / (s_dd + eps) : 1.0 / (s_dd - eps);
    return s_dd / (s_dd * s_dd + eps * eps);
}

static double apid_tosmc_step(const double *cp, double *state, double t, double dt, double x, double x_dot,
                              double x_d, double x_d_dot, double x_d_ddot, double F_n, double G_n, double *info) {
    (void)t;
    double beta1 = cp[0], beta2 = cp[1], k1 = cp[2], k2 = cp[3], k3 = cp[4];
    double gamma_p = cp[5], gamma_i = cp[6], gamma_d = cp[7], eps = cp[8], phi = cp[9];
    double singular = cp[10], switching = cp[11], k_d_min = cp[15], projection = cp[16];
    double k_p_star = cp[19], k_i_star = cp[20], k_d_star = cp[21];

    double z_I = state[0], s = state[1], s_d = state[2];
    double k_p_hat = state[3], k_i_hat = state[4], k_d_hat = state[5];

    double e = x - x_d;
    double e_d = x_dot - x_d_dot;
    double P_hat = k_d_hat * e_d + k_p_hat * e + k_i_hat * z_I;
    double s_dd = P_hat - beta2 * s_d - beta1 * s;
    double den = k_d_hat * G_n;
    double r_eq = (beta1 * s_d + beta2 * s_dd - k_d_hat * F_n + k_d_hat * x_d_ddot - k_p_hat * e_d - k_i_hat * e) / den;
    double R = singular_term(s_dd, eps, singular);
    double r_s = -(k2 * s_d + k3 * switch_fn(s_dd, switching, phi) + s_dd * P_hat + k1 * s * s_d * R) / den;
    double u = r_eq + r_s;

    double V_s = 0.5 * s_dd * s_dd + 0.5 * k2 * s_d * s_d + 0.5 * k1 * s * s;
    double dp = k_p_hat - k_p_star, di = k_i_hat - k_i_star, dd = k_d_hat - k_d_star;
    double V = V_s + dp * dp / (2.0 * gamma_p) + di * di / (2.0 * gamma_i) + dd * dd / (2.0 * gamma_d);
    info[0] = s;
    info[1] = s_d;
    info[2] = s_dd;
    info[3] = P_hat;
    info[4] = r_eq;
    info[5] = r_s;
    info[6] = k_p_hat;
    info[7] = k_i_hat;
    info[8] = k_d_hat;
    info[9] = V;
    info[10] = V_s;
    info[11] = z_I;

    double w = s_dd * s_dd;
    state[0] = z_I + dt * e;
    state[1] = s + dt * s_d;
    state[2] = s_d + dt * s_dd;
    state[3] = k_p_hat + dt * gamma_p * e * w;
    state[4] = k_i_hat + dt * gamma_i * z_I * w;
    double k_d_new = k_d_hat + dt * gamma_d * e_d * w;
    if (projection != 0.0 && k_d_new < k_d_min) k_d_new = k_d_min;
    state[5] = k_d_new;
    return u;
}

/* ---- hosmc.controllers.smc and .super_twisting ---- */

static double smc_step(const double *cp, double *state, double t, double dt, double x, double x_dot, double x_d,
                       double x_d_dot, double x_d_ddot, double F_n, double G_n, double *info) {
    (void)state;
    (void)t;
    (void)dt;
    double lam = cp[0], K = cp[1], k_s = cp[2], phi = cp[3], switching = cp[4];
    double e = x - x_d;
    double e_d = x_dot - x_d_dot;
    double s = e_d + lam * e;
    double u_eq = (x_d_ddot - F_n - lam * e_d) / G_n;
    double u_s = -(K * switch_fn(s, switching, phi) + k_s * s) / G_n;
    info[0] = s;
    info[1] = u_eq;
    info[2] = u_s;
    return u_eq + u_s;
}

static double super_twisting_step(const double *cp, double *state, double t, double dt, double x, double x_dot,
                                  double x_d, double x_d_dot, double x_d_ddot, double F_n, double G_n, double *info) {
    (void)t;
    double lam = cp[0], alpha = cp[1], beta = cp[2];
    double v = state[0];
    double e = x - x_d;
    double e_d = x_dot - x_d_dot;
    double s = e_d + lam * e;
    double u_eq = (x_d_ddot - F_n - lam * e_d) / G_n;
    double u_s = (-alpha * sqrt(fabs(s)) * sgn(s) + v) / G_n;
    info[0] = s;
    info[1] = v;
    info[2] = u_eq;
    info[3] = u_s;
    state[0] = v - dt * beta * sgn(s);
    return u_eq + u_s;
}

typedef double (*step_fn)(const double *, double *, double, double, double, double, double, double, double, double,
                          double, double *);

/* ---- the controllers by name: packed-parameter lengths, info lengths, initial states ---- */

enum { APID_TOSMC = 0, SMC = 1, SUPER_TWISTING = 2 };
static const int N_CP[3] = {22, 5, 4}, N_INFO[3] = {12, 3, 4};

/* -1 for an unknown name */
static int controller_id(const char *name) {
    return strcmp(name, "apid_tosmc") == 0 ? APID_TOSMC
           : strcmp(name, "smc") == 0      ? SMC
           : strcmp(name, "super_twisting") == 0 ? SUPER_TWISTING
                                                 : -1;
}

/* the controllers' initial_state() (the C layouts of benchmarks.single.C_PARAMS) into cstate[MAX_CSTATE] */
static void initial_state(int cid, const double *cp, double *cstate) {
    for (int i = 0; i < MAX_CSTATE; i++) cstate[i] = 0.0;
    if (cid == APID_TOSMC) {
        cstate[1] = cp[17];
        cstate[2] = cp[18];
        cstate[3] = cp[12];
        cstate[4] = cp[13];
        cstate[5] = cp[14];
    } else if (cid == SUPER_TWISTING) {
        cstate[0] = cp[3];
    }
}

/* a trace buffer, not filled: as hosmc's (np.empty), the loop writes every row it reports (rows up to n_rec);
   filling it first would add a pass over every trace that hosmc does not make */
static double *new_trace(size_t n) { return malloc(sizeof(double) * (n > 0 ? n : 1)); }

#endif /* HOSMC_LAWS_REF_H */
