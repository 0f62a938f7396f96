#include "balance/gpu_tree.h"

#include <cassert>

namespace tessera {

TreeShape squarestShape(uint32_t leaves)
{
    assert(leaves >= 1);
    TreeShape shape;
    // Integer test r * r <= K: no floating-point sqrt to round the wrong way.
    for (uint32_t r = 1; uint64_t(r) * r <= leaves; ++r)
        if (leaves % r == 0) shape.rows = r;
    shape.columns = leaves / shape.rows;
    return shape;
}

GpuTree GpuTree::build(const TreeShape& shape)
{
    assert(shape.rows >= 1 && shape.columns >= 1);
    GpuTree tree;
    tree.shape_ = shape;
    tree.nodes_.reserve(shape.leaves() - 1);
    tree.add(0, shape.columns, 0, shape.rows);
    return tree;
}

TreeChild GpuTree::add(uint32_t c0, uint32_t c1, uint32_t r0, uint32_t r1)
{
    if (c1 - c0 == 1 && r1 - r0 == 1) return {c0 * shape_.rows + r0, true};
    uint32_t index = uint32_t(nodes_.size());
    nodes_.emplace_back();
    GpuNode node;
    node.column_begin = c0;
    node.column_end = c1;
    node.row_begin = r0;
    node.row_end = r1;
    uint32_t rows = r1 - r0;
    if (c1 - c0 > 1) {
        uint32_t mid = c0 + (c1 - c0) / 2;
        node.axis = SplitAxis::Columns;
        node.ncl = (mid - c0) * rows;
        node.ncr = (c1 - mid) * rows;
        node.first = add(c0, mid, r0, r1);
        node.second = add(mid, c1, r0, r1);
    } else {
        uint32_t mid = r0 + rows / 2;
        node.axis = SplitAxis::Rows;
        node.ncl = mid - r0;
        node.ncr = r1 - mid;
        node.first = add(c0, c1, r0, mid);
        node.second = add(c0, c1, mid, r1);
    }
    nodes_[index] = node;  // after the recursion: it may have grown nodes_
    return {index, false};
}

std::vector<PathStep> GpuTree::pathTo(uint32_t worker) const
{
    assert(worker < shape_.leaves());
    uint32_t column = shape_.column(worker), row = shape_.row(worker);
    std::vector<PathStep> path;
    TreeChild at = root();
    while (!at.leaf) {
        const GpuNode& node = nodes_[at.index];
        bool first = node.axis == SplitAxis::Columns ? column < node.column_begin + (node.column_end - node.column_begin) / 2
                                                     : row < node.row_begin + (node.row_end - node.row_begin) / 2;
        TreeSide side = first ? TreeSide::First : TreeSide::Second;
        path.push_back({at.index, side});
        at = node.child(side);
    }
    assert(at.index == worker);
    return path;
}

}  // namespace tessera
