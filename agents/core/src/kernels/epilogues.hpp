// The epilogues of the products (kernels.hpp), over a SIMD traits type T (simd.hpp), and what the kernel
// headers share: the per-thread packing buffers. In an anonymous namespace, like the tiles (gemm_tiles.hpp).
#ifndef AACHER_LEARNING_KERNELS_EPILOGUES_HPP
#define AACHER_LEARNING_KERNELS_EPILOGUES_HPP

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <type_traits>

#include "kernels.hpp"

namespace {

using aacher::learning::kernels::Epi;
using aacher::learning::kernels::Epilogue;
using aacher::learning::kernels::Gemm;
using aacher::learning::kernels::Init;

inline long min_l(long a, long b) { return a < b ? a : b; }

// Per-thread buffers for packing, grown to the largest size seen and never shrunk (no allocation per call).
struct Scratch {
  float *p[3] = {nullptr, nullptr, nullptr};
  size_t cap[3] = {0, 0, 0};
  float *get(int which, size_t n) {
    if (cap[which] < n) {
      std::free(p[which]);
      const size_t bytes = (n * sizeof(float) + 63) / 64 * 64;
      p[which] = static_cast<float *>(std::aligned_alloc(64, bytes));
      if (!p[which]) throw std::bad_alloc();
      cap[which] = n;
    }
    return p[which];
  }
  ~Scratch() {
    for (float *q : p) std::free(q);
  }
};

inline Scratch &scratch() {
  thread_local Scratch s;
  return s;
}


// Applied to finished columns of C (all m rows), while they are in L1.
template <class T>
struct Epilogues {
  using V = typename T::V;
  static constexpr int W = T::W;
  static constexpr int NR = T::NR;
  // The LayerNorm backward takes a panel in groups of at most 4 columns: each row-sum vector is a chain over a
  // group's columns, and short chains let the CPU overlap the rows (about 2x faster than in groups of 12; the
  // same bits, as the columns stay in order).
  static constexpr int kBackwardGroup = NR < 4 ? NR : 4;

  // The loops below run f(i, std::false_type) on every whole vector of rows and f(i, std::true_type) on the
  // partial last one, so the main loop has no masks or branches; ld/st take that flag.
  template <class F>
  [[gnu::always_inline]] static void for_rows(long m, F &&f) {
    long i = 0;
    for (; i + W <= m; i += W) f(i, std::false_type{});
    if (i < m) f(i, std::true_type{});
  }
  template <class Tail>
  [[gnu::always_inline]] static V ld(const float *p, long i, long m, Tail) {
    if constexpr (Tail::value)
      return T::load_n(p + i, int(m - i));
    else
      return T::load(p + i);
  }
  template <class Tail>
  [[gnu::always_inline]] static void st(float *p, long i, long m, V v, Tail) {
    if constexpr (Tail::value)
      T::store_n(p + i, v, int(m - i));
    else
      T::store(p + i, v);
  }

  // Every pointer an epilogue uses is copied into a local first: a vector store may alias anything, so
  // fields read through g or e would be reloaded after each one.

  // The LayerNorm epilogues work on a panel's N columns together: their reductions are N independent chains.
  // Keep: xhat and rstd are kept for the backward (e.xhat and e.rstd not null).
  template <int N, bool Keep>
  static void layernorm_relu(const Gemm &g, const Epi &e, long j0) {
    const long m = g.m, ldc = g.ldc;
    const float *const gain = e.gain, *const beta = e.beta;
    float *const rstd = Keep ? e.rstd + j0 : nullptr;
    float *col[N], *xh[N];
    V s[N], mean[N], rv[N];
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) col[j] = g.c + (j0 + j) * ldc, xh[j] = Keep ? e.xhat + (j0 + j) * ldc : nullptr, s[j] = T::zero();
    for_rows(m, [&](long i, auto tail) {
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) s[j] = T::add(s[j], ld(col[j], i, m, tail));
    });
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) mean[j] = T::set1(T::hsum(s[j]) / float(m)), s[j] = T::zero();
    for_rows(m, [&](long i, auto tail) {
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        V d = T::sub(ld(col[j], i, m, tail), mean[j]);
        if constexpr (decltype(tail)::value) d = T::keep_n(d, int(m - i));  // lanes past the column must not count
        s[j] = T::fma(d, d, s[j]);
      }
    });
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) {
      const float r = 1.0f / __builtin_sqrtf(T::hsum(s[j]) / float(m) + aacher::learning::kernels::kLayerNormEps);
      if (Keep) rstd[j] = r;
      rv[j] = T::set1(r);
    }
    for_rows(m, [&](long i, auto tail) {
      const V gn = ld(gain, i, m, tail), bt = ld(beta, i, m, tail);
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        const V x = T::mul(T::sub(ld(col[j], i, m, tail), mean[j]), rv[j]);
        if (Keep) st(xh[j], i, m, x, tail);
        st(col[j], i, m, T::max(T::fma(x, gn, bt), T::zero()), tail);
      }
    });
  }

  // Row sums over the columns in order, so the gradient does not depend on the panel size. Grad: every column
  // of the panel adds to the row sums (else none does).
  template <int N, bool Grad>
  static void layernorm_relu_backward(const Gemm &g, const Epi &e, long j0) {
    const long m = g.m, ldc = g.ldc;
    const float *const gain = e.gain, *const beta = e.beta;
    float *const d_gain = e.d_gain, *const d_beta = e.d_beta, *const d_bias = e.d_bias;
    float *col[N];
    const float *xh[N];
    V s1[N], s2[N];
    float m1[N], m2[N], rs[N];
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) {
      col[j] = g.c + (j0 + j) * ldc, xh[j] = e.xhat + (j0 + j) * ldc;
      s1[j] = s2[j] = T::zero();
    }
    for_rows(m, [&](long i, auto tail) {
      const V gn = ld(gain, i, m, tail), bt = ld(beta, i, m, tail);
      V dgn = Grad && d_gain ? ld(d_gain, i, m, tail) : T::zero();
      V dbt = Grad && d_beta ? ld(d_beta, i, m, tail) : T::zero();
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        const V x = ld(xh[j], i, m, tail);
        // The ReLU's mask: its output max(x gain + beta, 0) > 0, as the forward computed it.
        const V d = T::where_positive(ld(col[j], i, m, tail), T::fma(x, gn, bt));
        if constexpr (Grad) dgn = T::fma(d, x, dgn), dbt = T::add(dbt, d);
        const V dg = T::mul(d, gn);
        s1[j] = T::add(s1[j], dg);
        s2[j] = T::fma(dg, x, s2[j]);
        st(col[j], i, m, dg, tail);
      }
      if (Grad && d_gain) st(d_gain, i, m, dgn, tail);
      if (Grad && d_beta) st(d_beta, i, m, dbt, tail);
    });
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) m1[j] = T::hsum(s1[j]) / float(m), m2[j] = T::hsum(s2[j]) / float(m), rs[j] = e.rstd[j0 + j];
    for_rows(m, [&](long i, auto tail) {
      V dbs = Grad && d_bias ? ld(d_bias, i, m, tail) : T::zero();
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        const V dz = T::mul(T::fnma(ld(xh[j], i, m, tail), T::set1(m2[j]), T::sub(ld(col[j], i, m, tail), T::set1(m1[j]))),
                            T::set1(rs[j]));
        st(col[j], i, m, dz, tail);
        if constexpr (Grad) dbs = T::add(dbs, dz);
      }
      if (Grad && d_bias) st(d_bias, i, m, dbs, tail);
    });
  }

  static void relu(const Gemm &g, long j0, int nr) {
    const long m = g.m, ldc = g.ldc;
    float *const c = g.c;
    for (long j = j0; j < j0 + nr; ++j)
      for_rows(m, [&](long i, auto tail) { st(c + j * ldc, i, m, T::max(ld(c + j * ldc, i, m, tail), T::zero()), tail); });
  }

  // Row vector by row vector, so d_bias stays in a register over the panel's columns (added in column order).
  static void relu_backward(const Gemm &g, const Epi &e, long j0, int nr) {
    const long m = g.m, ldc = g.ldc;
    float *const c = g.c + j0 * ldc;
    const float *const act = e.act + j0 * ldc;
    float *const d_bias = e.d_bias;
    const long gc = d_bias ? min_l(nr, e.grad_cols - j0) : 0;  // columns that add to d_bias
    for_rows(m, [&](long i, auto tail) {
      V dbs = gc > 0 ? ld(d_bias, i, m, tail) : T::zero();
      for (long j = 0; j < nr; ++j) {
        const V d = T::where_positive(ld(c + j * ldc, i, m, tail), ld(act + j * ldc, i, m, tail));
        st(c + j * ldc, i, m, d, tail);
        if (j < gc) dbs = T::add(dbs, d);
      }
      if (gc > 0) st(d_bias, i, m, dbs, tail);
    });
  }

  template <int N = NR>
  static void layernorm_panel(const Gemm &g, const Epi &e, long j0, int nr, bool backward) {
    if constexpr (N > 1) {
      if (nr < N) return layernorm_panel<N - 1>(g, e, j0, nr, backward);
    }
    if (!backward) return e.xhat ? layernorm_relu<N, true>(g, e, j0) : layernorm_relu<N, false>(g, e, j0);
    if constexpr (N > kBackwardGroup) {
      for (long p = j0; p < j0 + N; p += kBackwardGroup)
        layernorm_panel<kBackwardGroup>(g, e, p, int(min_l(kBackwardGroup, j0 + N - p)), true);
    } else {
      const long gc = min_l(N, e.grad_cols - j0);  // the group's columns that add to the row sums: the first gc
      if (gc >= N) return layernorm_relu_backward<N, true>(g, e, j0);
      if (gc <= 0) return layernorm_relu_backward<N, false>(g, e, j0);
      // Split where the gradient columns end (their row sums come first either way).
      layernorm_panel(g, e, j0, int(gc), true);
      layernorm_panel(g, e, j0 + gc, int(N - gc), true);
    }
  }

  static void apply(const Gemm &g, const Epi &e, long j0, int nr) {
    switch (e.kind) {
      case Epilogue::none:
        return;
      case Epilogue::relu:
        return relu(g, j0, nr);
      case Epilogue::relu_backward:
        return relu_backward(g, e, j0, nr);
      case Epilogue::layernorm_relu:
      case Epilogue::layernorm_relu_backward:
        // In panels of at most NR columns (the portable path hands over all columns at once).
        for (long p = j0; p < j0 + nr; p += NR)
          layernorm_panel(g, e, p, int(min_l(NR, j0 + nr - p)), e.kind == Epilogue::layernorm_relu_backward);
        return;
    }
  }
};

}  // namespace

#endif
