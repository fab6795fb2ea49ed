#pragma once
// Neighbourhood filters: how the samples taken along a surface normal become one pixel value.
// Pure functions over a small array (the N samples of one pixel, ordered from −normal to +normal).

#include <cstddef>
#include <string_view>

namespace unfurl::texture {

enum class Filter {
  Max,          ///< brightest sample (default: ink is denser than papyrus)
  Min,          ///< darkest sample
  Mean,         ///< arithmetic mean
  Median,       ///< middle value (mean of the two middle values for an even count)
  TrimmedMean,  ///< mean of the middle 70 % (15 % dropped at each end): VC's "median-average"
  Integral,     ///< weighted sum (see IntegralOptions)
};
/// "max", "min", "mean", "median", "trimmed-mean", "integral".
const char* filterName(Filter filter) noexcept;
/// Also accepts VC's names: "median-average" / "median_average" for TrimmedMean.
/// \throw InvalidInputError naming the accepted values.
Filter parseFilter(std::string_view name);

/// Weighting of Filter::Integral. Sample i of n sits at offset t_i ∈ [−1, 1] along the normal
/// (−1 = the first sample, +1 = the last; 0 for n = 1).
enum class IntegralWeight {
  None,           ///< w = 1: the plain sum
  Linear,         ///< w = (1 + direction·t) / 2: rises towards the chosen side, 0 at the other end
  ExpDifference,  ///< w = exp(k · (v − base) / scale): emphasizes values above `base` (ink)
};

struct IntegralOptions {
  IntegralWeight weight = IntegralWeight::None;
  int direction = 1;       ///< Linear: +1 weights the +normal end, −1 the −normal end
  double base = 0.0;       ///< ExpDifference: the value that gets weight 1 (e.g. papyrus level)
  double scale = 1.0;      ///< ExpDifference: value difference that multiplies the weight by e^k
  double exponent = 1.0;   ///< ExpDifference: k
  bool normalize = false;  ///< divide by Σw (a weighted mean instead of a sum)
};

/// The filtered value of `count` ≥ 1 samples. `scratch` must hold `count` floats (Median and
/// TrimmedMean sort a copy there; the samples are not modified). Deterministic: the same samples
/// give the same bits.
/// \throw InvalidInputError for count < 1.
float applyFilter(Filter filter, const float* samples, std::size_t count, float* scratch,
                  const IntegralOptions& integral = {});

}  // namespace unfurl::texture
