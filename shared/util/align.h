#pragma once
// Rounding sizes and offsets up to an alignment: the layouts of the shared-memory blocks and of
// the cache file place each array at such a boundary.

#include <cstdint>

namespace tessera {

// `n` rounded up to a multiple of `alignment` (> 0).
constexpr uint64_t alignUp(uint64_t n, uint64_t alignment)
{
    return (n + alignment - 1) / alignment * alignment;
}

}  // namespace tessera
