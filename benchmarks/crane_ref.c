/*
 * Reference C implementation of the overhead crane's closed loop: the single-pendulum crane of Qian and Yi
 * (q = (x, theta), one horizontal force on the trolley) under one of the three hierarchical sliding-mode laws
 * (aggregated, incremental, combining), sampled with a zero-order hold, one RK4 step per sample by default,
 * ideal sensor and actuator. Written from the equations (docs/underactuated_plants.md, docs/hierarchical_smc.md),
 * for a 2 x 1 plant only, as C written for this one crane would be.
 *
 * It exists to measure the floor of this loop, as closed_loop_ref.c does for the pendulum and arm_ref.c for
 * the arm: hosmc's run and this program must give the same trajectory (benchmarks/crane.py compares them sample
 * by sample; with the same operations in the same order and -ffp-contract=off the bits are equal), which makes
 * the timing a comparison of the same work.
 *
 * The plant, M(q) q'' + h(q, q') = B u with
 *     M = [[M + m, m l cos(theta)], [m l cos(theta), m l^2]],  h = (-m l sin(theta) theta'^2 + b_x x', m g l sin(theta)),
 *     B = (1, 0),
 * solved for q'' = F + G u, F = -M^{-1} h, G = M^{-1} B, by Gaussian elimination of the 2 x 2 system with
 * partial pivoting (the pivot is the larger of |M + m| and |m l cos(theta)|; a pivot at or below 1e-12 times the
 * largest entry is singular and gives NaN). Per sample t = t0 + k Ts:
 *   the references r0, r1, r2 of x and theta (hosmc's packed signals, laws_ref.h);
 *   the nominal model at the measured state (ideal sensor: the state): F_n, G_n;
 *   the law: e_i = q_i - r0_i, e_i' = q_i' - r1_i, b_i = G_n[i], f_i = F_n[i] and
 *     aggregated:  s1 = c1 e1 + e1', s2 = c2 e2 + e2', S = alpha s1 + s2,
 *                  u = (alpha (r2_1 - f1 - c1 e1') + (r2_2 - f2 - c2 e2') - kappa S - eta sgn S) / (alpha b1 + b2);
 *     incremental: s1 = c1 e1 + e1', c2 -> -|c2| where e2 s1 < 0, s2 = c2 e2 + s1, s3 = c3 e2' + s2,
 *                  u = (r2_1 + c3 r2_2 - f1 - c3 f2 - c2 e2' - c1 e1' - kappa s3 - eta sgn s3) / (b1 + c3 b2);
 *     combining:   c -> -|c| where e1 e2 < 0, z = e1 + c e2, z' = e1' + c e2', S = alpha z + z',
 *                  u = (r2_1 + c r2_2 - f1 - c f2 - alpha z' - kappa S - eta sgn S) / (b1 + c b2);
 *   a zero denominator gives u = NaN (the run stops, as hosmc's does);
 *   ideal actuator: the applied force is u, held over the sample;
 *   n_sub RK4 sub-steps of q'' = F + G (u + d_u) + rho at the true parameters.
 * Stops: a non-finite u (DIVERGED), a non-finite or blown-up state (DIVERGED), the trolley off its rail
 * |x| > x_max or the load at |theta| >= pi/2 (LEFT_VALID_REGION).
 *
 * Every float expression is written in the operand order of hosmc's Python source, so that IEEE arithmetic
 * gives the same bits. Compile WITHOUT -ffast-math and with -ffp-contract=off.
 *
 * Input (stdin, whitespace-separated; floats in any strtod form, the suite sends C99 hex floats):
 *     mode repeats controller      (controller: aggregated_hsmc | incremental_hsmc | combining_hsmc)
 *     q0_x q0_theta qd0_x qd0_theta t0 Ts n_steps n_sub blowup
 *     then arrays, each as "len v_1 .. v_len": p_true p_nom (M m l g b_x x_max), cp (the law's gains in the
 *     order above: c1 c2 alpha kappa eta | c1 c2 c3 kappa eta | c alpha kappa eta), ref_x ref_theta rho_x
 *     rho_theta du (hosmc's packed signals), and a path ("-": none)
 * mode "traces": records per sample q, q', the reference, u, u applied and the law's sliding variable, then
 *                computes each axis' IAE from them by the trapezoid rule; after the last repeat it writes
 *                q (samples x 2), q' (samples x 2) and u (samples) as raw float64 to the path;
 * mode "iae":    records nothing and accumulates the IAE on the fly (the floor: no memory traffic);
 * mode "dynamics": times 1e6 evaluations of the plant (M, h, B, the solve, F and G) at the true parameters
 *                (q = q0 + 1e-7 k): the plant's share of a sample (five evaluations: nominal model, four stages).
 * Output (stdout): one JSON object: status, samples recorded, the IAE of x and theta (decimal and hex), the
 * final state (hex), and for every repeat the wall time of the run (trace allocation + loop) and of the loop.
 */
#define _POSIX_C_SOURCE 199309L
#define REF_NAME "crane_ref"
#include "laws_ref.h"

enum { AGGREGATED = 0, INCREMENTAL = 1, COMBINING = 2 };
static const int N_GAINS[3] = {5, 5, 4};
enum { PM, Pm, PL, PG, PBX, PXMAX, N_CRANE }; /* the crane's parameters, in the order read */
#define PIVOT_TOL 1e-12
#define HALF_PI (0.5 * 3.141592653589793)

/* The 2 x 2 matrix A factored by Gaussian elimination with row pivoting: the pivot row (p0, p1), the
 * multiplier l of the other row, the second pivot d, and whether the rows were swapped. */
typedef struct {
    double p0, p1, l, d;
    int swap;
} factors2;

static inline int factor2(const double A[2][2], factors2 *f) {
    double amax = 0.0;
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            double a = fabs(A[i][j]);
            if (!isfinite(a)) return 0;
            if (a > amax) amax = a;
        }
    double tol = PIVOT_TOL * amax;
    f->swap = fabs(A[1][0]) > fabs(A[0][0]);
    int r = f->swap, o = 1 - r;
    f->p0 = A[r][0];
    f->p1 = A[r][1];
    if (!(fabs(f->p0) > tol) || !isfinite(f->p0)) return 0;
    f->l = A[o][0] / f->p0;
    f->d = A[o][1] - f->l * f->p1;
    return fabs(f->d) > tol && isfinite(f->d);
}

/* b <- A^{-1} b from the factors */
static inline void solve2(const factors2 *f, double b[2]) {
    double b0 = f->swap ? b[1] : b[0], b1 = f->swap ? b[0] : b[1];
    double x1 = (b1 - f->l * b0) / f->d;
    b[0] = (b0 - f->p1 * x1) / f->p0;
    b[1] = x1;
}

/* q'' = F + G u of the crane at (q, q') */
static inline void crane(const double *p, const double q[2], const double qd[2], double F[2], double G[2]) {
    double k = p[Pm] * p[PL] * cos(q[1]);
    double s = sin(q[1]);
    const double M[2][2] = {{p[PM] + p[Pm], k}, {k, p[Pm] * p[PL] * p[PL]}};
    double h[2] = {-p[Pm] * p[PL] * s * qd[1] * qd[1] + p[PBX] * qd[0], p[Pm] * p[PG] * p[PL] * s};
    double g[2] = {1.0, 0.0};
    factors2 f;
    if (!factor2(M, &f)) {
        F[0] = F[1] = G[0] = G[1] = NAN;
        return;
    }
    solve2(&f, h);
    solve2(&f, g);
    F[0] = -h[0];
    F[1] = -h[1];
    G[0] = g[0];
    G[1] = g[1];
}

static inline double ratio(double num, double den) { return den == 0.0 ? NAN : num / den; }

/* the law's force; *S receives its sliding variable (S, s3 or S) */
static inline double law(int id, const double *c, const double q[2], const double qd[2], const double r0[2],
                         const double r1[2], const double r2[2], const double F[2], const double G[2], double *S) {
    double e1 = q[0] - r0[0], e1d = qd[0] - r1[0], e2 = q[1] - r0[1], e2d = qd[1] - r1[1];
    if (id == AGGREGATED) {
        double c1 = c[0], c2 = c[1], alpha = c[2], kappa = c[3], eta = c[4];
        double s1 = c1 * e1 + e1d, s2 = c2 * e2 + e2d;
        *S = alpha * s1 + s2;
        double a1 = r2[0] - F[0] - c1 * e1d, a2 = r2[1] - F[1] - c2 * e2d;
        return ratio(alpha * a1 + a2 - kappa * *S - eta * sgn(*S), alpha * G[0] + G[1]);
    }
    if (id == INCREMENTAL) {
        double c1 = c[0], c2 = fabs(c[1]), c3 = c[2], kappa = c[3], eta = c[4];
        double s1 = c1 * e1 + e1d;
        if (e2 * s1 < 0.0) c2 = -c2;
        double s2 = c2 * e2 + s1;
        *S = c3 * e2d + s2;
        double a = r2[0] + c3 * r2[1] - F[0] - c3 * F[1] - c2 * e2d - c1 * e1d;
        return ratio(a - kappa * *S - eta * sgn(*S), G[0] + c3 * G[1]);
    }
    double cc = fabs(c[0]), alpha = c[1], kappa = c[2], eta = c[3];
    if (e1 * e2 < 0.0) cc = -cc;
    double z = e1 + cc * e2, zd = e1d + cc * e2d;
    *S = alpha * z + zd;
    double a = r2[0] + cc * r2[1] - F[0] - cc * F[1] - alpha * zd;
    return ratio(a - kappa * *S - eta * sgn(*S), G[0] + cc * G[1]);
}

/* q'' at one RK4 stage: F + G (u + d_u) + rho, in the loop's order of additions */
static inline void accel(const double *p, double t, const double q[2], const double qd[2], double u,
                         const double *const *rho, const double *du, const double pr[2], double pd, double a[2]) {
    double F[2], G[2];
    crane(p, q, qd, F, G);
    double d = u + signal_smooth(du, t) + pd;
    for (int i = 0; i < 2; i++) a[i] = F[i] + G[i] * d + signal_smooth(rho[i], t) + pr[i];
}

typedef struct {
    double *q, *qd, *ref, *u, *ua, *S; /* NULL in "iae" mode; sample-major */
} traces;

typedef struct {
    int status;
    long n_rec;
    double iae_online[2], q_final[2], qd_final[2];
} outcome;

static inline __attribute__((always_inline)) outcome closed_loop(int id, const double *p_true, const double *p_nom,
                                                                const double *gains, const double *q0,
                                                                const double *qd0, double t0, double Ts,
                                                                long n_steps, long n_sub, double blowup,
                                                                const double *const *ref, const double *const *rho,
                                                                const double *du, traces *T) {
    outcome out = {OK, n_steps + 1, {0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}};
    double h = Ts / (double)n_sub;
    double q[2] = {q0[0], q0[1]}, qd[2] = {qd0[0], qd0[1]};
    double e_prev[2] = {0.0, 0.0}, t_prev = 0.0, iae[2] = {0.0, 0.0};
    for (long k = 0; k <= n_steps; k++) {
        double t = t0 + (double)k * Ts;
        double r0[2], r1[2], r2[2], Fn[2], Gn[2], S;
        for (int i = 0; i < 2; i++) reference_eval(ref[i], t, &r0[i], &r1[i], &r2[i]);
        crane(p_nom, q, qd, Fn, Gn);
        double u = law(id, gains, q, qd, r0, r1, r2, Fn, Gn, &S);
        double ua = u; /* ideal actuator */
        if (T->q) {
            for (int i = 0; i < 2; i++) {
                T->q[2 * k + i] = q[i];
                T->qd[2 * k + i] = qd[i];
                T->ref[6 * k + 3 * i] = r0[i];
                T->ref[6 * k + 3 * i + 1] = r1[i];
                T->ref[6 * k + 3 * i + 2] = r2[i];
            }
            T->u[k] = u;
            T->ua[k] = ua;
            T->S[k] = S;
        } else { /* the trapezoid of the traces mode, sample by sample */
            for (int i = 0; i < 2; i++) {
                double e = fabs(q[i] - r0[i]);
                if (k > 0) iae[i] += 0.5 * (t - t_prev) * (e_prev[i] + e);
                e_prev[i] = e;
            }
            t_prev = t;
        }
        if (!(isfinite(u) && isfinite(ua))) {
            out.status = DIVERGED;
            out.n_rec = k + 1;
            break;
        }
        if (k == n_steps) break;
        int stop = OK;
        for (long s = 0; s < n_sub && stop == OK; s++) {
            double ta = t + (double)s * h, tb = t + (double)(s + 1) * h, tm = ta + 0.5 * h;
            double pr[2] = {signal_pulse_average(rho[0], ta, tb), signal_pulse_average(rho[1], ta, tb)};
            double pd = signal_pulse_average(du, ta, tb);
            double k1v[2], k2x[2], k2v[2], k3x[2], k3v[2], k4x[2], k4v[2], qs[2];
            accel(p_true, ta, q, qd, ua, rho, du, pr, pd, k1v);
            for (int i = 0; i < 2; i++) {
                qs[i] = q[i] + 0.5 * h * qd[i];
                k2x[i] = qd[i] + 0.5 * h * k1v[i];
            }
            accel(p_true, tm, qs, k2x, ua, rho, du, pr, pd, k2v);
            for (int i = 0; i < 2; i++) {
                qs[i] = q[i] + 0.5 * h * k2x[i];
                k3x[i] = qd[i] + 0.5 * h * k2v[i];
            }
            accel(p_true, tm, qs, k3x, ua, rho, du, pr, pd, k3v);
            for (int i = 0; i < 2; i++) {
                qs[i] = q[i] + h * k3x[i];
                k4x[i] = qd[i] + h * k3v[i];
            }
            accel(p_true, tb, qs, k4x, ua, rho, du, pr, pd, k4v);
            for (int i = 0; i < 2; i++) {
                q[i] = q[i] + (h / 6.0) * (qd[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i]);
                qd[i] = qd[i] + (h / 6.0) * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
                if (!(isfinite(q[i]) && isfinite(qd[i])) || fabs(q[i]) > blowup || fabs(qd[i]) > blowup)
                    stop = DIVERGED;
            }
            if (stop == OK && !(fabs(q[0]) <= p_true[PXMAX] && fabs(q[1]) < HALF_PI)) stop = LEFT_VALID_REGION;
        }
        if (stop != OK) {
            out.status = stop;
            out.n_rec = k + 1;
            break;
        }
    }
    for (int i = 0; i < 2; i++) {
        out.iae_online[i] = iae[i];
        out.q_final[i] = q[i];
        out.qd_final[i] = qd[i];
    }
    return out;
}

static void print_array(const char *key, const double *v, int n, int hex) {
    printf(", \"%s\": [", key);
    for (int i = 0; i < n; i++) {
        if (hex)
            printf("%s\"%a\"", i ? ", " : "", v[i]);
        else if (isfinite(v[i]))
            printf("%s%.17g", i ? ", " : "", v[i]);
        else /* JSON has no NaN */
            printf("%snull", i ? ", " : "");
    }
    printf("]");
}

int main(void) {
    char mode[16], ctrl[32], path[4096];
    if (scanf("%15s", mode) != 1) return 2;
    int traces_mode = strcmp(mode, "traces") == 0, dynamics_mode = strcmp(mode, "dynamics") == 0;
    if (!traces_mode && !dynamics_mode && strcmp(mode, "iae") != 0) {
        fprintf(stderr, "crane_ref: mode must be 'traces', 'iae' or 'dynamics'\n");
        return 2;
    }
    int repeats = (int)read_num();
    if (scanf("%31s", ctrl) != 1) return 2;
    int id = strcmp(ctrl, "aggregated_hsmc") == 0    ? AGGREGATED
             : strcmp(ctrl, "incremental_hsmc") == 0 ? INCREMENTAL
             : strcmp(ctrl, "combining_hsmc") == 0   ? COMBINING
                                                     : -1;
    if (id < 0) {
        fprintf(stderr, "crane_ref: controller must be aggregated_hsmc, incremental_hsmc or combining_hsmc\n");
        return 2;
    }
    double q0[2], qd0[2];
    for (int i = 0; i < 2; i++) q0[i] = read_num();
    for (int i = 0; i < 2; i++) qd0[i] = read_num();
    double t0 = read_num(), Ts = read_num();
    long n_steps = (long)read_num(), n_sub = (long)read_num();
    double blowup = read_num();
    vec p_true = read_vec(), p_nom = read_vec(), gains = read_vec();
    vec ref[2] = {read_vec(), read_vec()}, rho[2] = {read_vec(), read_vec()}, du = read_vec();
    if (scanf("%4095s", path) != 1) return 2;
    if (p_true.n != N_CRANE || p_nom.n != N_CRANE) {
        fprintf(stderr, "crane_ref: the crane's parameters are %d numbers (M m l g b_x x_max)\n", N_CRANE);
        return 2;
    }
    if (gains.n != N_GAINS[id]) {
        fprintf(stderr, "crane_ref: %s takes %d gains\n", ctrl, N_GAINS[id]);
        return 2;
    }
    const double *refv[2] = {ref[0].v, ref[1].v}, *rhov[2] = {rho[0].v, rho[1].v};
    if (dynamics_mode) {
        enum { CALLS = 1000000 };
        printf("{\"mode\": \"dynamics\", \"calls\": %d, \"ns_per_call\": [", CALLS);
        double F[2], G[2], acc = 0.0, q[2], qd[2] = {qd0[0], qd0[1]};
        for (int r = 0; r < repeats; r++) {
            double w0 = now_s();
            for (long k = 0; k < CALLS; k++) {
                q[0] = q0[0] + 1e-7 * (double)k;
                q[1] = q0[1] + 1e-7 * (double)k;
                crane(p_true.v, q, qd, F, G);
                acc += F[0] + G[1];
            }
            printf("%s%.6g", r ? ", " : "", (now_s() - w0) * 1e9 / CALLS);
        }
        printf("], \"checksum\": %.17g}\n", acc); /* printed, so the calls cannot be optimised away */
        return 0;
    }
    size_t nrep = (size_t)(repeats > 0 ? repeats : 1), ns = (size_t)n_steps + 1;
    double *times = malloc(sizeof(double) * nrep), *times_loop = malloc(sizeof(double) * nrep);
    double iae[2] = {NAN, NAN};
    outcome res = {OK, 0, {0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}};
    for (int r = 0; r < repeats; r++) {
        double w0 = now_s();
        traces T = {0};
        if (traces_mode) {
            T.q = new_trace(2 * ns);
            T.qd = new_trace(2 * ns);
            T.ref = new_trace(6 * ns);
            T.u = new_trace(ns);
            T.ua = new_trace(ns);
            T.S = new_trace(ns);
        }
        double w1 = now_s();
        res = closed_loop(id, p_true.v, p_nom.v, gains.v, q0, qd0, t0, Ts, n_steps, n_sub, blowup, refv, rhov, du.v,
                          &T);
        times_loop[r] = now_s() - w1;
        times[r] = times_loop[r] + (w1 - w0); /* allocation + loop; the IAE comes after */
        if (traces_mode) {
            for (int i = 0; i < 2; i++) {
                double acc = 0.0;
                for (long k = 0; k + 1 < res.n_rec; k++) {
                    double ta = t0 + (double)k * Ts, tb = t0 + (double)(k + 1) * Ts;
                    double a0 = fabs(T.q[2 * k + i] - T.ref[6 * k + 3 * i]);
                    double a1 = fabs(T.q[2 * (k + 1) + i] - T.ref[6 * (k + 1) + 3 * i]);
                    acc += 0.5 * (tb - ta) * (a0 + a1);
                }
                iae[i] = acc;
            }
            if (r == repeats - 1 && strcmp(path, "-") != 0) {
                FILE *f = fopen(path, "wb");
                if (!f) {
                    fprintf(stderr, "crane_ref: cannot write %s\n", path);
                    return 2;
                }
                size_t n = (size_t)res.n_rec;
                int ok = fwrite(T.q, sizeof(double), 2 * n, f) == 2 * n && fwrite(T.qd, sizeof(double), 2 * n, f) == 2 * n &&
                         fwrite(T.u, sizeof(double), n, f) == n;
                if (fclose(f) != 0 || !ok) {
                    fprintf(stderr, "crane_ref: cannot write %s\n", path);
                    return 2;
                }
            }
            free(T.q);
            free(T.qd);
            free(T.ref);
            free(T.u);
            free(T.ua);
            free(T.S);
        } else {
            iae[0] = res.iae_online[0];
            iae[1] = res.iae_online[1];
        }
    }
    printf("{\"mode\": \"%s\", \"controller\": \"%s\", \"status\": %d, \"n_recorded\": %ld", mode, ctrl, res.status,
           res.n_rec);
    print_array("iae", iae, 2, 0);
    print_array("iae_hex", iae, 2, 1);
    print_array("q_final_hex", res.q_final, 2, 1);
    print_array("qd_final_hex", res.qd_final, 2, 1);
    print_array("times_s", times, repeats, 0);
    print_array("loop_times_s", times_loop, repeats, 0);
    printf("}\n");
    return 0;
}
