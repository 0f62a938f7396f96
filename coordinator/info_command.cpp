#include "info_command.h"

#include <memory>

#include <fmt/format.h>

#include "scene_options.h"
#include "util/error.h"
#include "wall/wall_file.h"

namespace tessera {

static std::string mebibytes(uint64_t bytes)
{
    return fmt::format("{:.1f} MiB", double(bytes) / double(1 << 20));
}

struct InfoOptions {
    SceneOptions scene;
    std::string wall;  // a wall file to describe instead of a scene
    bool scene_given = false;
};

// A wall file as Tessera reads it: one line for the wall, one per tile (launch/mpi-wall reads
// the hosts from the last field).
static void printWall(const std::string& file)
{
    const WallLayout wall = loadWallFile(file);
    fmt::print("wall        {}x{} tiles of {}x{}, bezels {}x{}, screen {}x{}\n", wall.rows, wall.columns, wall.tile_width,
               wall.tile_height, wall.bezel_x, wall.bezel_y, wall.screenWidth(), wall.screenHeight());
    for (uint32_t t = 0; t < wall.tiles(); ++t) {
        const PixelRect place = wall.tile(t);
        const TileWindow window = wall.windowOf(t);
        fmt::print("tile {:<6} at {},{}  display {}  position {},{}  host {}\n", t, place.x, place.y,
                   window.display.empty() ? "$DISPLAY" : window.display, window.x, window.y, window.host.empty() ? "-" : window.host);
    }
}

static void printInfo(const InfoOptions& info)
{
    if (!info.wall.empty()) {
        if (info.scene_given) failInput("--wall: describes a wall file instead of a scene; give one of them");
        printWall(info.wall);
        return;
    }
    const SceneOptions& options = info.scene;
    PreparedScene prepared = prepareSceneFromOptions(options);
    const Scene& scene = prepared.scene;
    SceneStats s = computeStats(scene.view());
    fmt::print("scene       {}\n", scene.name);
    fmt::print("objects     {}\n", s.objects);
    fmt::print("instances   {} meshes stored once, referenced {:.2f} times on average\n", s.meshes,
               s.meshes ? double(s.objects) / double(s.meshes) : 0.0);
    fmt::print("triangles   {} triangles\n", s.triangles);
    fmt::print("vertices    {}\n", s.vertices);
    fmt::print("stored      {} triangles, {} vertices\n", s.stored_triangles, s.stored_vertices);
    fmt::print("bounds      ({:.3f}, {:.3f}, {:.3f}) to ({:.3f}, {:.3f}, {:.3f}), size {:.3f} x {:.3f} x {:.3f}\n",
               s.bounds.min.x, s.bounds.min.y, s.bounds.min.z, s.bounds.max.x, s.bounds.max.y, s.bounds.max.z,
               s.bounds.size().x, s.bounds.size().y, s.bounds.size().z);
    fmt::print("memory      {} ({} if every instance were a copy)\n", mebibytes(s.memory_bytes), mebibytes(s.flat_memory_bytes));
    if (scene.collapse_to.empty()) {
        fmt::print("lod         none\n");
    } else {
        size_t with_lod = 0;
        uint64_t coarsest = 0;
        for (const Mesh& m : scene.meshes) {
            with_lod += m.hasLod();
            coarsest += m.hasLod() ? m.min_vertex_count : m.vertex_count;
        }
        fmt::print("lod         {} of {} meshes, {} vertices at the coarsest\n", with_lod, scene.meshes.size(), coarsest);
    }
    const ObjectHierarchy& h = scene.hierarchy;
    if (h.nodes.empty()) {
        fmt::print("hierarchy   none\n");
    } else {
        uint64_t bytes = h.nodes.size() * sizeof(HierarchyNode) + h.slots.size() * sizeof(uint32_t) +
                         h.copy_offsets.size() * sizeof(glm::vec3);
        fmt::print("hierarchy   {} nodes over {} objects, {} cop{} ({})\n", h.nodes.size(), h.block_objects,
                   h.copy_offsets.size(), h.copy_offsets.size() == 1 ? "y" : "ies", mebibytes(bytes));
    }
    if (s.proxies == 0) {
        fmt::print("far field   none\n");
    } else {
        fmt::print("far field   {} proxies ({} a copy), {} triangles at their finest\n", s.proxies, h.block_proxies, s.proxy_triangles);
    }
    fmt::print("cache       {}\n", describeOrigin(prepared));
}

void addInfoCommand(CLI::App& app)
{
    auto options = std::make_shared<InfoOptions>();
    CLI::App* command = app.add_subcommand("info", "Print a scene's objects, triangles, vertices, bounds, memory, LOD and cache (or a wall file's tiles)");
    CLI::Option* scene = command->add_option("scene", options->scene.spec, "plant, plant:SIZE[:SEED], a .gltf/.glb/.ply file or a .tcache cache (default: plant)");
    command->add_option("--wall", options->wall, "Describe this wall file instead: its tiles, their displays and hosts");
    addReplicateOption(*command, options->scene);
    addCacheOptions(*command, options->scene);
    command->callback([options, scene] {
        options->scene_given = scene->count() > 0;
        printInfo(*options);
    });
}

}  // namespace tessera
