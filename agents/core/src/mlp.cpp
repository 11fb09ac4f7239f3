#include "aacher/learning/mlp.hpp"

#include "gemm.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace aacher::learning {

namespace {
using Mat = Eigen::Map<Eigen::MatrixXf>;
using CMat = Eigen::Map<const Eigen::MatrixXf>;
using Vec = Eigen::Map<Eigen::VectorXf>;
using CVec = Eigen::Map<const Eigen::VectorXf>;
using RowVec = Eigen::Map<Eigen::RowVectorXf>;
constexpr float kLayerNormEps = 1e-5f;
}  // namespace

EnsembleMlp::EnsembleMlp(uint32_t members, MlpShape shape) : members_(members), shape_(std::move(shape)) {
  if (members_ == 0 || shape_.in == 0 || shape_.out == 0)
    throw std::invalid_argument("EnsembleMlp: members, input and output sizes must be positive");
  // Trace block per capacity column: act and (LayerNorm) xhat + rstd per hidden layer, the output, 2 scratch.
  size_t p = 0, t = 0;
  uint32_t in = shape_.in;
  max_width_ = std::max(shape_.in, shape_.out);
  for (size_t l = 0; l <= shape_.hidden.size(); ++l) {
    const bool hidden = l < shape_.hidden.size();
    const uint32_t out = hidden ? shape_.hidden[l] : shape_.out;
    if (out == 0) throw std::invalid_argument("EnsembleMlp: hidden widths must be positive");
    Layer L{in, out, 0, 0, 0, 0, 0, 0, 0};
    L.w = p;
    p += size_t(out) * in;
    L.b = p;
    p += out;
    L.act = t;
    t += out;
    if (hidden && shape_.layernorm) {
      L.gain = p;
      p += out;
      L.bias = p;
      p += out;
      L.xhat = t;
      t += out;
      L.rstd = t;
      t += 1;
    }
    layers_.push_back(L);
    max_width_ = std::max(max_width_, out);
    in = out;
  }
  member_size_ = p;
  scratch_ = t;  // two max_width x capacity matrices for backward
  t += 2 * size_t(max_width_);
  rows_ = t;  // two 1 x capacity rows for per-column statistics
  t += 2;
  per_col_ = t;
}

size_t EnsembleMlp::trace_member_floats(uint32_t capacity) const { return per_col_ * capacity; }

EnsembleMlp::Trace EnsembleMlp::make_trace(uint32_t capacity) const {
  Trace t;
  // Every sub-block starts at (offset x capacity) floats: a capacity that is a multiple of 16 puts each one on
  // a 64-byte boundary whatever the requested size, so Eigen's vectorised reductions take the same path and a
  // forward gives the same bits in a trace of any capacity (act() on 2 rows after a resume, or after 10).
  t.capacity = (capacity + 15u) / 16u * 16u;
  t.data.assign(trace_member_floats(t.capacity) * members_, 0.0f);
  return t;
}

void EnsembleMlp::init(float *params, Rng &rng) const {
  for (uint32_t m = 0; m < members_; ++m) {
    float *p = params + m * member_size_;
    for (size_t l = 0; l < layers_.size(); ++l) {
      const Layer &L = layers_[l];
      const float limit = std::sqrt(6.0f / float(L.in + L.out));
      for (size_t k = 0; k < size_t(L.in) * L.out; ++k) p[L.w + k] = rng.uniform(-limit, limit);
      std::fill(p + L.b, p + L.b + L.out, 0.0f);
      if (L.rstd) {
        std::fill(p + L.gain, p + L.gain + L.out, 1.0f);
        std::fill(p + L.bias, p + L.bias + L.out, 0.0f);
      }
    }
  }
}

float *EnsembleMlp::output(uint32_t m, Trace &trace) const { return trace_base(m, trace) + layers_.back().act * trace.capacity; }

const float *EnsembleMlp::output(uint32_t m, const Trace &trace) const {
  return trace.data.data() + m * trace_member_floats(trace.capacity) + layers_.back().act * trace.capacity;
}

void EnsembleMlp::forward(uint32_t m, const float *params, const float *x, uint32_t batch, Trace &trace) const {
  if (batch > trace.capacity) throw std::invalid_argument("EnsembleMlp::forward: batch exceeds the trace capacity");
  const float *p = params + m * member_size_;
  float *base = trace_base(m, trace);
  const size_t C = trace.capacity;
  const float *in = x;
  for (size_t l = 0; l < layers_.size(); ++l) {
    const Layer &L = layers_[l];
    const bool hidden = l + 1 < layers_.size();
    CMat W(p + L.w, L.out, L.in);
    CMat X(in, L.in, batch);
    Mat A(base + L.act * C, L.out, batch);
    // Start from the bias and accumulate the product: Eigen's `=` would first zero A anyway.
    A.colwise() = CVec(p + L.b, L.out);
    detail::gemm(false, false, L.out, batch, L.in, W.data(), L.out, X.data(), L.in, A.data(), L.out);
    if (hidden && L.rstd) {
      Mat xhat(base + L.xhat * C, L.out, batch);
      RowVec rstd(base + L.rstd * C, batch);
      RowVec mean(base + rows_ * C, batch);
      mean = A.colwise().sum() / float(L.out);
      xhat = A.rowwise() - mean;
      rstd = ((xhat.array().square().colwise().sum() / float(L.out)) + kLayerNormEps).rsqrt().matrix();
      xhat.array().rowwise() *= rstd.array();
      A.array() = ((xhat.array().colwise() * CVec(p + L.gain, L.out).array()).colwise() +
                   CVec(p + L.bias, L.out).array())
                      .max(0.0f);
    } else if (hidden) {
      A.array() = A.array().max(0.0f);
    }
    in = A.data();
  }
}

void EnsembleMlp::backward(uint32_t m, const float *params, const float *x, Trace &trace, uint32_t col0,
                           uint32_t ncols, const float *dout, float *grad, float *dx) const {
  if (col0 + ncols > trace.capacity) throw std::invalid_argument("EnsembleMlp::backward: columns out of range");
  const float *p = params + m * member_size_;
  float *g = grad;
  float *base = trace_base(m, trace);
  const size_t C = trace.capacity;
  float *s[2] = {base + scratch_ * C, base + (scratch_ + max_width_) * C};
  RowVec m1(base + rows_ * C, ncols), m2(base + (rows_ + 1) * C, ncols);
  int next = 0;
  const float *dz = dout;  // gradient wrt the current layer's pre-activation (out x ncols)
  for (size_t l = layers_.size(); l-- > 0;) {
    const Layer &L = layers_[l];
    const bool hidden = l + 1 < layers_.size();
    if (hidden) {
      // dz currently holds the gradient wrt this layer's ReLU output, in scratch; turn it into wrt Linear output.
      Mat D(const_cast<float *>(dz), L.out, ncols);
      CMat A(base + L.act * C + size_t(col0) * L.out, L.out, ncols);
      D.array() = (A.array() > 0.0f).select(D.array(), 0.0f);
      if (L.rstd) {
        CMat xhat(base + L.xhat * C + size_t(col0) * L.out, L.out, ncols);
        Eigen::Map<const Eigen::RowVectorXf> rstd(base + L.rstd * C + col0, ncols);
        if (g) {
          Vec(g + L.gain, L.out) = (D.array() * xhat.array()).rowwise().sum().matrix();
          Vec(g + L.bias, L.out) = D.rowwise().sum();
        }
        D.array().colwise() *= CVec(p + L.gain, L.out).array();
        m1 = D.colwise().sum() / float(L.out);
        m2 = (D.array() * xhat.array()).colwise().sum().matrix() / float(L.out);
        D.array() = ((D.array().rowwise() - m1.array()) - xhat.array().rowwise() * m2.array()).rowwise() *
                    rstd.array();
      }
    }
    const float *in = l == 0 ? x + size_t(col0) * L.in : base + layers_[l - 1].act * C + size_t(col0) * L.in;
    CMat DZ(dz, L.out, ncols);
    if (g) {
      CMat X(in, L.in, ncols);
      Mat dW(g + L.w, L.out, L.in);
      dW.setZero();
      detail::gemm(false, true, L.out, L.in, ncols, DZ.data(), L.out, X.data(), L.in, dW.data(), L.out);
      Vec(g + L.b, L.out) = DZ.rowwise().sum();
    }
    CMat W(p + L.w, L.out, L.in);
    if (l > 0) {
      Mat DX(s[next], L.in, ncols);
      DX.setZero();
      detail::gemm(true, false, L.in, ncols, L.out, W.data(), L.out, DZ.data(), L.out, DX.data(), L.in);
      dz = s[next];
      next ^= 1;
    } else if (dx) {
      Mat DX(dx, L.in, ncols);
      DX.setZero();
      detail::gemm(true, false, L.in, ncols, L.out, W.data(), L.out, DZ.data(), L.out, DX.data(), L.in);
    }
  }
}

}  // namespace aacher::learning
