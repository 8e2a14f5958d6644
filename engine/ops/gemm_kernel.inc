// The Eigen GEMM body shared by the ISA variants (gemm_sse.cc, gemm_avx2.cc,
// gemm_avx512.cc). Each variant defines `Eigen` to its own namespace name and
// POTAMOI_GEMM_NAME to its function name before including this file, so the Eigen
// templates instantiated with different -m flags never share a symbol (the linker would
// otherwise keep one ISA's copy for all). Not a header: include once per variant.
#include <Eigen/Core>
#include <cstdint>

namespace potamoi::engine::internal {

void POTAMOI_GEMM_NAME(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const float* a, int64_t lda,
                       const float* b, int64_t ldb, float* c, int64_t ldc, bool accumulate) {
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
  using ConstMap = Eigen::Map<const Mat, Eigen::Unaligned, Eigen::OuterStride<>>;
  using MutMap = Eigen::Map<Mat, Eigen::Unaligned, Eigen::OuterStride<>>;
  MutMap cm(c, m, n, Eigen::OuterStride<>(ldc));
  const ConstMap am(a, trans_a ? k : m, trans_a ? m : k, Eigen::OuterStride<>(lda));
  const ConstMap bm(b, trans_b ? n : k, trans_b ? k : n, Eigen::OuterStride<>(ldb));
  auto run = [&](const auto& lhs, const auto& rhs) {
    if (accumulate) {
      cm.noalias() += lhs * rhs;
    } else {
      cm.noalias() = lhs * rhs;
    }
  };
  if (!trans_a && !trans_b) run(am, bm);
  if (!trans_a && trans_b) run(am, bm.transpose());
  if (trans_a && !trans_b) run(am.transpose(), bm);
  if (trans_a && trans_b) run(am.transpose(), bm.transpose());
}

}  // namespace potamoi::engine::internal
