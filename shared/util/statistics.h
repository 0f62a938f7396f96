#pragma once
// Summaries of measured samples for the benches and studies.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace tessera {

// The middle sample, or the mean of the two middle ones; 0 for none.
inline double median(std::vector<double> values)
{
    std::sort(values.begin(), values.end());
    const size_t n = values.size();
    return n == 0 ? 0.0 : n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// The sample at share p (0 to 1) of the sorted samples, to the nearest rank; 0 for none.
inline double percentile(std::vector<double> values, double p)
{
    if (values.empty()) return 0.0;
    std::sort(values.begin(), values.end());
    return values[std::min(values.size() - 1, size_t(p * double(values.size() - 1) + 0.5))];
}

}  // namespace tessera
