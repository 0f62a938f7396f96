#include "balance/balancer.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>

#include "balance/strip_split.h"
#include "util/error.h"
#include "util/time.h"

namespace tessera {

static constexpr size_t kMinChunk = 4096;

BalanceMode parseBalanceMode(std::string_view text)
{
    for (BalanceMode mode : kBalanceModes)
        if (text == balanceModeName(mode)) return mode;
    failInput("--balance: expected even, bisect, time, strips or lookahead, got '{}'", text);
}

std::string_view balanceModeName(BalanceMode mode)
{
    switch (mode) {
    case BalanceMode::Even: return "even";
    case BalanceMode::Bisect: return "bisect";
    case BalanceMode::Time: return "time";
    case BalanceMode::Strips: return "strips";
    case BalanceMode::Lookahead: return "lookahead";
    }
    return "?";
}

Balancer::Balancer(const TreeShape& shape, uint32_t screen_width, uint32_t screen_height, const BalanceSettings& settings,
                   ThreadPool& pool)
    : shape_(shape), screen_{0, 0, screen_width, screen_height}, settings_(settings), pool_(pool)
{
    if (shape.rows == 0 || shape.columns == 0 || screen_.empty())
        failInput("balance: a {}x{} tree on a {}x{} screen holds no pixel", shape.rows, shape.columns, screen_width,
                  screen_height);
    if (screen_width < shape.leaves() || screen_height < shape.rows)
        failInput("balance: a {}x{} screen is too small for {} workers", screen_width, screen_height, shape.leaves());
    if (settings.strip_count < 2) failInput("balance: the strip count must be at least 2, got {}", settings.strip_count);
    if (!(settings.time_damping > 0.0 && settings.time_damping <= 1.0))
        failInput("balance: the time damping must be in (0, 1], got {}", settings.time_damping);
    tree_ = GpuTree::build(shape);
    time_fraction_.assign(tree_.nodes().size(), -1.0);
    uint32_t depth = 0;
    for (uint32_t w = 0; w < shape.leaves(); ++w) depth = std::max(depth, tree_.depth(w));
    level_footprints_.resize(depth);
    lookahead_footprints_.resize(depth);
}

bool Balancer::filtersFootprints() const
{
    return settings_.mode == BalanceMode::Strips || settings_.mode == BalanceMode::Lookahead ||
           settings_.mode == BalanceMode::Bisect;
}

// The T of the footprints overlapping `region`, object-parallel.
static uint64_t parallelTrianglesIn(ThreadPool& pool, std::span<const ObjectFootprint> footprints, const PixelRect& region)
{
    std::vector<uint64_t> sums(pool.size(), 0);
    pool.parallelFor(footprints.size(), kMinChunk, [&](size_t begin, size_t end, uint32_t thread) {
        sums[thread] += trianglesIn(footprints.subspan(begin, end - begin), region);
    });
    uint64_t sum = 0;
    for (uint64_t s : sums) sum += s;
    return sum;
}

PixelRect Balancer::regionOf(uint32_t worker, std::span<const ObjectFootprint> footprints,
                             std::span<const double> last_render_ms)
{
    assert(worker < shape_.leaves());
    auto t0 = SteadyClock::now();
    PixelRect region = screen_;
    std::span<const ObjectFootprint> current = footprints;  // T' of the level reached
    std::vector<PathStep> path = tree_.pathTo(worker);
    for (size_t d = 0; d < path.size(); ++d) {
        const GpuNode& node = tree_.nodes()[path[d].node];
        uint32_t line = split(path[d].node, uint32_t(d), region, current, last_render_ms);
        region = path[d].side == TreeSide::First ? firstSide(region, node.axis, line) : secondSide(region, node.axis, line);
        if (filtersFootprints()) {
            footprintsIn(current, region, pool_, level_footprints_[d]);
            current = level_footprints_[d];
        }
    }
    stats_.triangles = parallelTrianglesIn(pool_, current, region);
    stats_.ms = msSince(t0);
    return region;
}

std::vector<PixelRect> Balancer::allRegions(std::span<const ObjectFootprint> footprints,
                                            std::span<const double> last_render_ms)
{
    auto t0 = SteadyClock::now();
    std::vector<PixelRect> regions(shape_.leaves());
    uint64_t busiest = 0;
    walk(tree_.root(), 0, screen_, footprints, last_render_ms, regions, busiest);
    stats_.triangles = busiest;
    stats_.ms = msSince(t0);
    return regions;
}

// The same steps as regionOf, on every path at once.
void Balancer::walk(const TreeChild& at, uint32_t depth, const PixelRect& region,
                    std::span<const ObjectFootprint> footprints, std::span<const double> last_render_ms,
                    std::vector<PixelRect>& regions, uint64_t& busiest)
{
    if (at.leaf) {
        regions[at.index] = region;
        busiest = std::max(busiest, parallelTrianglesIn(pool_, footprints, region));
        return;
    }
    const GpuNode& node = tree_.nodes()[at.index];
    uint32_t line = split(at.index, depth, region, footprints, last_render_ms);
    for (TreeSide side : {TreeSide::First, TreeSide::Second}) {
        PixelRect child = side == TreeSide::First ? firstSide(region, node.axis, line) : secondSide(region, node.axis, line);
        if (filtersFootprints()) {
            // The first child's subtree is done with this level's buffer before the second refills it.
            footprintsIn(footprints, child, pool_, level_footprints_[depth]);
            walk(node.child(side), depth + 1, child, level_footprints_[depth], last_render_ms, regions, busiest);
        } else {
            walk(node.child(side), depth + 1, child, footprints, last_render_ms, regions, busiest);
        }
    }
}

uint32_t Balancer::split(uint32_t index, uint32_t depth, const PixelRect& region, std::span<const ObjectFootprint> footprints,
                         std::span<const double> last_render_ms)
{
    const GpuNode& node = tree_.nodes()[index];
    uint32_t start = regionStart(region, node.axis), extent = regionExtent(region, node.axis);
    switch (settings_.mode) {
    case BalanceMode::Even: return evenSplit(start, extent, node.ncl, node.ncr);
    case BalanceMode::Strips:
        return stripSplit(footprints, region, node.axis, node.ncl, node.ncr, settings_.strip_count, pool_);
    case BalanceMode::Lookahead: return lookaheadSplit(node, depth, region, footprints);
    case BalanceMode::Bisect: return bisectSplit(node, region, footprints);
    case BalanceMode::Time: return timeSplit(index, region, last_render_ms);
    }
    return evenSplit(start, extent, node.ncl, node.ncr);
}

// Triangles that the splits below `child` will make two workers draw: the straddlers of its
// own strip split, and of its children's, down to the leaves. Each level filters the
// footprints to its region first, so a subtree costs about one pass per level, not per node.
uint64_t Balancer::drawnTwiceBelow(const TreeChild& child, uint32_t depth, const PixelRect& region,
                                   std::span<const ObjectFootprint> footprints)
{
    if (child.leaf) return 0;
    const GpuNode& node = tree_.nodes()[child.index];
    std::vector<ObjectFootprint>& inside = lookahead_footprints_[depth];
    footprintsIn(footprints, region, pool_, inside);
    StripCounts counts = computeStripCounts(inside, region, node.axis, settings_.strip_count, pool_);
    StripChoice choice = chooseStrip(counts, node.ncl, node.ncr);
    uint64_t twice = choice.straddling();
    // The first child's subtree is done with the next level's buffer before the second refills it.
    twice += drawnTwiceBelow(node.first, depth + 1, firstSide(region, node.axis, choice.line), inside);
    twice += drawnTwiceBelow(node.second, depth + 1, secondSide(region, node.axis, choice.line), inside);
    return twice;
}

uint32_t Balancer::lookaheadSplit(const GpuNode& node, uint32_t depth, const PixelRect& region,
                                  std::span<const ObjectFootprint> footprints)
{
    StripCounts counts = computeStripCounts(footprints, region, node.axis, settings_.strip_count, pool_);
    StripChoice choice = chooseStrip(counts, node.ncl, node.ncr);
    if (node.first.leaf && node.second.leaf) return choice.line;  // nothing below draws twice
    // Once: the levels below are judged at the plain S/E line. A second round moved the
    // demo's balance from 1.013 to 1.011 for two more passes (docs/RESULTS.md).
    uint64_t twice_first = drawnTwiceBelow(node.first, depth, firstSide(region, node.axis, choice.line), footprints);
    uint64_t twice_second = drawnTwiceBelow(node.second, depth, secondSide(region, node.axis, choice.line), footprints);
    return chooseStrip(counts, node.ncl, node.ncr, twice_first, twice_second).line;
}

uint32_t Balancer::bisectSplit(const GpuNode& node, const PixelRect& region, std::span<const ObjectFootprint> footprints)
{
    uint32_t start = regionStart(region, node.axis), extent = regionExtent(region, node.axis);
    std::vector<Extent>& extents = extents_;
    parallelFilter(
        pool_, footprints.size(), kMinChunk, extents,
        [&](size_t i) { return footprints[i].triangles > 0 && overlaps(footprints[i], region); },
        [&](size_t i) { return Extent{coveredSpan(footprints[i], node.axis, region), footprints[i].triangles}; });
    if (extents.empty()) return evenSplit(start, extent, node.ncl, node.ncr);

    // Triangles of the objects reaching into [start, line) and into [line, end).
    std::vector<uint64_t> sums(size_t(pool_.size()) * 2);
    auto sides = [&](uint32_t line) {
        std::fill(sums.begin(), sums.end(), 0);
        pool_.parallelFor(extents.size(), kMinChunk, [&](size_t begin, size_t end, uint32_t thread) {
            uint64_t l = 0, r = 0;
            for (size_t i = begin; i < end; ++i) {
                l += extents[i].span.begin < line ? extents[i].triangles : 0;
                r += extents[i].span.end > line ? extents[i].triangles : 0;
            }
            sums[2 * thread] += l;
            sums[2 * thread + 1] += r;
        });
        std::pair<uint64_t, uint64_t> lr{0, 0};
        for (uint32_t t = 0; t < pool_.size(); ++t) {
            lr.first += sums[2 * t];
            lr.second += sums[2 * t + 1];
        }
        return lr;
    };
    // Left grows and right shrinks with the line, so "left : right >= balRatio" flips once.
    uint32_t lo = start + node.ncl, hi = start + extent - node.ncr;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        auto [l, r] = sides(mid);
        if (l * node.ncr >= r * node.ncl)
            hi = mid;
        else
            lo = mid + 1;
    }
    // The crossing is between lo - 1 and lo: take the closer, by the strips' Diff.
    auto diff = [&](uint32_t line) {
        auto [l, r] = sides(line);
        return r == 0 ? std::numeric_limits<double>::infinity() : std::abs(double(l) / double(r) - node.balRatio());
    };
    if (lo > start + node.ncl && diff(lo - 1) <= diff(lo)) return lo - 1;
    return lo;
}

double Balancer::timeUnder(const TreeChild& child, std::span<const double> last_render_ms) const
{
    auto time_of = [&](uint32_t worker) {
        double ms = worker < last_render_ms.size() ? last_render_ms[worker] : 0.0;
        return std::isfinite(ms) && ms > 0.0 ? ms : 0.0;  // a missing or broken measurement weighs nothing
    };
    if (child.leaf) return time_of(child.index);
    const GpuNode& node = tree_.nodes()[child.index];
    double sum = 0.0;
    for (uint32_t c = node.column_begin; c < node.column_end; ++c)
        for (uint32_t r = node.row_begin; r < node.row_end; ++r) sum += time_of(c * shape_.rows + r);
    return sum;
}

uint32_t Balancer::timeSplit(uint32_t index, const PixelRect& region, std::span<const double> last_render_ms)
{
    assert(last_render_ms.empty() || last_render_ms.size() == shape_.leaves());
    const GpuNode& node = tree_.nodes()[index];
    uint32_t start = regionStart(region, node.axis), extent = regionExtent(region, node.axis);
    double& fraction = time_fraction_[index];
    double tl = timeUnder(node.first, last_render_ms), tr = timeUnder(node.second, last_render_ms);
    uint32_t line;
    if (fraction < 0.0 || tl + tr <= 0.0) {
        line = evenSplit(start, extent, node.ncl, node.ncr);
    } else {
        // Expected time left of x: tl * x / f for x <= f, tl + tr * (x - f) / (1 - f) beyond.
        double f = fraction;
        double goal = (tl + tr) * double(node.ncl) / double(node.ncl + node.ncr);
        double target = goal <= tl ? f * goal / tl : f + (1.0 - f) * (goal - tl) / tr;
        double moved = f + settings_.time_damping * (target - f);
        double pixel = std::clamp(std::round(moved * double(extent)), 0.0, double(extent));
        line = clampSplit(start + uint32_t(pixel), start, extent, node.ncl, node.ncr);
    }
    // The position actually used, which is what last_render_ms will have measured next frame.
    fraction = double(line - start) / double(extent);
    return line;
}

}  // namespace tessera
