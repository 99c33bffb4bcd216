/*
 * Reference C implementation of hosmc's vector closed loop (hosmc.vector_loop) for one plant: the two-link arm
 * (hosmc.arm.two_link_arm, the Lagrangian form M(q) q'' + h(q, q') = B u) under per-joint APID-TOSMC, classic
 * SMC or super-twisting through the nominal decoupling u = G_n^{-1} w.
 *
 * It exists to measure "the limit" of the vector loop, as closed_loop_ref.c does for the scalar one: the same
 * arithmetic, in the same order, as hosmc's loop + the plant's dynamics kernel + hosmc.linalg's LU + the
 * controller's step kernel, compiled by the system C compiler. It must give hosmc's per-joint IAE (the suite
 * checks |dIAE| <= 1e-9; the bits are meant to be equal), which is what makes the timing a comparison of
 * the same work.
 *
 * Per sample t = t0 + k Ts:
 *   per channel i: the reference r0_i, r1_i, r2_i (hosmc.signals.reference_eval);
 *   the nominal model at the measured state (ideal sensor): dynamics(t, q, qd, p_nom) -> F_n (n), G_n (n x m);
 *   per channel i: w_i = law(params_i, state_i, t, Ts, q_i, qd_i, r0_i, r1_i, r2_i, F_n,i, 1.0, info_i), the
 *   scalar law with G_n = 1 (the laws here implement anti_windup = "none", which does not read u_prev, so the
 *   loop's u_prev_i = sum_j G_n[i][j] u_prev[j] is not formed);
 *   u = G_n^{-1} w (a copy of G_n factored by lu_factor, then lu_solve);
 *   ideal actuator: u_applied = u;
 *   n_sub RK4 sub-steps of q'' = F + G (u_applied + d_u) + rho with the true parameters, per component as
 *   in hosmc.simulator.
 * dynamics(): M, h, B of the arm, lu_factor(M), lu_solve of h and of B's columns (hosmc.linalg), F = -M^{-1} h,
 * G = M^{-1} B; a singular M gives NaN in F and G.
 *
 * Every float expression keeps the operand order of the Python source, so that IEEE arithmetic gives the
 * same bits. Compile WITHOUT -ffast-math and with -ffp-contract=off (see closed_loop_ref.c).
 *
 * Input (stdin, whitespace-separated; floats in any strtod form, the suite sends C99 hex floats):
 *     mode repeats controller            (controller: apid_tosmc | smc | super_twisting, every joint)
 *     n m                                (2 2)
 *     q0_1 .. q0_n qd0_1 .. qd0_n t0 Ts n_steps n_sub blowup
 *     then arrays, each as "len v_1 .. v_len": p_true p_nom (the layout of benchmarks.arm.C_ARM_PARAMS),
 *     per joint i: cp_i ref_i rho_i, per input j: du_j
 * mode "traces": records per-sample traces (q, q', reference, u, u_applied, rho, d_u, info: what the
 *                loop records), then computes each joint's IAE from them by the trapezoid rule, like
 *                hosmc.metrics.iae;
 * mode "iae":    records nothing and accumulates the IAE on the fly (the floor: no memory traffic);
 * mode "dynamics": times 1e6 evaluations of dynamics() at the true parameters (q = q0 + 1e-7 k, q' = qd0),
 *                the plant's share of a sample (five evaluations per RK4 sample: the nominal model and four
 *                stages).
 * Output (stdout): one JSON object with the per-joint IAE (decimal and hex), status, final state, and for
 * every repeat the wall time of the run (trace allocation + loop) and of the loop alone.
 *
 * n = m = 2 are compile-time constants here, as in C written for one arm; hosmc's loop is generic in n.
 *
 * Only the ideal sensor and actuator are implemented: the benchmark scenario uses them, and the Python side
 * (benchmarks.arm.c_input) refuses a run with anything else.
 */
#define _POSIX_C_SOURCE 199309L
#define REF_NAME "arm_ref"
#include "laws_ref.h"

enum { NQ = 2, NU = 2 }; /* degrees of freedom and inputs of the arm */

/* hosmc.linalg.SINGULAR_TOL */
#define SINGULAR_TOL 1e-12

/* ---- hosmc.linalg: Doolittle LU with partial pivoting by rows, in place ---- */

static inline int lu_factor(double A[NQ][NQ], double piv[NQ], double tol) {
    double amax = 0.0;
    for (int i = 0; i < NQ; i++)
        for (int j = 0; j < NQ; j++) {
            double a = fabs(A[i][j]);
            if (!isfinite(a)) return 0;
            if (a > amax) amax = a;
        }
    double thresh = tol * amax;
    for (int k = 0; k < NQ; k++) {
        int p = k;
        double big = fabs(A[k][k]);
        for (int i = k + 1; i < NQ; i++) {
            double a = fabs(A[i][k]);
            if (a > big) {
                big = a;
                p = i;
            }
        }
        piv[k] = (double)p;
        if (!(big > thresh) || !isfinite(big)) return 0;
        if (p != k)
            for (int j = 0; j < NQ; j++) {
                double tmp = A[k][j];
                A[k][j] = A[p][j];
                A[p][j] = tmp;
            }
        double akk = A[k][k];
        for (int i = k + 1; i < NQ; i++) {
            double lik = A[i][k] / akk;
            A[i][k] = lik;
            for (int j = k + 1; j < NQ; j++) A[i][j] = A[i][j] - lik * A[k][j];
        }
    }
    return 1;
}

static inline void lu_solve(double A[NQ][NQ], const double piv[NQ], double b[NQ]) {
    for (int k = 0; k < NQ; k++) {
        int p = (int)piv[k];
        if (p != k) {
            double tmp = b[k];
            b[k] = b[p];
            b[p] = tmp;
        }
    }
    for (int i = 1; i < NQ; i++) {
        double s = b[i];
        for (int j = 0; j < i; j++) s = s - A[i][j] * b[j];
        b[i] = s;
    }
    for (int i = NQ - 1; i >= 0; i--) {
        double s = b[i];
        for (int j = i + 1; j < NQ; j++) s = s - A[i][j] * b[j];
        b[i] = s / A[i][i];
    }
}

static inline void lu_solve_columns(double A[NQ][NQ], const double piv[NQ], double B[NQ][NU]) {
    for (int k = 0; k < NQ; k++) {
        int p = (int)piv[k];
        if (p != k)
            for (int c = 0; c < NU; c++) {
                double tmp = B[k][c];
                B[k][c] = B[p][c];
                B[p][c] = tmp;
            }
    }
    for (int c = 0; c < NU; c++) {
        for (int i = 1; i < NQ; i++) {
            double s = B[i][c];
            for (int j = 0; j < i; j++) s = s - A[i][j] * B[j][c];
            B[i][c] = s;
        }
        for (int i = NQ - 1; i >= 0; i--) {
            double s = B[i][c];
            for (int j = i + 1; j < NQ; j++) s = s - A[i][j] * B[j][c];
            B[i][c] = s / A[i][i];
        }
    }
}

/* ---- hosmc.arm (arm_M, arm_h, arm_B): p = benchmarks.arm.C_ARM_PARAMS ---- */

enum { N_ARM_PARAMS = 16 };
enum { M1, M2, L1, L2, LC1, LC2, I1, I2, GRAV, B1, B2, FC1, FC2, V_C, M_P, T_P };

/* hosmc.arm._link2: link 2 with the payload folded in (from t_p on): mass, centre of mass, inertia (parallel
 * axis) */
static inline void link2(double t, const double *p, double *m2, double *lc2, double *I2e) {
    if (p[M_P] <= 0.0 || t < p[T_P]) {
        *m2 = p[M2];
        *lc2 = p[LC2];
        *I2e = p[I2];
        return;
    }
    double m = p[M2] + p[M_P];
    double lc = (p[M2] * p[LC2] + p[M_P] * p[L2]) / m;
    *m2 = m;
    *lc2 = lc;
    *I2e = p[I2] + p[M2] * (p[LC2] - lc) * (p[LC2] - lc) + p[M_P] * (p[L2] - lc) * (p[L2] - lc);
}

static inline void arm_M(double t, const double q[NQ], const double *p, double M[NQ][NQ]) {
    double m2, lc2, I2v;
    link2(t, p, &m2, &lc2, &I2v);
    double c2 = cos(q[1]);
    double m12 = m2 * (lc2 * lc2 + p[L1] * lc2 * c2) + I2v;
    M[0][0] = p[M1] * p[LC1] * p[LC1] + m2 * (p[L1] * p[L1] + lc2 * lc2 + 2.0 * p[L1] * lc2 * c2) + p[I1] + I2v;
    M[0][1] = m12;
    M[1][0] = m12;
    M[1][1] = m2 * lc2 * lc2 + I2v;
}

static inline void arm_h(double t, const double q[NQ], const double qd[NQ], const double *p, double h[NQ]) {
    double m2, lc2, I2v;
    link2(t, p, &m2, &lc2, &I2v);
    double k = m2 * p[L1] * lc2 * sin(q[1]);
    double c12 = cos(q[0] + q[1]);
    double g2 = m2 * lc2 * p[GRAV] * c12;
    h[0] = -k * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]) + (p[M1] * p[LC1] + m2 * p[L1]) * p[GRAV] * cos(q[0]) + g2 +
           p[B1] * qd[0] + p[FC1] * tanh(qd[0] / p[V_C]);
    h[1] = k * qd[0] * qd[0] + g2 + p[B2] * qd[1] + p[FC2] * tanh(qd[1] / p[V_C]);
}

static inline void arm_B(double t, const double q[NQ], const double *p, double B[NQ][NU]) {
    (void)t;
    (void)q;
    (void)p;
    B[0][0] = 1.0;
    B[0][1] = 0.0;
    B[1][0] = 0.0;
    B[1][1] = 1.0;
}

/* F = -M^{-1} h, G = M^{-1} B (the Lagrangian plant's dynamics kernel); NaN when M is singular */
static inline void dynamics(double t, const double q[NQ], const double qd[NQ], const double *p, double F[NQ],
                            double G[NQ][NU]) {
    double M[NQ][NQ], h[NQ], piv[NQ];
    arm_M(t, q, p, M);
    arm_h(t, q, qd, p, h);
    arm_B(t, q, p, G);
    if (!lu_factor(M, piv, SINGULAR_TOL)) {
        for (int i = 0; i < NQ; i++) {
            F[i] = NAN;
            for (int j = 0; j < NU; j++) G[i][j] = NAN;
        }
        return;
    }
    lu_solve(M, piv, h);
    lu_solve_columns(M, piv, G);
    for (int i = 0; i < NQ; i++) F[i] = -(h[i]);
}

/* q'' at one RK4 stage: F + G (u_a + d_u) + rho, accumulated left to right as the loop does */
static inline void accel(const double *p, double t, const double q[NQ], const double qd[NQ], const double ua[NU],
                         double *const *rho, double *const *du, const double pr[NQ], const double pd[NU],
                         double a[NQ]) {
    double F[NQ], G[NQ][NU], d[NU];
    dynamics(t, q, qd, p, F, G);
    for (int j = 0; j < NU; j++) d[j] = signal_smooth(du[j], t);
    for (int i = 0; i < NQ; i++) {
        double v = F[i] + G[i][0] * (ua[0] + d[0] + pd[0]);
        for (int j = 1; j < NU; j++) v = v + G[i][j] * (ua[j] + d[j] + pd[j]);
        v = v + signal_smooth(rho[i], t);
        v = v + pr[i];
        a[i] = v;
    }
}

typedef struct {
    double *q, *qd, *ref, *u, *ua, *rho, *du, *info; /* NULL in "iae" mode; sample-major */
} traces;

typedef struct {
    int status;
    long n_rec;
    double iae_online[NQ];
    double q_final[NQ], qd_final[NQ];
} outcome;

static inline __attribute__((always_inline)) outcome closed_loop(step_fn step, int n_info, const double *p_true,
                                                                const double *p_nom, double *const *cp,
                                                                double cstate[NQ][MAX_CSTATE], const double *q0,
                                                                const double *qd0, double t0, double Ts,
                                                                long n_steps, long n_sub, double blowup,
                                                                double *const *ref, double *const *rho,
                                                                double *const *du, traces *T) {
    outcome out = {OK, n_steps + 1, {0.0}, {0.0}, {0.0}};
    double h = Ts / (double)n_sub;
    double q[NQ], qd[NQ];
    for (int i = 0; i < NQ; i++) {
        q[i] = q0[i];
        qd[i] = qd0[i];
    }
    double info_scratch[NQ * MAX_INFO];
    double e_prev[NQ] = {0.0}, t_prev = 0.0, iae[NQ] = {0.0};
    for (long k = 0; k <= n_steps; k++) {
        double t = t0 + (double)k * Ts;
        double r0[NQ], r1[NQ], r2[NQ];
        for (int i = 0; i < NQ; i++) reference_eval(ref[i], t, &r0[i], &r1[i], &r2[i]);
        double Fn[NQ], Gn[NQ][NU];
        dynamics(t, q, qd, p_nom, Fn, Gn); /* ideal sensor: the measured state is the state */
        double *info = T->info ? T->info + k * NQ * n_info : info_scratch;
        double w[NQ];
        for (int i = 0; i < NQ; i++) {
            if (k < n_steps) {
                w[i] = step(cp[i], cstate[i], t, Ts, q[i], qd[i], r0[i], r1[i], r2[i], Fn[i], 1.0, info + i * n_info);
            } else { /* hosmc steps a copy at the last sample (its state is never used): same control */
                double scratch[MAX_CSTATE];
                memcpy(scratch, cstate[i], sizeof scratch);
                w[i] = step(cp[i], scratch, t, Ts, q[i], qd[i], r0[i], r1[i], r2[i], Fn[i], 1.0, info + i * n_info);
            }
        }
        /* u = G_n^{-1} w */
        double Gw[NQ][NQ], piv[NQ], u[NU];
        memcpy(Gw, Gn, sizeof Gw);
        for (int i = 0; i < NQ; i++) u[i] = w[i];
        if (lu_factor(Gw, piv, SINGULAR_TOL))
            lu_solve(Gw, piv, u);
        else
            for (int i = 0; i < NU; i++) u[i] = NAN;
        double ua[NU]; /* ideal actuator */
        int finite = 1;
        for (int j = 0; j < NU; j++) {
            ua[j] = u[j];
            finite = finite && isfinite(u[j]) && isfinite(ua[j]);
        }
        if (T->q) {
            for (int i = 0; i < NQ; i++) {
                T->q[k * NQ + i] = q[i];
                T->qd[k * NQ + i] = qd[i];
                T->ref[(k * NQ + i) * 3] = r0[i];
                T->ref[(k * NQ + i) * 3 + 1] = r1[i];
                T->ref[(k * NQ + i) * 3 + 2] = r2[i];
                T->rho[k * NQ + i] = signal_point(rho[i], t);
            }
            for (int j = 0; j < NU; j++) {
                T->u[k * NU + j] = u[j];
                T->ua[k * NU + j] = ua[j];
                T->du[k * NU + j] = signal_point(du[j], t);
            }
        } else {
            /* same trapezoid as hosmc.metrics, sample by sample */
            for (int i = 0; i < NQ; i++) {
                double e = fabs(q[i] - r0[i]);
                if (k > 0) iae[i] += 0.5 * (t - t_prev) * (e_prev[i] + e);
                e_prev[i] = e;
            }
            t_prev = t;
        }
        if (!finite) {
            out.status = DIVERGED;
            out.n_rec = k + 1;
            break;
        }
        if (k == n_steps) break;
        int stop = 0;
        for (long s = 0; s < n_sub; s++) {
            double ta = t + (double)s * h;
            double tb = t + (double)(s + 1) * h;
            double pr[NQ], pd[NU];
            for (int i = 0; i < NQ; i++) pr[i] = signal_pulse_average(rho[i], ta, tb);
            for (int j = 0; j < NU; j++) pd[j] = signal_pulse_average(du[j], ta, tb);
            double tm = ta + 0.5 * h;
            double k1x[NQ], k1v[NQ], k2x[NQ], k2v[NQ], k3x[NQ], k3v[NQ], k4x[NQ], k4v[NQ], qs[NQ];
            for (int i = 0; i < NQ; i++) k1x[i] = qd[i];
            accel(p_true, ta, q, qd, ua, rho, du, pr, pd, k1v);
            for (int i = 0; i < NQ; i++) {
                k2x[i] = qd[i] + 0.5 * h * k1v[i];
                qs[i] = q[i] + 0.5 * h * k1x[i];
            }
            accel(p_true, tm, qs, k2x, ua, rho, du, pr, pd, k2v);
            for (int i = 0; i < NQ; i++) {
                k3x[i] = qd[i] + 0.5 * h * k2v[i];
                qs[i] = q[i] + 0.5 * h * k2x[i];
            }
            accel(p_true, tm, qs, k3x, ua, rho, du, pr, pd, k3v);
            for (int i = 0; i < NQ; i++) {
                k4x[i] = qd[i] + h * k3v[i];
                qs[i] = q[i] + h * k3x[i];
            }
            accel(p_true, tb, qs, k4x, ua, rho, du, pr, pd, k4v);
            int bad = 0;
            for (int i = 0; i < NQ; i++) {
                q[i] = q[i] + (h / 6.0) * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i]);
                qd[i] = qd[i] + (h / 6.0) * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
                if (!(isfinite(q[i]) && isfinite(qd[i])) || fabs(q[i]) > blowup || fabs(qd[i]) > blowup) bad = 1;
            }
            if (bad) {
                out.status = DIVERGED;
                stop = 1;
                break;
            }
        }
        if (stop) {
            out.n_rec = k + 1;
            break;
        }
    }
    for (int i = 0; i < NQ; i++) {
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
    char mode[16];
    if (scanf("%15s", mode) != 1) return 2;
    int traces_mode = strcmp(mode, "traces") == 0, dynamics_mode = strcmp(mode, "dynamics") == 0;
    if (!traces_mode && !dynamics_mode && strcmp(mode, "iae") != 0) {
        fprintf(stderr, "arm_ref: mode must be 'traces', 'iae' or 'dynamics'\n");
        return 2;
    }
    int repeats = (int)read_num();
    char ctrl[32];
    if (scanf("%31s", ctrl) != 1) return 2;
    int cid = controller_id(ctrl);
    if (cid < 0) {
        fprintf(stderr, "arm_ref: controller must be apid_tosmc, smc or super_twisting\n");
        return 2;
    }
    int n_info = N_INFO[cid];
    int n = (int)read_num(), m = (int)read_num();
    if (n != NQ || m != NU) {
        fprintf(stderr, "arm_ref: the arm has n = %d degrees of freedom and m = %d inputs\n", NQ, NU);
        return 2;
    }
    double q0[NQ], qd0[NQ];
    for (int i = 0; i < NQ; i++) q0[i] = read_num();
    for (int i = 0; i < NQ; i++) qd0[i] = read_num();
    double t0 = read_num(), Ts = read_num();
    long n_steps = (long)read_num(), n_sub = (long)read_num();
    double blowup = read_num();
    vec p_true = read_vec(), p_nom = read_vec();
    vec cp[NQ], ref[NQ], rho[NQ], du[NU];
    for (int i = 0; i < NQ; i++) {
        cp[i] = read_vec();
        ref[i] = read_vec();
        rho[i] = read_vec();
    }
    for (int j = 0; j < NU; j++) du[j] = read_vec();
    if (p_true.n != N_ARM_PARAMS || p_nom.n != N_ARM_PARAMS) {
        fprintf(stderr, "arm_ref: the arm's parameters are %d numbers\n", N_ARM_PARAMS);
        return 2;
    }
    for (int i = 0; i < NQ; i++)
        if (cp[i].n != N_CP[cid]) {
            fprintf(stderr, "arm_ref: joint %d: %s takes %d parameters\n", i + 1, ctrl, N_CP[cid]);
            return 2;
        }
    double *cpv[NQ], *refv[NQ], *rhov[NQ], *duv[NU];
    for (int i = 0; i < NQ; i++) {
        cpv[i] = cp[i].v;
        refv[i] = ref[i].v;
        rhov[i] = rho[i].v;
    }
    for (int j = 0; j < NU; j++) duv[j] = du[j].v;
    if (dynamics_mode) {
        /* the cost of one evaluation of the plant (M, h, B, LU, F and G) at the true parameters */
        enum { CALLS = 1000000 };
        printf("{\"mode\": \"dynamics\", \"calls\": %d, \"ns_per_call\": [", CALLS);
        double F[NQ], G[NQ][NU], acc = 0.0, q[NQ], qd[NQ];
        for (int r = 0; r < repeats; r++) {
            double w0 = now_s();
            for (long k = 0; k < CALLS; k++) {
                for (int i = 0; i < NQ; i++) {
                    q[i] = q0[i] + 1e-7 * (double)k;
                    qd[i] = qd0[i];
                }
                dynamics(t0, q, qd, p_true.v, F, G);
                acc += F[0] + G[0][NU - 1];
            }
            printf("%s%.6g", r ? ", " : "", (now_s() - w0) * 1e9 / CALLS);
        }
        printf("], \"checksum\": %.17g}\n", acc); /* printed, so the calls cannot be optimised away */
        return 0;
    }
    size_t nrep = (size_t)(repeats > 0 ? repeats : 1);
    double *times = malloc(sizeof(double) * nrep), *times_loop = malloc(sizeof(double) * nrep);
    double iae[NQ] = {NAN, NAN};
    outcome res = {OK, 0, {0.0}, {0.0}, {0.0}};
    size_t ns = (size_t)n_steps + 1;
    for (int r = 0; r < repeats; r++) {
        double w0 = now_s();
        double cstate[NQ][MAX_CSTATE];
        for (int i = 0; i < NQ; i++) initial_state(cid, cpv[i], cstate[i]);
        traces T = {0};
        if (traces_mode) {
            T.q = new_trace(NQ * ns);
            T.qd = new_trace(NQ * ns);
            T.ref = new_trace(3 * NQ * ns);
            T.u = new_trace(NU * ns);
            T.ua = new_trace(NU * ns);
            T.rho = new_trace(NQ * ns);
            T.du = new_trace(NU * ns);
            T.info = new_trace((size_t)(NQ * n_info) * ns);
        }
        double w1 = now_s();
#define RUN(fn) closed_loop(fn, n_info, p_true.v, p_nom.v, cpv, cstate, q0, qd0, t0, Ts, n_steps, n_sub, blowup, \
                            refv, rhov, duv, &T)
        res = cid == APID_TOSMC ? RUN(apid_tosmc_step) : cid == SMC ? RUN(smc_step) : RUN(super_twisting_step);
#undef RUN
        times_loop[r] = now_s() - w1;
        times[r] = times_loop[r] + (w1 - w0); /* allocation + loop; the IAE comes after */
        if (traces_mode) {
            /* hosmc.metrics.iae on t = t0 + arange(m) * Ts and e_i = q_i - q_d,i */
            for (int i = 0; i < NQ; i++) {
                double acc = 0.0;
                for (long k = 0; k + 1 < res.n_rec; k++) {
                    double ta = t0 + (double)k * Ts, tb = t0 + (double)(k + 1) * Ts;
                    double a0 = fabs(T.q[k * NQ + i] - T.ref[(k * NQ + i) * 3]);
                    double a1 = fabs(T.q[(k + 1) * NQ + i] - T.ref[((k + 1) * NQ + i) * 3]);
                    acc += 0.5 * (tb - ta) * (a0 + a1);
                }
                iae[i] = acc;
            }
            free(T.q);
            free(T.qd);
            free(T.ref);
            free(T.u);
            free(T.ua);
            free(T.rho);
            free(T.du);
            free(T.info);
        } else {
            for (int i = 0; i < NQ; i++) iae[i] = res.iae_online[i];
        }
    }
    printf("{\"mode\": \"%s\", \"controller\": \"%s\", \"status\": %d, \"n_recorded\": %ld", mode, ctrl, res.status,
           res.n_rec);
    print_array("iae", iae, NQ, 0);
    print_array("iae_hex", iae, NQ, 1);
    print_array("q_final", res.q_final, NQ, 0);
    print_array("q_final_hex", res.q_final, NQ, 1);
    print_array("qd_final_hex", res.qd_final, NQ, 1);
    print_array("times_s", times, repeats, 0);
    print_array("loop_times_s", times_loop, repeats, 0);
    printf("}\n");
    return 0;
}
