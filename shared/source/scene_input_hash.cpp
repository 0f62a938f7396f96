#include "source/scene_input_hash.h"

#include <fstream>
#include <memory>
#include <new>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <xxhash.h>

#include "cache/scene_cache.h"
#include "loaders/gltf_loader.h"
#include "scene/ground.h"
#include "util/error.h"
#include "util/file.h"

namespace tessera {

namespace {

class Hasher {
public:
    Hasher() : state_(XXH3_createState(), &XXH3_freeState)
    {
        if (!state_) throw std::bad_alloc();
        XXH3_64bits_reset(state_.get());
    }
    void add(const void* data, size_t bytes) { XXH3_64bits_update(state_.get(), data, bytes); }
    void add(std::string_view text)
    {
        uint64_t n = text.size();
        add(&n, sizeof n);
        add(text.data(), text.size());
    }
    void add(uint64_t value) { add(&value, sizeof value); }

    // The file's size and bytes; false, with `error` saying why, if it cannot be read whole.
    bool addFile(const std::filesystem::path& path, std::string& error)
    {
        std::ifstream in;
        uint64_t size = 0;
        if (!openRegularFile(path, in, size, error)) return false;
        add(size);
        std::vector<char> buffer(size_t(std::min<uint64_t>(size, uint64_t(4) << 20)));
        for (uint64_t done = 0; done < size; done += buffer.size()) {
            size_t n = size_t(std::min<uint64_t>(size - done, buffer.size()));
            if (!in.read(buffer.data(), std::streamsize(n))) {
                error = "read error";
                return false;
            }
            add(buffer.data(), n);
        }
        return true;
    }

    uint64_t digest() const { return XXH3_64bits_digest(state_.get()); }

private:
    std::unique_ptr<XXH3_state_t, decltype(&XXH3_freeState)> state_;
};

}  // namespace

uint64_t sceneInputHash(const SceneSpec& spec)
{
    Hasher h;
    h.add("tessera scene input");
    h.add(kSceneCacheVersion);
    h.add(kLodPreprocessVersion);
    std::string error;
    auto add_file = [&](const std::filesystem::path& file) {
        if (!h.addFile(file, error)) failInput("{}: cannot read file: {}", spec.text, error);
    };
    switch (spec.format) {
    case SceneFormat::Plant:
        h.add(fmt::format("plant:{}:{} generator {}", spec.plant.triangles, spec.plant.seed, kPlantGeneratorVersion));
        break;
    case SceneFormat::Ground:
        h.add(fmt::format("ground:{} tile {}", spec.ground_size, kGroundTile));
        break;
    case SceneFormat::Gltf:
        h.add("gltf");
        add_file(spec.file);
        // External buffers are part of the input; a missing one makes loading fail anyway.
        // Their uris are in the file's bytes already; where the file lies is no part of it.
        for (const std::filesystem::path& buffer : gltfExternalFiles(spec.file)) {
            h.add("buffer");
            if (!h.addFile(buffer, error)) h.add("missing");
        }
        break;
    case SceneFormat::Ply:
        h.add("ply");
        add_file(spec.file);
        break;
    case SceneFormat::Cache:
        // A cache is loaded as it is; its own input hash names what it holds.
        h.add("cache");
        add_file(spec.file);
        break;
    }
    return h.digest();
}

}  // namespace tessera
