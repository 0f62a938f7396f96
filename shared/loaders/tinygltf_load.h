#pragma once
// How both glTF loaders (loaders/gltf_loader.h, loaders/gltf_character.h) have tinygltf load a
// file: images never decoded, the file's URIs never shell-expanded, nothing written. Which
// files exist and what they hold is up to each loader's callbacks, and each words its errors.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "loaders/tinygltf.h"

namespace tessera {

// What tinygltf made of a file.
struct TinygltfResult {
    tinygltf::Model model;
    bool ok = false;
    std::string err;                   // tinygltf's own when !ok, perhaps empty
    std::optional<std::string> threw;  // what an exception from inside tinygltf said
};

// Has tinygltf load `data`, a whole GLB when `binary` else JSON text (at most 4 GiB), the
// file's URIs resolved against the folder of `path` through `file_exists` and `read_file`
// (given `user`). Its warnings are logged (debug) under `source`.
TinygltfResult loadWithTinygltf(std::string_view data, bool binary, const std::filesystem::path& path,
                                tinygltf::FileExistsFunction file_exists, tinygltf::ReadWholeFileFunction read_file, void* user,
                                const std::string& source);

}  // namespace tessera
