// Neighbourhood filters over the samples of one pixel.

#include "unfurl/texture/filters.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::texture {

const char* filterName(Filter filter) noexcept {
  switch (filter) {
    case Filter::Max: return "max";
    case Filter::Min: return "min";
    case Filter::Mean: return "mean";
    case Filter::Median: return "median";
    case Filter::TrimmedMean: return "trimmed-mean";
    case Filter::Integral: return "integral";
  }
  return "unknown";
}

Filter parseFilter(std::string_view name) {
  if (name == "max") return Filter::Max;
  if (name == "min") return Filter::Min;
  if (name == "mean") return Filter::Mean;
  if (name == "median") return Filter::Median;
  if (name == "trimmed-mean" || name == "median-average" || name == "median_average") return Filter::TrimmedMean;
  if (name == "integral") return Filter::Integral;
  throw InvalidInputError("unknown filter '" + std::string(name) +
                          "' (use max, min, mean, median, trimmed-mean or integral)");
}

namespace {

// Sums in double, in index order: the same samples give the same bits.
double sum(const float* v, std::size_t begin, std::size_t end) {
  double s = 0.0;
  for (std::size_t i = begin; i < end; ++i) s += v[i];
  return s;
}

double integral(const float* v, std::size_t n, const IntegralOptions& o) {
  double total = 0.0, weights = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = n > 1 ? -1.0 + 2.0 * double(i) / double(n - 1) : 0.0;
    double w = 1.0;
    switch (o.weight) {
      case IntegralWeight::None: break;
      case IntegralWeight::Linear: w = 0.5 * (1.0 + (o.direction < 0 ? -t : t)); break;
      case IntegralWeight::ExpDifference: w = std::exp(o.exponent * (double(v[i]) - o.base) / o.scale); break;
    }
    total += w * v[i];
    weights += w;
  }
  return o.normalize ? (weights > 0.0 ? total / weights : 0.0) : total;
}

}  // namespace

float applyFilter(Filter filter, const float* samples, std::size_t count, float* scratch,
                  const IntegralOptions& options) {
  if (count < 1) throw InvalidInputError("a filter needs at least one sample");
  if (filter == Filter::Integral && options.weight == IntegralWeight::ExpDifference && !(options.scale > 0.0)) {
    throw InvalidInputError("the exponential-difference weighting needs a positive scale");
  }
  switch (filter) {
    case Filter::Max: return *std::max_element(samples, samples + count);
    case Filter::Min: return *std::min_element(samples, samples + count);
    case Filter::Mean: return float(sum(samples, 0, count) / double(count));
    case Filter::Median: {
      std::copy(samples, samples + count, scratch);
      std::sort(scratch, scratch + count);
      const std::size_t h = count / 2;
      return count % 2 == 1 ? scratch[h] : float(0.5 * (double(scratch[h - 1]) + double(scratch[h])));
    }
    case Filter::TrimmedMean: {
      std::copy(samples, samples + count, scratch);
      std::sort(scratch, scratch + count);
      // Drop floor(15 %) at each end; always keep at least one value.
      std::size_t drop = std::size_t(std::floor(0.15 * double(count)));
      if (2 * drop >= count) drop = (count - 1) / 2;
      return float(sum(scratch, drop, count - drop) / double(count - 2 * drop));
    }
    case Filter::Integral: return float(integral(samples, count, options));
  }
  return samples[0];
}

}  // namespace unfurl::texture
