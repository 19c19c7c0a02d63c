// The statistics of the report: AUROC (Mann-Whitney, ties counted half), ROC curves, Pearson
// and Spearman correlation, and the plot helper every section uses.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "study.hpp"

namespace lidarq::eval {

double auroc(const std::vector<double>& pos, const std::vector<double>& neg) {
  if (pos.empty() || neg.empty()) return std::numeric_limits<double>::quiet_NaN();
  // Rank-sum form: sort all scores once, average ranks over ties.
  std::vector<std::pair<double, int>> all;
  for (double p : pos) all.emplace_back(p, 1);
  for (double n : neg) all.emplace_back(n, 0);
  std::sort(all.begin(), all.end());
  double rank_sum = 0.0;
  for (std::size_t i = 0; i < all.size();) {
    std::size_t j = i;
    while (j < all.size() && all[j].first == all[i].first) ++j;
    const double avg_rank = (static_cast<double>(i + 1) + static_cast<double>(j)) / 2.0;
    for (std::size_t t = i; t < j; ++t)
      if (all[t].second) rank_sum += avg_rank;
    i = j;
  }
  const double np = static_cast<double>(pos.size()), nn = static_cast<double>(neg.size());
  return (rank_sum - np * (np + 1) / 2) / (np * nn);
}

void roc_curve(const std::vector<double>& pos, const std::vector<double>& neg,
               std::vector<double>& fpr, std::vector<double>& tpr) {
  std::vector<double> thresholds(pos);
  thresholds.insert(thresholds.end(), neg.begin(), neg.end());
  std::sort(thresholds.begin(), thresholds.end(), std::greater<>());
  thresholds.erase(std::unique(thresholds.begin(), thresholds.end()), thresholds.end());
  fpr = {0.0};
  tpr = {0.0};
  for (double t : thresholds) {
    auto above = [t](const std::vector<double>& v) {
      return static_cast<double>(std::count_if(v.begin(), v.end(), [t](double x) { return x >= t; })) /
             static_cast<double>(v.size());
    };
    fpr.push_back(above(neg));
    tpr.push_back(above(pos));
  }
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double pearson(const std::vector<double>& x, const std::vector<double>& y) {
  const double mx = mean(x), my = mean(y);
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  return sxy / std::sqrt(sxx * syy);
}

// Ranks with ties averaged.
std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> order(v.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j < order.size() && v[order[j]] == v[order[i]]) ++j;
    for (std::size_t t = i; t < j; ++t) r[order[t]] = (static_cast<double>(i + j) - 1) / 2.0;
    i = j;
  }
  return r;
}

double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  return pearson(ranks(x), ranks(y));
}

plot::Rgb palette(std::size_t i) {
  static const plot::Rgb colors[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},  {214, 39, 40},
                                     {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {127, 127, 127},
                                     {188, 189, 34},  {23, 190, 207}};
  return colors[i % std::size(colors)];
}

std::string save_plot(Study& study, const std::string& file, const plot::LinePlot& p) {
  std::filesystem::create_directories(study.out / "images");
  const auto path = study.out / "images" / file;
  if (auto ok = plot::write_plot(path.string(), p); !ok) {
    study.log.push_back("plot " + file + " not written: " + ok.error().message);
    return "*(picture `images/" + file + "` not written: " + ok.error().message + ")*\n";
  }
  return "![" + p.title + "](images/" + file + ")\n";
}

}  // namespace lidarq::eval
