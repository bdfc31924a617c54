// Rigid-body dynamics of fixed-base kinematic trees of 1-DoF joints (RNEA, ABA).
//
// Written for mrms's compiled hot path from the textbook recursions
// (Featherstone, "Rigid Body Dynamics Algorithms", 2008, ch. 5 and 7), in each
// body's local frame. Conventions follow Pinocchio's (the library the models come
// from, and the reference the results are checked against to 1e-12 in
// tests/perf/test_native.py):
//
// * a spatial motion is (linear, angular), a spatial force (force, moment), both
//   about the body frame's origin and in its axes;
// * joint i's placement in its parent is (R, p) with R the child-to-parent
//   rotation and p the child origin in parent coordinates, times the joint's own
//   motion (a rotation about, or a translation along, a unit axis);
// * a body inertia is (mass m, centre of mass c, rotational inertia I_c about c);
// * gravity enters as the base acceleration a_0 = -g;
// * the armature a_k adds a_k q̈_k to the RNEA torque and a_k to the joint's
//   articulated inertia in ABA (as Pinocchio 3 and 4 do).
//
// Joint kinds: revolute (any axis, nq = 1), prismatic (any axis, nq = 1) and
// unbounded revolute ("continuous", configuration (cos, sin), nq = 2, nv = 1).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstring>
#include <vector>

namespace mrms {

enum JointKind : int { REVOLUTE = 0, PRISMATIC = 1, REVOLUTE_UNBOUNDED = 2 };

// Field order and alignment are chosen for the cache: the world-frame RNEA/ABA of a
// true plant (whose joint kinematics come from its nominal model) read only the
// first 128 bytes -- the indices and the inertial parameters -- so a team's distinct
// plant models cost two cache lines per joint.
struct alignas(64) Joint {
    int kind = REVOLUTE;
    int parent = -1;        // index into Model::joints, -1 for the fixed base
    int iq = 0, iv = 0;     // first index in q and v
    double mass = 0, com[3] = {0, 0, 0}, Ic[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    double armature = 0;
    double axis[3] = {0, 0, 1};
    double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // placement rotation, row-major
    double p[3] = {0, 0, 0};
};
static_assert(offsetof(Joint, axis) == 128 && sizeof(Joint) == 256, "Joint layout (see above)");

// Per-body work arrays of one RNEA/ABA (the engine keeps one set per thread).
struct Work {
    std::vector<double> R, p, v, a, f, c, IA, pA, U, Dinv, u;
    void resize(int nj) {
        R.assign(9 * nj, 0); p.assign(3 * nj, 0); v.assign(6 * nj, 0);
        a.assign(6 * nj, 0); f.assign(6 * nj, 0); c.assign(6 * nj, 0);
        IA.assign(36 * nj, 0); pA.assign(6 * nj, 0); U.assign(6 * nj, 0);
        Dinv.assign(nj, 0); u.assign(nj, 0);
    }
};

struct Model {
    int nq = 0, nv = 0;
    double gravity[3] = {0, 0, -9.81};
    std::vector<Joint> joints;
    // spatial inertia of each body as a 6x6 (lin, ang) matrix, row-major
    std::vector<double> inertia6;
    void finish();
};

// ----------------------------------------------------------------- 3-vectors
inline void cross(const double* a, const double* b, double* out) {
    const double x = a[1] * b[2] - a[2] * b[1];
    const double y = a[2] * b[0] - a[0] * b[2];
    const double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x; out[1] = y; out[2] = z;
}
inline void matvec(const double* M, const double* x, double* out) {  // out = M x
    const double a = M[0] * x[0] + M[1] * x[1] + M[2] * x[2];
    const double b = M[3] * x[0] + M[4] * x[1] + M[5] * x[2];
    const double c = M[6] * x[0] + M[7] * x[1] + M[8] * x[2];
    out[0] = a; out[1] = b; out[2] = c;
}
inline void matTvec(const double* M, const double* x, double* out) {  // out = Mᵀ x
    const double a = M[0] * x[0] + M[3] * x[1] + M[6] * x[2];
    const double b = M[1] * x[0] + M[4] * x[1] + M[7] * x[2];
    const double c = M[2] * x[0] + M[5] * x[1] + M[8] * x[2];
    out[0] = a; out[1] = b; out[2] = c;
}

inline void Model::finish() {
    inertia6.assign(36 * joints.size(), 0.0);
    for (size_t i = 0; i < joints.size(); ++i) {
        const Joint& j = joints[i];
        double* I = &inertia6[36 * i];
        const double m = j.mass, cx = j.com[0], cy = j.com[1], cz = j.com[2];
        // [[m 1, -m ĉ], [m ĉ, I_c - m ĉ ĉ]]
        const double C[9] = {0, -cz, cy, cz, 0, -cx, -cy, cx, 0};
        for (int r = 0; r < 3; ++r) {
            I[6 * r + r] = m;
            for (int k = 0; k < 3; ++k) {
                I[6 * r + 3 + k] = -m * C[3 * r + k];
                I[6 * (3 + r) + k] = m * C[3 * r + k];
                double cc = 0;
                for (int l = 0; l < 3; ++l) cc += C[3 * r + l] * C[3 * l + k];
                I[6 * (3 + r) + 3 + k] = j.Ic[3 * r + k] - m * cc;
            }
        }
    }
}

// Joint i's placement in its parent for configuration q: rotation R (child to parent)
// and translation p.
inline void joint_transform(const Joint& j, const double* q, double* R, double* p) {
    const double* a = j.axis;
    if (j.kind == PRISMATIC) {
        std::memcpy(R, j.R, sizeof(double) * 9);
        const double d = q[j.iq];
        double t[3] = {a[0] * d, a[1] * d, a[2] * d};
        matvec(j.R, t, t);
        p[0] = j.p[0] + t[0]; p[1] = j.p[1] + t[1]; p[2] = j.p[2] + t[2];
        return;
    }
    double c, s;
    if (j.kind == REVOLUTE) {
        c = std::cos(q[j.iq]);
        s = std::sin(q[j.iq]);
    } else {
        c = q[j.iq];
        s = q[j.iq + 1];
    }
    // Rodrigues: Rj = c I + s [a]x + (1 - c) a aᵀ, then R = R_placement Rj
    const double t = 1.0 - c;
    const double Rj[9] = {c + t * a[0] * a[0], t * a[0] * a[1] - s * a[2], t * a[0] * a[2] + s * a[1],
                          t * a[0] * a[1] + s * a[2], c + t * a[1] * a[1], t * a[1] * a[2] - s * a[0],
                          t * a[0] * a[2] - s * a[1], t * a[1] * a[2] + s * a[0], c + t * a[2] * a[2]};
    const double* P = j.R;
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            R[3 * r + k] = P[3 * r] * Rj[k] + P[3 * r + 1] * Rj[3 + k] + P[3 * r + 2] * Rj[6 + k];
    p[0] = j.p[0]; p[1] = j.p[1]; p[2] = j.p[2];
}

// Parent motion m (lin, ang) seen in the child frame: (Rᵀ (v + ω × p), Rᵀ ω).
inline void motion_to_child(const double* R, const double* p, const double* m, double* out) {
    double w_p[3];
    cross(m + 3, p, w_p);
    double v[3] = {m[0] + w_p[0], m[1] + w_p[1], m[2] + w_p[2]};
    matTvec(R, v, out);
    matTvec(R, m + 3, out + 3);
}
// Child force f (force, moment) seen in the parent frame: (R f, R n + p × R f).
inline void force_to_parent_add(const double* R, const double* p, const double* f, double* out) {
    double fr[3], nr[3], pf[3];
    matvec(R, f, fr);
    matvec(R, f + 3, nr);
    cross(p, fr, pf);
    out[0] += fr[0]; out[1] += fr[1]; out[2] += fr[2];
    out[3] += nr[0] + pf[0]; out[4] += nr[1] + pf[1]; out[5] += nr[2] + pf[2];
}
// Motion cross product (v, ω) × (v2, ω2) = (ω × v2 + v × ω2, ω × ω2).
inline void motion_cross(const double* m, const double* m2, double* out) {
    double a[3], b[3], w[3];
    cross(m + 3, m2, a);
    cross(m, m2 + 3, b);
    cross(m + 3, m2 + 3, w);
    out[0] = a[0] + b[0]; out[1] = a[1] + b[1]; out[2] = a[2] + b[2];
    out[3] = w[0]; out[4] = w[1]; out[5] = w[2];
}
// Force cross product (v, ω) ×* (f, n) = (ω × f, ω × n + v × f), added to out.
inline void force_cross_add(const double* m, const double* f, double* out) {
    double a[3], b[3], c[3];
    cross(m + 3, f, a);
    cross(m + 3, f + 3, b);
    cross(m, f, c);
    out[0] += a[0]; out[1] += a[1]; out[2] += a[2];
    out[3] += b[0] + c[0]; out[4] += b[1] + c[1]; out[5] += b[2] + c[2];
}
// Body inertia times motion: (m (v + ω × c), I_c ω + c × f) with f the linear part.
inline void inertia_mul(const Joint& j, const double* m, double* out) {
    double wc[3];
    cross(m + 3, j.com, wc);
    const double f0 = j.mass * (m[0] + wc[0]), f1 = j.mass * (m[1] + wc[1]),
                 f2 = j.mass * (m[2] + wc[2]);
    double Iw[3];
    matvec(j.Ic, m + 3, Iw);
    const double f[3] = {f0, f1, f2};
    double cf[3];
    cross(j.com, f, cf);
    out[0] = f0; out[1] = f1; out[2] = f2;
    out[3] = Iw[0] + cf[0]; out[4] = Iw[1] + cf[1]; out[5] = Iw[2] + cf[2];
}

// Motion subspace S of joint j times x: (axis x, 0) prismatic, (0, axis x) revolute.
inline void subspace(const Joint& j, double x, double* out) {
    out[0] = out[1] = out[2] = out[3] = out[4] = out[5] = 0.0;
    const int o = j.kind == PRISMATIC ? 0 : 3;
    out[o] = j.axis[0] * x; out[o + 1] = j.axis[1] * x; out[o + 2] = j.axis[2] * x;
}
inline double subspace_dot(const Joint& j, const double* f) {  // Sᵀ f
    const int o = j.kind == PRISMATIC ? 0 : 3;
    return j.axis[0] * f[o] + j.axis[1] * f[o + 1] + j.axis[2] * f[o + 2];
}

// τ = RNEA(q, q̇, q̈): inverse dynamics.
inline void rnea(const Model& M, Work& W, const double* q, const double* v, const double* a,
                 double* tau) {
    const int nj = static_cast<int>(M.joints.size());
    const double root_a[6] = {-M.gravity[0], -M.gravity[1], -M.gravity[2], 0, 0, 0};
    const double zero[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < nj; ++i) {
        const Joint& j = M.joints[i];
        double* R = &W.R[9 * i];
        double* p = &W.p[3 * i];
        joint_transform(j, q, R, p);
        const double* vp = j.parent < 0 ? zero : &W.v[6 * j.parent];
        const double* ap = j.parent < 0 ? root_a : &W.a[6 * j.parent];
        double* vi = &W.v[6 * i];
        double* ai = &W.a[6 * i];
        double vj[6], aj[6], tmp[6];
        subspace(j, v[j.iv], vj);
        subspace(j, a[j.iv], aj);
        motion_to_child(R, p, vp, vi);
        for (int k = 0; k < 6; ++k) vi[k] += vj[k];
        motion_to_child(R, p, ap, ai);
        motion_cross(vi, vj, tmp);
        for (int k = 0; k < 6; ++k) ai[k] += aj[k] + tmp[k];
        double* fi = &W.f[6 * i];
        inertia_mul(j, ai, fi);
        double Iv[6];
        inertia_mul(j, vi, Iv);
        force_cross_add(vi, Iv, fi);
    }
    for (int i = nj - 1; i >= 0; --i) {
        const Joint& j = M.joints[i];
        const double* fi = &W.f[6 * i];
        tau[j.iv] = subspace_dot(j, fi) + j.armature * a[j.iv];
        if (j.parent >= 0) force_to_parent_add(&W.R[9 * i], &W.p[3 * i], fi, &W.f[6 * j.parent]);
    }
}

// Articulated inertia Ia (6x6, child frame) added to the parent's: X* Ia X with
// X = [[Rᵀ, -Rᵀ P], [0, Rᵀ]] (parent motion to child), P = [p]x; with Ia's blocks
// A, B, C rotated into the parent axes (A1 = R A Rᵀ, ...) that is
// [[A1, B1 - A1 P], [P A1 + B1ᵀ, C1 + P B1 - B1ᵀ P - P A1 P]].
inline void inertia_to_parent_add(const double* R, const double* p, const double* Ia,
                                  double* out) {
    // blocks of Ia: A (lin-lin), B (lin-ang), C (ang-ang)
    double A[9], B[9], C[9];
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) {
            A[3 * r + k] = Ia[6 * r + k];
            B[3 * r + k] = Ia[6 * r + 3 + k];
            C[3 * r + k] = Ia[6 * (3 + r) + 3 + k];
        }
    // X1 = R X Rᵀ
    double A1[9], B1[9], C1[9], T[9];
    auto rot = [&](const double* X, double* out1) {
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k)
                T[3 * r + k] = X[3 * r] * R[3 * k] + X[3 * r + 1] * R[3 * k + 1] + X[3 * r + 2] * R[3 * k + 2];
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k)
                out1[3 * r + k] = R[3 * r] * T[k] + R[3 * r + 1] * T[3 + k] + R[3 * r + 2] * T[6 + k];
    };
    rot(A, A1); rot(B, B1); rot(C, C1);
    // P = [p]x; result [[A1, B1 - A1 P], [P A1 + B1ᵀ, C1 + P B1 - B1ᵀ P - P A1 P]]
    const double P[9] = {0, -p[2], p[1], p[2], 0, -p[0], -p[1], p[0], 0};
    double AP[9], PB[9], PAP[9], B2[9];
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) {
            AP[3 * r + k] = A1[3 * r] * P[k] + A1[3 * r + 1] * P[3 + k] + A1[3 * r + 2] * P[6 + k];
            PB[3 * r + k] = P[3 * r] * B1[k] + P[3 * r + 1] * B1[3 + k] + P[3 * r + 2] * B1[6 + k];
        }
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            B2[3 * r + k] = B1[3 * r + k] - AP[3 * r + k];   // B1 - A1 P
    for (int r = 0; r < 3; ++r)                                 // P (A1 P)
        for (int k = 0; k < 3; ++k)
            PAP[3 * r + k] = P[3 * r] * AP[k] + P[3 * r + 1] * AP[3 + k] + P[3 * r + 2] * AP[6 + k];
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) {
            out[6 * r + k] += A1[3 * r + k];
            out[6 * r + 3 + k] += B2[3 * r + k];
            out[6 * (3 + r) + k] += B2[3 * k + r];  // lower-left = (upper-right)ᵀ
            // C1 + P B1 - B1ᵀ P - P A1 P; B1ᵀ P = -(P B1)ᵀ... (P skew): (Pᵀ B1)ᵀ = -(P B1)ᵀ
            out[6 * (3 + r) + 3 + k] += C1[3 * r + k] + PB[3 * r + k] + PB[3 * k + r] - PAP[3 * r + k];
        }
}

// True when a and b have the same kinematics (joints, axes, placements, gravity): then
// the joint transforms of one serve the other at the same q (inertias may differ).
inline bool same_kinematics(const Model& a, const Model& b) {
    if (a.joints.size() != b.joints.size()) return false;
    for (int d = 0; d < 3; ++d)
        if (a.gravity[d] != b.gravity[d]) return false;
    for (size_t i = 0; i < a.joints.size(); ++i) {
        const Joint &x = a.joints[i], &y = b.joints[i];
        if (x.kind != y.kind || x.parent != y.parent || x.iq != y.iq || x.iv != y.iv) return false;
        if (std::memcmp(x.axis, y.axis, sizeof x.axis) != 0 || std::memcmp(x.R, y.R, sizeof x.R) != 0 ||
            std::memcmp(x.p, y.p, sizeof x.p) != 0)
            return false;
    }
    return true;
}

// q̈ = ABA(q, q̇, τ): forward dynamics. ``transforms_ready``: W.R and W.p already hold
// this q's joint transforms (an RNEA of a model with the same kinematics just ran).
inline void aba(const Model& M, Work& W, const double* q, const double* v, const double* tau,
                double* qdd, bool transforms_ready = false) {
    const int nj = static_cast<int>(M.joints.size());
    const double root_a[6] = {-M.gravity[0], -M.gravity[1], -M.gravity[2], 0, 0, 0};
    const double zero[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < nj; ++i) {
        const Joint& j = M.joints[i];
        double* R = &W.R[9 * i];
        double* p = &W.p[3 * i];
        if (!transforms_ready) joint_transform(j, q, R, p);
        const double* vp = j.parent < 0 ? zero : &W.v[6 * j.parent];
        double* vi = &W.v[6 * i];
        double vj[6];
        subspace(j, v[j.iv], vj);
        motion_to_child(R, p, vp, vi);
        for (int k = 0; k < 6; ++k) vi[k] += vj[k];
        motion_cross(vi, vj, &W.c[6 * i]);
        std::memcpy(&W.IA[36 * i], &M.inertia6[36 * i], sizeof(double) * 36);
        double Iv[6];
        inertia_mul(j, vi, Iv);
        double* pa = &W.pA[6 * i];
        pa[0] = pa[1] = pa[2] = pa[3] = pa[4] = pa[5] = 0.0;
        force_cross_add(vi, Iv, pa);
    }
    for (int i = nj - 1; i >= 0; --i) {
        const Joint& j = M.joints[i];
        double* IA = &W.IA[36 * i];
        double* U = &W.U[6 * i];
        const int o = j.kind == PRISMATIC ? 0 : 3;
        const double* ax = j.axis;
        for (int r = 0; r < 6; ++r)
            U[r] = IA[6 * r + o] * ax[0] + IA[6 * r + o + 1] * ax[1] + IA[6 * r + o + 2] * ax[2];
        const double D = subspace_dot(j, U) + j.armature;
        const double Dinv = 1.0 / D;
        W.Dinv[i] = Dinv;
        const double* pa = &W.pA[6 * i];
        const double u = tau[j.iv] - subspace_dot(j, pa);
        W.u[i] = u;
        if (j.parent < 0) continue;
        double Ia[36];
        for (int r = 0; r < 6; ++r)
            for (int k = 0; k < 6; ++k) Ia[6 * r + k] = IA[6 * r + k] - U[r] * U[k] * Dinv;
        const double* ci = &W.c[6 * i];
        double pn[6];
        const double uD = u * Dinv;
        for (int r = 0; r < 6; ++r) {
            double s = 0;
            for (int k = 0; k < 6; ++k) s += Ia[6 * r + k] * ci[k];
            pn[r] = pa[r] + s + U[r] * uD;
        }
        inertia_to_parent_add(&W.R[9 * i], &W.p[3 * i], Ia, &W.IA[36 * j.parent]);
        force_to_parent_add(&W.R[9 * i], &W.p[3 * i], pn, &W.pA[6 * j.parent]);
    }
    for (int i = 0; i < nj; ++i) {
        const Joint& j = M.joints[i];
        const double* ap = j.parent < 0 ? root_a : &W.a[6 * j.parent];
        double* ai = &W.a[6 * i];
        motion_to_child(&W.R[9 * i], &W.p[3 * i], ap, ai);
        const double* ci = &W.c[6 * i];
        for (int k = 0; k < 6; ++k) ai[k] += ci[k];
        const double* U = &W.U[6 * i];
        double Ua = 0;
        for (int k = 0; k < 6; ++k) Ua += U[k] * ai[k];
        const double x = W.Dinv[i] * (W.u[i] - Ua);
        qdd[j.iv] = x;
        const int o = j.kind == PRISMATIC ? 0 : 3;
        ai[o] += j.axis[0] * x; ai[o + 1] += j.axis[1] * x; ai[o + 2] += j.axis[2] * x;
    }
}


// ------------------------------------------------------- world-frame variants
// The same algorithms with every spatial quantity in the world frame at the world
// origin (the convention of Pinocchio's batched ABA): the articulated inertias and
// forces pass to the parent body by a plain sum, with no 6x6 transform per joint, and
// the joint kinematics (oMi and S) are computed once per configuration and shared by
// every model with the same kinematics (an arm's nominal model and its true plant).

struct WorldKin {  // per joint: oR (9), op (3), S (6)
    std::vector<double> oR, op, S;
    void resize(int nj) { oR.assign(9 * nj, 0); op.assign(3 * nj, 0); S.assign(6 * nj, 0); }
};

inline void world_kinematics(const Model& M, WorldKin& K, const double* q) {
    const int nj = static_cast<int>(M.joints.size());
    double R[9], p[3];
    for (int i = 0; i < nj; ++i) {
        const Joint& j = M.joints[i];
        joint_transform(j, q, R, p);
        double* oR = &K.oR[9 * i];
        double* op = &K.op[3 * i];
        if (j.parent < 0) {
            std::memcpy(oR, R, sizeof R);
            op[0] = p[0]; op[1] = p[1]; op[2] = p[2];
        } else {
            const double* PR = &K.oR[9 * j.parent];
            const double* pp = &K.op[3 * j.parent];
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c)
                    oR[3 * r + c] = PR[3 * r] * R[c] + PR[3 * r + 1] * R[3 + c] + PR[3 * r + 2] * R[6 + c];
            double t[3];
            matvec(PR, p, t);
            op[0] = pp[0] + t[0]; op[1] = pp[1] + t[1]; op[2] = pp[2] + t[2];
        }
        double aw[3];
        matvec(oR, j.axis, aw);
        double* S = &K.S[6 * i];
        if (j.kind == PRISMATIC) {
            S[0] = aw[0]; S[1] = aw[1]; S[2] = aw[2]; S[3] = S[4] = S[5] = 0.0;
        } else {
            cross(op, aw, S);  // velocity of the point at the world origin
            S[3] = aw[0]; S[4] = aw[1]; S[5] = aw[2];
        }
    }
}

struct WorldBody {  // a body inertia in world axes: mass, centre of mass, inertia about it
    double m, c[3], I[9];
};

inline void world_inertia(const Joint& j, const double* oR, const double* op, WorldBody& b) {
    b.m = j.mass;
    double t[3];
    matvec(oR, j.com, t);
    b.c[0] = op[0] + t[0]; b.c[1] = op[1] + t[1]; b.c[2] = op[2] + t[2];
    double T[9];  // Ic oRᵀ
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            T[3 * r + c] = j.Ic[3 * r] * oR[3 * c] + j.Ic[3 * r + 1] * oR[3 * c + 1] + j.Ic[3 * r + 2] * oR[3 * c + 2];
    for (int r = 0; r < 3; ++r)
        for (int c = r; c < 3; ++c) {
            const double x = oR[3 * r] * T[c] + oR[3 * r + 1] * T[3 + c] + oR[3 * r + 2] * T[6 + c];
            b.I[3 * r + c] = x;
            b.I[3 * c + r] = x;
        }
}

inline void body_mul(const WorldBody& b, const double* mv, double* out) {
    double wc[3];
    cross(mv + 3, b.c, wc);
    const double f[3] = {b.m * (mv[0] + wc[0]), b.m * (mv[1] + wc[1]), b.m * (mv[2] + wc[2])};
    double Iw[3], cf[3];
    matvec(b.I, mv + 3, Iw);
    cross(b.c, f, cf);
    out[0] = f[0]; out[1] = f[1]; out[2] = f[2];
    out[3] = Iw[0] + cf[0]; out[4] = Iw[1] + cf[1]; out[5] = Iw[2] + cf[2];
}

inline void body_matrix(const WorldBody& b, double* I6) {  // 6x6 (lin, ang), row-major
    // [[m 1, -m ĉ], [m ĉ, I + m (|c|² 1 − c cᵀ)]]  (−ĉ ĉ = |c|² 1 − c cᵀ)
    const double m = b.m, cx = b.c[0], cy = b.c[1], cz = b.c[2];
    const double mc[3] = {m * cx, m * cy, m * cz};
    const double C[9] = {0, -mc[2], mc[1], mc[2], 0, -mc[0], -mc[1], mc[0], 0};  // m ĉ
    const double c2 = cx * cx + cy * cy + cz * cz;
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) {
            I6[6 * r + k] = r == k ? m : 0.0;
            I6[6 * r + 3 + k] = -C[3 * r + k];
            I6[6 * (3 + r) + k] = C[3 * r + k];
            I6[6 * (3 + r) + 3 + k] = b.I[3 * r + k] + (r == k ? m * c2 : 0.0) - mc[r] * b.c[k];
        }
}

inline double dot6(const double* a, const double* b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5];
}

// τ = RNEA(q, q̇, q̈) on the world kinematics K of q (world_kinematics).
inline void rnea_world(const Model& M, const WorldKin& K, Work& W, const double* v,
                       const double* a, double* tau) {
    const int nj = static_cast<int>(M.joints.size());
    const double root_a[6] = {-M.gravity[0], -M.gravity[1], -M.gravity[2], 0, 0, 0};
    for (int i = 0; i < nj; ++i) {
        const Joint& j = M.joints[i];
        const double* S = &K.S[6 * i];
        double* vi = &W.v[6 * i];
        double* ai = &W.a[6 * i];
        const double qd = v[j.iv], qdd = a[j.iv];
        double vj[6], c[6];
        for (int k = 0; k < 6; ++k) vj[k] = S[k] * qd;
        if (j.parent < 0) {
            for (int k = 0; k < 6; ++k) { vi[k] = vj[k]; ai[k] = root_a[k] + S[k] * qdd; }
        } else {
            const double* vp = &W.v[6 * j.parent];
            const double* ap = &W.a[6 * j.parent];
            for (int k = 0; k < 6; ++k) { vi[k] = vp[k] + vj[k]; ai[k] = ap[k] + S[k] * qdd; }
        }
        motion_cross(vi, vj, c);
        for (int k = 0; k < 6; ++k) ai[k] += c[k];
        WorldBody b;
        world_inertia(j, &K.oR[9 * i], &K.op[3 * i], b);
        double* fi = &W.f[6 * i];
        body_mul(b, ai, fi);
        double Iv[6];
        body_mul(b, vi, Iv);
        force_cross_add(vi, Iv, fi);
    }
    for (int i = nj - 1; i >= 0; --i) {
        const Joint& j = M.joints[i];
        const double* fi = &W.f[6 * i];
        tau[j.iv] = dot6(&K.S[6 * i], fi) + j.armature * a[j.iv];
        if (j.parent >= 0) {
            double* fp = &W.f[6 * j.parent];
            for (int k = 0; k < 6; ++k) fp[k] += fi[k];
        }
    }
}

// q̈ = ABA(q, q̇, τ) on the world kinematics K of q.
inline void aba_world(const Model& M, const WorldKin& K, Work& W, const double* v,
                      const double* tau, double* qdd) {
    const int nj = static_cast<int>(M.joints.size());
    const double root_a[6] = {-M.gravity[0], -M.gravity[1], -M.gravity[2], 0, 0, 0};
    for (int i = 0; i < nj; ++i) {
        const Joint& j = M.joints[i];
        const double* S = &K.S[6 * i];
        double* vi = &W.v[6 * i];
        double vj[6];
        const double qd = v[j.iv];
        for (int k = 0; k < 6; ++k) vj[k] = S[k] * qd;
        if (j.parent < 0) {
            for (int k = 0; k < 6; ++k) vi[k] = vj[k];
        } else {
            const double* vp = &W.v[6 * j.parent];
            for (int k = 0; k < 6; ++k) vi[k] = vp[k] + vj[k];
        }
        motion_cross(vi, vj, &W.c[6 * i]);
        WorldBody b;
        world_inertia(j, &K.oR[9 * i], &K.op[3 * i], b);
        body_matrix(b, &W.IA[36 * i]);
        double Iv[6];
        body_mul(b, vi, Iv);
        double* pa = &W.pA[6 * i];
        pa[0] = pa[1] = pa[2] = pa[3] = pa[4] = pa[5] = 0.0;
        force_cross_add(vi, Iv, pa);
    }
    for (int i = nj - 1; i >= 0; --i) {
        const Joint& j = M.joints[i];
        const double* S = &K.S[6 * i];
        double* IA = &W.IA[36 * i];
        double* U = &W.U[6 * i];
        for (int r = 0; r < 6; ++r) U[r] = dot6(IA + 6 * r, S);  // IA symmetric
        const double Dinv = 1.0 / (dot6(S, U) + j.armature);
        W.Dinv[i] = Dinv;
        const double* pa = &W.pA[6 * i];
        const double u = tau[j.iv] - dot6(S, pa);
        W.u[i] = u;
        if (j.parent < 0) continue;
        double* IAp = &W.IA[36 * j.parent];
        double* pAp = &W.pA[6 * j.parent];
        const double* ci = &W.c[6 * i];
        const double uD = u * Dinv;
        double Uc = 0;
        for (int k = 0; k < 6; ++k) Uc += U[k] * ci[k];
        // Ia = IA − U Uᵀ / D (added to the parent's); pa = pA + Ia c + U u / D
        for (int r = 0; r < 6; ++r) {
            const double Ur = U[r] * Dinv;
            double s = 0;
            for (int k = 0; k < 6; ++k) {
                const double x = IA[6 * r + k] - Ur * U[k];
                IAp[6 * r + k] += x;
                s += IA[6 * r + k] * ci[k];
            }
            pAp[r] += pa[r] + s - Ur * Uc + U[r] * uD;
        }
    }
    for (int i = 0; i < nj; ++i) {
        const Joint& j = M.joints[i];
        const double* S = &K.S[6 * i];
        double* ai = &W.a[6 * i];
        const double* ap = j.parent < 0 ? root_a : &W.a[6 * j.parent];
        const double* ci = &W.c[6 * i];
        for (int k = 0; k < 6; ++k) ai[k] = ap[k] + ci[k];
        const double x = W.Dinv[i] * (W.u[i] - dot6(&W.U[6 * i], ai));
        qdd[j.iv] = x;
        for (int k = 0; k < 6; ++k) ai[k] += S[k] * x;
    }
}

}  // namespace mrms
