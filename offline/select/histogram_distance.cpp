#include "offline/select/histogram_distance.h"

#include <cmath>

#include "common/error.h"

namespace protofind {

HistogramDistance ParseHistogramDistance(const std::string& name) {
  if (name == "l1-pdf") return HistogramDistance::kL1Pdf;
  if (name == "l1-cdf") return HistogramDistance::kL1Cdf;
  if (name == "chi2") return HistogramDistance::kChiSquared;
  if (name == "bhattacharyya") return HistogramDistance::kBhattacharyya;
  throw UsageError("--distance: '" + name + "' is not a histogram distance; expected l1-pdf, l1-cdf, chi2 or bhattacharyya");
}

std::string ToString(HistogramDistance d) {
  switch (d) {
    case HistogramDistance::kL1Pdf: return "l1-pdf";
    case HistogramDistance::kL1Cdf: return "l1-cdf";
    case HistogramDistance::kChiSquared: return "chi2";
    case HistogramDistance::kBhattacharyya: return "bhattacharyya";
  }
  return "?";
}

double Distance(HistogramDistance kind, const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  double d = 0.0;
  switch (kind) {
    case HistogramDistance::kL1Pdf:
      for (std::size_t i = 0; i < n; ++i) d += std::abs(a[i] - b[i]);
      return d;
    case HistogramDistance::kL1Cdf: {
      // Divided by the bin count so that the value does not grow with the resolution.
      double ca = 0.0, cb = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        ca += a[i];
        cb += b[i];
        d += std::abs(ca - cb);
      }
      return d / double(n);
    }
    case HistogramDistance::kChiSquared:
      for (std::size_t i = 0; i < n; ++i) {
        const double s = a[i] + b[i];
        if (s > 0.0) d += (a[i] - b[i]) * (a[i] - b[i]) / s;
      }
      return 0.5 * d;
    case HistogramDistance::kBhattacharyya: {
      double bc = 0.0;
      for (std::size_t i = 0; i < n; ++i) bc += std::sqrt(a[i] * b[i]);
      return std::sqrt(std::max(0.0, 1.0 - bc));  // Hellinger form: a metric, 0 for equal histograms
    }
  }
  return d;
}

}  // namespace protofind
