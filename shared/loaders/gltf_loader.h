#pragma once
// glTF 2.0 loader (.gltf and .glb, through tinygltf).
//
// One Object per (node, triangle primitive) reached from the default scene (or scene 0, or
// every root node when the file names no scene); node matrices / TRS are composed down the
// hierarchy. A glTF mesh primitive used by several nodes becomes one Mesh referenced by each
// of them. Indexed and non-indexed TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN are read;
// other modes are skipped with a warning. Missing normals are computed. The base colour is
// the material's baseColorFactor (grey without a material).
//
// The file is untrusted: any malformed content (truncated or missing buffers, accessors out
// of range, indices out of range, NaN/inf positions, wrong JSON types, recursive node graphs,
// nothing to draw) throws InputError("FILE: problem"), never crashes or hangs.

#include <filesystem>
#include <vector>

#include "scene/scene.h"

namespace tessera {

Scene loadGltf(const std::filesystem::path& path);

// The external files a .gltf or .glb reads its buffers from (each buffer uri that is not a
// data: URI, percent-decoded and resolved against the file's directory, as loadGltf does), in
// buffer order. Empty for a file that cannot be read or parsed (loadGltf reports why).
std::vector<std::filesystem::path> gltfExternalFiles(const std::filesystem::path& path);

}  // namespace tessera
