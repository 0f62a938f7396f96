#include "loaders/gltf_writer.h"

#include <cstddef>
#include <cstring>
#include <map>

#include "loaders/tinygltf.h"
#include "util/error.h"

namespace tessera {

namespace {

int addView(tinygltf::Model& model, size_t offset, size_t length, size_t stride, int target)
{
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = offset;
    view.byteLength = length;
    view.byteStride = stride;
    view.target = target;
    model.bufferViews.push_back(view);
    return int(model.bufferViews.size() - 1);
}

int addAccessor(tinygltf::Model& model, int view, size_t offset, size_t count, int component, int type)
{
    tinygltf::Accessor accessor;
    accessor.bufferView = view;
    accessor.byteOffset = offset;
    accessor.count = count;
    accessor.componentType = component;
    accessor.type = type;
    model.accessors.push_back(accessor);
    return int(model.accessors.size() - 1);
}

int materialFor(tinygltf::Model& model, std::map<uint32_t, int>& materials, uint32_t color)
{
    auto [it, inserted] = materials.try_emplace(color, int(model.materials.size()));
    if (inserted) {
        tinygltf::Material material;
        for (int c = 0; c < 4; ++c) material.pbrMetallicRoughness.baseColorFactor[c] = double((color >> (8 * c)) & 0xff) / 255.0;
        material.pbrMetallicRoughness.metallicFactor = 0.0;
        model.materials.push_back(material);
    }
    return it->second;
}

}  // namespace

void writeGltf(const SceneView& scene, const std::filesystem::path& path)
{
    uint64_t bytes = scene.vertices.size_bytes() + scene.indices.size_bytes();
    if (bytes >= (uint64_t(1) << 32)) failInput("{}: {} bytes of geometry exceed glTF's 4 GiB buffer limit", path.string(), bytes);
    bool binary = path.extension() == ".glb";

    tinygltf::Model model;
    model.asset.version = "2.0";
    model.asset.generator = "tessera";
    tinygltf::Buffer buffer;
    buffer.data.resize(bytes);
    std::memcpy(buffer.data.data(), scene.vertices.data(), scene.vertices.size_bytes());
    std::memcpy(buffer.data.data() + scene.vertices.size_bytes(), scene.indices.data(), scene.indices.size_bytes());
    if (!binary) buffer.uri = path.stem().string() + ".bin";
    model.buffers.push_back(std::move(buffer));
    const size_t index_start = scene.vertices.size_bytes();

    // A glTF mesh carries its material, so a mesh drawn in several colours becomes one glTF
    // mesh per colour; they share the accessors, so the geometry is still stored once.
    std::map<std::pair<uint32_t, uint32_t>, int> gltf_mesh;
    std::map<uint32_t, int> materials;
    std::vector<std::pair<int, int>> mesh_accessors(scene.meshes.size(), {-1, -1});
    for (const Object& object : scene.objects) {
        const Mesh& mesh = scene.meshes[object.mesh];
        if (mesh.index_count == 0) continue;  // draws nothing, and glTF has no empty buffer views
        auto& [positions, indices] = mesh_accessors[object.mesh];
        if (positions < 0) {
            // A buffer view per mesh: tinygltf writes an accessor's byteOffset as an int, so
            // offsets into one view of all the geometry would wrap past 2 GiB.
            int vertex_view = addView(model, mesh.first_vertex * sizeof(Vertex), mesh.vertex_count * sizeof(Vertex), sizeof(Vertex),
                                      TINYGLTF_TARGET_ARRAY_BUFFER);
            int index_view = addView(model, index_start + mesh.first_index * sizeof(uint32_t), mesh.index_count * sizeof(uint32_t), 0,
                                     TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
            positions = addAccessor(model, vertex_view, 0, mesh.vertex_count, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3);
            model.accessors[positions].minValues = {mesh.bounds.min.x, mesh.bounds.min.y, mesh.bounds.min.z};
            model.accessors[positions].maxValues = {mesh.bounds.max.x, mesh.bounds.max.y, mesh.bounds.max.z};
            addAccessor(model, vertex_view, offsetof(Vertex, normal), mesh.vertex_count, TINYGLTF_COMPONENT_TYPE_FLOAT,
                        TINYGLTF_TYPE_VEC3);
            indices = addAccessor(model, index_view, 0, mesh.index_count, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR);
        }
        auto [it, inserted] = gltf_mesh.try_emplace({object.mesh, object.color}, int(model.meshes.size()));
        if (inserted) {
            tinygltf::Primitive primitive;
            primitive.attributes["POSITION"] = positions;
            primitive.attributes["NORMAL"] = positions + 1;
            primitive.indices = indices;
            primitive.mode = TINYGLTF_MODE_TRIANGLES;
            primitive.material = materialFor(model, materials, object.color);
            tinygltf::Mesh out;
            out.primitives.push_back(primitive);
            model.meshes.push_back(out);
        }
        tinygltf::Node node;
        node.mesh = it->second;
        const float* m = &object.transform[0][0];
        node.matrix.assign(m, m + 16);
        model.nodes.push_back(std::move(node));
    }
    tinygltf::Scene out_scene;
    for (size_t n = 0; n < model.nodes.size(); ++n) out_scene.nodes.push_back(int(n));
    model.scenes.push_back(out_scene);
    model.defaultScene = 0;

    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToFile(&model, path.string(), false, binary, !binary, binary))
        failInput("{}: cannot write glTF", path.string());
}

}  // namespace tessera
