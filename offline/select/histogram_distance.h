#pragma once
// Distances between shape histograms (Osada et al. 2002 compare several; all are offered).
#include <string>
#include <vector>

namespace protofind {

enum class HistogramDistance { kL1Pdf, kL1Cdf, kChiSquared, kBhattacharyya };

// "l1-pdf", "l1-cdf", "chi2", "bhattacharyya"; UsageError naming the flag otherwise.
HistogramDistance ParseHistogramDistance(const std::string& name);
std::string ToString(HistogramDistance d);

// Both histograms have the same length and sum to 1.
double Distance(HistogramDistance kind, const std::vector<double>& a, const std::vector<double>& b);

}  // namespace protofind
