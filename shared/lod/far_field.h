#pragma once
// The far field (hierarchical LOD, docs/algorithms.md 4): proxies for the inner nodes of a scene's
// object hierarchy, so that a distant part of the site keeps its mass on screen in a few
// triangles instead of vanishing object by object.

#include <cstdint>

#include "scene/scene.h"

namespace tessera {

inline constexpr uint32_t kProxyMinObjects = 128;  // a node needs this many objects below it for a proxy
// A proxy's finest cells are its node's diagonal over this.
inline constexpr float kProxyResolution = 24.0f;

// Builds a proxy (lod/proxy_mesh.h) for every inner node of scene.hierarchy with at least
// kProxyMinObjects objects below it, bottom-up so that each is made from the proxies below it,
// on `threads` threads (0: all cores); the result does not depend on the thread count. Each
// becomes a mesh with LOD and an object placed after all others (scene/object_hierarchy.h),
// coloured as its parts look from above (topDownColor). Needs LOD arrays and a hierarchy of one copy
// without proxies; otherwise does nothing. Logs progress and one line at the end.
void addFarField(Scene& scene, uint32_t threads);

}  // namespace tessera
