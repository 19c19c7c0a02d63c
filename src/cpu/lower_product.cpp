#include "cpu/lower_product.hpp"

#include <algorithm>
#include <cassert>

namespace lidarq::cpu {

namespace {

// Eigen's triangular GEMM kernel, as `triangularView<StrictlyLower>() * z` on column-major
// float matrices calls it (Eigen/src/Core/products/TriangularMatrixMatrix.h), and its
// blocking: these two are what the expression template would pick.
using Kernel = Eigen::internal::product_triangular_matrix_matrix<
    float, Eigen::Index, Eigen::StrictlyLower, /*LhsIsTriangular=*/true, Eigen::ColMajor, false,
    Eigen::ColMajor, false, Eigen::ColMajor, /*ResInnerStride=*/1>;
using Space = Eigen::internal::gemm_blocking_space<Eigen::ColMajor, float, float, Eigen::Dynamic,
                                                   Eigen::Dynamic, Eigen::Dynamic, 4>;

}  // namespace

struct LowerProduct::Blocking {
  Blocking(Eigen::Index p, Eigen::Index columns)
      : space(p, columns, p, 1, false), rows(p), columns(columns) {
    space.allocateAll();
  }
  Space space;
  Eigen::Index rows;
  Eigen::Index columns;  // the most the packed right-hand side holds
};

LowerProduct::LowerProduct(int max_columns) : max_columns_(max_columns) {}
LowerProduct::~LowerProduct() = default;
LowerProduct::LowerProduct(LowerProduct&&) noexcept = default;
LowerProduct& LowerProduct::operator=(LowerProduct&&) noexcept = default;

void LowerProduct::run(const Eigen::MatrixXf& w, const float* z, float* y, int columns) {
  assert(w.rows() == w.cols());
  const Eigen::Index p = w.rows();
  // More columns than planned for would overrun the packed buffer: a larger blocking then.
  if (!blocking_ || blocking_->rows != p || blocking_->columns < columns)
    blocking_ = std::make_unique<Blocking>(p, std::max(max_columns_, columns));
  // The kernel adds into y, as the expression's evaluation does after zeroing it.
  std::fill(y, y + p * columns, 0.0f);
  Kernel::run(p, columns, p, w.data(), p, z, p, y, 1, p, 1.0f, blocking_->space);
}

}  // namespace lidarq::cpu
