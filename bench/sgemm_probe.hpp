#pragma once
// The ceiling every score case is measured against: Eigen's float GEMM, one independent
// product per core on the cpu scorer's own thread pool, compiled with the library's flags.

#include <memory>

namespace lidarq::bench {

class SgemmProbe {
 public:
  /// `size` x `size` x `size` products, one per hardware thread.
  explicit SgemmProbe(int size = 512);
  ~SgemmProbe();
  /// One product on every thread.
  void run();
  /// Flops of one run() (2 size^3 per thread).
  double flops() const;
  int threads() const;
  int size() const { return size_; }
  /// Flops per second, best of repeated runs over about `seconds`.
  double measure(double seconds);

 private:
  struct State;
  int size_;
  std::unique_ptr<State> state_;
};

}  // namespace lidarq::bench
