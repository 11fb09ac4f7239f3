// SIMD vector traits for the learner's kernels: a small set of static functions over one register type, so the
// GEMM and layer code in gemm_tiles.hpp is written once and compiled per instruction set. Each traits struct is
// defined only where its instructions are enabled (the translation unit's -m flags), inside an anonymous
// namespace, so no function compiled for one instruction set can be linked into the code of another.
//
//   Avx2     8 fp32 lanes (__m256), 16 registers: 2 x 6 accumulator tiles
//   Avx512  16 fp32 lanes (__m512), 32 registers: 2 x 12 accumulator tiles
//   Emu16   16 lanes as two __m256, AVX2 only: the Avx512 kernels' exact loop structure and tile shape, so the
//           tests exercise that code on a CPU without AVX-512
#ifndef AACHER_LEARNING_KERNELS_SIMD_HPP
#define AACHER_LEARNING_KERNELS_SIMD_HPP

#include <immintrin.h>

#include <cstdint>

namespace {

#if defined(__AVX2__) && defined(__FMA__)  // (also under AVX-512, which implies both)
// dst[i + ldd * p] = src[p + lds * i] for i, p < 8: an 8 x 8 block transposed in registers.
inline void transpose8(const float *src, long lds, float *dst, long ldd) {
  __m256 r[8], t[8];
  for (int i = 0; i < 8; ++i) r[i] = _mm256_loadu_ps(src + lds * i);
  for (int i = 0; i < 8; i += 2) {
    t[i] = _mm256_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm256_unpackhi_ps(r[i], r[i + 1]);
  }
  for (int i = 0; i < 8; i += 4) {
    r[i] = _mm256_shuffle_ps(t[i], t[i + 2], 0x44);
    r[i + 1] = _mm256_shuffle_ps(t[i], t[i + 2], 0xEE);
    r[i + 2] = _mm256_shuffle_ps(t[i + 1], t[i + 3], 0x44);
    r[i + 3] = _mm256_shuffle_ps(t[i + 1], t[i + 3], 0xEE);
  }
  // r[0..3] hold columns 0,1,2,3 of rows 0-3 (low lanes) and columns 4-7 (high lanes); likewise r[4..7] rows 4-7.
  for (int i = 0; i < 4; ++i) {
    _mm256_storeu_ps(dst + ldd * i, _mm256_permute2f128_ps(r[i], r[i + 4], 0x20));
    _mm256_storeu_ps(dst + ldd * (i + 4), _mm256_permute2f128_ps(r[i], r[i + 4], 0x31));
  }
}

// bf16 pairs: a 32-bit lane holds two bf16 numbers, the even-k one in the low half (vdpbf16ps's layout). Rounding
// to bf16 is to nearest even with denormal inputs read as zero, as vcvtne2ps2bf16 does (NaN is not preserved:
// training has failed by then anyway).
struct Avx2 {
  static constexpr int W = 8;   // lanes
  static constexpr int NR = 6;  // micro-tile columns: 2 x 6 accumulators + 2 A + 1 broadcast = 15 of 16 registers
  using V = __m256;
  static V zero() { return _mm256_setzero_ps(); }
  static V set1(float x) { return _mm256_set1_ps(x); }
  static V load(const float *p) { return _mm256_loadu_ps(p); }
  static void store(float *p, V v) { _mm256_storeu_ps(p, v); }
  static __m256i lanes_below(int n) { return _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)); }
  // The first n lanes (0 <= n <= W); the others read as 0 and are never touched in memory.
  static V load_n(const float *p, int n) { return _mm256_maskload_ps(p, lanes_below(n)); }
  static void store_n(float *p, V v, int n) { _mm256_maskstore_ps(p, lanes_below(n), v); }
  static V keep_n(V v, int n) { return _mm256_and_ps(v, _mm256_castsi256_ps(lanes_below(n))); }  // lanes >= n: 0
  static V fma(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static V fnma(V a, V b, V c) { return _mm256_fnmadd_ps(a, b, c); }  // c - a * b
  static V add(V a, V b) { return _mm256_add_ps(a, b); }
  static V sub(V a, V b) { return _mm256_sub_ps(a, b); }
  static V mul(V a, V b) { return _mm256_mul_ps(a, b); }
  static V max(V a, V b) { return _mm256_max_ps(a, b); }
  static V where_positive(V v, V x) { return _mm256_and_ps(v, _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_GT_OQ)); }
  static void transpose8(const float *src, long lds, float *dst, long ldd) { ::transpose8(src, lds, dst, ldd); }

  using VI = __m256i;
  static VI load_i(const uint32_t *p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i *>(p)); }
  static void store_i(uint32_t *p, VI v) { _mm256_storeu_si256(reinterpret_cast<__m256i *>(p), v); }
  static void store_i_n(uint32_t *p, VI v, int n) { _mm256_maskstore_epi32(reinterpret_cast<int *>(p), lanes_below(n), v); }
  static VI set1_i(uint32_t x) { return _mm256_set1_epi32(int(x)); }
  static VI round_bf16(VI u) {  // bf16 in the high half of each lane, low half garbage
    const VI denormal = _mm256_cmpeq_epi32(_mm256_and_si256(u, _mm256_set1_epi32(0x7F800000)), _mm256_setzero_si256());
    u = _mm256_blendv_epi8(u, _mm256_and_si256(u, _mm256_set1_epi32(int(0x80000000u))), denormal);
    const VI odd = _mm256_and_si256(_mm256_srli_epi32(u, 16), _mm256_set1_epi32(1));
    return _mm256_add_epi32(u, _mm256_add_epi32(_mm256_set1_epi32(0x7FFF), odd));
  }
  static VI bf16_pairs(V even, V odd) {
    const VI e = _mm256_srli_epi32(round_bf16(_mm256_castps_si256(even)), 16);
    const VI o = _mm256_and_si256(round_bf16(_mm256_castps_si256(odd)), _mm256_set1_epi32(int(0xFFFF0000u)));
    return _mm256_or_si256(e, o);
  }
  // The same pairs from 2 W consecutive values along k (lo: k = 0..W-1, hi: W..2W-1): lane q of the result
  // pairs k = 2q and 2q + 1.
  static VI bf16_adjacent_pairs(V lo, V hi) {
    const VI l = _mm256_srli_epi32(round_bf16(_mm256_castps_si256(lo)), 16);
    const VI h = _mm256_srli_epi32(round_bf16(_mm256_castps_si256(hi)), 16);
    // packus: per 128-bit half (l0..l3, h0..h3 | l4..l7, h4..h7) as 16-bit values; then the halves in k order.
    return _mm256_permute4x64_epi64(_mm256_packus_epi32(l, h), 0xD8);
  }
  // acc + a.odd * b.odd + a.even * b.even, in that order with one rounding per add: vdpbf16ps's arithmetic
  // (each bf16 x bf16 product is exact in fp32), on FMAs.
  static V dot2(V acc, VI a, VI b) {
    const VI hi = _mm256_set1_epi32(int(0xFFFF0000u));
    acc = _mm256_fmadd_ps(_mm256_castsi256_ps(_mm256_and_si256(a, hi)), _mm256_castsi256_ps(_mm256_and_si256(b, hi)), acc);
    return _mm256_fmadd_ps(_mm256_castsi256_ps(_mm256_slli_epi32(a, 16)), _mm256_castsi256_ps(_mm256_slli_epi32(b, 16)), acc);
  }
  static float hsum(V v) {
    __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
    s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    s = _mm_add_ss(s, _mm_movehdup_ps(s));
    return _mm_cvtss_f32(s);
  }
};

// Two AVX2 registers per vector. Lane i < 8 is in lo, lane i >= 8 in hi.
struct Emu16 {
  static constexpr int W = 16;
  static constexpr int NR = 12;
  struct V {
    __m256 lo, hi;
  };
  static V zero() { return {Avx2::zero(), Avx2::zero()}; }
  static V set1(float x) { return {Avx2::set1(x), Avx2::set1(x)}; }
  static V load(const float *p) { return {Avx2::load(p), Avx2::load(p + 8)}; }
  static void store(float *p, V v) { Avx2::store(p, v.lo), Avx2::store(p + 8, v.hi); }
  static V load_n(const float *p, int n) {
    return {Avx2::load_n(p, n < 8 ? n : 8), n > 8 ? Avx2::load_n(p + 8, n - 8) : Avx2::zero()};
  }
  static void store_n(float *p, V v, int n) {
    Avx2::store_n(p, v.lo, n < 8 ? n : 8);
    if (n > 8) Avx2::store_n(p + 8, v.hi, n - 8);
  }
  static V keep_n(V v, int n) { return {Avx2::keep_n(v.lo, n < 8 ? n : 8), n > 8 ? Avx2::keep_n(v.hi, n - 8) : Avx2::zero()}; }
  static V fma(V a, V b, V c) { return {Avx2::fma(a.lo, b.lo, c.lo), Avx2::fma(a.hi, b.hi, c.hi)}; }
  static V fnma(V a, V b, V c) { return {Avx2::fnma(a.lo, b.lo, c.lo), Avx2::fnma(a.hi, b.hi, c.hi)}; }
  static V add(V a, V b) { return {Avx2::add(a.lo, b.lo), Avx2::add(a.hi, b.hi)}; }
  static V sub(V a, V b) { return {Avx2::sub(a.lo, b.lo), Avx2::sub(a.hi, b.hi)}; }
  static V mul(V a, V b) { return {Avx2::mul(a.lo, b.lo), Avx2::mul(a.hi, b.hi)}; }
  static V max(V a, V b) { return {Avx2::max(a.lo, b.lo), Avx2::max(a.hi, b.hi)}; }
  static V where_positive(V v, V x) { return {Avx2::where_positive(v.lo, x.lo), Avx2::where_positive(v.hi, x.hi)}; }
  static void transpose8(const float *src, long lds, float *dst, long ldd) { ::transpose8(src, lds, dst, ldd); }
  struct VI {
    __m256i lo, hi;
  };
  static VI load_i(const uint32_t *p) { return {Avx2::load_i(p), Avx2::load_i(p + 8)}; }
  static void store_i(uint32_t *p, VI v) { Avx2::store_i(p, v.lo), Avx2::store_i(p + 8, v.hi); }
  static void store_i_n(uint32_t *p, VI v, int n) {
    Avx2::store_i_n(p, v.lo, n < 8 ? n : 8);
    if (n > 8) Avx2::store_i_n(p + 8, v.hi, n - 8);
  }
  static VI set1_i(uint32_t x) { return {Avx2::set1_i(x), Avx2::set1_i(x)}; }
  static VI bf16_pairs(V even, V odd) { return {Avx2::bf16_pairs(even.lo, odd.lo), Avx2::bf16_pairs(even.hi, odd.hi)}; }
  static VI bf16_adjacent_pairs(V lo, V hi) {
    return {Avx2::bf16_adjacent_pairs(lo.lo, lo.hi), Avx2::bf16_adjacent_pairs(hi.lo, hi.hi)};
  }
  static V dot2(V acc, VI a, VI b) { return {Avx2::dot2(acc.lo, a.lo, b.lo), Avx2::dot2(acc.hi, a.hi, b.hi)}; }
  // The same pairwise order as Avx512::hsum: 16 -> 8 lanes, then the 8-lane sum.
  static float hsum(V v) { return Avx2::hsum(Avx2::add(v.lo, v.hi)); }
};
#endif

#if defined(__AVX512F__)
struct Avx512 {
  static constexpr int W = 16;
  static constexpr int NR = 12;  // 2 x 12 accumulators + 2 A + broadcasts, of 32 registers
  using V = __m512;
  static V zero() { return _mm512_setzero_ps(); }
  static V set1(float x) { return _mm512_set1_ps(x); }
  static V load(const float *p) { return _mm512_loadu_ps(p); }
  static void store(float *p, V v) { _mm512_storeu_ps(p, v); }
  static __mmask16 lanes_below(int n) { return __mmask16((1u << n) - 1u); }
  static V load_n(const float *p, int n) { return _mm512_maskz_loadu_ps(lanes_below(n), p); }
  static void store_n(float *p, V v, int n) { _mm512_mask_storeu_ps(p, lanes_below(n), v); }
  static V keep_n(V v, int n) { return _mm512_maskz_mov_ps(lanes_below(n), v); }
  static V fma(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  static V fnma(V a, V b, V c) { return _mm512_fnmadd_ps(a, b, c); }
  static V add(V a, V b) { return _mm512_add_ps(a, b); }
  static V sub(V a, V b) { return _mm512_sub_ps(a, b); }
  static V mul(V a, V b) { return _mm512_mul_ps(a, b); }
  static V max(V a, V b) { return _mm512_max_ps(a, b); }
  static V where_positive(V v, V x) { return _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(x, _mm512_setzero_ps(), _CMP_GT_OQ), v); }
  static void transpose8(const float *src, long lds, float *dst, long ldd) { ::transpose8(src, lds, dst, ldd); }
  using VI = __m512i;
  static VI load_i(const uint32_t *p) { return _mm512_loadu_si512(p); }
  static void store_i(uint32_t *p, VI v) { _mm512_storeu_si512(p, v); }
  static void store_i_n(uint32_t *p, VI v, int n) { _mm512_mask_storeu_epi32(p, lanes_below(n), v); }
  static VI set1_i(uint32_t x) { return _mm512_set1_epi32(int(x)); }
  static VI round_bf16(VI u) {
    const __mmask16 denormal = _mm512_testn_epi32_mask(u, _mm512_set1_epi32(0x7F800000));
    u = _mm512_mask_and_epi32(u, denormal, u, _mm512_set1_epi32(int(0x80000000u)));
    const VI odd = _mm512_and_si512(_mm512_srli_epi32(u, 16), _mm512_set1_epi32(1));
    return _mm512_add_epi32(u, _mm512_add_epi32(_mm512_set1_epi32(0x7FFF), odd));
  }
  static VI bf16_pairs(V even, V odd) {
    const VI e = _mm512_srli_epi32(round_bf16(_mm512_castps_si512(even)), 16);
    const VI o = _mm512_and_si512(round_bf16(_mm512_castps_si512(odd)), _mm512_set1_epi32(int(0xFFFF0000u)));
    return _mm512_or_si512(e, o);
  }
  static VI bf16_adjacent_pairs(V lo, V hi) {  // the high 16 bits of every 32-bit lane of lo, then of hi
    const VI odd_halves = _mm512_set_epi16(63, 61, 59, 57, 55, 53, 51, 49, 47, 45, 43, 41, 39, 37, 35, 33, 31, 29, 27,
                                           25, 23, 21, 19, 17, 15, 13, 11, 9, 7, 5, 3, 1);
    return _mm512_permutex2var_epi16(round_bf16(_mm512_castps_si512(lo)), odd_halves, round_bf16(_mm512_castps_si512(hi)));
  }
  static float hsum(V v) {
    const __m256 lo = _mm512_castps512_ps256(v);
    const __m256 hi = _mm512_castps512_ps256(_mm512_shuffle_f32x4(v, v, _MM_SHUFFLE(3, 2, 3, 2)));
    __m256 s8 = _mm256_add_ps(lo, hi);
    __m128 s = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps(s8, 1));
    s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    s = _mm_add_ss(s, _mm_movehdup_ps(s));
    return _mm_cvtss_f32(s);
  }
};
#endif

#if defined(__AVX512F__) && defined(__AVX512BF16__)
// vdpbf16ps: two bf16 products per lane accumulated into fp32, twice the FMA's work per instruction.
struct Avx512Bf16 : Avx512 {
  static V dot2(V acc, VI a, VI b) { return _mm512_dpbf16_ps(acc, (__m512bh)a, (__m512bh)b); }
};
#endif

}  // namespace

#endif
