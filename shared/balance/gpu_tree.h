#pragma once
// The GPU tree of the screen-partitioning balancer (dissertation ch. 3.1.2, Algorithm 1 and
// fig. 3.5): workers are its leaves, every inner node splits its screen region in two with
// one line, weighted by balRatio = ncl / ncr, the number of workers under each child.
//
// Shape, for an R x C grid of leaves (a wall's tiles, or the squarest grid of the workers
// left after a failure): a node covering columns [c0, c1) x rows [r0, r1) splits the
// columns while it has more than one (a vertical line), then the rows (a horizontal line), so
// the upper levels split columns and the lower ones rows on every path, as in fig. 3.5.
// [design] The first child (left, or top) takes floor(n / 2) of the node's n columns or rows
// and the second the rest, so for 3 columns the left child holds 1 column and the right 2.
// A leaf is one cell of the grid, numbered column-major as the wall's tiles are
// (wall/wall_layout.h): leaf = column * R + row. Depth of a leaf <= ceil(log2 C) + ceil(log2 R).

#include <cstdint>
#include <vector>

#include "scene/footprints.h"

namespace tessera {

// The grid of the tree's leaves.
struct TreeShape {
    uint32_t rows = 1;
    uint32_t columns = 1;
    uint32_t leaves() const { return rows * columns; }
    uint32_t column(uint32_t leaf) const { return leaf / rows; }
    uint32_t row(uint32_t leaf) const { return leaf % rows; }
    bool operator==(const TreeShape&) const = default;
};

// The squarest grid of `leaves` leaves: rows = the largest divisor of K that is <= sqrt(K),
// columns = K / rows (4 -> 2x2, 6 -> 2x3, 3 -> 1x3, 5 -> 1x5). leaves >= 1.
TreeShape squarestShape(uint32_t leaves);

enum class SplitAxis {
    Columns,  // a vertical line: splits x into left | right
    Rows,     // a horizontal line: splits y into top | bottom
};

enum class TreeSide : uint8_t { First, Second };  // left/top, right/bottom

// The pixels of `region` a footprint covers along `axis` (scene/footprints.h's convention).
inline PixelSpan coveredSpan(const ObjectFootprint& f, SplitAxis axis, const PixelRect& region)
{
    return axis == SplitAxis::Columns ? coveredSpan(f.x0, f.x1, region.x, region.x + region.width)
                                      : coveredSpan(f.y0, f.y1, region.y, region.y + region.height);
}

// A child of an inner node, or the root: an inner node (index into GpuTree::nodes()) or a
// leaf (index = worker).
struct TreeChild {
    uint32_t index = 0;
    bool leaf = true;
    bool operator==(const TreeChild&) const = default;
};

struct GpuNode {
    SplitAxis axis = SplitAxis::Columns;
    TreeChild first, second;
    uint32_t ncl = 0, ncr = 0;  // workers under first, second
    // Tiles covered: columns [column_begin, column_end) x rows [row_begin, row_end).
    uint32_t column_begin = 0, column_end = 0, row_begin = 0, row_end = 0;

    double balRatio() const { return double(ncl) / double(ncr); }
    const TreeChild& child(TreeSide side) const { return side == TreeSide::First ? first : second; }
};

// One inner node on a worker's root-to-leaf path and the side the worker is on.
struct PathStep {
    uint32_t node = 0;
    TreeSide side = TreeSide::First;
    bool operator==(const PathStep&) const = default;
};

class GpuTree {
public:
    // Any shape with rows, columns >= 1.
    static GpuTree build(const TreeShape& shape);

    const TreeShape& shape() const { return shape_; }
    // Inner nodes, parents before children; empty for a single worker.
    const std::vector<GpuNode>& nodes() const { return nodes_; }
    // The root: node 0, or leaf 0 when the wall has one tile.
    TreeChild root() const { return nodes_.empty() ? TreeChild{0, true} : TreeChild{0, false}; }
    // The inner nodes from the root down to `worker`'s leaf, with the side taken at each.
    std::vector<PathStep> pathTo(uint32_t worker) const;
    uint32_t depth(uint32_t worker) const { return uint32_t(pathTo(worker).size()); }

private:
    TreeChild add(uint32_t c0, uint32_t c1, uint32_t r0, uint32_t r1);

    TreeShape shape_;
    std::vector<GpuNode> nodes_;
};

}  // namespace tessera
