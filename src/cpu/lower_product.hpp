#pragma once
// The cpu scorer's one GEMM, y = L z with L the strictly lower triangle of a band's weight
// matrix, in packing buffers kept from call to call. Eigen's own triangular product sizes its
// buffers per call and takes them from the heap once they pass its 128 KiB stack limit (a
// 128-beam sensor's cells, or a CPU with a larger cache): every chunk of every frame would
// allocate. Its blocking is fixed per matrix size, so a cell's sums round the same whatever
// the chunk or batch around it.

#include <Eigen/Core>

#include <memory>

namespace lidarq::cpu {

class LowerProduct {
 public:
  /// Planned for products of up to `max_columns` columns.
  explicit LowerProduct(int max_columns);
  ~LowerProduct();
  LowerProduct(LowerProduct&&) noexcept;
  LowerProduct& operator=(LowerProduct&&) noexcept;

  /// y = strictly_lower(w) * z: z and y are w.rows() x `columns`, column-major. Allocates only
  /// when w's size differs from the last call's, or columns exceed every earlier call's and
  /// max_columns.
  void run(const Eigen::MatrixXf& w, const float* z, float* y, int columns);

 private:
  struct Blocking;
  int max_columns_;
  std::unique_ptr<Blocking> blocking_;
};

}  // namespace lidarq::cpu
