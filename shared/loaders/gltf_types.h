#pragma once
// Small facts about glTF 2.0 that both loaders (loaders/gltf_loader.h, loaders/gltf_character.h)
// use: an accessor type's component count and name, and how deeply a JSON text nests (checked
// before it is parsed, so that a hostile file cannot exhaust the parser's stack).

#include <algorithm>
#include <cstddef>
#include <string_view>

#include "loaders/tinygltf.h"

namespace tessera {

// Components of one element of an accessor of `type` (TINYGLTF_TYPE_*); 0 for an unknown type.
inline size_t gltfComponentCount(int type)
{
    switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT2: return 4;
    case TINYGLTF_TYPE_MAT3: return 9;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
    }
}

// The name glTF gives `type`, for error messages.
inline const char* gltfTypeName(int type)
{
    switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
    default: return "of an unknown type";
    }
}

// The deepest nesting of arrays and objects in `text`, strings skipped.
inline int jsonDepth(std::string_view text)
{
    int depth = 0;
    int deepest = 0;
    bool in_string = false;
    for (size_t i = 0; i < text.size(); ++i) {
        char c = text[i];
        if (in_string) {
            if (c == '\\') ++i;
            else if (c == '"') in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            deepest = std::max(deepest, ++depth);
        } else if (c == ']' || c == '}') {
            --depth;
        }
    }
    return deepest;
}

}  // namespace tessera
