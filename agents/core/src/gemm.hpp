// C += op(A) * op(B) on raw column-major buffers, through Eigen's GEMM kernels but with packing buffers
// that are allocated once per thread. Eigen's own `C.noalias() += A * B` mallocs and frees its packing
// blocks on every call; with blocks of a few hundred KiB glibc trims and regrows the heap each time, and the
// page faults cost more than a third of an update on this machine. This uses Eigen's internal (3.4) entry
// general_matrix_matrix_product::run, the same one its products call.
#ifndef AACHER_LEARNING_GEMM_HPP
#define AACHER_LEARNING_GEMM_HPP

namespace aacher::learning::detail {

// C (m x n, leading dimension ldc) += op(A) (m x k) * op(B) (k x n). A is m x k column-major with leading
// dimension lda, or with ta its transpose is (k x m column-major); likewise B (k x n) and tb.
void gemm(bool ta, bool tb, long m, long n, long k, const float *A, long lda, const float *B, long ldb, float *C,
          long ldc);

}  // namespace aacher::learning::detail

#endif
