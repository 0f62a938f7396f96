#pragma once
// The wall's display surface in shared memory: each tile's pixels as its worker shows them,
// the headless stand-in for the monitors, from which the coordinator writes the saved images.
//
// Every tile has two buffers. The worker showing tile t writes buffer display_parity[t] of the
// published state (wall/run_control.h); when a tile's worker dies, the tile moves to the other
// buffer, so a process declared dead that still runs never writes into what the survivors show.
// Layout: DisplaySurfaceHeader, then tiles x 2 buffers of tile_width x tile_height RGBA8 pixels,
// rows packed, top row first, each buffer 64-byte aligned; buffer (t, p) at index 2 t + p.

#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace tessera {

inline constexpr uint64_t kDisplaySurfaceMagic = 0x31505344'53455454ull;  // "TTESDSP1"

struct DisplaySurfaceHeader {
    uint64_t magic;
    uint32_t tiles;
    uint32_t tile_width;
    uint32_t tile_height;
    uint32_t reserved;
    uint64_t buffer_stride;  // bytes between buffers
    uint64_t total_bytes;
};
static_assert(std::is_standard_layout_v<DisplaySurfaceHeader> && std::is_trivially_destructible_v<DisplaySurfaceHeader>);

class DisplaySurface {
public:
    static size_t bytesFor(uint32_t tiles, uint32_t tile_width, uint32_t tile_height);
    // Lays out the surface (the coordinator, once). Throws std::invalid_argument on bad sizes.
    static void initialize(void* memory, size_t bytes, uint32_t tiles, uint32_t tile_width, uint32_t tile_height);
    // Attaches to a surface made by initialize() for exactly these sizes; throws TransportError otherwise.
    DisplaySurface(void* memory, size_t bytes, uint32_t tiles, uint32_t tile_width, uint32_t tile_height);

    uint8_t* buffer(uint32_t tile, uint32_t parity) const;
    size_t rowBytes() const { return size_t(tile_width_) * 4; }

private:
    std::byte* base_;
    uint32_t tiles_, tile_width_, tile_height_;
    uint64_t stride_;
};

}  // namespace tessera
