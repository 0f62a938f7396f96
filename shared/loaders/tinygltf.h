#pragma once
// tinygltf's header, quiet under our warning flags. The implementation is Debian's
// libtinygltf (TINYGLTF_IMPLEMENTATION is never defined here).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wpedantic"
#include "tiny_gltf.h"
#pragma GCC diagnostic pop
