/*
 * Reference C implementation of hosmc's sampled-data closed loop for one plant: Liu's inverted pendulum
 * (hosmc.pendulum) under APID-TOSMC (hosmc.controllers.apid_tosmc), classic SMC (.smc) or super-twisting
 * (.super_twisting).
 *
 * It exists to measure "the limit": the same arithmetic, in the same order, as
 * hosmc.simulator._closed_loop + the controller's step kernel, compiled by the system C compiler. It must give the
 * same IAE as hosmc (the suite checks |dIAE| <= 1e-9; in practice the bits are equal), which is what
 * makes the timing a comparison of the same work.
 *
 * Every float expression below keeps the operand order of the Python source, so that IEEE arithmetic
 * gives the same bits. Compile WITHOUT -ffast-math and with -ffp-contract=off (no fused multiply-add:
 * numba does not contract either, and on targets with FMA in the base ISA GCC would otherwise fuse).
 *
 * Input (stdin, whitespace-separated; floats in any strtod form, the suite sends C99 hex floats so that
 * every value round-trips exactly):
 *     mode repeats controller            (controller: apid_tosmc | smc | super_twisting)
 *     x0 xd0 t0 Ts n_steps n_sub blowup
 *     then eight arrays, each as "n v_1 .. v_n": p_true p_nom cp ref rho du act sens
 * mode "traces": records the same per-sample traces as hosmc.simulate (25 doubles a sample), then
 *                computes IAE from them by the trapezoid rule, like hosmc.metrics.iae;
 * mode "iae":    records nothing and accumulates the IAE on the fly (the floor: no memory traffic).
 * Output (stdout): one JSON object with the IAE (decimal and hex), status, and for every repeat the wall
 * time of the whole run (trace allocation + loop: what a caller of simulate() waits for, minus Python)
 * and of the loop alone. The IAE is computed after the clock stops (simulate() does not compute it).
 *
 * Only the ideal sensor is implemented (noise, quantisation and delay are rejected): the benchmark
 * scenario does not use them.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { OK = 0, DIVERGED = 1, LEFT_VALID_REGION = 2 };
enum { MAX_INFO = 12 };

/* math.pi (M_PI is not ISO C) */
#define HOSMC_PI 3.141592653589793238462643383279502884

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
        fprintf(stderr, "closed_loop_ref: unexpected end of input\n");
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

static double signal_point(const double *sig, double t) {
    double y = signal_smooth(sig, t);
    int ns = (int)sig[1];
    int j0 = 2 + 3 * ns;
    int npl = (int)sig[j0];
    for (int i = 0; i < npl; i++) {
        int j = j0 + 1 + 3 * i;
        if (sig[j + 1] <= t && t < sig[j + 1] + sig[j + 2]) y += sig[j];
    }
    return y;
}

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

/* ---- hosmc.pendulum: p = [mc, m, l, g] ---- */

static double pendulum_F(double t, double x, double xd, const double *p) {
    (void)t;
    double c = cos(x), s = sin(x);
    double mt = p[0] + p[1];
    double S = p[2] * (4.0 / 3.0 - p[1] * c * c / mt);
    return (p[3] * s - p[1] * p[2] * xd * xd * c * s / mt) / S;
}

static double pendulum_G(double t, double x, double xd, const double *p) {
    (void)t;
    (void)xd;
    double c = cos(x);
    double mt = p[0] + p[1];
    double S = p[2] * (4.0 / 3.0 - p[1] * c * c / mt);
    return c / mt / S;
}

static double pendulum_valid(double t, double x, double xd, const double *p) {
    (void)t;
    (void)xd;
    (void)p;
    return fabs(x) < 0.5 * HOSMC_PI ? 1.0 : 0.0;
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

/* ---- hosmc.simulator._accel and _closed_loop ---- */

static double accel(const double *p, double t, double x, double xd, double u, const double *rho, const double *du,
                    double pa_rho, double pa_du) {
    return pendulum_F(t, x, xd, p) + pendulum_G(t, x, xd, p) * (u + signal_smooth(du, t) + pa_du) +
           signal_smooth(rho, t) + pa_rho;
}

typedef struct {
    double *x, *xd, *xm, *xdm, *ref, *u, *ua, *rho, *du, *info; /* NULL in "iae" mode */
} traces;

typedef struct {
    int status;
    long n_rec;
    double iae_online;
} outcome;

/* always inlined, so that each call site (one per controller, constant step) gets its controller inlined */
static inline __attribute__((always_inline)) outcome closed_loop(step_fn step, int n_info, const double *p_true,
                                                                const double *p_nom, const double *cp,
                                                                double *cstate, double x0, double xd0, double t0,
                                                                double Ts, long n_steps, long n_sub, double blowup,
                                                                const double *ref, const double *rho,
                                                                const double *du, const double *act, traces *T) {
    outcome out = {OK, n_steps + 1, 0.0};
    double h = Ts / (double)n_sub;
    double x = x0, xd = xd0;
    double u_max = act[0], rate_max = act[1], loe = act[2], loe_onset = act[3];
    double bias = act[4], bias_onset = act[5], stuck_onset = act[6], stuck_value = act[7];
    double u_min = act[9]; /* the lower limit, -u_max unless given */
    double u_prev = 0.0, stuck_hold = 0.0;
    int stuck_set = 0;
    double info_scratch[MAX_INFO];
    double e_prev = 0.0, t_prev = 0.0, iae = 0.0;
    for (long k = 0; k <= n_steps; k++) {
        double t = t0 + (double)k * Ts;
        double mx = x, mxd = xd; /* ideal sensor */
        double r0, r1, r2;
        reference_eval(ref, t, &r0, &r1, &r2);
        double Fn = pendulum_F(t, mx, mxd, p_nom);
        double Gn = pendulum_G(t, mx, mxd, p_nom);
        double *info = T->info ? T->info + k * n_info : info_scratch;
        double u;
        if (k < n_steps) {
            u = step(cp, cstate, t, Ts, mx, mxd, r0, r1, r2, Fn, Gn, info);
        } else { /* hosmc steps a copy at the last sample (its state is never used): same control */
            double scratch[6] = {cstate[0], cstate[1], cstate[2], cstate[3], cstate[4], cstate[5]};
            u = step(cp, scratch, t, Ts, mx, mxd, r0, r1, r2, Fn, Gn, info);
        }
        double ua = u;
        if (ua > u_max)
            ua = u_max;
        else if (ua < u_min)
            ua = u_min;
        if (rate_max < INFINITY) {
            double dmax = rate_max * Ts;
            if (ua > u_prev + dmax)
                ua = u_prev + dmax;
            else if (ua < u_prev - dmax)
                ua = u_prev - dmax;
        }
        if (t >= loe_onset) ua = (1.0 - loe) * ua;
        if (t >= bias_onset) ua = ua + bias;
        if (t >= stuck_onset) {
            if (!stuck_set) {
                stuck_hold = isnan(stuck_value) ? u_prev : stuck_value;
                stuck_set = 1;
            }
            ua = stuck_hold;
        }
        u_prev = ua;
        if (T->x) {
            T->x[k] = x;
            T->xd[k] = xd;
            T->xm[k] = mx;
            T->xdm[k] = mxd;
            T->ref[3 * k] = r0;
            T->ref[3 * k + 1] = r1;
            T->ref[3 * k + 2] = r2;
            T->u[k] = u;
            T->ua[k] = ua;
            T->rho[k] = signal_point(rho, t);
            T->du[k] = signal_point(du, t);
        } else {
            /* same trapezoid as hosmc.metrics._integrals, sample by sample */
            double e = fabs(x - r0);
            if (k > 0) iae += 0.5 * (t - t_prev) * (e_prev + e);
            e_prev = e;
            t_prev = t;
        }
        if (!(isfinite(u) && isfinite(ua))) {
            out.status = DIVERGED;
            out.n_rec = k + 1;
            break;
        }
        if (k == n_steps) break;
        int stop = 0;
        for (long i = 0; i < n_sub; i++) {
            double ta = t + (double)i * h;
            double tb = t + (double)(i + 1) * h;
            double pr = signal_pulse_average(rho, ta, tb);
            double pd = signal_pulse_average(du, ta, tb);
            double tm = ta + 0.5 * h;
            double k1x = xd;
            double k1v = accel(p_true, ta, x, xd, ua, rho, du, pr, pd);
            double k2x = xd + 0.5 * h * k1v;
            double k2v = accel(p_true, tm, x + 0.5 * h * k1x, k2x, ua, rho, du, pr, pd);
            double k3x = xd + 0.5 * h * k2v;
            double k3v = accel(p_true, tm, x + 0.5 * h * k2x, k3x, ua, rho, du, pr, pd);
            double k4x = xd + h * k3v;
            double k4v = accel(p_true, tb, x + h * k3x, k4x, ua, rho, du, pr, pd);
            x = x + (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            xd = xd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            if (!(isfinite(x) && isfinite(xd)) || fabs(x) > blowup || fabs(xd) > blowup) {
                out.status = DIVERGED;
                stop = 1;
                break;
            }
            if (pendulum_valid(tb, x, xd, p_true) < 0.5) {
                out.status = LEFT_VALID_REGION;
                stop = 1;
                break;
            }
        }
        if (stop) {
            out.n_rec = k + 1;
            break;
        }
    }
    out.iae_online = iae;
    return out;
}

static double *fill_nan(size_t n) {
    double *a = malloc(sizeof(double) * n);
    for (size_t i = 0; i < n; i++) a[i] = NAN;
    return a;
}

int main(void) {
    char mode[16];
    if (scanf("%15s", mode) != 1) return 2;
    int traces_mode = strcmp(mode, "traces") == 0;
    if (!traces_mode && strcmp(mode, "iae") != 0) {
        fprintf(stderr, "closed_loop_ref: mode must be 'traces' or 'iae'\n");
        return 2;
    }
    int repeats = (int)read_num();
    char ctrl[32];
    if (scanf("%31s", ctrl) != 1) return 2;
    int cid = strcmp(ctrl, "apid_tosmc") == 0 ? 0 : strcmp(ctrl, "smc") == 0 ? 1 : strcmp(ctrl, "super_twisting") == 0 ? 2 : -1;
    static const int n_cp[3] = {22, 5, 4}, n_info_of[3] = {12, 3, 4};
    if (cid < 0) {
        fprintf(stderr, "closed_loop_ref: controller must be apid_tosmc, smc or super_twisting\n");
        return 2;
    }
    int n_info = n_info_of[cid];
    double x0 = read_num(), xd0 = read_num(), t0 = read_num(), Ts = read_num();
    long n_steps = (long)read_num(), n_sub = (long)read_num();
    double blowup = read_num();
    vec p_true = read_vec(), p_nom = read_vec(), cp = read_vec(), ref = read_vec();
    vec rho = read_vec(), du = read_vec(), act = read_vec(), sens = read_vec();
    if (p_true.n != 4 || p_nom.n != 4 || cp.n != n_cp[cid] || act.n != 10 || sens.n != 5) {
        fprintf(stderr, "closed_loop_ref: unexpected array lengths (pendulum and the named controller only)\n");
        return 2;
    }
    if (act.v[8] != 0.0) {
        fprintf(stderr, "closed_loop_ref: the actuator lag is not implemented\n");
        return 2;
    }
    for (int i = 0; i < sens.n; i++)
        if (sens.v[i] != 0.0) {
            fprintf(stderr, "closed_loop_ref: only the ideal sensor is implemented\n");
            return 2;
        }
    size_t nrep = (size_t)(repeats > 0 ? repeats : 1);
    double *times = malloc(sizeof(double) * nrep), *times_loop = malloc(sizeof(double) * nrep);
    double iae = NAN, x_final = NAN;
    outcome res = {OK, 0, 0.0};
    size_t n = (size_t)n_steps + 1;
    for (int r = 0; r < repeats; r++) {
        double w0 = now_s();
        double cstate[6] = {0.0}; /* the controllers' initial_state() */
        if (cid == 0) {
            cstate[1] = cp.v[17];
            cstate[2] = cp.v[18];
            cstate[3] = cp.v[12];
            cstate[4] = cp.v[13];
            cstate[5] = cp.v[14];
        } else if (cid == 2) {
            cstate[0] = cp.v[3];
        }
        traces T = {0};
        if (traces_mode) {
            T.x = fill_nan(n);
            T.xd = fill_nan(n);
            T.xm = fill_nan(n);
            T.xdm = fill_nan(n);
            T.ref = fill_nan(3 * n);
            T.u = fill_nan(n);
            T.ua = fill_nan(n);
            T.rho = fill_nan(n);
            T.du = fill_nan(n);
            T.info = fill_nan((size_t)n_info * n);
        }
        double w1 = now_s();
#define RUN(fn) closed_loop(fn, n_info, p_true.v, p_nom.v, cp.v, cstate, x0, xd0, t0, Ts, n_steps, n_sub, blowup, \
                            ref.v, rho.v, du.v, act.v, &T)
        res = cid == 0 ? RUN(apid_tosmc_step) : cid == 1 ? RUN(smc_step) : RUN(super_twisting_step);
#undef RUN
        times_loop[r] = now_s() - w1;
        times[r] = times_loop[r] + (w1 - w0); /* allocation + loop, like simulate(); the IAE comes after */
        if (traces_mode) {
            /* hosmc.metrics.iae on t = t0 + arange(m) * Ts and e = x - x_d */
            double acc = 0.0;
            for (long k = 0; k + 1 < res.n_rec; k++) {
                double ta = t0 + (double)k * Ts, tb = t0 + (double)(k + 1) * Ts;
                double a0 = fabs(T.x[k] - T.ref[3 * k]), a1 = fabs(T.x[k + 1] - T.ref[3 * (k + 1)]);
                acc += 0.5 * (tb - ta) * (a0 + a1);
            }
            iae = acc;
            x_final = T.x[res.n_rec - 1];
        } else {
            iae = res.iae_online;
        }
        if (traces_mode) {
            free(T.x);
            free(T.xd);
            free(T.xm);
            free(T.xdm);
            free(T.ref);
            free(T.u);
            free(T.ua);
            free(T.rho);
            free(T.du);
            free(T.info);
        }
    }
    printf("{\"mode\": \"%s\", \"controller\": \"%s\", \"status\": %d, \"n_recorded\": %ld, \"iae\": %.17g, \"iae_hex\": \"%a\", "
           "\"x_final\": ",
           mode, ctrl, res.status, res.n_rec, iae, iae);
    if (isnan(x_final)) /* JSON has no NaN */
        printf("null");
    else
        printf("%.17g", x_final);
    printf(", \"times_s\": [");
    for (int r = 0; r < repeats; r++) printf("%s%.9g", r ? ", " : "", times[r]);
    printf("], \"loop_times_s\": [");
    for (int r = 0; r < repeats; r++) printf("%s%.9g", r ? ", " : "", times_loop[r]);
    printf("]}\n");
    return 0;
}
