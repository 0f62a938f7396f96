#pragma once
// PLY loader: ascii, binary_little_endian and binary_big_endian, as scanners write them.
//
// Reads the `vertex` element's x/y/z (and nx/ny/nz when present, else computed) and the
// `face` element's vertex_indices / vertex_index list (polygons fan-triangulated); other
// elements and properties are skipped by their declared types. The whole file becomes one
// Mesh and one Object (vertex colours, if any, are ignored; base colour grey).
//
// The file is untrusted: a bad header, truncated data, out-of-range indices, NaN/inf
// positions or no faces throw InputError("FILE: problem").

#include <filesystem>

#include "scene/scene.h"

namespace tessera {

Scene loadPly(const std::filesystem::path& path);

}  // namespace tessera
