// The layered BrainRNN tick as one fused C++ kernel: forward over T ticks, and its backward through time.
//
// Built by decentral/brain/fused.py (g++ at first use, cached) and called through ctypes, so it needs no torch
// headers and compiles in about a second. The pure-PyTorch path of decentral/brain/kernels.py is the reference;
// tests/test_fused_tick.py checks this kernel against it.
//
// Layout. Nodes are in *internal order* (sorted by layer). States are (n, B) per tick, batch contiguous, so every
// edge is one multiply-add over a contiguous row of B values (vectorised by the compiler). Because a forward edge
// always leaves an earlier layer, visiting the nodes in internal order evaluates the layers in order: a node's
// pre-activation is complete when its turn comes, so the tick needs no per-layer pass at all. The backward visits
// them in reverse and pushes each node's pre-activation gradient to its sources (earlier nodes of the same tick
// through forward edges, the previous tick through recurrent and delayed ones), accumulating every weight's
// gradient in the same pass, straight into the gradient of the flat value vector.
//
// Weights are read from that flat value vector (`values`, see decentral.brain.core.ValueLayout) through value ids,
// so nothing is materialised per call; a value id of -1 means "absent" (a node without a bias).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#ifdef DECENTRAL_MVEC
// glibc's libmvec has vectorised tanh and exp; math.h declares them only under -ffast-math, which would also
// relax every sum here, so declare them for `omp simd` loops ourselves.
extern "C" float tanhf(float) noexcept __attribute__((simd("notinbranch")));
extern "C" double tanh(double) noexcept __attribute__((simd("notinbranch")));
extern "C" float expf(float) noexcept __attribute__((simd("notinbranch")));
extern "C" double exp(double) noexcept __attribute__((simd("notinbranch")));
#endif

typedef int64_t i64;

extern "C" {
// The structure of one LayeredCore, in internal order (built once in Python, see fused.py: Plan).
struct Plan {
  i64 n, n_in, n_out, act;
  const i64* order;                                    // internal position -> state index (h, drive columns)
  const i64 *rec_ptr, *rec_src, *rec_vid;              // incoming recurrent/delayed edges, CSR by destination
  const i64 *fwd_ptr, *fwd_src, *fwd_vid;              // incoming forward/skip edges (sources: earlier nodes)
  const i64 *inp_ptr, *inp_k, *inp_vid;                // observation-input weights per node
  const i64* bias_vid;                                 // (n,) value id of each node's bias, -1 for none
  const i64 *out_ptr, *out_o, *out_vid;                // readout weights per node
  const i64* bout_vid;                                 // (n_out,) value id of each readout bias, -1 for none
};
}

namespace {

template <typename S>
inline S val(const S* values, i64 vid) { return vid >= 0 ? values[vid] : S(0); }

template <typename S>
inline void axpy(S w, const S* __restrict x, S* __restrict y, i64 B) {
#pragma omp simd
  for (i64 b = 0; b < B; ++b) y[b] += w * x[b];
}

template <typename S>
inline S dot(const S* __restrict x, const S* __restrict y, i64 B) {
  S acc = 0;
#pragma omp simd reduction(+ : acc)
  for (i64 b = 0; b < B; ++b) acc += x[b] * y[b];
  return acc;
}

template <typename S>
inline S sum(const S* __restrict x, i64 B) {
  S acc = 0;
#pragma omp simd reduction(+ : acc)
  for (i64 b = 0; b < B; ++b) acc += x[b];
  return acc;
}

inline float tanh_(float v) { return tanhf(v); }
inline double tanh_(double v) { return tanh(v); }
inline float exp_(float v) { return expf(v); }
inline double exp_(double v) { return exp(v); }

// Activation codes as in decentral.brain.kernels.ACT_CODES: tanh, sigmoid, relu, identity.
template <typename S, int ACT>
inline void activate(const S* __restrict a, S* __restrict out, i64 B) {
  if (ACT == 0) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) out[b] = tanh_(a[b]);
  } else if (ACT == 1) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) out[b] = S(1) / (S(1) + exp_(-a[b]));
  } else if (ACT == 2) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) out[b] = a[b] > S(0) ? a[b] : S(0);
  } else {
    std::memcpy(out, a, sizeof(S) * B);
  }
}

// d loss / d pre-activation from d loss / d output `g` and the output `y`, as torch's *_backward ops.
template <typename S, int ACT>
inline void activate_backward(const S* __restrict g, const S* __restrict y, S* __restrict out, i64 B) {
  if (ACT == 0) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) out[b] = g[b] * (S(1) - y[b] * y[b]);
  } else if (ACT == 1) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) out[b] = g[b] * (S(1) - y[b]) * y[b];
  } else if (ACT == 2) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) out[b] = y[b] > S(0) ? g[b] : S(0);
  } else {
    std::memcpy(out, g, sizeof(S) * B);
  }
}

// T ticks. xs (T, B, n_in), h0 (B, n) state order, drives (T, B, n) or null -> ys (T, B, n_out), hT (B, n) and the
// internal states S (T + 1, n, B), S[0] = h0 (kept for the backward, which reads the previous tick's states).
template <typename S, int ACT>
void forward(const Plan& p, const S* values, const S* xs, const S* h0, const S* drives, i64 T, i64 B, S* ys,
             S* hT, S* states) {
  const i64 n = p.n, n_in = p.n_in, n_out = p.n_out;
  std::vector<S> xt(n_in * B), acc(B);
  for (i64 i = 0; i < n; ++i)
    for (i64 b = 0; b < B; ++b) states[i * B + b] = h0[b * n + p.order[i]];
  for (i64 t = 0; t < T; ++t) {
    const S* prev = states + t * n * B;
    S* cur = states + (t + 1) * n * B;
    const S* x = xs + t * B * n_in;
    for (i64 b = 0; b < B; ++b)
      for (i64 k = 0; k < n_in; ++k) xt[k * B + b] = x[b * n_in + k];
    for (i64 i = 0; i < n; ++i) {
      const S bias = val(values, p.bias_vid[i]);
      for (i64 b = 0; b < B; ++b) acc[b] = bias;
      if (drives) {
        const S* d = drives + t * B * n + p.order[i];
        for (i64 b = 0; b < B; ++b) acc[b] += d[b * n];
      }
      for (i64 e = p.inp_ptr[i]; e < p.inp_ptr[i + 1]; ++e) axpy(values[p.inp_vid[e]], &xt[p.inp_k[e] * B], acc.data(), B);
      for (i64 e = p.rec_ptr[i]; e < p.rec_ptr[i + 1]; ++e) axpy(values[p.rec_vid[e]], prev + p.rec_src[e] * B, acc.data(), B);
      for (i64 e = p.fwd_ptr[i]; e < p.fwd_ptr[i + 1]; ++e) axpy(values[p.fwd_vid[e]], cur + p.fwd_src[e] * B, acc.data(), B);
      activate<S, ACT>(acc.data(), cur + i * B, B);
    }
    S* y = ys + t * B * n_out;
    for (i64 o = 0; o < n_out; ++o) {
      const S bout = val(values, p.bout_vid[o]);
      for (i64 b = 0; b < B; ++b) y[b * n_out + o] = bout;
    }
    for (i64 i = 0; i < n; ++i)
      for (i64 e = p.out_ptr[i]; e < p.out_ptr[i + 1]; ++e) {
        const S w = values[p.out_vid[e]];
        const S* s = cur + i * B;
        S* yo = y + p.out_o[e];
        for (i64 b = 0; b < B; ++b) yo[b * n_out] += w * s[b];
      }
  }
  const S* last = states + T * n * B;
  for (i64 i = 0; i < n; ++i)
    for (i64 b = 0; b < B; ++b) hT[b * n + p.order[i]] = last[i * B + b];
}

// Backward through time of `forward`. gys (T, B, n_out) and gh (B, n) may be null (zero). Writes (each if not null)
// g_values (n_values, zeroed here), g_xs (T, B, n_in), g_h0 (B, n) and g_drives (T, B, n).
template <typename S, int ACT>
void backward(const Plan& p, const S* values, const S* xs, const S* states, const S* gys, const S* gh, i64 T,
              i64 B, i64 n_values, S* g_values, S* g_xs, S* g_h0, S* g_drives) {
  const i64 n = p.n, n_in = p.n_in, n_out = p.n_out;
  std::vector<S> gs(n * B), gnext(n * B, S(0)), G(B), xt(n_in * B), gxt(n_in * B), gyt(n_out * B);
  S* gv = g_values;
  if (gv) std::memset(gv, 0, sizeof(S) * n_values);
  if (gh)
    for (i64 i = 0; i < n; ++i)
      for (i64 b = 0; b < B; ++b) gnext[i * B + b] = gh[b * n + p.order[i]];
  for (i64 t = T - 1; t >= 0; --t) {
    const S* prev = states + t * n * B;
    const S* cur = states + (t + 1) * n * B;
    const S* x = xs + t * B * n_in;
    for (i64 b = 0; b < B; ++b)
      for (i64 k = 0; k < n_in; ++k) xt[k * B + b] = x[b * n_in + k];
    // d loss / d outputs of tick t: the next tick's share (through recurrent edges) plus the readout's
    std::memcpy(gs.data(), gnext.data(), sizeof(S) * n * B);
    std::fill(gnext.begin(), gnext.end(), S(0));
    if (gys) {
      const S* gy = gys + t * B * n_out;
      for (i64 b = 0; b < B; ++b)
        for (i64 o = 0; o < n_out; ++o) gyt[o * B + b] = gy[b * n_out + o];
      for (i64 o = 0; o < n_out; ++o)
        if (gv && p.bout_vid[o] >= 0) gv[p.bout_vid[o]] += sum(&gyt[o * B], B);
      for (i64 i = 0; i < n; ++i)
        for (i64 e = p.out_ptr[i]; e < p.out_ptr[i + 1]; ++e) {
          const S* gyo = &gyt[p.out_o[e] * B];
          axpy(values[p.out_vid[e]], gyo, &gs[i * B], B);
          if (gv) gv[p.out_vid[e]] += dot(cur + i * B, gyo, B);
        }
    }
    if (g_xs) std::fill(gxt.begin(), gxt.end(), S(0));
    for (i64 i = n - 1; i >= 0; --i) {
      activate_backward<S, ACT>(&gs[i * B], cur + i * B, G.data(), B);
      const S* g = G.data();
      if (g_drives) {
        S* d = g_drives + t * B * n + p.order[i];
        for (i64 b = 0; b < B; ++b) d[b * n] = g[b];
      }
      if (gv && p.bias_vid[i] >= 0) gv[p.bias_vid[i]] += sum(g, B);
      for (i64 e = p.inp_ptr[i]; e < p.inp_ptr[i + 1]; ++e) {
        const i64 k = p.inp_k[e];
        if (gv) gv[p.inp_vid[e]] += dot(g, &xt[k * B], B);
        if (g_xs) axpy(values[p.inp_vid[e]], g, &gxt[k * B], B);
      }
      for (i64 e = p.rec_ptr[i]; e < p.rec_ptr[i + 1]; ++e) {
        const i64 j = p.rec_src[e];
        if (gv) gv[p.rec_vid[e]] += dot(g, prev + j * B, B);
        axpy(values[p.rec_vid[e]], g, &gnext[j * B], B);
      }
      for (i64 e = p.fwd_ptr[i]; e < p.fwd_ptr[i + 1]; ++e) {
        const i64 j = p.fwd_src[e];
        if (gv) gv[p.fwd_vid[e]] += dot(g, cur + j * B, B);
        axpy(values[p.fwd_vid[e]], g, &gs[j * B], B);
      }
    }
    if (g_xs) {
      S* gx = g_xs + t * B * n_in;
      for (i64 b = 0; b < B; ++b)
        for (i64 k = 0; k < n_in; ++k) gx[b * n_in + k] = gxt[k * B + b];
    }
  }
  if (g_h0)
    for (i64 i = 0; i < n; ++i)
      for (i64 b = 0; b < B; ++b) g_h0[b * n + p.order[i]] = gnext[i * B + b];
}

template <typename S>
void forward_any(const Plan& p, const S* values, const S* xs, const S* h0, const S* drives, i64 T, i64 B, S* ys,
                 S* hT, S* states) {
  switch (p.act) {
    case 0: forward<S, 0>(p, values, xs, h0, drives, T, B, ys, hT, states); break;
    case 1: forward<S, 1>(p, values, xs, h0, drives, T, B, ys, hT, states); break;
    case 2: forward<S, 2>(p, values, xs, h0, drives, T, B, ys, hT, states); break;
    default: forward<S, 3>(p, values, xs, h0, drives, T, B, ys, hT, states);
  }
}

template <typename S>
void backward_any(const Plan& p, const S* values, const S* xs, const S* states, const S* gys, const S* gh, i64 T,
                  i64 B, i64 n_values, S* g_values, S* g_xs, S* g_h0, S* g_drives) {
  switch (p.act) {
    case 0: backward<S, 0>(p, values, xs, states, gys, gh, T, B, n_values, g_values, g_xs, g_h0, g_drives); break;
    case 1: backward<S, 1>(p, values, xs, states, gys, gh, T, B, n_values, g_values, g_xs, g_h0, g_drives); break;
    case 2: backward<S, 2>(p, values, xs, states, gys, gh, T, B, n_values, g_values, g_xs, g_h0, g_drives); break;
    default: backward<S, 3>(p, values, xs, states, gys, gh, T, B, n_values, g_values, g_xs, g_h0, g_drives);
  }
}

}  // namespace

extern "C" {
int decentral_fused_version() { return 1; }

void decentral_forward_f32(const Plan* p, const float* values, const float* xs, const float* h0, const float* drives,
                           i64 T, i64 B, float* ys, float* hT, float* states) {
  forward_any<float>(*p, values, xs, h0, drives, T, B, ys, hT, states);
}
void decentral_forward_f64(const Plan* p, const double* values, const double* xs, const double* h0,
                           const double* drives, i64 T, i64 B, double* ys, double* hT, double* states) {
  forward_any<double>(*p, values, xs, h0, drives, T, B, ys, hT, states);
}
void decentral_backward_f32(const Plan* p, const float* values, const float* xs, const float* states,
                            const float* gys, const float* gh, i64 T, i64 B, i64 n_values, float* g_values,
                            float* g_xs, float* g_h0, float* g_drives) {
  backward_any<float>(*p, values, xs, states, gys, gh, T, B, n_values, g_values, g_xs, g_h0, g_drives);
}
void decentral_backward_f64(const Plan* p, const double* values, const double* xs, const double* states,
                            const double* gys, const double* gh, i64 T, i64 B, i64 n_values, double* g_values,
                            double* g_xs, double* g_h0, double* g_drives) {
  backward_any<double>(*p, values, xs, states, gys, gh, T, B, n_values, g_values, g_xs, g_h0, g_drives);
}
}
