#pragma once
// The single-step screen partitioning of the dissertation's Algorithm 2 (ch. 3.1.2, fig. 3.2),
// as decoded in docs/algorithms.md 1: cut a region into stripNum strips along one axis, add each
// object's T to the Start array at the first strip it overlaps and to the End array at the
// last, and put the line after the strip i that minimises
//     Diff_i = |L_i / R_i - balRatio|,  L_i = S[0] + ... + S[i],  R_i = E[i+1] + ... + E[last]
// (L_i: triangles of the objects that reach left of the line, R_i: of those that reach right
// of it; an object straddling the line counts on both sides, since both workers draw it).
//
// [design] Strips are whole pixels, so that every line lands on a pixel edge: for Q pixels
// along the axis and S strips, strip i covers pixels [floor(i*Q/S), floor((i+1)*Q/S)) from
// the region's start. Objects are placed by the pixel-coverage convention of footprints.h.

#include <cstdint>
#include <span>
#include <vector>

#include "scene/footprints.h"
#include "balance/gpu_tree.h"
#include "scene/screen_rect.h"
#include "util/thread_pool.h"

namespace tessera {

struct StripCounts {
    std::vector<uint64_t> start;   // S: triangles of objects whose first strip is i
    std::vector<uint64_t> end;     // E: triangles of objects whose last strip is i
    std::vector<uint32_t> bounds;  // strips() + 1 absolute pixel coordinates; strip i = [bounds[i], bounds[i+1])

    uint32_t strips() const { return uint32_t(start.size()); }
};

// The region's pixels along `axis` and its first pixel on it.
uint32_t regionExtent(const PixelRect& region, SplitAxis axis);
uint32_t regionStart(const PixelRect& region, SplitAxis axis);

// strip_count clamped to [2, Q], Q = regionExtent(region, axis) >= 2.
uint32_t clampStripCount(uint32_t strip_count, uint32_t extent);

// S and E over the footprints that overlap `region` (both axes), an object crossing the
// region's start counted from strip 0 and one crossing its end up to the last strip.
// Object-parallel on `pool` with per-thread arrays: O(objects + threads * strips).
StripCounts computeStripCounts(std::span<const ObjectFootprint> footprints, const PixelRect& region, SplitAxis axis,
                               uint32_t strip_count, ThreadPool& pool);

// Diff_i for every strip (the last is always +inf: nothing ends right of it), with
// extra_first added to every L_i and extra_second to every R_i.
std::vector<double> stripDiffs(const StripCounts& counts, double bal_ratio, uint64_t extra_first = 0,
                               uint64_t extra_second = 0);

// Where the line goes, as an absolute pixel coordinate: after the first strip with the
// smallest Diff; at the even position start + floor(Q * ncl / (ncl + ncr)) when the counts
// hold no triangle. Then clamped by clampSplit.
uint32_t chooseStripSplit(const StripCounts& counts, uint32_t ncl, uint32_t ncr);

// The line chosen on counts and what each side of it holds: the triangles of the objects
// whose first strip begins left of the line, of those whose last strip ends right of it, and
// of all. On a strip boundary (as unclamped lines are) first and second are L_i and R_i; a
// line clamped into a strip counts that strip's objects on both sides.
struct StripChoice {
    uint32_t line = 0;
    uint64_t first = 0, second = 0, total = 0;
    uint64_t straddling() const { return first + second - total; }  // counted on both sides
};
// As chooseStripSplit, with `extra_first` and `extra_second` triangles added to L_i and R_i
// for every strip: what the levels below will draw twice on each side.
StripChoice chooseStrip(const StripCounts& counts, uint32_t ncl, uint32_t ncr, uint64_t extra_first = 0,
                        uint64_t extra_second = 0);

// Keeps at least ncl pixels on the first side and ncr on the second, so that the workers
// below each child always have a pixel each. Requires extent >= ncl + ncr.
uint32_t clampSplit(uint32_t line, uint32_t start, uint32_t extent, uint32_t ncl, uint32_t ncr);
// start + floor(extent * ncl / (ncl + ncr)), clamped: the unbalanced split.
uint32_t evenSplit(uint32_t start, uint32_t extent, uint32_t ncl, uint32_t ncr);

// The whole single step: the first side is [start, line), the second [line, end) along
// `axis`. Requires regionExtent(region, axis) >= max(2, ncl + ncr), ncl, ncr >= 1.
uint32_t stripSplit(std::span<const ObjectFootprint> footprints, const PixelRect& region, SplitAxis axis, uint32_t ncl,
                    uint32_t ncr, uint32_t strip_count, ThreadPool& pool);

// The two sides of `region` cut at `line` along `axis`.
PixelRect firstSide(const PixelRect& region, SplitAxis axis, uint32_t line);
PixelRect secondSide(const PixelRect& region, SplitAxis axis, uint32_t line);

}  // namespace tessera
