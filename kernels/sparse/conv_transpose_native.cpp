// ConvTranspose on the native CPU backend: parents across the thread pool, each parent's 8
// children as one [Cin] x [Cin, 8 Cout] product with Eigen (W_k side by side).
#include <Eigen/Core>

#include "kernels/sparse/conv_transpose.h"
#include "runtime/thread_pool.h"

namespace pomona {

void ConvTranspose::RecordNative(Stream& s, const Buffer& x, const Buffer& in_coords, Buffer& counts, uint32_t in_slot,
                                 uint64_t max_in, int32_t out_stride, uint32_t out_slot, Buffer& out,
                                 Buffer& out_coords) const {
  const float* X = HostPtr<const float>(x);
  const Coord* ic = HostPtr<const Coord>(in_coords);
  uint32_t* Cn = HostPtr<uint32_t>(counts);
  const float* W = HostPtr<const float>(*w_);
  const float* B = HostPtr<const float>(*b_);
  float* O = HostPtr<float>(out);
  Coord* oc = HostPtr<Coord>(out_coords);
  const uint32_t cin = cin_, cout = cout_;
  const bool relu = relu_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const uint64_t n = std::min<uint64_t>(Cn[in_slot], max_in);
    Cn[out_slot] = uint32_t(n * 8);
    pool.ParallelFor(n, 64, [&](uint64_t i0, uint64_t i1) {
      const auto rows = static_cast<Eigen::Index>(i1 - i0);
      Eigen::Map<const Mat> Xb(X + i0 * cin, rows, cin);
      for (uint32_t k = 0; k < 8; ++k) {
        Eigen::Map<const Mat> Wk(W + uint64_t{k} * cin * cout, cin, cout);
        Mat Y = Xb * Wk;
        const auto off = KernelOffset(k, 2);
        for (Eigen::Index r = 0; r < rows; ++r) {
          const uint64_t i = i0 + uint64_t(r), row = i * 8 + k;
          float* o = O + row * cout;
          for (uint32_t c = 0; c < cout; ++c) {
            const float v = Y(r, c) + B[c];
            o[c] = relu && v < 0.f ? 0.f : v;
          }
          oc[row] = {ic[i].b, ic[i].x + off[0] * out_stride, ic[i].y + off[1] * out_stride, ic[i].z + off[2] * out_stride};
        }
      }
    });
  }, "conv_transpose");
}

}  // namespace pomona
