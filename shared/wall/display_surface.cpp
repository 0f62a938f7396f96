#include "wall/display_surface.h"

#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#include "util/align.h"
#include "transport/transport_error.h"

namespace tessera {

namespace {

constexpr uint64_t kAlign = 64;
uint64_t headerBytes() { return alignUp(sizeof(DisplaySurfaceHeader), kAlign); }
uint64_t strideFor(uint32_t w, uint32_t h) { return alignUp(uint64_t(w) * h * 4, kAlign); }

}  // namespace

size_t DisplaySurface::bytesFor(uint32_t tiles, uint32_t w, uint32_t h)
{
    if (tiles == 0 || w == 0 || h == 0) throw std::invalid_argument("display surface: no pixels");
    return size_t(headerBytes() + 2 * uint64_t(tiles) * strideFor(w, h));
}

void DisplaySurface::initialize(void* memory, size_t bytes, uint32_t tiles, uint32_t w, uint32_t h)
{
    if (bytes < bytesFor(tiles, w, h)) throw std::invalid_argument("display surface: block too small");
    DisplaySurfaceHeader header{kDisplaySurfaceMagic, tiles, w, h, 0, strideFor(w, h), bytesFor(tiles, w, h)};
    std::memcpy(memory, &header, sizeof header);
}

DisplaySurface::DisplaySurface(void* memory, size_t bytes, uint32_t tiles, uint32_t w, uint32_t h)
    : base_(static_cast<std::byte*>(memory)), tiles_(tiles), tile_width_(w), tile_height_(h), stride_(strideFor(w, h))
{
    DisplaySurfaceHeader header;
    if (bytes < sizeof header) throw TransportError("display surface: block smaller than its header");
    std::memcpy(&header, memory, sizeof header);
    if (header.magic != kDisplaySurfaceMagic || header.tiles != tiles || header.tile_width != w || header.tile_height != h ||
        header.buffer_stride != stride_ || header.total_bytes != bytesFor(tiles, w, h) || bytes < header.total_bytes)
        throw TransportError(fmt::format("display surface: not one of {} tiles of {}x{} in {} bytes", tiles, w, h, bytes));
}

uint8_t* DisplaySurface::buffer(uint32_t tile, uint32_t parity) const
{
    if (tile >= tiles_ || parity > 1) throw std::out_of_range(fmt::format("display surface: no buffer {} of tile {}", parity, tile));
    return reinterpret_cast<uint8_t*>(base_ + headerBytes() + (uint64_t(tile) * 2 + parity) * stride_);
}

}  // namespace tessera
