/*
 * The factorised grid for M = 2 in plain C: the speed reference of benchmarks/bench_grid.py.
 *
 * Same algorithm as the numba reference `_loop` in bench_grid.py (and the split of
 * solvers/factored.py): per vehicle, target and heading tabulate the arrival time, the lead's
 * travel, the distance at the horizon's end, the lead's reward and the two exponential factors
 * of the helper term; then score the K x K cells, vehicle 0's heading outer, vehicle 1's inner,
 * in a contiguous, branch-free loop (both lead cases computed and selected) that the compiler
 * vectorises. Written as a careful C programmer would for this one case: sin/cos once per
 * heading, one aligned allocation for every table, the vehicle-1 rows laid out [target][heading]
 * so every inner-loop stream is unit stride, `restrict` pointers, the pair constants hoisted.
 *
 * bench_grid.py builds it twice, `cc -O3 -march=native -shared -fPIC` and the same with
 * -fno-trapping-math, and takes the faster as the reference. The second flag changes no result;
 * without it GCC 12 keeps the inner loop scalar ("control flow in loop": under the default
 * -ftrapping-math it will not if-convert the selects), about 1.8x slower. GCC contracts a*b+c
 * into FMA under -march=native, so values differ from the grid solver's at rounding level; the
 * benchmark checks that the best values agree.
 *
 * Array layouts (C order, double): pos (2, 2), y (n, 2), per-target arrays (n,), capture arrays
 * d_star, p_max, p_min, decay (n, 2, 2) indexed [target, lead, helper].
 * Returns the best value; *bi, *bk receive the best cell (first on ties, row-major order);
 * returns NaN if the tables cannot be allocated.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NTAB 12 /* tables of n * k doubles each, see below */

static double reward(double tau, double r_max, double deadline, double alpha, double beta)
{
    if (tau <= deadline)
        return r_max * (1.0 - alpha * tau / deadline);
    return r_max * (1.0 - alpha) * exp(-beta * (tau - deadline));
}

double grid_ref(int k, int n, const double *angles, const double *pos, const double *reach,
                const double *speeds, double t_end, const double *y, const double *r_max,
                const double *deadline, const double *alpha, const double *beta,
                const double *offset, const double *d_star, const double *p_max,
                const double *p_min, const double *decay, int *bi, int *bk)
{
    size_t nk = (size_t)n * (size_t)k;
    size_t kpad = ((size_t)k + 7) & ~(size_t)7;
    size_t bytes = (NTAB * nk + 4 * kpad) * sizeof(double);
    double *block = aligned_alloc(64, (bytes + 63) & ~(size_t)63);
    if (block == NULL)
        return NAN;
    /* [vehicle][target][heading] tables. */
    double *tt0 = block, *tt1 = tt0 + nk;   /* travel time d / V */
    double *lt0 = tt1 + nk, *lt1 = lt0 + nk; /* lead's travel (d - c)^+ / V */
    double *dd0 = lt1 + nk, *dd1 = dd0 + nk; /* distance at the horizon's end */
    double *rr0 = dd1 + nk, *rr1 = rr0 + nk; /* reward if this vehicle leads */
    double *gl0 = rr1 + nk;                  /* exp(k01 (V1 lt0 + d*01 - ref01)): 0 leads */
    double *gh1 = gl0 + nk;                  /* exp(-k01 (d1 - ref01)): 1 helps */
    double *gl1 = gh1 + nk;                  /* exp(k10 (V0 lt1 + d*10 - ref10)): 1 leads */
    double *gh0 = gl1 + nk;                  /* exp(-k10 (d0 - ref10)): 0 helps */
    double *ex = gh0 + nk;                   /* heading end points: ex0, ey0, ex1, ey1 */
    double *acc = ex;                        /* reused by the cell loop (k doubles) */
    double *tt[2] = {tt0, tt1}, *lt[2] = {lt0, lt1}, *dd[2] = {dd0, dd1}, *rr[2] = {rr0, rr1};
    double *gl[2] = {gl0, gl1}, *gh[2] = {gh0, gh1};

    for (int i = 0; i < 2; i++) {
        double *wx = ex + (size_t)(2 * i) * kpad, *wy = wx + kpad;
        for (int u = 0; u < k; u++) {
            wx[u] = pos[2 * i] + cos(angles[u]) * reach[i];
            wy[u] = pos[2 * i + 1] + sin(angles[u]) * reach[i];
        }
        for (int j = 0; j < n; j++) {
            double yx = y[2 * j], yy = y[2 * j + 1], v = speeds[i], c = offset[j];
            double *T = tt[i] + (size_t)j * k, *L = lt[i] + (size_t)j * k;
            double *D = dd[i] + (size_t)j * k, *R = rr[i] + (size_t)j * k;
            for (int u = 0; u < k; u++) {
                double dx = wx[u] - yx, dy = wy[u] - yy;
                double d = sqrt(dx * dx + dy * dy);
                double l = (d - c > 0.0 ? d - c : 0.0) / v;
                D[u] = d;
                T[u] = d / v;
                L[u] = l;
                R[u] = reward(t_end + l, r_max[j], deadline[j], alpha[j], beta[j]);
            }
        }
    }
    /* Split exponential per (lead a, helper b, target j); ref = middle of both exponents'
     * range so neither factor overflows (the choice of solvers/factored.py). */
    for (int a = 0; a < 2; a++) {
        int b = 1 - a;
        for (int j = 0; j < n; j++) {
            size_t o = (size_t)j * k;
            double ds = d_star[4 * j + 2 * a + b], kap = decay[4 * j + 2 * a + b];
            double vb = speeds[b], lo = INFINITY, hi = -INFINITY;
            const double *L = lt[a] + o, *D = dd[b] + o;
            for (int u = 0; u < k; u++) {
                double s = vb * L[u] + ds;
                lo = fmin(lo, fmin(s, D[u]));
                hi = fmax(hi, fmax(s, D[u]));
            }
            double ref = 0.5 * (lo + hi);
            double *G = gl[a] + o, *H = gh[b] + o;
            for (int u = 0; u < k; u++) {
                G[u] = exp(kap * (vb * L[u] + ds - ref));
                H[u] = exp(-kap * (D[u] - ref));
            }
        }
    }

    double best = -INFINITY, v0 = speeds[0], v1 = speeds[1];
    int b0 = 0, b1 = 0;
    for (int i0 = 0; i0 < k; i0++) {
        memset(acc, 0, (size_t)k * sizeof(double));
        for (int j = 0; j < n; j++) {
            size_t o = (size_t)j * k;
            const double t0 = tt0[o + i0], l0 = lt0[o + i0], d0 = dd0[o + i0];
            const double r0 = rr0[o + i0], g0 = gl0[o + i0], h0 = gh0[o + i0];
            const double ds01 = d_star[4 * j + 1], px01 = p_max[4 * j + 1];
            const double pn01 = p_min[4 * j + 1], dp01 = px01 - pn01;
            const double ds10 = d_star[4 * j + 2], px10 = p_max[4 * j + 2];
            const double pn10 = p_min[4 * j + 2], dp10 = px10 - pn10;
            const double vl0 = v1 * l0;
            const double *restrict T1 = tt1 + o, *restrict L1 = lt1 + o;
            const double *restrict D1 = dd1 + o, *restrict R1 = rr1 + o;
            const double *restrict G1 = gl1 + o, *restrict H1 = gh1 + o;
            double *restrict A = acc;
            for (int i1 = 0; i1 < k; i1++) {
                /* Every load and product unconditional, then selects: no control flow. */
                double h = D1[i1] - vl0;                       /* 0 leads, 1 helps */
                double q = pn01 + dp01 * (g0 * H1[i1]);
                double lead0 = r0 * ((h > 0.0 ? h : 0.0) < ds01 ? px01 : q);
                h = d0 - v0 * L1[i1];                          /* 1 leads, 0 helps */
                q = pn10 + dp10 * (G1[i1] * h0);
                double lead1 = R1[i1] * ((h > 0.0 ? h : 0.0) < ds10 ? px10 : q);
                A[i1] += T1[i1] < t0 ? lead1 : lead0;          /* ties: vehicle 0 leads */
            }
        }
        for (int i1 = 0; i1 < k; i1++) {
            if (acc[i1] > best) {
                best = acc[i1];
                b0 = i0;
                b1 = i1;
            }
        }
    }
    free(block);
    *bi = b0;
    *bk = b1;
    return best;
}
