// The products with bf16 operands and fp32 accumulation: Kern<T>'s panels with op(A) and op(B) rounded to bf16
// and paired along k, a 32-bit word holding k = 2q (low half) and 2q + 1 (high half), multiplied by T::dot2
// (vdpbf16ps, or its emulation); an odd block's last pair has 0 as its high half. Products with few rows (output
// layers) stay in fp32.
#ifndef AACHER_LEARNING_KERNELS_GEMM_BF16_HPP
#define AACHER_LEARNING_KERNELS_GEMM_BF16_HPP

#include "gemm_tiles.hpp"

namespace {

template <class T>
struct KernBf16 {
  using K = Kern<T>;
  using V = typename T::V;
  static constexpr int W = T::W, MR = K::MR, NR = T::NR;
  static constexpr long KMAX = K::KMAX, KC = K::KC;

  // The same panels, with op(A) and op(B) rounded to bf16 and paired along k: a 32-bit word holds k = 2q (low
  // half) and 2q + 1 (high half); an odd kc's last pair has 0 as its high half. The products of the output
  // layers (few rows) stay in fp32.

  // out[q * L + i] = pairs of rows p = 2q, 2q + 1 of an fp32 panel with L floats per p (L a multiple of W).
  static void to_pairs(const float *panel, long kc, long L, uint32_t *out) {
    for (long q = 0; 2 * q < kc; ++q) {
      const float *even = panel + 2 * q * L, *odd = panel + (2 * q + 1) * L;
      const bool has_odd = 2 * q + 1 < kc;
      for (long i = 0; i < L; i += W)
        T::store_i(out + q * L + i, T::bf16_pairs(T::load(even + i), has_odd ? T::load(odd + i) : T::zero()));
    }
  }

  // op(B)'s panel as pairs, in the layout its memory suggests. Untransposed B (its columns contiguous along k):
  // column-major pairs, column j's at bp + j * ldp, pair q at bp[j * ldp + q]. Transposed B (op(B)'s rows
  // contiguous): row-major pairs, pair q of column j at bp[q * NR + j]. Either is written with whole vectors (the
  // buffer has a vector of slack); columns past nr are never read.
  static void pack_b_cols(const float *b, long ldb, long k0, long kc, long j0, int nr, long ldp, uint32_t *bp) {
    for (int j = 0; j < nr; ++j) {
      const float *col = b + (j0 + j) * ldb + k0;
      for (long p = 0; p < kc; p += 2 * W) {  // past kc the loads read 0, so an odd kc's last pair is (x, 0)
        const V lo = p + W <= kc ? T::load(col + p) : T::load_n(col + p, int(kc - p));
        const V hi = p + 2 * W <= kc ? T::load(col + p + W) : T::load_n(col + p + W, int(kc - p > W ? kc - p - W : 0));
        T::store_i(bp + j * ldp + p / 2, T::bf16_adjacent_pairs(lo, hi));
      }
    }
  }
  static void pack_bt_rows(const float *b, long ldb, long k0, long kc, long j0, int nr, uint32_t *bp) {
    static_assert(W >= NR, "a row of the panel fits one vector");
    for (long q = 0; 2 * q < kc; ++q) {
      const V even = T::load_n(b + (k0 + 2 * q) * ldb + j0, nr);
      const V odd = 2 * q + 1 < kc ? T::load_n(b + (k0 + 2 * q + 1) * ldb + j0, nr) : T::zero();
      T::store_i(bp + q * NR, T::bf16_pairs(even, odd));  // spills into the next row, written after it
    }
  }

  // ldp > 0: B's pairs column-major with that leading dimension, else row-major (NR per pair).
  template <int N, bool Mask>
  static void tile_bf16(long pairs, const uint32_t *ap, const uint32_t *bp, long ldp, float *c, long ldc, int mr,
                        Init init, const float *bias) {
    const int m0 = Mask ? (mr < W ? mr : W) : W;
    const int m1 = Mask ? (mr > W ? mr - W : 0) : W;
    V c0[N], c1[N];
    K::template start_tile<N, Mask>(c, ldc, m0, m1, init, bias, c0, c1);
    if (ldp == 0) {
      for (long q = 0; q < pairs; ++q) {  // the padded A rows are 0: no masked loads
        const typename T::VI a0 = T::load_i(ap + q * MR), a1 = T::load_i(ap + q * MR + W);
#pragma GCC unroll 16
        for (int j = 0; j < N; ++j) {
          const typename T::VI b = T::set1_i(bp[q * NR + j]);
          c0[j] = T::dot2(c0[j], a0, b);
          c1[j] = T::dot2(c1[j], a1, b);
        }
      }
    } else {
      const uint32_t *bj[N];
#pragma GCC unroll 16
      for (int j = 0; j < N; ++j) bj[j] = bp + j * ldp;
      for (long q = 0; q < pairs; ++q) {
        const typename T::VI a0 = T::load_i(ap + q * MR), a1 = T::load_i(ap + q * MR + W);
#pragma GCC unroll 16
        for (int j = 0; j < N; ++j) {
          const typename T::VI b = T::set1_i(bj[j][q]);
          c0[j] = T::dot2(c0[j], a0, b);
          c1[j] = T::dot2(c1[j], a1, b);
        }
      }
    }
    K::template finish_tile<N, Mask>(c, ldc, m0, m1, c0, c1);
  }

  using TileBf16Fn = void (*)(long, const uint32_t *, const uint32_t *, long, float *, long, int, Init, const float *);
  template <int N = NR>
  static TileBf16Fn pick(int nr, bool mask) {
    if constexpr (N == 1) {
      return mask ? &tile_bf16<1, true> : &tile_bf16<1, false>;
    } else {
      if (nr == N) return mask ? &tile_bf16<N, true> : &tile_bf16<N, false>;
      return pick<N - 1>(nr, mask);
    }
  }

  static void large(const Gemm &g, const Epi &e) {
    const long m = g.m, n = g.n, k = g.k;
    Scratch &s = scratch();
    const long mp = (m + MR - 1) / MR * MR;
    const long kc_max = k <= KMAX ? k : KC;  // KC is even, so only the last block can have an odd length
    const long pairs_max = (kc_max + 1) / 2;
    float *ap = s.get(0, size_t(mp * kc_max));
    uint32_t *apairs = reinterpret_cast<uint32_t *>(s.get(1, size_t(mp * pairs_max)));
    const long ldp = g.tb ? 0 : (pairs_max + W - 1) / W * W;  // whole vectors per column
    uint32_t *bpairs = reinterpret_cast<uint32_t *>(s.get(2, size_t(g.tb ? pairs_max * NR + W : NR * ldp)));
    const int last_rows = int(m % MR);
    for (long k0 = 0; k0 < k; k0 += kc_max) {
      const long kc = min_l(kc_max, k - k0), pairs = (kc + 1) / 2;
      const Init init = k0 == 0 ? g.init : Init::accumulate;
      K::pack_a(g.ta, g.a, g.lda, m, k0, kc, ap);
      for (long r0 = 0; r0 < m; r0 += MR) to_pairs(ap + r0 * kc, kc, MR, apairs + r0 * pairs);
      for (long j0 = 0; j0 < n; j0 += NR) {
        const int nr = int(min_l(NR, n - j0));
        if (g.tb)
          pack_bt_rows(g.b, g.ldb, k0, kc, j0, nr, bpairs);
        else
          pack_b_cols(g.b, g.ldb, k0, kc, j0, nr, ldp, bpairs);
        const TileBf16Fn full = pick(nr, false), edge = pick(nr, true);
        float *cp = g.c + j0 * g.ldc;
        long i0 = 0;
        for (; i0 + MR <= m; i0 += MR)
          full(pairs, apairs + i0 * pairs, bpairs, ldp, cp + i0, g.ldc, MR, init, g.bias ? g.bias + i0 : nullptr);
        if (last_rows)
          edge(pairs, apairs + i0 * pairs, bpairs, ldp, cp + i0, g.ldc, last_rows, init, g.bias ? g.bias + i0 : nullptr);
        if (kc == k) Epilogues<T>::apply(g, e, j0, nr);
      }
    }
    if (k > kc_max)
      for (long j0 = 0; j0 < n; j0 += NR) Epilogues<T>::apply(g, e, j0, int(min_l(NR, n - j0)));
  }

  static void gemm(const Gemm &g, const Epi &e) {
    if (g.m <= K::SMALL_M || g.n <= 0 || g.k <= 0)
      K::gemm(g, e);
    else
      large(g, e);
  }
};

}  // namespace

#endif
