#include "balance/strip_split.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace tessera {

static constexpr size_t kMinChunk = 4096;

uint32_t regionExtent(const PixelRect& region, SplitAxis axis)
{
    return axis == SplitAxis::Columns ? region.width : region.height;
}

uint32_t regionStart(const PixelRect& region, SplitAxis axis)
{
    return axis == SplitAxis::Columns ? region.x : region.y;
}

uint32_t clampStripCount(uint32_t strip_count, uint32_t extent)
{
    return std::clamp(strip_count, 2u, std::max(extent, 2u));
}

StripCounts computeStripCounts(std::span<const ObjectFootprint> footprints, const PixelRect& region, SplitAxis axis,
                               uint32_t strip_count, ThreadPool& pool)
{
    uint32_t q = regionExtent(region, axis), start = regionStart(region, axis);
    assert(q >= 2);
    uint32_t s = clampStripCount(strip_count, q);
    StripCounts counts;
    counts.bounds.resize(s + 1);
    for (uint32_t i = 0; i <= s; ++i) counts.bounds[i] = start + uint32_t(uint64_t(i) * q / s);

    // Strip of each pixel, by table: two 64-bit divisions per object cost more than the rest
    // of its work. O(Q), and Q >= S.
    std::vector<uint32_t> strip_of_pixel(q);
    for (uint32_t i = 0; i < s; ++i)
        std::fill(strip_of_pixel.begin() + (counts.bounds[i] - start), strip_of_pixel.begin() + (counts.bounds[i + 1] - start), i);
    auto strip_of = [&](uint32_t pixel) { return strip_of_pixel[pixel - start]; };
    SplitAxis other = axis == SplitAxis::Columns ? SplitAxis::Rows : SplitAxis::Columns;
    std::vector<std::vector<uint64_t>> starts(pool.size()), ends(pool.size());
    pool.parallelFor(footprints.size(), kMinChunk, [&](size_t begin, size_t end, uint32_t thread) {
        std::vector<uint64_t>& st = starts[thread];
        std::vector<uint64_t>& en = ends[thread];
        if (st.empty()) {
            st.assign(s, 0);
            en.assign(s, 0);
        }
        for (size_t i = begin; i < end; ++i) {
            const ObjectFootprint& f = footprints[i];
            PixelSpan span = coveredSpan(f, axis, region);  // clamped to the region: crossing objects start at 0
            if (span.empty() || coveredSpan(f, other, region).empty()) continue;
            st[strip_of(span.begin)] += f.triangles;
            en[strip_of(span.end - 1)] += f.triangles;
        }
    });
    counts.start.assign(s, 0);
    counts.end.assign(s, 0);
    for (uint32_t t = 0; t < pool.size(); ++t) {
        if (starts[t].empty()) continue;  // this thread got no chunk
        for (uint32_t i = 0; i < s; ++i) {
            counts.start[i] += starts[t][i];
            counts.end[i] += ends[t][i];
        }
    }
    return counts;
}

std::vector<double> stripDiffs(const StripCounts& counts, double bal_ratio, uint64_t extra_first, uint64_t extra_second)
{
    uint32_t s = counts.strips();
    std::vector<double> diffs(s);
    uint64_t left = 0, right = 0;
    for (uint64_t e : counts.end) right += e;
    for (uint32_t i = 0; i < s; ++i) {
        left += counts.start[i];
        right -= counts.end[i];  // now E[i+1] + ... + E[last]
        diffs[i] = right == 0 ? std::numeric_limits<double>::infinity()
                              : std::abs(double(left + extra_first) / double(right + extra_second) - bal_ratio);
    }
    return diffs;
}

uint32_t clampSplit(uint32_t line, uint32_t start, uint32_t extent, uint32_t ncl, uint32_t ncr)
{
    assert(extent >= ncl + ncr);
    return std::clamp(line, start + ncl, start + extent - ncr);
}

uint32_t evenSplit(uint32_t start, uint32_t extent, uint32_t ncl, uint32_t ncr)
{
    uint32_t offset = uint32_t(uint64_t(extent) * ncl / (uint64_t(ncl) + ncr));
    return clampSplit(start + offset, start, extent, ncl, ncr);
}

StripChoice chooseStrip(const StripCounts& counts, uint32_t ncl, uint32_t ncr, uint64_t extra_first, uint64_t extra_second)
{
    uint32_t start = counts.bounds.front(), extent = counts.bounds.back() - start;
    StripChoice choice;
    for (uint64_t t : counts.start) choice.total += t;
    if (choice.total == 0) {
        choice.line = evenSplit(start, extent, ncl, ncr);
        return choice;
    }
    std::vector<double> diffs = stripDiffs(counts, double(ncl) / double(ncr), extra_first, extra_second);
    // First minimum; all +inf (everything ends in strip 0) picks strip 0.
    uint32_t best = uint32_t(std::min_element(diffs.begin(), diffs.end()) - diffs.begin());
    choice.line = clampSplit(counts.bounds[best + 1], start, extent, ncl, ncr);
    // The sides of the line, which clamping may have put inside a strip: that strip's objects
    // count on both sides, so first + second >= total whatever the line.
    for (uint32_t i = 0; i < counts.strips(); ++i) {
        if (counts.bounds[i] < choice.line) choice.first += counts.start[i];
        if (counts.bounds[i + 1] > choice.line) choice.second += counts.end[i];
    }
    return choice;
}

uint32_t chooseStripSplit(const StripCounts& counts, uint32_t ncl, uint32_t ncr)
{
    return chooseStrip(counts, ncl, ncr).line;
}

uint32_t stripSplit(std::span<const ObjectFootprint> footprints, const PixelRect& region, SplitAxis axis, uint32_t ncl,
                    uint32_t ncr, uint32_t strip_count, ThreadPool& pool)
{
    assert(ncl >= 1 && ncr >= 1 && regionExtent(region, axis) >= std::max(2u, ncl + ncr));
    return chooseStripSplit(computeStripCounts(footprints, region, axis, strip_count, pool), ncl, ncr);
}

PixelRect firstSide(const PixelRect& region, SplitAxis axis, uint32_t line)
{
    PixelRect r = region;
    if (axis == SplitAxis::Columns)
        r.width = line - region.x;
    else
        r.height = line - region.y;
    return r;
}

PixelRect secondSide(const PixelRect& region, SplitAxis axis, uint32_t line)
{
    PixelRect r = region;
    if (axis == SplitAxis::Columns) {
        r.x = line;
        r.width = region.x + region.width - line;
    } else {
        r.y = line;
        r.height = region.y + region.height - line;
    }
    return r;
}

}  // namespace tessera
