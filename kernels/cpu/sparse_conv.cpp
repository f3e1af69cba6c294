// SparseConv on the native CPU backend: per block of output rows and per kernel offset, the
// present neighbours' input rows are gathered into a dense matrix, multiplied by W_k with Eigen
// and added to their output rows (gather -> GEMM -> scatter-add, as MinkowskiEngine and spconv).
#include <Eigen/Core>

#include "kernels/cpu/sgemm.h"

#include "kernels/sparse_conv.h"
#include "runtime/thread_pool.h"

namespace pomona {

void SparseConv::RecordNative(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts, uint32_t out_slot,
                              uint64_t max_out, Buffer& out) const {
  const float* X = HostPtr<const float>(x);
  const uint32_t* Nb = HostPtr<const uint32_t>(nbr);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  const float* W = HostPtr<const float>(*w_);
  const float* B = HostPtr<const float>(*b_);
  float* O = HostPtr<float>(out);
  const uint32_t cin = cin_, cout = cout_, kv = kv_;
  const bool relu = relu_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const uint64_t n = std::min<uint64_t>(C[out_slot], max_out);
    const Eigen::Map<const Eigen::RowVectorXf> bias(B, cout);
    pool.ParallelFor(n, 128, [&](uint64_t o0, uint64_t o1) {
      const auto rows = static_cast<Eigen::Index>(o1 - o0);
      Eigen::Map<Mat> Y(O + o0 * cout, rows, cout);
      for (Eigen::Index r = 0; r < rows; ++r) Y.row(r) = bias;
      Mat G(rows, cin), P(rows, cout);
      std::vector<uint32_t> dst(static_cast<size_t>(rows));
      for (uint32_t k = 0; k < kv; ++k) {
        Eigen::Index m = 0;
        for (uint64_t o = o0; o < o1; ++o) {
          const uint32_t j = Nb[o * kv + k];
          if (j == kEmpty) continue;
          G.row(m) = Eigen::Map<const Eigen::RowVectorXf>(X + uint64_t{j} * cin, cin);
          dst[m++] = static_cast<uint32_t>(o - o0);
        }
        if (m == 0) continue;
        Sgemm(false, m, cout, cin, G.data(), cin, W + uint64_t{k} * cin * cout, cout, 0.f, P.data(), cout);
        for (Eigen::Index r = 0; r < m; ++r) Y.row(dst[r]) += P.row(r);
      }
      if (relu) Y = Y.cwiseMax(0.f);
    });
  }, label_.c_str());
}

}  // namespace pomona
