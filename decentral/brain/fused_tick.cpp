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
#include <type_traits>
#include <vector>

#ifdef DECENTRAL_MVEC
// glibc's libmvec has vectorised tanh and exp (float64 tanh, sigmoid); math.h declares them only under
// -ffast-math, which would also relax every sum here, so declare them for `omp simd` loops ourselves.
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
  const i64 *orec_ptr, *orec_dst, *orec_vid;           // the recurrent edges again, CSR by source (backward)
  const i64 *ofwd_ptr, *ofwd_dst, *ofwd_vid;           // the forward edges again, CSR by source (backward)
};
}

namespace {

// 32-byte vectors (GCC/Clang vector extensions; one AVX register, two SSE ones). Each node row of B values is
// processed in blocks of up to 4 vectors held in registers while all of the node's edges are summed into them,
// so an edge costs a load and a multiply-add per vector instead of a load-add-store of the accumulator row.
template <typename S> struct Vec;
template <> struct Vec<float> {
  typedef float v __attribute__((vector_size(32)));
  typedef float u __attribute__((vector_size(32), aligned(4)));  // unaligned loads and stores
};
template <> struct Vec<double> {
  typedef double v __attribute__((vector_size(32)));
  typedef double u __attribute__((vector_size(32), aligned(8)));
};

template <typename S>
inline S val(const S* values, i64 vid) { return vid >= 0 ? values[vid] : S(0); }

// a[0..NV) += sum over e in [e0, e1) of w[e] * base[src[e] * B + b0 ...] (NV vectors of a row).
template <typename S, int NV>
inline void accumulate(typename Vec<S>::v* a, const S* __restrict w, const i64* __restrict src, i64 e0, i64 e1,
                       const S* __restrict base, i64 B, i64 b0) {
  typedef typename Vec<S>::u U;
  for (i64 e = e0; e < e1; ++e) {
    const S we = w[e];
    const U* p = reinterpret_cast<const U*>(base + src[e] * B + b0);
    for (int k = 0; k < NV; ++k) a[k] += we * p[k];
  }
}

// The scalar tail of a row (the last B mod L entries): the same sum, one value at a time.
template <typename S>
inline S accumulate1(S a, const S* __restrict w, const i64* __restrict src, i64 e0, i64 e1, const S* __restrict base,
                     i64 B, i64 b) {
  for (i64 e = e0; e < e1; ++e) a += w[e] * base[src[e] * B + b];
  return a;
}

// The value list `vid` as weights (one gather per call, so the edge loops read them contiguously).
template <typename S>
std::vector<S> gather(const S* values, const i64* vid, i64 count) {
  std::vector<S> w(count);
  for (i64 e = 0; e < count; ++e) w[e] = values[vid[e]];
  return w;
}

// Partial sums of x[b] * y[b] over b < B as one vector (lane-wise; the tail goes to lane 0). The backward adds
// these into one vector accumulator per weight and reduces each only once at the end.
template <typename S>
inline typename Vec<S>::v dot_vec(const S* __restrict x, const S* __restrict y, i64 B) {
  typedef typename Vec<S>::v V;
  typedef typename Vec<S>::u U;
  constexpr int L = 32 / sizeof(S);
  V a0 = {}, a1 = {};  // two chains, so that consecutive multiply-adds do not wait on each other
  i64 b = 0;
  for (; b + 2 * L <= B; b += 2 * L) {
    a0 += *reinterpret_cast<const U*>(x + b) * *reinterpret_cast<const U*>(y + b);
    a1 += *reinterpret_cast<const U*>(x + b + L) * *reinterpret_cast<const U*>(y + b + L);
  }
  if (b + L <= B) { a0 += *reinterpret_cast<const U*>(x + b) * *reinterpret_cast<const U*>(y + b); b += L; }
  for (; b < B; ++b) a1[0] += x[b] * y[b];
  return a0 + a1;
}

template <typename S>
inline typename Vec<S>::v sum_vec(const S* __restrict x, i64 B) {
  typedef typename Vec<S>::v V;
  typedef typename Vec<S>::u U;
  constexpr int L = 32 / sizeof(S);
  V a = {};
  i64 b = 0;
  for (; b + L <= B; b += L) a += *reinterpret_cast<const U*>(x + b);
  for (; b < B; ++b) a[0] += x[b];
  return a;
}

template <typename S>
inline S hsum(typename Vec<S>::v a) {
  S s = 0;
  for (int k = 0; k < int(32 / sizeof(S)); ++k) s += a[k];
  return s;
}

// float32 tanh as a rational function (Eigen's generic_fast_tanh_float: odd degree-13 numerator, even degree-6
// denominator, input clamped to +-7.9; within 2.8e-7 of the exact tanh, against 1e-7 for torch's), on whole
// vectors: glibc's vectorised tanhf is about three times slower, and the activation was a third of the forward.
inline Vec<float>::v tanh_vec(Vec<float>::v a) {
  typedef Vec<float>::v V;
  const float c = 7.90531110763549805f;
  V x = a > c ? V{} + c : a;
  x = x < -c ? V{} - c : x;
  const V x2 = x * x;
  V p = V{} - 2.76076847742355e-16f;
  p = p * x2 + 2.00018790482477e-13f;
  p = p * x2 - 8.60467152213735e-11f;
  p = p * x2 + 5.12229709037114e-08f;
  p = p * x2 + 1.48572235717979e-05f;
  p = p * x2 + 6.37261928875436e-04f;
  p = p * x2 + 4.89352455891786e-03f;
  p = p * x;
  V q = V{} + 1.19825839466702e-06f;
  q = q * x2 + 1.18534705686654e-04f;
  q = q * x2 + 2.26843463243900e-03f;
  q = q * x2 + 4.89352518554385e-03f;
  const V r = p / q;
  const V ax = a < 0 ? -a : a;
  return ax < 0.0004f ? a : r;  // tanh(a) = a to float precision, and exact for tiny inputs
}

inline void tanh_row(float* a, i64 B) {
  typedef Vec<float>::u U;
  i64 b = 0;
  for (; b + 8 <= B; b += 8) *reinterpret_cast<U*>(a + b) = tanh_vec(*reinterpret_cast<U*>(a + b));
  for (; b < B; ++b) {
    Vec<float>::v t = {};
    t[0] = a[b];
    a[b] = tanh_vec(t)[0];
  }
}

inline void tanh_row(double* a, i64 B) {
#pragma omp simd
  for (i64 b = 0; b < B; ++b) a[b] = tanh(a[b]);
}

inline float exp_(float v) { return expf(v); }
inline double exp_(double v) { return exp(v); }

// Activation codes as in decentral.brain.kernels.ACT_CODES: tanh, sigmoid, relu, identity. In place on a row.
template <typename S, int ACT>
inline void activate(S* __restrict a, i64 B) {
  if (ACT == 0) {
    tanh_row(a, B);
  } else if (ACT == 1) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) a[b] = S(1) / (S(1) + exp_(-a[b]));
  } else if (ACT == 2) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) a[b] = a[b] > S(0) ? a[b] : S(0);
  }
}

// g <- d loss / d pre-activation from d loss / d output `g` and the output `y`, as torch's *_backward ops.
template <typename S, int ACT>
inline void activate_backward(S* __restrict g, const S* __restrict y, i64 B) {
  if (ACT == 0) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) g[b] = g[b] * (S(1) - y[b] * y[b]);
  } else if (ACT == 1) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) g[b] = g[b] * (S(1) - y[b]) * y[b];
  } else if (ACT == 2) {
#pragma omp simd
    for (i64 b = 0; b < B; ++b) g[b] = y[b] > S(0) ? g[b] : S(0);
  }
}

// The activation of a core is chosen per row at run time (one well-predicted branch per B values), which keeps
// the library to one instantiation per dtype and its build short.
template <typename S>
inline void activate_any(int act, S* a, i64 B) {
  switch (act) {
    case 0: activate<S, 0>(a, B); break;
    case 1: activate<S, 1>(a, B); break;
    case 2: activate<S, 2>(a, B); break;
    default: break;
  }
}

template <typename S>
inline void activate_backward_any(int act, S* g, const S* y, i64 B) {
  switch (act) {
    case 0: activate_backward<S, 0>(g, y, B); break;
    case 1: activate_backward<S, 1>(g, y, B); break;
    case 2: activate_backward<S, 2>(g, y, B); break;
    default: break;
  }
}

// Runs body.template operator()<NV>(b0) over the blocks of a row (4, 2, 1 vectors), then tail(b) per leftover.
template <typename S, typename Body, typename Tail>
inline void for_blocks(i64 B, Body&& body, Tail&& tail) {
  constexpr int L = 32 / sizeof(S);
  i64 b0 = 0;
  for (; b0 + 4 * L <= B; b0 += 4 * L) body(std::integral_constant<int, 4>(), b0);
  if (b0 + 2 * L <= B) { body(std::integral_constant<int, 2>(), b0); b0 += 2 * L; }
  if (b0 + L <= B) { body(std::integral_constant<int, 1>(), b0); b0 += L; }
  for (; b0 < B; ++b0) tail(b0);
}

// Row transpose helpers: (B, m) row-major <-> (m, B), with a column permutation `cols` (or the identity).
template <typename S>
inline void to_rows(const S* src, i64 B, i64 m, const i64* cols, S* dst) {
  for (i64 b = 0; b < B; ++b)
    for (i64 r = 0; r < m; ++r) dst[r * B + b] = src[b * m + (cols ? cols[r] : r)];
}
template <typename S>
inline void from_rows(const S* src, i64 B, i64 m, const i64* cols, S* dst) {
  for (i64 r = 0; r < m; ++r) {
    const i64 c = cols ? cols[r] : r;
    for (i64 b = 0; b < B; ++b) dst[b * m + c] = src[r * B + b];
  }
}

// T ticks. xs (T, B, n_in), h0 (B, n) state order, drives (T, B, n) or null -> ys (T, B, n_out), hT (B, n) and the
// internal states S (T + 1, n, B), S[0] = h0 (kept for the backward, which reads the previous tick's states).
template <typename S>
void forward(const Plan& p, const S* values, const S* xs, const S* h0, const S* drives, i64 T, i64 B, S* ys,
             S* hT, S* states) {
  typedef typename Vec<S>::v V;
  typedef typename Vec<S>::u U;
  const i64 n = p.n, n_in = p.n_in, n_out = p.n_out;
  const std::vector<S> w_inp = gather(values, p.inp_vid, p.inp_ptr[n]), w_rec = gather(values, p.rec_vid, p.rec_ptr[n]),
                       w_fwd = gather(values, p.fwd_vid, p.fwd_ptr[n]);
  std::vector<S> bias(n), xt(n_in * B), dt(drives ? n * B : 0);
  for (i64 i = 0; i < n; ++i) bias[i] = val(values, p.bias_vid[i]);
  to_rows(h0, B, n, p.order, states);
  for (i64 t = 0; t < T; ++t) {
    const S* prev = states + t * n * B;
    S* cur = states + (t + 1) * n * B;
    to_rows(xs + t * B * n_in, B, n_in, static_cast<const i64*>(nullptr), xt.data());
    if (drives) to_rows(drives + t * B * n, B, n, p.order, dt.data());
    for (i64 i = 0; i < n; ++i) {
      const i64 i0 = p.inp_ptr[i], i1 = p.inp_ptr[i + 1], r0 = p.rec_ptr[i], r1 = p.rec_ptr[i + 1];
      const i64 f0 = p.fwd_ptr[i], f1 = p.fwd_ptr[i + 1];
      S* row = cur + i * B;
      const S* drow = drives ? dt.data() + i * B : nullptr;
      for_blocks<S>(
          B,
          [&](auto nv, i64 b0) {
            constexpr int NV = decltype(nv)::value;
            V a[NV];
            for (int k = 0; k < NV; ++k) {
              a[k] = bias[i] - V{};
              if (drow) a[k] += reinterpret_cast<const U*>(drow + b0)[k];
            }
            accumulate<S, NV>(a, w_inp.data(), p.inp_k, i0, i1, xt.data(), B, b0);
            accumulate<S, NV>(a, w_rec.data(), p.rec_src, r0, r1, prev, B, b0);
            accumulate<S, NV>(a, w_fwd.data(), p.fwd_src, f0, f1, cur, B, b0);
            for (int k = 0; k < NV; ++k) reinterpret_cast<U*>(row + b0)[k] = a[k];
          },
          [&](i64 b) {
            S a = bias[i] + (drow ? drow[b] : S(0));
            a = accumulate1(a, w_inp.data(), p.inp_k, i0, i1, xt.data(), B, b);
            a = accumulate1(a, w_rec.data(), p.rec_src, r0, r1, prev, B, b);
            row[b] = accumulate1(a, w_fwd.data(), p.fwd_src, f0, f1, cur, B, b);
          });
      activate_any<S>(int(p.act), row, B);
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
  from_rows(states + T * n * B, B, n, p.order, hT);
}

// Backward through time of `forward`. gys (T, B, n_out) and gh (B, n) may be null (zero). Writes (each if not null)
// g_values (n_values, zeroed here), g_xs (T, B, n_in), g_h0 (B, n) and g_drives (T, B, n).
//
// Pull form: node i's output gradient is the sum over its *outgoing* edges of weight x the destination's
// pre-activation gradient (forward edges: later nodes of the same tick, already done when the nodes are visited in
// reverse; recurrent edges: the next tick's), plus the readout's share, so it too is summed in registers. The
// pre-activation gradients of all ticks G (T, n, B) are kept, and every weight gradient is then one dot product
// over all T*B samples.
template <typename S>
void backward(const Plan& p, const S* values, const S* xs, const S* states, const S* gys, const S* gh, i64 T,
              i64 B, i64 n_values, S* g_values, S* g_xs, S* g_h0, S* g_drives) {
  typedef typename Vec<S>::v V;
  typedef typename Vec<S>::u U;
  const i64 n = p.n, n_in = p.n_in, n_out = p.n_out, nB = n * B;
  const std::vector<S> w_orec = gather(values, p.orec_vid, p.orec_ptr[n]),
                       w_ofwd = gather(values, p.ofwd_vid, p.ofwd_ptr[n]),
                       w_out = gather(values, p.out_vid, p.out_ptr[n]);
  std::vector<S> G(T * nB), gyt(gys ? T * n_out * B : 0), ght(gh ? nB : 0), xt(T * n_in * B);
  if (gys)
    for (i64 t = 0; t < T; ++t) to_rows(gys + t * B * n_out, B, n_out, static_cast<const i64*>(nullptr), &gyt[t * n_out * B]);
  if (gh) to_rows(gh, B, n, p.order, ght.data());
  for (i64 t = 0; t < T; ++t) to_rows(xs + t * B * n_in, B, n_in, static_cast<const i64*>(nullptr), &xt[t * n_in * B]);
  // Weight gradients: one vector accumulator per weight, summed while its rows are in cache (see dot_vec).
  const bool gw = g_values != nullptr;
  const i64 n_rec = p.rec_ptr[n], n_fwd = p.fwd_ptr[n], n_inp = p.inp_ptr[n], n_ro = p.out_ptr[n];
  std::vector<V> acc(gw ? n + n_rec + n_fwd + n_inp + n_ro : 0);
  V* acc_bias = acc.data();
  V* acc_rec = acc_bias + (gw ? n : 0);
  V* acc_fwd = acc_rec + (gw ? n_rec : 0);
  V* acc_inp = acc_fwd + (gw ? n_fwd : 0);
  V* acc_out = acc_inp + (gw ? n_inp : 0);
  for (i64 t = T - 1; t >= 0; --t) {
    const S* prev = states + t * nB;
    const S* cur = states + (t + 1) * nB;
    const S* x_t = &xt[t * n_in * B];
    S* Gt = &G[t * nB];
    const S* Gnext = t + 1 < T ? &G[(t + 1) * nB] : nullptr;
    const S* gy = gys ? &gyt[t * n_out * B] : nullptr;
    const S* gh_t = gh && t == T - 1 ? ght.data() : nullptr;
    for (i64 i = n - 1; i >= 0; --i) {
      const i64 r0 = p.orec_ptr[i], r1 = Gnext ? p.orec_ptr[i + 1] : r0;
      const i64 f0 = p.ofwd_ptr[i], f1 = p.ofwd_ptr[i + 1];
      const i64 o0 = p.out_ptr[i], o1 = gy ? p.out_ptr[i + 1] : o0;
      S* row = Gt + i * B;
      for_blocks<S>(
          B,
          [&](auto nv, i64 b0) {
            constexpr int NV = decltype(nv)::value;
            V a[NV];
            for (int k = 0; k < NV; ++k) a[k] = gh_t ? V(reinterpret_cast<const U*>(gh_t + i * B + b0)[k]) : V{};
            accumulate<S, NV>(a, w_orec.data(), p.orec_dst, r0, r1, Gnext, B, b0);
            accumulate<S, NV>(a, w_ofwd.data(), p.ofwd_dst, f0, f1, Gt, B, b0);
            accumulate<S, NV>(a, w_out.data(), p.out_o, o0, o1, gy, B, b0);
            for (int k = 0; k < NV; ++k) reinterpret_cast<U*>(row + b0)[k] = a[k];
          },
          [&](i64 b) {
            S a = gh_t ? gh_t[i * B + b] : S(0);
            a = accumulate1(a, w_orec.data(), p.orec_dst, r0, r1, Gnext, B, b);
            a = accumulate1(a, w_ofwd.data(), p.ofwd_dst, f0, f1, Gt, B, b);
            row[b] = accumulate1(a, w_out.data(), p.out_o, o0, o1, gy, B, b);
          });
      activate_backward_any<S>(int(p.act), row, cur + i * B, B);
      if (gw) {
        acc_bias[i] += sum_vec(row, B);
        for (i64 e = p.rec_ptr[i]; e < p.rec_ptr[i + 1]; ++e) acc_rec[e] += dot_vec(row, prev + p.rec_src[e] * B, B);
        for (i64 e = p.fwd_ptr[i]; e < p.fwd_ptr[i + 1]; ++e) acc_fwd[e] += dot_vec(row, cur + p.fwd_src[e] * B, B);
        for (i64 e = p.inp_ptr[i]; e < p.inp_ptr[i + 1]; ++e) acc_inp[e] += dot_vec(row, x_t + p.inp_k[e] * B, B);
        if (gy)
          for (i64 e = p.out_ptr[i]; e < p.out_ptr[i + 1]; ++e)
            acc_out[e] += dot_vec(cur + i * B, gy + p.out_o[e] * B, B);
      }
    }
  }
  if (g_h0) {  // through the recurrent edges of tick 0 to h0
    std::vector<S> g(nB);
    for (i64 j = 0; j < n; ++j) {
      const i64 r0 = p.orec_ptr[j], r1 = T > 0 ? p.orec_ptr[j + 1] : r0;
      S* row = &g[j * B];
      for_blocks<S>(
          B,
          [&](auto nv, i64 b0) {
            constexpr int NV = decltype(nv)::value;
            V a[NV] = {};
            accumulate<S, NV>(a, w_orec.data(), p.orec_dst, r0, r1, G.data(), B, b0);
            for (int k = 0; k < NV; ++k) reinterpret_cast<U*>(row + b0)[k] = a[k];
          },
          [&](i64 b) { row[b] = accumulate1(S(0), w_orec.data(), p.orec_dst, r0, r1, G.data(), B, b); });
    }
    from_rows(g.data(), B, n, p.order, g_h0);
  }
  if (g_drives)
    for (i64 t = 0; t < T; ++t) from_rows(&G[t * nB], B, n, p.order, g_drives + t * B * n);
  if (g_xs) {
    std::vector<S> gx(n_in * B);
    for (i64 t = 0; t < T; ++t) {
      std::fill(gx.begin(), gx.end(), S(0));
      for (i64 i = 0; i < n; ++i)
        for (i64 e = p.inp_ptr[i]; e < p.inp_ptr[i + 1]; ++e) {
          const S w = values[p.inp_vid[e]];
          const S* g = &G[t * nB + i * B];
          S* dst = &gx[p.inp_k[e] * B];
          for (i64 b = 0; b < B; ++b) dst[b] += w * g[b];
        }
      from_rows(gx.data(), B, n_in, static_cast<const i64*>(nullptr), g_xs + t * B * n_in);
    }
  }
  if (!gw) return;
  S* gv = g_values;
  std::memset(gv, 0, sizeof(S) * n_values);
  for (i64 i = 0; i < n; ++i)
    if (p.bias_vid[i] >= 0) gv[p.bias_vid[i]] = hsum<S>(acc_bias[i]);
  for (i64 e = 0; e < n_rec; ++e) gv[p.rec_vid[e]] = hsum<S>(acc_rec[e]);
  for (i64 e = 0; e < n_fwd; ++e) gv[p.fwd_vid[e]] = hsum<S>(acc_fwd[e]);
  for (i64 e = 0; e < n_inp; ++e) gv[p.inp_vid[e]] = hsum<S>(acc_inp[e]);
  if (gys)
    for (i64 e = 0; e < n_ro; ++e) gv[p.out_vid[e]] = hsum<S>(acc_out[e]);
  if (gys)
    for (i64 o = 0; o < n_out; ++o)
      if (p.bout_vid[o] >= 0) {
        V a = {};  // lane-wise partial sums, as for every other gradient: closer to torch's pairwise sums
        for (i64 t = 0; t < T; ++t) a += sum_vec(&gyt[(t * n_out + o) * B], B);
        gv[p.bout_vid[o]] = hsum<S>(a);
      }
}

}  // namespace

extern "C" {
int decentral_fused_version() { return 4; }

void decentral_forward_f32(const Plan* p, const float* values, const float* xs, const float* h0, const float* drives,
                           i64 T, i64 B, float* ys, float* hT, float* states) {
  forward<float>(*p, values, xs, h0, drives, T, B, ys, hT, states);
}
void decentral_forward_f64(const Plan* p, const double* values, const double* xs, const double* h0,
                           const double* drives, i64 T, i64 B, double* ys, double* hT, double* states) {
  forward<double>(*p, values, xs, h0, drives, T, B, ys, hT, states);
}
void decentral_backward_f32(const Plan* p, const float* values, const float* xs, const float* states,
                            const float* gys, const float* gh, i64 T, i64 B, i64 n_values, float* g_values,
                            float* g_xs, float* g_h0, float* g_drives) {
  backward<float>(*p, values, xs, states, gys, gh, T, B, n_values, g_values, g_xs, g_h0, g_drives);
}
void decentral_backward_f64(const Plan* p, const double* values, const double* xs, const double* states,
                            const double* gys, const double* gh, i64 T, i64 B, i64 n_values, double* g_values,
                            double* g_xs, double* g_h0, double* g_drives) {
  backward<double>(*p, values, xs, states, gys, gh, T, B, n_values, g_values, g_xs, g_h0, g_drives);
}
}
