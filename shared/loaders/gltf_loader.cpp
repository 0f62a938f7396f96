// The glTF scene loader proper: the node graph, the meshes (triangulated, their vertices
// compacted, normals read or computed), the scene's arrays reserved and faulted in ahead, and
// the order of it all (loadGltf).
#include "loaders/gltf_loader.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <system_error>
#include <thread>
#include <utility>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "loaders/gltf_loader_parts.h"
#include "util/error.h"
#include "util/text.h"
#include "util/time.h"

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace tessera {
namespace gltf_loader {

void fail(const std::string& source, std::string_view problem)
{
    throw InputError(oneLine(source) + ": " + oneLine(problem));
}

namespace {

// Node graphs this deep are broken or hostile, not CAD assemblies.
constexpr uint32_t kMaxNodeDepth = 1000;
constexpr uint32_t kDefaultColor = packColor(0.8f, 0.8f, 0.8f);
// The scene's arrays are reserved 1/kAppendRoom larger than the file's geometry (reserveScene).
constexpr uint64_t kAppendRoom = 32;
// Mapped input pages are let go each time this much geometry has been decoded from them.
constexpr uint64_t kReleaseInputEvery = uint64_t{64} << 20;

// Space reused from primitive to primitive: only growing it initializes anything.
template <typename T>
std::span<T> scratch(std::vector<T>& buffer, size_t size)
{
    if (buffer.size() < size) resizeLarge(buffer, size);
    return std::span<T>(buffer.data(), size);
}

template <typename T>
void reserveLarge(std::vector<T>& v, size_t size)
{
    v.reserve(size);
    adviseHugePages(v.data(), v.capacity() * sizeof(T));
}

class GltfLoader {
public:
    // Loads into `scene`, which is empty (its arrays perhaps reserved), from `buffers` (each
    // buffer's bytes, by index); calls `release_input` now and then to let the pages read so
    // far go.
    GltfLoader(const tinygltf::Model& model, std::vector<std::span<const unsigned char>> buffers,
               std::function<void()> release_input, std::string source, Scene& scene)
        : model_(model), release_input_(std::move(release_input)), source_(std::move(source)), scene_(scene),
          accessors_(model, std::move(buffers), source_)
    {}

    void load()
    {
        scene_.name = source_;
        std::vector<int> roots = sceneRoots();
        traverse(roots);
    }

private:
    struct Pending {
        int node;
        glm::dmat4 parent;
        uint32_t depth;
    };

    const tinygltf::Model& model_;
    std::function<void()> release_input_;
    uint64_t next_release_ = kReleaseInputEvery;  // bytes of geometry decoded
    std::string source_;
    Scene& scene_;
    // Primitives with the same accessors are the same geometry, whichever glTF mesh holds them
    // (writers split a mesh per material): one scene Mesh each, or nothing when skipped.
    struct GeometryKey {
        int position;
        int normal;
        int indices;
        int mode;
        auto operator<=>(const GeometryKey&) const = default;
    };
    std::map<GeometryKey, std::optional<uint32_t>> meshes_;
    AccessorReader accessors_;  // declared after source_, which it copies
    // Scratch space of buildMesh.
    std::vector<uint32_t> corners_;
    std::vector<uint32_t> triangles_;
    std::vector<uint32_t> used_;
    std::vector<uint32_t> remap_;  // kUnused between primitives
    std::vector<Vertex> vertices_;
    static constexpr uint32_t kUnused = std::numeric_limits<uint32_t>::max();

    [[noreturn]] void fail(std::string_view problem) const { gltf_loader::fail(source_, problem); }

    // ---- node graph ----

    std::vector<int> nodeParents() const
    {
        const auto& nodes = model_.nodes;
        std::vector<int> parents(nodes.size(), -1);
        for (size_t n = 0; n < nodes.size(); ++n) {
            for (int child : nodes[n].children) {
                if (child < 0 || static_cast<size_t>(child) >= nodes.size())
                    fail(fmt::format("node {} has child {}, which does not exist", n, child));
                if (static_cast<size_t>(child) == n) fail(fmt::format("node graph is recursive: node {} is its own child", n));
                if (parents[child] >= 0)
                    fail(fmt::format("node {} has more than one parent (nodes {} and {}); the node graph must be a tree", child,
                                     parents[child], n));
                parents[child] = static_cast<int>(n);
            }
        }
        return parents;
    }

    [[noreturn]] void failNotRoot(int node, const std::vector<int>& parents) const
    {
        int ancestor = parents[node];
        for (size_t steps = 0; ancestor >= 0 && steps < parents.size(); ++steps) {
            if (ancestor == node) fail(fmt::format("node graph is recursive: node {} is its own ancestor", node));
            ancestor = parents[ancestor];
        }
        fail(fmt::format("scene root node {} is also a child of node {}", node, parents[node]));
    }

    int sceneIndex() const
    {
        int scene = model_.defaultScene;
        if (scene >= 0 && static_cast<size_t>(scene) >= model_.scenes.size())
            fail(fmt::format("scene {} does not exist (the file has {} scenes)", scene, model_.scenes.size()));
        if (scene < 0 && !model_.scenes.empty()) scene = 0;
        return scene;
    }

    std::vector<int> sceneRoots() const
    {
        std::vector<int> parents = nodeParents();
        int scene = sceneIndex();
        std::vector<int> roots;
        if (scene < 0) {
            // No scene in the file: draw every root node.
            for (size_t n = 0; n < parents.size(); ++n) {
                if (parents[n] < 0) roots.push_back(static_cast<int>(n));
            }
            if (model_.nodes.empty()) fail("the file has no scenes and no nodes");
            if (roots.empty()) fail("node graph is recursive: every node has a parent");
            return roots;
        }
        roots = model_.scenes[scene].nodes;
        if (roots.empty()) fail(fmt::format("scene {} has no nodes", scene));
        std::vector<bool> listed(model_.nodes.size(), false);
        for (int root : roots) {
            if (root < 0 || static_cast<size_t>(root) >= model_.nodes.size())
                fail(fmt::format("scene {} lists node {}, which does not exist", scene, root));
            if (listed[root]) fail(fmt::format("scene {} lists node {} twice", scene, root));
            listed[root] = true;
            if (parents[root] >= 0) failNotRoot(root, parents);
        }
        return roots;
    }

    glm::dmat4 localTransform(const tinygltf::Node& node, int index) const
    {
        if (node.matrix.size() == 16) return glm::make_mat4(node.matrix.data());
        glm::dmat4 m(1.0);
        if (node.translation.size() == 3) m = glm::translate(m, glm::make_vec3(node.translation.data()));
        if (node.rotation.size() == 4) {
            const auto& r = node.rotation;
            glm::dquat q(r[3], r[0], r[1], r[2]);  // glTF stores x, y, z, w
            double length = glm::length(q);
            if (!std::isfinite(length) || length < 1e-12) fail(fmt::format("node {} has an invalid rotation", index));
            m *= glm::mat4_cast(q / length);
        }
        if (node.scale.size() == 3) m = glm::scale(m, glm::make_vec3(node.scale.data()));
        return m;
    }

    // Each node is reached at most once: the graph was checked to be a forest of trees.
    void traverse(const std::vector<int>& roots)
    {
        std::vector<Pending> stack;
        for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, glm::dmat4(1.0), 1});
        auto start = SteadyClock::now(), shown = start;
        uint64_t visited = 0;
        while (!stack.empty()) {
            Pending pending = stack.back();
            stack.pop_back();
            if (++visited % 4096 == 0 && secondsSince(shown) >= 2.0) {  // a large file takes minutes
                shown = SteadyClock::now();
                spdlog::info("{}: {} nodes of {} read into {} objects, {:.0f} s", source_, visited, model_.nodes.size(),
                             scene_.objects.size(), secondsSince(start));
            }
            if (pending.depth > kMaxNodeDepth) fail(fmt::format("node hierarchy is deeper than {} levels", kMaxNodeDepth));
            const tinygltf::Node& node = model_.nodes[pending.node];
            glm::dmat4 world = pending.parent * localTransform(node, pending.node);
            if (node.mesh >= 0) addNodeObjects(pending.node, world);
            for (auto it = node.children.rbegin(); it != node.children.rend(); ++it)
                stack.push_back({*it, world, pending.depth + 1});
        }
    }

    void addNodeObjects(int node, const glm::dmat4& world)
    {
        int mesh = model_.nodes[node].mesh;
        if (static_cast<size_t>(mesh) >= model_.meshes.size())
            fail(fmt::format("node {} uses mesh {}, which does not exist", node, mesh));
        const auto& primitives = model_.meshes[mesh].primitives;
        for (size_t p = 0; p < primitives.size(); ++p) {
            std::optional<uint32_t> scene_mesh = sceneMesh(mesh, static_cast<int>(p));
            if (!scene_mesh) continue;
            scene_.addObject(*scene_mesh, glm::mat4(world), materialColor(primitives[p].material));
        }
    }

    uint32_t materialColor(int material) const
    {
        if (material < 0) return kDefaultColor;
        if (static_cast<size_t>(material) >= model_.materials.size())
            fail(fmt::format("material {} does not exist", material));
        const std::vector<double>& f = model_.materials[material].pbrMetallicRoughness.baseColorFactor;
        if (f.size() != 4) return kDefaultColor;
        auto channel = [](double v) { return std::isnan(v) ? 0.0f : static_cast<float>(std::clamp(v, 0.0, 1.0)); };
        return packColor(channel(f[0]), channel(f[1]), channel(f[2]), channel(f[3]));
    }

    // ---- meshes ----

    static int attribute(const tinygltf::Primitive& primitive, const char* name)
    {
        auto it = primitive.attributes.find(name);
        return it == primitive.attributes.end() ? -1 : it->second;
    }

    static GeometryKey geometryKey(const tinygltf::Primitive& primitive)
    {
        return GeometryKey{attribute(primitive, "POSITION"), attribute(primitive, "NORMAL"), primitive.indices, primitive.mode};
    }

    std::optional<uint32_t> sceneMesh(int mesh, int primitive_index)
    {
        const tinygltf::Primitive& primitive = model_.meshes[mesh].primitives[primitive_index];
        GeometryKey key = geometryKey(primitive);
        auto it = meshes_.find(key);
        if (it == meshes_.end()) {
            it = meshes_.emplace(key, buildMesh(mesh, primitive_index)).first;
            uint64_t decoded = scene_.vertices.size() * sizeof(Vertex) + scene_.indices.size() * sizeof(uint32_t);
            if (decoded >= next_release_) {
                release_input_();
                next_release_ = decoded + kReleaseInputEvery;
            }
        }
        return it->second;
    }

    std::optional<uint32_t> buildMesh(int mesh, int primitive_index)
    {
        const tinygltf::Primitive& primitive = model_.meshes[mesh].primitives[primitive_index];
        std::string what = fmt::format("mesh {} primitive {}", mesh, primitive_index);
        int mode = primitive.mode;
        if (mode < TINYGLTF_MODE_POINTS || mode > TINYGLTF_MODE_TRIANGLE_FAN) fail(fmt::format("{} has unknown mode {}", what, mode));
        if (mode < TINYGLTF_MODE_TRIANGLES) {
            spdlog::warn("{}: skipping {} ({} primitives are not drawn)", source_, what, modeName(mode));
            return std::nullopt;
        }
        if (primitive.extensions.count("KHR_draco_mesh_compression"))
            fail(fmt::format("{} is Draco-compressed, which is not supported", what));
        auto position = primitive.attributes.find("POSITION");
        if (position == primitive.attributes.end()) fail(fmt::format("{} has no POSITION attribute", what));

        const Elements<float>& positions = accessors_.decoded<float>(position->second, TINYGLTF_TYPE_VEC3, what + " POSITION");
        size_t vertex_count = positions.count;
        if (vertex_count > std::numeric_limits<uint32_t>::max()) fail(fmt::format("{} has too many vertices", what));
        std::span<uint32_t> triangles = triangulate(mode, cornerIndices(primitive, vertex_count, what), what);
        if (triangles.empty()) {
            spdlog::warn("{}: skipping {} (it has no triangles)", source_, what);
            return std::nullopt;
        }
        std::span<const uint32_t> used = compactVertices(triangles, vertex_count);
        accessors_.charge(used.size() * sizeof(Vertex) + triangles.size() * sizeof(uint32_t), what);
        std::span<Vertex> vertices = scratch(vertices_, used.size());
        for (size_t v = 0; v < used.size(); ++v) {
            vertices[v].position = positions.vec3(used[v]);
            if (!std::isfinite(vertices[v].position.x) || !std::isfinite(vertices[v].position.y) || !std::isfinite(vertices[v].position.z))
                fail(fmt::format("{} vertex {} has a NaN or infinite position", what, used[v]));
        }
        if (!readNormals(primitive, vertex_count, used, vertices, what)) computeNormals(vertices, triangles);
        return scene_.addMesh(vertices, triangles);
    }

    // Renumbers `triangles` to the vertices they use (keeping their order) and returns the old
    // index of each: primitives often share one large vertex accessor.
    std::span<const uint32_t> compactVertices(std::span<uint32_t> triangles, size_t vertex_count)
    {
        if (remap_.size() < vertex_count) remap_.resize(vertex_count, kUnused);
        std::span<uint32_t> used;
        size_t used_count = 0;
        if (vertex_count <= 4 * triangles.size()) {
            for (uint32_t i : triangles) remap_[i] = 0;
            used = scratch(used_, vertex_count);
            for (size_t v = 0; v < vertex_count; ++v) {
                if (remap_[v] == kUnused) continue;
                remap_[v] = static_cast<uint32_t>(used_count);
                used[used_count++] = static_cast<uint32_t>(v);
            }
        } else {
            // Few of many: visit only what the triangles use.
            used = scratch(used_, triangles.size());
            for (uint32_t i : triangles) {
                if (remap_[i] != kUnused) continue;
                remap_[i] = 0;
                used[used_count++] = i;
            }
            std::sort(used.begin(), used.begin() + static_cast<std::ptrdiff_t>(used_count));
            for (size_t k = 0; k < used_count; ++k) remap_[used[k]] = static_cast<uint32_t>(k);
        }
        used = used.first(used_count);
        if (used_count != vertex_count) {  // else the numbering is unchanged
            for (uint32_t& i : triangles) i = remap_[i];
        }
        for (uint32_t v : used) remap_[v] = kUnused;
        return used;
    }

    static const char* modeName(int mode)
    {
        switch (mode) {
        case TINYGLTF_MODE_POINTS: return "POINTS";
        case TINYGLTF_MODE_LINE: return "LINES";
        case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
        default: return "LINE_STRIP";
        }
    }

    // Normalizes the file's normals; false when there are none or any is unusable.
    bool readNormals(const tinygltf::Primitive& primitive, size_t vertex_count, std::span<const uint32_t> used,
                     std::span<Vertex> vertices, const std::string& what)
    {
        auto attribute = primitive.attributes.find("NORMAL");
        if (attribute == primitive.attributes.end()) return false;
        const Elements<float>& normals = accessors_.decoded<float>(attribute->second, TINYGLTF_TYPE_VEC3, what + " NORMAL");
        if (normals.count != vertex_count)
            fail(fmt::format("{} has {} normals but {} positions", what, normals.count, vertex_count));
        for (size_t v = 0; v < vertices.size(); ++v) {
            glm::vec3 n = normals.vec3(used[v]);
            float length = glm::length(n);
            if (!std::isfinite(length) || length < 1e-6f) {
                spdlog::warn("{}: {} has zero or invalid normals; recomputing them", source_, what);
                return false;
            }
            vertices[v].normal = n / length;
        }
        return true;
    }

    std::span<uint32_t> cornerIndices(const tinygltf::Primitive& primitive, size_t vertex_count, const std::string& what)
    {
        if (primitive.indices < 0) {
            std::span<uint32_t> corners = scratch(corners_, vertex_count);
            for (size_t i = 0; i < vertex_count; ++i) corners[i] = static_cast<uint32_t>(i);
            return corners;
        }
        const Elements<uint32_t>& indices = accessors_.decoded<uint32_t>(primitive.indices, TINYGLTF_TYPE_SCALAR, what + " indices");
        std::span<uint32_t> corners = scratch(corners_, indices.count);
        if (indices.stride == sizeof(uint32_t)) {
            std::memcpy(corners.data(), indices.base, corners.size_bytes());
        } else {
            for (size_t i = 0; i < corners.size(); ++i) corners[i] = indices.at(i);
        }
        for (size_t i = 0; i < corners.size(); ++i) {
            if (corners[i] >= vertex_count)
                fail(fmt::format("{} index {} is {} but it has {} vertices", what, i, corners[i], vertex_count));
        }
        return corners;
    }

    // The triangles of `corners` (which TRIANGLES returns as they are).
    std::span<uint32_t> triangulate(int mode, std::span<uint32_t> corners, const std::string& what)
    {
        if (mode == TINYGLTF_MODE_TRIANGLES) {
            if (corners.size() % 3 != 0)
                fail(fmt::format("{} is TRIANGLES with {} corners, not a multiple of 3", what, corners.size()));
            if (corners.size() > std::numeric_limits<uint32_t>::max()) fail(fmt::format("{} has too many indices", what));
            return corners;
        }
        size_t count = corners.size() < 3 ? 0 : corners.size() - 2;
        if (count * 3 > std::numeric_limits<uint32_t>::max()) fail(fmt::format("{} has too many indices", what));
        std::span<uint32_t> triangles = scratch(triangles_, count * 3);
        for (size_t i = 0; i < count; ++i) {
            auto put = [&](uint32_t a, uint32_t b, uint32_t c) {
                triangles[3 * i] = a;
                triangles[3 * i + 1] = b;
                triangles[3 * i + 2] = c;
            };
            if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
                put(corners[i + 1], corners[i + 2], corners[0]);
            } else if (i % 2 == 0) {  // strips alternate winding
                put(corners[i], corners[i + 1], corners[i + 2]);
            } else {
                put(corners[i + 1], corners[i], corners[i + 2]);
            }
        }
        return triangles;
    }
};

// Faults in the pages of reserved memory on another thread before the loader writes them: the
// first touch of hundreds of MiB takes about as long as tinygltf's parse, which it overlaps.
// The contents are left alone (MADV_POPULATE_WRITE), so the memory may be written meanwhile.
class Prefault {
public:
    Prefault() = default;
    Prefault(const Prefault&) = delete;
    Prefault& operator=(const Prefault&) = delete;
    ~Prefault() { stop(); }

    void start(std::vector<std::span<std::byte>> ranges)
    {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
        auto populate = [this, ranges = std::move(ranges)] {
            constexpr uintptr_t kPiece = uintptr_t{64} << 20;  // between looks at cancel_
            auto page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE));
            for (std::span<std::byte> range : ranges) {
                uintptr_t begin = (reinterpret_cast<uintptr_t>(range.data()) + page - 1) / page * page;
                uintptr_t end = (reinterpret_cast<uintptr_t>(range.data()) + range.size()) / page * page;
                for (uintptr_t at = begin; at < end; at += kPiece) {
                    if (cancel_ || madvise(reinterpret_cast<void*>(at), std::min(kPiece, end - at), MADV_POPULATE_WRITE) != 0) return;
                }
            }
        };
        try {
            thread_ = std::thread(std::move(populate));
        } catch (const std::system_error&) {
            // Only a head start: the loader faults the pages in itself.
        }
#else
        static_cast<void>(ranges);
#endif
    }

    void stop()
    {
        cancel_ = true;
        if (thread_.joinable()) thread_.join();
    }

private:
    std::thread thread_;
    std::atomic<bool> cancel_{false};
};

// How many bytes of data buffer `b` will really hold, as far as can be told before tinygltf
// loads it: the JSON's byteLength is untrusted.
uint64_t bufferDataBytes(const Json& buffer, const GltfFile& file, const std::filesystem::path& path)
{
    auto length = buffer["byteLength"].get<uint64_t>();
    auto uri = buffer.find("uri");
    if (uri == buffer.end() || uri->get_ref<const std::string&>().empty()) return file.has_bin ? std::min(length, file.bin_length) : 0;
    const auto& text = uri->get_ref<const std::string&>();
    if (text.starts_with("data:")) return std::min<uint64_t>(length, text.size());
    std::error_code ec;
    uint64_t size = std::filesystem::file_size(path.parent_path() / urlDecode(text), ec);
    return ec ? 0 : std::min(length, size);
}

// Reserves the scene's arrays from the JSON's accessor counts, each geometry (primitives with
// the same accessors) once, and starts faulting them in: grown mesh by mesh they would be
// copied again and again. An upper bound, never beyond what the loader's budget allows, and
// faulted in no further than the file's data goes.
void reserveScene(const Json& root, const GltfFile& file, const std::filesystem::path& path, Scene& scene, Prefault& prefault)
{
    static const Json kNone = Json::array();
    auto list = [&](const char* key) -> const Json& {
        auto it = root.find(key);
        return it == root.end() ? kNone : *it;
    };
    // The types are schema-checked by now, the indices are not.
    const Json& buffers = list("buffers");
    std::vector<uint64_t> buffer_bytes;
    uint64_t data_bytes = 0;
    for (const Json& buffer : buffers) {
        buffer_bytes.push_back(bufferDataBytes(buffer, file, path));
        data_bytes += buffer_bytes.back();
    }
    const Json& accessors = list("accessors");
    const Json& views = list("bufferViews");
    auto count = [&](int64_t index) -> uint64_t {
        if (index < 0 || static_cast<uint64_t>(index) >= accessors.size()) return 0;
        const Json& a = accessors[static_cast<size_t>(index)];
        uint64_t limit = kMaxUnbackedElements;
        if (auto view = a.find("bufferView"); view != a.end()) {
            limit = 0;
            if (view->get<uint64_t>() < views.size()) {
                const Json& v = views[view->get<size_t>()];
                auto buffer = v["buffer"].get<uint64_t>();  // in range: checkBufferViewRanges
                limit = std::min(v["byteLength"].get<uint64_t>(), buffer_bytes[static_cast<size_t>(buffer)]);  // a byte an element at least
            }
        }
        return std::min(a["count"].get<uint64_t>(), limit);
    };
    auto member = [](const Json& object, const char* key) -> int64_t {
        auto it = object.find(key);
        return it == object.end() ? -1 : it->get<int64_t>();
    };
    struct Key {
        int64_t position, normal, indices, mode;
        auto operator<=>(const Key&) const = default;
    };
    std::vector<Key> keys;
    for (const Json& mesh : list("meshes")) {
        for (const Json& primitive : mesh["primitives"]) {
            const Json& attributes = primitive["attributes"];
            Key key{member(attributes, "POSITION"), member(attributes, "NORMAL"), member(primitive, "indices"), member(primitive, "mode")};
            if (key.mode < 0) key.mode = TINYGLTF_MODE_TRIANGLES;
            if (key.mode >= TINYGLTF_MODE_TRIANGLES && key.mode <= TINYGLTF_MODE_TRIANGLE_FAN) keys.push_back(key);
        }
    }
    std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    uint64_t budget = kBudgetPerDataByte * data_bytes + kBudgetBase;
    uint64_t vertices = 0;
    uint64_t indices = 0;
    for (const Key& key : keys) {
        uint64_t positions = count(key.position);
        uint64_t corners = key.indices >= 0 ? count(key.indices) : positions;
        vertices += std::min(positions, corners);
        indices += key.mode == TINYGLTF_MODE_TRIANGLES ? corners - corners % 3 : (corners < 3 ? 0 : 3 * (corners - 2));
        if (vertices * sizeof(Vertex) + indices * sizeof(uint32_t) > budget) return;
    }
    uint64_t objects = 0;
    const Json& meshes = list("meshes");
    for (const Json& node : list("nodes")) {
        int64_t mesh = member(node, "mesh");
        if (mesh >= 0 && static_cast<uint64_t>(mesh) < meshes.size()) objects += meshes[static_cast<size_t>(mesh)]["primitives"].size();
    }
    // With room for what preprocessing appends (the far field's proxies: about 0.5% of the
    // geometry), so that arrays of GiBs are not copied to grow; room never touched costs nothing.
    reserveLarge(scene.vertices, static_cast<size_t>(vertices + vertices / kAppendRoom));
    reserveLarge(scene.indices, static_cast<size_t>(indices + indices / kAppendRoom));
    reserveLarge(scene.meshes, keys.size());
    if (objects * sizeof(Object) <= budget) reserveLarge(scene.objects, static_cast<size_t>(objects));
    // Decoded geometry is about as large as the data; shared accessors may make the estimate far more.
    uint64_t limit = 2 * data_bytes;
    auto vertex_bytes = static_cast<size_t>(std::min<uint64_t>(vertices * sizeof(Vertex), limit));
    auto index_bytes = static_cast<size_t>(std::min<uint64_t>(indices * sizeof(uint32_t), limit - vertex_bytes));
    prefault.start({std::as_writable_bytes(std::span(scene.vertices.data(), scene.vertices.capacity())).first(vertex_bytes),
                    std::as_writable_bytes(std::span(scene.indices.data(), scene.indices.capacity())).first(index_bytes)});
}

// Checks the JSON ourselves (reserving the scene's arrays from it) and maps the buffers, then
// lets tinygltf parse it while the arrays are faulted in beside.
tinygltf::Model loadModel(const std::filesystem::path& path, const std::string& source, Scene& scene, Prefault& prefault,
                          MappedBuffers& mapped)
{
    GltfFile file = readGltfFile(path, source);
    std::string json;
    {
        Json root = parseJson(file.json, source);
        checkGltfJson(root, source);
        if (file.binary && !file.bin_problem.empty()) fail(source, "invalid glTF binary: " + file.bin_problem);
        // Reads each buffer's real byteLength, which jsonForTinygltf then sets to 1 for tinygltf.
        reserveScene(root, file, path, scene, prefault);
        json = jsonForTinygltf(root, file, path, mapped, source);
    }
    if (!json.empty()) std::string().swap(file.json);
    return parseModel(json.empty() ? std::string_view(file.json) : std::string_view(json), mapped, path, source);
}

}  // namespace
}  // namespace gltf_loader

Scene loadGltf(const std::filesystem::path& path)
{
    using namespace gltf_loader;
    std::string source = path.string();
    Scene scene;
    Prefault prefault;  // of the scene's arrays, stopped before they could be freed
    MappedBuffers mapped;
    auto start = SteadyClock::now();
    tinygltf::Model model = loadModel(path, source, scene, prefault, mapped);
    if (secondsSince(start) >= 2.0)
        spdlog::info("{}: parsed {} nodes and {} accessors in {:.1f} s", source, model.nodes.size(), model.accessors.size(),
                     secondsSince(start));
    GltfLoader(model, mapped.bytes(model, source), [&mapped] { mapped.release(); }, source, scene).load();
    prefault.stop();
    validateScene(scene, source);
    return scene;
}

std::vector<std::filesystem::path> gltfExternalFiles(const std::filesystem::path& path)
{
    using namespace gltf_loader;
    std::vector<std::filesystem::path> files;
    try {
        GltfFile file = readGltfFile(path, path.string());
        Json json = Json::parse(file.json, nullptr, false);
        if (!json.is_object()) return files;
        auto buffers = json.find("buffers");
        if (buffers == json.end() || !buffers->is_array()) return files;
        std::filesystem::path base = path.parent_path();
        for (const Json& buffer : *buffers) {
            if (!buffer.is_object()) continue;
            auto uri = buffer.find("uri");
            if (uri == buffer.end() || !uri->is_string()) continue;
            const std::string& text = uri->get_ref<const std::string&>();
            if (text.starts_with("data:")) continue;
            files.push_back(base / urlDecode(text));
        }
    } catch (const InputError&) {
        files.clear();
    }
    return files;
}

}  // namespace tessera
