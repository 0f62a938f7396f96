#pragma once
// What of one mesh a device holds or a frame needs: a prefix of each of its three arrays.
// (Apart from geometry_residency.h so that renderer.h can name it without GPU headers.)

#include <cstdint>

namespace tessera {

struct MeshPrefix {
    uint32_t vertices = 0;
    uint32_t collapse = 0;   // collapse_to entries; 0 when no index of the LOD needs remapping
    uint32_t triangles = 0;
    bool operator==(const MeshPrefix&) const = default;
};

}  // namespace tessera
