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
 * The input reader, hosmc.signals' kernels and the controller laws are in laws_ref.h, shared with arm_ref.c
 * (the vector loop on the two-link arm): one source for both.
 *
 * Only the ideal sensor is implemented (noise, quantisation and delay are rejected): the benchmark
 * scenario does not use them.
 */
#define _POSIX_C_SOURCE 199309L
#define REF_NAME "closed_loop_ref"
#include "laws_ref.h"

/* math.pi (M_PI is not ISO C) */
#define HOSMC_PI 3.141592653589793238462643383279502884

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

/* ---- hosmc.simulator._accel and _closed_loop ---- */

/* rho_s, du_s: the smooth disturbances at t, evaluated once per distinct time by the caller as hosmc's loop does */
static double accel(const double *p, double t, double x, double xd, double u, double rho_s, double du_s,
                    double pa_rho, double pa_du) {
    return pendulum_F(t, x, xd, p) + pendulum_G(t, x, xd, p) * (u + du_s + pa_du) + rho_s + pa_rho;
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
        /* the smooth disturbances at t_k: the trace's and the first RK4 stage's (t + 0 h is t) */
        double rho_a = signal_smooth(rho, t), du_a = signal_smooth(du, t);
        double Fn = pendulum_F(t, mx, mxd, p_nom);
        double Gn = pendulum_G(t, mx, mxd, p_nom);
        double *info = T->info ? T->info + k * n_info : info_scratch;
        double u;
        if (k < n_steps) {
            u = step(cp, cstate, t, Ts, mx, mxd, r0, r1, r2, Fn, Gn, info);
        } else { /* hosmc steps a copy at the last sample (its state is never used): same control */
            double scratch[MAX_CSTATE];
            memcpy(scratch, cstate, sizeof scratch);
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
            T->rho[k] = signal_pulses_onto(rho, t, rho_a);
            T->du[k] = signal_pulses_onto(du, t, du_a);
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
            /* the middle of the sub-step serves stages 2 and 3, its end stage 4 and the next sub-step's first */
            double du_m = signal_smooth(du, tm), rho_m = signal_smooth(rho, tm);
            double du_b = signal_smooth(du, tb), rho_b = signal_smooth(rho, tb);
            double k1x = xd;
            double k1v = accel(p_true, ta, x, xd, ua, rho_a, du_a, pr, pd);
            double k2x = xd + 0.5 * h * k1v;
            double k2v = accel(p_true, tm, x + 0.5 * h * k1x, k2x, ua, rho_m, du_m, pr, pd);
            double k3x = xd + 0.5 * h * k2v;
            double k3v = accel(p_true, tm, x + 0.5 * h * k2x, k3x, ua, rho_m, du_m, pr, pd);
            double k4x = xd + h * k3v;
            double k4v = accel(p_true, tb, x + h * k3x, k4x, ua, rho_b, du_b, pr, pd);
            x = x + (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            xd = xd + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            rho_a = rho_b;
            du_a = du_b;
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
    int cid = controller_id(ctrl);
    if (cid < 0) {
        fprintf(stderr, "closed_loop_ref: controller must be apid_tosmc, smc or super_twisting\n");
        return 2;
    }
    int n_info = N_INFO[cid];
    double x0 = read_num(), xd0 = read_num(), t0 = read_num(), Ts = read_num();
    long n_steps = (long)read_num(), n_sub = (long)read_num();
    double blowup = read_num();
    vec p_true = read_vec(), p_nom = read_vec(), cp = read_vec(), ref = read_vec();
    vec rho = read_vec(), du = read_vec(), act = read_vec(), sens = read_vec();
    if (p_true.n != 4 || p_nom.n != 4 || cp.n != N_CP[cid] || act.n != 10 || sens.n != 5) {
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
        double cstate[MAX_CSTATE];
        initial_state(cid, cp.v, cstate);
        traces T = {0};
        if (traces_mode) {
            T.x = new_trace(n);
            T.xd = new_trace(n);
            T.xm = new_trace(n);
            T.xdm = new_trace(n);
            T.ref = new_trace(3 * n);
            T.u = new_trace(n);
            T.ua = new_trace(n);
            T.rho = new_trace(n);
            T.du = new_trace(n);
            T.info = new_trace((size_t)n_info * n);
        }
        double w1 = now_s();
#define RUN(fn) closed_loop(fn, n_info, p_true.v, p_nom.v, cp.v, cstate, x0, xd0, t0, Ts, n_steps, n_sub, blowup, \
                            ref.v, rho.v, du.v, act.v, &T)
        res = cid == APID_TOSMC ? RUN(apid_tosmc_step) : cid == SMC ? RUN(smc_step) : RUN(super_twisting_step);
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
