// mrms.sim._native_ext: the CPython binding of the compiled closed loop (engine.hpp).
//
// Plain CPython C API and the buffer protocol, no third-party headers: the
// extension builds with any C++17 compiler and Python's own headers. Every array
// is allocated by mrms/sim/_native.py, checked here once for its size, and held
// (Py_buffer) for the engine's lifetime; the loop itself touches no Python object.
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <chrono>
#include <initializer_list>
#include <string>
#include <vector>

#include "engine.hpp"

namespace {

using mrms::Engine;

struct Reader {
    const long long* iv;
    Py_ssize_t ni, pi = 0;
    const double* fv;
    Py_ssize_t nf, pf = 0;
    long long i() {
        if (pi >= ni) throw std::runtime_error("integer specification too short");
        return iv[pi++];
    }
    double f() {
        if (pf >= nf) throw std::runtime_error("float specification too short");
        return fv[pf++];
    }
    void fill(std::vector<double>& out, Py_ssize_t count) {
        out.resize(static_cast<size_t>(count));
        for (Py_ssize_t k = 0; k < count; ++k) out[static_cast<size_t>(k)] = f();
    }
    void sparse(mrms::Sparse& s) {
        const long long nz = i();
        s.r.resize(nz); s.c.resize(nz);
        for (long long z = 0; z < nz; ++z) { s.r[z] = static_cast<int>(i()); s.c[z] = static_cast<int>(i()); }
    }
    void sparse_values(mrms::Sparse& s) { fill(s.v, static_cast<Py_ssize_t>(s.r.size())); }
};

void parse(Engine& e, Reader& R) {
    if (R.i() != 1) throw std::runtime_error("specification version must be 1");
    e.n = static_cast<int>(R.i()); e.m = static_cast<int>(R.i()); e.nq = static_cast<int>(R.i());
    const int n_models = static_cast<int>(R.i());
    e.integrator = static_cast<int>(R.i()); e.kinematic = static_cast<int>(R.i());
    e.law = static_cast<int>(R.i()); e.threads = static_cast<int>(R.i());
    e.received = static_cast<int>(R.i());
    const int n_cont = static_cast<int>(R.i());
    e.chunk = static_cast<int>(R.i());
    for (int c = 0; c < n_cont; ++c) { e.cont_q.push_back(static_cast<int>(R.i())); e.cont_v.push_back(static_cast<int>(R.i())); }
    e.dt = R.f(); e.lkp = R.f(); e.lkd = R.f(); e.bound = R.f();
    for (int k = 0; k < n_models; ++k) {
        mrms::Model M;
        const int nj = static_cast<int>(R.i());
        M.nq = static_cast<int>(R.i()); M.nv = static_cast<int>(R.i());
        if (M.nq != e.nq || M.nv != e.m) throw std::runtime_error("model sizes differ from the team's");
        for (int d = 0; d < 3; ++d) M.gravity[d] = R.f();
        M.joints.resize(nj);
        for (int j = 0; j < nj; ++j) {
            mrms::Joint& J = M.joints[j];
            J.kind = static_cast<int>(R.i()); J.parent = static_cast<int>(R.i());
            J.iq = static_cast<int>(R.i()); J.iv = static_cast<int>(R.i());
            if (J.parent >= j || J.iq < 0 || J.iv < 0 || J.iv >= M.nv || J.iq >= M.nq)
                throw std::runtime_error("bad joint indices in a model");
            for (double& x : J.axis) x = R.f();
            for (double& x : J.R) x = R.f();
            for (double& x : J.p) x = R.f();
            J.mass = R.f();
            for (double& x : J.com) x = R.f();
            for (double& x : J.Ic) x = R.f();
            J.armature = R.f();
        }
        M.finish();
        e.models.push_back(std::move(M));
    }
    e.arms.resize(e.n + 1);
    for (int a = 0; a <= e.n; ++a) {
        mrms::ArmRow& A = e.arms[a];
        A.nominal = static_cast<int>(R.i()); A.plant = static_cast<int>(R.i());
        if (A.nominal < 0 || A.nominal >= n_models || A.plant < 0 || A.plant >= n_models)
            throw std::runtime_error("bad model index of an arm");
        const int nt = static_cast<int>(R.i());
        A.terms.resize(nt);
        for (auto& T : A.terms) { T.kind = static_cast<int>(R.i()); T.K = static_cast<int>(R.i()); }
    }
    for (auto& A : e.arms)
        for (auto& T : A.terms) {
            if (T.kind == 0) { R.fill(T.b, e.m); R.fill(T.c, e.m); T.smoothing = R.f(); }
            else { R.fill(T.w, e.m * T.K); R.fill(T.phase, e.m * T.K); R.fill(T.amp, e.m * T.K); }
        }
    const int ne = static_cast<int>(R.i());
    for (int k = 0; k < ne; ++k) {
        const int s = static_cast<int>(R.i()), r = static_cast<int>(R.i());
        if (s < -1 || s >= e.n || r < 0 || r >= e.n) throw std::runtime_error("bad edge");
        e.e_send.push_back(s); e.e_recv.push_back(r);
    }
    R.sparse(e.Hinv); R.sparse(e.H);
    e.distributed = static_cast<int>(R.i()); e.sweeps = static_cast<int>(R.i());
    R.sparse(e.adj);
    R.fill(e.bgain, e.n); R.fill(e.e_w, ne);
    R.sparse_values(e.Hinv); R.sparse_values(e.H); R.sparse_values(e.adj);
    R.fill(e.inv_diag, e.n);
    R.fill(e.kp, e.n * e.m); R.fill(e.kv, e.n * e.m);
    if (e.law == mrms::LAW_NEURO) {
        e.input = static_cast<int>(R.i()); e.per_joint = static_cast<int>(R.i());
        e.wrap = static_cast<int>(R.i());
        e.nf = static_cast<int>(R.i()); e.df = static_cast<int>(R.i()); e.nl = static_cast<int>(R.i());
        e.l_per_joint = static_cast<int>(R.i());
        R.fill(e.p12, e.n * e.m); R.fill(e.p22, e.n * e.m);
        e.rate_f = R.f(); e.rate_l = R.f(); e.rad_f = R.f(); e.rad_l = R.f();
        R.fill(e.f_center, e.df); R.fill(e.f_inv_w, e.df);
        R.fill(e.f_zc, e.per_joint ? 2 * e.m * e.nf : e.nf * e.df);
        R.fill(e.l_center, 2 * e.m); R.fill(e.l_inv_w, 2 * e.m);
        R.fill(e.l_zc, e.l_per_joint ? 2 * e.m * e.nl : e.nl * 2 * e.m);
        R.fill(e.s_home, e.m); R.fill(e.q_home, e.nq);
    } else if (e.law != mrms::LAW_PD) {
        throw std::runtime_error("law must be 1 (pd) or 2 (neuro)");
    }
    e.saturate = static_cast<int>(R.i());
    if (e.saturate) R.fill(e.tau_max, e.n * e.m);
    if (R.pi != R.ni || R.pf != R.nf) throw std::runtime_error("specification has trailing entries");
    for (auto& M : e.models)
        for (auto& J : M.joints)
            if (J.kind == mrms::REVOLUTE_UNBOUNDED && e.cont_q.empty())
                throw std::runtime_error("continuous joint without continuous-joint indices");
    e.setup();
}

struct PyEngine {
    PyObject_HEAD
    Engine* engine;
    std::vector<Py_buffer>* views;
    PyObject* callback;
    std::vector<Py_buffer>* net_views;    // the network layer's arrays (bind_network)
    std::vector<Py_buffer>* chunk_views;  // the network's current chunk (bind_chunk)
};

bool get_buffer(PyObject* obj, Py_buffer* view, const char* fmt, bool writable) {
    const int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) != 0) return false;
    if (view->format == nullptr || std::string(view->format) != fmt) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_TypeError, "expected a C-contiguous buffer of format '%s'", fmt);
        return false;
    }
    return true;
}

void release_views(PyEngine* self) {
    if (self->views == nullptr) return;
    for (auto& v : *self->views) PyBuffer_Release(&v);
    self->views->clear();
}

void release_list(std::vector<Py_buffer>* list) {
    if (list == nullptr) return;
    for (auto& v : *list) PyBuffer_Release(&v);
    list->clear();
}

// a C-contiguous buffer of one of the formats and exactly `count` items, appended to `list`
void* take_buffer(std::vector<Py_buffer>* list, PyObject* obj, const char* what,
                  std::initializer_list<const char*> formats, Py_ssize_t itemsize,
                  Py_ssize_t count, bool writable) {
    Py_buffer view;
    const int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, &view, flags) != 0) return nullptr;
    bool ok = view.format != nullptr && view.itemsize == itemsize;
    if (ok) {
        ok = false;
        for (const char* f : formats) ok = ok || std::string(view.format) == f;
    }
    if (!ok || view.len / itemsize != count) {
        PyErr_Format(PyExc_ValueError, "network buffer %s: expected %zd items of %zd bytes",
                     what, count, itemsize);
        PyBuffer_Release(&view);
        return nullptr;
    }
    list->push_back(view);
    return view.buf;
}

int Engine_init(PyEngine* self, PyObject* args, PyObject*) {
    PyObject *ints, *floats;
    if (!PyArg_ParseTuple(args, "OO", &ints, &floats)) return -1;
    Py_buffer bi, bf;
    if (PyObject_GetBuffer(ints, &bi, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) return -1;
    if (bi.format == nullptr || (std::string(bi.format) != "l" && std::string(bi.format) != "q")) {
        PyBuffer_Release(&bi);
        PyErr_SetString(PyExc_TypeError, "ints must be a C-contiguous int64 array");
        return -1;
    }
    if (!get_buffer(floats, &bf, "d", false)) { PyBuffer_Release(&bi); return -1; }
    if (bi.itemsize != 8) { PyBuffer_Release(&bi); PyBuffer_Release(&bf);
        PyErr_SetString(PyExc_TypeError, "ints must be 64-bit"); return -1; }
    Engine* e = new Engine();
    try {
        Reader R{static_cast<const long long*>(bi.buf), bi.len / 8, 0,
                 static_cast<const double*>(bf.buf), bf.len / 8, 0};
        parse(*e, R);
    } catch (const std::exception& ex) {
        delete e;
        PyBuffer_Release(&bi); PyBuffer_Release(&bf);
        PyErr_SetString(PyExc_ValueError, ex.what());
        return -1;
    }
    PyBuffer_Release(&bi); PyBuffer_Release(&bf);
    delete self->engine;
    self->engine = e;
    if (self->views == nullptr) self->views = new std::vector<Py_buffer>();
    release_views(self);
    return 0;
}

void Engine_dealloc(PyEngine* self) {
    release_views(self);
    delete self->views;
    release_list(self->net_views);
    delete self->net_views;
    release_list(self->chunk_views);
    delete self->chunk_views;
    delete self->engine;
    Py_XDECREF(self->callback);
    Py_TYPE(self)->tp_free(reinterpret_cast<PyObject*>(self));
}

PyObject* Engine_new(PyTypeObject* type, PyObject*, PyObject*) {
    PyEngine* self = reinterpret_cast<PyEngine*>(type->tp_alloc(type, 0));
    if (self != nullptr) {
        self->engine = nullptr; self->views = nullptr; self->callback = nullptr;
        self->net_views = new std::vector<Py_buffer>();
        self->chunk_views = new std::vector<Py_buffer>();
    }
    return reinterpret_cast<PyObject*>(self);
}

// bind(buffers): the arrays of the run, in the order of mrms/sim/_native.py's BUFFERS
PyObject* Engine_bind(PyEngine* self, PyObject* args) {
    PyObject* seq;
    if (!PyArg_ParseTuple(args, "O", &seq)) return nullptr;
    Engine& e = *self->engine;
    if (!PyTuple_Check(seq) || PyTuple_GET_SIZE(seq) != 22) {
        PyErr_SetString(PyExc_TypeError, "bind() takes a tuple of 22 arrays");
        return nullptr;
    }
    release_views(self);
    const int n = e.n, m = e.m, nq = e.nq;
    const Py_ssize_t ne = std::max<Py_ssize_t>(1, static_cast<Py_ssize_t>(e.e_w.size()));
    // sizes in doubles; the recorder's (index 11 on) are multiples of its length n_rec
    const Py_ssize_t sizes[11] = {static_cast<Py_ssize_t>(e.y_len), static_cast<Py_ssize_t>(e.k_len),
                                  static_cast<Py_ssize_t>(e.acc_len), n * 2 * m, (n + 1) * m, n * m, m,
                                  3 * e.chunk * nq, 3 * e.chunk * m, 3 * e.chunk * m,
                                  ne * (nq + m)};
    const Py_ssize_t per_rec[11] = {1, (n + 1) * nq, (n + 1) * m, (n + 1) * m, n * m, n * m, nq, m, m, n, 1};
    std::vector<double*> ptr(22, nullptr);
    Py_ssize_t n_rec = -1;
    for (Py_ssize_t k = 0; k < 22; ++k) {
        Py_buffer view;
        if (!get_buffer(PyTuple_GET_ITEM(seq, k), &view, "d", true)) { release_views(self); return nullptr; }
        self->views->push_back(view);
        const Py_ssize_t count = view.len / 8;
        if (k < 11) {
            if (count != sizes[k]) {
                release_views(self);
                PyErr_Format(PyExc_ValueError, "buffer %zd has %zd doubles, expected %zd", k, count, sizes[k]);
                return nullptr;
            }
        } else {
            const Py_ssize_t r = count / per_rec[k - 11];
            if (n_rec < 0) n_rec = r;
            if (count != n_rec * per_rec[k - 11]) {
                release_views(self);
                PyErr_Format(PyExc_ValueError, "recorder buffer %zd has %zd doubles, expected %zd",
                             k, count, n_rec * per_rec[k - 11]);
                return nullptr;
            }
        }
        ptr[k] = static_cast<double*>(view.buf);
    }
    e.stage_layout(ptr[0], ptr[1]);
    e.acc = ptr[2]; e.E = ptr[3]; e.tau_all = ptr[4]; e.a_cmd = ptr[5]; e.al_est = ptr[6];
    e.tab_q = ptr[7]; e.tab_v = ptr[8]; e.tab_a = ptr[9]; e.recv_buf = ptr[10];
    e.r_t = ptr[11]; e.r_q = ptr[12]; e.r_dq = ptr[13]; e.r_tau = ptr[14]; e.r_ep = ptr[15];
    e.r_ev = ptr[16]; e.r_qd = ptr[17]; e.r_la = ptr[18]; e.r_lae = ptr[19]; e.r_tfn = ptr[20];
    e.r_tln = ptr[21];
    e.n_rec = static_cast<int>(n_rec);
    Py_RETURN_NONE;
}

int call_python(void* cb, double t, int stage) {
    PyObject* res = PyObject_CallFunction(static_cast<PyObject*>(cb), "di", t, stage);
    if (res == nullptr) return -1;
    Py_DECREF(res);
    return 0;
}

// set_received(callable or None): errors from the received-state buffer, refilled by
// callable(t, stage) before every evaluation (None: the buffer is refilled by the caller)
PyObject* Engine_set_received(PyEngine* self, PyObject* args) {
    PyObject* cb;
    if (!PyArg_ParseTuple(args, "O", &cb)) return nullptr;
    Engine& e = *self->engine;
    Py_XDECREF(self->callback);
    self->callback = nullptr;
    e.call_received = nullptr;
    e.received_callback = nullptr;
    if (cb != Py_None) {
        if (!PyCallable_Check(cb)) { PyErr_SetString(PyExc_TypeError, "callback must be callable"); return nullptr; }
        Py_INCREF(cb);
        self->callback = cb;
        e.received_callback = cb;
        e.call_received = call_python;
    }
    Py_RETURN_NONE;
}

bool ready(PyEngine* self) {
    if (self->engine == nullptr || self->engine->Y[0] == nullptr) {
        PyErr_SetString(PyExc_RuntimeError, "engine has no bound buffers (call bind first)");
        return false;
    }
    return true;
}

// run(k_begin, k_end, n_steps, every, rec_k, table_k0) -> (k, status, rec_k)
// status 0: steps k_begin .. k_end - 1 done; 1: k == n_steps reached (evaluated and recorded,
// not stepped); 2: the state at step k is beyond the bound or not finite (recorded).
PyObject* Engine_run(PyEngine* self, PyObject* args) {
    long long kb, ke, ns, every, rk, k0;
    if (!PyArg_ParseTuple(args, "LLLLLL", &kb, &ke, &ns, &every, &rk, &k0)) return nullptr;
    if (!ready(self)) return nullptr;
    Engine& e = *self->engine;
    if (every < 1 || kb < k0 || ke - k0 > e.chunk || kb > ke || ke > ns + 1) {
        PyErr_SetString(PyExc_ValueError, "run(): step range outside the bound chunk");
        return nullptr;
    }
    int status = 0;
    long long k = kb;
    try {
        for (; k < ke; ++k) {
            const int row = static_cast<int>(k - k0);
            const double t = static_cast<double>(k) * e.dt;
            if (e.net.on && (e.net.status == nullptr || k < e.net.k0 || k >= e.net.k0 + e.net.count))
                throw std::runtime_error("the network's chunk does not cover this step");
            e.cur_k = k;
            e.evaluate(0, t, 0, row, true);
            if (k % every == 0 || k == ns) {
                if (rk >= e.n_rec) throw std::runtime_error("recorder is full");
                e.record(static_cast<int>(rk), t, row);
                ++rk;
            }
            if (e.diverged(e.Y[0])) { status = 2; break; }
            if (k == ns) { status = 1; break; }
            e.step(t, row);
        }
    } catch (const std::exception& ex) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_RuntimeError, ex.what());
        return nullptr;
    }
    return Py_BuildValue("LiL", k, status, rk);
}

// dynamics(row, algorithm, plant, q, v, x, out): one RNEA (algorithm 0) or ABA (1) of an
// arm row's nominal (plant=0) or true (plant=1) model, for tests
PyObject* Engine_dynamics(PyEngine* self, PyObject* args) {
    int row, alg, plant;
    PyObject *oq, *ov, *ox, *oo;
    if (!PyArg_ParseTuple(args, "iiiOOOO", &row, &alg, &plant, &oq, &ov, &ox, &oo)) return nullptr;
    Engine& e = *self->engine;
    if (row < 0 || row > e.n) { PyErr_SetString(PyExc_ValueError, "row out of range"); return nullptr; }
    Py_buffer b[4];
    PyObject* objs[4] = {oq, ov, ox, oo};
    const Py_ssize_t want[4] = {e.nq, e.m, e.m, e.m};
    int got = 0;
    for (; got < 4; ++got) {
        if (!get_buffer(objs[got], &b[got], "d", got == 3)) break;
        if (b[got].len / 8 != want[got]) {
            PyErr_SetString(PyExc_ValueError, "q must have nq and v, x, out nv entries");
            PyBuffer_Release(&b[got]);
            break;
        }
    }
    if (got < 4) { for (int k = 0; k < got; ++k) PyBuffer_Release(&b[k]); return nullptr; }
    const mrms::ArmRow& A = e.arms[row];
    const mrms::Model& M = e.models[plant ? A.plant : A.nominal];
    mrms::Work W;
    W.resize(static_cast<int>(M.joints.size()) + 1);
    const double* q = static_cast<double*>(b[0].buf);
    const double* v = static_cast<double*>(b[1].buf);
    const double* x = static_cast<double*>(b[2].buf);
    double* out = static_cast<double*>(b[3].buf);
    if (alg == 0) mrms::rnea(M, W, q, v, x, out); else mrms::aba(M, W, q, v, x, out);
    for (auto& bb : b) PyBuffer_Release(&bb);
    Py_RETURN_NONE;
}

// time_dynamics(row, reps) -> (rnea_s, aba_s): seconds per call of the row's nominal RNEA and
// true ABA at the base stage's state, timed in C++ (no Python per call); for benchmarks
PyObject* Engine_time_dynamics(PyEngine* self, PyObject* args) {
    int row, reps;
    if (!PyArg_ParseTuple(args, "ii", &row, &reps)) return nullptr;
    if (!ready(self)) return nullptr;
    Engine& e = *self->engine;
    if (row < 0 || row > e.n || reps < 1) { PyErr_SetString(PyExc_ValueError, "bad row or reps"); return nullptr; }
    const mrms::ArmRow& A = e.arms[row];
    const double* q = e.Y[0] + row * (e.nq + e.m);
    const double* v = q + e.nq;
    std::vector<double> x(e.m, 0.1), out(e.m, 0.0);
    mrms::Work W;
    W.resize(static_cast<int>(e.models[A.plant].joints.size()) + 1);
    volatile double sink = 0;
    auto t0 = std::chrono::steady_clock::now();
    mrms::WorldKin K;
    K.resize(static_cast<int>(e.models[A.plant].joints.size()) + 1);
    // as in the loop: kinematics once per arm and configuration, then RNEA and ABA
    for (int r = 0; r < reps; ++r) {
        mrms::world_kinematics(e.models[A.nominal], K, q);
        mrms::rnea_world(e.models[A.nominal], K, W, v, x.data(), out.data());
        sink += out[0];
    }
    auto t1 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) {
        if (!A.shared) mrms::world_kinematics(e.models[A.plant], K, q);
        mrms::aba_world(e.models[A.plant], K, W, v, x.data(), out.data());
        sink += out[0];
    }
    auto t2 = std::chrono::steady_clock::now();
    const double d1 = std::chrono::duration<double>(t1 - t0).count() / reps;
    const double d2 = std::chrono::duration<double>(t2 - t1).count() / reps;
    return Py_BuildValue("dd", d1, d2);
}

// bind_network(arrays, (E, R, S, distributed, trigger), (threshold, relative), triggered,
//              n_rec): the network layer's arrays (mrms/sim/_native.py NET_BUFFERS order)
PyObject* Engine_bind_network(PyEngine* self, PyObject* args) {
    PyObject *arrays, *flags;
    int E, R, S, dist, trig;
    double thr, rel;
    long long n_rec;
    if (!PyArg_ParseTuple(args, "O(iiiii)(dd)OL", &arrays, &E, &R, &S, &dist, &trig, &thr, &rel,
                          &flags, &n_rec))
        return nullptr;
    Engine& e = *self->engine;
    const int n = e.n, m = e.m, nq = e.nq, rq = e.nq + e.m;
    if (E != static_cast<int>(e.e_w.size()) || R < 1 || (S != 1 && S != 4) ||
        (S == 4) != (e.integrator == 1)) {
        PyErr_SetString(PyExc_ValueError, "bind_network(): sizes do not fit the engine");
        return nullptr;
    }
    if (!PyTuple_Check(arrays) || PyTuple_GET_SIZE(arrays) != 21) {
        PyErr_SetString(PyExc_TypeError, "bind_network() takes a tuple of 21 arrays");
        return nullptr;
    }
    release_list(self->net_views);
    auto* L = self->net_views;
    const std::initializer_list<const char*> I64 = {"l", "q"}, F64 = {"d"}, B = {"?"};
    auto item = [&](int k) { return PyTuple_GET_ITEM(arrays, k); };
    mrms::Net& N = e.net;
    void* p[21];
    const Py_ssize_t RR = R, EE = E, nn = n, NR = n_rec;
    struct Spec { std::initializer_list<const char*> f; Py_ssize_t size, count; };
    const Spec specs[21] = {
        {F64, 8, RR * (nn + 1) * rq}, {F64, 8, RR * (nn + 1) * m}, {B, 1, RR * (nn + 1)},
        {I64, 8, EE}, {F64, 8, EE * rq}, {F64, 8, EE * m}, {F64, 8, (nn + 1) * rq},
        {B, 1, nn + 1}, {F64, 8, nn * m}, {I64, 8, 5 * EE}, {I64, 8, nn + 1},
        {F64, 8, EE}, {F64, 8, EE}, {F64, 8, EE}, {F64, 8, EE}, {F64, 8, EE}, {I64, 8, EE},
        {F64, 8, NR * EE}, {F64, 8, NR * 5 * EE}, {F64, 8, NR * (nn + 1)}, {F64, 8, NR * nn * 2 * m}};
    for (int k = 0; k < 21; ++k) {
        p[k] = take_buffer(L, item(k), "array", specs[k].f, specs[k].size, specs[k].count,
                           true);
        if (p[k] == nullptr) { release_list(L); return nullptr; }
    }
    if (n_rec != e.n_rec) {
        release_list(L);
        PyErr_SetString(PyExc_ValueError, "bind_network(): recorder length differs from bind()'s");
        return nullptr;
    }
    N.ring = static_cast<double*>(p[0]); N.ring_t3 = static_cast<double*>(p[1]);
    N.ring_sent = static_cast<bool*>(p[2]); N.held = static_cast<long long*>(p[3]);
    N.held_x = static_cast<double*>(p[4]); N.held_t3 = static_cast<double*>(p[5]);
    N.last_x = static_cast<double*>(p[6]); N.has_sent = static_cast<bool*>(p[7]);
    N.tau3_last = static_cast<double*>(p[8]); N.counters = static_cast<long long*>(p[9]);
    N.broadcasts = static_cast<long long*>(p[10]);
    N.delay_sum = static_cast<double*>(p[11]); N.delay_min = static_cast<double*>(p[12]);
    N.delay_max = static_cast<double*>(p[13]); N.age_sum = static_cast<double*>(p[14]);
    N.age_max = static_cast<double*>(p[15]); N.age_count = static_cast<long long*>(p[16]);
    N.r_held = static_cast<double*>(p[17]); N.r_count = static_cast<double*>(p[18]);
    N.r_bc = static_cast<double*>(p[19]); N.r_e = static_cast<double*>(p[20]);
    if (!PySequence_Check(flags) || PySequence_Size(flags) != n + 1) {
        release_list(L);
        PyErr_SetString(PyExc_ValueError, "bind_network(): triggered must have n + 1 flags");
        return nullptr;
    }
    N.triggered.assign(n + 1, 0);
    for (int s2 = 0; s2 <= n; ++s2) {
        PyObject* o = PySequence_GetItem(flags, s2);
        N.triggered[s2] = static_cast<char>(o != nullptr && PyObject_IsTrue(o) == 1);
        Py_XDECREF(o);
    }
    N.E = E; N.R = R; N.S = S; N.distributed = dist; N.trigger = trig; N.thr = thr; N.rel = rel;
    N.status = nullptr; N.ev_ptr = nullptr;
    (void)nq;
    e.net_setup();
    N.on = 1;
    Py_RETURN_NONE;
}

// bind_chunk(k0, count, status, ev_ptr, ev_edge, ev_send, ev_delay): the network's plan of
// the send steps k0 .. k0 + count - 1 (mrms.network.processes.Chunk)
PyObject* Engine_bind_chunk(PyEngine* self, PyObject* args) {
    long long k0;
    int count;
    PyObject *st, *ptr, *edge, *send, *delay;
    if (!PyArg_ParseTuple(args, "LiOOOOO", &k0, &count, &st, &ptr, &edge, &send, &delay))
        return nullptr;
    Engine& e = *self->engine;
    mrms::Net& N = e.net;
    if (!N.on || count < 1 || count > e.chunk) {
        PyErr_SetString(PyExc_ValueError, "bind_chunk(): network not bound or bad count");
        return nullptr;
    }
    release_list(self->chunk_views);
    auto* L = self->chunk_views;
    const std::initializer_list<const char*> I64 = {"l", "q"}, F64 = {"d"}, I8 = {"b"};
    const Py_ssize_t nev = PyObject_Length(edge);
    if (nev < 0) return nullptr;
    void* a = take_buffer(L, st, "status", I8, 1, static_cast<Py_ssize_t>(count) * N.E, false);
    void* b = a ? take_buffer(L, ptr, "ev_ptr", I64, 8, static_cast<Py_ssize_t>(count) * N.S + 1, false) : nullptr;
    void* c = b ? take_buffer(L, edge, "ev_edge", I64, 8, nev, false) : nullptr;
    void* d = c ? take_buffer(L, send, "ev_send", I64, 8, nev, false) : nullptr;
    void* f = d ? take_buffer(L, delay, "ev_delay", F64, 8, nev, false) : nullptr;
    if (f == nullptr) { release_list(L); N.status = nullptr; return nullptr; }
    const long long* pp = static_cast<const long long*>(b);
    const long long* ee = static_cast<const long long*>(c);
    for (Py_ssize_t k = 0; k <= static_cast<Py_ssize_t>(count) * N.S; ++k)
        if (pp[k] < 0 || pp[k] > nev || (k > 0 && pp[k] < pp[k - 1])) {
            release_list(L); N.status = nullptr;
            PyErr_SetString(PyExc_ValueError, "bind_chunk(): ev_ptr is not a valid index");
            return nullptr;
        }
    for (Py_ssize_t k = 0; k < nev; ++k)
        if (ee[k] < 0 || ee[k] >= N.E) {
            release_list(L); N.status = nullptr;
            PyErr_SetString(PyExc_ValueError, "bind_chunk(): ev_edge out of range");
            return nullptr;
        }
    N.k0 = k0; N.count = count;
    N.status = static_cast<const int8_t*>(a); N.ev_ptr = pp; N.ev_edge = ee;
    N.ev_send = static_cast<const long long*>(d); N.ev_delay = static_cast<const double*>(f);
    Py_RETURN_NONE;
}

PyObject* Engine_sizes(PyEngine* self, PyObject*) {
    Engine& e = *self->engine;
    return Py_BuildValue("{s:i,s:i,s:i,s:i,s:i,s:i,s:L,s:L,s:L}", "ly", e.ly, "lk", e.lk,
                         "arm_y", e.arm_y, "arm_k", e.arm_k, "theta_f", e.th_f, "theta_l", e.th_l,
                         "y_len", e.y_len, "k_len", e.k_len, "acc_len", e.acc_len);
}

PyMethodDef Engine_methods[] = {
    {"bind", reinterpret_cast<PyCFunction>(Engine_bind), METH_VARARGS, "Bind the run's arrays."},
    {"run", reinterpret_cast<PyCFunction>(Engine_run), METH_VARARGS, "Run steps of one chunk."},
    {"set_received", reinterpret_cast<PyCFunction>(Engine_set_received), METH_VARARGS,
     "Errors from received states, refilled by a callable(t, stage)."},
    {"dynamics", reinterpret_cast<PyCFunction>(Engine_dynamics), METH_VARARGS, "One RNEA or ABA."},
    {"time_dynamics", reinterpret_cast<PyCFunction>(Engine_time_dynamics), METH_VARARGS,
     "Seconds per RNEA and ABA call."},
    {"sizes", reinterpret_cast<PyCFunction>(Engine_sizes), METH_NOARGS, "Layout sizes."},
    {"bind_network", reinterpret_cast<PyCFunction>(Engine_bind_network), METH_VARARGS,
     "Bind the network layer's arrays."},
    {"bind_chunk", reinterpret_cast<PyCFunction>(Engine_bind_chunk), METH_VARARGS,
     "Bind the network's plan of one chunk."},
    {nullptr, nullptr, 0, nullptr}};

PyTypeObject EngineType = {PyVarObject_HEAD_INIT(nullptr, 0)};

// model_dynamics(ints, floats, algorithm, q, v, x, out): RNEA or ABA of one model, in local
// frames (0, 1) or in the world frame (2, 3, the engine's)
// given as mrms.sim._native.model_parameters() gives it (for tests and benchmarks)
PyObject* model_dynamics(PyObject*, PyObject* args) {
    PyObject *ints, *floats, *oq, *ov, *ox, *oo;
    int alg;
    if (!PyArg_ParseTuple(args, "OOiOOOO", &ints, &floats, &alg, &oq, &ov, &ox, &oo)) return nullptr;
    Py_buffer bi, bf;
    if (PyObject_GetBuffer(ints, &bi, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) return nullptr;
    if (bi.itemsize != 8 || bi.format == nullptr ||
        (std::string(bi.format) != "l" && std::string(bi.format) != "q")) {
        PyBuffer_Release(&bi);
        PyErr_SetString(PyExc_TypeError, "ints must be a C-contiguous int64 array");
        return nullptr;
    }
    if (!get_buffer(floats, &bf, "d", false)) { PyBuffer_Release(&bi); return nullptr; }
    mrms::Model M;
    try {
        Reader R{static_cast<const long long*>(bi.buf), bi.len / 8, 0,
                 static_cast<const double*>(bf.buf), bf.len / 8, 0};
        const int nj = static_cast<int>(R.i());
        M.nq = static_cast<int>(R.i()); M.nv = static_cast<int>(R.i());
        for (double& g : M.gravity) g = R.f();
        M.joints.resize(nj);
        for (int j = 0; j < nj; ++j) {
            mrms::Joint& J = M.joints[j];
            J.kind = static_cast<int>(R.i()); J.parent = static_cast<int>(R.i());
            J.iq = static_cast<int>(R.i()); J.iv = static_cast<int>(R.i());
            if (J.parent >= j || J.iq < 0 || J.iv < 0 || J.iv >= M.nv || J.iq >= M.nq)
                throw std::runtime_error("bad joint indices in a model");
            for (double& x : J.axis) x = R.f();
            for (double& x : J.R) x = R.f();
            for (double& x : J.p) x = R.f();
            J.mass = R.f();
            for (double& x : J.com) x = R.f();
            for (double& x : J.Ic) x = R.f();
            J.armature = R.f();
        }
        if (R.pi != R.ni || R.pf != R.nf) throw std::runtime_error("specification has trailing entries");
    } catch (const std::exception& ex) {
        PyBuffer_Release(&bi); PyBuffer_Release(&bf);
        PyErr_SetString(PyExc_ValueError, ex.what());
        return nullptr;
    }
    PyBuffer_Release(&bi); PyBuffer_Release(&bf);
    M.finish();
    Py_buffer b[4];
    PyObject* objs[4] = {oq, ov, ox, oo};
    const Py_ssize_t want[4] = {M.nq, M.nv, M.nv, M.nv};
    int got = 0;
    for (; got < 4; ++got) {
        if (!get_buffer(objs[got], &b[got], "d", got == 3)) break;
        if (b[got].len / 8 != want[got]) {
            PyErr_SetString(PyExc_ValueError, "q must have nq and v, x, out nv entries");
            PyBuffer_Release(&b[got]);
            break;
        }
    }
    if (got < 4) { for (int k = 0; k < got; ++k) PyBuffer_Release(&b[k]); return nullptr; }
    mrms::Work W;
    W.resize(static_cast<int>(M.joints.size()) + 1);
    const double* q = static_cast<double*>(b[0].buf);
    const double* v = static_cast<double*>(b[1].buf);
    const double* x = static_cast<double*>(b[2].buf);
    double* out = static_cast<double*>(b[3].buf);
    if (alg == 0 || alg == 1) {
        if (alg == 0) mrms::rnea(M, W, q, v, x, out); else mrms::aba(M, W, q, v, x, out);
    } else {
        mrms::WorldKin K;
        K.resize(static_cast<int>(M.joints.size()) + 1);
        mrms::world_kinematics(M, K, q);
        if (alg == 2) mrms::rnea_world(M, K, W, v, x, out); else mrms::aba_world(M, K, W, v, x, out);
    }
    for (auto& bb : b) PyBuffer_Release(&bb);
    Py_RETURN_NONE;
}

PyMethodDef module_methods[] = {
    {"model_dynamics", model_dynamics, METH_VARARGS, "RNEA (0) or ABA (1) of one model."},
    {nullptr, nullptr, 0, nullptr}};

PyModuleDef moduledef = {PyModuleDef_HEAD_INIT, "_native_ext",
                         "Compiled closed loop of mrms (see mrms/sim/_native.py).", -1,
                         module_methods};

}  // namespace

PyMODINIT_FUNC PyInit__native_ext(void) {
    EngineType.tp_name = "mrms.sim._native_ext.Engine";
    EngineType.tp_basicsize = sizeof(PyEngine);
    EngineType.tp_flags = Py_TPFLAGS_DEFAULT;
    EngineType.tp_doc = "Engine(ints, floats): the compiled closed loop of one run.";
    EngineType.tp_new = Engine_new;
    EngineType.tp_init = reinterpret_cast<initproc>(Engine_init);
    EngineType.tp_dealloc = reinterpret_cast<destructor>(Engine_dealloc);
    EngineType.tp_methods = Engine_methods;
    if (PyType_Ready(&EngineType) < 0) return nullptr;
    PyObject* mod = PyModule_Create(&moduledef);
    if (mod == nullptr) return nullptr;
    Py_INCREF(&EngineType);
    if (PyModule_AddObject(mod, "Engine", reinterpret_cast<PyObject*>(&EngineType)) < 0) {
        Py_DECREF(&EngineType);
        Py_DECREF(mod);
        return nullptr;
    }
    PyModule_AddIntConstant(mod, "VERSION", 1);
    PyObject* rtol = PyFloat_FromDouble(mrms::BOUNDARY_RTOL);
    if (rtol == nullptr || PyModule_AddObject(mod, "BOUNDARY_RTOL", rtol) < 0) {
        Py_XDECREF(rtol);
        Py_DECREF(mod);
        return nullptr;
    }
    return mod;
}
