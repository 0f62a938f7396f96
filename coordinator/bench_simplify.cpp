#include "bench_simplify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <meshoptimizer.h>
#include <spdlog/spdlog.h>

#include "source/scene_source.h"
#include "lod/hausdorff.h"
#include "lod/lod_prefix.h"
#include "lod/simplify_mesh.h"
#include "util/time.h"

namespace tessera {

namespace {

// Assimp's test models that are real meshes our loaders read (Debian assimp-testmodels).
const char* kExtraModels[] = {
    "/usr/share/assimp/models/glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb",
};
constexpr double kLevels[] = {0.5, 0.1, 0.02};
constexpr uint32_t kSamples = 200000;

struct BenchSimplifyOptions {
    std::string spec = "plant";
    bool spec_given = false;
    uint32_t meshes = 5;
};

struct Case {
    std::string name;
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
};

struct Level {
    uint32_t ours_triangles = 0, meshopt_triangles = 0;
    double ours_error = 0, meshopt_error = 0;  // relative to the bounding-box diagonal
};

// The `count` largest meshes of a scene (by triangles), as cases.
void addLargestMeshes(const Scene& scene, const std::string& label, uint32_t count, std::vector<Case>& out)
{
    std::vector<uint32_t> order(scene.meshes.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
        return scene.meshes[a].index_count > scene.meshes[b].index_count;
    });
    for (uint32_t i = 0; i < std::min<size_t>(count, order.size()); ++i) {
        const Mesh& mesh = scene.meshes[order[i]];
        Case c{fmt::format("{} #{}", label, order[i]), {}, {}};
        c.vertices.assign(scene.vertices.begin() + std::ptrdiff_t(mesh.first_vertex),
                          scene.vertices.begin() + std::ptrdiff_t(mesh.first_vertex + mesh.vertex_count));
        c.indices.assign(scene.indices.begin() + std::ptrdiff_t(mesh.first_index),
                         scene.indices.begin() + std::ptrdiff_t(mesh.first_index + mesh.index_count));
        out.push_back(std::move(c));
    }
}

void benchSimplify(const BenchSimplifyOptions& options)
{
    std::vector<Case> cases;
    Scene scene = loadScene(options.spec);
    addLargestMeshes(scene, options.spec, options.meshes, cases);
    if (!options.spec_given)
        for (const char* file : kExtraModels)
            if (std::filesystem::exists(file))
                addLargestMeshes(loadScene(file), std::filesystem::path(file).stem().string(), 2, cases);

    fmt::print("| mesh | triangles | ours: coarsest | ours s | meshopt s (3 runs) |");
    for (double level : kLevels) fmt::print(" {0:g}%: ours tris | error | meshopt tris | error |", level * 100);
    fmt::print("\n|---|---:|---:|---:|---:|");
    for (size_t i = 0; i < std::size(kLevels); ++i) fmt::print("---:|---:|---:|---:|");
    fmt::print("\n");

    double ours_seconds = 0, meshopt_seconds = 0;
    uint64_t total_triangles = 0;
    std::vector<double> log_ratio(std::size(kLevels), 0.0);
    std::vector<uint32_t> worse(std::size(kLevels), 0);
    for (const Case& c : cases) {
        uint32_t n = uint32_t(c.vertices.size()), triangles = uint32_t(c.indices.size() / 3);
        total_triangles += triangles;
        Aabb box;
        for (const Vertex& v : c.vertices) box.extend(v.position);
        double diagonal = std::max(double(box.diagonal()), 1e-30);

        std::vector<Vertex> vertices = c.vertices;
        std::vector<uint32_t> indices = c.indices, collapse(n);
        std::vector<LodStep> steps(n);
        auto start = SteadyClock::now();
        uint32_t min = simplifyMesh(vertices, indices, collapse, steps);
        double ours_s = secondsSince(start);
        ours_seconds += ours_s;
        TriangleMesh original{c.vertices, c.indices};

        double meshopt_s = 0;
        std::vector<Level> levels;
        for (double level : kLevels) {
            Level l;
            size_t target = size_t(std::max(1.0, std::floor(triangles * level))) * 3;
            std::vector<uint32_t> theirs(c.indices.size());
            float result_error = 0;
            start = SteadyClock::now();
            theirs.resize(meshopt_simplify(theirs.data(), c.indices.data(), c.indices.size(), &c.vertices[0].position.x,
                                           n, sizeof(Vertex), target, 1.0f, 0, &result_error));
            meshopt_s += secondsSince(start);
            l.meshopt_triangles = uint32_t(theirs.size() / 3);
            l.meshopt_error = hausdorffDistance(original, {c.vertices, theirs}, kSamples) / diagonal;

            // Ours at the count meshopt reached (or the target, if it stopped short of it):
            // the largest vNum whose prefix draws no more triangles.
            uint32_t budget = std::max<uint32_t>(l.meshopt_triangles, uint32_t(target / 3));
            uint32_t vnum = min;
            for (uint32_t lo = min, hi = n; lo <= hi;) {
                uint32_t mid = lo + (hi - lo) / 2;
                if (steps[mid - 1].triangles <= budget) vnum = mid, lo = mid + 1;
                else hi = mid - 1;
            }
            std::vector<uint32_t> ours(size_t(steps[vnum - 1].triangles) * 3);
            for (size_t i = 0; i < ours.size(); ++i) ours[i] = collapsedIndex(collapse, indices[i], vnum);
            l.ours_triangles = steps[vnum - 1].triangles;
            l.ours_error = hausdorffDistance({vertices, indices}, {vertices, ours}, kSamples) / diagonal;
            levels.push_back(l);
        }
        meshopt_seconds += meshopt_s;

        fmt::print("| {} | {} | {} | {:.3f} | {:.3f} |", c.name, triangles, steps[min - 1].triangles, ours_s, meshopt_s);
        for (size_t i = 0; i < levels.size(); ++i) {
            const Level& l = levels[i];
            fmt::print(" {} | {:.4f} | {} | {:.4f} |", l.ours_triangles, l.ours_error, l.meshopt_triangles,
                       l.meshopt_error);
            log_ratio[i] += std::log(std::max(l.ours_error, 1e-9) / std::max(l.meshopt_error, 1e-9));
            worse[i] += l.ours_error > 1.1 * l.meshopt_error + 1e-6 ? 1 : 0;
        }
        fmt::print("\n");
    }
    fmt::print("| **all {} meshes** | {} | | {:.3f} | {:.3f} |", cases.size(), total_triangles, ours_seconds,
               meshopt_seconds);
    for (size_t i = 0; i < std::size(kLevels); ++i)
        fmt::print(" | error ours/meshopt x{:.2f} (geometric mean) | | {} meshes worse by >10% |",
                   std::exp(log_ratio[i] / double(std::max<size_t>(1, cases.size()))), worse[i]);
    fmt::print("\n\nours: every LOD at once (one collapse sequence, the prefix at the largest vNum drawing at most "
               "meshopt's count); meshopt: one meshopt_simplify per level, target_error 1.0. Error: symmetric "
               "Hausdorff distance / bounding-box diagonal, {} samples per side plus vertices.\n", kSamples);
}

}  // namespace

void addBenchSimplifyCommand(CLI::App& bench)
{
    auto options = std::make_shared<BenchSimplifyOptions>();
    CLI::App* simplify = bench.add_subcommand("simplify", "Our LOD simplification against meshoptimizer's");
    simplify->add_option("scene", options->spec, "Scene spec or file (default: the plant, plus assimp's engine)");
    simplify->add_option("--meshes", options->meshes, "How many of the largest unique meshes")
        ->check(CLI::Range(1u, 100000u))->capture_default_str();
    simplify->callback([options] {
        options->spec_given = options->spec != "plant";
        benchSimplify(*options);
    });
}

}  // namespace tessera
