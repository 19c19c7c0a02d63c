#include "sgemm_probe.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <vector>

#include "cpu/thread_pool.hpp"

namespace lidarq::bench {

struct SgemmProbe::State {
  cpu::ThreadPool pool;
  std::vector<Eigen::MatrixXf> a, b, c;
};

SgemmProbe::SgemmProbe(int size) : size_(size), state_(std::make_unique<State>()) {
  for (int t = 0; t < state_->pool.size(); ++t) {
    state_->a.push_back(Eigen::MatrixXf::Random(size, size));
    state_->b.push_back(Eigen::MatrixXf::Random(size, size));
    state_->c.push_back(Eigen::MatrixXf::Zero(size, size));
  }
}

SgemmProbe::~SgemmProbe() = default;

void SgemmProbe::run() {
  State& s = *state_;
  s.pool.run(s.pool.size(), [&s](int item, int) {
    const auto i = static_cast<std::size_t>(item);
    s.c[i].noalias() = s.a[i] * s.b[i];
  });
}

double SgemmProbe::flops() const { return 2.0 * size_ * size_ * size_ * threads(); }
int SgemmProbe::threads() const { return state_->pool.size(); }

double SgemmProbe::measure(double seconds) {
  using clock = std::chrono::steady_clock;
  run();  // warm caches and pages
  double best = 0;
  const auto end = clock::now() + std::chrono::duration<double>(seconds);
  do {
    const auto t0 = clock::now();
    run();
    best = std::max(best, flops() / std::chrono::duration<double>(clock::now() - t0).count());
  } while (clock::now() < end);
  return best;
}

}  // namespace lidarq::bench
