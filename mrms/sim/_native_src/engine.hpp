// The closed loop of a leader-follower team, one compiled evaluation per stage.
//
// Same equations as mrms/sim/_fast.py (the Python fast mode) and the simple mode
// of mrms/sim/simulator.py; the layout of every buffer is written in
// mrms/sim/_native.py, which packs the specification (models, torque models,
// topology, law) and allocates every array this code reads or writes.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#if defined(_OPENMP)
#include <omp.h>
#endif

#include "dynamics.hpp"
#include "network.hpp"

namespace mrms {

// Relative margin inside a weight ball where the projection starts: Python's
// mrms.control.adaptive.BOUNDARY_RTOL (the module exports it; a test checks they agree).
constexpr double BOUNDARY_RTOL = 1e-9;

enum Law : int { LAW_PD = 1, LAW_NEURO = 2 };
enum Input : int { INPUT_ERROR = 0, INPUT_STATE = 1, INPUT_BOTH = 2 };

struct TorqueTerm {
    int kind = 0;      // 0 joint friction, 1 disturbance (sum of K sinusoids per joint)
    int K = 0;
    double smoothing = 1.0;
    std::vector<double> b, c;              // friction (m)
    std::vector<double> w, phase, amp;     // disturbance (m * K), joint-major
};

struct ArmRow {
    int nominal = 0, plant = 0;
    bool shared = false;  // nominal and plant have the same kinematics (set in setup())
    std::vector<TorqueTerm> terms;
};

struct Sparse {  // nonzero entries (row, col, value) of an (n, n) matrix
    std::vector<int> r, c;
    std::vector<double> v;
};

// An RK4 stage's adaptive weights, not materialized (issue 20): the stage reads its
// weights as θ0 + c · src (what a materialized Y[stage] would hold) block by block,
// and folds its weight derivative into the running combination acc += w · dθ (acc
// starts as K0's weight block, so it ends as K0 + 2K1 + 2K2 + K3 summed left to right,
// as the materialized step summed it) and, for the next stage, into next. Without
// this the nine whole-state buffers of a 64-follower team (175 weights per follower)
// overflow the L2 cache; with it the weights touched per step are θ0, acc, one stage
// derivative and the features, and the only weight buffers bound are those three
// (Y[0]'s, K[0]'s and K[1]'s weight blocks; stage_layout()).
struct StageWeights {
    const double* th0 = nullptr;  // Y[0]'s weights
    const double* src = nullptr;  // the previous stage's weight derivative
    double* acc = nullptr;        // running combination (K[0]'s weight block)
    double* next = nullptr;       // this stage's weight derivative (null: not needed)
    double c = 0, w = 0;
};

struct Engine {
    // sizes and settings
    int n = 0, m = 0, nq = 0, integrator = 0, kinematic = 0, law = 0, threads = 1;
    int received = 0;  // 1: errors from the bound received-state buffer
    double dt = 1e-3, lkp = 0, lkd = 0, bound = 1e6;
    std::vector<int> cont_q, cont_v;  // continuous joints: index of cos in q, index in v
    std::vector<Model> models;
    std::vector<ArmRow> arms;         // n + 1 rows, leader first
    // Scratch of one arm's dynamics (joint kinematics at its q, RNEA/ABA work arrays):
    // written in full by every arm before it is read, so one set per thread serves
    // every arm that thread computes. One set per arm row would make the working set
    // of a 65-arm team (about 7 KB of scratch per arm) overflow the L2 cache.
    std::vector<Work> work;           // one per thread
    std::vector<WorldKin> kin;        // one per thread
    // topology
    std::vector<double> bgain;        // (n) leader gains b_i
    std::vector<int> e_send, e_recv;  // edges j -> i (send -1: the leader)
    std::vector<double> e_w;
    Sparse Hinv, H;
    // consensus (distributed mode: Jacobi sweeps, eq. (46))
    int distributed = 0, sweeps = 0;
    Sparse adj;                       // Ā
    std::vector<double> inv_diag, t3; // (n), warm start (n, m)
    // law parameters
    std::vector<double> kp, kv, p12, p22;  // (n, m)
    int input = INPUT_ERROR, per_joint = 0, wrap = 0;
    int nf = 0, df = 0, nl = 0;        // features per joint (per-joint) or in total; input dims
    int l_per_joint = 0;               // leader estimator: one network per joint (nl nodes each)
    int saturate = 0;                  // sim.torque_limits: followers' torques clipped
    std::vector<double> tau_max;       // (n, m) limits [N·m] when saturating
    double rate_f = 0, rate_l = 0, rad_f = 0, rad_l = 0;
    std::vector<double> f_center, f_inv_w, f_zc;  // dense: zc (nf, df); per-joint: zc (2, m, nf)
    std::vector<double> l_center, l_inv_w, l_zc;  // leader: dense (nl, 2m); per-joint (2, m, nl)
    std::vector<double> s_home, q_home;
    // layout
    int arm_y = 0, arm_k = 0, n_ad = 0, ly = 0, lk = 0, th_f = 0, th_l = 0;
    // lengths of the bound Y, K and acc buffers (stage_layout())
    long long y_len = 0, k_len = 0, acc_len = 0;
    // bound buffers (owned by Python). Only Y[0] holds weights; K[0] and, with RK4, K[1]
    // hold weight derivatives (StageWeights); every other stage is its arm rows alone
    double* Y[4] = {nullptr, nullptr, nullptr, nullptr};
    double* K[4] = {nullptr, nullptr, nullptr, nullptr};
    double* acc = nullptr;             // (arm_k) RK4 combination of the arm rows
    double *E = nullptr, *tau_all = nullptr, *a_cmd = nullptr, *al_est = nullptr;
    double *tab_q = nullptr, *tab_v = nullptr, *tab_a = nullptr;  // (3, chunk, nq | m)
    int chunk = 0;
    double* recv_buf = nullptr;        // (n_edges, nq + m)
    // recorder
    double *r_t = nullptr, *r_q = nullptr, *r_dq = nullptr, *r_tau = nullptr, *r_ep = nullptr,
           *r_ev = nullptr, *r_qd = nullptr, *r_la = nullptr, *r_lae = nullptr, *r_tfn = nullptr,
           *r_tln = nullptr;
    int n_rec = 0;
    // work arrays
    std::vector<double> xf, phi_f, phi_l, xl, h, rhs, t3buf, S, grad, extra, qd_tmp, diff;
    // one follower's (m · nf) and the leader estimator's (m · nl) stage weights and
    // derivatives when a stage's weights are not materialized (StageWeights)
    std::vector<double> th_blk, d_blk, tl_blk, dl_blk;

    void setup();
    // the stage pointers into the bound Y, K buffers of y_len, k_len doubles: Euler uses
    // Y[0] (ly), K[0] (lk); RK4 also Y[1..3] (arm_y each), K[1] (lk), K[2..3] (arm_k each)
    void stage_layout(double* yb, double* kb);
    // K[stage] = f(Y[stage]); with sw, the weights are read and their derivative folded
    // as sw says (RK4 stages 1-3 of step()) and only the arm rows of Y, K are used
    void evaluate(int stage, double t, int which, int row, bool base,
                  const StageWeights* sw = nullptr);
    // follower i's RNEA on its nominal model and ABA on its plant, in thread tid's scratch
    void follower_dynamics(int i, int tid, double t, const double* y, double* k);
    void errors(const double* y);
    void law_eval(const double* y, double* k, bool base, const StageWeights* sw);
    void adaptive_rates();
    // sw's weights of one block [off, off + size) into out
    void stage_block(const StageWeights& sw, int off, int size, double* out) const;
    // leader estimator (32) at x = [s_l, q̇_l] (2m): features ph (nl dense, m * nl per
    // joint) and estimate a = θ̂_l φ_l (m); the same arithmetic for the live leader state
    // and for what each follower holds of it (network)
    void leader_estimate(const double* tl, const double* x, double* ph, double* a) const;
    void extra_torque(const ArmRow& a, double t, const double* v, double* out) const;
    void clip(double* y);
    void step(double t, int row);
    void record(int rk, double t, int row);
    bool diverged(const double* y) const;
    // state helpers
    void difference(const double* q0, const double* q1, double* out) const;  // q1 ⊖ q0
    void integrate(const double* q, const double* v, double c, double* out) const;
    void axpy_arms(const double* y, double c, const double* k, double* out) const;
    void coords(const double* q, double* s) const;  // s_home + (q ⊖ q_home) or q
    // the Python callable that fills recv_buf (issue 18's network layer), may be null
    void* received_callback = nullptr;
    int (*call_received)(void* cb, double t, int stage) = nullptr;
    // the network layer (network.hpp; off unless bound)
    Net net;
    long long cur_k = 0;  // the step being evaluated (set by the run loop)
    void net_setup();
    void net_send(long long k, const double* y);
    void net_deliver(long long g);
    void net_ages(long long k);
    void net_errors(const double* y);
    void net_leader();
    void live_errors(const double* y, double* out);
};

inline void Engine::setup() {
    arm_y = (n + 1) * (nq + m);
    arm_k = (n + 1) * 2 * m;
    if (law == LAW_NEURO) {
        th_f = n * m * nf;  // per follower (m, nf): per-joint diagonal blocks or dense rows
        th_l = m * nl;
    } else {
        th_f = th_l = 0;
    }
    n_ad = th_f + th_l;
    ly = arm_y + n_ad;
    lk = arm_k + n_ad;
    const bool rk4 = integrator != 0;
    y_len = ly + (rk4 ? 3LL * arm_y : 0);
    k_len = lk + (rk4 ? lk + 2LL * arm_k : 0);
    acc_len = rk4 ? arm_k : 0;
    int nj = 1;
    for (int i = 0; i <= n; ++i) {
        ArmRow& a = arms[i];
        a.shared = same_kinematics(models[a.nominal], models[a.plant]);
        nj = std::max(nj, static_cast<int>(std::max(models[a.plant].joints.size(),
                                                    models[a.nominal].joints.size())) + 1);
    }
    const int sets = std::max(threads, 1);
    work.resize(sets);
    kin.resize(sets);
    for (int s = 0; s < sets; ++s) {
        work[s].resize(nj);
        kin[s].resize(nj);
    }
    xf.assign(static_cast<size_t>(n) * (df > 0 ? df : 1), 0.0);
    phi_f.assign(static_cast<size_t>(per_joint ? m * nf : nf) + 1, 0.0);  // one follower's
    phi_l.assign(static_cast<size_t>(l_per_joint ? m * nl : nl) + 1, 0.0);
    xl.assign(2 * m, 0.0);
    h.assign(n * m, 0.0);
    rhs.assign(n * m, 0.0);
    t3.assign(n * m, 0.0);
    t3buf.assign(n * m, 0.0);
    S.assign(n * m, 0.0);
    grad.assign((n + 1) * m, 0.0);
    extra.assign((n + 1) * m, 0.0);
    qd_tmp.assign((n + 1) * m, 0.0);
    diff.assign(m, 0.0);
    const int per = n > 0 ? th_f / n : 0;
    th_blk.assign(static_cast<size_t>(per) + 1, 0.0);
    d_blk.assign(static_cast<size_t>(per) + 1, 0.0);
    tl_blk.assign(static_cast<size_t>(th_l) + 1, 0.0);
    dl_blk.assign(static_cast<size_t>(th_l) + 1, 0.0);
}

inline void Engine::difference(const double* q0, const double* q1, double* out) const {
    if (cont_q.empty()) {
        for (int j = 0; j < m; ++j) out[j] = q1[j] - q0[j];
        return;
    }
    // 1-DoF joints: q and v indices differ only by the continuous joints before them
    int c = 0, iq = 0;
    for (int j = 0; j < m; ++j) {
        if (c < static_cast<int>(cont_v.size()) && cont_v[c] == j) {
            const int k = cont_q[c];
            const double c0 = q0[k], s0 = q0[k + 1], c1 = q1[k], s1 = q1[k + 1];
            out[j] = std::atan2(c0 * s1 - s0 * c1, c0 * c1 + s0 * s1);
            ++c;
            iq = k + 2;
        } else {
            out[j] = q1[iq] - q0[iq];
            ++iq;
        }
    }
}

inline void Engine::integrate(const double* q, const double* v, double cf, double* out) const {
    // out = q ⊕ cf v (out may alias q)
    if (cont_q.empty()) {
        for (int j = 0; j < m; ++j) out[j] = q[j] + cf * v[j];
        return;
    }
    int c = 0, iq = 0;
    for (int j = 0; j < m; ++j) {
        const double dv = cf * v[j];
        if (c < static_cast<int>(cont_v.size()) && cont_v[c] == j) {
            const int k = cont_q[c];
            const double co = q[k], si = q[k + 1];
            const double dc = std::cos(dv), ds = std::sin(dv);
            const double nc = co * dc - si * ds, ns = si * dc + co * ds;
            const double norm = std::hypot(nc, ns);
            out[k] = nc / norm;
            out[k + 1] = ns / norm;
            ++c;
            iq = k + 2;
        } else {
            out[iq] = q[iq] + dv;
            ++iq;
        }
    }
}

inline void Engine::coords(const double* q, double* s) const {
    if (!wrap) {
        for (int j = 0; j < m; ++j) s[j] = q[j];
        return;
    }
    difference(q_home.data(), q, s);
    for (int j = 0; j < m; ++j) s[j] = s_home[j] + s[j];
}

inline void Engine::stage_block(const StageWeights& sw, int off, int size, double* out) const {
    const double* a = sw.th0 + off;
    const double* b = sw.src + off;
    const double c = sw.c;
    for (int q = 0; q < size; ++q) out[q] = a[q] + c * b[q];  // as Y[stage] would hold it
}

inline void Engine::axpy_arms(const double* y, double c, const double* k, double* out) const {
    // out = y ⊕ c k over the arm rows (configurations on the manifold); the weights of
    // a stage are read through StageWeights, not written here
    const int rq = nq + m, rk = 2 * m;
    if (cont_q.empty()) {
        for (int i = 0; i <= n; ++i) {
            const double* yi = y + i * rq;
            const double* ki = k + i * rk;
            double* oi = out + i * rq;
            for (int j = 0; j < 2 * m; ++j) oi[j] = yi[j] + c * ki[j];
        }
    } else {
        for (int i = 0; i <= n; ++i) {
            const double* yi = y + i * rq;
            const double* ki = k + i * rk;
            double* oi = out + i * rq;
            integrate(yi, ki, c, oi);
            for (int j = 0; j < m; ++j) oi[nq + j] = yi[nq + j] + c * ki[m + j];
        }
    }
}

inline void Engine::extra_torque(const ArmRow& a, double t, const double* v, double* out) const {
    for (int j = 0; j < m; ++j) out[j] = 0.0;
    for (const TorqueTerm& term : a.terms) {
        if (term.kind == 0) {
            for (int j = 0; j < m; ++j)
                out[j] -= term.b[j] * v[j] + term.c[j] * std::tanh(v[j] / term.smoothing);
        } else {
            for (int j = 0; j < m; ++j) {
                double s = 0;
                for (int r = 0; r < term.K; ++r) {
                    const int idx = j * term.K + r;
                    s += term.amp[idx] * std::sin(term.w[idx] * t + term.phase[idx]);
                }
                out[j] += s;
            }
        }
    }
}

inline void Engine::live_errors(const double* y, double* out) {
    // (11) of the live states into out (n, 2m)
    const int rq = nq + m, w2 = 2 * m;
    for (int i = 0; i < n * w2; ++i) out[i] = 0.0;
    const int ne = static_cast<int>(e_w.size());
    double* d = diff.data();
    for (int e = 0; e < ne; ++e) {
        const int i = e_recv[e], j = e_send[e];
        const double* xi = y + (i + 1) * rq;
        const double* xj = y + (j + 1) * rq;
        const double w = e_w[e];
        double* Ei = out + i * w2;
        difference(xj, xi, d);
        for (int k = 0; k < m; ++k) Ei[k] += w * d[k];
        for (int k = 0; k < m; ++k) Ei[m + k] += w * (xi[nq + k] - xj[nq + k]);
    }
}

inline void Engine::errors(const double* y) {
    // E = [E_p, E_v], (n, 2m): e_i = Σ_{edges j -> i} w (x_i ⊖ x_j) (11)
    if (net.on) { net_errors(y); return; }
    const int rq = nq + m, w2 = 2 * m;
    for (int i = 0; i < n * w2; ++i) E[i] = 0.0;
    const int ne = static_cast<int>(e_w.size());
    double* d = diff.data();
    for (int e = 0; e < ne; ++e) {
        const int i = e_recv[e], j = e_send[e];
        const double* xi = y + (i + 1) * rq;
        const double* xj = received ? recv_buf + e * rq : y + (j + 1) * rq;
        const double w = e_w[e];
        double* Ei = E + i * w2;
        difference(xj, xi, d);
        for (int k = 0; k < m; ++k) Ei[k] += w * d[k];
        for (int k = 0; k < m; ++k) Ei[m + k] += w * (xi[nq + k] - xj[nq + k]);
    }
}

inline void sparse_apply(const Sparse& A, const double* x, double* out, int n, int m) {
    // out (n, m) = A x for x (n, m)
    for (int i = 0; i < n * m; ++i) out[i] = 0.0;
    const int nz = static_cast<int>(A.v.size());
    for (int z = 0; z < nz; ++z) {
        const double a = A.v[z];
        const double* xr = x + A.c[z] * m;
        double* o = out + A.r[z] * m;
        for (int k = 0; k < m; ++k) o[k] += a * xr[k];
    }
}

inline void Engine::stage_layout(double* yb, double* kb) {
    for (int s = 0; s < 4; ++s) Y[s] = K[s] = nullptr;
    Y[0] = yb;
    K[0] = kb;
    if (integrator == 0) return;
    for (int s = 1; s < 4; ++s) Y[s] = yb + ly + static_cast<size_t>(s - 1) * arm_y;
    K[1] = kb + lk;
    K[2] = kb + 2 * static_cast<size_t>(lk);
    K[3] = K[2] + arm_k;
}

inline void Engine::clip(double* y) {
    // NeuroSyncController.project: every weight matrix outside its ball back onto it
    if (law != LAW_NEURO) return;
    double* th = y + arm_y;
    const int per = th_f / n;
    const double rf2 = rad_f * rad_f, rl2 = rad_l * rad_l;
    for (int i = 0; i < n; ++i) {
        double* t = th + i * per;
        double sq = 0;
        for (int k = 0; k < per; ++k) sq += t[k] * t[k];
        if (sq > rf2) {
            const double s = std::sqrt(rf2 / sq);
            for (int k = 0; k < per; ++k) t[k] *= s;
        }
    }
    double* tl = th + th_f;
    double sq = 0;
    for (int k = 0; k < th_l; ++k) sq += tl[k] * tl[k];
    if (sq > rl2) {
        const double s = std::sqrt(rl2 / sq);
        for (int k = 0; k < th_l; ++k) tl[k] *= s;
    }
}

// projected_update for one weight block: the outward radial part removed on the ball
inline void project_block(const double* th, double* d, int size, double radius) {
    double sq = 0;
    for (int k = 0; k < size; ++k) sq += th[k] * th[k];
    const double r = radius * (1.0 - BOUNDARY_RTOL);
    if (!(sq >= r * r)) return;
    double ip = 0;
    for (int k = 0; k < size; ++k) ip += th[k] * d[k];
    if (!(ip > 0.0)) return;
    const double f = ip / sq;
    for (int k = 0; k < size; ++k) d[k] -= f * th[k];
}

inline void fold(const StageWeights& sw, int off, int size, const double* d) {
    // a stage's projected weight derivative d of block [off, off + size): acc += w d and,
    // when a later stage reads it, next = d (after this block's last read of src)
    double* a = sw.acc + off;
    const double w = sw.w;
    for (int q = 0; q < size; ++q) a[q] = a[q] + w * d[q];
    if (sw.next != nullptr) {
        double* o = sw.next + off;
        for (int q = 0; q < size; ++q) o[q] = d[q];
    }
}

inline void Engine::leader_estimate(const double* tl, const double* x, double* ph,
                                    double* a) const {
    const int w2 = 2 * m;
    if (l_per_joint) {  // joint j's network sees (s_l,j, q̇_l,j) only
        const double* zca = l_zc.data();
        const double* zcb = zca + m * nl;
        for (int j = 0; j < m; ++j) {
            const double za = (x[j] - l_center[j]) * l_inv_w[j];
            const double zb = (x[m + j] - l_center[m + j]) * l_inv_w[m + j];
            double s = 0;
            for (int f = 0; f < nl; ++f) {
                const double u = za - zca[j * nl + f], v = zb - zcb[j * nl + f];
                const double p = std::exp(-(u * u + v * v));
                ph[j * nl + f] = p;
                s += tl[j * nl + f] * p;
            }
            a[j] = s;
        }
        return;
    }
    for (int f = 0; f < nl; ++f) {
        double s = 0;
        const double* zc = &l_zc[f * w2];
        for (int d = 0; d < w2; ++d) {
            const double z = (x[d] - l_center[d]) * l_inv_w[d] - zc[d];
            s += z * z;
        }
        ph[f] = std::exp(-s);
    }
    for (int j = 0; j < m; ++j) {
        double s = 0;
        const double* t = tl + j * nl;
        for (int f = 0; f < nl; ++f) s += t[f] * ph[f];
        a[j] = s;
    }
}

inline void Engine::adaptive_rates() {
    // adaptive laws (42), (44): S = P21 E_p + P22 E_v; rates g = r_f Hᵀ S (n, m) and
    // gl = −r_l bᵀ S (m) after it in grad (from the errors E alone)
    const int w2 = 2 * m;
    for (int i = 0; i < n; ++i) {
        const double* Ei = E + i * w2;
        for (int j = 0; j < m; ++j) S[i * m + j] = p12[i * m + j] * Ei[j] + p22[i * m + j] * Ei[m + j];
    }
    double* g = grad.data();
    for (int i = 0; i < n * m; ++i) g[i] = 0.0;
    const int nz = static_cast<int>(H.v.size());
    for (int z = 0; z < nz; ++z) {  // (Hᵀ S)_c += H_rc S_r
        const double a = H.v[z];
        const double* sr = &S[H.r[z] * m];
        double* o = g + H.c[z] * m;
        for (int j = 0; j < m; ++j) o[j] += a * sr[j];
    }
    for (int i = 0; i < n * m; ++i) g[i] *= rate_f;
    double* gl = g + n * m;
    for (int j = 0; j < m; ++j) gl[j] = 0.0;
    if (!net.on)
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < m; ++j) gl[j] += bgain[i] * S[i * m + j];
    for (int j = 0; j < m; ++j) gl[j] *= -rate_l;
}

inline void Engine::law_eval(const double* y, double* k, bool base, const StageWeights* sw) {
    // commanded accelerations a_cmd (n, m) and, for the neuro law, the weight derivatives
    const int w2 = 2 * m, rq = nq + m;
    double* r = rhs.data();
    if (law == LAW_NEURO) {
        // a stage with sw has its arm rows alone in y: its weights come from sw
        const double* th = sw != nullptr ? nullptr : y + arm_y;
        const double* tl = nullptr;
        if (sw != nullptr) {
            stage_block(*sw, th_f, th_l, tl_blk.data());
            tl = tl_blk.data();
        } else {
            tl = th + th_f;
        }
        // leader estimator (32): x_l = [s_l, q̇_l]
        const double* yl = y;
        coords(yl, xl.data());
        for (int j = 0; j < m; ++j) xl[m + j] = yl[nq + j];
        leader_estimate(tl, xl.data(), phi_l.data(), al_est);
        // follower inputs and features (23), outputs (25), and then at once, while the
        // follower's weights and features are in cache, its weight derivative (42), (43)
        adaptive_rates();
        const double* g = grad.data();
        const int per = m * nf;
        for (int i = 0; i < n; ++i) {
            const double* Ei = E + i * w2;
            double* x = &xf[i * df];
            if (input == INPUT_ERROR) {
                for (int d = 0; d < w2; ++d) x[d] = Ei[d];
            } else {
                const double* yi = y + (i + 1) * rq;
                double* xs = input == INPUT_STATE ? x : x + w2;
                if (input == INPUT_BOTH)
                    for (int d = 0; d < w2; ++d) x[d] = Ei[d];
                coords(yi, xs);
                for (int j = 0; j < m; ++j) xs[m + j] = yi[nq + j];
            }
            double* ph = phi_f.data();  // this follower's features
            const double* ti = nullptr;
            if (sw != nullptr) {
                stage_block(*sw, i * per, per, th_blk.data());
                ti = th_blk.data();
            } else {
                ti = th + i * per;
            }
            double* hi = &h[i * m];
            if (per_joint) {
                const double* zca = f_zc.data();
                const double* zcb = zca + m * nf;
                for (int j = 0; j < m; ++j) {
                    const double za = (x[j] - f_center[j]) * f_inv_w[j];
                    const double zb = (x[m + j] - f_center[m + j]) * f_inv_w[m + j];
                    double s = 0;
                    for (int f = 0; f < nf; ++f) {
                        const double a = za - zca[j * nf + f], b = zb - zcb[j * nf + f];
                        const double p = std::exp(-(a * a + b * b));
                        ph[j * nf + f] = p;
                        s += ti[j * nf + f] * p;
                    }
                    hi[j] = s;
                }
            } else {
                for (int f = 0; f < nf; ++f) {
                    double s = 0;
                    const double* zc = &f_zc[f * df];
                    for (int d = 0; d < df; ++d) {
                        const double z = (x[d] - f_center[d]) * f_inv_w[d] - zc[d];
                        s += z * z;
                    }
                    ph[f] = std::exp(-s);
                }
                for (int j = 0; j < m; ++j) {
                    double s = 0;
                    const double* t = ti + j * nf;
                    for (int f = 0; f < nf; ++f) s += t[f] * ph[f];
                    hi[j] = s;
                }
            }
            double* d = sw != nullptr ? d_blk.data() : k + arm_k + i * per;
            for (int j = 0; j < m; ++j) {
                const double gij = g[i * m + j];
                const double* pj = per_joint ? ph + j * nf : ph;
                for (int f = 0; f < nf; ++f) d[j * nf + f] = gij * pj[f];
            }
            project_block(ti, d, per, rad_f);  // (43)
            if (sw != nullptr) fold(*sw, i * per, per, d);
        }
        // (37)-(39): H τ3 = b ⊗ â_l − Kp E_p − Kv E_v
        if (!net.on) {
            for (int i = 0; i < n; ++i) {
                const double* Ei = E + i * w2;
                for (int j = 0; j < m; ++j)
                    r[i * m + j] = bgain[i] * al_est[j] - kp[i * m + j] * Ei[j] - kv[i * m + j] * Ei[m + j];
            }
        } else {
            // network: follower i's estimator reads the leader state it holds,
            // â_l^i = θ̂_l φ_l(x̂_l^i), and its feed-forward is b_i â_l^i where it holds one
            double* x = net.xrx.data();
            double* a = net.xrx.data() + w2;
            const int pl = l_per_joint ? m * nl : nl;
            for (int i = 0; i < n; ++i) {
                const double gi = net.lead_gain[i];
                double* ph = &net.phi_rx[static_cast<size_t>(i) * pl];
                const double* Ei = E + i * w2;
                if (gi == 0.0) {
                    for (int f = 0; f < pl; ++f) ph[f] = 0.0;
                    for (int j = 0; j < m; ++j)
                        r[i * m + j] = -kp[i * m + j] * Ei[j] - kv[i * m + j] * Ei[m + j];
                    continue;
                }
                const double* xl_i = &net.lead_x[static_cast<size_t>(i) * rq];
                coords(xl_i, x);
                for (int j = 0; j < m; ++j) x[m + j] = xl_i[nq + j];
                leader_estimate(tl, x, ph, a);
                for (int j = 0; j < m; ++j)
                    r[i * m + j] = gi * a[j] - kp[i * m + j] * Ei[j] - kv[i * m + j] * Ei[m + j];
            }
        }
    } else {
        for (int i = 0; i < n; ++i) {
            const double* Ei = E + i * w2;
            for (int j = 0; j < m; ++j)
                r[i * m + j] = -kp[i * m + j] * Ei[j] - kv[i * m + j] * Ei[m + j];
        }
    }
    if (!distributed) {
        sparse_apply(Hinv, r, a_cmd, n, m);
    } else if (net.on) {
        // network: one Jacobi update (46) with the neighbours' τ3 as received
        double* t = t3.data();
        for (int i = 0; i < n * m; ++i) t[i] = r[i];
        const int ne = static_cast<int>(e_w.size());
        for (int e = 0; e < ne; ++e) {
            if (e_send[e] < 0 || net.held[e] < 0) continue;
            const double w = e_w[e];
            const double* h3 = net.held_t3 + static_cast<size_t>(e) * m;
            double* o = t + e_recv[e] * m;
            for (int j = 0; j < m; ++j) o[j] += w * h3[j];
        }
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < m; ++j) t[i * m + j] *= inv_diag[i];
        for (int i = 0; i < n * m; ++i) a_cmd[i] = t[i];
    } else {
        double* t = t3.data();
        double* tb = t3buf.data();
        for (int s = 0; s < sweeps; ++s) {
            sparse_apply(adj, t, tb, n, m);
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < m; ++j) t[i * m + j] = (tb[i * m + j] + r[i * m + j]) * inv_diag[i];
        }
        for (int i = 0; i < n * m; ++i) a_cmd[i] = t[i];
    }
    if (law != LAW_NEURO) return;
    for (int i = 0; i < n * m; ++i) a_cmd[i] -= h[i];  // (29): τ3 − ĥ
    // (44): the leader estimator's weights (the followers' (42) are done above)
    const double* tl = sw != nullptr ? tl_blk.data() : y + arm_y + th_f;
    double* dtl = sw != nullptr ? dl_blk.data() : k + arm_k + th_f;
    const double* gl = grad.data() + n * m;
    if (!net.on) {
        for (int j = 0; j < m; ++j) {
            const double* pl = l_per_joint ? &phi_l[j * nl] : phi_l.data();
            for (int f = 0; f < nl; ++f) dtl[j * nl + f] = gl[j] * pl[f];
        }
    } else {
        // (44) with every follower's own regressor: −r_l Σ_i b_i S_i φ_l(x̂_l^i)ᵀ
        // (per joint: joint j's block sees only joint j's features of x̂_l^i)
        const int pl = l_per_joint ? m * nl : nl;
        for (int k = 0; k < m * nl; ++k) dtl[k] = 0.0;
        for (int i = 0; i < n; ++i) {
            const double gi = net.lead_gain[i];
            if (gi == 0.0) continue;
            const double* ph = &net.phi_rx[static_cast<size_t>(i) * pl];
            for (int j = 0; j < m; ++j) {
                const double c = -rate_l * gi * S[i * m + j];
                const double* pj = l_per_joint ? ph + j * nl : ph;
                for (int f = 0; f < nl; ++f) dtl[j * nl + f] += c * pj[f];
            }
        }
    }
    project_block(tl, dtl, th_l, rad_l);  // (45)
    if (sw != nullptr) fold(*sw, th_f, th_l, dtl);
    (void)base;
}

inline void Engine::evaluate(int stage, double t, int which, int row, bool base,
                             const StageWeights* sw) {
    double* y = Y[stage];
    double* k = K[stage];
    if (base) clip(y);
    const size_t tr = static_cast<size_t>(which) * chunk + row;
    const double* qd = tab_q + tr * nq;
    const double* vd = tab_v + tr * m;
    const double* ad = tab_a + tr * m;
    double* ql = y;
    double* vl = y + nq;
    double* tl = tau_all;
    const ArmRow& L = arms[0];
    if (kinematic) {
        for (int j = 0; j < nq; ++j) ql[j] = qd[j];
        for (int j = 0; j < m; ++j) vl[j] = vd[j];
        for (int j = 0; j < m; ++j) k[m + j] = ad[j];
        world_kinematics(models[L.plant], kin[0], ql);
        rnea_world(models[L.plant], kin[0], work[0], vl, ad, tl);
        extra_torque(L, t, vl, &extra[0]);
        for (int j = 0; j < m; ++j) tl[j] -= extra[j];
    } else {
        double* ac = &qd_tmp[0];
        difference(ql, qd, ac);
        for (int j = 0; j < m; ++j) ac[j] = ad[j] + lkp * ac[j] + lkd * (vd[j] - vl[j]);
        world_kinematics(models[L.nominal], kin[0], ql);
        rnea_world(models[L.nominal], kin[0], work[0], vl, ac, tl);
        extra_torque(L, t, vl, &extra[0]);
        for (int j = 0; j < m; ++j) extra[j] += tl[j];
        if (!L.shared) world_kinematics(models[L.plant], kin[0], ql);
        aba_world(models[L.plant], kin[0], work[0], vl, &extra[0], k + m);
    }
    for (int j = 0; j < m; ++j) k[j] = vl[j];
    if (received && call_received != nullptr) {
        if (call_received(received_callback, t, stage) != 0) throw std::runtime_error("callback");
    }
    if (net.on) {
        const long long g = cur_k * net.S + stage;
        if (base) net_send(cur_k, y);
        net_deliver(g);
        if (base) net_ages(cur_k);
        net_leader();
    }
    errors(y);
    law_eval(y, k, base, sw);
    if (net.on && base && net.distributed)
        for (int i = 0; i < n * m; ++i) net.tau3_last[i] = t3[i];
    // every follower: τ = RNEA0(q, q̇, a_cmd) (29), q̈ = ABA_true(q, q̇, τ + τ_extra).
    // One thread runs a plain loop: an OpenMP region, even of one thread, allocates and
    // frees its team on every entry (libgomp), and this runs once per stage.
#if defined(_OPENMP)
    if (threads > 1) {
#pragma omp parallel for num_threads(threads) schedule(static)
        for (int i = 1; i <= n; ++i) follower_dynamics(i, omp_get_thread_num(), t, y, k);
        return;
    }
#endif
    for (int i = 1; i <= n; ++i) follower_dynamics(i, 0, t, y, k);
}

inline void Engine::follower_dynamics(int i, int tid, double t, const double* y, double* k) {
    const int rq = nq + m, w2 = 2 * m;
    WorldKin& KN = kin[tid];
    Work& W = work[tid];
    const ArmRow& A = arms[i];
    const double* qi = y + i * rq;
    const double* vi = qi + nq;
    double* ti = tau_all + i * m;
    double* ki = k + i * w2;
    world_kinematics(models[A.nominal], KN, qi);
    rnea_world(models[A.nominal], KN, W, vi, a_cmd + (i - 1) * m, ti);
    if (saturate) {  // sim.torque_limits: min then max, as the Python loops
        const double* u = &tau_max[(i - 1) * m];
        for (int j = 0; j < m; ++j) ti[j] = std::max(std::min(ti[j], u[j]), -u[j]);
    }
    double* ex = &extra[i * m];
    extra_torque(A, t, vi, ex);
    for (int j = 0; j < m; ++j) ex[j] += ti[j];
    if (!A.shared) world_kinematics(models[A.plant], KN, qi);
    aba_world(models[A.plant], KN, W, vi, ex, ki + m);
    for (int j = 0; j < m; ++j) ki[j] = vi[j];
}

inline bool Engine::diverged(const double* y) const {
    for (int i = 0; i < arm_y; ++i)
        if (!(std::fabs(y[i]) <= bound)) return true;
    return false;
}

inline void Engine::record(int rk, double t, int row) {
    const int rq = nq + m;
    const double* y = Y[0];
    const double* k = K[0];
    r_t[rk] = t;
    for (int i = 0; i <= n; ++i) {
        for (int j = 0; j < nq; ++j) r_q[(static_cast<size_t>(rk) * (n + 1) + i) * nq + j] = y[i * rq + j];
        for (int j = 0; j < m; ++j) {
            r_dq[(static_cast<size_t>(rk) * (n + 1) + i) * m + j] = y[i * rq + nq + j];
            r_tau[(static_cast<size_t>(rk) * (n + 1) + i) * m + j] = tau_all[i * m + j];
        }
    }
    const double* Er = E;
    if (net.on) {
        // the recorded e_p, e_v are the true errors of the states; the law's go to net_e
        live_errors(y, net.true_e.data());
        Er = net.true_e.data();
        const int E_ = net.E, w2 = 2 * m;
        for (int e = 0; e < E_; ++e)
            net.r_held[static_cast<size_t>(rk) * E_ + e] =
                net.held[e] >= 0 ? static_cast<double>(net.held[e]) * dt
                                 : std::numeric_limits<double>::quiet_NaN();
        for (int c = 0; c < 5 * E_; ++c)
            net.r_count[static_cast<size_t>(rk) * 5 * E_ + c] = static_cast<double>(net.counters[c]);
        for (int s2 = 0; s2 <= n; ++s2)
            net.r_bc[static_cast<size_t>(rk) * (n + 1) + s2] = static_cast<double>(net.broadcasts[s2]);
        for (int c = 0; c < n * w2; ++c) net.r_e[static_cast<size_t>(rk) * n * w2 + c] = E[c];
    }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            r_ep[(static_cast<size_t>(rk) * n + i) * m + j] = Er[i * 2 * m + j];
            r_ev[(static_cast<size_t>(rk) * n + i) * m + j] = Er[i * 2 * m + m + j];
        }
    const double* qd = tab_q + static_cast<size_t>(row) * nq;
    for (int j = 0; j < nq; ++j) r_qd[static_cast<size_t>(rk) * nq + j] = qd[j];
    for (int j = 0; j < m; ++j) {
        r_la[static_cast<size_t>(rk) * m + j] = k[m + j];
        r_lae[static_cast<size_t>(rk) * m + j] =
            law == LAW_NEURO ? al_est[j] : std::numeric_limits<double>::quiet_NaN();
    }
    if (law == LAW_NEURO) {
        const double* th = y + arm_y;
        const int per = th_f / n;
        for (int i = 0; i < n; ++i) {
            double sq = 0;
            for (int q = 0; q < per; ++q) sq += th[i * per + q] * th[i * per + q];
            r_tfn[static_cast<size_t>(rk) * n + i] = std::sqrt(sq);
        }
        double sq = 0;
        for (int q = 0; q < th_l; ++q) sq += th[th_f + q] * th[th_f + q];
        r_tln[rk] = std::sqrt(sq);
    }
}

inline void Engine::step(double t, int row) {
    double* y = Y[0];
    if (integrator == 0) {
        // semi-implicit Euler: q̇ += dt q̈, θ += dt θ̇, then q ⊕= dt q̇
        const double* k = K[0];
        const int rq = nq + m, rk = 2 * m;
        for (int i = 0; i <= n; ++i) {
            double* yi = y + i * rq;
            const double* ki = k + i * rk;
            for (int j = 0; j < m; ++j) yi[nq + j] += dt * ki[m + j];
            integrate(yi, yi + nq, dt, yi);
        }
        for (int j = 0; j < n_ad; ++j) y[arm_y + j] += dt * k[arm_k + j];
        return;
    }
    const double hh = 0.5 * dt;
    // the weights of stages 1-3 are not materialized (StageWeights): stage 1 reads
    // θ0 + hh K0 from K[0]'s weight block, which then becomes the running combination;
    // stages 2 and 3 read θ0 + c K_{s-1} from K[1]'s, which stage 2 overwrites in place
    double* acc_w = K[0] + arm_k;
    double* k1_w = K[1] + arm_k;
    StageWeights sw;
    sw.th0 = y + arm_y;
    sw.acc = acc_w;
    sw.src = acc_w; sw.next = k1_w; sw.c = hh; sw.w = 2.0;
    axpy_arms(y, hh, K[0], Y[1]);
    evaluate(1, t + hh, 1, row, false, &sw);
    sw.src = k1_w; sw.next = k1_w; sw.c = hh; sw.w = 2.0;
    axpy_arms(y, hh, K[1], Y[2]);
    evaluate(2, t + hh, 1, row, false, &sw);
    sw.src = k1_w; sw.next = nullptr; sw.c = dt; sw.w = 1.0;
    axpy_arms(y, dt, K[2], Y[3]);
    evaluate(3, t + dt, 2, row, false, &sw);
    for (int j = 0; j < arm_k; ++j) acc[j] = K[0][j] + 2.0 * K[1][j] + 2.0 * K[2][j] + K[3][j];
    axpy_arms(y, dt / 6.0, acc, y);
    const double c6 = dt / 6.0;
    for (int j = 0; j < n_ad; ++j) y[arm_y + j] = y[arm_y + j] + c6 * acc_w[j];
}

inline void Engine::net_setup() {
    net.lead_x.assign(static_cast<size_t>(n) * (nq + m), 0.0);
    net.lead_gain.assign(n, 0.0);
    const int pl = l_per_joint ? m * nl : nl;  // leader features per follower
    net.phi_rx.assign(static_cast<size_t>(n) * (pl > 0 ? pl : 1), 0.0);
    net.true_e.assign(static_cast<size_t>(n) * 2 * m, 0.0);
    net.xrx.assign(3 * m, 0.0);  // x̂_l^i = [s, q̇] and its estimate â_l^i
    net.lead_edge.assign(n, -1);
    const int ne = static_cast<int>(e_w.size());
    for (int e = 0; e < ne; ++e)
        if (e_send[e] < 0) net.lead_edge[e_recv[e]] = e;
}

inline void Engine::net_send(long long k, const double* y) {
    // runtime.py NetworkRuntime.send: trigger, ring slot, counters
    const int rq = nq + m;
    const int slot = static_cast<int>(k % net.R);
    bool* flags = net.ring_sent + static_cast<size_t>(slot) * (n + 1);
    double* d = diff.data();
    for (int s = 0; s <= n; ++s) {
        bool f = true;
        if (net.trigger && net.triggered[s]) {
            const double* x = y + s * rq;
            const double* last = net.last_x + static_cast<size_t>(s) * rq;
            difference(last, x, d);
            double dq = 0, dv = 0;
            for (int j = 0; j < m; ++j) dq += d[j] * d[j];
            for (int j = 0; j < m; ++j) { const double u = x[nq + j] - last[nq + j]; dv += u * u; }
            const double dist = std::sqrt(dq + dv);
            double bound = net.thr;
            if (net.rel != 0.0) {
                double* c = &qd_tmp[0];
                coords(last, c);
                double sq = 0, sv = 0;
                for (int j = 0; j < m; ++j) sq += c[j] * c[j];
                for (int j = 0; j < m; ++j) sv += last[nq + j] * last[nq + j];
                bound = bound + net.rel * std::sqrt(sq + sv);
            }
            f = !net.has_sent[s] || dist >= bound;
        }
        flags[s] = f;
        double* ring = net.ring + (static_cast<size_t>(slot) * (n + 1) + s) * rq;
        const double* x = y + s * rq;
        for (int j = 0; j < rq; ++j) ring[j] = x[j];
        if (f) {
            double* last = net.last_x + static_cast<size_t>(s) * rq;
            for (int j = 0; j < rq; ++j) last[j] = x[j];
            net.has_sent[s] = true;
            net.broadcasts[s] += 1;
        }
    }
    if (net.distributed) {
        double* r3 = net.ring_t3 + static_cast<size_t>(slot) * (n + 1) * m;
        for (int i = 0; i < n * m; ++i) r3[m + i] = net.tau3_last[i];
    }
    const int E_ = net.E;
    const int8_t* st = net.status + static_cast<size_t>(k - net.k0) * E_;
    for (int e = 0; e < E_; ++e) {
        if (!flags[e_send[e] + 1]) continue;
        const int8_t s = st[e];
        if (s != 0) net.counters[e] += 1;
        if (s == 2) net.counters[E_ + e] += 1;
        if (s == 3) net.counters[2 * E_ + e] += 1;
    }
}

inline void Engine::net_deliver(long long g) {
    // runtime.py NetworkRuntime.deliver: arrivals (newest by send step) and resets
    const long long g0 = net.k0 * net.S;
    const long long lo = net.ev_ptr[g - g0], hi = net.ev_ptr[g - g0 + 1];
    const int rq = nq + m, E_ = net.E;
    for (long long idx = lo; idx < hi; ++idx) {
        const int e = static_cast<int>(net.ev_edge[idx]);
        const long long k = net.ev_send[idx];
        if (k < 0) { net.held[e] = -1; continue; }
        const int s = e_send[e] + 1;
        const int slot = static_cast<int>(k % net.R);
        if (!net.ring_sent[static_cast<size_t>(slot) * (n + 1) + s]) continue;
        net.counters[3 * E_ + e] += 1;
        const double dly = net.ev_delay[idx];
        net.delay_sum[e] += dly;
        if (dly < net.delay_min[e]) net.delay_min[e] = dly;
        if (dly > net.delay_max[e]) net.delay_max[e] = dly;
        if (k > net.held[e]) {
            net.held[e] = k;
            const double* src = net.ring + (static_cast<size_t>(slot) * (n + 1) + s) * rq;
            double* dst = net.held_x + static_cast<size_t>(e) * rq;
            for (int j = 0; j < rq; ++j) dst[j] = src[j];
            if (net.distributed) {
                const double* s3 = net.ring_t3 + (static_cast<size_t>(slot) * (n + 1) + s) * m;
                double* d3 = net.held_t3 + static_cast<size_t>(e) * m;
                for (int j = 0; j < m; ++j) d3[j] = s3[j];
            }
            net.counters[4 * E_ + e] += 1;
        }
    }
}

inline void Engine::net_ages(long long k) {
    for (int e = 0; e < net.E; ++e) {
        if (net.held[e] < 0) continue;
        const double age = static_cast<double>(k - net.held[e]);
        net.age_sum[e] += age;
        if (age > net.age_max[e]) net.age_max[e] = age;
        net.age_count[e] += 1;
    }
}

inline void Engine::net_errors(const double* y) {
    // runtime.py NetworkRuntime.errors: e_i = Σ_{held e: j -> i} w (x_i ⊖ x̂_e)
    const int rq = nq + m, w2 = 2 * m;
    for (int i = 0; i < n * w2; ++i) E[i] = 0.0;
    const int ne = static_cast<int>(e_w.size());
    double* d = diff.data();
    for (int e = 0; e < ne; ++e) {
        if (net.held[e] < 0) continue;
        const int i = e_recv[e];
        const double* xi = y + (i + 1) * rq;
        const double* xj = net.held_x + static_cast<size_t>(e) * rq;
        const double w = e_w[e];
        double* Ei = E + i * w2;
        difference(xj, xi, d);
        for (int k = 0; k < m; ++k) Ei[k] += w * d[k];
        for (int k = 0; k < m; ++k) Ei[m + k] += w * (xi[nq + k] - xj[nq + k]);
    }
}

inline void Engine::net_leader() {
    const int rq = nq + m;
    for (int i = 0; i < n; ++i) {
        const int e = net.lead_edge[i];
        if (e < 0 || net.held[e] < 0) { net.lead_gain[i] = 0.0; continue; }
        net.lead_gain[i] = e_w[e];
        const double* src = net.held_x + static_cast<size_t>(e) * rq;
        double* dst = &net.lead_x[static_cast<size_t>(i) * rq];
        for (int j = 0; j < rq; ++j) dst[j] = src[j];
    }
}

}  // namespace mrms
