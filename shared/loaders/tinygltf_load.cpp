// Calling tinygltf the one way both glTF loaders do (loaders/tinygltf_load.h).
#include "loaders/tinygltf_load.h"

#include <exception>
#include <vector>

#include <spdlog/spdlog.h>

#include "util/text.h"

namespace tessera {
namespace {

bool skipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*)
{
    return true;  // textures are not drawn
}

std::string keepPath(const std::string& path, void*)
{
    return path;  // the default runs wordexp() on URIs from the file
}

bool refuseWrite(std::string* err, const std::string&, const std::vector<unsigned char>&, void*)
{
    if (err) *err = "writing is disabled";
    return false;
}

}  // namespace

TinygltfResult loadWithTinygltf(std::string_view data, bool binary, const std::filesystem::path& path,
                                tinygltf::FileExistsFunction file_exists, tinygltf::ReadWholeFileFunction read_file, void* user,
                                const std::string& source)
{
    tinygltf::TinyGLTF gltf;
    gltf.SetImageLoader(skipImage, nullptr);
    gltf.SetFsCallbacks(tinygltf::FsCallbacks{file_exists, keepPath, read_file, refuseWrite, user});
    std::filesystem::path folder = path.parent_path();
    std::string base_dir = folder.empty() ? std::string(".") : folder.string();
    TinygltfResult result;
    std::string warn;
    try {
        auto size = static_cast<unsigned int>(data.size());
        result.ok = binary ? gltf.LoadBinaryFromMemory(&result.model, &result.err, &warn,
                                                       reinterpret_cast<const unsigned char*>(data.data()), size, base_dir)
                           : gltf.LoadASCIIFromString(&result.model, &result.err, &warn, data.data(), size, base_dir);
    } catch (const std::exception& e) {
        result.threw = e.what();
        return result;
    }
    if (!warn.empty()) spdlog::debug("{}: tinygltf: {}", source, oneLine(warn));
    return result;
}

}  // namespace tessera
