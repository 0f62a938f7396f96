#pragma once
// The screen-partitioning load balancer (dissertation ch. 3.1, docs/algorithms.md 1): each worker
// finds its own render region by walking its root-to-leaf path of the GPU tree, one split
// per inner node, from the same inputs as every other worker, so that the K regions tile the
// screen exactly without any worker waiting for another.
//
// Modes, all on the same tree (gpu_tree.h), all splitting on whole pixels and keeping at
// least ncl pixels on the first side and ncr on the second (strip_split.h clampSplit):
//   even    no balancing: the line at ncl / (ncl + ncr) of the node's region; the regions
//           are then exactly the monitor tiles.
//   strips  the dissertation's S/E strip algorithm (strip_split.h), on the footprints left
//           by the previous level.
//   lookahead [design] strips, with each line placed knowing what the levels below it will
//           draw twice. An object straddling a lower line is drawn by both workers there, so
//           a side whose own lines will cut through a row of heavy objects carries more than
//           its S/E count says. The node first takes the plain S/E line, then judges each
//           side's subtree at it (plain S/E lines down to the leaves, summing what straddles
//           each), adds those triangles to every L_i and R_i of that side, and chooses again.
//           A node whose children are both leaves is plain S/E. The default.
//   bisect  the dissertation's binary-search baseline (fig. 4.12): binary search on the line
//           for where (triangles of footprints reaching left of it) : (reaching right of it)
//           crosses balRatio, an object straddling the line counting on both sides;
//           O(objects * log Q) per split.
//   time    Equalizer's load equalizer: the line moves by last frame's measured render times.
//           [design] For a node, tL and tR are the summed last_render_ms of the workers under
//           each child and fL the line's position last frame as a fraction of the node's
//           region. Assuming a uniform time density on each side, the target is the position
//           where expected time left : right = ncl : ncr; the line moves by damping of the
//           way there. Positions are kept as fractions of the node's region, so a moving
//           parent carries them along. The first call, and any node whose workers all report
//           0 ms, split evenly.

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "scene/footprints.h"
#include "balance/gpu_tree.h"
#include "scene/screen_rect.h"
#include "util/thread_pool.h"

namespace tessera {

enum class BalanceMode { Even, Bisect, Time, Strips, Lookahead };
inline constexpr BalanceMode kBalanceModes[] = {BalanceMode::Even, BalanceMode::Bisect, BalanceMode::Time,
                                                BalanceMode::Strips, BalanceMode::Lookahead};

// "even", "bisect", "time", "strips", "lookahead"; anything else throws InputError
// "--balance: expected even, bisect, time, strips or lookahead, got 'x'".
BalanceMode parseBalanceMode(std::string_view text);
std::string_view balanceModeName(BalanceMode mode);

struct BalanceSettings {
    BalanceMode mode = BalanceMode::Lookahead;
    uint32_t strip_count = 2048;  // stripNum, >= 2; clamped to each region's pixels
    double time_damping = 0.5;    // time mode: share of the way to the target moved per frame, (0, 1]
};

struct BalanceStats {
    double ms = 0.0;         // wall-clock time of the last regionOf / allRegions call
    uint64_t triangles = 0;  // estimated triangles of the region (regionOf), of the busiest region (allRegions):
                             // the T of the footprints overlapping it
};

class Balancer {
public:
    // Balances a screen_width x screen_height screen among the leaves of a `shape` tree
    // (workers: leaf indices). Throws InputError for an empty screen, a screen narrower than
    // the shape has leaves (each split keeps a pixel per worker on both sides), strip_count < 2
    // or a damping outside (0, 1].
    Balancer(const TreeShape& shape, uint32_t screen_width, uint32_t screen_height, const BalanceSettings& settings,
             ThreadPool& pool);

    // `worker`'s render region this frame: d single steps down its own path, each on the
    // footprints left by the previous one (O(objects + strips) per step in strips mode).
    // `last_render_ms`: per worker, its render time last frame (time mode; may be empty
    // otherwise, and is then taken as all zero).
    // Call exactly once per frame (or allRegions instead): time mode advances its state on
    // every call. Its state depends only on the inputs of earlier calls, so balancers of
    // different workers fed the same inputs every frame agree on every shared node.
    PixelRect regionOf(uint32_t worker, std::span<const ObjectFootprint> footprints,
                       std::span<const double> last_render_ms);
    // Every worker's region, indexed by worker; for tests and tools. Equal to what regionOf
    // returns for each worker given the same history of inputs.
    std::vector<PixelRect> allRegions(std::span<const ObjectFootprint> footprints, std::span<const double> last_render_ms);

    BalanceStats lastStats() const { return stats_; }
    const GpuTree& tree() const { return tree_; }
    const BalanceSettings& settings() const { return settings_; }

private:
    uint32_t split(uint32_t node, uint32_t depth, const PixelRect& region, std::span<const ObjectFootprint> footprints,
                   std::span<const double> last_render_ms);
    uint32_t lookaheadSplit(const GpuNode& node, uint32_t depth, const PixelRect& region,
                            std::span<const ObjectFootprint> footprints);
    uint64_t drawnTwiceBelow(const TreeChild& child, uint32_t depth, const PixelRect& region,
                             std::span<const ObjectFootprint> footprints);
    uint32_t bisectSplit(const GpuNode& node, const PixelRect& region, std::span<const ObjectFootprint> footprints);
    uint32_t timeSplit(uint32_t node, const PixelRect& region, std::span<const double> last_render_ms);
    double timeUnder(const TreeChild& child, std::span<const double> last_render_ms) const;
    bool filtersFootprints() const;
    void walk(const TreeChild& at, uint32_t depth, const PixelRect& region, std::span<const ObjectFootprint> footprints,
              std::span<const double> last_render_ms, std::vector<PixelRect>& regions, uint64_t& busiest);

    struct Extent {  // bisect: a footprint's pixels along the axis, and its T
        PixelSpan span;
        uint64_t triangles;
    };

    TreeShape shape_;
    PixelRect screen_;
    BalanceSettings settings_;
    ThreadPool& pool_;
    GpuTree tree_;
    std::vector<double> time_fraction_;  // time mode, per node: last line as a fraction of its region; < 0 = none yet
    BalanceStats stats_;
    // Kept from call to call so that steady frames allocate (and page-fault) nothing:
    // level_footprints_[d] holds T' below depth d.
    std::vector<std::vector<ObjectFootprint>> level_footprints_;
    std::vector<std::vector<ObjectFootprint>> lookahead_footprints_;  // lookahead: the same, for the subtree judged
    std::vector<Extent> extents_;
};

}  // namespace tessera
