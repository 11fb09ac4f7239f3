// The fp32 products, written once over a SIMD traits type T (simd.hpp) and compiled in one translation unit per
// instruction set. Everything here is in an anonymous namespace: each unit gets its own copy, built with
// its own -m flags.
//
// The product: C is cut into column panels of NR columns; each panel's B part (k x NR) is packed into a small
// contiguous buffer, then every MR = 2 W rows of C are one micro-tile: 2 x NR vector accumulators fed by two
// vector loads of A and NR broadcasts of B per step of k. op(A) is packed once per product into MR-row panels, so the
// tiles read it as one stream (read in place, its columns lie a leading dimension apart and alias in L1). When a panel is done, all its rows are
// final, so the epilogue (epilogues.hpp) runs on its NR columns while they are in L1. Results do not depend on the panel or
// the column range a column falls in: every element is summed in k order, so splitting the columns of a
// product over tasks gives the same bits.
//
// Products with few rows (output layers: 1..8 rows) take a dot-product path instead, and those whose op(B) is
// transposed are computed as C^T = op(B)^T op(A)^T.
#ifndef AACHER_LEARNING_KERNELS_GEMM_TILES_HPP
#define AACHER_LEARNING_KERNELS_GEMM_TILES_HPP

#include <time.h>

#include "epilogues.hpp"

namespace {

template <class T>
struct Kern {
  using V = typename T::V;
  static constexpr int W = T::W;
  static constexpr int MR = 2 * W;
  static constexpr int NR = T::NR;
  static constexpr long KMAX = 512;  // k up to this is one block (every layer of the MLP)
  static constexpr long KC = 256;    // the block for larger k (weight gradients of large batches)
  static constexpr int SMALL_M = 8;  // products with at most this many rows take the dot-product path

  // ---- the micro-tile ------------------------------------------------------------------------------------

  // A tile's accumulators at the start: C itself (accumulate), the bias of each row, or 0. m0, m1: the rows
  // of the tile's two vectors that are real (both W unless Mask).
  template <int N, bool Mask>
  [[gnu::always_inline]] static void start_tile(const float *c, long ldc, int m0, int m1, Init init,
                                                const float *bias, V *c0, V *c1) {
    if (init == Init::accumulate) {
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) {
        c0[j] = Mask ? T::load_n(c + j * ldc, m0) : T::load(c + j * ldc);
        c1[j] = Mask ? T::load_n(c + j * ldc + W, m1) : T::load(c + j * ldc + W);
      }
    } else {
      const V b0 = init == Init::bias ? (Mask ? T::load_n(bias, m0) : T::load(bias)) : T::zero();
      const V b1 = init == Init::bias ? (Mask ? T::load_n(bias + W, m1) : T::load(bias + W)) : T::zero();
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) c0[j] = b0, c1[j] = b1;
    }
  }

  // A tile's accumulators into C (only the real rows m0, m1 when Mask).
  template <int N, bool Mask>
  [[gnu::always_inline]] static void finish_tile(float *c, long ldc, int m0, int m1, const V *c0, const V *c1) {
#pragma GCC unroll 16
    for (int j = 0; j < N; ++j) {
      if (Mask) {
        T::store_n(c + j * ldc, c0[j], m0);
        T::store_n(c + j * ldc + W, c1[j], m1);
      } else {
        T::store(c + j * ldc, c0[j]);
        T::store(c + j * ldc + W, c1[j]);
      }
    }
  }

  // C[0..mr, 0..N) (ld ldc) = init + sum_p A[0..mr, p] B[p, 0..N), A with leading dimension lda. B is a packed
  // panel with NR floats per p (ldb 0), or columns ldb apart. Mask: mr < MR (the last rows), else mr == MR.
  template <int N, bool Mask>
  static void tile(long k, const float *a, long lda, const float *bp, long ldb, float *c, long ldc, int mr, Init init,
                   const float *bias) {
    const int m0 = Mask ? (mr < W ? mr : W) : W;
    const int m1 = Mask ? (mr > W ? mr - W : 0) : W;
    V c0[N], c1[N];
    start_tile<N, Mask>(c, ldc, m0, m1, init, bias, c0, c1);
    if (ldb == 0) {
#pragma GCC unroll 2
      for (long p = 0; p < k; ++p) {
        const float *ap = a + p * lda;
        const V a0 = Mask ? T::load_n(ap, m0) : T::load(ap);
        const V a1 = Mask ? T::load_n(ap + W, m1) : T::load(ap + W);
        const float *bq = bp + p * NR;
#pragma GCC unroll 16
        for (int j = 0; j < N; ++j) {
          const V b = T::set1(bq[j]);
          c0[j] = T::fma(a0, b, c0[j]);
          c1[j] = T::fma(a1, b, c1[j]);
        }
      }
    } else {
      const float *bj[N];
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) bj[j] = bp + j * ldb;
#pragma GCC unroll 2
      for (long p = 0; p < k; ++p) {
        const float *ap = a + p * lda;
        const V a0 = Mask ? T::load_n(ap, m0) : T::load(ap);
        const V a1 = Mask ? T::load_n(ap + W, m1) : T::load(ap + W);
#pragma GCC unroll 16
        for (int j = 0; j < N; ++j) {
          const V b = T::set1(bj[j][p]);
          c0[j] = T::fma(a0, b, c0[j]);
          c1[j] = T::fma(a1, b, c1[j]);
        }
      }
    }
    finish_tile<N, Mask>(c, ldc, m0, m1, c0, c1);
  }

  using TileFn = void (*)(long, const float *, long, const float *, long, float *, long, int, Init, const float *);

  // For one or two columns (acting on a state or two) a tile of TR W rows: TR N accumulator chains (the MR-row
  // tile has only 2 N, too few to hide the FMA latency), and each column of A (read in place) is read TR W
  // contiguous floats at a time. Each element is the same chain of FMAs in k order, so the same bits.
  static constexpr int TR = W >= 16 ? 8 : 4;
  static constexpr int TALL = TR * W;
  template <int N>
  static void tall_tile(long k, const float *a, long lda, const float *bp, long ldb, float *c, long ldc, Init init,
                        const float *bias) {
    V acc[TR][N];
#pragma GCC unroll 8
    for (int r = 0; r < TR; ++r) {
      const V start = init == Init::bias ? T::load(bias + r * W) : T::zero();
#pragma GCC unroll 2
      for (int j = 0; j < N; ++j) acc[r][j] = init == Init::accumulate ? T::load(c + j * ldc + r * W) : start;
    }
    for (long p = 0; p < k; ++p) {
      const float *ap = a + p * lda;
      V b[N];
#pragma GCC unroll 2
      for (int j = 0; j < N; ++j) b[j] = T::set1(ldb ? bp[j * ldb + p] : bp[p * NR + j]);
#pragma GCC unroll 8
      for (int r = 0; r < TR; ++r) {
        const V av = T::load(ap + r * W);
#pragma GCC unroll 2
        for (int j = 0; j < N; ++j) acc[r][j] = T::fma(av, b[j], acc[r][j]);
      }
    }
#pragma GCC unroll 8
    for (int r = 0; r < TR; ++r)
#pragma GCC unroll 2
      for (int j = 0; j < N; ++j) T::store(c + j * ldc + r * W, acc[r][j]);
  }

  template <int N>
  static TileFn tile_for(bool mask) {
    return mask ? &tile<N, true> : &tile<N, false>;
  }
  // The tile for nr columns (1..NR).
  template <int N = NR>
  static TileFn pick(int nr, bool mask) {
    if constexpr (N == 1) {
      return tile_for<1>(mask);
    } else {
      return nr == N ? tile_for<N>(mask) : pick<N - 1>(nr, mask);
    }
  }

  // ---- packing --------------------------------------------------------------------------------------------

  // Bp[p * NR + j] = op(B)(k0 + p, j0 + j) for p < kc, j < nr, op(B) = B^T (whose rows are contiguous). An
  // untransposed B is read in place: its columns are contiguous already.
  // A full-width store (W >= NR) spills into the next row, which is written after it, and at the end into the
  // buffer's W floats of slack: plain stores, as masked ones are slow on some CPUs.
  static void pack_bt(const float *b, long ldb, long k0, long kc, long j0, int nr, float *bp) {
    static_assert(W >= NR, "a row of the panel fits one vector");
    for (long p = 0; p < kc; ++p) T::store(bp + p * NR, T::load_n(b + (k0 + p) * ldb + j0, nr));
  }

  // ---- products with few rows -----------------------------------------------------------------------------

  // C(i, j) = init + dot(row i of op(A), column j of op(B)): rows are packed contiguous (ar, m x k row-major),
  // columns of B are read in place (!tb). MM rows x JJ columns of vector accumulators, then horizontal sums.
  template <int MM, int JJ>
  static void dot_tile(long k, const float *ar, long lds, const float *b, long ldb, float *c, long ldc, Init init,
                       const float *bias) {
    V acc[MM][JJ];
#pragma GCC unroll 8
    for (int i = 0; i < MM; ++i)
#pragma GCC unroll 8
      for (int j = 0; j < JJ; ++j) acc[i][j] = T::zero();
    for (long p = 0; p < k; p += W) {
      const int n = int(min_l(W, k - p));
      V bv[JJ];
#pragma GCC unroll 8
      for (int j = 0; j < JJ; ++j) bv[j] = n == W ? T::load(b + j * ldb + p) : T::load_n(b + j * ldb + p, n);
#pragma GCC unroll 8
      for (int i = 0; i < MM; ++i) {
        const V av = n == W ? T::load(ar + i * lds + p) : T::load_n(ar + i * lds + p, n);
#pragma GCC unroll 8
        for (int j = 0; j < JJ; ++j) acc[i][j] = T::fma(av, bv[j], acc[i][j]);
      }
    }
#pragma GCC unroll 8
    for (int j = 0; j < JJ; ++j)
#pragma GCC unroll 8
      for (int i = 0; i < MM; ++i) {
        const float start = init == Init::accumulate ? c[i + j * ldc] : init == Init::bias ? bias[i] : 0.0f;
        c[i + j * ldc] = start + T::hsum(acc[i][j]);
      }
  }

  template <int MM>
  static void small_m_rows(const Gemm &g, const float *ar, long lds) {
    constexpr int JJ = MM >= 8 ? 1 : 8 / MM;
    long j = 0;
    for (; j + JJ <= g.n; j += JJ)
      dot_tile<MM, JJ>(g.k, ar, lds, g.b + j * g.ldb, g.ldb, g.c + j * g.ldc, g.ldc, g.init, g.bias);
    for (; j < g.n; ++j) dot_tile<MM, 1>(g.k, ar, lds, g.b + j * g.ldb, g.ldb, g.c + j * g.ldc, g.ldc, g.init, g.bias);
  }

  template <int MM = SMALL_M>
  static void small_m_dispatch(const Gemm &g, const float *ar, long lds) {
    if constexpr (MM == 1) {
      small_m_rows<1>(g, ar, lds);
    } else {
      if (g.m == MM)
        small_m_rows<MM>(g, ar, lds);
      else
        small_m_dispatch<MM - 1>(g, ar, lds);
    }
  }

  static void small_m(const Gemm &g) {
    const long m = g.m, k = g.k;
    if (!g.tb) {
      if (g.ta) {  // op(A)'s rows are A's columns: contiguous already
        small_m_dispatch(g, g.a, g.lda);
        return;
      }
      float *ar = scratch().get(0, size_t(m * k));
      for (long p = 0; p < k; ++p)
        for (long i = 0; i < m; ++i) ar[i * k + p] = g.a[i + g.lda * p];
      small_m_dispatch(g, ar, k);
      return;
    }
    // op(B) transposed: C^T (n x m) = op(B)^T op(A)^T with the main kernel, into a buffer, then into C.
    float *ct = scratch().get(1, size_t(g.n * m));
    Gemm t;
    t.ta = false;
    t.tb = !g.ta;
    t.m = g.n;
    t.n = m;
    t.k = k;
    t.a = g.b;
    t.lda = g.ldb;
    t.b = g.a;
    t.ldb = g.lda;
    t.c = ct;
    t.ldc = g.n;
    t.init = Init::zero;
    if (t.m <= SMALL_M) {
      naive(t);
    } else {
      large(t, Epi{});
    }
    for (long j = 0; j < g.n; ++j)
      for (long i = 0; i < m; ++i) {
        float &out = g.c[i + j * g.ldc];
        const float start = g.init == Init::accumulate ? out : g.init == Init::bias ? g.bias[i] : 0.0f;
        out = start + ct[j + g.n * i];
      }
  }

  // Plain loops, for products too small for either path.
  static void naive(const Gemm &g) {
    for (long j = 0; j < g.n; ++j)
      for (long i = 0; i < g.m; ++i) {
        float s = g.init == Init::accumulate ? g.c[i + j * g.ldc] : g.init == Init::bias ? g.bias[i] : 0.0f;
        for (long p = 0; p < g.k; ++p) {
          const float x = g.ta ? g.a[p + g.lda * i] : g.a[i + g.lda * p];
          const float y = g.tb ? g.b[j + g.ldb * p] : g.b[p + g.ldb * j];
          s = __builtin_fmaf(x, y, s);
        }
        g.c[i + j * g.ldc] = s;
      }
  }

  // ---- the main path --------------------------------------------------------------------------------------

  // ap = rows of op(A) (all m) x columns k0..k0+kc, in panels of MR rows: element (i, p) of panel r at
  // ap[r * MR * kc + p * MR + i - r * MR], the last panel zero-padded, so the micro-tiles read A as one
  // contiguous stream (read in place, its columns lie a leading dimension apart and alias in L1).
  static void pack_a(bool ta, const float *a, long lda, long m, long k0, long kc, float *ap) {
    for (long r0 = 0; r0 < m; r0 += MR) {
      float *panel = ap + r0 * kc;
      const long rows = min_l(MR, m - r0);
      if (!ta) {
        for (long p = 0; p < kc; ++p) {
          const float *src = a + r0 + (k0 + p) * lda;
          float *dst = panel + p * MR;
          if (rows == MR) {
            T::store(dst, T::load(src));
            T::store(dst + W, T::load(src + W));
          } else {
            T::store(dst, T::load_n(src, int(min_l(rows, W))));
            T::store(dst + W, T::load_n(src + W, int(rows > W ? rows - W : 0)));
          }
        }
      } else if (rows == MR && kc % 8 == 0) {
        for (long p = 0; p < kc; p += 8)
          for (long i = 0; i < MR; i += 8) T::transpose8(a + (k0 + p) + lda * (r0 + i), lda, panel + p * MR + i, MR);
      } else {
        for (long p = 0; p < kc; ++p)
          for (long i = 0; i < MR; ++i) panel[p * MR + i] = i < rows ? a[k0 + p + lda * (r0 + i)] : 0.0f;
      }
    }
  }

  static void large(const Gemm &g, const Epi &e) {
    const long m = g.m, n = g.n, k = g.k;
    Scratch &s = scratch();
    const long mp = (m + MR - 1) / MR * MR;
    const long kc_max = k <= KMAX ? k : KC;
    // Packing A pays off over many column panels; for a few columns (acting on a handful of states) an
    // untransposed A is read in place.
    const bool in_place = !g.ta && n <= 2 * NR;
    float *ap = in_place ? nullptr : s.get(0, size_t(mp * kc_max));
    float *bp = s.get(2, size_t(kc_max * NR + W));  // + W: pack_bt's last masked row
    const int last_rows = int(m % MR);
    for (long k0 = 0; k0 < k; k0 += kc_max) {
      const long kc = min_l(kc_max, k - k0);
      const Init init = k0 == 0 ? g.init : Init::accumulate;
      if (!in_place) pack_a(g.ta, g.a, g.lda, m, k0, kc, ap);
      const float *a0 = in_place ? g.a + k0 * g.lda : ap;
      const long lda = in_place ? g.lda : MR;
      for (long j0 = 0; j0 < n; j0 += NR) {
        const int nr = int(min_l(NR, n - j0));
        const float *bsrc = bp;
        long ldb = 0;
        if (g.tb) {
          pack_bt(g.b, g.ldb, k0, kc, j0, nr, bp);
        } else {
          bsrc = g.b + j0 * g.ldb + k0;
          ldb = g.ldb;
        }
        const TileFn full = pick(nr, false), edge = pick(nr, true);
        float *cp = g.c + j0 * g.ldc;
        const float *bias = g.bias;
        long i0 = 0;
        if (in_place && nr <= 2)
          for (; i0 + TALL <= m; i0 += TALL)
            (nr == 1 ? &tall_tile<1> : &tall_tile<2>)(kc, a0 + i0, lda, bsrc, ldb, cp + i0, g.ldc, init, bias ? bias + i0 : nullptr);
        for (; i0 + MR <= m; i0 += MR)
          full(kc, a0 + (in_place ? i0 : i0 * kc), lda, bsrc, ldb, cp + i0, g.ldc, MR, init, bias ? bias + i0 : nullptr);
        if (last_rows)
          edge(kc, a0 + (in_place ? i0 : i0 * kc), lda, bsrc, ldb, cp + i0, g.ldc, last_rows, init, bias ? bias + i0 : nullptr);
        if (kc == k) Epilogues<T>::apply(g, e, j0, nr);
      }
    }
    if (k > kc_max)
      for (long j0 = 0; j0 < n; j0 += NR) Epilogues<T>::apply(g, e, j0, int(min_l(NR, n - j0)));
  }

  static void gemm(const Gemm &g, const Epi &e) {
    if (g.m <= 0 || g.n <= 0) return;
    if (g.k <= 0) {
      for (long j = 0; j < g.n; ++j)
        for (long i = 0; i < g.m; ++i) {
          float &out = g.c[i + j * g.ldc];
          if (g.init != Init::accumulate) out = g.init == Init::bias ? g.bias[i] : 0.0f;
        }
      for (long j0 = 0; j0 < g.n; j0 += NR) Epilogues<T>::apply(g, e, j0, int(min_l(NR, g.n - j0)));
      return;
    }
    if (e.kind == Epilogue::none && g.m <= SMALL_M) {
      if (g.n <= SMALL_M)
        naive(g);
      else
        small_m(g);
      return;
    }
    large(g, e);
  }
};

// Independent multiply-adds on 12 (16 registers) or 24 (32 registers) accumulators, timed on this thread's CPU
// clock; `Op` is one step of T: an FMA (2 W flops) or a bf16 pair product (4 W flops).
template <class T, int Acc, class Op>
double peak_gflops(double seconds, double flops_per_op, Op op) {
  using V = typename T::V;
  auto cpu_now = [] {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
  };
  V acc[Acc];
  for (int j = 0; j < Acc; ++j) acc[j] = T::set1(1.0f + 1e-3f * float(j));
  double best = 0.0, spent = 0.0;
  const long n = 1 << 20;
  float sink = 0.0f;
  while (spent < seconds) {
    const double t0 = cpu_now();
    for (long i = 0; i < n; ++i) {
#pragma GCC unroll 32
      for (int j = 0; j < Acc; ++j) acc[j] = op(acc[j]);
    }
    const double dt = cpu_now() - t0;
    spent += dt;
    if (dt > 0) best = best > double(n) * Acc * flops_per_op / dt * 1e-9 ? best : double(n) * Acc * flops_per_op / dt * 1e-9;
    for (int j = 0; j < Acc; ++j) {  // every accumulator is used, so none of the chains is dropped
      float out[T::W];
      T::store(out, acc[j]);
      sink += out[0];
    }
  }
  return sink == 12345.0f ? 0.0 : best;  // (uses the result, so the loop stays)
}

}  // namespace

#endif
