// The network layer in the compiled loop: the same steps as mrms/network/runtime.py
// (send, deliver, ages, errors from what arrived, the leader's broadcast per follower,
// the τ3 exchange), on the arrays that NetworkRuntime owns and binds here.
//
// What is state-independent (each send instant's transmission status, the events
// of every evaluation: arrivals and resets) is planned in Python per chunk
// (mrms/network/processes.py, NetworkPlan.chunk) and bound with bind_chunk.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace mrms {

struct Net {
    int on = 0;
    int E = 0, R = 0, S = 1, distributed = 0;
    int trigger = 0;
    double thr = 0.0, rel = 0.0;
    std::vector<char> triggered;      // (n + 1) senders under the trigger
    // owned by Python (NetworkRuntime), see its attributes of the same names
    double* ring = nullptr;           // (R, n + 1, nq + m)
    double* ring_t3 = nullptr;        // (R, n + 1, m)
    bool* ring_sent = nullptr;        // (R, n + 1)
    long long* held = nullptr;        // (E)
    double* held_x = nullptr;         // (E, nq + m)
    double* held_t3 = nullptr;        // (E, m)
    double* last_x = nullptr;         // (n + 1, nq + m)
    bool* has_sent = nullptr;         // (n + 1)
    double* tau3_last = nullptr;      // (n, m)
    long long* counters = nullptr;    // (5, E): sent, lost, dropped, delivered, used
    long long* broadcasts = nullptr;  // (n + 1)
    double *delay_sum = nullptr, *delay_min = nullptr, *delay_max = nullptr;
    double *age_sum = nullptr, *age_max = nullptr;
    long long* age_count = nullptr;
    // the current chunk (Chunk of processes.py)
    long long k0 = 0;
    int count = 0;
    const int8_t* status = nullptr;   // (count, E)
    const long long* ev_ptr = nullptr;  // (count * S + 1)
    const long long* ev_edge = nullptr;
    const long long* ev_send = nullptr;
    const double* ev_delay = nullptr;
    // recorder (NetworkRecorder)
    double *r_held = nullptr, *r_count = nullptr, *r_bc = nullptr, *r_e = nullptr;
    // work: what each follower holds of the leader, errors of the live states
    std::vector<double> lead_x, lead_gain, phi_rx, true_e, xrx;
    std::vector<int> lead_edge;       // (n) the leader edge of follower i, -1: none
};

}  // namespace mrms
