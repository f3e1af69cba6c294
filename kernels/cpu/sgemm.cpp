#include "kernels/cpu/sgemm.h"

#include <dlfcn.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include <Eigen/Core>

namespace pomona {

namespace {

// OpenBLAS's C interface, loaded at run time so that the core links no BLAS: where Debian's
// libopenblas0 is installed its kernels (picked for the CPU at load: AVX-512 on Zen 4 / Sapphire
// Rapids) run the GEMMs, elsewhere (a bare GPU machine, POMONA_GEMM=eigen) Eigen's do.
// The enum values are cblas.h's (CblasRowMajor 101, CblasNoTrans 111, CblasTrans 112).
using SgemmFn = void (*)(int order, int trans_a, int trans_b, int m, int n, int k, float alpha, const float* a,
                         int lda, const float* b, int ldb, float beta, float* c, int ldc);
using SetThreadsFn = void (*)(int);
using CoreNameFn = char* (*)();

struct OpenBlas {
  SgemmFn sgemm = nullptr;
  std::string name = "Eigen";
};

const OpenBlas& Blas() {
  static const OpenBlas blas = [] {
    OpenBlas b;
    const char* want = std::getenv("POMONA_GEMM");
    if (want && std::strcmp(want, "eigen") == 0) return b;
    void* lib = nullptr;
    for (const char* so : {"libopenblas.so.0", "libopenblasp.so.0", "libopenblas.so"})
      if ((lib = dlopen(so, RTLD_NOW | RTLD_LOCAL | RTLD_NOLOAD))) break;
    if (!lib) {
      // Not yet in the process: loaded with OPENBLAS_NUM_THREADS=1 it starts no threads of its
      // own (set to 1 after the load, its threads would still spin in sched_yield for ~0.1 s
      // on the cores the pool needs). The variable is put back as it was.
      const char* had = std::getenv("OPENBLAS_NUM_THREADS");
      const std::string saved = had ? had : "";
      setenv("OPENBLAS_NUM_THREADS", "1", 1);
      for (const char* so : {"libopenblas.so.0", "libopenblasp.so.0", "libopenblas.so"})
        if ((lib = dlopen(so, RTLD_NOW | RTLD_LOCAL))) break;
      if (had) setenv("OPENBLAS_NUM_THREADS", saved.c_str(), 1);
      else unsetenv("OPENBLAS_NUM_THREADS");
    }
    if (!lib) return b;
    auto sgemm = reinterpret_cast<SgemmFn>(dlsym(lib, "cblas_sgemm"));
    auto threads = reinterpret_cast<SetThreadsFn>(dlsym(lib, "openblas_set_num_threads"));
    auto core = reinterpret_cast<CoreNameFn>(dlsym(lib, "openblas_get_corename"));
    if (!sgemm) return b;
    // The pool runs one GEMM per thread: OpenBLAS's own threads would only compete with it.
    if (threads) threads(1);
    b.sgemm = sgemm;
    b.name = std::string("OpenBLAS (") + (core ? core() : "?") + ")";
    return b;
  }();
  return blas;
}

}  // namespace

void Sgemm(bool trans_b, int64_t m, int64_t n, int64_t k, const float* A, int64_t lda, const float* B, int64_t ldb,
           float beta, float* C, int64_t ldc) {
  if (m <= 0 || n <= 0) return;
  if (const auto& blas = Blas(); blas.sgemm) {
    blas.sgemm(101, 111, trans_b ? 112 : 111, int(m), int(n), int(k), 1.f, A, int(lda), B, int(ldb), beta, C,
               int(ldc));
    return;
  }
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using Stride = Eigen::OuterStride<>;
  Eigen::Map<const Mat, 0, Stride> a(A, m, k, Stride(lda));
  Eigen::Map<Mat, 0, Stride> c(C, m, n, Stride(ldc));
  if (beta == 0.f) c.setZero();
  else if (beta != 1.f) c *= beta;
  if (trans_b) {
    Eigen::Map<const Mat, 0, Stride> b(B, n, k, Stride(ldb));
    c.noalias() += a * b.transpose();
  } else {
    Eigen::Map<const Mat, 0, Stride> b(B, k, n, Stride(ldb));
    c.noalias() += a * b;
  }
}

const char* SgemmBackend() { return Blas().name.c_str(); }

}  // namespace pomona
